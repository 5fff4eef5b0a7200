"""Sensors sampled by the digital controller (thesis chapter 2.3 and 2.2.1).

Each measured state has an additive, seeded Gaussian noise of standard deviation
``noise_std`` and, optionally, a quantisation step ``resolution`` (the value is rounded to
the nearest multiple). :data:`SENSOR_PRESETS` holds the hardware of chapter 2; the default
:class:`SensorConfig` is ideal (no noise, no quantisation), as in the thesis's simulations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters

__all__ = ["SENSOR_PRESETS", "SensorConfig", "sensor_preset"]

# Chapter 2: rate gyros resolve about 0.15 deg/s (15 mV rms noise at 100 deg/s per 10 V);
# the inclinometers resolve "on the same order" (taken as 0.15 deg); the motors'
# tachometers are accurate to 0.16 rad/s at the motor shaft, i.e. 0.16 / n at the load.
# The heading has no sensor of its own in chapter 2; it is given the inclinometer figure.
SENSOR_PRESETS: dict[str, dict[str, float]] = {
    "thesis": {
        "rate_gyro_deg_s": 0.15,
        "inclinometer_deg": 0.15,
        "tachometer_motor_rad_s": 0.16,
        "heading_deg": 0.15,
    },
}

_RATE_GYROS = ("theta_dot", "phi_dot", "psi_dot")
_INCLINOMETERS = ("theta", "phi")


@dataclass(frozen=True)
class SensorConfig:
    """Noise and resolution per measured state (names of :mod:`unicyclist.states`)."""

    noise_std: dict[str, float] = field(default_factory=dict)
    """Standard deviation of the additive noise, in the state's unit."""
    resolution: dict[str, float] = field(default_factory=dict)
    """Quantisation step, in the state's unit (absent or 0: none)."""

    def __post_init__(self) -> None:
        for what in ("noise_std", "resolution"):
            table = getattr(self, what)
            for k, v in table.items():
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise SimulationError(f"sensor {what}[{k!r}] = {v!r} must be a finite number")
                if v < 0:
                    raise SimulationError(f"sensor {what}[{k!r}] = {v!r} must be >= 0")

    @property
    def ideal(self) -> bool:
        return not any(self.noise_std.values()) and not any(self.resolution.values())

    def arrays(self, names: tuple[str, ...]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Noise deviations and quantisation steps in the order of ``names``."""
        std = np.array([float(self.noise_std.get(n, 0.0)) for n in names])
        q = np.array([float(self.resolution.get(n, 0.0)) for n in names])
        return std, q

    def to_dict(self) -> dict[str, dict[str, float]]:
        return {"noise_std": dict(self.noise_std), "resolution": dict(self.resolution)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SensorConfig:
        """The sensors :meth:`to_dict` recorded.

        Parameters
        ----------
        data : dict
            ``{"noise_std": {...}, "resolution": {...}}`` by state name.

        Returns
        -------
        SensorConfig
        """
        return cls(noise_std=data["noise_std"], resolution=data["resolution"])


def sensor_preset(name: str, params: Parameters, *, quantise: bool = False) -> SensorConfig:
    """Sensors of a named preset for robot ``params`` (tachometers through its gearing).

    ``"ideal"`` has no noise. ``"thesis"`` uses the chapter 2 figures as noise standard
    deviations, and as quantisation steps too when ``quantise`` is set.
    """
    if name == "ideal":
        return SensorConfig()
    try:
        d = SENSOR_PRESETS[name]
    except KeyError:
        raise SimulationError(
            f"unknown sensor preset {name!r}; available: ideal, {', '.join(SENSOR_PRESETS)}"
        ) from None
    deg = math.pi / 180.0
    std: dict[str, float] = {}
    for s in _RATE_GYROS:
        std[s] = d["rate_gyro_deg_s"] * deg
    for s in _INCLINOMETERS:
        std[s] = d["inclinometer_deg"] * deg
    std["Omega"] = d["tachometer_motor_rad_s"] / params.n_w
    std["eta_dot"] = d["tachometer_motor_rad_s"] / params.n_t
    std["psi"] = d["heading_deg"] * deg
    return SensorConfig(noise_std=std, resolution=dict(std) if quantise else {})
