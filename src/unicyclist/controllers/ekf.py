"""Extended Kalman filter on the full nonlinear model, with dead reckoning of position.

The sensors of chapter 2 measure the wheel and turntable rates (tachometers), pitch and
roll (inclinometers), the three body rates (gyros) and the heading; nothing measures
where the contact point is. The filter propagates all twelve states of
:data:`unicyclist.mechanics.models.NONLINEAR_STATES` through the exact discrete model (the
same RK4 step as the predictive controller, with the smoothed Coulomb friction), so the
contact point ``x, y`` (and the wheel and turntable angles) are integrated from the
estimated wheel rate and heading: dead reckoning, whose covariance grows without bound.

Each sample, in textbook form (filterpy's ``predict`` and ``update``)::

    x- = F(x+, u),            P- = A P+ A^T + Q          (A = dF/dx at x+, u)
    K  = P- H^T (H P- H^T + R)^-1
    x+ = x- + K (y - H x-),   P+ = (I - K H) P- (I - K H)^T + K R K^T   (Joseph form)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.nmpc import discrete_step
from unicyclist.errors import ControllerError
from unicyclist.mechanics.casadi_codegen import compiled as compiled_function
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import Parameters

__all__ = ["EKFSettings", "StationEKF"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class EKFSettings:
    """Process noise of :class:`StationEKF` (standard deviations per sample)."""

    process_std: dict[str, float] = field(
        default_factory=lambda: {
            "Omega": 0.05,
            "theta_dot": 0.02,
            "theta": 1e-4,
            "phi_dot": 0.02,
            "phi": 1e-4,
            "psi_dot": 0.05,
            "psi": 1e-4,
            "eta_dot": 0.05,
            "eta": 1e-4,
            "chi": 1e-4,
            "x": 1e-5,
            "y": 1e-5,
        }
    )
    """Per state, in the state's unit per sample; the yaw rate's is large because the
    filter's smoothed friction does not model stiction."""
    initial_std: float = 0.01
    """Initial standard deviation of every state (position starts known: zero)."""

    def __post_init__(self) -> None:
        v0 = self.initial_std
        if isinstance(v0, bool) or not (
            isinstance(v0, int | float) and math.isfinite(v0) and v0 >= 0
        ):
            raise ControllerError(f"EKF initial_std = {v0!r} must be a number >= 0")
        for k, v in self.process_std.items():
            if k not in NONLINEAR_STATES:
                raise ControllerError(f"EKF process noise for {k!r}: not one of {NONLINEAR_STATES}")
            if not (math.isfinite(v) and v >= 0):
                raise ControllerError(f"EKF process noise for {k!r} = {v!r} must be >= 0")


class StationEKF:
    """EKF of the twelve full-model states from the chapter 2 sensors.

    Parameters
    ----------
    params
        The robot.
    sample_period
        Filter step, s (the controller's sample period).
    measured
        Names of the measured states, each with its noise standard deviation (the
        sensor configuration's ``noise_std``); a zero deviation is floored at 1e-6.
    kinematic_friction
        Coulomb yaw friction level of the model, N m.
    settings
        Process noise.
    substeps
        Runge-Kutta steps per sample of the prediction.
    compiled
        Compile the prediction and its Jacobian to C
        (:mod:`unicyclist.mechanics.casadi_codegen`); ``"cached"``: only if the library
        is already cached.

    Raises
    ------
    ControllerError
        If a measured name is not a state.
    """

    def __init__(
        self,
        params: Parameters,
        sample_period: float,
        measured: dict[str, float],
        kinematic_friction: float = 0.0,
        settings: EKFSettings | None = None,
        substeps: int = 1,
        compiled: bool | str = False,
    ) -> None:
        s = settings or EKFSettings()
        for k in measured:
            if k not in NONLINEAR_STATES:
                raise ControllerError(f"measured state {k!r} is not one of {NONLINEAR_STATES}")
        n = len(NONLINEAR_STATES)
        self.n = n
        F = discrete_step(params, sample_period, substeps, kinematic_friction)
        x = ca.SX.sym("x", n)
        u = ca.SX.sym("u", 2)
        xn = F(x, u)
        f = ca.Function("station_ekf_predict", [x, u], [xn, ca.jacobian(xn, x)])
        self._f = compiled_function(f, build=compiled is True) if compiled else f
        self.idx = np.array([NONLINEAR_STATES.index(k) for k in measured], dtype=int)
        self.H = np.eye(n)[self.idx]
        self.R = np.diag([max(float(v), 1e-6) ** 2 for v in measured.values()])
        self.Q = np.diag([float(s.process_std.get(k, 0.0)) ** 2 for k in NONLINEAR_STATES])
        self.P0 = np.eye(n) * s.initial_std**2
        for k in ("x", "y"):
            self.P0[NONLINEAR_STATES.index(k), NONLINEAR_STATES.index(k)] = 1e-12
        self.x = np.zeros(n)
        self.P = self.P0.copy()

    def reset(self, x0: Array) -> None:
        """Start from ``x0`` with the initial covariance."""
        self.x = np.asarray(x0, float).copy()
        self.P = self.P0.copy()

    def predict(self, u: Array) -> None:
        """Propagate over one sample under the held motor torques ``u`` (2)."""
        xn, A = self._f(self.x, np.asarray(u, float))
        A = np.asarray(A)
        self.x = np.asarray(xn).ravel()
        self.P = A @ self.P @ A.T + self.Q

    def update(self, y: Array) -> None:
        """Correct with the measurements ``y`` of the measured states (their order)."""
        H, R, P = self.H, self.R, self.P
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # P H^T S^-1 (S, P symmetric)
        self.x = self.x + K @ (np.asarray(y, float) - self.x[self.idx])
        IKH = np.eye(self.n) - K @ H
        self.P = IKH @ P @ IKH.T + K @ R @ K.T
