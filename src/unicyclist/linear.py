"""Linearised equations of motion (thesis appendix 1, A.13 and A.14) as state-space models.

The thesis writes the linear model as

    M x'(t) + K x(t) + B1 u(t) = 0,      so      x' = -M^-1 K x - M^-1 B1 u,

with the seven perturbation states of :data:`unicyclist.states.FULL_STATES`
(Omega, theta_dot, theta, phi_dot, phi, psi_dot, eta_dot) and the inputs wheel motor
torque Gamma_w, turntable motor torque Gamma_t and yaw friction torque F at the contact.
The operating point is upright rolling at wheel speed ``Omega_o`` with the turntable
spinning at ``eta_dot_o`` relative to the frame.

Corrections to the printed A.14, each confirmed by the thesis's own numbers (3.2, 4.2)
and by the Kane derivation of :mod:`unicyclist.mechanics`:

- M(2,1) uses m_f r_f + m_t l_t (3.2 prints m_w in M(1,2));
- K22(3,3) is -f_psi, the viscous coefficient (printed "-f psi_dot").

With ``eta_dot_o = 0`` the full model is block diagonal: :func:`longitudinal` and
:func:`lateral` are its two blocks (A.15.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from unicyclist import states
from unicyclist.mechanics.models import check_operating_point
from unicyclist.params import Parameters

__all__ = [
    "SecondOrderForm",
    "full",
    "full_matrices",
    "lateral",
    "lateral_heading",
    "lateral_reduced",
    "longitudinal",
    "longitudinal_reduced",
]

Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class SecondOrderForm:
    """The thesis's form M x' + K x + B1 u = 0 (A.14) of the full linear model."""

    M: Matrix
    K: Matrix
    B1: Matrix

    @property
    def A(self) -> Matrix:
        return np.asarray(-np.linalg.solve(self.M, self.K) + 0.0, dtype=np.float64)  # -0.0 -> 0.0

    @property
    def B(self) -> Matrix:
        return np.asarray(-np.linalg.solve(self.M, self.B1) + 0.0, dtype=np.float64)


def full_matrices(
    p: Parameters, wheel_speed: float = 0.0, turntable_speed: float = 0.0
) -> SecondOrderForm:
    """M, K and B1 of A.14 for any robot at wheel speed Omega_o and turntable speed."""
    check_operating_point(wheel_speed, turntable_speed)
    W, eta = float(wheel_speed), float(turntable_speed)
    rw = p.r_w
    mfl = p.m_f * p.r_f + p.m_t * p.l_t  # first moment of frame + turntable about the axle

    M = np.zeros((7, 7))
    # longitudinal block M11 (A.14; 3.2 with the m_f correction)
    M[0, 0] = -(p.total_mass * rw**2 + p.I2_W)
    M[0, 1] = M[1, 0] = -mfl * rw
    M[1, 1] = -(p.m_f * p.r_f**2 + p.m_t * p.l_t**2 + p.I2_T + p.I2_F)
    M[2, 2] = 1.0
    # lateral block M22 (A.14; 4.2)
    M[3, 3] = -(
        p.m_w * rw**2
        + p.m_f * (rw + p.r_f) ** 2
        + p.m_t * (rw + p.l_t) ** 2
        + p.I1_W
        + p.I1_F
        + p.I1_T
    )
    M[4, 4] = -1.0
    M[5, 5] = -(p.I3_W + p.I3_F + p.I3_T)
    M[5, 6] = M[6, 5] = -p.I3_T
    M[6, 6] = -p.I3_T

    K = np.zeros((7, 7))
    K[1, 2] = mfl * p.g  # pitch: gravity
    K[2, 1] = -1.0  # theta' = theta_dot
    K[1, 3] = p.I3_T * eta  # K12(2,1): turntable gyroscopic coupling roll rate -> pitch
    K[3, 1] = -p.I3_T * eta  # K21(1,2): pitch rate -> roll
    K[3, 4] = (p.m_w * rw + p.m_f * (rw + p.r_f) + p.m_t * (rw + p.l_t)) * p.g  # roll: gravity
    K[3, 5] = (
        p.m_w * rw**2 + p.m_f * rw * (rw + p.r_f) + p.m_t * rw * (rw + p.l_t) + p.I2_W
    ) * W  # roll: gyroscopic + centripetal moment of yaw rate at wheel speed
    K[4, 3] = 1.0  # phi' = phi_dot
    K[5, 3] = -p.I2_W * W  # yaw: wheel gyroscopic moment of roll rate
    K[5, 5] = -p.f_psi  # yaw: viscous friction (K22(3,3), printed "-f psi_dot")

    B1 = np.zeros((7, 3))
    B1[0, 0] = p.n_w  # wheel motor on the wheel ...
    B1[1, 0] = -p.n_w  # ... and its reaction on the frame
    B1[5, 2] = 1.0  # yaw friction torque at the contact
    B1[6, 1] = -p.n_t  # turntable motor (reaction on the frame enters through M)
    return SecondOrderForm(M=M, K=K, B1=B1)


def _ss(
    A: Matrix, B: Matrix, state_names: tuple[str, ...], input_names: tuple[str, ...], name: str
) -> control.StateSpace:
    n = A.shape[0]
    return control.ss(
        A,
        B,
        np.eye(n),
        np.zeros((n, B.shape[1])),
        states=list(state_names),
        inputs=list(input_names),
        outputs=list(state_names),
        name=name,
    )


def full(
    p: Parameters, wheel_speed: float = 0.0, turntable_speed: float = 0.0
) -> control.StateSpace:
    """The seven-state linear model of A.14 (all states measured, C = I)."""
    f = full_matrices(p, wheel_speed, turntable_speed)
    return _ss(f.A, f.B, states.FULL_STATES, states.FULL_INPUTS, "unicycle")


def _block(sys: control.StateSpace, st: tuple[str, ...], inp: tuple[str, ...], name: str):
    si = states.index(states.FULL_STATES, *st)
    ii = states.index(states.FULL_INPUTS, *inp)
    A = np.asarray(sys.A)[np.ix_(si, si)]
    B = np.asarray(sys.B)[np.ix_(si, ii)]
    return _ss(A, B, st, inp, name)


def longitudinal(p: Parameters) -> control.StateSpace:
    """Decoupled longitudinal model of 3.2: states [Omega, theta_dot, theta], input Gamma_w."""
    return _block(
        full(p, 0.0, 0.0), states.LONGITUDINAL_STATES, states.LONGITUDINAL_INPUTS, "longitudinal"
    )


def longitudinal_reduced(p: Parameters) -> control.StateSpace:
    """Reduced plant of 3.5.1: states [theta_dot, theta], input Gamma_w."""
    return _block(
        full(p, 0.0, 0.0),
        states.LONGITUDINAL_REDUCED_STATES,
        states.LONGITUDINAL_INPUTS,
        "longitudinal_reduced",
    )


def lateral(p: Parameters, wheel_speed: float) -> control.StateSpace:
    """Decoupled lateral model of 4.2 at wheel speed Omega_o: states
    [phi_dot, phi, psi_dot, eta_dot], inputs [Gamma_t, F]."""
    return _block(
        full(p, wheel_speed, 0.0), states.LATERAL_STATES, states.LATERAL_INPUTS, "lateral"
    )


def lateral_reduced(p: Parameters, wheel_speed: float) -> control.StateSpace:
    """Reduced plant of 4.7.2: states [phi_dot, phi, psi_dot], input Gamma_t."""
    return _block(
        full(p, wheel_speed, 0.0),
        states.LATERAL_REDUCED_STATES,
        ("Gamma_t",),
        "lateral_reduced",
    )


def lateral_heading(p: Parameters, wheel_speed: float) -> control.StateSpace:
    """Lateral model with heading appended (4.8.2, 5.2.2): states
    [phi_dot, phi, psi_dot, eta_dot, psi], inputs [Gamma_t, F]."""
    lat = lateral(p, wheel_speed)
    A = np.zeros((5, 5))
    A[:4, :4] = lat.A
    A[4, 2] = 1.0  # psi' = psi_dot
    B = np.zeros((5, 2))
    B[:4, :] = lat.B
    return _ss(A, B, states.LATERAL_HEADING_STATES, states.LATERAL_INPUTS, "lateral_heading")
