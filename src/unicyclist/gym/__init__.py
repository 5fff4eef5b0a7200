"""Gymnasium environments on the validated full nonlinear plant.

Importing this package registers, with :func:`gymnasium.register`:

=========================  ==============================================================
``Unicyclist-Ride-v0``     ride at commanded wheel speeds and headings
                           (:class:`RideEnv`; vector: :class:`RideVectorEnv`)
``Unicyclist-Station-v0``  hold at rest where the episode starts (:class:`StationEnv`;
                           vector: :class:`StationVectorEnv`)
``PILCO-Unicycle-v0``      PILCO's unicycle task (Deisenroth & Rasmussen 2011) on our
                           plant with PILCO's robot (:class:`PilcoUnicycleEnv`)
=========================  ==============================================================

Every environment integrates with the simulator's engine (:mod:`unicyclist.gym.core`).
``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")`` gives the
native vector environment, which steps all robots in one compiled call.
"""

from __future__ import annotations

import gymnasium

from unicyclist.gym.errors import ResetNeeded
from unicyclist.gym.pilco import PILCO_MOTORS, PilcoUnicycleEnv, pilco_params
from unicyclist.gym.policies import ControllerPolicy, evaluate
from unicyclist.gym.ride import RideEnv, StationEnv
from unicyclist.gym.task import OBSERVATION_NAMES, RewardWeights
from unicyclist.gym.vector import RideVectorEnv, StationVectorEnv

__all__ = [
    "ENV_IDS",
    "OBSERVATION_NAMES",
    "PILCO_MOTORS",
    "ControllerPolicy",
    "PilcoUnicycleEnv",
    "ResetNeeded",
    "RewardWeights",
    "RideEnv",
    "RideVectorEnv",
    "StationEnv",
    "StationVectorEnv",
    "evaluate",
    "pilco_params",
    "register",
]

ENV_IDS: tuple[str, ...] = ("Unicyclist-Ride-v0", "Unicyclist-Station-v0", "PILCO-Unicycle-v0")
"""The registered ids."""

_ENTRIES = {
    "Unicyclist-Ride-v0": ("unicyclist.gym.ride:RideEnv", "unicyclist.gym.vector:RideVectorEnv"),
    "Unicyclist-Station-v0": (
        "unicyclist.gym.ride:StationEnv",
        "unicyclist.gym.vector:StationVectorEnv",
    ),
    "PILCO-Unicycle-v0": ("unicyclist.gym.pilco:PilcoUnicycleEnv", None),
}


def register() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (done on import; repeating is harmless)."""
    for env_id, (entry, vector) in _ENTRIES.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=entry,
            vector_entry_point=vector,
            disable_env_checker=False,
        )


register()
