"""Report section: how often the riding controllers ride the full nonlinear plant.

One Monte Carlo campaign per riding controller (``fixed``, ``scheduled``, ``bangbang``)
with the same draws: commanded wheel speed, kinematic yaw friction with stiction 1.5x,
initial roll and pitch, the chapter 2 sensor noise and motor lags, motor torque limits and
a heading step. Each campaign is an ordinary ``unicyclist campaign`` folder under
``robustness/`` (its spec, dataset, summary and success maps), so that any number here
can be rerun and any failed ride replayed with full histories.
"""

from __future__ import annotations

import html
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from unicyclist.report.build import ReportContext, Section
from unicyclist.sim.friction import STICTION_RATIO

__all__ = ["CONTROLLERS", "SPEC", "build", "campaign_spec_text"]

CONTROLLERS = ("fixed", "scheduled", "bangbang")

SPEC = """\
[campaign]
scenario = "ride"
controller = "{controller}"
plant = "full"
params = "{params}"
design = "{design}"
runs = {runs}
seed = 1
duration = {duration}
sensors = "thesis"
actuators = {{ preset = "thesis", limits = {{ Gamma_w = {limit}, Gamma_t = {limit} }} }}
chunk = {chunk}

[vary]
wheel_speed = {{ uniform = [{w_lo}, {w_hi}] }}
friction = {{ uniform = [0.0, {friction}] }}
stiction_ratio = {{ values = [{stiction_ratio!r}] }}
roll0_deg = {{ uniform = [-5.0, 5.0] }}
pitch0_deg = {{ uniform = [-5.0, 5.0] }}
heading_step = {{ values = [0.5] }}

[success]
heading_error = 0.1
speed_error = 0.1
speed_error_relative = 0.05
settle_time = 3.0
"""
"""The campaign of this section (formatted per controller and robot)."""

MOTOR_LIMIT = 2.0
"""Motor torque limit of the campaign, N m (both motors)."""
FRICTION_MAX = 10.0
"""Highest kinematic yaw friction drawn, N m at the contact."""


def campaign_spec_text(
    ctx: ReportContext, controller: str, params_file: str, design_file: str
) -> str:
    """The spec of one controller's campaign for the report's robot and design."""
    W = ctx.spec.lateral.wheel_speed
    runs = 24 if ctx.quick else 1000
    return SPEC.format(
        controller=controller,
        params=params_file,
        design=design_file,
        runs=runs,
        duration=8.0 if ctx.quick else 20.0,
        limit=MOTOR_LIMIT,
        chunk=12 if ctx.quick else 100,
        w_lo=0.25 * W,
        w_hi=10.0 * W,
        friction=FRICTION_MAX,
        stiction_ratio=STICTION_RATIO,
    )


LOW_FRICTION = 1.0
"""Kinematic friction below which the table gives a separate success rate, N m."""


def _low_friction(out: Any) -> str:
    from unicyclist.studies.campaign import CampaignStore, wilson

    df = CampaignStore(out).read(["run_id", "outcome", "friction"])
    low = df[df["friction"] < LOW_FRICTION]
    k, n = int((low["outcome"] == "ok").sum()), len(low)
    if n == 0:
        return "<td>–</td>"
    lo, hi = wilson(k, n)
    return f"<td>{k / n:.0%} ({lo:.0%} – {hi:.0%}, {n} runs)</td>"


def _row(c: str, s: dict[str, Any], low: str) -> str:
    lo, hi = s["success"]["wilson95"]
    f = s["failure_causes"]
    n = s["success"]["runs"]
    shares = "".join(f"<td>{f[k] / n:.0%}</td>" for k in ("fall_roll", "fall_pitch", "tracking"))
    return (
        f"<tr><td><a href='robustness/{c}/index.html'>{html.escape(c)}</a></td><td>{n}</td>"
        f"<td><b>{s['success']['rate']:.0%}</b></td><td>{lo:.0%} – {hi:.0%}</td>{low}{shares}</tr>"
    )


def _plot(summaries: dict[str, dict[str, Any]], name: str, xlabel: str) -> Any:
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for i, (c, s) in enumerate(summaries.items()):
        bands = s["bands"][name]
        mid = np.array([0.5 * (b["lo"] + b["hi"]) for b in bands])
        rate = np.array([np.nan if b["rate"] is None else b["rate"] for b in bands])
        ci = np.array([b["wilson95"] or [np.nan, np.nan] for b in bands])
        off = (i - 1) * 0.012 * (mid[-1] - mid[0] if mid.size > 1 else 1.0)
        ax.errorbar(
            mid + off,
            100 * rate,
            yerr=100 * np.abs(ci.T - rate),
            marker="os^"[i % 3],
            capsize=3,
            label=c,
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("rides that succeed (%)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def build(ctx: ReportContext) -> Section:
    from unicyclist.params import save
    from unicyclist.studies.campaign import run_campaign
    from unicyclist.studies.campaign_spec import loads_campaign

    root = ctx.out_dir / "robustness"
    root.mkdir(parents=True, exist_ok=True)
    params_file = root / "robot.toml"
    save(ctx.params, params_file)
    design_file = root / "design.toml"
    import tomli_w

    design_file.write_text(tomli_w.dumps(ctx.spec.to_dict()), encoding="utf-8")
    summaries: dict[str, dict[str, Any]] = {}
    rows = []
    for c in CONTROLLERS:
        text = campaign_spec_text(ctx, c, "robot.toml", "design.toml")
        spec_path = root / f"{c}.toml"
        spec_path.write_text(text, encoding="utf-8")
        spec = loads_campaign(text, source=str(spec_path), base=root)
        # in this process (no worker processes to start): the rows a Dask run gives
        s = run_campaign(spec, root / c, inline=True, progress=False).summary
        summaries[c] = s
        rows.append(_row(c, s, _low_friction(root / c)))
    spec0 = loads_campaign(campaign_spec_text(ctx, "fixed", "robot.toml", "design.toml"), base=root)
    figs = [
        ctx.savefig(
            _plot(summaries, "wheel_speed", "commanded wheel speed W (rad/s)"),
            "robustness_speed",
            "Success rate per band of commanded wheel speed",
            "95 % Wilson intervals; every other quantity drawn as in the table's campaign.",
        ),
        ctx.savefig(
            _plot(summaries, "friction", "kinematic yaw friction (N m)"),
            "robustness_friction",
            "Success rate per band of yaw friction",
            f"Stiction is {STICTION_RATIO:g} x the kinematic level.",
        ),
    ]
    W = ctx.spec.lateral.wheel_speed
    intro = (
        "<p>Each riding controller rides the <b>full nonlinear plant</b> "
        f"{spec0.runs} times for {spec0.duration:g} s, with the same draws per run: commanded "
        f"wheel speed uniform in {0.25 * W:g}–{10 * W:g} rad/s, kinematic yaw friction "
        f"uniform in 0–{FRICTION_MAX:g} N m (stiction {STICTION_RATIO:g}×), initial roll and pitch uniform "
        f"in ±5°, the chapter 2 sensor noise and motor lags, {MOTOR_LIMIT:g} N m motor "
        "limits and a 0.5 rad heading step at 2 s. A ride succeeds when it does not fall "
        "and, over its last 3 s, the mean heading error is at most 0.1 rad and the mean "
        "wheel-speed error at most 0.1 rad/s or 5 % of the commanded speed. "
        "<i>fixed</i>: discrete LQG designed at the design speed "
        f"({W:g} rad/s); <i>scheduled</i>: the same, scheduled on the measured wheel "
        "speed; <i>bangbang</i>: pulse-width bang-bang heading control with friction "
        "estimation around the scheduled LQG. Each name links to its campaign "
        "(success maps, worst cases with the command replaying each); rerun one with "
        "<code>unicyclist campaign robustness/CONTROLLER.toml --out robustness/CONTROLLER"
        "</code>.</p>"
    )
    table = (
        "<table><tr><th>controller</th><th>runs</th><th>success</th><th>95 % Wilson</th>"
        f"<th>success with friction below {LOW_FRICTION:g} N m (95 % Wilson, runs)</th>"
        "<th>fell in roll</th><th>fell in pitch</th><th>rode, missed tracking</th></tr>"
        + "".join(rows)
        + "</table>"
    )
    return Section(
        id="robustness",
        title="Robustness: the riding controllers over speeds, friction and initial tilt",
        intro=intro,
        figures=figs,
        blocks=[table],
    )
