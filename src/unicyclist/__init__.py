"""unicyclist: model, design, simulate and verify the controllers of a robotic unicycle
whose rider is replaced by a turntable (a reaction wheel about the frame's vertical axis).
"""

from unicyclist.errors import (
    DesignError,
    ParameterError,
    ScheduleError,
    SimulationError,
    UnicyclistError,
)
from unicyclist.params import Parameters, load, preset, save

__version__ = "0.1.0"

__all__ = [
    "DesignError",
    "ParameterError",
    "Parameters",
    "ScheduleError",
    "SimulationError",
    "UnicyclistError",
    "__version__",
    "load",
    "preset",
    "save",
]
