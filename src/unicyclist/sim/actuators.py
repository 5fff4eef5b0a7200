"""The two motors between the digital controller and the plant (thesis 2.2).

Commands are motor torques (the plant multiplies by the gear ratios ``n_w``, ``n_t`` of
:class:`unicyclist.params.Parameters`). Each motor saturates at a torque limit and may
follow its command through a first-order lag with the motor's mechanical time constant.

Chapter 2 gives the motors' ratings as voltage and current (wheel M0301: 24 V, 16.5 A;
turntable M080: 40.3 V, 5 A) but no torque constants, so no torque limit follows from it
alone. The limits are therefore settings: the default is no limit (the thesis's linear
simulations), and :meth:`ActuatorConfig.from_ratings` turns a rated current and a torque
constant (N m/A, from a motor's data sheet) into one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


from unicyclist.errors import SimulationError

__all__ = ["ACTUATOR_PRESETS", "ActuatorConfig", "actuator_preset"]

# 2.2.1: mechanical time constants of the turntable and wheel motors.
ACTUATOR_PRESETS: dict[str, dict[str, float]] = {
    "thesis": {"Gamma_w_time_constant": 0.019, "Gamma_t_time_constant": 0.00924},
}


@dataclass(frozen=True)
class ActuatorConfig:
    """Torque limits (N m, motor side) and first-order lags (s) per plant input name."""

    limits: dict[str, float] = field(default_factory=dict)
    """Largest |motor torque| per input; absent: unlimited."""
    time_constants: dict[str, float] = field(default_factory=dict)
    """First-order lag per input; absent or 0: the torque follows the command at once."""

    def __post_init__(self) -> None:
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

    def min_time_constant(self) -> float:
        vals = [v for v in self.time_constants.values() if v > 0]
        return min(vals) if vals else math.inf

    def to_dict(self) -> dict[str, dict[str, float]]:
        return {"limits": dict(self.limits), "time_constants": dict(self.time_constants)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ActuatorConfig:
        """The actuators :meth:`to_dict` recorded.

        Parameters
        ----------
        data : dict
            ``{"limits": {...}, "time_constants": {...}}`` by input name.

        Returns
        -------
        ActuatorConfig
        """
        return cls(limits=data["limits"], time_constants=data["time_constants"])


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
