"""The two motors between the digital controller and the plant (thesis 2.2).

Commands are motor torques (the plant multiplies by the gear ratios ``n_w``, ``n_t`` of
:class:`unicyclist.params.Parameters`). Each motor saturates at a torque limit and may
follow its command through a first-order lag with the motor's mechanical time constant.

Chapter 2 gives the motors' ratings as voltage and current (wheel M0301: 24 V, 16.5 A;
turntable M080: 40.3 V, 5 A) but no torque constants, so no torque limit follows from it
alone. The limits are therefore settings: the default is no limit (the thesis's linear
simulations), and :meth:`ActuatorConfig.from_ratings` turns a rated current and a torque
constant (N m/A, from a motor's data sheet) into one.

A motor may also have a top (no-load) speed, rad/s at its shaft. It then follows the
torque-speed line of a DC motor at a fixed supply voltage: in the direction of its motion
it delivers at most ``peak (1 - |omega| / omega_max)`` (the peak torque at standstill,
none at or above the top speed), and up to the peak torque when braking
(:func:`unicyclist.sim.engine.speed_limited`, applied to each sample's command). The
shaft speed follows from the plant state through the gear ratio (:data:`MOTOR_SPEEDS`):
the wheel motor turns the wheel relative to the frame, ``omega_w = n_w (Omega -
theta_dot)``; the turntable motor turns the turntable relative to the frame, and since a
positive ``Gamma_t`` drives ``eta_dot`` negative, ``omega_t = -n_t eta_dot`` (so that
``Gamma omega > 0`` is the motor doing work on its load in both cases).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


from unicyclist.errors import SimulationError

__all__ = ["ACTUATOR_PRESETS", "MOTOR_SPEEDS", "ActuatorConfig", "actuator_preset"]

# 2.2.1: mechanical time constants of the turntable and wheel motors.
ACTUATOR_PRESETS: dict[str, dict[str, float]] = {
    "thesis": {"Gamma_w_time_constant": 0.019, "Gamma_t_time_constant": 0.00924},
}

# Motor shaft speed of each input: (coefficients of the plant's total rates, gear ratio).
MOTOR_SPEEDS: dict[str, tuple[dict[str, float], str]] = {
    "Gamma_w": ({"Omega": 1.0, "theta_dot": -1.0}, "n_w"),
    "Gamma_t": ({"eta_dot": -1.0}, "n_t"),
}


@dataclass(frozen=True)
class ActuatorConfig:
    """Torque limits (N m, motor side) and first-order lags (s) per plant input name."""

    limits: dict[str, float] = field(default_factory=dict)
    """Largest |motor torque| per input; absent: unlimited."""
    time_constants: dict[str, float] = field(default_factory=dict)
    """First-order lag per input; absent or 0: the torque follows the command at once."""
    speed_limits: dict[str, float] = field(default_factory=dict)
    """Top (no-load) speed per input, rad/s at the motor shaft; absent: unlimited."""

    def __post_init__(self) -> None:
        for k, v in self.speed_limits.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v <= 0:
                raise SimulationError(f"top speed for {k!r} = {v!r} rad/s must be positive")
            if k not in MOTOR_SPEEDS:
                raise SimulationError(
                    f"top speed for {k!r}: only the motors {', '.join(MOTOR_SPEEDS)} have one"
                )
            if math.isfinite(v) and not math.isfinite(self.limits.get(k, math.inf)):
                raise SimulationError(
                    f"top speed for {k!r} = {v!r} rad/s needs a finite torque limit for "
                    f"{k!r} (the peak torque of its torque-speed line)"
                )
        for k, v in self.limits.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v <= 0:
                raise SimulationError(f"torque limit for {k!r} = {v!r} N m must be positive")
        for k, v in self.time_constants.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise SimulationError(f"time constant for {k!r} = {v!r} s must be finite")
            if v < 0:
                raise SimulationError(f"time constant for {k!r} = {v!r} s must be >= 0")

    @staticmethod
    def from_ratings(rated_current: float, torque_constant: float) -> float:
        """Continuous torque limit K_t I_rated of a DC motor, N m."""
        if not (rated_current > 0 and torque_constant > 0):
            raise SimulationError(
                f"rated current {rated_current!r} A and torque constant {torque_constant!r} "
                "N m/A must be positive"
            )
        return float(rated_current * torque_constant)

    def arrays(self, inputs: tuple[str, ...]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Limits and time constants in the order of the plant's inputs."""
        import numpy as np

        lim = np.array([float(self.limits.get(n, math.inf)) for n in inputs])
        tau = np.array([float(self.time_constants.get(n, 0.0)) for n in inputs])
        return lim, tau

    def speed_arrays(
        self, inputs: tuple[str, ...], states: tuple[str, ...], ratios: dict[str, int]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """Top speeds, shaft-speed rows and gear-ratio indices in the plant's order.

        Parameters
        ----------
        inputs, states : tuple of str
            The plant's input and state names.
        ratios : dict
            Index of each gear ratio (``"n_w"``, ``"n_t"``) in the plant's parameter
            vector.

        Returns
        -------
        speed_max : (m,) array
            Top speed per input (inf: none).
        gain : (m, n) array
            Shaft speed of input ``j`` = ``p[ratio[j]] * gain[j] @ x``.
        ratio : (m,) int array
            Gear-ratio index per input (-1: none).

        Raises
        ------
        SimulationError
            A finite top speed for a plant without the states or the gear ratio its
            shaft speed needs.
        """
        import numpy as np

        w_max = np.array([float(self.speed_limits.get(n, math.inf)) for n in inputs])
        gain = np.zeros((len(inputs), len(states)))
        ratio = np.full(len(inputs), -1, dtype=np.int64)
        for j, name in enumerate(inputs):
            if not math.isfinite(w_max[j]):
                continue
            coef, gear = MOTOR_SPEEDS[name]
            missing = [s for s in coef if s not in states]
            if missing or gear not in ratios:
                raise SimulationError(
                    f"top speed for {name!r}: the plant lacks "
                    f"{', '.join(missing) or 'the gear ratio ' + gear} (a nonlinear plant "
                    "with total rates is needed)"
                )
            for s, c in coef.items():
                gain[j, states.index(s)] = c
            ratio[j] = ratios[gear]
        return w_max, gain, ratio

    def min_time_constant(self) -> float:
        vals = [v for v in self.time_constants.values() if v > 0]
        return min(vals) if vals else math.inf

    def to_dict(self) -> dict[str, dict[str, float]]:
        d = {"limits": dict(self.limits), "time_constants": dict(self.time_constants)}
        finite = {k: v for k, v in self.speed_limits.items() if math.isfinite(v)}
        if finite:
            d["speed_limits"] = finite
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ActuatorConfig:
        """The actuators :meth:`to_dict` recorded.

        Parameters
        ----------
        data : dict
            ``{"limits": {...}, "time_constants": {...}}`` by input name, and
            ``"speed_limits"`` where a motor has a top speed.

        Returns
        -------
        ActuatorConfig
        """
        return cls(
            limits=data["limits"],
            time_constants=data["time_constants"],
            speed_limits=dict(data.get("speed_limits", {})),
        )


def actuator_preset(name: str, *, limits: dict[str, float] | None = None) -> ActuatorConfig:
    """``"ideal"`` (no lag, no limit) or ``"thesis"`` (the motor lags of 2.2.1)."""
    if name == "ideal":
        return ActuatorConfig(limits=dict(limits or {}))
    try:
        d = ACTUATOR_PRESETS[name]
    except KeyError:
        raise SimulationError(
            f"unknown actuator preset {name!r}; available: ideal, {', '.join(ACTUATOR_PRESETS)}"
        ) from None
    tc = {k.removesuffix("_time_constant"): v for k, v in d.items()}
    return ActuatorConfig(limits=dict(limits or {}), time_constants=tc)
