"""Chapter 3 verified: every published number of the longitudinal model and controller
beside the computed one, as a pure function of the robot and the design spec."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from unicyclist import analysis
from unicyclist.design.longitudinal import LongitudinalDesign, design_longitudinal
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, compare, compare_set

__all__ = ["comparisons"]


def _up_to_sign(published: list[float], computed: np.ndarray) -> np.ndarray:
    v = np.real(computed)
    return -v if np.dot(v, published) < 0 else v


def _damping(p: complex) -> float:
    return float(-p.real / abs(p))


def comparisons(params: Parameters, spec: DesignSpec, *, quick: bool = False) -> list[Comparison]:
    """Every chapter 3 number of the reference table beside the computed one.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    quick : bool
        Cheaper settings (for tests); the same rows.

    Returns
    -------
    list of Comparison
    """
    d = design_longitudinal(params, spec.longitudinal)
    ref = lookup("longitudinal")
    return [
        *_plant_rows(d, ref),
        *_lqr_and_lag_rows(d, ref, spec),
        *_outer_loop_rows(d, ref),
        *_kalman_and_full_loop_rows(d, ref),
    ]


def _plant_rows(d: LongitudinalDesign, ref: dict[str, Any]) -> list[Comparison]:
    """3.2-3.4: the model, its open-loop eigenstructure and transmission zeros."""
    A, B = np.asarray(d.plant.A), np.asarray(d.plant.B).ravel()
    out: list[Comparison] = []
    m = ref["model"]
    out.append(compare("longitudinal.model.A", "3.2", "A", m["A"], A, m["tol"]))
    out.append(compare("longitudinal.model.B", "3.2", "B", m["B"], B, m["tol"]))

    ol = ref["open_loop"]
    es = analysis.eigenstructure(d.plant)
    out.append(
        compare_set(
            "longitudinal.open_loop.eigenvalues",
            "3.3",
            "open-loop eigenvalues",
            ol["eigenvalues"],
            es.values,
            ol["tol"],
        )
    )
    lam = float(np.max(es.values.real))
    for key, val in (("eigenvector_unstable", lam), ("eigenvector_stable", -lam)):
        v = _up_to_sign(ol[key], es.vector_for(val))
        out.append(
            compare(
                f"longitudinal.open_loop.{key}",
                "3.3",
                f"unit eigenvector for {val:+.4f}",
                ol[key],
                v,
                ol["eigenvector_tol"],
                note="Compared up to sign.",
            )
        )

    tz = ref["transmission_zeros"]
    z = analysis.transmission_zeros(d.plant, ["Gamma_w"], ["Omega"])
    out.append(
        compare_set(
            "longitudinal.transmission_zeros.zeros",
            "3.4",
            "zeros of Omega/Gamma_w",
            tz["zeros"],
            z,
            tz["tol"],
        )
    )
    zr = analysis.transmission_zeros(d.reduced_plant)
    out.append(
        compare(
            "longitudinal.transmission_zeros.reduced_order_zeros",
            "3.4",
            "zeros of [theta_dot, theta]/Gamma_w (count)",
            len(tz["reduced_order_zeros"]),
            len(zr),
            0.0,
            note="A non-square system has no transmission zeros in general.",
        )
    )
    return out


def _lqr_and_lag_rows(
    d: LongitudinalDesign, ref: dict[str, Any], spec: DesignSpec
) -> list[Comparison]:
    """3.5-3.6: the LQR, the lag compensator and the uncompensated loop."""
    out: list[Comparison] = []
    lq = ref["lqr"]
    out.append(
        compare(
            "longitudinal.lqr.gain",
            "3.5.2",
            "LQR gain g_lr",
            lq["gain"],
            d.lqr.gain.ravel(),
            lq["gain_tol"],
        )
    )
    out.append(
        compare_set(
            "longitudinal.lqr.poles",
            "3.5.2",
            "LQR closed-loop poles",
            lq["poles"],
            d.lqr.poles,
            lq["poles_tol"],
        )
    )

    lag = ref["lag"]
    b0, b1 = spec.longitudinal.lag_numerator
    a0, a1 = spec.longitudinal.lag_denominator
    zero, pole = b1 / b0, a1 / a0
    w_max = float(np.sqrt(zero * pole))  # frequency of extreme phase: sqrt(z p)
    ph = float(np.degrees(np.angle(np.squeeze(d.lag(1j * w_max)))))
    out.append(
        compare(
            "longitudinal.lag.max_phase_lag_deg",
            "3.6",
            "maximum phase lag (deg)",
            lag["max_phase_lag_deg"],
            -ph,
            lag["max_phase_lag_deg_tol"],
        )
    )
    out.append(
        compare(
            "longitudinal.lag.max_phase_lag_frequency",
            "3.6",
            "frequency of maximum phase lag (rad/s)",
            lag["max_phase_lag_frequency"],
            w_max,
            lag["max_phase_lag_frequency_tol"],
        )
    )

    un = ref["uncompensated_loop"]
    p_un = analysis.root_locus(d.uncompensated_loop, [un["gain"]])[0]
    osc = p_un[np.argmax(np.abs(p_un.imag))]
    real = p_un[np.argmin(np.abs(p_un))]
    note_plot = "Read off the root locus of figure 3.6.2 at k = -0.13."
    out.append(
        compare(
            "longitudinal.uncompensated_loop.oscillatory_damping",
            "3.6",
            "damping of the oscillatory pair at k = -0.13",
            un["oscillatory_damping"],
            _damping(complex(osc)),
            un["oscillatory_damping_tol"],
            read_off_plot=True,
            plot_tolerance=0.05,
            note=note_plot,
        )
    )
    out.append(
        compare(
            "longitudinal.uncompensated_loop.real_pole",
            "3.6",
            "real pole at k = -0.13",
            un["real_pole"],
            float(real.real),
            un["real_pole_tol"],
            read_off_plot=True,
            plot_tolerance=0.2,
            note=note_plot,
        )
    )
    return out


def _outer_loop_rows(d: LongitudinalDesign, ref: dict[str, Any]) -> list[Comparison]:
    """3.6: the compensated outer loop (poles, margins, sensitivity)."""
    out: list[Comparison] = []
    olp = ref["outer_loop"]
    out.append(
        compare_set(
            "longitudinal.outer_loop.closed_loop_poles",
            "3.6",
            "closed-loop poles with K0 (no filter)",
            olp["closed_loop_poles"],
            d.outer_loop_poles,
            olp["closed_loop_poles_tol"],
            note="3.6 prints -4.7 and -2 +- j1.04; 3.9 prints -4.73 and -2.04 +- j1.04.",
        )
    )
    cpx = [p for p in d.outer_loop_poles if p.imag > 1e-9]
    dom = complex(min(cpx, key=abs)) if cpx else complex("nan")
    out.append(
        compare(
            "longitudinal.outer_loop.compensated_damping",
            "3.6",
            "damping of the dominant pair",
            olp["compensated_damping"],
            _damping(dom),
            olp["compensated_damping_tol"],
            note="Figure 3.6.3's caption rounds it to 0.9.",
        )
    )
    out.append(
        compare(
            "longitudinal.outer_loop.compensated_natural_frequency",
            "3.6",
            "natural frequency of the dominant pair (rad/s)",
            olp["compensated_natural_frequency"],
            abs(dom),
            olp["compensated_natural_frequency_tol"],
        )
    )
    mg = analysis.loop_margins(d.compensated_loop)
    out.append(
        compare(
            "longitudinal.outer_loop.phase_margin_deg",
            "3.6",
            "phase margin of K0 K1 L (deg)",
            olp["phase_margin_deg"],
            mg.phase_margin_deg,
            5.0,
            read_off_plot=True,
            plot_tolerance=5.0,
            note=olp["margin_note"],
        )
    )
    out.append(
        compare(
            "longitudinal.outer_loop.crossover_frequency",
            "3.6",
            "gain crossover frequency (rad/s)",
            olp["crossover_frequency"],
            mg.gain_crossover,
            0.1,
            read_off_plot=True,
            plot_tolerance=0.1,
            note=olp["margin_note"],
        )
    )
    band = _amplification_band(d.compensated_loop)
    out.append(
        compare(
            "longitudinal.outer_loop.sensitivity_amplification_band",
            "3.6",
            "log10 of the band edges where |S| > 0.1 dB (rad/s)",
            np.log10(olp["sensitivity_amplification_band"]),
            np.log10(band),
            0.25,
            read_off_plot=True,
            plot_tolerance=0.25,
            note=olp["sensitivity_note"] + f" Computed band {band[0]:.2f} to "
            f"{band[1]:.1f} rad/s. |S| approaches 1 slowly at high frequency, so "
            "the upper edge depends on how far above 0 dB one reads; compared in "
            "decades.",
        )
    )
    return out


def _kalman_and_full_loop_rows(d: LongitudinalDesign, ref: dict[str, Any]) -> list[Comparison]:
    """3.7 and 3.9: the Kalman filter and the full LQG loop."""
    out: list[Comparison] = []
    kf = ref["kalman"]
    out.append(
        compare(
            "longitudinal.kalman.gain",
            "3.7",
            "Kalman gain H_kf",
            kf["gain"],
            d.kalman.gain,
            kf["gain_tol"],
        )
    )
    out.append(
        compare_set(
            "longitudinal.kalman.poles",
            "3.7",
            "filter poles",
            kf["poles"],
            d.kalman.poles,
            kf["poles_tol"],
        )
    )

    fl = ref["full_loop"]
    tf = analysis.siso_tf(d.closed_loop, "Omega_c", "Omega", cancel=False)
    out.append(
        compare_set(
            "longitudinal.full_loop.poles",
            "3.9",
            "poles of Omega/Omega_c with the LQG inner loop",
            fl["poles"],
            tf.poles,
            fl["tol"],
        )
    )
    out.append(
        compare_set(
            "longitudinal.full_loop.zeros",
            "3.9",
            "zeros of Omega/Omega_c (filter poles reappear as zeros)",
            fl["zeros"],
            tf.zeros,
            fl["tol"],
        )
    )
    inner = _inner_loop_tfs(d)
    out.append(
        compare_set(
            "longitudinal.full_loop.inner_loop_poles",
            "3.9",
            "poles of the inner LQG loop",
            fl["inner_loop_poles"],
            inner[0].poles,
            fl["inner_loop_tol"],
        )
    )
    zs = [complex(t.zeros[0]) for t in inner]
    best = min(zs, key=lambda z: abs(z - fl["inner_loop_zero"]))
    out.append(
        compare(
            "longitudinal.full_loop.inner_loop_zero",
            "3.9",
            "zero of the inner LQG loop",
            fl["inner_loop_zero"],
            best.real,
            fl["inner_loop_tol"],
            note="The thesis does not say which reference enters or which state "
            "is measured. From a pitch-rate reference the zero is "
            f"{zs[0].real:.3f}, from a pitch reference {zs[1].real:.3f} "
            "(both to either state); neither reaches -8.44. The poles match, "
            "and the filter poles do not cancel, as the thesis says.",
        )
    )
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
