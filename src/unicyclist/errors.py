"""Exceptions raised for bad input, one class per layer.

Every exception here subclasses :class:`UnicyclistError` (a :class:`ValueError`), so that
the command line reports any of them in one line with exit status 2. Each layer raises
its own class and never another layer's:

=====================  ==========================================================
class                  raised by
=====================  ==========================================================
:class:`ParameterError`   ``params``: a parameter file or value that is no robot
:class:`ModelError`       ``mechanics``, ``linear``, ``analysis``: a model asked for
                          something it cannot give (unknown state, operating point)
:class:`DesignError`      ``design``: a malformed specification, an impossible design
:class:`ScheduleError`    ``design.schedule``: a schedule used outside its domain
:class:`ControllerError`  ``controllers``: a controller that cannot be built from its
                          designs or bound to a plant
:class:`SimulationError`  ``sim``, ``studies``: inconsistent or non-physical settings
:class:`ExportError`      ``export``: firmware that cannot be generated, built or run
:class:`AnimationError`   ``animation``: a run that cannot be animated, a bad video setting
:class:`CommandLineError` ``cli``: arguments that make no command
:class:`OutputError`      ``atomic``, ``outlock``: an output path that cannot be written
                          (:class:`OutputBusy`: another run is writing it)
:class:`SeedError`        ``seeds``: a random seed out of range
=====================  ==========================================================

:class:`UnicyclistTypeError` (a :class:`TypeError` as well) marks an argument of the
wrong type; the layer classes have ``TypeError`` counterparts derived from both.
:class:`UnicyclistError` itself is only a base class and is never raised.

A :class:`ControllerError` is both a :class:`DesignError` and a :class:`SimulationError`:
a controller is built from designs and bound to a simulated plant, and callers of either
layer catch it as theirs.
"""

from __future__ import annotations

__all__ = [
    "AnimationError",
    "CommandLineError",
    "ControllerError",
    "ControllerTypeError",
    "DesignError",
    "DesignTypeError",
    "ExportError",
    "ModelError",
    "ModelTypeError",
    "OutputBusy",
    "OutputError",
    "ParameterError",
    "ParameterTypeError",
    "ScheduleError",
    "ScheduleTypeError",
    "SeedError",
    "SimulationError",
    "SimulationTypeError",
    "UnicyclistError",
    "UnicyclistTypeError",
]


class UnicyclistError(ValueError):
    """Base class: a quantity, its value and what was expected, in one message."""


class UnicyclistTypeError(UnicyclistError, TypeError):
    """Base class of the errors for an argument of the wrong type."""


class ParameterError(UnicyclistError):
    """A parameter file or value that describes no physical robot."""


class ModelError(UnicyclistError):
    """A model (equations of motion, linearisation, analysis) asked for something it
    cannot give: an unknown state or input, an invalid operating point."""


class DesignError(UnicyclistError):
    """A design specification that is malformed, or a design that cannot be made."""


class ScheduleError(UnicyclistError):
    """A gain schedule asked for outside its domain, or built on a degenerate grid."""


class SimulationError(UnicyclistError):
    """A simulation set up with inconsistent or non-physical settings."""


class CommandLineError(UnicyclistError):
    """Command-line arguments that make no command (a file name of the wrong kind, a
    missing scenario name)."""


class AnimationError(UnicyclistError):
    """A run that cannot be animated (missing, malformed, non-finite), or a frame rate,
    size or video file that cannot be made."""


class ExportError(UnicyclistError):
    """Firmware that cannot be generated, compiled or run (a controller the C
    translation does not support, a missing compiler, a malformed firmware folder)."""


class ControllerError(DesignError, SimulationError):
    """A runtime controller that cannot be built from its designs or bound to a plant."""


class ParameterTypeError(ParameterError, UnicyclistTypeError):
    """A parameter of the wrong type."""


class ModelTypeError(ModelError, UnicyclistTypeError):
    """A model argument of the wrong type."""


class DesignTypeError(DesignError, UnicyclistTypeError):
    """A design argument of the wrong type."""


class ScheduleTypeError(ScheduleError, UnicyclistTypeError):
    """A schedule argument of the wrong type."""


class ControllerTypeError(ControllerError, UnicyclistTypeError):
    """A controller argument of the wrong type."""


class SimulationTypeError(SimulationError, UnicyclistTypeError):
    """A simulation argument of the wrong type."""


class SeedError(UnicyclistError):
    """A random seed that is not an integer from 0 to 2**63 - 1."""


class OutputError(UnicyclistError):
    """An output path that cannot be written, or would replace something it must not."""


class OutputBusy(OutputError):
    """An output folder or file that another run is writing at the moment."""
