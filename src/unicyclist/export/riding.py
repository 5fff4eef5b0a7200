"""The riding controllers the firmware export offers, by name.

Each entry builds the controller for a robot, a design spec and the nonlinear plant it
will ride (longitudinal and lateral loops together, in one step function), exactly as
the simulator's scenarios build it, so that the firmware is the controller the scenarios
judged. Adding a controller is one :func:`register` call: the C is translated from its
compiled step, whatever that step is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from unicyclist.errors import ExportError

# listing the riding controllers (``unicyclist export --help``) imports no simulator
if TYPE_CHECKING:
    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import Parameters
    from unicyclist.sim.plants import Plant

__all__ = ["RIDING", "RidingController", "get", "names", "register"]


@dataclass(frozen=True)
class RidingController:
    """A controller the firmware export can generate."""

    name: str
    summary: str
    """One line for ``unicyclist export firmware --help``."""
    build: Callable[[Parameters, DesignSpec, Plant], Any]
    """Returns a controller with ``bind(plant)`` (a :class:`unicyclist.controllers.interface.
    BoundController` with a compiled step)."""
    scenario: str
    """The simulator scenario that rides this controller."""


RIDING: dict[str, RidingController] = {}


def register(rc: RidingController) -> RidingController:
    """Offer a controller to the export (an existing name is an error)."""
    if rc.name in RIDING:
        raise ExportError(f"riding controller {rc.name!r} is already registered")
    RIDING[rc.name] = rc
    return rc


def names() -> list[str]:
    return list(RIDING)


def get(name: str) -> RidingController:
    try:
        return RIDING[name]
    except KeyError:
        raise ExportError(
            f"controller = {name!r} is not one the firmware export offers; "
            f"expected one of {', '.join(RIDING)}"
        ) from None


def _lqg(params: Parameters, spec: DesignSpec, plant: Plant) -> Any:
    from unicyclist.controllers import lti as ctl
    from unicyclist.design.lateral import design_lateral
    from unicyclist.design.longitudinal import design_longitudinal

    T = spec.sample_period
    return ctl.combine(
        ctl.longitudinal_lqg(design_longitudinal(params, spec.longitudinal), T),
        ctl.lateral_lqg(design_lateral(params, spec.lateral), T),
    )


def _discrete_lqg(gains: str) -> Callable[[Parameters, DesignSpec, Plant], Any]:
    def build(params: Parameters, spec: DesignSpec, plant: Plant) -> Any:
        from unicyclist.sim.scenarios.schedule_ramp import ramp_controller

        return ramp_controller(params, spec, plant, gains=gains)

    return build


def _bang_bang_mode(mode: str) -> Callable[[Parameters, DesignSpec, Plant], Any]:
    def build(params: Parameters, spec: DesignSpec, plant: Plant) -> Any:
        from unicyclist.design.bangbang import BangBangSettings
        from unicyclist.sim.actuators import ACTUATOR_PRESETS
        from unicyclist.sim.scenarios.bangbang import bang_bang_controller

        # settle mode: the motor lag of the thesis's actuators (2.2.1)
        lag = ACTUATOR_PRESETS["thesis"]["Gamma_t_time_constant"] if mode == "settle" else 0.0
        s = BangBangSettings(sample_period=spec.sample_period, mode=mode, motor_lag=lag)  # type: ignore[arg-type]
        return bang_bang_controller(params, spec, plant, s, gains="scheduled")

    return build


_bang_bang = _bang_bang_mode("thesis")


register(
    RidingController(
        "lqg",
        "continuous LQG designs of chapters 3 and 4, discretised (zero-order hold)",
        _lqg,
        "fig-4.8.2.5",
    )
)
register(
    RidingController(
        "fixed",
        "discrete lateral LQG frozen at the design wheel speed, longitudinal LQG",
        _discrete_lqg("fixed"),
        "schedule-ramp",
    )
)
register(
    RidingController(
        "scheduled",
        "discrete lateral LQG scheduled on the measured wheel speed (chapter 5), longitudinal LQG",
        _discrete_lqg("scheduled"),
        "schedule-ramp",
    )
)
register(
    RidingController(
        "bangbang",
        "scheduled bang-bang turntable pulses with the friction estimator (chapter 6), "
        "longitudinal LQG",
        _bang_bang,
        "fig-6.6.1",
    )
)
register(
    RidingController(
        "bangbang-settle",
        "bang-bang with the pulse amplitude modulated together with its width (no fixed "
        "smallest pulse), friction estimator, longitudinal LQG",
        _bang_bang_mode("settle"),
        "fig-6.6.1",
    )
)


def _robust(params: Parameters, spec: DesignSpec, plant: Plant) -> Any:
    from unicyclist.controllers.robust import RobustController
    from unicyclist.sim.scenarios.robust import robust_design_for

    return RobustController(robust_design_for(params, spec.sample_period))


register(
    RidingController(
        "robust",
        "robust riding controller (design --auto): scheduled discrete LQ with integral "
        "action, yaw friction estimation and compensation every sample, recovery mode",
        _robust,
        "robust-ride",
    )
)
