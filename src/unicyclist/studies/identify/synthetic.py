"""Synthetic identification experiments: logs of a known robot, and a wrong start.

Used to verify the identification on robots whose parameters are known: the ``excite``
scenario rides ``robot`` with the chapter 2 sensor noise and stick-slip friction and its
sensor log is read back as a robot's logger would have written it; :func:`perturbed`
gives starting values off by tens of percent, as a builder's estimates are.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unicyclist.design.bangbang import STICTION_RATIO
from unicyclist.design.spec import DesignSpec, thesis_spec
from unicyclist.params import Parameters
from unicyclist.studies.identify.logs import Log, read_log

__all__ = ["Experiment", "friction_for", "perturbed", "run_experiment"]


def friction_for(robot: Parameters, share: float = 0.15) -> tuple[float, float]:
    """Kinematic and stiction levels (N m) scaled to a robot: ``share`` of the roll
    gravity moment at half a degree (the ``excite`` scenario's turntable excitation),
    stiction 1.5 times that (6.6)."""
    p = robot
    roll = (p.total_mass * p.r_w + p.m_f * p.r_f + p.m_t * p.l_t) * p.g
    k = share * roll * math.sin(math.radians(0.5))
    return k, STICTION_RATIO * k


@dataclass(frozen=True)
class Experiment:
    """Logs of one robot: one to fit, one to validate, and the truth."""

    robot: Parameters
    kinematic: float
    stiction: float
    fit: Log
    validation: Log
    fell: bool
    """The robot fell during a ride (then there are no logs)."""


def run_experiment(
    robot: Parameters,
    seed: int,
    *,
    duration: float = 60.0,
    validation_duration: float = 20.0,
    plant: str = "full",
    spec: DesignSpec | None = None,
    friction_share: float = 0.15,
    options: dict[str, float] | None = None,
) -> Experiment:
    """Ride ``robot`` through the ``excite`` scenario twice (seeds ``seed`` and
    ``seed + 1``) with the chapter 2 sensor noise and write and read back both logs;
    ``options`` are the scenario's (``turn``, ``speed_ratio``, ...)."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.sensors import sensor_preset

    spec = spec or thesis_spec()
    k, s = friction_for(robot, friction_share)
    fr = YawFriction(kinematic=k, stiction=s)
    sens = sensor_preset("thesis", robot)
    logs = []
    fell = False
    with tempfile.TemporaryDirectory() as tmp:
        for i, dur in enumerate((duration, validation_duration)):
            r = scenarios.run(
                "excite",
                robot,
                spec,
                plant=plant,
                duration=dur,
                seed=seed + i,
                friction=fr,
                sensors=sens,
                options=dict(options or {}),
            )
            fell = fell or r.fell
            if r.fell:
                return Experiment(robot, k, s, None, None, True)  # type: ignore[arg-type]
            path = Path(tmp) / f"log{i}.csv"
            r.to_csv(path)
            logs.append(read_log(path))
    return Experiment(robot, k, s, logs[0], logs[1], fell)


def perturbed(robot: Parameters, rng: np.random.Generator, spread: float = 0.2) -> Parameters:
    """Starting values off by up to ``spread`` (relative): each body's three moments of
    inertia by one common factor (so they stay a rigid body's), masses, lengths and
    viscous friction each by its own. Wheel radius, gear ratios and gravity are kept
    (measured directly)."""
    d = robot.to_dict()

    def f() -> float:
        return float(rng.uniform(1.0 - spread, 1.0 + spread))

    for body in ("W", "F", "T"):
        c = f()
        for j in (1, 2, 3):
            d[f"I{j}_{body}"] *= c
    for k in ("m_w", "m_f", "m_t", "r_f", "l_t", "f_psi"):
        d[k] *= f()
    return Parameters(**d)
