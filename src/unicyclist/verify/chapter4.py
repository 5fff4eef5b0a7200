"""Chapter 4 verified: every published number of the lateral model and controller beside
the computed one, as a pure function of the robot and the design spec."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from unicyclist import analysis, linear
from unicyclist.design.lateral import LateralDesign, design_lateral
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.states import LATERAL_STATES
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, compare, compare_set

__all__ = ["comparisons", "controllability_demo"]


def _up_to_sign(published: list[float], computed: np.ndarray) -> np.ndarray:
    v = np.real(computed)
    return -v if np.dot(v, published) < 0 else v


def controllability_demo(params: Parameters, spec: DesignSpec) -> dict[str, object]:
    """4.3.2: the naive modal test against the rank and PBH tests, without friction.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        Gives the lateral design wheel speed.

    Returns
    -------
    dict
        Ranks and test results by name.
    """
    W = spec.lateral.wheel_speed
    frictionless = params.replace(f_psi=0.0)
    lat0 = linear.lateral(frictionless, W)
    lat = linear.lateral(params, W)
    A0, b0 = np.asarray(lat0.A), np.asarray(lat0.B)[:, :1]
    A, b = np.asarray(lat.A), np.asarray(lat.B)[:, :1]
    return {
        "naive_modal_says_controllable": analysis.modal_controllability_naive(A0, b0),
        "rank_without_friction": analysis.controllability_rank(A0, b0),
        "rank_with_friction": analysis.controllability_rank(A, b),
        "pbh_without_friction": analysis.modal_controllability(A0, b0),
        "observability_rank": analysis.observability_rank(A, np.eye(4)),
    }


def _yaw_pole(es: analysis.Eigenstructure) -> complex:
    """The viscous yaw pole of 4.4: of the stable real modes whose unit eigenvector leans more
    on the yaw rate than on the roll rate, the one leaning most; 0 (the turntable's pole)
    where there is none (no yaw friction, or a yaw mode merged with the roll mode into a
    complex pair)."""
    share = np.abs(es.vectors)
    i_yaw, i_roll = LATERAL_STATES.index("psi_dot"), LATERAL_STATES.index("phi_dot")
    led = [
        j
        for j, v in enumerate(es.values)
        if v.imag == 0 and v.real < 0 and share[i_yaw, j] > share[i_roll, j]
    ]
    if not led:
        return 0j
    return complex(es.values[max(led, key=lambda j: share[i_yaw, j])].real)


def comparisons(params: Parameters, spec: DesignSpec, *, quick: bool = False) -> list[Comparison]:
    """Every chapter 4 number of the reference table beside the computed one.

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
    ref = lookup("lateral")
    W = float(ref["model"]["wheel_speed"])
    d = design_lateral(params, spec.lateral)
    lat = linear.lateral(params, W)
    return [
        *_plant_rows(lat, W, ref, params, spec),
        *_transfer_function_rows(lat, ref),
        *_design_rows(d, ref),
    ]


def _plant_rows(
    lat: control.StateSpace, W: float, ref: dict[str, Any], params: Parameters, spec: DesignSpec
) -> list[Comparison]:
    """4.2-4.4: the model at the design speed, its eigenstructure and controllability."""
    A, B = np.asarray(lat.A), np.asarray(lat.B)
    out: list[Comparison] = []
    m = ref["model"]
    fixed = [list(r) for r in m["A"]]
    fixed[2][2], fixed[3][2] = -fixed[2][2], -fixed[3][2]  # the sign misprint of the note
    out.append(
        compare(
            "lateral.model.A",
            "4.2",
            f"A at Omega_o = {W:g} rad/s",
            m["A"],
            A,
            m["tol"],
            misprint=True,
            corrected=fixed,
            note=m["note"],
        )
    )
    out.append(compare("lateral.model.B", "4.2", "B (inputs Gamma_t, F)", m["B"], B, m["tol"]))

    ol = ref["open_loop"]
    es = analysis.eigenstructure(A)
    out.append(
        compare_set(
            "lateral.open_loop.eigenvalues",
            "4.4",
            "open-loop eigenvalues",
            ol["eigenvalues"],
            es.values,
            ol["tol"],
        )
    )
    roll = float(np.max(es.values.real))
    yaw = _yaw_pole(es)
    for key, val in (
        ("eigenvector_stable_roll", -roll),
        ("eigenvector_unstable_roll", roll),
        ("eigenvector_yaw", yaw),
        ("eigenvector_turntable", 0.0),
    ):
        v = _up_to_sign(ol[key], es.vector_for(val))
        out.append(
            compare(
                f"lateral.open_loop.{key}",
                "4.4",
                f"unit eigenvector for {complex(val).real:+.4g}",
                ol[key],
                v,
                ol["eigenvector_tol"],
                note=ol["note"],
            )
        )

    demo = controllability_demo(params, spec)
    c = ref["controllability"]
    out.append(
        compare(
            "lateral.controllability.observable",
            "4.3.1",
            "observable (all measured)",
            1.0 if c["observable"] else 0.0,
            1.0 if demo["observability_rank"] == 4 else 0.0,
            0.0,
        )
    )
    out.append(
        compare(
            "lateral.controllability.controllable_with_viscous_friction",
            "4.3.2",
            "controllable from Gamma_t with viscous yaw friction",
            1.0 if c["controllable_with_viscous_friction"] else 0.0,
            1.0 if demo["rank_with_friction"] == 4 else 0.0,
            0.0,
        )
    )
    out.append(
        compare(
            "lateral.controllability.rank_without_friction",
            "4.3.2",
            "rank of [B AB A^2B A^3B] without friction",
            c["rank_without_friction"],
            demo["rank_without_friction"],
            0.0,
            note=c["note"] + " The naive modal test here says controllable = "
            f"{demo['naive_modal_says_controllable']}.",
        )
    )
    return out


def _transfer_function_rows(lat: control.StateSpace, ref: dict[str, Any]) -> list[Comparison]:
    """4.6: transfer functions from the turntable torque and the transmission zeros."""
    out: list[Comparison] = []
    tfr = ref["transfer_functions"]
    tf_of = {
        o: analysis.siso_tf(lat, "Gamma_t", o, cancel=False)
        for o in ("phi_dot", "phi", "psi_dot", "eta_dot")
    }
    out.append(
        compare_set(
            "lateral.transfer_functions.poles",
            "4.6",
            "poles from Gamma_t",
            tfr["poles"],
            tf_of["psi_dot"].poles,
            tfr["zero_tol"],
        )
    )
    notes = {
        "roll_rate": "The leading coefficient is A(1,3) B(3,1): 0.4466 x 94.74 = 42.31 from the "
        "model, 0.45 x 94.7 = 42.6 from the printed 4.2 matrices; 42.9 contradicts both.",
        "roll": "As for the roll rate: 42.31 from the model.",
        "turntable_rate": "The small zero is at -0.025 (printed +0.025): the numerator is "
        "B(4,1)(s + f_psi / (I3_W + I3_F) ...), a stable zero.",
    }
    for key, out_name in (
        ("roll_rate", "phi_dot"),
        ("roll", "phi"),
        ("yaw_rate", "psi_dot"),
        ("turntable_rate", "eta_dot"),
    ):
        t = tf_of[out_name]
        pub = tfr[key]
        mis = key in notes
        out.append(
            compare(
                f"lateral.transfer_functions.{key}.gain",
                "4.6",
                f"gain of {out_name}/Gamma_t",
                pub["gain"],
                t.gain,
                tfr["gain_tol"],
                misprint=key in ("roll_rate", "roll"),
                note=notes.get(key, "") if key != "turntable_rate" else "",
            )
        )
        out.append(
            compare_set(
                f"lateral.transfer_functions.{key}.zeros",
                "4.6",
                f"zeros of {out_name}/Gamma_t",
                pub["zeros"],
                t.zeros,
                tfr["zero_tol"],
                misprint=mis and key == "turntable_rate",
                note=notes.get(key, "") if key == "turntable_rate" else "",
            )
        )
    tz = analysis.transmission_zeros(lat, ["Gamma_t"])
    out.append(
        compare(
            "lateral.transfer_functions.transmission_zeros",
            "4.6",
            "transmission zeros Gamma_t -> all states (count)",
            len(tfr["transmission_zeros"]),
            len(tz),
            0.0,
        )
    )
    return out


def _design_rows(d: LateralDesign, ref: dict[str, Any]) -> list[Comparison]:
    """4.7-4.8: the LQR, the Kalman filter and the heading loop."""
    out: list[Comparison] = []
    lq = ref["lqr"]
    out.append(
        compare(
            "lateral.lqr.gain",
            "4.7.2.1",
            "LQR gain G_lr",
            lq["gain"],
            d.lqr.gain.ravel(),
            lq["gain_tol"],
        )
    )
    out.append(
        compare_set(
            "lateral.lqr.poles",
            "4.7.2.1",
            "LQR closed-loop poles",
            lq["poles"],
            d.lqr.poles,
            lq["poles_tol"],
        )
    )
    yr = analysis.siso_tf(d.inner_loop_lqr, "u", "psi_dot")
    out.append(
        compare(
            "lateral.lqr.closed_inner_yaw_rate_leading_gain",
            "4.8.1",
            "leading coefficient of psi_dot/u, LQR loop closed",
            lq["closed_inner_yaw_rate_leading_gain"],
            yr.gain,
            0.005,
            misprint=True,
            note="The relative degree is one, so the leading coefficient is C B = "
            f"B(3,1) = {yr.gain:.2f}, which 4.2 itself prints as 94.7; the printed "
            f"97.74 contradicts it. DC gain from the model: {yr.dc_gain:.2f} "
            "(the '20 dB' of figure 4.7.2.1.2). " + lq["note"],
        )
    )
    out.append(
        compare_set(
            "lateral.lqr.closed_inner_yaw_rate_zeros",
            "4.8.1",
            "zeros of psi_dot/u, LQR loop closed",
            lq["closed_inner_yaw_rate_zeros"],
            yr.zeros,
            0.005,
        )
    )

    kf = ref["kalman"]
    out.append(
        compare(
            "lateral.kalman.gain",
            "4.7.2.2",
            "Kalman gain H_kf",
            kf["gain"],
            d.kalman.gain,
            kf["gain_tol"],
            note=kf["note"] + " Every other element and all three filter poles "
            "match, so the printed H(3,3) is inconsistent with its own poles.",
        )
    )
    out.append(
        compare_set(
            "lateral.kalman.poles",
            "4.7.2.2",
            "filter poles",
            kf["poles"],
            d.kalman.poles,
            kf["poles_tol"],
        )
    )

    hl = ref["heading_loop"]
    out.append(
        compare_set(
            "lateral.heading_loop.closed_loop_poles",
            "4.8.2",
            "heading-loop closed-loop poles",
            hl["closed_loop_poles"],
            d.heading_loop_poles,
            hl["closed_loop_poles_tol"],
            note=hl["note"],
        )
    )
    T = control.feedback(d.heading_loop, 1.0)
    bw = analysis.bandwidth(T)
    out.append(
        compare(
            "lateral.heading_loop.bandwidth",
            "4.8.2",
            "closed heading-loop bandwidth (-3 dB, rad/s)",
            hl["bandwidth"],
            bw,
            hl["bandwidth_tol"],
            read_off_plot=True,
            plot_tolerance=hl["bandwidth_tol"],
            note="The closed-loop poles match the thesis, and with a dominant pair "
            "of natural frequency 1.33 rad/s the -3 dB point of psi/psi_c lies "
            f"near {bw:.2f} rad/s; 0.4 rad/s cannot be read off this transfer "
            "function (its magnitude at 0.4 rad/s is "
            f"{analysis.frequency_response(T, [0.4]).magnitude_db[0]:+.2f} dB).",
        )
    )
    return out
