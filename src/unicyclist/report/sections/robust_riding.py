"""Report section: the robust riding controller against the thesis's, on envelopes E1, E2.

Small seeded campaigns (ordinary ``unicyclist campaign`` folders under
``robust_riding/``, each with its spec, so any of them can be rerun larger) of the
robust controller (``design --auto`` for the report's robot) and the thesis's scheduled
LQG and bang-bang controllers over the same draws: success maps side by side and the
failure causes. The large campaigns behind the stated success rates are
``benchmarks/robust.py``'s.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from unicyclist.errors import DesignError
from unicyclist.report.build import ReportContext, Section
from unicyclist.sim.friction import STICTION_RATIO

__all__ = ["CONTROLLERS", "build", "causes_table", "envelope_campaign"]

CONTROLLERS = ("robust", "scheduled", "bangbang")
RUNS = 40
"""Rides per controller and envelope (quick reports: 6)."""


def envelope_campaign(
    ctx: ReportContext,
    root: Path,
    name: str,
    env: Any,
    params: Any,
    motors: Any,
    controller: str,
    *,
    params_source: str,
    design_source: str,
    runs: int,
    seed: int,
    computation_delay: float = 0.0,
) -> tuple[Any, dict[str, Any]]:
    """Write and run (in this process) one envelope campaign under ``root/name``;
    return its dataset and summary."""
    from unicyclist.studies.campaign import CampaignStore, run_campaign
    from unicyclist.studies.campaign_spec import loads_campaign
    from unicyclist.studies.envelope_campaigns import envelope_spec

    text = envelope_spec(
        env,
        params,
        motors,
        controller=controller,
        params_source=params_source,
        design_source=design_source,
        runs=runs,
        seed=seed,
        chunk=max(1, runs // 2),
        duration=8.0 if ctx.quick else None,
        computation_delay=computation_delay,
    )
    path = root / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    spec = loads_campaign(text, source=str(path), base=root)
    res = run_campaign(spec, root / name, inline=True, progress=False)
    return CampaignStore(root / name).read(), res.summary


def causes_table(rows: list[tuple[str, str, dict[str, Any]]], link: str) -> str:
    """HTML table: per (envelope, controller) the success rate with its 95 % Wilson
    interval and the share of each failure cause."""
    head = (
        "<table><tr><th>envelope</th><th>controller</th><th>runs</th><th>success</th>"
        "<th>95 % Wilson</th><th>fell in roll</th><th>fell in pitch</th>"
        "<th>rode, missed tracking</th><th>not a robot</th></tr>"
    )
    body = []
    for env, c, s in rows:
        n = s["success"]["runs"]
        lo, hi = s["success"]["wilson95"]
        f = s["failure_causes"]
        shares = "".join(
            f"<td>{f[k] / n:.0%}</td>" for k in ("fall_roll", "fall_pitch", "tracking", "invalid")
        )
        name = f"{env}-{c}"
        body.append(
            f"<tr><td>{html.escape(env)}</td><td><a href='{link}/{name}/index.html'>"
            f"{html.escape(c)}</a></td><td>{n}</td><td><b>{s['success']['rate']:.0%}</b></td>"
            f"<td>{lo:.0%} – {hi:.0%}</td>{shares}</tr>"
        )
    return head + "".join(body) + "</table>"


def build(ctx: ReportContext) -> Section:
    from unicyclist.design.auto import dumps_design
    from unicyclist.params import dumps, motor_limits, motor_preset, preset
    from unicyclist.sim.riders import robust_design
    from unicyclist.sim.rides import E1, E2
    from unicyclist.studies.campaign_maps import success_maps

    root = ctx.out_dir / "robust_riding"
    root.mkdir(parents=True, exist_ok=True)
    p = ctx.params
    motors = motor_preset("thesis") if p == preset("thesis") else motor_limits(p)
    (root / "robot.toml").write_text(dumps(p) + motors.dumps(), encoding="utf-8")
    try:
        d = ctx.spec.robust or robust_design(p, ctx.spec.sample_period)
    except DesignError as exc:  # a robot this controller structure cannot ride
        return Section(
            id="robust_riding",
            title="A controller that rides the real robot: robust against the thesis's",
            intro=f"<p>The automatic design refuses this robot: {html.escape(str(exc))}.</p>",
        )
    (root / "robust-design.toml").write_text(dumps_design(d), encoding="utf-8")
    import tomli_w

    thesis = {
        k: v
        for k, v in ctx.spec.to_dict().items()
        if k in ("sample_period", "longitudinal", "lateral")
    }
    (root / "thesis-design.toml").write_text(tomli_w.dumps(thesis), encoding="utf-8")
    runs = 6 if ctx.quick else RUNS
    rows: list[tuple[str, str, dict[str, Any]]] = []
    figs = []
    for i, env in enumerate((E1, E2)):
        frames = {}
        for c in CONTROLLERS:
            df, s = envelope_campaign(
                ctx,
                root,
                f"{env.name}-{c}",
                env,
                p,
                motors,
                c,
                params_source="robot.toml",
                design_source="robust-design.toml" if c == "robust" else "thesis-design.toml",
                runs=runs,
                seed=11 + i,
            )
            frames[c] = df
            rows.append((env.name, c, s))
        # the same draws with every command late: 1 ms, and one whole sample
        for delay in (0.001, ctx.spec.sample_period):
            name = f"robust-delay-{delay * 1e3:g}ms"
            _, s = envelope_campaign(
                ctx,
                root,
                f"{env.name}-{name}",
                env,
                p,
                motors,
                "robust",
                params_source="robot.toml",
                design_source="robust-design.toml",
                runs=runs,
                seed=11 + i,
                computation_delay=delay,
            )
            rows.append((env.name, name, s))
        fig = success_maps(
            frames,
            bins=(4, 3),
            title=f"{env.name}: rides that succeed, {runs} per controller (same draws)",
        )
        lo, hi = (v / p.r_w for v in env.speed)
        figs.append(
            ctx.savefig(
                fig,
                f"robust_map_{env.name.lower()}",
                f"Envelope {env.name}: success maps, thesis controllers beside the robust one",
                f"W {lo:.3g}–{hi:.3g} rad/s ({env.speed[0]:g}–{env.speed[1]:g} m/s forward), "
                f"friction up to {env.friction[1]:g} N m at the thesis robot's scale, initial "
                f"roll and pitch within ±{env.attitude * 57.29578:.0f}°. Blank cells: no ride drawn.",
            )
        )
    intro = (
        "<p>The controllers ride the <b>full nonlinear plant</b> with stick-slip yaw "
        f"friction (stiction {STICTION_RATIO:g}× the kinematic level, unknown to the controllers), the "
        "chapter 2 sensor noise, the 2.2.1 motor lags and the motors' peak torques as "
        "limits; each ride steps the heading command by 0.5 rad at 2 s. A ride succeeds "
        "when it does not fall and, over its last 3 s, the mean heading error is at most "
        "0.02 rad and the mean wheel-speed error at most 0.1 rad/s or 5 % of the command. "
        "Envelope <b>E1</b>: forward speed 0.2–2 m/s, kinematic friction 0–2 N m, initial "
        "roll and pitch within ±2°; <b>E2</b>: 0.1–4 m/s, 0–10 N m, ±5° (friction levels "
        "at the thesis robot's scale, multiplied by M g r<sub>w</sub> of this robot over "
        "the thesis's). <i>robust</i>: the controller that <code>unicyclist design --auto"
        "</code> designs for this robot (friction estimated and compensated every sample, "
        "gains scheduled on an estimated wheel speed, saturation-aware heading and speed "
        "integrators, a recovery mode for large roll); <i>scheduled</i>: the chapter 5 "
        "discrete LQG scheduled on the measured wheel speed; <i>bangbang</i>: the chapter 6 "
        "bang-bang heading control with friction estimation. These campaigns are small, "
        "for the picture; the success rates the project states come from "
        "<code>python benchmarks/robust.py</code> (thousands of rides per envelope). "
        "Rerun one larger with <code>unicyclist campaign robust_riding/E1-robust.toml "
        "--out DIR</code> after raising its <code>runs</code>. The rows <i>robust-delay-"
        "…</i> ride the same draws with each command reaching the motors that long after "
        "its sample (<code>computation_delay</code>; the thesis and the other rows apply "
        "it at the sample instant); <code>python benchmarks/delay.py</code> measures the "
        "same over thousands of rides.</p>"
    )
    return Section(
        id="robust_riding",
        title="A controller that rides the real robot: robust against the thesis's",
        intro=intro,
        figures=figs,
        blocks=["<h3>Outcomes and failure causes</h3>" + causes_table(rows, "robust_riding")],
    )
