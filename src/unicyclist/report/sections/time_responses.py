"""Report section: the time responses of chapters 3 and 4, simulated, and the friction model.

Every thesis time response is run through the sampled-data simulator (100 Hz digital
controller, zero-order hold) on the linear plant, as the thesis did, and on the
nonlinear plants (the thesis's A.12 model and the full model), overlaid. The friction
model of 6.2 is shown on its closed-form test cases, and two runs go beyond the thesis:
the heading loop against stick-slip yaw friction, and both controllers riding the full
nonlinear model through a turn and a speed change.
"""

from __future__ import annotations

import html
import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from unicyclist.report.build import ReportContext, Section
from unicyclist.report.scenario_figures import plot_scenario
from unicyclist.sim import scenarios
from unicyclist.sim.loop import simulate
from unicyclist.sim.results import SimulationResult

__all__ = ["build", "friction_closed_form", "largest_recoverable_roll"]

THESIS = [
    "fig-3.5.2.2",
    "fig-3.6.7",
    "fig-3.6.8",
    "fig-3.7.2",
    "fig-3.8.4",
    "fig-3.9.2",
    "fig-4.7.2.1.1",
    "fig-4.8.1.3",
    "fig-4.8.2.5",
]
PLANTS = ("linear", "thesis", "full")


def _difference(a: SimulationResult, b: SimulationResult, name: str) -> float:
    """Largest |a - b| of a state over the common time span."""
    if name not in a.state_names or name not in b.state_names:
        return math.nan
    n = min(a.time.size, b.time.size)
    return float(np.max(np.abs(a.state(name)[:n] - b.state(name)[:n])))


def _phi1(x: np.ndarray) -> np.ndarray:
    """(1 - exp(-x)) / x, continuous at x = 0 (value 1)."""
    x = np.asarray(x, float)
    small = np.abs(x) < 1e-8
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 - x / 2, -np.expm1(-safe) / safe)


def _phi2(x: np.ndarray) -> np.ndarray:
    """(x - 1 + exp(-x)) / x^2, continuous at x = 0 (value 1/2)."""
    x = np.asarray(x, float)
    small = np.abs(x) < 1e-4
    safe = np.where(small, 1.0, x)
    return np.where(small, 0.5 - x / 6 + x**2 / 24, (safe + np.expm1(-safe)) / safe**2)


def friction_closed_form(
    kind: str,
    t: np.ndarray,
    inertia: float,
    viscous: float,
    Fk: float,
    Fs: float,
    d: float,
    yaw_rate0: float = 1.0,
    release: float | None = None,
) -> np.ndarray:
    """Yaw rate of the friction test cases in closed form (the scenarios' settings).

    A body of yaw inertia I with viscous friction f (a = f / I) under a net torque
    G(t) = G0 + k (t - t0) from rest at t0 has
    psi_dot = (G0 tau / I) phi1(a tau) + (k tau^2 / I) phi2(a tau), tau = t - t0, with
    phi1(x) = (1 - e^-x)/x and phi2(x) = (x - 1 + e^-x)/x^2; written this way the
    expressions stay exact as f -> 0 (a robot without viscous yaw friction). ``release``
    is when the ramp case lets go (default 0.4 d, the sample nearest it in the scenario).
    """
    a = viscous / inertia
    w = np.zeros_like(t)
    if kind == "breakaway":
        hi = 1.2 * Fs
        on = t >= d / 2
        tau = t[on] - d / 2
        w[on] = (hi - Fk) * tau / inertia * _phi1(a * tau)
    elif kind == "stop":
        w = yaw_rate0 * np.exp(-a * t) - Fk * t / inertia * _phi1(a * t)
        w[w < 0] = 0.0
    elif kind == "ramp":
        k = Fs / (0.3 * d)
        tb, t1 = 0.3 * d, release if release is not None else 0.4 * d

        def ramp_part(tt: np.ndarray) -> np.ndarray:
            tau = tt - tb
            return ((k * tb - Fk) * tau * _phi1(a * tau) + k * tau**2 * _phi2(a * tau)) / inertia

        slip = (t > tb) & (t <= t1)
        w[slip] = ramp_part(t[slip])
        w1 = float(ramp_part(np.array([t1]))[0])
        after = t > t1
        tau = t[after] - t1
        w[after] = w1 * np.exp(-a * tau) - Fk * tau / inertia * _phi1(a * tau)
        w[w < 0] = 0.0
    return w


def _friction_figure(ctx: ReportContext) -> tuple[Any, str]:
    p = ctx.params
    inertia = p.I3_W + p.I3_F + p.I3_T
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.4))
    worst = 0.0
    for ax, kind in zip(axes, ("breakaway", "stop", "ramp"), strict=True):
        r = scenarios.run(f"friction-{kind}", ctx.params, ctx.spec)
        fr = r.metadata["friction"]
        exact = friction_closed_form(
            kind, r.time, inertia, p.f_psi, fr["kinematic"], fr["stiction"], r.time[-1]
        )
        worst = max(worst, float(np.max(np.abs(exact - r.state("psi_dot")))))
        ax.plot(r.time, r.state("psi_dot"), lw=2.2, label=r"simulated $\dot\psi$")
        ax.plot(r.time[::8], exact[::8], "k.", ms=4, label="closed form")
        ax2 = ax.twinx()
        ax2.plot(r.time, r.friction_torque, color="tab:red", lw=1, label="friction torque F")
        ax2.set_ylabel("friction torque F (N m)", color="tab:red")
        for e in r.events:
            ax.axvline(e.time, color="grey", lw=0.8, ls=":")
            ax.annotate(
                e.kind, (e.time, ax.get_ylim()[1]), fontsize=7, rotation=90, va="top", ha="right"
            )
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(r"yaw rate $\dot\psi$ (rad/s)")
        ax.set_title(
            scenarios.get(f"friction-{kind}").title.removeprefix("Friction test: "), fontsize=9
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center right")
    fig.suptitle(
        "Yaw friction of 6.2 (figure 6.2.1): viscous + kinematic Coulomb + stiction, "
        f"kinematic {fr['kinematic']:g} N m, stiction {fr['stiction']:g} N m",
        fontsize=10,
    )
    fig.tight_layout()
    caption = (
        f"The robot's yaw degree of freedom alone (inertia I3_W + I3_F + I3_T = {inertia:g} "
        f"kg m^2, viscous f_psi = {p.f_psi:g} N m s/rad). Left: a torque of 0.9 x stiction "
        "leaves the yaw rate exactly zero, 1.2 x stiction breaks it free. Middle: coasting "
        "from 1 rad/s stops at I/f ln(1 + f w0/F_k) and stays stuck. Right: a torque ramp "
        "breaks free at stiction/rate, is then released and the body sticks again. Dots: "
        f"closed form; largest difference {worst:.1e} rad/s. Dotted lines: located events."
    )
    return fig, caption


def largest_recoverable_roll(ctx: ReportContext, name: str, plant: str = "full") -> float:
    """Bisection (0.1 degree) on the initial roll of a chapter 4 scenario: the largest
    error from which the plant does not fall within 3 s."""
    sim = scenarios.build(name, ctx.params, ctx.spec, plant=plant, duration=3.0)
    i = sim.plant.index("phi")

    def recovers(deg: float) -> bool:
        x0 = sim.x0.copy()
        x0[i] = math.radians(deg)
        return simulate(sim.with_(x0=x0)).completed

    lo, hi = 0.0, 10.0
    if recovers(hi):
        return hi
    while hi - lo > 0.1:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if recovers(mid) else (lo, mid)
    return lo


def build(ctx: ReportContext) -> Section:
    sec = Section(
        id="time_responses",
        title="Time responses of chapters 3 and 4, simulated (linear and nonlinear plants)",
        intro=(
            "<p>Each thesis time response run through the sampled-data simulator: the "
            "continuous compensators of chapters 3 and 4 discretised for a zero-order hold "
            f"at T = {ctx.spec.sample_period:g} s, the plant integrated between samples "
            "(exactly for the linear plant, by Runge-Kutta substeps for the nonlinear ones). "
            "Solid lines: the linear plant, as the thesis simulated; dashed: the thesis's "
            "A.12 model (nonlinear in yaw rate); dotted: the fully nonlinear model. "
            "Chapter 3 runs at wheel speed 0 with the turntable idle (the roll stays "
            "exactly zero by symmetry); chapter 4 rides at the design wheel speed "
            f"{ctx.spec.lateral.wheel_speed:g} rad/s with the longitudinal LQG holding it. "
            "Pitch or roll beyond 45 degrees ends a run as a fall (red dotted line). Step "
            "sizes the thesis does not state: 1 rad/s in wheel speed, 1 rad in heading.</p>"
        ),
    )
    rows = []
    for name in THESIS:
        sc = scenarios.get(name)
        runs = {k: scenarios.run(name, ctx.params, ctx.spec, plant=k) for k in PLANTS}
        lin = runs["linear"]
        key = "theta" if name.startswith("fig-3") else "phi"
        cells = []
        for k in ("thesis", "full"):
            r = runs[k]
            stop = r.stop_event
            if stop is not None:
                cells.append(f"falls ({html.escape(stop.kind)}) at {stop.time:.2f} s")
            else:
                cells.append(f"{_difference(lin, r, key):.2e} rad")
        rows.append(
            f"<tr><td>{html.escape(name)}</td><td>{key}</td><td>{cells[0]}</td>"
            f"<td>{cells[1]}</td></tr>"
        )
        fig = plot_scenario(sc, runs)
        caption = sc.summary + "."
        if any(r.fell for r in runs.values()):
            caption += (
                " On the nonlinear plants the 10 degree roll error makes the yaw rate reach "
                "several rad/s; the gyroscopic and centripetal terms the linear model drops "
                "then dominate and the robot falls: the linear design recovers small roll "
                "errors only (compare chapter 2's remark that errors beyond ten degrees are "
                "not recoverable)."
            )
        sec.figures.append(ctx.savefig(fig, f"sim-{name}", sc.title, caption))
    sec.blocks.append(
        "<h3>Linear against nonlinear plants</h3><p>Largest difference from the linear "
        "plant's response over each run, in the state each figure is about:</p>"
        "<table><tr><th>scenario</th><th>state</th><th>thesis model A.12</th>"
        "<th>full nonlinear model</th></tr>" + "".join(rows) + "</table>"
    )

    recover = {n: largest_recoverable_roll(ctx, n) for n in ("fig-4.7.2.1.1", "fig-4.8.1.3")}
    sec.blocks.append(
        "<p>Largest initial roll error that the full nonlinear plant recovers from (3 s, "
        "bisection to 0.1 degree; the linear plant recovers from any): "
        + ", ".join(f"{html.escape(k)}: {v:.1f} deg" for k, v in recover.items())
        + ". Beyond it the yaw rate the turntable reaction produces grows to several rad/s "
        "and the terms the linear model drops take over.</p>"
    )
    fig, caption = _friction_figure(ctx)
    sec.figures.append(ctx.savefig(fig, "sim-friction-cases", "Friction model test cases", caption))

    sc = scenarios.get("heading-stick-slip")
    r = scenarios.run(sc.name, ctx.params, ctx.spec, plant="linear")
    fr = r.metadata["friction"]
    n_stick = sum(e.kind == "stick" for e in r.events)
    sec.figures.append(
        ctx.savefig(
            plot_scenario(sc, {"linear": r}),
            "sim-heading-stick-slip",
            sc.title,
            f"Figure 4.8.2.5's loop on the linear plant with Coulomb yaw friction "
            f"(kinematic {fr['kinematic']:g} N m, stiction {fr['stiction']:g} N m at the "
            f"contact): the small linear torques leave the wheel stuck ({n_stick} sticking "
            f"events, stuck {100 * r.summary['stuck_fraction']:.0f}% of the time) and the "
            "heading hunts about the command instead of settling: the thesis's reason for "
            "the bang-bang controller of chapter 6.",
        )
    )
    sc = scenarios.get("ride-turn")
    dur = 20.0 if ctx.quick else sc.duration
    rides = {
        k: scenarios.run(sc.name, ctx.params, ctx.spec, plant=k, duration=dur)
        for k in ("full", "thesis")
    }
    sec.figures.append(
        ctx.savefig(
            plot_scenario(sc, rides),
            "sim-ride-turn",
            sc.title,
            "Beyond the thesis: both LQG controllers on the nonlinear plants, riding at the "
            f"design wheel speed {ctx.spec.lateral.wheel_speed:g} rad/s, a heading command "
            "of 1.5 rad at 2 s and a wheel-speed command of 3 rad/s at half time; the "
            "ground path of the contact point of the full model (solid) and A.12 (dashed).",
        )
    )
    return sec
