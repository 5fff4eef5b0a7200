"""Lateral (roll, yaw and heading) controller of chapter 4.

Structure (figure 4.8.2.1): an inner LQG regulator on the reduced plant
[phi_dot, phi, psi_dot] (4.7.2), with the turntable rate eta_dot left out of the feedback,
and an outer heading loop with a negative gain K_psi on psi_c - psi, i.e. positive
feedback, because of the non-minimum-phase zero of psi_dot/Gamma_t (4.8.2).

The turntable-rate integrator (eigenvalue 0 with eigenvector along eta_dot) is never fed
back: its column of A is zero for every robot, so it stays at s = 0 in every closed loop.
Stability is judged on the other modes, and the turntable mode is reported apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from unicyclist import linear, states
from unicyclist.design.kalman import KalmanResult, kalman
from unicyclist.design.loops import close_loop, poles
from unicyclist.design.lqr import LQRResult, lqr
from unicyclist.design.spec import LateralSpec
from unicyclist.params import Parameters

__all__ = ["LateralDesign", "design_lateral", "drop_turntable_mode"]

Matrix = NDArray[np.float64]
MEASURED = states.LATERAL_REDUCED_STATES  # the inner loop's sensors (all reduced states)


@dataclass(frozen=True)
class LateralDesign:
    """The chapter 4 controller at one wheel speed."""

    wheel_speed: float
    plant: control.StateSpace
    """Lateral model with heading, [phi_dot, phi, psi_dot, eta_dot, psi] (4.2, 4.8.2)."""
    reduced_plant: control.StateSpace
    """Inner-loop plant [phi_dot, phi, psi_dot] with input Gamma_t (4.7.2)."""
    lqr: LQRResult
    """Gamma_t = -G x_lr (4.7.2.1)."""
    kalman: KalmanResult
    """Reduced-order filter, noise through the input (4.7.2.2)."""
    heading_gain: float
    """K_psi on psi_c - psi (4.8.2)."""
    compensator: control.StateSpace
    """Controller with all loops open (4.9): inputs psi_c, phi_dot, phi, psi_dot, psi;
    output Gamma_t; states phi_dot_hat, phi_hat, psi_dot_hat."""
    inner_loop_lqr: control.StateSpace
    """Reduced plant with the LQR closed: external torque u -> [phi_dot, phi, psi_dot]."""
    inner_loop_lqg: control.StateSpace
    """Lateral plant (4 states) with the LQG inner loop closed: u -> states (4.8.1)."""
    closed_loop: control.StateSpace
    """Plant and compensator: inputs psi_c, F; outputs the plant states and Gamma_t."""

    @property
    def closed_loop_poles(self) -> NDArray[np.complex128]:
        """Closed-loop poles without the turntable-rate mode at s = 0."""
        return poles(drop_turntable_mode(self.closed_loop))

    @property
    def heading_loop_poles(self) -> NDArray[np.complex128]:
        """Closed-loop poles other than the filter's, which the heading loop cannot move
        (appendix 2): the four of 4.8.2."""
        out = list(self.closed_loop_poles)
        for f in self.kalman.poles:
            j = int(np.argmin([abs(f - z) for z in out]))
            out.pop(j)
        return np.asarray(out)

    @property
    def stable(self) -> bool:
        return bool(np.all(self.closed_loop_poles.real < 0))

    @property
    def heading_loop(self) -> control.StateSpace:
        """Open heading loop -K_psi * psi/u with the LQG inner loop closed (4.8.2)."""
        cl = self.inner_loop_lqg
        A, B = np.asarray(cl.A), np.asarray(cl.B)
        n = A.shape[0]
        # append psi' = psi_dot
        ipd = cl.output_labels.index("psi_dot")
        Aa = np.zeros((n + 1, n + 1))
        Aa[:n, :n] = A
        Aa[n, :] = np.append(np.asarray(cl.C)[ipd], 0.0)
        Ba = np.vstack([B, [[0.0]]])
        Ca = np.zeros((1, n + 1))
        Ca[0, n] = 1.0
        return control.ss(Aa, Ba * self.heading_gain, Ca, [[0.0]])


def drop_turntable_mode(sys: control.StateSpace) -> control.StateSpace:
    """Remove the state ``eta_dot`` (whose column of A is zero, so it drives nothing)."""
    labels = list(sys.state_labels)
    if "eta_dot" not in labels:
        return sys
    k = labels.index("eta_dot")
    A = np.asarray(sys.A)
    if np.any(A[np.arange(A.shape[0]) != k, k] != 0):
        return sys  # the state feeds something: keep it
    keep = [i for i in range(len(labels)) if i != k]
    return control.ss(
        A[np.ix_(keep, keep)],
        np.asarray(sys.B)[keep],
        np.asarray(sys.C)[:, keep],
        sys.D,
        states=[labels[i] for i in keep],
        inputs=list(sys.input_labels),
        outputs=list(sys.output_labels),
    )


def design_lateral(p: Parameters, spec: LateralSpec | None = None) -> LateralDesign:
    """Design the chapter 4 controller for robot ``p`` at ``spec.wheel_speed``."""
    spec = spec or LateralSpec()
    W = spec.wheel_speed
    plant = linear.lateral_heading(p, W)
    red = linear.lateral_reduced(p, W)
    A_lr, B_lr = np.asarray(red.A), np.asarray(red.B)
    C_lr = np.eye(3)
    what = f"reduced lateral plant at wheel speed {W:g} rad/s"
    reg = lqr(A_lr, B_lr, spec.Q, spec.R, what=what)  # 4.7.2.1
    filt = kalman(A_lr, B_lr, C_lr, spec.process_intensity, spec.sensor_covariance, what=what)
    G, H = reg.gain.reshape(1, 3), filt.gain
    kpsi = spec.heading_gain
    A_f = A_lr - B_lr @ G - H @ C_lr

    # 4.9: compensator with all loops open, heading error e = psi_c - psi
    #   x_hat' = (A_lr - B_lr G - H C_lr) x_hat + H y_lr + B_lr K_psi e
    #   Gamma_t = -G x_hat + K_psi e
    Bk = np.hstack([B_lr * kpsi, H, -B_lr * kpsi])
    Dk = np.hstack([[[kpsi]], np.zeros((1, 3)), [[-kpsi]]])
    comp = control.ss(
        A_f,
        Bk,
        -G,
        Dk,
        states=[f"{s}_hat" for s in MEASURED],
        inputs=["psi_c", *MEASURED, "psi"],
        outputs=["Gamma_t"],
        name="lateral_compensator",
    )

    # inner LQR loop alone (4.7.2.1, figure 4.7.2.1.2)
    inner_lqr = control.ss(
        A_lr - B_lr @ G,
        B_lr,
        np.eye(3),
        np.zeros((3, 1)),
        states=list(MEASURED),
        inputs=["u"],
        outputs=list(MEASURED),
        name="lateral_lqr",
    )
    # inner LQG loop with the turntable state (4.8.1): Gamma_t = u - G x_hat
    lat = linear.lateral(p, W)
    inner_comp = control.ss(
        A_f,
        np.hstack([B_lr, H]),
        -G,
        np.hstack([[[1.0]], np.zeros((1, 3))]),
        states=[f"{s}_hat" for s in MEASURED],
        inputs=["u", *MEASURED],
        outputs=["Gamma_t"],
    )
    lat_t = control.ss(
        lat.A,
        np.asarray(lat.B)[:, :1],
        lat.C,
        np.zeros((4, 1)),
        states=list(lat.state_labels),
        inputs=["Gamma_t"],
        outputs=list(lat.output_labels),
    )
    inner_lqg = close_loop(lat_t, inner_comp)
    inner_lqg = control.ss(
        inner_lqg.A,
        inner_lqg.B,
        np.asarray(inner_lqg.C)[:4],
        np.zeros((4, 1)),
        states=list(inner_lqg.state_labels),
        inputs=["u"],
        outputs=list(lat.output_labels),
    )
    return LateralDesign(
        wheel_speed=W,
        plant=plant,
        reduced_plant=red,
        lqr=reg,
        kalman=filt,
        heading_gain=kpsi,
        compensator=comp,
        inner_loop_lqr=inner_lqr,
        inner_loop_lqg=inner_lqg,
        closed_loop=close_loop(plant, comp),
    )
