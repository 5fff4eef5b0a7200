"""The riding controllers the firmware export offers, by name.

They are the riding controllers of the simulator's registry
(:mod:`unicyclist.sim.riders`), built exactly as a ride builds them, so that the
firmware is the controller that ``unicyclist simulate ride`` and ``unicyclist
campaign`` judged, and a name that a campaign accepts is one the export accepts. Adding
a controller is one :func:`unicyclist.sim.riders.register_rider` call (or
:func:`register` here): the C is translated from its compiled step, whatever that step
is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from unicyclist.errors import ExportError, UnicyclistError

# listing the riding controllers (``unicyclist export --help``) imports no simulator
# beyond the registry itself
if TYPE_CHECKING:
    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import Parameters
    from unicyclist.sim.plants import Plant

__all__ = ["DEFAULT", "RidingController", "get", "names", "register"]

DEFAULT = "robust"
"""The controller exported when none is named."""


@dataclass(frozen=True)
class RidingController:
    """A controller the firmware export can generate."""

    name: str
    summary: str
    """One line for ``unicyclist export firmware --help``."""
    build: Callable[[Parameters, DesignSpec, Plant], Any]
    """Returns a controller with ``bind(plant)`` (a :class:`unicyclist.controllers.interface.
    BoundController` with a compiled step)."""
    scenario: str = "ride"
    """The simulator scenario that rides this controller (``--controller NAME``)."""


def _builder(name: str) -> Callable[[Parameters, DesignSpec, Plant], Any]:
    def build(params: Parameters, spec: DesignSpec, plant: Plant) -> Any:
        from unicyclist.sim.actuators import ActuatorConfig, actuator_preset
        from unicyclist.sim.riders import RideSetup, build_rider
        from unicyclist.sim.scenarios.ride import speed_span

        W = spec.lateral.wheel_speed
        # the motors' lags of the thesis preset (2.2.1), which the robust design also
        # assumes; no torque limits (the firmware clips at its own)
        lags = ActuatorConfig(time_constants=actuator_preset("thesis").time_constants)
        setup = RideSetup(
            params=params,
            spec=spec,
            plant=plant,
            speed_span=speed_span(spec, (W, W)),
            actuators=lags,
        )
        try:
            return build_rider(name, setup)
        except ExportError:
            raise
        except UnicyclistError as exc:
            raise ExportError(f"controller {name!r}: {exc}") from None

    return build


def register(rc: RidingController) -> RidingController:
    """Offer a controller to the export and to rides alike (an existing name is an
    error); ``rc.build(params, spec, plant)`` builds it."""
    from unicyclist.sim import riders

    if rc.name in riders.RIDERS:
        raise ExportError(f"riding controller {rc.name!r} is already registered")
    riders.register_rider(rc.name, lambda s: rc.build(s.params, s.spec, s.plant), rc.summary)
    return rc


def names() -> list[str]:
    """The names of the riding controllers (those of :mod:`unicyclist.sim.riders`)."""
    from unicyclist.sim import riders

    return riders.rider_names()


def get(name: str) -> RidingController:
    """The export's view of the riding controller ``name``."""
    from unicyclist.sim import riders

    if name not in riders.RIDERS:
        raise ExportError(
            f"controller = {name!r} is not one the firmware export offers; "
            f"expected one of {', '.join(riders.RIDERS)}"
        )
    r = riders.RIDERS[name]
    return RidingController(name, r.summary, _builder(name))
