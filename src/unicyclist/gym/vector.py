"""Native vector environments: N robots stepped together in one compiled call.

:class:`RideVectorEnv` (and :class:`StationVectorEnv`) is a
:class:`gymnasium.vector.VectorEnv`, not a wrapper around N single environments: the
states of all robots are rows of one array, advanced by one call of
:func:`unicyclist.gym.core.step_batch`. Each robot keeps its own random generator,
seeded ``seed + i`` by ``reset(seed=seed)`` as Gymnasium's synchronous vector
environment seeds its copies, so robot ``i`` follows exactly the episode a single
:class:`unicyclist.gym.RideEnv` reset with ``seed + i`` follows under the same actions.

Autoreset is Gymnasium's default, :attr:`gymnasium.vector.AutoresetMode.NEXT_STEP`: the
step after robot ``i``'s episode ended ignores its action and starts a new episode,
returning the new episode's first observation with reward 0 and neither flag set.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.gym.core import ACTION_NAMES, Stepper, check_actions
from unicyclist.gym.errors import ResetNeeded
from unicyclist.gym.ride import build_task, spaces_of
from unicyclist.gym.task import OBSERVATION_NAMES, Episodes
from unicyclist.params import Parameters

__all__ = ["RideVectorEnv", "StationVectorEnv"]

_F64 = NDArray[np.float64]


class RideVectorEnv(VectorEnv):
    """``num_envs`` riding robots (settings as :class:`unicyclist.gym.RideEnv`;
    ``threads`` above 1 steps them in that many shares on numba's threads)."""

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    station = False

    def __init__(
        self,
        num_envs: int = 1,
        params: Parameters | str | Path | None = None,
        *,
        clip_actions: bool = False,
        render_mode: str | None = None,
        threads: int = 1,
        **settings: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise SimulationError(f"num_envs = {num_envs!r} must be a positive integer")
        if render_mode is not None:
            raise SimulationTypeError(
                f"render_mode = {render_mode!r}: these environments do not render"
            )
        if not isinstance(clip_actions, bool):
            raise SimulationTypeError(f"clip_actions = {clip_actions!r} must be True or False")
        if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
            raise SimulationError(f"threads = {threads!r} must be a positive integer")
        self.task = build_task(params, station=self.station, **settings)
        self.robot = self.task.robot
        self.clip_actions = clip_actions
        self.num_envs = N = int(num_envs)
        self.single_observation_space, self.single_action_space = spaces_of(self.robot)
        self.observation_space = batch_space(self.single_observation_space, N)
        self.action_space = batch_space(self.single_action_space, N)
        self.render_mode = None
        self._high = np.tile(self.robot.limits, (N, 1))
        self._low = -self._high
        self._step = Stepper(self.robot, int(threads))
        self._P = np.tile(self.robot.plant.p, (N, 1))
        self._X = np.zeros((N, self.robot.n))
        self._U = np.zeros((N, self.robot.plant.m))
        self._F = np.zeros((N, 2))
        self._out = np.zeros((N, 1 + len(ACTION_NAMES)))
        self._ep = Episodes.empty(N)
        self._k = np.zeros(N, dtype=np.int64)
        self._rngs: list[np.random.Generator | None] = [None] * N
        self._started = False
        self._autoreset = np.zeros(N, dtype=bool)

    # ------------------------------------------------------------------ API

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_F64, dict[str, Any]]:
        """Start an episode on every robot (``seed + i`` seeds robot ``i``; ``options``
        as :meth:`unicyclist.gym.RideEnv.reset`, applied to all)."""
        N = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * N
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(N)]
        elif isinstance(seed, list | tuple) and len(seed) == N:
            seeds = list(seed)
        else:
            raise SimulationError(f"seed = {seed!r}: expected an int, None or {N} seeds")
        if options is not None and not isinstance(options, dict):
            raise SimulationTypeError(f"options = {options!r} must be a dict")
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        self._ep = Episodes.empty(N)
        obs = np.zeros((N, len(OBSERVATION_NAMES)))
        for i in range(N):
            obs[i] = self._start(i, options)
        self._started = True
        self._autoreset[:] = False
        return obs, {"state": self._X.copy()}

    def step(
        self, actions: Any
    ) -> tuple[_F64, _F64, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Hold each robot's motor torques (rows of ``actions``) for one interval."""
        if not self._started:
            raise ResetNeeded("step() needs reset() first")
        a = check_actions(actions, self._low, self._high, clip=self.clip_actions, what="actions")
        active = ~self._autoreset
        self._U[:, : a.shape[1]] = a
        x_prev = self._X.copy()
        self._step(self._P, self._X, self._U, self._F, active, self._out)
        status = self._out[:, 0].astype(np.int64)
        applied = self._out[:, 1:].copy()
        bad = ~np.all(np.isfinite(self._X), axis=1)
        self._X[bad] = x_prev[bad]
        self._k += active
        Wc, Pc = self.task.commands(self._k, self._ep)
        reward = np.where(active & ~bad, self.task.reward(self._X, applied, Wc, Pc), 0.0)
        self.task.tally(np.where(active, self._k, -1), self._X, self._ep, Wc, Pc)
        terminated = active & (status != 0)
        truncated = active & ~terminated & (self._k >= self.task.n_steps)
        noise = self._noise(active)
        obs = self.task.observe(self._X, Wc, Pc, noise)
        ended = terminated | truncated
        info: dict[str, Any] = {}
        if np.any(ended):
            info["success"] = self.task.success(self._ep, status != 0) & ended
            info["_success"] = ended.copy()
        for i in np.flatnonzero(self._autoreset):
            obs[i] = self._start(int(i), None)
        info["state"] = self._X.copy()
        self._autoreset = ended
        return obs, reward, terminated, truncated, info

    # -------------------------------------------------------------- helpers

    def _start(self, i: int, options: dict[str, Any] | None) -> _F64:
        """Draw robot ``i``'s new episode from its generator; its first observation."""
        rng = self._rngs[i]
        assert rng is not None
        x0, wh, fr = self.task.draw(rng, options)
        self._X[i] = x0
        self._F[i] = fr
        for name in ("wheel_speed", "heading_step", "heading_error", "speed_error", "settled"):
            getattr(self._ep, name)[i] = 0
        self._ep.wheel_speed[i], self._ep.heading_step[i] = wh
        self._ep.friction[i] = fr
        self._k[i] = 0
        one = Episodes(
            self._ep.wheel_speed[i : i + 1],
            self._ep.heading_step[i : i + 1],
            fr[None],
            np.zeros(1),
            np.zeros(1),
            np.zeros(1, dtype=np.int64),
        )
        Wc, Pc = self.task.commands(0, one)
        noise = rng.standard_normal((1, 8)) if self.task.noisy else None
        return self.task.observe(self._X[i : i + 1], Wc, Pc, noise)[0]

    def _noise(self, active: NDArray[np.bool_]) -> _F64 | None:
        """Sensor noise of the stepped robots, each from its own generator."""
        if not self.task.noisy:
            return None
        out = np.zeros((self.num_envs, 8))
        for i in np.flatnonzero(active):
            rng = self._rngs[i]
            assert rng is not None
            out[i] = rng.standard_normal((1, 8))[0]
        return out

    @property
    def states(self) -> _F64:
        """The plants' true states, one row per robot (a copy)."""
        return self._X.copy()


class StationVectorEnv(RideVectorEnv):
    """``num_envs`` robots holding at rest (settings as :class:`unicyclist.gym.StationEnv`)."""

    station = True
