"""Exceptions raised for bad input. All subclass :class:`UnicyclistError` (a ValueError),
so that the command line can report any of them in one line."""

from __future__ import annotations

__all__ = [
    "DesignError",
    "OutputBusy",
    "OutputError",
    "ParameterError",
    "ScheduleError",
    "SimulationError",
    "UnicyclistError",
]


class UnicyclistError(ValueError):
    """Base class: a quantity, its value and what was expected, in one message."""


class ParameterError(UnicyclistError):
    """A parameter file or value that describes no physical robot."""


class DesignError(UnicyclistError):
    """A design specification that is malformed, or a design that cannot be made."""


class ScheduleError(UnicyclistError):
    """A gain schedule asked for outside its domain, or built on a degenerate grid."""


class SimulationError(UnicyclistError):
    """A simulation set up with inconsistent or non-physical settings."""


class OutputError(UnicyclistError):
    """An output path that cannot be written, or would replace something it must not."""


class OutputBusy(OutputError):
    """An output folder or file that another run is writing at the moment."""
