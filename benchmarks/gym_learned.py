"""A learned baseline on ``Unicyclist-Ride-v0``: behaviour cloning of the robust controller.

The expert is the robust riding controller driven through the environment's own API
(:class:`unicyclist.gym.ControllerPolicy`). The learner is a small multilayer perceptron
(scikit-learn's :class:`~sklearn.neural_network.MLPRegressor`) from features of the
observation to the two motor torques. The robust controller has integral action on
wheel speed and heading, which a memoryless map of one observation cannot reproduce, so
the learner's features carry the same two integrals, accumulated by the learner itself
from the observations. The features (11) are the wheel-speed command, the six rate and
tilt readings, the wheel-speed and heading errors and their running sums over the
episode; the absolute heading and wheel speed are left out, and so is the learner's own
last action, which a cloned policy learns to repeat.

Training is behaviour cloning followed by DAgger rounds (Ross, Gordon & Bagnell, AISTATS
2011): round 0 records the expert's own episodes; each later round rides the current
learner, lets the expert ride along in the shadow (it sees the same observations and
keeps its own state, but its torques are not applied) to label every state the learner
visited, adds those pairs to the data set and refits. Every episode is seeded, and the
network's initial weights too, so a run is reproducible.

The evaluation rides the expert, the learner and zero torque over the same seeded
episodes (seeds from 1000, apart from the training seeds 0, 1, ... and the validation seeds from 500) with
:func:`unicyclist.gym.evaluate`, and ends with one line of JSON::

    {"expert": {...}, "learner": {...}, "zero": {...}, "rounds": [...], ...}

each policy with its success rate (the envelope's test), mean return and fall rate.
For example::

    python benchmarks/gym_learned.py --episodes 20 --rounds 4
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import math
import time
import warnings
from typing import Any

import gymnasium
import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

import unicyclist.gym as ug

OMEGA_C = ug.OBSERVATION_NAMES.index("Omega_c")
PSI_C = ug.OBSERVATION_NAMES.index("psi_c")
HEAD_CLIP = 0.5
"""Heading error in the features is clipped to this, rad."""
SUM_CLIP = 2.0
"""The running sums of the errors are clipped to this (rad s, rad/s s)."""


class Features:
    """The learner's features from the observations of one episode (holds two sums)."""

    def __init__(self, sample_period: float) -> None:
        self.T = sample_period
        self.sums = np.zeros(2)

    def reset(self) -> None:
        self.sums[:] = 0.0

    def __call__(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        e_psi = min(max(math.remainder(o[6] - o[PSI_C], 2 * math.pi), -HEAD_CLIP), HEAD_CLIP)
        err = np.array([o[0] - o[OMEGA_C], e_psi])
        self.sums = np.clip(self.sums + self.T * err, -SUM_CLIP, SUM_CLIP)
        return np.concatenate([o[OMEGA_C : OMEGA_C + 1], o[1:6], o[7:8], err, self.sums])


class Learner:
    """A fitted regressor as a policy: features of the observation, torques clipped."""

    name = "learner"

    def __init__(self, model: Any, sample_period: float, limits: np.ndarray) -> None:
        self.model, self.limits = model, limits
        self.features = Features(sample_period)

    def reset(self, obs: Any) -> None:
        self.features.reset()

    def __call__(self, obs: Any) -> np.ndarray:
        u = self.model.predict(self.features(obs)[None, :])[0]
        return np.clip(u, -self.limits, self.limits)


def zero_torque(obs: Any) -> np.ndarray:
    return np.zeros(2)


def collect(env: Any, expert: Any, learner: Learner | None, seeds: range) -> tuple[np.ndarray, ...]:
    """Features and expert torques along episodes ridden by ``learner`` (or the expert)."""
    T = env.unwrapped.robot.sample_period
    feats, labels = [], []
    for s in seeds:
        obs, _ = env.reset(seed=s)
        expert.reset(obs)
        f = Features(T)
        if learner is not None:
            learner.reset(obs)
        done = False
        while not done:
            label = expert(obs)
            feats.append(f(obs))
            labels.append(label)
            act = label if learner is None else learner(obs)
            obs, _, terminated, truncated, _ = env.step(act)
            done = terminated or truncated
    return np.array(feats), np.array(labels)


def fit(X: np.ndarray, Y: np.ndarray, seed: int, limits: np.ndarray) -> Any:
    """A scaled two-layer perceptron fitted to torques in units of the peak torques."""
    net = MLPRegressor(hidden_layer_sizes=(64, 64), max_iter=60, early_stopping=True,
                       random_state=seed, learning_rate_init=1e-3)  # fmt: skip
    model = make_pipeline(StandardScaler(), net)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(X, Y / limits)
    return Scaled(model, limits)


class Scaled:
    """The fitted scaler and perceptron as plain arrays, giving torques in N m.

    The forward pass is a few matrix products in numpy (scikit-learn's ``predict`` costs
    more per call than a whole environment step)."""

    def __init__(self, model: Any, limits: np.ndarray) -> None:
        scaler, net = model[0], model[-1]
        self.mean, self.scale = scaler.mean_, scaler.scale_
        self.layers = list(zip(net.coefs_, net.intercepts_, strict=True))
        self.limits = limits

    def predict(self, X: np.ndarray) -> np.ndarray:
        h = (np.asarray(X, dtype=float) - self.mean) / self.scale
        for k, (W, b) in enumerate(self.layers):
            h = h @ W + b
            if k < len(self.layers) - 1:
                h = np.maximum(h, 0.0)  # MLPRegressor's default activation, relu
        return h * self.limits


def train(env: Any, expert: Any, *, rounds: int, episodes: int, seed: int,
          validation: int = 3) -> tuple[Learner, list[dict[str, Any]]]:  # fmt: skip
    """Behaviour cloning, then ``rounds`` DAgger rounds of ``episodes`` episodes each;
    the policy of the round with the best mean return over ``validation`` episodes
    (seeds from 500, apart from training and evaluation) is kept, as DAgger does."""
    robot = env.unwrapped.robot
    X, Y = collect(env, expert, None, range(seed, seed + episodes))
    log: list[dict[str, Any]] = []
    best: tuple[float, Learner] | None = None
    learner: Learner | None = None
    for k in range(rounds + 1):
        if learner is not None:
            start = seed + k * episodes
            Xk, Yk = collect(env, expert, learner, range(start, start + episodes))
            X, Y = np.vstack([X, Xk]), np.vstack([Y, Yk])
        learner = Learner(fit(X, Y, seed, robot.limits), robot.sample_period, robot.limits)
        val = ug.evaluate(env, learner, episodes=validation, seed=500 + seed)
        log.append({"round": k, "samples": len(X), "validation_return": val.mean_return,
                    "validation_success": val.success_rate})  # fmt: skip
        if best is None or val.mean_return > best[0]:
            best = (val.mean_return, learner)
    assert best is not None
    return best[1], log


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=20, help="evaluation episodes per policy")
    ap.add_argument("--rounds", type=int, default=4, help="DAgger rounds after cloning")
    ap.add_argument("--train-episodes", type=int, default=10, help="episodes per round")
    ap.add_argument("--duration", type=float, default=20.0, help="episode length, s")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-friction", action="store_true", help="no Coulomb yaw friction")
    a = ap.parse_args(argv)
    if a.episodes < 1 or a.rounds < 0 or a.train_episodes < 1 or not a.duration > 0:
        ap.error("--episodes and --train-episodes must be positive, --rounds at least 0")
    env = gymnasium.make("Unicyclist-Ride-v0", duration=a.duration, friction=not a.no_friction)
    expert = ug.ControllerPolicy(env, "robust")
    t0 = time.perf_counter()
    learner, log = train(env, expert, rounds=a.rounds, episodes=a.train_episodes, seed=a.seed)
    train_s = time.perf_counter() - t0
    out: dict[str, Any] = {}
    for name, pol in (("expert", expert), ("learner", learner), ("zero", zero_torque)):
        ev = ug.evaluate(env, pol, episodes=a.episodes, seed=1000 + a.seed, name=name)
        out[name] = ev.to_dict()
        print(json.dumps(out[name]), flush=True)
    out.update(rounds=log, train_s=train_s, duration=a.duration, friction=not a.no_friction,
               train_episodes=a.train_episodes, sklearn_net="MLPRegressor(64, 64)")  # fmt: skip
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
