"""unicyclist: model, design, simulate and verify the controllers of a robotic unicycle
whose rider is replaced by a turntable (a reaction wheel about the frame's vertical axis).

The robot's parameters (:class:`Parameters`, :func:`preset`, :func:`load`, :func:`save`)
are imported on first use, so that ``import unicyclist`` (and ``unicyclist --help``)
stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from unicyclist.errors import (
    CommandLineError,
    ControllerError,
    DesignError,
    ModelError,
    ParameterError,
    ScheduleError,
    SimulationError,
    UnicyclistError,
    UnicyclistTypeError,
)

if TYPE_CHECKING:
    from unicyclist.params import Parameters, load, preset, save

__version__ = "0.1.0"

__all__ = [
    "CommandLineError",
    "ControllerError",
    "DesignError",
    "ModelError",
    "ParameterError",
    "Parameters",
    "ScheduleError",
    "SimulationError",
    "UnicyclistError",
    "UnicyclistTypeError",
    "__version__",
    "load",
    "preset",
    "save",
]

_FROM_PARAMS = ("Parameters", "load", "preset", "save")


def __getattr__(name: str) -> Any:
    if name in _FROM_PARAMS:
        from unicyclist import params

        return getattr(params, name)
    raise AttributeError(f"module 'unicyclist' has no attribute {name!r}")
