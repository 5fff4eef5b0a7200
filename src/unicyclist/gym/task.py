"""What the riding and station-keeping environments share: the task, batched over robots.

:class:`RideTask` holds one robot model, its envelope and its reward, and computes for a
batch of N robots (rows of arrays) everything an environment step needs besides the
integration itself (:mod:`unicyclist.gym.core`): the per-episode draws, the commands,
the sensor outputs, the reward and the success test. The single environment is the
batch of one, so that a vector environment of N robots steps exactly as N single ones.

Observation (float64, :data:`OBSERVATION_NAMES`): the eight sensor outputs of chapter 2
(tachometers ``Omega``, ``eta_dot``; rate gyros ``theta_dot``, ``phi_dot``,
``psi_dot``; inclinometers ``theta``, ``phi``; the heading ``psi``), with the chapter 2
noise when asked (:func:`unicyclist.sim.sensors.sensor_preset`), followed by the two
commands in force for the next interval: wheel speed ``Omega_c`` (rad/s) and heading
``psi_c`` (rad).

Reward per step (:class:`RewardWeights`; every term is at most 1 and the reward at most
``alive``)::

    alive - tilt ((theta / fall)^2 + (phi / fall)^2)
          - speed min(1, (r_w (Omega - Omega_c) / speed_scale)^2)
          - heading min(1, (wrap(psi - psi_c) / heading_scale)^2)
          - position min(1, (|(x, y)| / position_scale)^2)
          - effort mean((Gamma / Gamma_peak)^2)

with the state at the end of the step, ``fall`` the fall angle and ``Gamma`` the torques
the motors delivered. A fall ends the episode (``terminated``); so does a non-finite
state. The time limit truncates it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.gym.core import Robot
from unicyclist.params import friction_scale
from unicyclist.sim.rides import E1, Envelope
from unicyclist.sim.sensors import SensorConfig, sensor_preset
from unicyclist.states import MEASURED_STATES

__all__ = [
    "OBSERVATION_NAMES",
    "RESET_OPTIONS",
    "STATION_ENVELOPE",
    "Episodes",
    "RewardWeights",
    "RideTask",
    "make_envelope",
]

_F64 = NDArray[np.float64]

OBSERVATION_NAMES: tuple[str, ...] = (*MEASURED_STATES, "Omega_c", "psi_c")
"""The observation's entries: the sensor outputs, then the commands."""

STATION_ENVELOPE = replace(E1, name="station", speed=(0.0, 0.0), heading_step=0.0)
"""Station keeping: at rest, the riding envelope E1's friction and initial attitude."""

RESET_OPTIONS: dict[str, str] = {
    "wheel_speed": "commanded (and initial) wheel speed, rad/s",
    "heading_step": "heading command step at the envelope's step time, rad",
    "kinematic": "kinematic yaw friction at the contact, N m",
    "stiction": "breakaway yaw friction at the contact, N m (default: the envelope's ratio)",
    "roll": "initial roll phi, rad",
    "pitch": "initial pitch theta, rad",
}
"""Keys ``reset(options=...)`` accepts, each fixing one of the episode's random draws."""


def _number(v: Any, what: str, *, low: float = -math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
        raise SimulationTypeError(f"{what} = {v!r} must be a number")
    f = float(v)
    if not math.isfinite(f) or f < low:
        bound = "" if low == -math.inf else f" >= {low:g}"
        raise SimulationError(f"{what} = {v!r} must be a finite number{bound}")
    return f


@dataclass(frozen=True)
class RewardWeights:
    """Weights and scales of the reward (see the module docstring)."""

    alive: float = 1.0
    tilt: float = 1.0
    speed: float = 0.25
    heading: float = 0.25
    position: float = 0.0
    effort: float = 0.05
    speed_scale: float = 0.2
    """Forward-speed error at which the speed term saturates, m/s."""
    heading_scale: float = 0.5
    """Heading error at which the heading term saturates, rad."""
    position_scale: float = 0.5
    """Distance from the start at which the position term saturates, m."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = _number(getattr(self, f.name), f"reward weight {f.name}", low=0.0)
            if f.name.endswith("_scale") and v <= 0:
                raise SimulationError(f"reward weight {f.name} = {v!r} must be positive")
            object.__setattr__(self, f.name, v)

    @classmethod
    def make(cls, value: RewardWeights | dict[str, Any] | None, station: bool) -> RewardWeights:
        """Weights from a mapping of overrides (unknown keys are an error)."""
        base = cls(speed=0.25, position=0.25) if station else cls()
        if value is None:
            return base
        if isinstance(value, RewardWeights):
            return value
        if not isinstance(value, dict):
            raise SimulationTypeError(f"reward = {value!r}: expected RewardWeights or a dict")
        names = [f.name for f in fields(cls)]
        for k in value:
            if k not in names:
                raise SimulationError(f"unknown reward weight {k!r}; expected {', '.join(names)}")
        return replace(base, **value)


def make_envelope(value: Envelope | dict[str, Any] | None, default: Envelope) -> Envelope:
    """An envelope: ``default`` with a mapping's overrides, checked."""
    if value is None:
        env = default
    elif isinstance(value, Envelope):
        env = value
    elif isinstance(value, dict):
        names = [f.name for f in fields(Envelope)]
        for k in value:
            if k not in names:
                raise SimulationError(f"unknown envelope field {k!r}; expected {', '.join(names)}")
        env = replace(default, **value)
    else:
        raise SimulationTypeError(f"envelope = {value!r}: expected an Envelope or a dict")
    for name in ("speed", "friction"):
        rng = getattr(env, name)
        if not (isinstance(rng, tuple | list) and len(rng) == 2):
            raise SimulationError(f"envelope {name} = {rng!r} must be a (low, high) pair")
        lo = _number(rng[0], f"envelope {name}[0]", low=0.0)
        hi = _number(rng[1], f"envelope {name}[1]", low=0.0)
        if hi < lo:
            raise SimulationError(f"envelope {name} = {rng!r}: high is below low")
    _number(env.stiction_ratio, "envelope stiction_ratio", low=1.0)
    for name in (
        "attitude",
        "heading_step",
        "step_time",
        "settle_window",
        "heading_tolerance",
        "speed_tolerance",
        "speed_fraction",
    ):
        _number(getattr(env, name), f"envelope {name}", low=0.0)
    if _number(env.duration, "envelope duration", low=0.0) <= 0:
        raise SimulationError(f"envelope duration = {env.duration!r} s must be positive")
    return env


def _sensors(value: SensorConfig | str | None, robot: Robot) -> SensorConfig:
    if value is None:
        return SensorConfig()
    if isinstance(value, SensorConfig):
        return value
    if isinstance(value, str):
        return sensor_preset(value, robot.params)
    raise SimulationTypeError(f"sensors = {value!r}: expected 'ideal', 'thesis' or a SensorConfig")


@dataclass
class Episodes:
    """The per-episode draws of N robots (rows), and their running success tallies."""

    wheel_speed: _F64
    heading_step: _F64
    friction: _F64
    """(N, 2): kinematic and stiction levels, N m."""
    heading_error: _F64
    speed_error: _F64
    settled: NDArray[np.int64]

    @classmethod
    def empty(cls, n: int) -> Episodes:
        z = np.zeros(n)
        return cls(
            z.copy(), z.copy(), np.zeros((n, 2)), z.copy(), z.copy(), np.zeros(n, dtype=np.int64)
        )


@dataclass(frozen=True)
class RideTask:
    """A riding (or station-keeping) task on one robot model."""

    robot: Robot
    envelope: Envelope
    friction: bool
    """Coulomb yaw friction drawn from the envelope (False: none; viscous stays)."""
    sensors: SensorConfig
    weights: RewardWeights
    n_steps: int
    """Steps per episode (the time limit)."""
    station: bool = False

    @classmethod
    def make(
        cls,
        robot: Robot,
        *,
        station: bool,
        envelope: Any = None,
        friction: bool = True,
        sensors: Any = None,
        reward: Any = None,
        duration: Any = None,
    ) -> RideTask:
        """Check and pack the task's settings (see :class:`unicyclist.gym.RideEnv`)."""
        env = make_envelope(envelope, STATION_ENVELOPE if station else E1)
        if not isinstance(friction, bool):
            raise SimulationTypeError(f"friction = {friction!r} must be True or False")
        d = env.duration if duration is None else _number(duration, "duration", low=0.0)
        if d < robot.sample_period:
            raise SimulationError(f"duration = {d!r} s is shorter than one control interval")
        return cls(
            robot,
            env,
            friction,
            _sensors(sensors, robot),
            RewardWeights.make(reward, station),
            max(1, round(d / robot.sample_period)),
            station,
        )

    @cached_property
    def _idx(self) -> dict[str, int]:
        names = self.robot.plant.state_names
        return {k: names.index(k) for k in names}

    @cached_property
    def _meas(self) -> NDArray[np.int64]:
        return np.array([self._idx[s] for s in MEASURED_STATES])

    @cached_property
    def _sensor_arrays(self) -> tuple[_F64, _F64]:
        return self.sensors.arrays(MEASURED_STATES)

    @cached_property
    def _friction_scale(self) -> float:
        return friction_scale(self.robot.params)

    @cached_property
    def _upright(self) -> _F64:
        return self.robot.plant.initial_state({})

    # ------------------------------------------------------------------ episodes

    def draw(self, rng: np.random.Generator, options: dict[str, Any] | None) -> tuple[_F64, ...]:
        """One episode's initial state, wheel speed, heading step and friction levels."""
        env, p = self.envelope, self.robot.params
        W = rng.uniform(env.speed[0], env.speed[1]) / p.r_w
        h = rng.uniform(-env.heading_step, env.heading_step)
        fk = rng.uniform(env.friction[0], env.friction[1]) * self._friction_scale
        fk = fk if self.friction else 0.0
        roll = rng.uniform(-env.attitude, env.attitude)
        pitch = rng.uniform(-env.attitude, env.attitude)
        fs = fk * env.stiction_ratio
        if options:
            W, h, fk, fs, roll, pitch = self._options(options, W, h, fk, roll, pitch)
        x0 = self._upright.copy()
        x0[self._idx["phi"]], x0[self._idx["theta"]], x0[self._idx["Omega"]] = roll, pitch, W
        return x0, np.array([W, h]), np.array([fk, fs])

    def _options(
        self, options: dict[str, Any], W: float, h: float, fk: float, roll: float, pitch: float
    ) -> tuple[float, ...]:
        """The draws with the reset options' values in place (checked)."""
        for k in options:
            if k not in RESET_OPTIONS:
                raise SimulationError(
                    f"unknown reset option {k!r}; expected one of {', '.join(RESET_OPTIONS)}"
                )
        W = _number(options.get("wheel_speed", W), "option wheel_speed")
        h = _number(options.get("heading_step", h), "option heading_step")
        fk = _number(options.get("kinematic", fk), "option kinematic", low=0)
        ratio = self.envelope.stiction_ratio
        fs = _number(options.get("stiction", fk * ratio), "option stiction", low=0)
        if fs < fk:
            raise SimulationError(f"option stiction = {fs!r} N m is below kinematic = {fk!r} N m")
        fall = self.robot.fall_angle
        roll = _number(options.get("roll", roll), "option roll")
        pitch = _number(options.get("pitch", pitch), "option pitch")
        if max(abs(roll), abs(pitch)) >= fall:
            raise SimulationError(
                f"initial roll/pitch must stay within the fall angle {fall:g} rad"
            )
        return W, h, fk, fs, roll, pitch

    def commands(self, k: int | NDArray[np.int64], ep: Episodes) -> tuple[_F64, _F64]:
        """Wheel-speed and heading commands in force from step ``k`` on."""
        t = np.asarray(k) * self.robot.sample_period
        on = t >= self.envelope.step_time - 1e-9
        return ep.wheel_speed.copy(), np.where(on, ep.heading_step, 0.0)

    # ------------------------------------------------------------- observations

    def observe(self, X: _F64, Wc: _F64, Pc: _F64, noise: _F64 | None) -> _F64:
        """Observations (N, 10) of states ``X`` under commands ``Wc``, ``Pc``; ``noise``
        holds standard-normal draws (N, 8) for the sensors (None: ideal)."""
        Y = X[:, self._meas]
        std, q = self._sensor_arrays
        if noise is not None:
            Y += std * noise
        if self.sensors.resolution and np.any(q > 0):
            qq = np.where(q > 0, q, 1.0)
            Y = np.where(q > 0, qq * np.floor(Y / qq + 0.5), Y)
        return np.concatenate([Y, Wc[:, None], Pc[:, None]], axis=1)

    @property
    def noisy(self) -> bool:
        return not self.sensors.ideal

    # ------------------------------------------------------------------- reward

    def reward(self, X: _F64, applied: _F64, Wc: _F64, Pc: _F64) -> _F64:
        """The reward of each robot for reaching ``X`` with ``applied`` torques."""
        w, rb, i = self.weights, self.robot, self._idx
        weights = np.array(
            [
                w.alive,
                w.tilt,
                w.speed,
                w.heading,
                w.position,
                w.effort,
                rb.params.r_w / w.speed_scale,
                1.0 / w.heading_scale,
                1.0 / w.position_scale,
                1.0 / rb.fall_angle,
            ]
        )
        cols = np.array([i["theta"], i["phi"], i["Omega"], i["psi"], i["x"], i["y"]])
        out = np.empty(X.shape[0])
        _reward(X, applied, Wc, Pc, rb.limits, weights, cols, out)
        return out

    def tally(self, k: int | NDArray[np.int64], X: _F64, ep: Episodes, Wc: _F64, Pc: _F64) -> None:
        """Add the states ``X`` at sample ``k`` (time ``k T``), under the commands then in
        force, to the settled errors (the envelope's last settle window)."""
        t_end = self.n_steps * self.robot.sample_period
        t = np.asarray(k) * self.robot.sample_period
        inside = t >= t_end - self.envelope.settle_window - 1e-9
        if not np.any(inside):
            return
        i = self._idx
        ep.heading_error += np.where(inside, np.abs(_wrap(X[:, i["psi"]] - Pc)), 0.0)
        ep.speed_error += np.where(inside, np.abs(X[:, i["Omega"]] - Wc), 0.0)
        ep.settled += inside

    def success(self, ep: Episodes, fell: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """The envelope's success test (:mod:`unicyclist.sim.rides`): no fall, and settled
        mean heading and wheel-speed errors within the tolerances."""
        env = self.envelope
        n = np.maximum(ep.settled, 1)
        tol = np.maximum(env.speed_tolerance, env.speed_fraction * np.abs(ep.wheel_speed))
        ok_h = ep.heading_error / n <= env.heading_tolerance
        ok_w = ep.speed_error / n <= tol
        return ~fell & (ep.settled > 0) & ok_h & ok_w


@nb.njit(cache=True, nogil=True)
def _reward(X, applied, Wc, Pc, limits, w, cols, out):  # pragma: no cover - compiled
    """The reward of the module docstring for each row (``w``: the weights, then the
    reciprocal scales of speed, heading, position and tilt; ``cols``: the state columns
    of theta, phi, Omega, psi, x, y)."""
    for k in range(X.shape[0]):
        th = X[k, cols[0]] * w[9]
        ph = X[k, cols[1]] * w[9]
        dv = (X[k, cols[2]] - Wc[k]) * w[6]
        e = X[k, cols[3]] - Pc[k] + math.pi
        dpsi = (e - 2.0 * math.pi * math.floor(e / (2.0 * math.pi)) - math.pi) * w[7]
        d2 = (X[k, cols[4]] ** 2 + X[k, cols[5]] ** 2) * w[8] ** 2
        eff = 0.0
        for j in range(limits.size):
            eff += (applied[k, j] / limits[j]) ** 2
        eff /= limits.size
        out[k] = (
            w[0]
            - w[1] * (th * th + ph * ph)
            - w[2] * min(1.0, dv * dv)
            - w[3] * min(1.0, dpsi * dpsi)
            - w[4] * min(1.0, d2)
            - w[5] * eff
        )


def _wrap(a: _F64) -> _F64:
    """Angles wrapped to [-pi, pi) (a heading error, not a winding)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
