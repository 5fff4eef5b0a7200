"""Appendix 1 verified: the derived equations of motion against the printed A.13/A.14,
the published linear models, and the classic rolling disc."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from numpy.typing import NDArray
from scipy.optimize import brentq

from unicyclist import linear, states
from unicyclist.design.spec import DesignSpec
from unicyclist.mechanics import derive, full_model, linearise
from unicyclist.params import Parameters
from unicyclist.verify.model_checks import (
    disc_critical_speed,
    disc_fall_rate,
    roll_growth,
    thin_disc,
)
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, compare

__all__ = [
    "DiscCheck",
    "comparisons",
    "derived_vs_linear",
    "disc_check",
    "disc_comparisons",
    "misprints",
    "published_models",
    "symbolic_number",
]


_S = sp.Symbol


def symbolic_number(e: sp.Expr, p: Parameters, **extra: float) -> float:
    """A symbolic entry of the linear form evaluated for a robot.

    Parameters
    ----------
    e : sympy.Expr
        The entry.
    p : Parameters
        The robot.
    **extra : float
        Operating-point values by symbol name (``Omega_o``, ``eta_dot_o``).

    Returns
    -------
    float
    """
    vals: dict[sp.Symbol, float] = {s: getattr(p, k) for k, s in derive.param_symbols().items()}
    vals.update({_S(k): v for k, v in extra.items()})
    return float(e.xreplace(vals))


def misprints(lf: derive.SymbolicLinearForm, p: Parameters) -> list[Comparison]:
    """Each misprint of the printed A.13/A.14 (those of the reference notes and of A.13 as
    transcribed) beside the number the derivation gives.

    Parameters
    ----------
    lf : SymbolicLinearForm
        The derived linear form.
    p : Parameters
        The robot.

    Returns
    -------
    list of Comparison
    """
    notes = lookup("appendix1.notes")
    K, M = lf.K, lf.M
    i = states.FULL_STATES.index
    out: list[Comparison] = []
    # 3.2 M(1,2) with m_w for m_f
    printed = -(p.m_w * p.r_f + p.m_t * p.l_t) * p.r_w
    derived = symbolic_number(M[0, 1], p)
    out.append(
        compare(
            "appendix1.M12",
            "3.2, A.14",
            "M(1,2), kg m^2",
            printed,
            derived,
            1e-9,
            misprint=True,
            note=notes[0] + f" Derived: -(m_f r_f + m_t l_t) r_w = {derived:.4f}.",
        )
    )
    # A.13 pitch equation: the turntable coupling on psi_dot instead of phi_dot
    row = [
        symbolic_number(K[i("theta_dot"), i("phi_dot")], p, eta_dot_o=1.0),
        symbolic_number(K[i("theta_dot"), i("psi_dot")], p, eta_dot_o=1.0),
    ]
    out.append(
        compare(
            "appendix1.A13_pitch_turntable",
            "A.13",
            "pitch equation: coefficients of [phi_dot, psi_dot] per unit eta_dot_o",
            [0.0, p.I3_T],
            row,
            1e-9,
            misprint=True,
            note=notes[1] + " Derived: +I3_T eta_dot_o phi_dot, nothing on psi_dot.",
        )
    )
    # A.13 roll equation: -I3_W eta_dot_o theta_ddot printed, -I3_T eta_dot_o theta_dot derived
    row = [
        symbolic_number(M[i("phi_dot"), i("theta_dot")], p),
        symbolic_number(K[i("phi_dot"), i("theta_dot")], p, eta_dot_o=1.0),
    ]
    out.append(
        compare(
            "appendix1.A13_roll_turntable",
            "A.13",
            "roll equation: coefficients of [theta_ddot, theta_dot] per unit eta_dot_o",
            [-p.I3_W, 0.0],
            row,
            1e-9,
            misprint=True,
            note=notes[2] + " Derived: -I3_T eta_dot_o theta_dot, no theta_ddot term.",
        )
    )
    # A.13 roll equation: the yaw-rate coupling printed on phi_dot
    row = [
        symbolic_number(K[i("phi_dot"), i("phi_dot")], p, Omega_o=1.0),
        symbolic_number(K[i("phi_dot"), i("psi_dot")], p, Omega_o=1.0),
    ]
    printed_k = symbolic_number(K[i("phi_dot"), i("psi_dot")], p, Omega_o=1.0)
    out.append(
        compare(
            "appendix1.A13_roll_yaw_rate",
            "A.13",
            "roll equation: coefficients of [phi_dot, psi_dot] per unit Omega_o",
            [printed_k, 0.0],
            row,
            1e-9,
            misprint=True,
            note="A.13 (as transcribed) multiplies the centripetal-plus-gyroscopic "
            "moment (m_w r_w^2 + m_f r_w (r_w + r_f) + m_t r_w (r_w + l_t) + I2_W) Omega_o "
            "by phi_dot; A.12, A.14 (K22(1,3)) and the derivation put it on psi_dot.",
        )
    )
    out.extend(_yaw_and_turntable_misprints(lf, p))
    return out


def _yaw_and_turntable_misprints(lf: derive.SymbolicLinearForm, p: Parameters) -> list[Comparison]:
    """The misprints of A.13's yaw and turntable equations and of A.14's K22(3,3)."""
    notes = lookup("appendix1.notes")
    ps = derive.param_symbols()
    K, M = lf.K, lf.M
    i = states.FULL_STATES.index
    out: list[Comparison] = []
    # A.13 yaw equation: -I2_W Omega_o psi_dot printed, on phi_dot derived
    row = [
        symbolic_number(K[i("psi_dot"), i("phi_dot")], p, Omega_o=1.0),
        symbolic_number(K[i("psi_dot"), i("psi_dot")] + ps["f_psi"], p, Omega_o=1.0),
    ]
    out.append(
        compare(
            "appendix1.A13_yaw_gyro",
            "A.13",
            "yaw equation: coefficients of [phi_dot, psi_dot] per unit Omega_o (friction aside)",
            [0.0, -p.I2_W],
            row,
            1e-9,
            misprint=True,
            note="A.13 (as transcribed) prints the wheel's gyroscopic yaw moment as "
            "-I2_W Omega_o psi_dot; A.12, A.14 (K22(3,1)) and the derivation give "
            "-I2_W Omega_o phi_dot.",
        )
    )
    # A.13 turntable equation: eta_ddot + phi_ddot printed
    row = [
        symbolic_number(M[i("eta_dot"), i("phi_dot")], p),
        symbolic_number(M[i("eta_dot"), i("psi_dot")], p),
    ]
    out.append(
        compare(
            "appendix1.A13_turntable",
            "A.13",
            "turntable equation: coefficients of [phi_ddot, psi_ddot]",
            [-p.I3_T, 0.0],
            row,
            1e-9,
            misprint=True,
            note="A.13 (as transcribed) prints -I3_T (eta_ddot + phi_ddot); A.12, A.14 "
            "(M22(4,3)) and the derivation give -I3_T (eta_ddot + psi_ddot).",
        )
    )
    out.append(
        Comparison(
            "appendix1.K22_33",
            "A.14",
            "K22(3,3), N m s/rad",
            "-f psi_dot",
            symbolic_number(K[i("psi_dot"), i("psi_dot")], p),
            0.0,
            "misprint",
            notes[3] + " Derived: -f_psi, the coefficient of psi_dot in the yaw equation.",
        )
    )
    return out


def published_models(p: Parameters) -> list[Comparison]:
    """The published linear models of 3.2 and 4.2 against the full Kane model.

    Parameters
    ----------
    p : Parameters
        The robot.

    Returns
    -------
    list of Comparison
    """
    """3.2 and 4.2's published matrices against the nonlinear model's linearisation."""
    out: list[Comparison] = []
    A, B = linearise(full_model(), p, 0.0, 0.0)
    lon = lookup("longitudinal.model")
    si = states.index(states.FULL_STATES, *states.LONGITUDINAL_STATES)
    out.append(
        compare(
            "appendix1.kane_longitudinal.A",
            "3.2",
            "A from the full Kane model",
            lon["A"],
            A[np.ix_(si, si)],
            lon["tol"],
        )
    )
    out.append(
        compare(
            "appendix1.kane_longitudinal.B",
            "3.2",
            "B from the full Kane model",
            lon["B"],
            B[si, 0],
            lon["tol"],
        )
    )
    lat = lookup("lateral.model")
    A, B = linearise(full_model(), p, float(lat["wheel_speed"]), 0.0)
    li = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    ii = states.index(states.FULL_INPUTS, *states.LATERAL_INPUTS)
    Al = A[np.ix_(li, li)]
    corrected = np.array(lat["A"], dtype=float)
    corrected[2, 2], corrected[3, 2] = -corrected[2, 2], -corrected[3, 2]
    out.append(
        compare(
            "appendix1.kane_lateral.A",
            "4.2",
            "A from the full Kane model",
            lat["A"],
            Al,
            lat["tol"],
            misprint=True,
            corrected=corrected,
            note=lat["note"],
        )
    )
    out.append(
        compare(
            "appendix1.kane_lateral.B",
            "4.2",
            "B from the full Kane model",
            lat["B"],
            B[np.ix_(li, ii)],
            lat["tol"],
        )
    )
    return out


def derived_vs_linear(lf: derive.SymbolicLinearForm, p: Parameters) -> list[Comparison]:
    """The derived linear form against :func:`unicyclist.linear.full_matrices`, entry by
    entry at one operating point (A.14).

    Parameters
    ----------
    lf : SymbolicLinearForm
        The derived linear form.
    p : Parameters
        The robot.

    Returns
    -------
    list of Comparison
    """
    out = []
    W, E = 2.0, 3.0
    ref = linear.full_matrices(p, W, E)
    for name, mat, num in (("M", lf.M, ref.M), ("K", lf.K, ref.K), ("B1", lf.B1, ref.B1)):
        val = np.array(
            [
                [symbolic_number(e, p, Omega_o=W, eta_dot_o=E) for e in mat.row(i)]
                for i in range(mat.rows)
            ]
        )
        out.append(
            compare(
                f"appendix1.derived_vs_linear.{name}",
                "A.14",
                f"{name} derived vs unicyclist.linear (Omega_o = {W}, eta_dot_o = {E})",
                num,
                val,
                1e-9,
                note="unicyclist.linear implements A.14 with the two "
                "corrections; the derivation reproduces it entry by entry.",
            )
        )
    return out


@dataclass(frozen=True)
class DiscCheck:
    """The thin rolling disc through the Kane model against its closed forms."""

    mass: float
    radius: float
    critical_speed: float
    """Closed form sqrt(A m g r / (C (C + m r^2))), rad/s."""
    critical_speed_model: float
    """Where the linearised model's roll mode crosses zero, rad/s."""
    fall_rate: float
    """Closed form sqrt(4 g / (5 r)), 1/s."""
    fall_rate_model: float
    """The model's static fall rate, 1/s."""
    spin_rates: NDArray[np.float64]
    """Spin rates at which the model's roll mode was evaluated, rad/s."""
    roll_mode: NDArray[np.float64]
    """The model's roll mode s^2 there, 1/s^2."""


def disc_check(p: Parameters, *, quick: bool = False) -> DiscCheck:
    """A thin uniform disc (m = 2 kg, r = 0.3 m; frame and turntable 1e-9 of the wheel)
    through the full Kane model (Routh; McDonald 2000).

    Parameters
    ----------
    p : Parameters
        Gives the gravity ``g``.
    quick : bool
        Fewer spin rates for the curve.

    Returns
    -------
    DiscCheck
    """
    m, r = 2.0, 0.3
    d = thin_disc(m, r, g=p.g)
    A, C = m * r**2 / 4, m * r**2 / 2
    Wc = disc_critical_speed(m, r, A, C, d.g)
    model = full_model()
    Wn = brentq(lambda W: roll_growth(model, d, W), 0.3 * Wc, 3 * Wc, xtol=1e-14)
    lat = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    A0, _ = linearise(model, d, 0.0, 0.0)
    fall = float(np.linalg.eigvals(A0[np.ix_(lat, lat)]).real.max())
    W = np.linspace(0, 2 * Wc, 9 if quick else 41)
    return DiscCheck(
        mass=m,
        radius=r,
        critical_speed=Wc,
        critical_speed_model=float(Wn),
        fall_rate=disc_fall_rate(m, r, A, d.g),
        fall_rate_model=fall,
        spin_rates=W,
        roll_mode=np.array([roll_growth(model, d, w) for w in W]),
    )


def disc_comparisons(c: DiscCheck) -> list[Comparison]:
    """The rolling disc's two closed forms beside the model.

    Parameters
    ----------
    c : DiscCheck
        The check.

    Returns
    -------
    list of Comparison
    """
    return [
        compare(
            "appendix1.disc.critical_speed",
            "A.1 check",
            "thin disc Omega_c (rad/s)",
            c.critical_speed,
            c.critical_speed_model,
            1e-6 * c.critical_speed,
            note="Closed form g / (3 r) (McDonald 2000); frame and turntable 1e-9 of the wheel.",
        ),
        compare(
            "appendix1.disc.fall_rate",
            "A.1 check",
            "thin disc fall rate (1/s)",
            c.fall_rate,
            c.fall_rate_model,
            1e-6 * c.fall_rate,
            note="Closed form sqrt(4 g / (5 r)).",
        ),
    ]


def comparisons(
    params: Parameters,
    spec: DesignSpec,
    *,
    quick: bool = False,
    linear_form: derive.SymbolicLinearForm | None = None,
    disc: DiscCheck | None = None,
) -> list[Comparison]:
    """Every appendix 1 comparison, in report order.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        Unused (the appendix checks models, not designs); kept for the common signature.
    quick : bool
        Fewer evaluation points for the disc check.
    linear_form : SymbolicLinearForm, optional
        The derivation, if already made (it takes seconds).
    disc : DiscCheck, optional
        The rolling-disc check, if already made.

    Returns
    -------
    list of Comparison
    """
    lf = linear_form if linear_form is not None else derive.linear_form(derive.derive(exact=False))
    dc = disc if disc is not None else disc_check(params, quick=quick)
    return (
        misprints(lf, params)
        + published_models(params)
        + derived_vs_linear(lf, params)
        + disc_comparisons(dc)
    )
