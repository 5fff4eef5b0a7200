"""Baselines through the environments' own API: riding controllers as policies.

:class:`ControllerPolicy` drives a riding environment with one of the simulator's riding
controllers (:mod:`unicyclist.sim.riders`: ``robust``, the thesis's ``fixed``,
``scheduled``, ``bangbang``, ``lqg``, ...) from nothing but the observations: each
observation's sensor outputs fill the controller's measurement vector (the states no
sensor reads are zero, as no controller reads them), its commands the references, and
the controller's compiled step (:data:`unicyclist.controllers.interface.CONTROLLER_SIG`)
returns the two motor torques, clipped to the action box. The policy holds the bound
controller's state between calls and is rebound, at the episode's commanded wheel speed,
by :meth:`ControllerPolicy.reset`.

:func:`evaluate` runs seeded episodes of a policy and reports the success rate (the
envelope's test, ``info["success"]``) and the mean return.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.gym.core import ACTION_NAMES
from unicyclist.gym.ride import RideEnv
from unicyclist.gym.task import OBSERVATION_NAMES
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.plants import nonlinear_plant
from unicyclist.states import MEASURED_STATES

__all__ = ["ControllerPolicy", "Evaluation", "evaluate"]

_F64 = NDArray[np.float64]


def _ride_env(env: Any) -> RideEnv:
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, RideEnv):
        raise SimulationTypeError(
            f"a controller policy drives Unicyclist-Ride-v0 or -Station-v0, not {type(base).__name__}"
        )
    return base


class ControllerPolicy:
    """A riding controller driven from a riding environment's observations.

    Parameters
    ----------
    env
        The environment (``Unicyclist-Ride-v0`` or ``Unicyclist-Station-v0``, wrapped or
        not): its robot, motors and control interval.
    controller
        A riding controller's name (:func:`unicyclist.sim.riders.rider_names`) or any
        object with ``bind(plant)`` (:class:`unicyclist.controllers.interface.Controller`).
    spec
        Design choices for a named controller (default
        :func:`unicyclist.design.spec.thesis_spec` at the environment's control interval).
    """

    def __init__(self, env: Any, controller: Any = "robust", *, spec: Any = None) -> None:
        from unicyclist.design.spec import thesis_spec
        from unicyclist.sim.riders import RideSetup, build_rider
        from unicyclist.sim.scenarios.ride import speed_span

        base = _ride_env(env)
        self.robot = base.robot
        T = self.robot.sample_period
        spec = spec or thesis_spec()
        if abs(spec.sample_period - T) > 1e-12:
            spec = replace(spec, sample_period=T)
        lo, hi = base.task.envelope.speed
        env_speeds = (lo / self.robot.params.r_w, hi / self.robot.params.r_w)
        self.name = controller if isinstance(controller, str) else getattr(controller, "name", "")
        if isinstance(controller, str):
            plant = nonlinear_plant("full", self.robot.params, max(env_speeds[1], 1e-3))
            lim = dict(zip(ACTION_NAMES, self.robot.limits.tolist(), strict=True))
            setup = RideSetup(
                params=self.robot.params,
                spec=spec,
                plant=plant,
                speed_span=speed_span(spec, env_speeds),
                actuators=ActuatorConfig(limits=lim),
            )
            controller = build_rider(controller, setup)
        if not callable(getattr(controller, "bind", None)):
            raise SimulationTypeError(f"controller = {controller!r} has no bind(plant)")
        self.controller = controller
        names = self.robot.plant.state_names
        self._meas = np.array([names.index(s) for s in MEASURED_STATES])
        self._n, self._m = self.robot.n, self.robot.plant.m
        self._bound: Any = None
        self._z = np.zeros(0)
        self._t = 0.0

    def reset(self, obs: Any) -> None:
        """Bind the controller at the episode's commanded wheel speed (from ``obs``)."""
        o = np.asarray(obs, dtype=float)
        W = float(o[OBSERVATION_NAMES.index("Omega_c")])
        plant = nonlinear_plant("full", self.robot.params, W)
        self._bound = self.controller.bind(plant)
        self._z = np.ascontiguousarray(self._bound.initial_state, dtype=float).copy()
        self._t = 0.0

    def __call__(self, obs: Any) -> _F64:
        """The motor torques for observation ``obs``."""
        if self._bound is None:
            raise SimulationError("ControllerPolicy: call reset(obs) at the episode's start")
        o = np.asarray(obs, dtype=float)
        y = np.zeros(self._n)
        y[self._meas] = o[: len(MEASURED_STATES)]
        ref = {
            "Omega_c": o[OBSERVATION_NAMES.index("Omega_c")],
            "psi_c": o[OBSERVATION_NAMES.index("psi_c")],
        }
        r = np.array([ref.get(k, 0.0) for k in self._bound.reference_names], dtype=float)
        u = np.zeros(self._m)
        self._bound.step(self._t, self._z, y, r, np.ascontiguousarray(self._bound.constants), u)
        self._t += self.robot.sample_period
        return np.clip(u[: len(ACTION_NAMES)], -self.robot.limits, self.robot.limits)


@dataclass(frozen=True)
class Evaluation:
    """Outcome of seeded episodes of one policy."""

    name: str
    episodes: int
    success_rate: float
    mean_return: float
    fall_rate: float
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "policy": self.name,
            "episodes": self.episodes,
            "success_rate": self.success_rate,
            "mean_return": self.mean_return,
            "fall_rate": self.fall_rate,
            "seconds": self.seconds,
        }


def evaluate(
    env: gymnasium.Env[Any, Any],
    policy: Callable[[Any], Any],
    *,
    episodes: int = 10,
    seed: int = 0,
    name: str = "",
) -> Evaluation:
    """Run ``episodes`` episodes seeded ``seed, seed + 1, ...``; ``policy(obs)`` gives the
    action (a ``reset(obs)`` method, if it has one, is called at each start)."""
    import time

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise SimulationError(f"episodes = {episodes!r} must be a positive integer")
    t0 = time.perf_counter()
    returns, ok, fell = [], [], []
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        if hasattr(policy, "reset"):
            policy.reset(obs)
        total, done = 0.0, False
        info: dict[str, Any] = {}
        terminated = False
        while not done:
            obs, rew, terminated, truncated, info = env.step(policy(obs))
            total += float(rew)
            done = terminated or truncated
        returns.append(total)
        ok.append(bool(info.get("success", False)))
        fell.append(bool(terminated))
    return Evaluation(
        name=name or getattr(policy, "name", type(policy).__name__),
        episodes=episodes,
        success_rate=float(np.mean(ok)),
        mean_return=float(np.mean(returns)) if returns else math.nan,
        fall_rate=float(np.mean(fell)),
        seconds=time.perf_counter() - t0,
    )
