"""The environments' errors: the simulator's classes, recognisable by Gymnasium too.

Bad input to an environment (an action of the wrong shape, type or range, an unknown
reset option) raises :class:`unicyclist.errors.SimulationError` or
:class:`unicyclist.errors.SimulationTypeError`, one line naming the value and what was
expected. A step without a reset, or after the episode ended, raises
:class:`ResetNeeded`, which is both a :class:`SimulationError` and Gymnasium's own
:class:`gymnasium.error.ResetNeeded`.
"""

from __future__ import annotations

import gymnasium

from unicyclist.errors import SimulationError

__all__ = ["ResetNeeded"]


class ResetNeeded(SimulationError, gymnasium.error.ResetNeeded):
    """``step`` called before ``reset`` or after the episode terminated or was truncated."""
