"""``Unicyclist-Ride-v0`` and ``Unicyclist-Station-v0``: riding and holding at rest.

One robot on the full nonlinear plant (:func:`unicyclist.sim.plants.nonlinear_plant`,
the model of thesis appendix 1 without its approximations), stepped one control
interval per action by the engine's own integrator (:mod:`unicyclist.gym.core`).
Observations, reward and episode draws are those of :mod:`unicyclist.gym.task`.

Action (float64 ``Box``): the two motor torques ``[Gamma_w, Gamma_t]``, N m at the
motor shafts, within the motors' peak torques (:class:`unicyclist.params.MotorLimits`).
An action outside the box is refused unless the environment was made with
``clip_actions=True``, which clips it; near a motor's top speed the motor delivers less
than the action asks (its torque-speed line, :func:`unicyclist.sim.engine.speed_limited`),
and ``info["applied"]`` says what it delivered. The torque acts at once (no motor lag).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from unicyclist.errors import SimulationTypeError
from unicyclist.gym.core import (
    ACTION_NAMES,
    Robot,
    Stepper,
    check_actions,
    make_robot,
    resolve_params,
)
from unicyclist.gym.errors import ResetNeeded
from unicyclist.gym.task import OBSERVATION_NAMES, Episodes, RideTask
from unicyclist.params import MotorLimits, Parameters
from unicyclist.sim.engine import EVENT_NAMES

__all__ = ["RideEnv", "StationEnv", "build_task"]

_F64 = NDArray[np.float64]


_TASK_SETTINGS = ("envelope", "friction", "sensors", "reward", "duration")


def build_task(
    params: Parameters | str | Path | None = None,
    *,
    station: bool = False,
    motors: MotorLimits | None = None,
    sample_period: float = 0.01,
    substeps: int = 2,
    fall_angle: float = math.radians(45.0),
    top_speeds: bool = True,
    **task: Any,
) -> RideTask:
    """The checked task of a riding (or, with ``station``, station-keeping) environment.

    ``task`` takes ``envelope``, ``friction``, ``sensors``, ``reward``, ``duration``
    (see :class:`RideEnv`).
    """
    unknown = sorted(set(task) - set(_TASK_SETTINGS))
    if unknown:
        raise SimulationTypeError(
            f"unknown setting {unknown[0]!r}; the riding environments take params, motors, "
            f"sample_period, substeps, fall_angle, top_speeds, clip_actions, "
            f"{', '.join(_TASK_SETTINGS)}"
        )
    p, m = resolve_params(params)
    if motors is not None:
        if not isinstance(motors, MotorLimits):
            raise SimulationTypeError(f"motors = {motors!r}: expected a MotorLimits")
        m = motors
    robot = make_robot(
        p,
        m,
        sample_period=sample_period,
        substeps=substeps,
        fall_angle=fall_angle,
        top_speeds=top_speeds,
    )
    return RideTask.make(robot, station=station, **task)


def spaces_of(robot: Robot) -> tuple[spaces.Box, spaces.Box]:
    """Observation and action spaces of one robot."""
    obs = spaces.Box(-np.inf, np.inf, shape=(len(OBSERVATION_NAMES),), dtype=np.float64)
    act = spaces.Box(-robot.limits, robot.limits, dtype=np.float64)
    return obs, act


def event_name(status: int) -> str:
    """What ended an interval: ``""`` (nothing), ``"fall_pitch"``, ``"fall_roll"`` or
    ``"non_finite"``."""
    return EVENT_NAMES.get(int(status), "") if status else ""


class RideEnv(gymnasium.Env[_F64, _F64]):
    """Ride a robot at commanded wheel speeds and headings (``Unicyclist-Ride-v0``).

    Parameters
    ----------
    params
        The robot: a :class:`unicyclist.params.Parameters`, a preset name (default
        ``"thesis"``) or a TOML parameter file (its ``[motors]`` table, if any, gives the
        motor limits).
    motors
        Motor limits overriding the robot's (peak torques bound the actions).
    envelope
        A :class:`unicyclist.sim.rides.Envelope`, or a dict of its fields overriding the
        default (the riding envelope E1: forward speed 0.2-2 m/s, kinematic friction
        0-2 N m at the thesis robot's scale, +-2 deg initial roll and pitch, a heading
        step drawn in +-0.5 rad at 2 s, 20 s). Every episode draws its wheel speed,
        friction, initial attitude and heading step from it, seeded by ``reset``.
    friction
        Draw Coulomb (stick-slip) yaw friction from the envelope (False: none).
    sensors
        ``"ideal"`` (default), ``"thesis"`` (the chapter 2 noise) or a
        :class:`unicyclist.sim.sensors.SensorConfig`.
    reward
        A :class:`unicyclist.gym.task.RewardWeights` or a dict of overrides.
    duration
        Episode length, s (default the envelope's).
    sample_period, substeps
        Control interval (s) and Runge-Kutta substeps per interval.
    fall_angle
        |pitch| or |roll| at which the robot has fallen (terminates), rad.
    top_speeds
        Apply the motors' torque-speed lines where their top speeds are known.
    clip_actions
        Clip out-of-range actions to the motors' peaks instead of refusing them.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012
    station = False

    def __init__(
        self,
        params: Parameters | str | Path | None = None,
        *,
        clip_actions: bool = False,
        render_mode: str | None = None,
        **settings: Any,
    ) -> None:
        if render_mode is not None:
            raise SimulationTypeError(
                f"render_mode = {render_mode!r}: these environments do not render"
            )
        if not isinstance(clip_actions, bool):
            raise SimulationTypeError(f"clip_actions = {clip_actions!r} must be True or False")
        self.task = build_task(params, station=self.station, **settings)
        self.robot = self.task.robot
        self.clip_actions = clip_actions
        self.observation_space, self.action_space = spaces_of(self.robot)  # type: ignore[assignment]
        self._step = Stepper(self.robot)
        n = self.robot.n
        self._P = self.robot.plant.p.reshape(1, -1).copy()
        self._X = np.zeros((1, n))
        self._U = np.zeros((1, self.robot.plant.m))
        self._F = np.zeros((1, 2))
        self._active = np.ones(1, dtype=bool)
        self._out = np.zeros((1, 1 + len(ACTION_NAMES)))
        self._ep = Episodes.empty(1)
        self._k = 0
        self._done = True
        self._obs = np.zeros(len(OBSERVATION_NAMES))

    # ------------------------------------------------------------------ API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_F64, dict[str, Any]]:
        """Start an episode: draw it from the envelope (``options`` fix draws by name,
        :data:`unicyclist.gym.task.RESET_OPTIONS`)."""
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise SimulationTypeError(f"options = {options!r} must be a dict")
        x0, wh, fr = self.task.draw(self.np_random, options)
        self._X[0] = x0
        self._F[0] = fr
        self._ep = Episodes.empty(1)
        self._ep.wheel_speed[0], self._ep.heading_step[0] = wh
        self._ep.friction[0] = fr
        self._k = 0
        self._done = False
        obs = self._observe()
        return obs, self._info(np.zeros((1, len(ACTION_NAMES))), 0)

    def step(self, action: Any) -> tuple[_F64, float, bool, bool, dict[str, Any]]:
        """Hold the motor torques ``action`` for one control interval."""
        if self._done:
            raise ResetNeeded(
                "step() needs reset() first: the episode has not started or has ended"
            )
        a = check_actions(action, -self.robot.limits, self.robot.limits, clip=self.clip_actions)
        self._U[0, : a.size] = a
        x_prev = self._X.copy()
        self._step(self._P, self._X, self._U, self._F, self._active, self._out)
        status = int(self._out[0, 0])
        applied = self._out[:, 1:].copy()
        self._k += 1
        terminated = status != 0
        truncated = not terminated and self._k >= self.task.n_steps
        self._done = terminated or truncated
        finite = bool(np.all(np.isfinite(self._X)))
        if not finite:
            self._X[:] = x_prev  # keep the last finite state; the episode ends here
        Wc, Pc = self.task.commands(self._k, self._ep)
        reward = float(self.task.reward(self._X, applied, Wc, Pc)[0]) if finite else 0.0
        self.task.tally(self._k, self._X, self._ep, Wc, Pc)
        obs = self._observe()
        return obs, reward, terminated, truncated, self._info(applied, status)

    # -------------------------------------------------------------- helpers

    def _observe(self) -> _F64:
        Wc, Pc = self.task.commands(self._k, self._ep)
        noise = self.np_random.standard_normal((1, 8)) if self.task.noisy else None
        self._obs = self.task.observe(self._X, Wc, Pc, noise)[0]
        return self._obs.copy()

    def _info(self, applied: _F64, status: int) -> dict[str, Any]:
        info: dict[str, Any] = {
            "state": self._X[0].copy(),
            "time": self._k * self.robot.sample_period,
            "applied": applied[0].copy(),
            "event": event_name(status),
        }
        if self._done:
            info["success"] = bool(self.task.success(self._ep, np.array([status != 0]))[0])
        return info

    @property
    def state(self) -> _F64:
        """The plant's true state (:data:`unicyclist.states.NONLINEAR_STATES`), a copy."""
        return self._X[0].copy()


class StationEnv(RideEnv):
    """Hold the robot at rest where it starts (``Unicyclist-Station-v0``).

    The riding environment with the envelope :data:`unicyclist.gym.task.STATION_ENVELOPE`
    (wheel speed and heading commands zero) and a position term in the reward (distance
    of the contact point from the start). Settings as :class:`RideEnv`.
    """

    station = True
