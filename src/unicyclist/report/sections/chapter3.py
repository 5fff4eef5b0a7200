"""Report section: chapter 3, the longitudinal model and controller."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from unicyclist import analysis
from unicyclist.design.longitudinal import design_longitudinal, design_ltr
from unicyclist.report import plots
from unicyclist.report.build import ReportContext, Section
from unicyclist.verify.chapter3 import comparisons
from unicyclist.verify.reference import lookup

__all__ = ["build"]


def build(ctx: ReportContext) -> Section:
    d = design_longitudinal(ctx.params, ctx.spec.longitudinal)
    sec = Section(
        id="chapter3",
        title="Chapter 3: longitudinal dynamics and controller",
        intro="<p>Decoupled pitch and wheel-speed model (3.2), its modes and zeros, the "
        "reduced-order LQR and Kalman filter of the inner loop, the lag-compensated "
        "positive-feedback wheel-speed loop, and the LQG/LTR design that 3.1 rejects.</p>",
        comparisons=comparisons(ctx.params, ctx.spec, quick=ctx.quick),
    )
    ltr = design_ltr(ctx.params)
    _inner_loop_figures(ctx, sec, d, ltr)
    S, T = _wheel_speed_loop_figures(ctx, sec, d, ltr)
    _filter_figures(ctx, sec, d, S, T)
    sec.blocks.append(state_space_block("3.11: compensator state-space form", d.compensator))
    return sec


def _inner_loop_figures(ctx: ReportContext, sec: Section, d: Any, ltr: Any) -> None:
    """3.1.1: the rejected LQG/LTR design; 3.5.2.1: the inner loop's LQR poles."""
    figs = sec.figures
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [ltr.closed_loop],
                ["LQG/LTR, tachometer only"],
                "Figure 3.1.1a: LQG/LTR closed loop Omega/Omega_c",
                lo=1e-2,
                hi=1e2,
            ),
            "fig-3.1.1a",
            "Figure 3.1.1a",
            "Closed loop of the square LQG/LTR design with the wheel tachometer as the only "
            "sensor (target filter loop Xi = V = 1, recovery weight 1e-6; the thesis states "
            "no weights). The non-minimum-phase zero at +3.23 rad/s spoils the recovery.",
        )
    )
    figs.append(
        ctx.savefig(
            plots.step(
                ltr.closed_loop,
                "Figure 3.1.1b: LQG/LTR wheel-speed step response",
                duration=8.0,
                ylabel="Omega (rad/s) per rad/s commanded",
            ),
            "fig-3.1.1b",
            "Figure 3.1.1b",
            "Step in commanded wheel speed: large undershoot.",
        )
    )
    red_es = np.linalg.eigvals(np.asarray(d.reduced_plant.A))
    figs.append(
        ctx.savefig(
            plots.pole_zero_map(
                [
                    (red_es, "x", "open-loop poles [theta_dot, theta]"),
                    (d.lqr.poles, "s", "LQR closed-loop poles"),
                ],
                "Figure 3.5.2.1: s-plane, reduced longitudinal plant",
            ),
            "fig-3.5.2.1",
            "Figure 3.5.2.1",
            "The expensive-control LQR mirrors the unstable pitch pole about the imaginary axis.",
        )
    )


def _wheel_speed_loop_figures(
    ctx: ReportContext, sec: Section, d: Any, ltr: Any
) -> tuple[control.StateSpace, control.StateSpace]:
    """3.6: the wheel-speed loop with and without the lag network; returns S and T."""
    figs = sec.figures
    L0 = d.uncompensated_loop
    figs.append(
        ctx.savefig(
            plots.bode(
                [L0],
                ["Omega/Gamma, LQR inner loop closed"],
                "Figure 3.6.1: open wheel-speed loop (phase shifted by 180 deg)",
                phase_offset_deg=180.0,
            ),
            "fig-3.6.1",
            "Figure 3.6.1",
            "The non-minimum-phase and minimum-phase zeros at +-3.23 rad/s cancel in phase.",
        )
    )
    k_un = float(lookup("longitudinal.uncompensated_loop.gain"))
    figs.append(
        ctx.savefig(
            plots.root_locus(
                L0,
                np.linspace(0, -0.6, 600),
                "Figure 3.6.2: negative-gain root locus, wheel-speed loop",
                marks=[(k_un, f"k = {k_un:g}")],
                xlim=(-12, 10),
                ylim=(-10, 10),
            ),
            "fig-3.6.2",
            "Figure 3.6.2",
            "Without the lag network.",
        )
    )
    lagged = control.series(d.lag, L0)
    lag_ss = control.ss(lagged)
    k0 = d.outer_gain
    figs.append(
        ctx.savefig(
            plots.root_locus(
                lag_ss,
                np.linspace(0, 2.5 * k0, 600),
                "Figure 3.6.3: root locus with the lag network K1(s)",
                marks=[(k0, f"K0 = {k0:g}")],
                xlim=(-12, 10),
                ylim=(-10, 10),
            ),
            "fig-3.6.3",
            "Figure 3.6.3",
            "The lag network improves the dominant pair.",
        )
    )
    Lc = d.compensated_loop
    figs.append(
        ctx.savefig(
            plots.bode(
                [Lc],
                ["K0 K1(s) Omega/Gamma"],
                "Figure 3.6.4: lag-compensated loop",
                mark_crossover=True,
                phase_offset_deg=0.0,
            ),
            "fig-3.6.4",
            "Figure 3.6.4",
            "Loop transfer function of the wheel-speed loop.",
        )
    )
    S = control.feedback(control.ss([], [], [], [[1.0]]), Lc)
    T = control.feedback(Lc, 1.0)
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [S],
                ["sensitivity 1/(1+L)"],
                "Figure 3.6.5: wheel-speed loop sensitivity",
                hline_db=0.0,
                lo=1e-2,
                hi=1e3,
            ),
            "fig-3.6.5",
            "Figure 3.6.5",
            "|S| > 1 (above 0 dB) means amplified disturbances.",
        )
    )
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [T, ltr.closed_loop],
                ["lag-compensated design", "LQG/LTR (3.1.1)"],
                "Figure 3.6.6: closed wheel-speed loop Omega/Omega_c",
            ),
            "fig-3.6.6",
            "Figure 3.6.6",
            "Compare with figure 3.1.1.",
        )
    )
    return S, T


def _filter_figures(
    ctx: ReportContext, sec: Section, d: Any, S: control.StateSpace, T: control.StateSpace
) -> None:
    """3.8: the same loop with the Kalman filter in the inner loop."""
    figs = sec.figures
    # 3.8: with the Kalman filter in the inner loop
    cl = analysis.siso_system(d.closed_loop, "Omega_c", "Omega")
    figs.append(
        ctx.savefig(
            plots.bode(
                [T, cl],
                ["without filter (3.6)", "with LQG inner loop (3.8)"],
                "Figure 3.8.2: Omega/Omega_c with and without the Kalman filter",
            ),
            "fig-3.8.2",
            "Figure 3.8.2",
            "The two curves coincide: the filter modes cancel in the outer loop (appendix 2).",
        )
    )
    S_lqg = control.ss([], [], [], [[1.0]]) - cl
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [S, S_lqg],
                ["without filter (3.6.5)", "with LQG inner loop"],
                "Figure 3.8.3a: wheel-speed loop sensitivity, LQG inner loop closed",
                hline_db=0.0,
                lo=1e-2,
                hi=1e3,
            ),
            "fig-3.8.3a",
            "Figure 3.8.3a",
            "S = 1 - T; identical with and without the filter.",
        )
    )
    figs.append(
        ctx.savefig(
            plots.magnitude(
                [T, cl],
                ["without filter (3.6.6)", "with LQG inner loop"],
                "Figure 3.8.3b: closed wheel-speed loop, LQG inner loop closed",
            ),
            "fig-3.8.3b",
            "Figure 3.8.3b",
            "Omega/Omega_c.",
        )
    )


def state_space_block(title: str, sys: control.StateSpace) -> str:
    """HTML tables of A, B, C, D with the signal names as row and column labels."""

    def table(name: str, m: np.ndarray, rows: list[str], cols: list[str]) -> str:
        head = "".join(f"<th>{c}</th>" for c in cols)
        body = "".join(
            f"<tr><th>{r}</th>" + "".join(f"<td>{v:.5g}</td>" for v in row) + "</tr>"
            for r, row in zip(rows, m, strict=True)
        )
        return f"<p><b>{name}</b></p><table><tr><th></th>{head}</tr>{body}</table>"

    st, ins, outs = list(sys.state_labels), list(sys.input_labels), list(sys.output_labels)
    return (
        f"<h3>{title}</h3><p>States {', '.join(st)}; inputs {', '.join(ins)}; "
        f"output {', '.join(outs)}. The loops are closed by connecting the inputs to the "
        "plant's sensors and the output to its motor.</p>"
        + table("A_k", np.asarray(sys.A), [f"d{s}/dt" for s in st], st)
        + table("B_k", np.asarray(sys.B), [f"d{s}/dt" for s in st], ins)
        + table("C_k", np.asarray(sys.C), outs, st)
        + table("D_k", np.asarray(sys.D), outs, ins)
    )
