"""Report section "Designing for your robot": ``design --auto`` run on a small robot.

The robot is the ``hobby`` parameter preset (a 6 cm wheel, 2.5 kg in all), with no
``[motors]`` table, so that the design assumes motor limits scaled from the thesis
robot's and says so. The section shows the commands, what the design chose and why, the
margins of its implemented loops at the worst wheel speed, and a small E1 campaign
(scaled to the robot) of the robust controller beside the thesis's scheduled LQG
designed for the same robot. Its files (parameter file, design file, campaign specs and
folders) are under ``your_robot/``.
"""

from __future__ import annotations

import html
from typing import Any

from unicyclist.report.build import ReportContext, Section

__all__ = ["ROBOT", "build"]

ROBOT = "hobby"
"""The parameter preset the section designs for."""
RUNS = 40
"""Rides of the robust controller (quick reports: 6); the thesis controller gets a third."""


def _margins_table(d: Any) -> str:
    rows = []
    for m in d.worst_margins().values():
        loop = "turntable (lateral)" if m.point == "Gamma_t" else "wheel (longitudinal)"
        at = f"{m.wheel_speed:.3g} rad/s" if m.point == "Gamma_t" else "any speed"
        rows.append(
            f"<tr><td>{loop}</td><td>{at}</td><td>{m.gain_down:.3g} – {m.gain_up:.3g}</td>"
            f"<td>{m.phase_deg:.3g}°</td><td>{m.disk_alpha:.3g}</td>"
            f"<td>{m.disk_gain[0]:.3g} – {m.disk_gain[1]:.3g}, ±{m.disk_phase_deg:.3g}°</td></tr>"
        )
    return (
        "<table><tr><th>loop broken at</th><th>worst wheel speed</th><th>gain margin "
        "(factors)</th><th>phase margin</th><th>disk margin α</th><th>disk: gain, phase"
        "</th></tr>" + "".join(rows) + "</table>"
    )


def build(ctx: ReportContext) -> Section:
    from unicyclist.design.auto import AutoChoices, auto_design, dumps_design
    from unicyclist.params import default_motor_limits, dumps, preset
    from unicyclist.report.sections.robust_riding import causes_table, envelope_campaign
    from unicyclist.sim.actuators import ACTUATOR_PRESETS
    from unicyclist.sim.rides import E1, friction_scale
    from unicyclist.studies.campaign_maps import success_maps

    root = ctx.out_dir / "your_robot"
    root.mkdir(parents=True, exist_ok=True)
    p = preset(ROBOT)
    (root / f"{ROBOT}.toml").write_text(dumps(p), encoding="utf-8")
    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    motors = default_motor_limits(p)
    d = auto_design(p, None, time_constants=tc, choices=AutoChoices())
    (root / "design.toml").write_text(dumps_design(d), encoding="utf-8")
    W = 0.4 / p.r_w  # the thesis controller's design speed: 0.4 m/s, as 2 rad/s on 0.2 m
    (root / "thesis-design.toml").write_text(f"[lateral]\nwheel_speed = {W!r}\n", encoding="utf-8")
    runs = 6 if ctx.quick else RUNS
    frames, rows = {}, []
    for c, n in (("robust", runs), ("scheduled", max(3, runs // 3))):
        df, s = envelope_campaign(
            ctx,
            root,
            f"E1-{c}",
            E1,
            p,
            motors,
            c,
            params_source=f"{ROBOT}.toml",
            design_source="design.toml" if c == "robust" else "thesis-design.toml",
            runs=n,
            seed=21,
        )
        frames[c] = df
        rows.append(("E1", c, s))
    lo, hi = (v / p.r_w for v in E1.speed)
    fig = success_maps(frames, bins=(4, 3), title=f"the {ROBOT} robot on E1 (scaled)")
    figs = [
        ctx.savefig(
            fig,
            "your_robot_e1",
            f"The {ROBOT} robot on envelope E1, scaled to it",
            f"W {lo:.3g}–{hi:.3g} rad/s (0.2–2 m/s on its {100 * p.r_w:g} cm wheel radius), "
            f"kinematic friction 0–{2 * friction_scale(p):.3g} N m (2 N m × M g r_w over the "
            "thesis robot's), initial roll and pitch within ±2°.",
        )
    ]
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in d.notes)
    mot = motors.to_dict()
    intro = (
        f"<p>A robot other than the thesis's: the <code>{ROBOT}</code> parameter preset, a "
        f"{200 * p.r_w:g} cm wheel and {p.total_mass:.3g} kg in all, whose parameter file "
        "gives no motor limits. The thesis's gains do not ride it (the scheduled LQG "
        "below, designed for it at 0.4 m/s). One command designs the robust controller "
        "for it from its own dynamics and motors, states what it chose and the margins of "
        "the loop as implemented (sampled, with the motor lags), and writes a design file "
        "that every other command accepts:</p>"
        f"<pre>unicyclist design --auto --params {ROBOT}.toml --out design.toml\n"
        "unicyclist design --design design.toml          # what it holds, margins rechecked\n"
        "unicyclist simulate ride --design design.toml --sensors thesis --friction 0.005\n"
        'unicyclist campaign E1-robust.toml --out E1-robust   # design = "design.toml"\n'
        "unicyclist export firmware --design design.toml --out firmware</pre>"
        "<p>Without a <code>[motors]</code> table the design assumes limits scaled from "
        f"the thesis robot's: wheel motor {mot['wheel_continuous']:.3g} N m continuous, "
        f"{mot['wheel_peak']:.3g} N m peak; turntable motor "
        f"{mot['turntable_continuous']:.3g} N m continuous, {mot['turntable_peak']:.3g} N m "
        f"peak ({html.escape(motors.basis)}). Give the real ones in the parameter file "
        "(<code>[motors]</code> with <code>wheel_continuous</code>, <code>wheel_peak</code>, "
        "<code>turntable_continuous</code>, <code>turntable_peak</code>, N m at each motor "
        "shaft) and design again. A robot no controller of this structure can ride is "
        "refused in one line naming why (a sample period too long for its pitch "
        "instability, a wheel motor too weak to recover a 5° lean, a turntable motor that "
        "cannot break the friction).</p>"
    )
    chosen = (
        f"<h3>What the design chose</h3><p>Sample period {d.sample_period:g} s; lateral "
        f"gains at {d.knots.size} wheel speeds from {d.knots[0]:.3g} to {d.knots[-1]:.3g} "
        "rad/s, looked up at the estimated wheel speed; one longitudinal gain.</p>"
        f"<ul>{notes}</ul><h3>Margins of the implemented loops (worst knot)</h3>"
        + _margins_table(d)
    )
    return Section(
        id="your_robot",
        title="Designing for your robot",
        intro=intro,
        figures=figs,
        blocks=[chosen, "<h3>A small E1 campaign</h3>" + causes_table(rows, "your_robot")],
    )
