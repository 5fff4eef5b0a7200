"""Report section: sections 3.12 and 4.10 and chapter 5, the discrete controller and its
gain schedule over wheel speed."""

from __future__ import annotations

import html
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from unicyclist import states
from unicyclist.controllers.reference import ScheduledController
from unicyclist.design import discrete
from unicyclist.design import schedule as S
from unicyclist.design.lateral import design_lateral, drop_turntable_mode
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.loops import close_loop
from unicyclist.errors import DesignError
from unicyclist.report.build import ReportContext, Section
from unicyclist.sim.lpv import HeadingRun, simulate_heading
from unicyclist.verify.chapter5 import (
    GAINS,
    LITERAL,
    MODEL,
    THESIS_FIT_GRID,
    comparisons,
    polynomial_fits,
    symbol,
)
from unicyclist.verify.reference import lookup

__all__ = ["build", "printed_schedule"]

"""Omega = 1, 2, ..., 20 rad/s: the grid that reproduces the printed g1, g2, g3 and
Phi/Gamma coefficients to every printed digit. 5.3 does not state its grid; this one was
found by trying grids, and the match of 30 printed coefficients identifies it."""

"""Wheel speeds (rad/s) at which the polynomials' values are compared: where the printed
polynomials are still trustworthy (see the reference notes)."""


"""The reading of the 3.12.2 filter weights that reproduces the printed h1..h9."""


def printed_schedule(ctx: ReportContext, T: float) -> Any:
    """The thesis's printed gain polynomials as a gains function (exact Phi, Gamma)."""
    coefs = {k: lookup(f"schedule.{k}") for k in GAINS}

    def gains(w: float) -> S.ScheduledGains:
        m = S.lateral_discrete_model(ctx.params, w, T)
        g = np.array([[np.polyval(coefs[f"g{j}"], w) for j in (1, 2, 3)]])
        h = np.array([[np.polyval(coefs[f"h{3 * i + j}"], w) for j in (1, 2, 3)] for i in range(3)])
        return S.ScheduledGains(w, g, h, "filter", m.Phi, m.Gamma)

    return gains


# ----------------------------------------------------------------------- figures


def _fig_model(ctx: ReportContext) -> Any:
    ref = lookup("schedule")
    w = np.linspace(0.0, 20.0, 11 if ctx.quick else 41)
    vals = np.array(
        [S.lateral_discrete_model(ctx.params, x, ctx.spec.sample_period).Phi for x in w]
    )
    gam = np.array(
        [S.lateral_discrete_model(ctx.params, x, ctx.spec.sample_period).Gamma for x in w]
    )
    fig, axes = plt.subplots(3, 4, figsize=(12, 7.5))
    for ax, k in zip(axes.ravel(), MODEL, strict=False):
        m, i, j = k.split("_")
        y = (vals if m == "Phi" else gam)[:, int(i) - 1, int(j) - 1]
        ax.plot(w, y, "k.", label="exact ZOH")
        ax.plot(w, np.polyval(ref[k], w), "r-", lw=1, label="thesis 5.2.2")
        ax.set_title(symbol(k), fontsize=9)
        ax.set_xlabel("wheel speed Omega (rad/s)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes.ravel()[-1].axis("off")
    axes.ravel()[0].legend(fontsize=7)
    fig.suptitle(
        "Section 5.2.2: time-varying elements of the discrete lateral model "
        f"(T = {ctx.spec.sample_period:g} s; Phi(i,j) in units of state i per unit "
        "of state j, Gamma(i,1) in units of state i per N m)"
    )
    fig.tight_layout()
    return fig


def _fig_531(ctx: ReportContext) -> Any:
    values = np.array([S.design_point(ctx.params, w, ctx.spec).vector() for w in THESIS_FIT_GRID])
    g1 = values[:, S.ELEMENT_NAMES.index("g1")]
    f9 = S.fit_polynomial(THESIS_FIT_GRID, g1, 9)
    f7 = S.fit_polynomial(THESIS_FIT_GRID, g1, 7)
    w = np.linspace(1.0, 20.0, 400)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(THESIS_FIT_GRID, g1, "k*", label="discrete LQ design at each speed")
    ax.plot(w, f9(w), "b-", label="9th-order least-squares fit")
    ax.plot(w, f7(w), "g--", label="7th-order least-squares fit")
    ax.plot(w, np.polyval(lookup("schedule.g1"), w), "r:", label="thesis's printed 9th order")
    ax.set_ylim(-1.0, 4.5)
    ax.set_xlabel("wheel speed Omega (rad/s)")
    ax.set_ylabel("regulator gain g1 (N m per rad/s)")
    ax.set_title("Figure 5.3.1: regulator gain g1 against wheel speed")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


_UNITS = {
    "g1": "N m per rad/s of roll rate",
    "g2": "N m per rad of roll",
    "h3": "roll-rate estimate per yaw-rate residual, 1",
}


def _fig_wide(ctx: ReportContext, sched: S.GainSchedule, fits: dict[str, Any]) -> Any:
    lo, hi = sched.domain
    w = np.geomspace(lo, hi, 40 if ctx.quick else 160)
    exact = np.array([S.design_point(ctx.params, x, ctx.spec).vector() for x in w])
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for col, k in enumerate(("g1", "g2", "h3")):
        j = S.ELEMENT_NAMES.index(k)
        sp = sched.element(k, w)
        pr = np.polyval(lookup(f"schedule.{k}"), w)
        ft = fits[k](w)
        ax = axes[0, col]
        ax.plot(w, exact[:, j], "k-", lw=2, alpha=0.4, label="exact designs")
        ax.plot(w, sp, "b--", label="spline in ln(Omega) (this project)")
        ax.plot(
            w, ft, "g:", label="9th-order refit over 1-20 rad/s" if k != "h3" else "2nd-order refit"
        )
        ax.plot(w, pr, "r-", lw=0.8, label="thesis's printed polynomial")
        span = np.ptp(exact[:, j])
        ax.set_ylim(exact[:, j].min() - 0.3 * span, exact[:, j].max() + 0.3 * span)
        ax.set_xscale("log")
        ax.set_title(f"{k}")
        ax.set_ylabel(f"{k} ({_UNITS[k]})")
        ax.grid(alpha=0.3, which="both")
        scale = np.max(np.abs(exact[:, j]))
        ax2 = axes[1, col]
        for y, st, lab in ((sp, "b--", "spline"), (ft, "g:", "refit"), (pr, "r-", "printed")):
            ax2.semilogy(w, np.abs(y - exact[:, j]) / scale + 1e-16, st, label=lab)
        ax2.axvspan(1.0, 4.0, color="y", alpha=0.15, label="thesis's trusted range")
        ax2.set_xlabel("wheel speed Omega (rad/s)")
        ax2.set_ylabel(f"|error| / max|{k}|")
        ax2.set_ylim(1e-9, 10)
        ax2.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(
        "Beyond figure 5.3.1: schedule representations over "
        f"{lo:g}-{hi:g} rad/s against exact discrete designs"
    )
    fig.tight_layout()
    return fig


def _fig_stability(ctx: ReportContext, sched: S.GainSchedule) -> tuple[Any, dict[str, float]]:
    lo, hi = sched.domain
    T = sched.T
    w = np.geomspace(lo, hi, 40 if ctx.quick else 200)
    K = ctx.spec.lateral.heading_gain
    W0 = ctx.spec.lateral.wheel_speed
    fixed = S.ScheduledGains.from_design(S.design_point(ctx.params, W0, ctx.spec))
    printed = printed_schedule(ctx, T)
    rho: dict[str, list[float]] = {"scheduled": [], "fixed": [], "printed": []}
    for x in w:
        pl = S.lateral_discrete_model(ctx.params, x, T)
        for name, g in (("scheduled", sched(x)), ("fixed", fixed), ("printed", printed(x))):
            rho[name].append(float(np.max(np.abs(S.frozen_eigenvalues(pl, g, K)))))
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.semilogx(w, rho["scheduled"], "b-", label="spline schedule")
    ax.semilogx(w, rho["fixed"], "r--", label=f"fixed gains designed at {W0:g} rad/s")
    ax.semilogx(w, rho["printed"], "m:", label="thesis's printed polynomials")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylim(0.97, 1.05)
    ax.set_xlabel("wheel speed Omega (rad/s)")
    ax.set_ylabel("closed-loop spectral radius max|z|")
    ax.set_title("Frozen-time stability of the discrete lateral loop over wheel speed")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)

    def edge(name: str, side: int) -> float:
        r = np.array(rho[name])
        bad = w[(r >= 1.0) & ((w < W0) if side < 0 else (w > W0))]
        if bad.size == 0:
            return float("nan")
        return float(bad.max() if side < 0 else bad.min())

    info = {
        "scheduled_max": max(rho["scheduled"]),
        "fixed_unstable_below": edge("fixed", -1),
        "fixed_unstable_above": edge("fixed", +1),
        "printed_unstable_above": edge("printed", +1),
    }
    return fig, info


def _convergence_series(
    cont: np.ndarray, Ts: np.ndarray, method1: Any, method2: Any
) -> dict[str, Any]:
    """Pole distance and spectral radius of both methods against T; real parts of
    method 2's poles matched to the continuous ones."""
    out: dict[str, Any] = {"e1": [], "e2": [], "r1": [], "r2": [], "re2": []}
    for T in Ts:
        z1 = method1(T)
        try:
            z2 = method2(T)
        except DesignError:  # no stabilising design at this T: leave a gap
            z2 = np.full(len(cont), np.nan, dtype=complex)
        for z, e, r in ((z1, "e1", "r1"), (z2, "e2", "r2")):
            sp = discrete.equivalent_continuous(z, T)
            out[r].append(float(np.max(np.abs(z))))
            out[e].append(_pole_distance(cont, sp) / float(np.max(np.abs(cont))))
        out["re2"].append(np.sort(_match(cont, discrete.equivalent_continuous(z2, T)).real))
    return out


def _fig_convergence(ctx: ReportContext) -> tuple[Any, dict[str, float]]:
    """3.12: closed-loop poles of both discrete methods mapped by log(z)/T against T,
    for the lateral loop (at the design wheel speed) and the longitudinal one."""
    lat = ctx.spec.lateral
    W = lat.wheel_speed
    Ts = np.unique(
        np.append(np.geomspace(1e-5, 0.25, 10 if ctx.quick else 45), ctx.spec.sample_period)
    )
    dl = design_lateral(ctx.params, lat)
    lat_plant = drop_turntable_mode(dl.plant)

    def lat1(T: float) -> np.ndarray:
        cl = close_loop(discrete.discretise(lat_plant, T), discrete.discretise(dl.compensator, T))
        return np.linalg.eigvals(np.asarray(cl.A))

    def lat2(T: float) -> np.ndarray:
        g = S.ScheduledGains.from_design(S.design_point(ctx.params, W, ctx.spec, T=T))
        return S.frozen_eigenvalues(S.lateral_discrete_model(ctx.params, W, T), g, lat.heading_gain)

    dg = design_longitudinal(ctx.params, ctx.spec.longitudinal)

    def lon1(T: float) -> np.ndarray:
        cl = close_loop(discrete.discretise(dg.plant, T), discrete.discretise(dg.compensator, T))
        return np.linalg.eigvals(np.asarray(cl.A))

    def lon2(T: float) -> np.ndarray:
        comp = discrete.discrete_longitudinal(ctx.params, ctx.spec.longitudinal, T).compensator
        cl = close_loop(discrete.discretise(dg.plant, T), comp)
        return np.linalg.eigvals(np.asarray(cl.A))

    rows = (
        (f"lateral loop, Omega = {W:g} rad/s", dl.closed_loop_poles, lat1, lat2),
        ("longitudinal loop", dg.closed_loop_poles, lon1, lon2),
    )
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    info: dict[str, float] = {}
    i0 = int(np.argmin(np.abs(Ts - ctx.spec.sample_period)))
    for (label, cont, m1, m2), (a1, a2), key in zip(rows, axes, ("lat", "lon"), strict=True):
        r = _convergence_series(cont, Ts, m1, m2)
        R = np.array(r["re2"])
        for i in range(R.shape[1]):
            a1.semilogx(
                Ts,
                R[:, i],
                "b.-",
                ms=3,
                lw=0.8,
                label="discrete redesign (method 2)" if i == 0 else None,
            )
        for c in np.sort(cont.real):
            a1.axhline(c, color="k", ls=":", lw=0.8)
        a1.set_xlabel("sample period T (s)")
        a1.set_ylabel("Re log(z)/T (1/s)")
        a1.set_title(f"{label}: poles mapped to the s-plane (dotted: continuous)", fontsize=10)
        a1.grid(alpha=0.3, which="both")
        a1.legend(fontsize=8)
        a2.loglog(Ts, r["e1"], "r.-", label="ZOH of the continuous compensator (method 1)")
        a2.loglog(Ts, r["e2"], "b.-", label="discrete LQG redesign, weights 3.12.2 (method 2)")
        for rr, col, name in ((r["r1"], "r", "method1"), (r["r2"], "b", "method2")):
            bad = Ts[np.array(rr) >= 1.0]
            if bad.size:
                a2.axvline(bad.min(), color=col, ls="--", lw=0.8)
            info[f"{key}_{name}_first_unstable_T"] = float(bad.min()) if bad.size else np.nan
        info[f"{key}_method1"] = r["e1"][i0]
        info[f"{key}_method2"] = r["e2"][i0]
        a2.axvline(ctx.spec.sample_period, color="k", lw=0.6)
        a2.set_xlabel("sample period T (s)  (dashed: first unstable T; solid: design T)")
        a2.set_ylabel("max |log(z)/T - s| / max|s|")
        a2.set_title(f"{label}: distance from the continuous closed loop", fontsize=10)
        a2.grid(alpha=0.3, which="both")
        a2.legend(fontsize=8)
    fig.suptitle("Section 3.12: discrete closed loops against the continuous ones as T varies")
    fig.tight_layout()
    info["T"] = float(Ts[i0])
    return fig, info


def _match(ref: np.ndarray, s: np.ndarray) -> np.ndarray:
    rem = list(s)
    out = []
    for r in ref:
        j = int(np.argmin([abs(r - x) if np.isfinite(x) else np.inf for x in rem]))
        out.append(rem.pop(j))
    return np.array(out)


def _pole_distance(ref: np.ndarray, s: np.ndarray) -> float:
    if not np.all(np.isfinite(s)):
        return float("nan")
    return float(np.max(np.abs(_match(ref, s) - ref)))


def _fig_step(ctx: ReportContext, sched: S.GainSchedule) -> tuple[Any, HeadingRun]:
    lat = ctx.spec.lateral
    ctrl = ScheduledController(sched, lat.heading_gain)
    run = simulate_heading(
        ctx.params,
        ctrl,
        wheel_speed=lat.wheel_speed,
        heading_command=1.0,
        duration=6.0 if ctx.quick else 12.0,
        T=sched.T,
    )
    ix = {n: states.LATERAL_HEADING_STATES.index(n) for n in states.LATERAL_HEADING_STATES}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    t = run.time
    a = axes[0, 0]
    for k, n in enumerate(("phi_dot", "phi", "psi_dot")):
        a.plot(t, run.estimates[:, k], label=f"{n}_hat")
    a.set_title("(a) Kalman filter estimates")
    a.set_ylabel("rad, rad/s")
    a = axes[0, 1]
    for n in ("phi_dot", "phi", "psi_dot"):
        a.plot(t, run.states[:, ix[n]], label=n)
    a.set_title("(b) plant states")
    a.set_ylabel("rad, rad/s")
    a = axes[1, 0]
    a.plot(t, run.states[:, ix["psi"]], label="heading psi (rad)")
    a.plot(t, run.states[:, ix["eta_dot"]], label="turntable rate eta_dot (rad/s)")
    a.plot(t, run.heading_command, "k:", label="command psi_c (rad)")
    a.set_title("(c) heading and turntable rate")
    a.set_xlabel("time (s)")
    a = axes[1, 1]
    a.step(t, run.torque, where="post", label="Gamma_t (motor side)")
    a.set_title("turntable motor torque, held over each 10 ms sample")
    a.set_ylabel("torque (N m)")
    a.set_xlabel("time (s)")
    for a in axes.ravel():
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(
        f"Figure 5.3.3: heading step with the scheduled discrete controller "
        f"({1 / sched.T:g} Hz, Omega = {lat.wheel_speed:g} rad/s, linear ZOH plant)"
    )
    fig.tight_layout()
    return fig, run


def _fig_ramp(ctx: ReportContext, sched: S.GainSchedule) -> tuple[Any, dict[str, Any]]:
    lat = ctx.spec.lateral
    W0 = lat.wheel_speed
    top = min(sched.domain[1], 20.0)
    dur = 50.0

    def speed(t: float) -> float:
        return W0 + (top - W0) * min(t / (0.8 * dur), 1.0)

    def command(t: float) -> float:
        return 0.5 if (t // 10) % 2 == 0 else -0.5

    runs = {}
    for name, g in (
        ("scheduled", sched),
        ("fixed", ScheduledController.fixed(S.design_point(ctx.params, W0, ctx.spec))),
    ):
        runs[name] = simulate_heading(
            ctx.params,
            ScheduledController(g, lat.heading_gain),
            wheel_speed=speed,
            heading_command=command,
            duration=dur,
            T=sched.T,
        )
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ip, ir = states.LATERAL_HEADING_STATES.index("psi"), states.LATERAL_HEADING_STATES.index("phi")
    r = runs["scheduled"]
    axes[0].plot(r.time, r.wheel_speed, "k-")
    axes[0].set_ylabel("wheel speed Omega (rad/s)")
    for name, st in (("scheduled", "b-"), ("fixed", "r--")):
        r = runs[name]
        lab = "scheduled" if name == "scheduled" else f"fixed gains ({W0:g} rad/s design)"
        if r.diverged:
            lab += f", |phi| > 0.5 rad at t = {r.time[-1]:.1f} s"
        axes[1].plot(r.time, r.states[:, ip], st, label=lab)
        axes[2].plot(r.time, r.states[:, ir], st, label=lab)
    axes[1].plot(runs["scheduled"].time, runs["scheduled"].heading_command, "k:", label="command")
    axes[1].set_ylabel("heading psi (rad)")
    axes[2].set_ylabel("roll phi (rad)")
    axes[2].set_xlabel("time (s)")
    for a in axes:
        a.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    axes[2].set_ylim(-0.6, 0.6)
    fig.suptitle(
        f"Wheel speed ramp {W0:g} to {top:g} rad/s with heading changes "
        "(linear-parameter-varying ZOH plant)"
    )
    fig.tight_layout()
    info = {
        name: {
            "diverged": r.diverged,
            "t_end": float(r.time[-1]),
            "W_end": float(r.wheel_speed[-1]),
            "max_roll": float(np.max(np.abs(r.states[:, ir]))),
        }
        for name, r in runs.items()
    }
    return fig, info


def _fig_ramp_nonlinear(ctx: ReportContext) -> tuple[Any, dict[str, Any]]:
    """The ``schedule-ramp`` scenario on the full nonlinear plant (and, outside quick
    mode, the thesis plant's outcomes for the caption)."""
    from unicyclist.report.scenario_figures import plot_ramp
    from unicyclist.studies import schedule_ramp as RS

    runs = RS.compare_ramp(ctx.params, ctx.spec, plant="full")
    fig = plot_ramp(runs, plant="full")
    out: dict[str, Any] = {"full": {g: o for g, (_, o) in runs.items()}}
    if not ctx.quick:
        out["thesis"] = {
            g: o for g, (_, o) in RS.compare_ramp(ctx.params, ctx.spec, plant="thesis").items()
        }
    return fig, out


# ----------------------------------------------------------------------- section


INITIAL_ROLL = 0.02
"""Initial roll (rad) unknown to the filters in the side-by-side heading step."""

READING_SPEEDS = (1.0, 2.0, 5.0, 10.0, 20.0)
"""Wheel speeds (rad/s) at which the two noise readings' filters are tabulated."""


def _readings(ctx: ReportContext, sched: S.GainSchedule) -> tuple[str, Any, dict[str, float]]:
    """The dual and thesis-literal filter weights side by side: gains, filter poles and
    the heading step of the two scheduled controllers."""
    lat = ctx.spec.lateral
    lit_sched = S.build_schedule(
        ctx.params,
        ctx.spec,
        lo=sched.domain[0],
        hi=sched.domain[1],
        grid=sched.knots,
        noise=LITERAL,
        check=False,
    )
    rows = []
    for w in READING_SPEEDS:
        if not sched.domain[0] <= w <= sched.domain[1]:
            continue
        d = S.design_point(ctx.params, w, ctx.spec)
        t = S.design_point(ctx.params, w, ctx.spec, noise=LITERAL)
        pd = np.sort_complex(d.kalman.continuous_poles)
        pt = np.sort_complex(t.kalman.continuous_poles)
        rows.append(
            f"<tr><td>{w:g}</td><td>{np.array2string(pd, precision=2)}</td>"
            f"<td>{np.array2string(pt, precision=2)}</td></tr>"
        )
    W0 = lat.wheel_speed
    hd = S.design_point(ctx.params, W0, ctx.spec).kalman.gain
    ht = S.design_point(ctx.params, W0, ctx.spec, noise=LITERAL).kalman.gain
    table = (
        "<h3>The two readings of the filter weights side by side</h3>"
        f"<p>Filter gain M at the design speed {W0:g} rad/s: dual reading "
        f"<code>{html.escape(np.array2string(hd, precision=4))}</code>, thesis-literal "
        f"<code>{html.escape(np.array2string(ht, precision=4))}</code>. The literal "
        "reading's sensor covariance has off-diagonal elements "
        f"{float(S.design_point(ctx.params, W0, ctx.spec, noise=LITERAL).kalman.noise.sensor[0, 1] / ctx.spec.sample_period):.4g}"
        " (per unit T), which couple the roll and yaw-rate corrections.</p>"
        "<table><tr><th>Omega (rad/s)</th><th>filter poles, dual (s-plane, 1/s)</th>"
        f"<th>filter poles, thesis-literal</th></tr>{''.join(rows)}</table>"
    )
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    ipsi = states.LATERAL_HEADING_STATES.index("psi")
    iphi = states.LATERAL_HEADING_STATES.index("phi")
    stats: dict[str, float] = {}
    duration = 6.0 if ctx.quick else 12.0
    speeds = [w for w in (W0, 5.0 * W0) if sched.domain[0] <= w <= sched.domain[1]]
    # the filters start at zero while the plant starts rolled: with perfect measurements
    # this initial estimation error is the only thing the two filters treat differently
    x0 = np.zeros(len(states.LATERAL_HEADING_STATES))
    x0[states.LATERAL_HEADING_STATES.index("phi")] = INITIAL_ROLL
    for r, w in enumerate(speeds):
        runs = {}
        for name, sc in (("dual", sched), ("thesis-literal", lit_sched)):
            ctrl = ScheduledController(sc, lat.heading_gain)
            runs[name] = simulate_heading(
                ctx.params,
                ctrl,
                wheel_speed=w,
                heading_command=1.0,
                duration=duration,
                T=sc.T,
                initial_state=x0.tolist(),
            )
        for name, run in runs.items():
            style = "-" if name == "dual" else "--"
            axes[r, 0].plot(run.time, run.states[:, ipsi], style, label=name)
            axes[r, 1].plot(run.time, run.states[:, iphi], style, label=name)
            axes[r, 2].step(run.time, run.torque, style, where="post", label=name)
        a, b = runs["dual"], runs["thesis-literal"]
        stats[f"heading_diff_{w:g}"] = float(np.max(np.abs(a.states[:, ipsi] - b.states[:, ipsi])))
        stats[f"roll_max_dual_{w:g}"] = float(np.max(np.abs(a.states[:, iphi])))
        stats[f"roll_max_literal_{w:g}"] = float(np.max(np.abs(b.states[:, iphi])))
        axes[r, 0].set_ylabel(f"Omega = {w:g} rad/s\nheading psi (rad)")
        axes[r, 1].set_ylabel("roll phi (rad)")
        axes[r, 2].set_ylabel("Gamma_t (N m)")
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    for a in axes.ravel():
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    if len(speeds) < 2:
        for a in axes[1]:
            a.set_visible(False)
    fig.suptitle(
        "Heading step of 1 rad from an initial roll unknown to the filters, scheduled "
        "discrete LQG: dual against thesis-literal filter weights (linear ZOH plant)"
    )
    fig.tight_layout()
    return table, fig, stats


def build(ctx: ReportContext) -> Section:
    T = ctx.spec.sample_period
    sched = S.build_schedule(ctx.params, ctx.spec, lo=0.5, hi=20.0, points=16 if ctx.quick else 40)
    acc = sched.accuracy
    assert acc is not None
    fits = polynomial_fits(ctx.params, ctx.spec, "filter")
    lit = polynomial_fits(ctx.params, ctx.spec, "filter", LITERAL)
    sec = Section(
        id="chapter5",
        title="Sections 3.12, 4.10 and chapter 5: discrete controller and gain schedule",
        intro=_intro(T),
        comparisons=comparisons(ctx.params, ctx.spec, quick=ctx.quick),
    )
    sec.blocks.append(_fit_table(fits, lit))
    sec.blocks.append(_schedule_block(sched))
    _add_figures(ctx, sec, sched, fits)
    return sec


def _intro(T: float) -> str:
    """The section's introduction: the discrete design, the filter form, the fit grid."""
    return (
        "<p>The digital lateral controller runs at "
        f"{1 / T:g} Hz (T = {T:g} s). Its LQ and Kalman gains are designed on the exact "
        "zero-order-hold plant with the weights of 3.12.2, Q<sub>dt</sub> = Q T, "
        "R<sub>dt</sub> = (R + B'QB T<sup>2</sup>/3) T, and for the filter "
        "Xi<sub>dt</sub> = Xi T (through Gamma) and V<sub>dt</sub> = (V + C B Xi B' C' "
        "T<sup>2</sup>/3) T. The printed filter term B'XiB does not conform (B is 3 x 1, "
        "Xi 1 x 1); its dual C B Xi B' C' is used. Because the stationary gain depends only "
        "on the ratio of process to sensor covariance, Gamma Xi T Gamma' / (V T) matches the "
        "exact sampled ratio B Xi B' T / (V / T) to leading order in T.</p>"
        "<p><b>Kalman gain form.</b> The scheduled h1..h9 are the <b>filter</b> "
        "(current-estimate) gain M: x[k|k] = x[k|k-1] + M (y[k] - x[k|k-1]), then "
        "x[k+1|k] = Phi x[k|k] + Gamma u[k]; u[k] uses x[k|k]. The <b>predictor</b> gain is "
        "L = Phi M (python-control's <code>dlqe</code> returns L; MATLAB's returns M). "
        "Both are available (<code>--form predictor</code>).</p>"
        "<p><b>Which filter weights the thesis used.</b> Its h1..h9 match neither form with "
        "the dual weights above. They are reproduced, h1-h5 and h7-h9 to the last printed "
        "digit, by reading 3.12.2 literally: for the single input, B'XiB is the scalar "
        "Xi B'B (about 8975 here), and added to V the way an array language adds a scalar "
        "to a matrix it lands on <i>every</i> element, V<sub>dt</sub> = (V + Xi B'B "
        "T<sup>2</sup>/3 &middot; 1 1') T, with the filter gain M fitted on the grid below. "
        "What gives it away: at Omega &rarr; 0 roll and yaw decouple (the couplings A(1,3), "
        "A(3,1) are proportional to Omega), so with independent sensor noises the cross gains "
        "h3, h7, h8 must vanish there; the printed h8(0) = -0.050 needs correlated sensor "
        "noise, which is exactly what the broadcast scalar makes. The h rows below are "
        'judged on this reading (<code>noise="thesis-literal"</code> in '
        "<code>design_point</code>, <code>fit_polynomials</code>, <code>build_schedule</code>). "
        "It is not a physical noise model (it correlates independent sensors and is "
        "undefined for several inputs), so the project's designs keep the dual reading; "
        "the two are compared side by side at the end of this section.</p>"
        "<p><b>The fit grid.</b> 5.3 does not give its grid. Fitting exact designs at "
        "Omega = 1, 2, ..., 20 rad/s reproduces all 22 printed g1, g2 coefficients to within "
        "one unit of the last printed digit, and the 5.2.2 slopes to all five digits, so "
        "that is taken as the thesis's grid. The printed polynomials then go wrong beyond "
        "about 5 rad/s only because their coefficients are rounded to 3-4 digits: a 9th-"
        "order polynomial in Omega multiplies the rounding of c<sub>9</sub> by "
        "Omega<sup>9</sup>. Values are therefore compared at 1-4 rad/s, with the tolerance "
        "that this rounding allows there, and the coefficients are compared too.</p>"
    )


def _fit_table(fits: dict[str, Any], lit: dict[str, Any]) -> str:
    """The fitted gain polynomials beside the printed ones, as an HTML table."""
    rows = "".join(
        f"<tr><td>{k}</td><td>{html.escape(str(lookup(f'schedule.{k}')))}</td>"
        f"<td>{np.array2string((fits if k[0] == 'g' else lit)[k].coefficients, precision=4)}"
        f"</td><td>{(fits if k[0] == 'g' else lit)[k].residual_max:.2g}</td></tr>"
        for k in GAINS
    )
    return (
        "<h3>Fitted gain polynomials beside the printed ones (filter form, grid 1-20 rad/s; "
        "h1..h9 with the thesis-literal noise reading)</h3><table><tr><th>gain</th>"
        "<th>thesis (highest power first)</th><th>fitted</th>"
        f"<th>largest residual on the grid</th></tr>{rows}</table>"
    )


def _schedule_block(sched: Any) -> str:
    """The wide-range spline schedule and its accuracy, as HTML."""
    acc = sched.accuracy
    worst = sorted(((v, k) for k, v in acc.max_rel_error.items() if k[0] in "gh"), reverse=True)
    return (
        "<h3>A schedule for the whole range: cubic spline in ln(Omega)</h3>"
        "<p>The roll gains behave like c/Omega (the turntable reaches roll only through "
        "the gyroscopic coupling, proportional to Omega), which no polynomial in Omega "
        "follows over a wide range. In x = ln(Omega) the gains are c e<sup>-x</sup> and the "
        "model elements a + b e<sup>x</sup>: smooth and slowly varying, so a not-a-knot "
        "cubic spline in x through exact designs on a geometric grid is accurate with few "
        "knots, cheap to evaluate (one logarithm, a bisection, a cubic per element) and "
        "easy to put in firmware (the <code>unicyclist schedule --out</code> tables). Outside "
        "its domain it refuses by default (or clamps, on request). Omega = 0 cannot be a "
        "knot: roll is uncontrollable there and no stabilising design exists.</p>"
        f"<p>Domain {sched.domain[0]:g}-{sched.domain[1]:g} rad/s, {len(sched.knots)} knots. "
        f"Largest error against exact designs at {len(acc.check_points)} points between the "
        f"knots (1/4, 1/2, 3/4 of each interval in ln Omega): <b>"
        f"{acc.worst_gain_rel_error:.2g}</b> of each gain's largest magnitude over the gains "
        f"(worst: {', '.join(f'{k} {v:.2g}' for v, k in worst[:3])}), "
        f"<b>{acc.worst_model_rel_error:.2g}</b> of the matrix's largest element for Phi and "
        "Gamma.</p>"
    )


def _add_figures(ctx: ReportContext, sec: Section, sched: Any, fits: dict[str, Any]) -> None:
    """The section's figures (and the closed-loop readings table) appended to ``sec``."""
    figs = sec.figures
    figs.append(
        ctx.savefig(
            _fig_model(ctx),
            "fig-5.2.2",
            "Section 5.2.2",
            "Exact zero-order-hold elements against the thesis's fits.",
        )
    )
    figs.append(
        ctx.savefig(
            _fig_531(ctx),
            "fig-5.3.1",
            "Figure 5.3.1",
            "Least-squares fits of g1 over the 1-20 rad/s grid; the thesis's "
            "printed polynomial leaves the data beyond about 5 rad/s because "
            "of coefficient rounding.",
        )
    )
    figs.append(
        ctx.savefig(
            _fig_wide(ctx, sched, fits),
            "fig-5-wide-schedule",
            "Schedule representations over the wide range",
            "Top: gains; bottom: error relative to each gain's largest magnitude (log scale).",
        )
    )
    fig, stab = _fig_stability(ctx, sched)
    figs.append(
        ctx.savefig(
            fig,
            "fig-5-stability",
            "Frozen-time closed-loop stability",
            f"Scheduled: largest |z| = {stab['scheduled_max']:.5f} over the "
            "domain (turntable-rate mode at z = 1 excluded: nothing can move "
            f"it). Fixed {ctx.spec.lateral.wheel_speed:g} rad/s design: "
            f"unstable below {stab['fixed_unstable_below']:.3g} and above "
            f"{stab['fixed_unstable_above']:.3g} rad/s. Printed thesis "
            f"polynomials: unstable above {stab['printed_unstable_above']:.3g} "
            "rad/s.",
        )
    )
    fig, conv = _fig_convergence(ctx)
    figs.append(
        ctx.savefig(
            fig,
            "fig-3.12-convergence",
            "Section 3.12: discrete against continuous closed loops",
            f"At T = {conv['T']:.3g} s the redesigned loops (method 2) are "
            f"within {conv['lat_method2']:.1%} (lateral) and "
            f"{conv['lon_method2']:.1%} (longitudinal) of the largest "
            "continuous pole; the zero-order-hold compensators (method 1) "
            f"{conv['lat_method1']:.0%} and {conv['lon_method1']:.0%}: they "
            "lose the fast filter poles first, and in the longitudinal loop, with "
            "its three real poles close together, they approach "
            "the continuous loop only below T = 1e-4 s. First unstable T, "
            "method 1 / "
            f"2: lateral {conv['lat_method1_first_unstable_T']:.3g} / "
            f"{conv['lat_method2_first_unstable_T']:.3g} s, longitudinal "
            f"{conv['lon_method1_first_unstable_T']:.3g} / "
            f"{conv['lon_method2_first_unstable_T']:.3g} s (nan: stable over "
            "the range).",
        )
    )
    _add_run_figures(ctx, sec, sched)


def _add_run_figures(ctx: ReportContext, sec: Section, sched: Any) -> None:
    """The closed-loop runs: the heading step, the filter readings, the speed ramps."""
    figs = sec.figures
    fig, run = _fig_step(ctx, sched)
    ipsi = states.LATERAL_HEADING_STATES.index("psi")
    figs.append(
        ctx.savefig(
            fig,
            "fig-5.3.3",
            "Figure 5.3.3",
            f"Heading after {run.time[-1]:g} s: {run.states[-1, ipsi]:.4f} rad "
            f"(command 1 rad); largest motor torque "
            f"{np.max(np.abs(run.torque)):.3f} N m; the steady turntable "
            "rate is the uncontrolled turntable mode (4.8.2.5b).",
        )
    )
    table, fig, rd = _readings(ctx, sched)
    sec.blocks.append(table)
    diffs = ", ".join(
        f"{v:.2g} rad at Omega = {k.split('_')[-1]} rad/s"
        for k, v in rd.items()
        if k.startswith("heading_diff")
    )
    figs.append(
        ctx.savefig(
            fig,
            "fig-5-noise-readings",
            "Dual against thesis-literal filter weights in the closed loop",
            f"Heading step of 1 rad from an initial roll of {INITIAL_ROLL:g} "
            "rad that neither filter knows (perfect measurements: the initial "
            "estimation error is the only thing the filters treat differently). "
            f"Largest heading difference between the two controllers: {diffs}. "
            "Largest roll, dual / literal: "
            + "; ".join(
                f"{rd['roll_max_dual_' + w]:.3g} / "
                f"{rd['roll_max_literal_' + w]:.3g} rad at {w} rad/s"
                for w in [k.split("_")[-1] for k in rd if k.startswith("heading_diff")]
            )
            + ".",
        )
    )
    fig, ramp = _fig_ramp(ctx, sched)
    f = ramp["fixed"]
    figs.append(
        ctx.savefig(
            fig,
            "fig-5-ramp",
            "Scheduled against fixed gains on a speed ramp",
            "Scheduled: largest roll "
            f"{ramp['scheduled']['max_roll']:.3f} rad, "
            f"{'diverged' if ramp['scheduled']['diverged'] else 'holds'}. "
            "Fixed: "
            + (
                f"diverges at t = {f['t_end']:.1f} s, Omega = {f['W_end']:.1f} rad/s."
                if f["diverged"]
                else "holds."
            ),
        )
    )
    from unicyclist.studies.schedule_ramp import describe_outcome

    fig, nl = _fig_ramp_nonlinear(ctx)
    cap = " ".join(
        f"{plant.capitalize()} plant: scheduled {describe_outcome(o['scheduled'])}; fixed "
        f"{describe_outcome(o['fixed'])}."
        for plant, o in nl.items()
    )
    figs.append(
        ctx.savefig(
            fig,
            "fig-5-ramp-nonlinear",
            "Scheduled against fixed gains on a speed ramp, nonlinear plant",
            "The same discrete lateral LQG looking its gains up at the "
            "measured wheel speed, or frozen at the design speed, with the "
            "longitudinal LQG riding the commanded ramp (scenario "
            "schedule-ramp). " + cap,
        )
    )
