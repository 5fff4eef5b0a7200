"""Gymnasium environments: steps per second, API conformance, controller baselines.

Measures the native vector environment (:class:`unicyclist.gym.RideVectorEnv`, all
robots advanced by one compiled call per step) and the single environment
(:class:`unicyclist.gym.RideEnv`, unwrapped), both with random actions in the action
box on the thesis robot with the default settings (full plant, 0.01 s interval, two
Runge-Kutta substeps, stick-slip friction from the envelope E1, ideal sensors; random
turntable torques make the yaw stick and slip often, and each such event is located
inside its substep, so ``steps_per_s_no_friction`` is given too), checks
every registered id with :func:`gymnasium.utils.env_checker.check_env`, and ends with
one line of JSON::

    {"steps_per_s": ..., "steps_per_s_single": ..., "check_env": true, ...}

``--threads N`` also times the vector environment stepping its robots in N shares on
numba's threads (``steps_per_s_threads``; compiled on first use, a minute or two).
``--baselines`` also rides the riding controllers as policies through the environment's
own API (:class:`unicyclist.gym.ControllerPolicy`) over seeded episodes, printing one
JSON line per controller (success rate by the envelope's test, mean return, fall rate)
and adding them to the last line. ``machine_load_1min`` is the load average at the end,
to read the rates against. For example::

    python benchmarks/gym.py --envs 1000 --steps 200
    python benchmarks/gym.py --baselines --episodes 20
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only add hand-offs

import argparse
import json
import time
import warnings

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

import unicyclist.gym as ug

BASELINES = ("robust", "scheduled", "fixed", "lqg", "bangbang")


def vector_rate(envs: int, steps: int, seed: int, **settings: object) -> float:
    """Environment steps per second of the vector environment (after a warm-up step)."""
    venv = ug.RideVectorEnv(envs, **settings)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    lim = venv.robot.limits
    acts = rng.uniform(-1.0, 1.0, (steps, envs, 2)) * lim
    venv.step(acts[0])  # compiles on first use
    t0 = time.perf_counter()
    for k in range(steps):
        venv.step(acts[k])
    return envs * steps / (time.perf_counter() - t0)


def single_rate(steps: int, seed: int) -> float:
    """Steps per second of one unwrapped environment, resets included."""
    env = ug.RideEnv()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    acts = rng.uniform(-1.0, 1.0, (steps, 2)) * env.robot.limits
    env.step(acts[0])
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, term, trunc, _ = env.step(acts[k])
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def conformance() -> bool:
    """Whether every registered id passes Gymnasium's environment checker."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # infinite observation bounds, unnormalised actions
        for env_id in ug.ENV_IDS:
            env = gymnasium.make(env_id)
            check_env(env.unwrapped)
            env.close()
    return True


def baselines(names: list[str], episodes: int, seed: int, env_id: str) -> list[dict]:
    """Each controller as a policy over ``episodes`` seeded episodes (one JSON line each)."""
    out = []
    env = gymnasium.make(env_id)
    zero = ug.evaluate(
        env, lambda obs: np.zeros(2), episodes=episodes, seed=seed, name="zero torque"
    )
    rows = [zero.to_dict()]
    print(json.dumps({"env": env_id, **rows[0]}), flush=True)
    for name in names:
        t0 = time.perf_counter()
        policy = ug.ControllerPolicy(env, name)
        build = time.perf_counter() - t0
        ev = ug.evaluate(env, policy, episodes=episodes, seed=seed, name=name)
        row = {"env": env_id, **ev.to_dict(), "build_s": build}
        print(json.dumps(row), flush=True)
        rows.append(row)
    out.extend(rows)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--envs", type=int, default=1000, help="robots in the vector environment")
    ap.add_argument("--steps", type=int, default=200, help="vector steps timed")
    ap.add_argument("--single-steps", type=int, default=5000, help="single-environment steps")
    ap.add_argument("--baselines", action="store_true", help="ride the controllers as policies")
    ap.add_argument("--controllers", nargs="+", default=list(BASELINES))
    ap.add_argument("--episodes", type=int, default=10, help="seeded episodes per policy")
    ap.add_argument("--env", default="Unicyclist-Ride-v0", help="environment of the baselines")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="also time the vector environment stepping on this many threads",
    )
    args = ap.parse_args()
    result: dict = {
        "steps_per_s": vector_rate(args.envs, args.steps, args.seed),
        "steps_per_s_single": single_rate(args.single_steps, args.seed),
        "steps_per_s_no_friction": vector_rate(args.envs, args.steps, args.seed, friction=False),
        "check_env": conformance(),
        "threads": args.threads,
        "envs": args.envs,
        "gymnasium": gymnasium.__version__,
    }
    if args.threads > 1:
        result["steps_per_s_threads"] = vector_rate(
            args.envs, args.steps, args.seed, threads=args.threads
        )
    if args.baselines:
        result["baselines"] = baselines(args.controllers, args.episodes, args.seed, args.env)
    result["machine_load_1min"] = os.getloadavg()[0]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
