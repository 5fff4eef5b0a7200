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
from unicyclist.report.reference import lookup
from unicyclist.report.sections.chapter3 import state_space_block
from unicyclist.report.values import Comparison, compare, compare_set

__all__ = ["build", "comparisons", "controllability_demo"]


def _up_to_sign(published: list[float], computed: np.ndarray) -> np.ndarray:
    v = np.real(computed)
    return -v if np.dot(v, published) < 0 else v


def controllability_demo(ctx: ReportContext) -> dict[str, object]:
    """4.3.2: the naive modal test against the rank and PBH tests, without friction."""
    W = ctx.spec.lateral.wheel_speed
    frictionless = ctx.params.replace(f_psi=0.0)
    lat0 = linear.lateral(frictionless, W)
    lat = linear.lateral(ctx.params, W)
    A0, b0 = np.asarray(lat0.A), np.asarray(lat0.B)[:, :1]
    A, b = np.asarray(lat.A), np.asarray(lat.B)[:, :1]
    return {
        "naive_modal_says_controllable": analysis.modal_controllability_naive(A0, b0),
        "rank_without_friction": analysis.controllability_rank(A0, b0),
        "rank_with_friction": analysis.controllability_rank(A, b),
        "pbh_without_friction": analysis.modal_controllability(A0, b0),
        "observability_rank": analysis.observability_rank(A, np.eye(4)),
    }


def comparisons(ctx: ReportContext) -> list[Comparison]:
    """Every chapter 4 number of the reference table beside the computed one."""
    ref = lookup("lateral")
    W = float(ref["model"]["wheel_speed"])
    spec = ctx.spec.lateral
    d = design_lateral(ctx.params, spec)
    lat = linear.lateral(ctx.params, W)
    A, B = np.asarray(lat.A), np.asarray(lat.B)
    out: list[Comparison] = []
    m = ref["model"]
    fixed = [list(r) for r in m["A"]]
    fixed[2][2], fixed[3][2] = -fixed[2][2], -fixed[3][2]  # the sign misprint of the note
    out.append(compare("lateral.model.A", "4.2", f"A at Omega_o = {W:g} rad/s", m["A"], A,
                       m["tol"], misprint=True, corrected=fixed, note=m["note"]))  # fmt: skip
    out.append(compare("lateral.model.B", "4.2", "B (inputs Gamma_t, F)", m["B"], B, m["tol"]))

    ol = ref["open_loop"]
    es = analysis.eigenstructure(A)
    out.append(compare_set("lateral.open_loop.eigenvalues", "4.4", "open-loop eigenvalues",
                           ol["eigenvalues"], es.values, ol["tol"]))  # fmt: skip
    roll = float(np.max(es.values.real))
    yaw = complex(min((v for v in es.values if -1.0 < v.real < -1e-6), key=abs, default=0))
    for key, val in (("eigenvector_stable_roll", -roll), ("eigenvector_unstable_roll", roll),
                     ("eigenvector_yaw", yaw), ("eigenvector_turntable", 0.0)):  # fmt: skip
        v = _up_to_sign(ol[key], es.vector_for(val))
        out.append(compare(f"lateral.open_loop.{key}", "4.4",
                           f"unit eigenvector for {complex(val).real:+.4g}", ol[key], v,
                           ol["eigenvector_tol"], note=ol["note"]))  # fmt: skip

    demo = controllability_demo(ctx)
    c = ref["controllability"]
    out.append(compare("lateral.controllability.observable", "4.3.1", "observable (all measured)",
                       1.0 if c["observable"] else 0.0,
                       1.0 if demo["observability_rank"] == 4 else 0.0, 0.0))  # fmt: skip
    out.append(compare("lateral.controllability.controllable_with_viscous_friction", "4.3.2",
                       "controllable from Gamma_t with viscous yaw friction",
                       1.0 if c["controllable_with_viscous_friction"] else 0.0,
                       1.0 if demo["rank_with_friction"] == 4 else 0.0, 0.0))  # fmt: skip
    out.append(compare("lateral.controllability.rank_without_friction", "4.3.2",
                       "rank of [B AB A^2B A^3B] without friction",
                       c["rank_without_friction"], demo["rank_without_friction"], 0.0,
                       note=c["note"] + " The naive modal test here says controllable = "
                       f"{demo['naive_modal_says_controllable']}."))  # fmt: skip

    tfr = ref["transfer_functions"]
    tf_of = {o: analysis.siso_tf(lat, "Gamma_t", o, cancel=False)
             for o in ("phi_dot", "phi", "psi_dot", "eta_dot")}  # fmt: skip
    out.append(compare_set("lateral.transfer_functions.poles", "4.6", "poles from Gamma_t",
                           tfr["poles"], tf_of["psi_dot"].poles, tfr["zero_tol"]))  # fmt: skip
    notes = {
        "roll_rate": "The leading coefficient is A(1,3) B(3,1): 0.4466 x 94.74 = 42.31 from the "
        "model, 0.45 x 94.7 = 42.6 from the printed 4.2 matrices; 42.9 contradicts both.",
        "roll": "As for the roll rate: 42.31 from the model.",
        "turntable_rate": "The small zero is at -0.025 (printed +0.025): the numerator is "
        "B(4,1)(s + f_psi / (I3_W + I3_F) ...), a stable zero.",
    }
    for key, out_name in (("roll_rate", "phi_dot"), ("roll", "phi"), ("yaw_rate", "psi_dot"),
                          ("turntable_rate", "eta_dot")):  # fmt: skip
        t = tf_of[out_name]
        pub = tfr[key]
        mis = key in notes
        out.append(compare(f"lateral.transfer_functions.{key}.gain", "4.6",
                           f"gain of {out_name}/Gamma_t", pub["gain"], t.gain, tfr["gain_tol"],
                           misprint=key in ("roll_rate", "roll"),
                           note=notes.get(key, "") if key != "turntable_rate" else ""))  # fmt: skip
        out.append(compare_set(f"lateral.transfer_functions.{key}.zeros", "4.6",
                               f"zeros of {out_name}/Gamma_t", pub["zeros"], t.zeros,
                               tfr["zero_tol"], misprint=mis and key == "turntable_rate",
                               note=notes.get(key, "") if key == "turntable_rate" else ""))  # fmt: skip
    tz = analysis.transmission_zeros(lat, ["Gamma_t"])
    out.append(compare("lateral.transfer_functions.transmission_zeros", "4.6",
                       "transmission zeros Gamma_t -> all states (count)",
                       len(tfr["transmission_zeros"]), len(tz), 0.0))  # fmt: skip

    lq = ref["lqr"]
    out.append(compare("lateral.lqr.gain", "4.7.2.1", "LQR gain G_lr", lq["gain"],
                       d.lqr.gain.ravel(), lq["gain_tol"]))  # fmt: skip
    out.append(compare_set("lateral.lqr.poles", "4.7.2.1", "LQR closed-loop poles", lq["poles"],
                           d.lqr.poles, lq["poles_tol"]))  # fmt: skip
    yr = analysis.siso_tf(d.inner_loop_lqr, "u", "psi_dot")
    out.append(compare("lateral.lqr.closed_inner_yaw_rate_leading_gain", "4.8.1",
                       "leading coefficient of psi_dot/u, LQR loop closed",
                       lq["closed_inner_yaw_rate_leading_gain"], yr.gain, 0.005, misprint=True,
                       note="The relative degree is one, so the leading coefficient is C B = "
                       f"B(3,1) = {yr.gain:.2f}, which 4.2 itself prints as 94.7; the printed "
                       f"97.74 contradicts it. DC gain from the model: {yr.dc_gain:.2f} "
                       "(the '20 dB' of figure 4.7.2.1.2). " + lq["note"]))  # fmt: skip
    out.append(compare_set("lateral.lqr.closed_inner_yaw_rate_zeros", "4.8.1",
                           "zeros of psi_dot/u, LQR loop closed",
                           lq["closed_inner_yaw_rate_zeros"], yr.zeros, 0.005))  # fmt: skip

    kf = ref["kalman"]
    out.append(compare("lateral.kalman.gain", "4.7.2.2", "Kalman gain H_kf", kf["gain"],
                       d.kalman.gain, kf["gain_tol"],
                       note=kf["note"] + " Every other element and all three filter poles "
                       "match, so the printed H(3,3) is inconsistent with its own poles."))  # fmt: skip
    out.append(compare_set("lateral.kalman.poles", "4.7.2.2", "filter poles", kf["poles"],
                           d.kalman.poles, kf["poles_tol"]))  # fmt: skip

    hl = ref["heading_loop"]
    out.append(compare_set("lateral.heading_loop.closed_loop_poles", "4.8.2",
                           "heading-loop closed-loop poles", hl["closed_loop_poles"],
                           d.heading_loop_poles, hl["closed_loop_poles_tol"],
                           note=hl["note"]))  # fmt: skip
    T = control.feedback(d.heading_loop, 1.0)
    bw = analysis.bandwidth(T)
    out.append(compare("lateral.heading_loop.bandwidth", "4.8.2",
                       "closed heading-loop bandwidth (-3 dB, rad/s)", hl["bandwidth"], bw,
                       hl["bandwidth_tol"], read_off_plot=True,
                       plot_tolerance=hl["bandwidth_tol"],
                       note="The closed-loop poles match the thesis, and with a dominant pair "
                       "of natural frequency 1.33 rad/s the -3 dB point of psi/psi_c lies "
                       f"near {bw:.2f} rad/s; 0.4 rad/s cannot be read off this transfer "
                       "function (its magnitude at 0.4 rad/s is "
                       f"{analysis.frequency_response(T, [0.4]).magnitude_db[0]:+.2f} dB)."))  # fmt: skip
    return out


def build(ctx: ReportContext) -> Section:
    spec = ctx.spec.lateral
    d = design_lateral(ctx.params, spec)
    demo = controllability_demo(ctx)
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
        comparisons=comparisons(ctx),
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
    figs.append(ctx.savefig(_wheel_speed_locus(ctx, speeds, Wc), "fig-4.5.1", "Figure 4.5.1",
                            "Open-loop lateral poles as the wheel speed rises; the roll pair "
                            "meets and leaves the real axis, the gyroscopic effect. Red: the "
                            f"poles at the closed-form critical speed {Wc:.2f} rad/s "
                            f"({Wc * ctx.params.r_w:.2f} m/s), where the frictionless roll "
                            "modes become neutrally stable (see appendix 1). With the viscous "
                            "yaw friction a slow real root is still unstable there"
                            + (f"; it crosses into the left half plane at {Ws:.2f} rad/s."
                               if np.isfinite(Ws) else
                               " and stays so (ever slower) at every higher wheel speed "
                               f"checked, up to {100 * Wc:.0f} rad/s: viscous yaw friction "
                               "defeats the gyroscopic stabilisation.")))  # fmt: skip
    Li = analysis.siso_system(d.inner_loop_lqr, "u", "psi_dot")
    Lg = analysis.siso_system(d.inner_loop_lqg, "u", "psi_dot")
    figs.append(ctx.savefig(
        plots.magnitude([Li], ["psi_dot/u, LQR closed"],
                        "Figure 4.7.2.1.2: inner LQR loop, turntable torque to yaw rate"),
        "fig-4.7.2.1.2", "Figure 4.7.2.1.2", "About 20 dB at low frequency (dc gain -10)."))  # fmt: skip
    figs.append(ctx.savefig(
        plots.magnitude([Li, Lg], ["LQR inner loop", "LQG inner loop (with Kalman filter)"],
                        "Figure 4.8.1.2: inner LQG loop, turntable torque to yaw rate"),
        "fig-4.8.1.2", "Figure 4.8.1.2", "The curves coincide: the filter cancels."))  # fmt: skip
    H = d.heading_loop
    figs.append(ctx.savefig(
        plots.bode([H], ["-K_psi psi/u"], "Figure 4.8.2.2: open heading loop",
                   mark_crossover=True),
        "fig-4.8.2.2", "Figure 4.8.2.2", "Loop transfer function of the heading loop."))  # fmt: skip
    Hu = control.ss(H.A, np.asarray(H.B) / d.heading_gain, H.C, H.D)
    Hu_min = analysis.siso_tf(Hu).to_tf()
    figs.append(ctx.savefig(
        plots.root_locus(control.ss(Hu_min), np.linspace(0, 4 * d.heading_gain, 600),
                         "Figure 4.8.2.3: heading-loop root locus (negative gain)",
                         marks=[(d.heading_gain, f"K_psi = {d.heading_gain:g}")],
                         xlim=(-12, 5), ylim=(-6, 6)),
        "fig-4.8.2.3", "Figure 4.8.2.3",
        "Filter and turntable modes, which the heading loop cannot move, are removed."))  # fmt: skip
    T = control.feedback(H, 1.0)
    figs.append(ctx.savefig(
        plots.magnitude([T], ["psi/psi_c"], "Figure 4.8.2.4: closed heading loop", hline_db=-3.0),
        "fig-4.8.2.4", "Figure 4.8.2.4", f"-3 dB bandwidth {analysis.bandwidth(T):.2f} rad/s."))  # fmt: skip
    sec.blocks.append(state_space_block("4.9: compensator state-space form", d.compensator))
    return sec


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
