"""Report section: chapter 3, the longitudinal model and controller."""

from __future__ import annotations

import control
import numpy as np

from unicyclist import analysis
from unicyclist.design.longitudinal import LongitudinalDesign, design_longitudinal, design_ltr
from unicyclist.report import plots
from unicyclist.report.build import ReportContext, Section
from unicyclist.report.reference import lookup
from unicyclist.report.values import Comparison, compare, compare_set

__all__ = ["build", "comparisons"]


def _up_to_sign(published: list[float], computed: np.ndarray) -> np.ndarray:
    v = np.real(computed)
    return -v if np.dot(v, published) < 0 else v


def _damping(p: complex) -> float:
    return float(-p.real / abs(p))


def comparisons(ctx: ReportContext) -> list[Comparison]:
    """Every chapter 3 number of the reference table beside the computed one."""
    d = design_longitudinal(ctx.params, ctx.spec.longitudinal)
    A, B = np.asarray(d.plant.A), np.asarray(d.plant.B).ravel()
    ref = lookup("longitudinal")
    out: list[Comparison] = []
    m = ref["model"]
    out.append(compare("longitudinal.model.A", "3.2", "A", m["A"], A, m["tol"]))
    out.append(compare("longitudinal.model.B", "3.2", "B", m["B"], B, m["tol"]))

    ol = ref["open_loop"]
    es = analysis.eigenstructure(d.plant)
    out.append(
        compare_set("longitudinal.open_loop.eigenvalues", "3.3", "open-loop eigenvalues",
                    ol["eigenvalues"], es.values, ol["tol"])
    )  # fmt: skip
    lam = float(np.max(es.values.real))
    for key, val in (("eigenvector_unstable", lam), ("eigenvector_stable", -lam)):
        v = _up_to_sign(ol[key], es.vector_for(val))
        out.append(
            compare(f"longitudinal.open_loop.{key}", "3.3",
                    f"unit eigenvector for {val:+.4f}", ol[key], v, ol["eigenvector_tol"],
                    note="Compared up to sign.")
        )  # fmt: skip

    tz = ref["transmission_zeros"]
    z = analysis.transmission_zeros(d.plant, ["Gamma_w"], ["Omega"])
    out.append(
        compare_set("longitudinal.transmission_zeros.zeros", "3.4",
                    "zeros of Omega/Gamma_w", tz["zeros"], z, tz["tol"])
    )  # fmt: skip
    zr = analysis.transmission_zeros(d.reduced_plant)
    out.append(
        compare("longitudinal.transmission_zeros.reduced_order_zeros", "3.4",
                "zeros of [theta_dot, theta]/Gamma_w (count)",
                len(tz["reduced_order_zeros"]), len(zr), 0.0,
                note="A non-square system has no transmission zeros in general.")
    )  # fmt: skip

    lq = ref["lqr"]
    out.append(compare("longitudinal.lqr.gain", "3.5.2", "LQR gain g_lr", lq["gain"],
                       d.lqr.gain.ravel(), lq["gain_tol"]))  # fmt: skip
    out.append(compare_set("longitudinal.lqr.poles", "3.5.2", "LQR closed-loop poles",
                           lq["poles"], d.lqr.poles, lq["poles_tol"]))  # fmt: skip

    lag = ref["lag"]
    b0, b1 = ctx.spec.longitudinal.lag_numerator
    a0, a1 = ctx.spec.longitudinal.lag_denominator
    zero, pole = b1 / b0, a1 / a0
    w_max = float(np.sqrt(zero * pole))  # frequency of extreme phase: sqrt(z p)
    ph = float(np.degrees(np.angle(np.squeeze(d.lag(1j * w_max)))))
    out.append(compare("longitudinal.lag.max_phase_lag_deg", "3.6", "maximum phase lag (deg)",
                       lag["max_phase_lag_deg"], -ph, lag["max_phase_lag_deg_tol"]))  # fmt: skip
    out.append(compare("longitudinal.lag.max_phase_lag_frequency", "3.6",
                       "frequency of maximum phase lag (rad/s)",
                       lag["max_phase_lag_frequency"], w_max,
                       lag["max_phase_lag_frequency_tol"]))  # fmt: skip

    un = ref["uncompensated_loop"]
    p_un = analysis.root_locus(d.uncompensated_loop, [un["gain"]])[0]
    osc = p_un[np.argmax(np.abs(p_un.imag))]
    real = p_un[np.argmin(np.abs(p_un))]
    note_plot = "Read off the root locus of figure 3.6.2 at k = -0.13."
    out.append(compare("longitudinal.uncompensated_loop.oscillatory_damping", "3.6",
                       "damping of the oscillatory pair at k = -0.13",
                       un["oscillatory_damping"], _damping(complex(osc)),
                       un["oscillatory_damping_tol"], read_off_plot=True,
                       plot_tolerance=0.05, note=note_plot))  # fmt: skip
    out.append(compare("longitudinal.uncompensated_loop.real_pole", "3.6",
                       "real pole at k = -0.13", un["real_pole"], float(real.real),
                       un["real_pole_tol"], read_off_plot=True, plot_tolerance=0.2,
                       note=note_plot))  # fmt: skip

    olp = ref["outer_loop"]
    out.append(compare_set("longitudinal.outer_loop.closed_loop_poles", "3.6",
                           "closed-loop poles with K0 (no filter)", olp["closed_loop_poles"],
                           d.outer_loop_poles, olp["closed_loop_poles_tol"],
                           note="3.6 prints -4.7 and -2 +- j1.04; 3.9 prints -4.73 and "
                           "-2.04 +- j1.04.")
               )  # fmt: skip
    cpx = [p for p in d.outer_loop_poles if p.imag > 1e-9]
    dom = complex(min(cpx, key=abs)) if cpx else complex("nan")
    out.append(compare("longitudinal.outer_loop.compensated_damping", "3.6",
                       "damping of the dominant pair", olp["compensated_damping"],
                       _damping(dom), olp["compensated_damping_tol"],
                       note="Figure 3.6.3's caption rounds it to 0.9."))  # fmt: skip
    out.append(compare("longitudinal.outer_loop.compensated_natural_frequency", "3.6",
                       "natural frequency of the dominant pair (rad/s)",
                       olp["compensated_natural_frequency"], abs(dom),
                       olp["compensated_natural_frequency_tol"]))  # fmt: skip
    mg = analysis.loop_margins(d.compensated_loop)
    out.append(compare("longitudinal.outer_loop.phase_margin_deg", "3.6",
                       "phase margin of K0 K1 L (deg)", olp["phase_margin_deg"],
                       mg.phase_margin_deg, 5.0, read_off_plot=True, plot_tolerance=5.0,
                       note=olp["margin_note"]))  # fmt: skip
    out.append(compare("longitudinal.outer_loop.crossover_frequency", "3.6",
                       "gain crossover frequency (rad/s)", olp["crossover_frequency"],
                       mg.gain_crossover, 0.1, read_off_plot=True, plot_tolerance=0.1,
                       note=olp["margin_note"]))  # fmt: skip
    band = _amplification_band(d.compensated_loop)
    out.append(compare("longitudinal.outer_loop.sensitivity_amplification_band", "3.6",
                       "log10 of the band edges where |S| > 0.1 dB (rad/s)",
                       np.log10(olp["sensitivity_amplification_band"]), np.log10(band), 0.25,
                       read_off_plot=True, plot_tolerance=0.25,
                       note=olp["sensitivity_note"] + f" Computed band {band[0]:.2f} to "
                       f"{band[1]:.1f} rad/s. |S| approaches 1 slowly at high frequency, so "
                       "the upper edge depends on how far above 0 dB one reads; compared in "
                       "decades."))  # fmt: skip

    kf = ref["kalman"]
    out.append(compare("longitudinal.kalman.gain", "3.7", "Kalman gain H_kf", kf["gain"],
                       d.kalman.gain, kf["gain_tol"]))  # fmt: skip
    out.append(compare_set("longitudinal.kalman.poles", "3.7", "filter poles", kf["poles"],
                           d.kalman.poles, kf["poles_tol"]))  # fmt: skip

    fl = ref["full_loop"]
    tf = analysis.siso_tf(d.closed_loop, "Omega_c", "Omega", cancel=False)
    out.append(compare_set("longitudinal.full_loop.poles", "3.9",
                           "poles of Omega/Omega_c with the LQG inner loop", fl["poles"],
                           tf.poles, fl["tol"]))  # fmt: skip
    out.append(compare_set("longitudinal.full_loop.zeros", "3.9",
                           "zeros of Omega/Omega_c (filter poles reappear as zeros)",
                           fl["zeros"], tf.zeros, fl["tol"]))  # fmt: skip
    inner = _inner_loop_tfs(d)
    out.append(compare_set("longitudinal.full_loop.inner_loop_poles", "3.9",
                           "poles of the inner LQG loop", fl["inner_loop_poles"],
                           inner[0].poles, fl["inner_loop_tol"]))  # fmt: skip
    zs = [complex(t.zeros[0]) for t in inner]
    best = min(zs, key=lambda z: abs(z - fl["inner_loop_zero"]))
    out.append(compare("longitudinal.full_loop.inner_loop_zero", "3.9",
                       "zero of the inner LQG loop", fl["inner_loop_zero"], best.real,
                       fl["inner_loop_tol"],
                       note="The thesis does not say which reference enters or which state "
                       "is measured. From a pitch-rate reference the zero is "
                       f"{zs[0].real:.3f}, from a pitch reference {zs[1].real:.3f} "
                       "(both to either state); neither reaches -8.44. The poles match, "
                       "and the filter poles do not cancel, as the thesis says."))  # fmt: skip
    return out


def _amplification_band(loop: control.LTI) -> list[float]:
    w = np.logspace(-2, 3, 5000)
    s_mag = 1.0 / np.abs(1.0 + np.asarray(np.squeeze(loop(1j * w)), complex))
    above = w[20 * np.log10(s_mag) > 0.1]  # visibly above 0 dB on a plot
    return [float(above[0]), float(above[-1])] if above.size else [float("nan")] * 2


def _inner_loop_tfs(d: LongitudinalDesign) -> list[analysis.FactoredTF]:
    """Reference r (desired reduced states) entering the filter as y - r; output theta."""
    A, B = np.asarray(d.reduced_plant.A), np.asarray(d.reduced_plant.B)
    g, H = d.lqr.gain, d.kalman.gain
    Acl = np.block([[A, -B @ g], [H, A - B @ g - H]])
    C = np.array([[0.0, 1.0, 0.0, 0.0]])
    return [
        analysis.siso_tf(control.ss(Acl, np.vstack([np.zeros((2, 1)), -H[:, [j]]]), C, 0))
        for j in range(2)
    ]


def build(ctx: ReportContext) -> Section:
    d = design_longitudinal(ctx.params, ctx.spec.longitudinal)
    sec = Section(
        id="chapter3",
        title="Chapter 3: longitudinal dynamics and controller",
        intro="<p>Decoupled pitch and wheel-speed model (3.2), its modes and zeros, the "
        "reduced-order LQR and Kalman filter of the inner loop, the lag-compensated "
        "positive-feedback wheel-speed loop, and the LQG/LTR design that 3.1 rejects.</p>",
        comparisons=comparisons(ctx),
    )
    figs = sec.figures
    ltr = design_ltr(ctx.params)
    figs.append(ctx.savefig(
        plots.magnitude([ltr.closed_loop], ["LQG/LTR, tachometer only"],
                        "Figure 3.1.1a: LQG/LTR closed loop Omega/Omega_c", lo=1e-2, hi=1e2),
        "fig-3.1.1a", "Figure 3.1.1a",
        "Closed loop of the square LQG/LTR design with the wheel tachometer as the only "
        "sensor (target filter loop Xi = V = 1, recovery weight 1e-6; the thesis states "
        "no weights). The non-minimum-phase zero at +3.23 rad/s spoils the recovery."))  # fmt: skip
    figs.append(ctx.savefig(
        plots.step(ltr.closed_loop, "Figure 3.1.1b: LQG/LTR wheel-speed step response",
                   duration=8.0, ylabel="Omega (rad/s) per rad/s commanded"),
        "fig-3.1.1b", "Figure 3.1.1b", "Step in commanded wheel speed: large undershoot."))  # fmt: skip
    red_es = np.linalg.eigvals(np.asarray(d.reduced_plant.A))
    figs.append(ctx.savefig(
        plots.pole_zero_map([(red_es, "x", "open-loop poles [theta_dot, theta]"),
                             (d.lqr.poles, "s", "LQR closed-loop poles")],
                            "Figure 3.5.2.1: s-plane, reduced longitudinal plant"),
        "fig-3.5.2.1", "Figure 3.5.2.1",
        "The expensive-control LQR mirrors the unstable pitch pole about the imaginary axis."))  # fmt: skip
    L0 = d.uncompensated_loop
    figs.append(ctx.savefig(
        plots.bode([L0], ["Omega/Gamma, LQR inner loop closed"],
                   "Figure 3.6.1: open wheel-speed loop (phase shifted by 180 deg)",
                   phase_offset_deg=180.0),
        "fig-3.6.1", "Figure 3.6.1",
        "The non-minimum-phase and minimum-phase zeros at +-3.23 rad/s cancel in phase."))  # fmt: skip
    k_un = float(lookup("longitudinal.uncompensated_loop.gain"))
    figs.append(ctx.savefig(
        plots.root_locus(L0, np.linspace(0, -0.6, 600),
                         "Figure 3.6.2: negative-gain root locus, wheel-speed loop",
                         marks=[(k_un, f"k = {k_un:g}")], xlim=(-12, 10), ylim=(-10, 10)),
        "fig-3.6.2", "Figure 3.6.2", "Without the lag network."))  # fmt: skip
    lagged = control.series(d.lag, L0)
    lag_ss = control.ss(lagged)
    k0 = d.outer_gain
    figs.append(ctx.savefig(
        plots.root_locus(lag_ss, np.linspace(0, 2.5 * k0, 600),
                         "Figure 3.6.3: root locus with the lag network K1(s)",
                         marks=[(k0, f"K0 = {k0:g}")], xlim=(-12, 10), ylim=(-10, 10)),
        "fig-3.6.3", "Figure 3.6.3", "The lag network improves the dominant pair."))  # fmt: skip
    Lc = d.compensated_loop
    figs.append(ctx.savefig(
        plots.bode([Lc], ["K0 K1(s) Omega/Gamma"], "Figure 3.6.4: lag-compensated loop",
                   mark_crossover=True, phase_offset_deg=0.0),
        "fig-3.6.4", "Figure 3.6.4", "Loop transfer function of the wheel-speed loop."))  # fmt: skip
    S = control.feedback(control.ss([], [], [], [[1.0]]), Lc)
    T = control.feedback(Lc, 1.0)
    figs.append(ctx.savefig(
        plots.magnitude([S], ["sensitivity 1/(1+L)"], "Figure 3.6.5: wheel-speed loop sensitivity",
                        hline_db=0.0, lo=1e-2, hi=1e3),
        "fig-3.6.5", "Figure 3.6.5", "|S| > 1 (above 0 dB) means amplified disturbances."))  # fmt: skip
    figs.append(ctx.savefig(
        plots.magnitude([T, ltr.closed_loop], ["lag-compensated design", "LQG/LTR (3.1.1)"],
                        "Figure 3.6.6: closed wheel-speed loop Omega/Omega_c"),
        "fig-3.6.6", "Figure 3.6.6", "Compare with figure 3.1.1."))  # fmt: skip
    # 3.8: with the Kalman filter in the inner loop
    cl = analysis.siso_system(d.closed_loop, "Omega_c", "Omega")
    figs.append(ctx.savefig(
        plots.bode([T, cl], ["without filter (3.6)", "with LQG inner loop (3.8)"],
                   "Figure 3.8.2: Omega/Omega_c with and without the Kalman filter"),
        "fig-3.8.2", "Figure 3.8.2",
        "The two curves coincide: the filter modes cancel in the outer loop (appendix 2)."))  # fmt: skip
    S_lqg = control.ss([], [], [], [[1.0]]) - cl
    figs.append(ctx.savefig(
        plots.magnitude([S, S_lqg], ["without filter (3.6.5)", "with LQG inner loop"],
                        "Figure 3.8.3a: wheel-speed loop sensitivity, LQG inner loop closed",
                        hline_db=0.0, lo=1e-2, hi=1e3),
        "fig-3.8.3a", "Figure 3.8.3a", "S = 1 - T; identical with and without the filter."))  # fmt: skip
    figs.append(ctx.savefig(
        plots.magnitude([T, cl], ["without filter (3.6.6)", "with LQG inner loop"],
                        "Figure 3.8.3b: closed wheel-speed loop, LQG inner loop closed"),
        "fig-3.8.3b", "Figure 3.8.3b", "Omega/Omega_c."))  # fmt: skip
    sec.blocks.append(state_space_block("3.11: compensator state-space form", d.compensator))
    return sec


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
