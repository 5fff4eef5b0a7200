"""What every runtime controller provides: one compiled step over flat arrays.

A controller is *bound* to a plant (``controller.bind(plant)``), which gives a
:class:`BoundController`: a compiled step function with the signature
:data:`CONTROLLER_SIG`, its constant vector, its initial state, the names of its states
and of the references it reads. Once per sample the sampled-data engine calls

    step(t, z, y, r, c, u)

with

* ``t`` the sample time, s;
* ``z`` the controller's state (float64, length ``initial_state.size``), replaced in
  place by the next one;
* ``y`` the measurements: every plant state in the plant's order, after the sensors;
* ``r`` the references, in the order of ``reference_names``;
* ``c`` the constants (float64, layout documented by each controller module);
* ``u`` the motor commands to write, one per plant input (zero for those not driven).

Every argument is a contiguous float64 array (``t`` a float64 scalar), so that the same
step can be compiled to C with no Python object in it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numba import types
from numpy.typing import NDArray

from unicyclist.layout import Layout

__all__ = ["CONTROLLER_SIG", "BoundController", "Controller", "PlantPorts"]

_V = types.float64[::1]
CONTROLLER_SIG = types.void(types.float64, _V, _V, _V, _V, _V)
"""Controller step ``step(t, z, y, r, c, u)``: reads measurements ``y`` and references
``r`` at time ``t``, writes the commands ``u`` (one per plant input, zero for those it does
not drive) and replaces its state ``z`` by the next one. ``c`` holds its constants."""


class PlantPorts(Protocol):
    """What a controller needs to know of a plant to bind to it."""

    @property
    def kind(self) -> str: ...

    @property
    def state_names(self) -> tuple[str, ...]: ...

    @property
    def input_names(self) -> tuple[str, ...]: ...

    @property
    def wheel_speed(self) -> float: ...


@dataclass(frozen=True)
class BoundController:
    """A controller ready for the engine: compiled step, constants, initial state."""

    name: str
    step: Any = field(repr=False)
    constants: NDArray[np.float64] = field(repr=False)
    initial_state: NDArray[np.float64] = field(repr=False)
    """z at t = 0; may be longer than ``state_names`` (scratch space for the step)."""
    state_names: tuple[str, ...]
    reference_names: tuple[str, ...]
    description: dict[str, Any] = field(default_factory=dict, repr=False)
    """What to record in result files so that the run can be reproduced."""
    state_layout: Layout | None = field(default=None, repr=False)
    """The declared layout of the leading entries of the state (the controller's own;
    a packed controller's and scratch space may follow), where the controller has one."""


class Controller(Protocol):
    """Anything that can be bound to a plant."""

    @property
    def name(self) -> str: ...

    def bind(self, plant: Any) -> BoundController: ...
