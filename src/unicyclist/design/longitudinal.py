"""Longitudinal (pitch and wheel-speed) controller of chapter 3.

Structure (figure 3.8.1): an inner LQG regulator on the reduced plant [theta_dot, theta]
(3.5, 3.7) and an outer wheel-speed loop through a lag network K1(s) with a negative
gain K0 on the error Omega_c - Omega, i.e. positive feedback (3.6). The non-minimum-phase
zero of Omega/Gamma_w (3.4) would pull the wheel-rolling integrator into the right half
plane under negative feedback.

Also here: the LQG/LTR design with the wheel tachometer as the only sensor that 3.1
rejects, so that the reason for the structure above can be shown (figure 3.1.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from unicyclist import linear
from unicyclist.design.kalman import KalmanResult, kalman
from unicyclist.design.loops import close_loop, poles
from unicyclist.design.lqr import LQRResult, lqr
from unicyclist.design.spec import LongitudinalSpec
from unicyclist.params import Parameters

__all__ = [
    "LTRDesign",
    "LongitudinalDesign",
    "design_longitudinal",
    "design_ltr",
    "lag_network",
]

Matrix = NDArray[np.float64]


def lag_network(spec: LongitudinalSpec) -> control.StateSpace:
    """K1(s) = (b0 s + b1) / (a0 s + a1) as a one-state system (3.6).

    Realisation: x_c' = -(a1/a0) x_c + e,  v = c x_c + (b0/a0) e,
    with c = (b1 - b0 a1 / a0) / a0.
    """
    b0, b1 = spec.lag_numerator
    a0, a1 = spec.lag_denominator
    pole = a1 / a0
    return control.ss(
        [[-pole]],
        [[1.0]],
        [[(b1 - b0 * pole) / a0]],
        [[b0 / a0]],
        states=["x_c"],
        inputs=["e"],
        outputs=["v"],
        name="lag",
    )


@dataclass(frozen=True)
class LongitudinalDesign:
    """The chapter 3 controller for one robot, with the loops it is judged by."""

    plant: control.StateSpace
    """Decoupled longitudinal model (3.2)."""
    reduced_plant: control.StateSpace
    """Inner-loop plant [theta_dot, theta] (3.5.1)."""
    lqr: LQRResult
    """Reduced-order regulator, Gamma_w = -g x_lr (3.5.2)."""
    kalman: KalmanResult
    """Reduced-order filter, noise through the input (3.7)."""
    lag: control.StateSpace
    """Lag network K1(s) (3.6)."""
    outer_gain: float
    """K0 on Omega_c - Omega."""
    inner_loop: control.StateSpace
    """Plant with the LQR inner loop closed: external torque -> all states (3.6)."""
    compensator: control.StateSpace
    """Controller with all loops open (3.11): inputs Omega_c, Omega, theta_dot, theta;
    output Gamma_w; states x_c, theta_dot_hat, theta_hat."""
    closed_loop: control.StateSpace
    """Plant and compensator, Omega_c -> states and Gamma_w (3.8, 3.9)."""
    closed_loop_lqr: control.StateSpace
    """The same with the true states fed back instead of the estimates (3.6)."""

    @property
    def uncompensated_loop(self) -> control.StateSpace:
        """Omega / Gamma with the LQR inner loop closed (figure 3.6.1, 3.6.2)."""
        return _channel(self.inner_loop, "u", "Omega")

    @property
    def compensated_loop(self) -> control.StateSpace:
        """K0 K1(s) Omega/Gamma: the outer loop transfer function (figure 3.6.4)."""
        return self.outer_gain * control.series(self.lag, self.uncompensated_loop)

    @property
    def closed_loop_poles(self) -> NDArray[np.complex128]:
        return poles(self.closed_loop)

    @property
    def outer_loop_poles(self) -> NDArray[np.complex128]:
        """Closed-loop poles without the filter (3.6: lag, Omega loop, LQR)."""
        return poles(self.closed_loop_lqr)

    @property
    def stable(self) -> bool:
        return bool(np.all(self.closed_loop_poles.real < 0))


def _channel(sys: control.StateSpace, inp: str, out: str) -> control.StateSpace:
    i = sys.input_labels.index(inp)
    o = sys.output_labels.index(out)
    return control.ss(sys.A, np.asarray(sys.B)[:, [i]], np.asarray(sys.C)[[o], :], [[0.0]])


def _state_feedback(
    reduced_gain: Matrix, lag: control.StateSpace, k0: float, *, name: str
) -> control.StateSpace:
    """Compensator that feeds back the true reduced states (no filter)."""
    g = reduced_gain.reshape(1, 2)
    Ac, Bc, Cc, Dc = (np.asarray(m, float) for m in (lag.A, lag.B, lag.C, lag.D))
    return control.ss(
        Ac,
        np.hstack([Bc * k0, -Bc * k0, np.zeros((1, 2))]),
        Cc,
        np.hstack([Dc * k0, -Dc * k0, -g]),
        states=["x_c"],
        inputs=["Omega_c", "Omega", "theta_dot", "theta"],
        outputs=["Gamma_w"],
        name=name,
    )


def design_longitudinal(p: Parameters, spec: LongitudinalSpec | None = None) -> LongitudinalDesign:
    """Design the chapter 3 controller for robot ``p`` with the choices ``spec``."""
    spec = spec or LongitudinalSpec()
    plant = linear.longitudinal(p)
    red = linear.longitudinal_reduced(p)
    A_lr, B_lr = np.asarray(red.A), np.asarray(red.B)
    C_lr = np.eye(2)
    reg = lqr(A_lr, B_lr, spec.Q, spec.R, what="reduced longitudinal plant")  # 3.5.2
    filt = kalman(
        A_lr,
        B_lr,
        C_lr,
        spec.process_intensity,
        spec.sensor_covariance,
        what="reduced longitudinal plant",
    )  # 3.7
    g, H = reg.gain.reshape(1, 2), filt.gain
    lag = lag_network(spec)
    k0 = spec.outer_gain
    Ac, Bc, Cc, Dc = (np.asarray(m, float) for m in (lag.A, lag.B, lag.C, lag.D))

    # 3.11: compensator with all loops open; e = Omega_c - Omega
    #   x_c'   = A_c x_c + B_c K0 e
    #   Gamma  = C_c x_c + D_c K0 e - g x_hat
    #   x_hat' = (A_lr - B_lr g - H C_lr) x_hat + B_lr (C_c x_c + D_c K0 e) + H y_lr
    Ak = np.block([[Ac, np.zeros((1, 2))], [B_lr @ Cc, A_lr - B_lr @ g - H @ C_lr]])
    Bk = np.block(
        [
            [Bc * k0, -Bc * k0, np.zeros((1, 2))],
            [B_lr @ Dc * k0, -B_lr @ Dc * k0, H],
        ]
    )
    Ck = np.hstack([Cc, -g])
    Dk = np.hstack([Dc * k0, -Dc * k0, np.zeros((1, 2))])
    comp = control.ss(
        Ak,
        Bk,
        Ck,
        Dk,
        states=["x_c", "theta_dot_hat", "theta_hat"],
        inputs=["Omega_c", "Omega", "theta_dot", "theta"],
        outputs=["Gamma_w"],
        name="longitudinal_compensator",
    )

    # 3.6: inner LQR loop closed on the full model, external torque u
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    G_full = np.hstack([[[0.0]], g])  # g acts on [theta_dot, theta]
    inner = control.ss(
        A - B @ G_full,
        B,
        np.eye(3),
        np.zeros((3, 1)),
        states=list(plant.state_labels),
        inputs=["u"],
        outputs=list(plant.output_labels),
        name="longitudinal_inner",
    )
    return LongitudinalDesign(
        plant=plant,
        reduced_plant=red,
        lqr=reg,
        kalman=filt,
        lag=lag,
        outer_gain=k0,
        inner_loop=inner,
        compensator=comp,
        closed_loop=close_loop(plant, comp),
        closed_loop_lqr=close_loop(plant, _state_feedback(g, lag, k0, name="lqr_feedback")),
    )


@dataclass(frozen=True)
class LTRDesign:
    """LQG/LTR with the wheel tachometer Omega as the only sensor (3.1, figure 3.1.1)."""

    lqr: LQRResult
    kalman: KalmanResult
    compensator: control.StateSpace
    """K(s) on the error Omega_c - Omega; output Gamma_w."""
    closed_loop: control.StateSpace
    """Omega_c -> Omega."""
    recovery_weight: float

    @property
    def stable(self) -> bool:
        return bool(np.all(poles(self.closed_loop).real < 0))


def design_ltr(
    p: Parameters,
    *,
    filter_intensity: float = 1.0,
    sensor_intensity: float = 1.0,
    recovery_weight: float = 1e-6,
) -> LTRDesign:
    """The square LQG/LTR design that 3.1 rejects.

    The target loop is the Kalman filter loop with process noise at the plant input
    (intensity ``filter_intensity``, sensor noise ``sensor_intensity``); the regulator
    recovers it with the cheap-control weights Q = C'C, R = ``recovery_weight``. The
    thesis states no weights for this design; these are the textbook choices. The
    non-minimum-phase zero of Omega/Gamma_w prevents recovery, which is the point.
    """
    plant = linear.longitudinal(p)
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    C = np.array([[1.0, 0.0, 0.0]])
    filt = kalman(A, B, C, filter_intensity, sensor_intensity, what="tachometer-only plant")
    reg = lqr(A, B, C.T @ C, recovery_weight, what="tachometer-only plant")
    G, H = reg.gain, filt.gain
    # observer-based compensator on e = Omega_c - Omega (negative feedback):
    # x_hat' = (A - B G - H C) x_hat + H e,  Gamma = G x_hat   (K(s) = G (sI - A + BG + HC)^-1 H)
    comp = control.ss(
        A - B @ G - H @ C,
        H,
        G,
        [[0.0]],
        inputs=["e"],
        outputs=["Gamma_w"],
        name="ltr",
    )
    loop = control.series(comp, control.ss(A, B, C, [[0.0]]))
    cl = control.feedback(loop, 1.0)
    return LTRDesign(
        lqr=reg, kalman=filt, compensator=comp, closed_loop=cl, recovery_weight=recovery_weight
    )
