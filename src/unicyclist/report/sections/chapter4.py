"""Report section: chapter 4, the lateral model and controller."""

from __future__ import annotations

from typing import Any

import control
import matplotlib.pyplot as plt
import numpy as np

from unicyclist import analysis, linear
from unicyclist.design.lateral import design_lateral
from unicyclist.report import plots
from unicyclist.report.build import ReportContext, Section
from unicyclist.report.sections.chapter3 import state_space_block
from unicyclist.verify.chapter4 import comparisons, controllability_demo

__all__ = ["build"]


def build(ctx: ReportContext) -> Section:
    spec = ctx.spec.lateral
    d = design_lateral(ctx.params, spec)
    demo = controllability_demo(ctx.params, ctx.spec)
    pbh_rows = "".join(
        f"<tr><td>{m.eigenvalue.real:+.4f}</td><td>{m.multiplicity}</td>"
        f"<td>{m.geometric_multiplicity}</td><td>{m.naive_input_coupling:.3g}</td>"
        f"<td>{m.rank}</td><td>{'yes' if m.controllable else 'no'}</td></tr>"
        for m in demo["pbh_without_friction"]  # type: ignore[attr-defined]
    )
    sec = Section(
        id="chapter4",
        title="Chapter 4: lateral dynamics and controller",
        intro="<p>Decoupled roll, yaw and turntable model (4.2) at the design wheel speed, "
        "its controllability, modes, transfer functions and root locus over wheel speed, the "
        "reduced-order LQG inner loop and the positive-feedback heading loop.</p>",
        comparisons=comparisons(ctx.params, ctx.spec, quick=ctx.quick),
    )
    sec.blocks.append(
        "<h3>4.3.2: why the modal test misleads without friction</h3>"
        f"<p>Without yaw friction the naive modal test (non-zero |w<sub>i</sub><sup>T</sup>B| "
        f"for every left eigenvector from the eigen-solver) reports <b>controllable = "
        f"{demo['naive_modal_says_controllable']}</b>, while the rank of the controllability "
        f"matrix is <b>{demo['rank_without_friction']}</b> of 4. The eigenvalue 0 is double "
        "with two independent eigenvectors (yaw and turntable rates); a single input can "
        "steer only one direction of that plane. The Popov-Belevitch-Hautus test "
        "rank [&lambda;I - A, B] per distinct eigenvalue gets it right:</p>"
        "<table><tr><th>eigenvalue</th><th>algebraic mult.</th><th>geometric mult.</th>"
        "<th>naive min |w'B|</th><th>rank [&lambda;I-A, B]</th><th>controllable</th></tr>"
        f"{pbh_rows}</table>"
        f"<p>With the viscous friction f_psi = {ctx.params.f_psi:g} N m s/rad the rank is "
        f"{demo['rank_with_friction']}.</p>"
    )
    figs = sec.figures
    Wc = analysis.roll_critical_speed(ctx.params)
    Ws = _self_stable_speed(ctx, Wc)
    speeds = np.linspace(0.0, 1.6 * Wc, 25 if ctx.quick else 161)
    figs.append(
        ctx.savefig(
            _wheel_speed_locus(ctx, speeds, Wc),
            "fig-4.5.1",
            "Figure 4.5.1",
            "Open-loop lateral poles as the wheel speed rises; the roll pair "
            "meets and leaves the real axis, the gyroscopic effect. Red: the "
            f"poles at the closed-form critical speed {Wc:.2f} rad/s "
            f"({Wc * ctx.params.r_w:.2f} m/s), where the frictionless roll "
            "modes become neutrally stable (see appendix 1). With the viscous "
            "yaw friction a slow real root is still unstable there"
            + (
                f"; it crosses into the left half plane at {Ws:.2f} rad/s."
                if np.isfinite(Ws)
                else " and stays so (ever slower) at every higher wheel speed "
                f"checked, up to {100 * Wc:.0f} rad/s: viscous yaw friction "
                "defeats the gyroscopic stabilisation."
            ),
        )
    )
    _loop_figures(ctx, sec, d)
    sec.blocks.append(state_space_block("4.9: compensator state-space form", d.compensator))
    return sec


def _loop_figures(ctx: ReportContext, sec: Section, d: Any) -> None:
    """4.8: the inner yaw-rate loop with LQR and LQG, and the heading loop."""
    figs = sec.figures
    Li = analysis.siso_system(d.inner_loop_lqr, "u", "psi_dot")
    Lg = analysis.siso_system(d.inner_loop_lqg, "u", "psi_dot")
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [Li],
                ["psi_dot/u, LQR closed"],
                "Figure 4.7.2.1.2: inner LQR loop, turntable torque to yaw rate",
            ),
            "fig-4.7.2.1.2",
            "Figure 4.7.2.1.2",
            "About 20 dB at low frequency (dc gain -10).",
        )
    )
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [Li, Lg],
                ["LQR inner loop", "LQG inner loop (with Kalman filter)"],
                "Figure 4.8.1.2: inner LQG loop, turntable torque to yaw rate",
            ),
            "fig-4.8.1.2",
            "Figure 4.8.1.2",
            "The curves coincide: the filter cancels.",
        )
    )
    H = d.heading_loop
    figs.append(
        ctx.savefig(
            plots.bode(
                [H], ["-K_psi psi/u"], "Figure 4.8.2.2: open heading loop", mark_crossover=True
            ),
            "fig-4.8.2.2",
            "Figure 4.8.2.2",
            "Loop transfer function of the heading loop.",
        )
    )
    Hu = control.ss(H.A, np.asarray(H.B) / d.heading_gain, H.C, H.D)
    Hu_min = analysis.siso_tf(Hu).to_tf()
    figs.append(
        ctx.savefig(
            plots.root_locus(
                control.ss(Hu_min),
                np.linspace(0, 4 * d.heading_gain, 600),
                "Figure 4.8.2.3: heading-loop root locus (negative gain)",
                marks=[(d.heading_gain, f"K_psi = {d.heading_gain:g}")],
                xlim=(-12, 5),
                ylim=(-6, 6),
            ),
            "fig-4.8.2.3",
            "Figure 4.8.2.3",
            "Filter and turntable modes, which the heading loop cannot move, are removed.",
        )
    )
    T = control.feedback(H, 1.0)
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [T], ["psi/psi_c"], "Figure 4.8.2.4: closed heading loop", hline_db=-3.0
            ),
            "fig-4.8.2.4",
            "Figure 4.8.2.4",
            f"-3 dB bandwidth {analysis.bandwidth(T):.2f} rad/s.",
        )
    )


def _self_stable_speed(ctx: ReportContext, critical: float) -> float:
    """Lowest wheel speed above which the lateral model (with its friction) has no
    unstable pole, by bisection between the critical speed and a stable speed."""

    def growth(w: float) -> float:
        ev = np.linalg.eigvals(np.asarray(linear.lateral(ctx.params, w).A))
        ev = ev[np.abs(ev) > 1e-9]  # the turntable integrator sits at 0
        return float(ev.real.max())

    lo, hi = critical, critical
    while growth(hi) >= 0 and hi < 100 * critical:
        hi *= 1.25
    if growth(hi) >= 0:
        return float("nan")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if growth(mid) >= 0 else (lo, mid)
    return hi


def _wheel_speed_locus(ctx: ReportContext, speeds: np.ndarray, critical: float) -> Any:
    vals = np.array(
        [np.linalg.eigvals(np.asarray(linear.lateral(ctx.params, w).A)) for w in speeds]
    )
    fig, ax = plt.subplots(figsize=(7, 5))
    sc = None
    for j in range(vals.shape[1]):
        sc = ax.scatter(vals[:, j].real, vals[:, j].imag, c=speeds, cmap="viridis", s=12)
    pc = np.linalg.eigvals(np.asarray(linear.lateral(ctx.params, critical).A))
    ax.plot(
        pc.real, pc.imag, "rx", ms=10, mew=2, label=f"Omega_o = {critical:.2f} rad/s (critical)"
    )
    ax.legend(fontsize=8, loc="upper left")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="wheel speed Omega_o (rad/s)")
    ax.set_xlabel("real part (rad/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.set_title("Figure 4.5.1: open-loop lateral poles against wheel speed")
    fig.tight_layout()
    return fig
