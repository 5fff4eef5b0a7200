"""Report section: station keeping at rest and stop-and-hold with the nonlinear MPC.

At zero wheel speed every roll coupling of the linear model vanishes (thesis chapter 7
leaves holding the robot in place as its open problem). The EKF + nonlinear MPC of
:mod:`unicyclist.controllers.station` holds it through the second-order path of the full
model. The section runs one short seeded ``station-keeping`` ride and one
``stop-and-hold`` ride on the full plant (noise, motor lags, limits, stick-slip
friction), shows their trajectories and animates both. The runs are short so that the
report builds in about a minute with the interpreted model; the success rate over many
60 s runs is what ``benchmarks/station_nmpc.py`` measures. Where a learned station policy
ships for the robot (:mod:`unicyclist.controllers.policy`), the section holds it on the same
start beside the MPC, says what a builder needs to know of it, and rides one whole mission
of the mission supervisor (:mod:`unicyclist.controllers.mission`): hold, start, ride with
two heading changes, stop, hold.
"""

from __future__ import annotations

import html

from unicyclist.animation.html import write_html
from unicyclist.animation.timeline import timeline
from unicyclist.params import preset
from unicyclist.report.build import ReportContext, Section

__all__ = ["RUNS", "SEED", "build"]

SEED = 3
"""Seed of both runs (initial pitch and roll, sensor noise)."""

RUNS: tuple[tuple[str, float, float], ...] = (
    ("station-keeping", 10.0, 2.0),
    ("stop-and-hold", 16.0, 4.0),
)
"""(scenario, duration, duration in a quick build), s."""

PHASES = {"ride": 2.0, "decelerate": 3.0, "accelerate": 3.0, "ride_off": 2.0}
"""Stop-and-hold phases, s (the hold takes the rest: 6 s)."""
QUICK_PHASES = {"ride": 0.5, "decelerate": 1.0, "accelerate": 1.0, "ride_off": 0.5}


def build(ctx: ReportContext) -> Section:
    from unicyclist.sim.scenarios.station import run_station_scenario, station_figure

    sec = Section(
        id="station",
        title="Station keeping: holding the robot in one place at rest",
        intro=(
            "<p>At rest the linear model gives the turntable no hold on roll: every roll "
            "coupling of A.14 is proportional to the wheel speed, and the thesis closes "
            "with station keeping as its open problem. The full model keeps a second-order "
            "path: rolling the wheel while the frame yaws moves the contact point sideways "
            "under the mass, as a cyclist does in a track stand. An extended Kalman filter "
            "on the full model (dead-reckoning the contact point from the wheel and heading "
            "measurements) feeds a nonlinear predictive controller on the exact model "
            "(horizon 1.5 s in 30 intervals of 0.05 s, motor limits as bounds), solved by "
            "damped Gauss-Newton iterations from the previous plan. Both runs below ride "
            "the full plant with the chapter 2 sensor noise, motor lags, torque limits of "
            "4 and 1 N m and stick-slip yaw friction (2 N m, stiction 3 N m). They are "
            "short, seeded runs; <code>python benchmarks/station_nmpc.py</code> measures the "
            "success rate over many 60 s runs, and <code>unicyclist simulate "
            "station-keeping</code> runs one.</p>"
        ),
    )
    folder = ctx.out_dir / "animations"
    folder.mkdir(parents=True, exist_ok=True)
    js = "plotly.min.js"
    if not (folder / js).exists():
        from unicyclist.animation.html import plotly_js

        tmp = folder / (js + ".part")
        tmp.write_text(plotly_js(), encoding="utf-8")
        tmp.replace(folder / js)
    # the thesis robot's limits and friction; another robot's scaled from them
    limits = "thesis" if ctx.params == preset("thesis") else "robot"
    rows = []
    for name, duration, quick in RUNS:
        T = quick if ctx.quick else duration
        out, result = run_station_scenario(
            name,
            ctx.params,
            seed=SEED,
            duration=T,
            compiled="cached",
            preset=limits,
            phases=(QUICK_PHASES if ctx.quick else PHASES) if name == "stop-and-hold" else None,
        )
        title = result.metadata["scenario"]["title"]
        fig = station_figure(out, f"{title}, seed {SEED}, {T:g} s")
        sec.figures.append(
            ctx.savefig(
                fig,
                f"station-{name}",
                f"{title} ({T:g} s, seed {SEED})",
                "Pitch and roll, the wheel, yaw and turntable rates, the motor commands (held "
                "for each 0.05 s MPC interval) and the contact point's path on the ground.",
            )
        )
        tl = timeline(result, fps=20.0, params=ctx.params)
        page = f"station-{name}.html"
        write_html(tl, folder / page, script_src=js, title=title)
        src = f"animations/{page}"
        verdict = "held" if out.success else ("fell" if out.fell else "drifted")
        rows.append(
            f"<tr><td>{html.escape(name)}</td><td>{T:g}</td><td>{verdict}</td>"
            f"<td>{out.max_drift:.3f}</td><td>{out.max_position_error * 100:.2f}</td>"
            f"<td>{out.solve_ms_median:.1f}</td><td>{out.solve_ms_p95:.1f}</td></tr>"
        )
        sec.blocks.append(
            f"<h3>{html.escape(title)}</h3><p>Run: {html.escape(tl.status)}; {tl.frames} "
            f"frames. <a href='{src}'>Open on its own page</a>.</p>"
            f"<iframe src='{src}' title='{html.escape(title)}' loading='lazy' "
            "style='width:100%;height:1160px;border:1px solid #ddd'></iframe>"
        )
    onboard = _onboard(ctx, sec, limits)
    if onboard:
        rows.append(onboard)
        rows.append(_mission(ctx, sec))
    sec.blocks.insert(
        0,
        (
            "<table><tr><th>scenario</th><th>duration (s)</th><th>verdict</th>"
            "<th>largest drift (m)</th><th>dead-reckoning error (cm)</th>"
            "<th>MPC step, median (ms)</th><th>95th percentile (ms)</th></tr>"
            + "".join(rows)
            + "</table><p>Drift: distance of the contact point from where the "
            "hold began. The MPC step times are wall times on the machine that built this report "
            "(with the model compiled to C where an earlier run left it in the cache, else "
            "interpreted by CasADi, several times slower). The learned policy's step has a "
            "fixed cost instead, stated in its row.</p>"
        ),
    )
    return sec


def _onboard(ctx: ReportContext, sec: Section, limits: str) -> str | None:
    """The learned station policy on the same hold, where one ships for the robot: its
    figure, what a builder needs to know, and its row of the table (None without one)."""
    from unicyclist.controllers.policy import shipped_path
    from unicyclist.sim.scenarios.station import run_station_scenario, station_figure

    if shipped_path(ctx.params) is None:
        sec.blocks.append(
            "<h3>On the robot's computer</h3><p>No learned station policy ships for this "
            "robot. <code>unicyclist design --auto --params ROBOT --out FILE "
            "--station-policy</code> trains one (DAgger imitation of the MPC above, on "
            "Dask; minutes), checks it on 200 held-out 60 s holds and writes it beside the "
            "design file, exiting 1 when it does not hold.</p>"
        )
        return None
    name, duration, quick = RUNS[0]
    T = quick if ctx.quick else duration
    out, result = run_station_scenario(
        name, ctx.params, seed=SEED, duration=T, preset=limits, options={"controller": "policy"}
    )
    pol = result.metadata["controller"]
    sec.figures.append(
        ctx.savefig(
            station_figure(out, f"Learned station policy, seed {SEED}, {T:g} s"),
            "station-policy",
            f"The learned station policy on the same hold ({T:g} s, seed {SEED})",
            "The same plant, seed and start as the MPC's hold above; the network is called "
            f"every {pol['interval']:g} s and its command held in between.",
        )
    )
    check = ""
    from unicyclist.controllers.policy import policy_for

    rec = policy_for(ctx.params).info.get("check")
    if rec:
        check = (
            f" Checked when it was made on {rec['runs']} held-out {rec['duration_s']:g} s holds "
            f"(friction up to 2 N m unknown to it, masses and inertias within 10 %, 1 ms "
            f"computation delay): {rec['held']} stayed up, {rec['within']} within "
            f"{rec['radius_m']:g} m, largest drift {rec['max_drift_m']:.2f} m."
        )
    h1, h2 = pol["hidden"]
    sec.blocks.append(
        "<h3>On the robot's computer: the learned station policy</h3><p>The MPC needs a "
        "desktop. Beside it the toolkit trains a policy of fixed cost per call, a network "
        f"of two tanh layers ({h1} and {h2} units) from what the robot measures and its own "
        "dead-reckoned offset from the hold point to the two torques, by DAgger imitation "
        "of the MPC over the hold envelope. Its step is a controller like the others "
        "(compiled, run by the compiled engine, in campaigns as <code>controller = "
        '"policy"</code>, translated to C by the firmware export\'s translator). Per call: '
        f"{pol['multiply_adds']} multiply-adds and {pol['tanh']} tanh, no iteration; its "
        f"{pol['constants']} constants fit in flash ({4 * pol['constants'] / 1024:.0f} KiB as "
        "float). What a builder needs to know: it knows nothing of the yaw friction (it "
        "was trained over 0 to 2 N m), it is made for one robot (its file records the "
        "robot's fingerprint and is refused for another), and <code>python "
        "benchmarks/station.py</code> measures it over thousands of holds, its C step "
        "time and its instructions on a Cortex-M4F." + html.escape(check) + "</p>"
    )
    verdict = "held" if out.success else ("fell" if out.fell else "drifted")
    return (
        f"<tr><td>station-keeping, learned policy</td><td>{T:g}</td><td>{verdict}</td>"
        f"<td>{out.max_drift:.3f}</td><td>–</td>"
        f"<td colspan='2'>fixed: {pol['multiply_adds']} multiply-adds, {pol['tanh']} tanh "
        "per call</td></tr>"
    )


def _mission(ctx: ReportContext, sec: Section) -> str:
    """One whole mission of the mission supervisor (shorter in a quick build): its
    figure, what it does, and its row of the table."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings
    from unicyclist.sim.rides import friction_scale
    from unicyclist.sim.scenarios.mission import MissionPlan, judge_mission, mission_figure

    opts = {"hold": 3.0, "leg": 4.0} if ctx.quick else {}
    sc = scenarios.get("mission")
    res = scenarios.run(
        "mission",
        ctx.params,
        thesis_spec(),
        seed=SEED,
        friction=YawFriction.from_ratio(0.5 * friction_scale(ctx.params), 1.5),
        settings=LoopSettings(sample_period=0.01, computation_delay=0.001),
        options=opts,
    )
    plan = MissionPlan(**res.metadata["mission"])
    o = judge_mission(res, plan)
    sup = res.metadata["supervisor"]
    sec.figures.append(
        ctx.savefig(
            mission_figure(sc, {"full": res}),
            "station-mission",
            f"A whole mission ({res.time[-1]:.0f} s, seed {SEED}): hold, ride at "
            f"{plan.wheel_speed:g} rad/s with two heading changes, stop, hold",
            "The mission supervisor's speed reference against the mission's command and the "
            "wheel, the heading from where the ride got under way, roll and pitch, and the "
            "contact point's path with a circle of the hold radius at each hold point; "
            "holds shaded. Full plant, chapter 2 noise, motor lags and peak torques, yaw "
            "friction 0.5 N m (stiction 0.75 N m), 1 ms computation delay.",
        )
    )
    sec.blocks.append(
        "<h3>The whole ride: the mission supervisor</h3><p>A robot must also stand, "
        "start, stop and stand again. The mission supervisor packs the learned station "
        "policy and the robust riding controller into one compiled step with the riding "
        "controller's references: at a zero speed command it holds with the policy; given "
        f"a speed it starts, its speed reference rising at {sup['accel']:g} rad/s<sup>2</sup> "
        f"first to at least {sup['start_speed']:g} rad/s (the riding controller has little "
        "roll authority at walking pace), and rides; told to stop, it slows at "
        f"{sup['decel']:g} rad/s<sup>2</sup> (the riding controller, designed upright, "
        "loses the roll when braking hard pitches the body back) and hands over to the "
        f"policy below {sup['hand_speed']:g} rad/s. Each switch starts the controller taking "
        "over from the measurements. It is exported by <code>unicyclist export firmware "
        "--controller mission</code> and rides campaigns as <code>scenario = "
        '"mission"</code>; <code>python benchmarks/station.py</code> measures it over '
        "thousands of missions. This run: " + html.escape(o.reason or "succeeded") + ".</p>"
    )
    verdict = "succeeded" if o.success else ("fell" if o.fell else "failed")
    drift = max(o.hold_drifts, default=float("nan"))
    return (
        f"<tr><td>mission, supervisor</td><td>{res.time[-1]:.0f}</td><td>{verdict}</td>"
        f"<td>{drift:.3f}</td><td>–</td><td colspan='2'>fixed: one step of the policy or "
        "of the riding controller per sample</td></tr>"
    )
