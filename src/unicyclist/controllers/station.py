"""Station keeping: the extended Kalman filter and the nonlinear MPC in one sampled controller.

:class:`StationKeeper` runs every sample period ``T`` of the loop: the EKF of
:mod:`unicyclist.controllers.ekf` predicts over the last sample with the torques it
commanded and corrects with the new measurements; every ``interval / T`` samples the
MPC of :mod:`unicyclist.controllers.nmpc` (damped real-time Gauss-Newton iterations
from the previous plan, or IPOPT solves to convergence) plans from the estimate and its first torque is held until the
next plan. When its command reaches the motors is the loop's business
(:attr:`unicyclist.sim.loop.LoopSettings.computation_delay`, zero by default); the
solve times are recorded and reported.

A :class:`HoldPlan` gives the MPC its reference over time: a wheel speed, and either a
hold point for the contact point or none (riding: position unweighted).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.ekf import EKFSettings, StationEKF
from unicyclist.controllers.nmpc import MPCSettings, RealTimeMPC, StationMPC
from unicyclist.errors import ControllerError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import Parameters

if TYPE_CHECKING:
    from unicyclist.sim.sensors import SensorConfig

__all__ = ["MEASURED_STATES", "HoldPlan", "StationKeeper", "hold_here", "stop_and_hold_plan"]

Array = NDArray[np.float64]

MEASURED_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
)
"""States with a sensor in chapter 2 (tachometers, gyros, inclinometers, heading)."""

_I = {n: i for i, n in enumerate(NONLINEAR_STATES)}


@dataclass(frozen=True)
class HoldPlan:
    """The MPC's reference as a function of time and the estimate.

    ``wheel_speed(t)`` is the wheel speed to hold (rad/s); ``hold(t)`` says whether the
    contact point is held (at the estimate where holding began) or free.
    """

    wheel_speed: Callable[[float], float]
    hold: Callable[[float], bool]


def hold_here() -> HoldPlan:
    """Station keeping: zero wheel speed, the contact point held from the start."""
    return HoldPlan(wheel_speed=lambda t: 0.0, hold=lambda t: True)


def stop_and_hold_plan(
    speed: float, ride: float, decelerate: float, hold: float, accelerate: float
) -> HoldPlan:
    """Ride at ``speed`` for ``ride`` s, ramp to zero over ``decelerate`` s, hold the
    contact point for ``hold`` s, ramp back to ``speed`` over ``accelerate`` s."""
    for k, v in (
        ("ride", ride),
        ("decelerate", decelerate),
        ("hold", hold),
        ("accelerate", accelerate),
    ):
        if not (math.isfinite(v) and v > 0):
            raise ControllerError(f"stop-and-hold {k} = {v!r} s must be positive")
    t1 = ride
    t2 = t1 + decelerate
    t3 = t2 + hold

    def w(t: float) -> float:
        if t < t1:
            return speed
        if t < t2:
            return speed * (1.0 - (t - t1) / decelerate)
        if t < t3:
            return 0.0
        return speed * min(1.0, (t - t3) / accelerate)

    return HoldPlan(wheel_speed=w, hold=lambda t: t2 <= t < t3)


class StationKeeper:
    """EKF plus nonlinear MPC, called once per sample (see the module docstring).

    Parameters
    ----------
    params
        The robot.
    limits
        Motor torque limits ``{"Gamma_w", "Gamma_t"}``, N m.
    sensors
        The sensors' noise (the filter's measurement noise).
    sample_period
        The loop's sample period T, s.
    kinematic_friction
        Coulomb yaw friction level known to the model, N m.
    mpc
        MPC settings; ``mpc.interval`` must be a whole number of sample periods.
    method
        ``"rti"`` (real-time Gauss-Newton iterations from the previous plan) or ``"ipopt"``
        (each plan solved to convergence).
    plan
        The reference (default :func:`hold_here`).
    ekf
        Process noise of the filter.

    Raises
    ------
    ControllerError
        On a sample period that is not positive, an unknown method or an interval that is
        not a multiple of T.
    """

    def __init__(
        self,
        params: Parameters,
        limits: dict[str, float],
        sensors: SensorConfig,
        sample_period: float,
        *,
        kinematic_friction: float = 0.0,
        mpc: MPCSettings | None = None,
        method: str = "rti",
        plan: HoldPlan | None = None,
        ekf: EKFSettings | None = None,
    ) -> None:
        ms = mpc or MPCSettings()
        if not (
            isinstance(sample_period, int | float)
            and math.isfinite(sample_period)
            and sample_period > 0
        ):
            raise ControllerError(f"sample period = {sample_period!r} s must be positive")
        ratio = ms.interval / sample_period
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ControllerError(
                f"MPC interval {ms.interval:g} s must be a whole number of sample periods "
                f"({sample_period:g} s)"
            )
        self.every = round(ratio)
        if method == "rti":
            self.mpc: Any = RealTimeMPC(params, limits, kinematic_friction, ms)
        elif method == "ipopt":
            self.mpc = StationMPC(params, limits, kinematic_friction, ms)
        else:
            raise ControllerError(f"MPC method {method!r}: expected 'rti' or 'ipopt'")
        self.method = method
        meas = {k: float(sensors.noise_std.get(k, 0.0)) for k in MEASURED_STATES}
        self.ekf = StationEKF(
            params, sample_period, meas, kinematic_friction, ekf, compiled=ms.compiled
        )
        self.meas_idx = np.array([_I[k] for k in MEASURED_STATES])
        self.plan = plan or hold_here()
        self.T = sample_period
        self.u = np.zeros(2)
        self.k = 0
        self.hold_point: Array | None = None
        self.solve_seconds: list[float] = []
        self.failures = 0
        self.estimates: list[Array] = []

    def reset(self, x0: Array) -> None:
        """Start a run from the (partly known) initial state ``x0``."""
        self.ekf.reset(x0)
        self.mpc.reset()
        self.u = np.zeros(2)
        self.k = 0
        self.hold_point = None
        self.solve_seconds = []
        self.failures = 0
        self.estimates = []

    def step(self, t: float, y: Array) -> Array:
        """Motor commands (Gamma_w, Gamma_t) from the measurements ``y`` (12 entries)."""
        if self.k > 0:
            self.ekf.predict(self.u)
        self.ekf.update(np.asarray(y, float)[self.meas_idx])
        xh = self.ekf.x
        self.estimates.append(xh.copy())
        if self.k % self.every == 0:
            ref = np.zeros(len(NONLINEAR_STATES))
            ref[_I["Omega"]] = self.plan.wheel_speed(t)
            holding = self.plan.hold(t)
            if holding:
                if self.hold_point is None:
                    self.hold_point = xh[[_I["x"], _I["y"]]].copy()
                ref[_I["x"]], ref[_I["y"]] = self.hold_point
            else:
                self.hold_point = None
            sol = self.mpc.solve(xh, ref, 1.0 if holding else 0.0)
            self.solve_seconds.append(sol.seconds)
            if not sol.success:
                self.failures += 1
            self.u = np.asarray(sol.command, float)
        self.k += 1
        return self.u

    def report(self) -> dict[str, Any]:
        """Solve times and estimates of the run so far."""
        return {
            "solve_seconds": np.array(self.solve_seconds),
            "estimates": np.array(self.estimates),
            "failures": self.failures,
            "cold_starts": getattr(self.mpc, "cold_starts", len(self.solve_seconds)),
            "ipopt_solves": getattr(self.mpc, "ipopt_solves", len(self.solve_seconds)),
            "iterations": np.array(getattr(self.mpc, "iterations", []), dtype=int),
        }
