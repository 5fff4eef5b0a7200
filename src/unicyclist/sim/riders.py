"""Riding controllers by name: what balances a nonlinear plant in both planes and follows
a commanded wheel speed and heading.

A riding controller drives both motors (``Gamma_w``, ``Gamma_t``) of a nonlinear plant
(``full`` or ``thesis``) and reads the references ``psi_c`` (heading, rad) and
``Omega_c`` (wheel speed, rad/s). The ``ride`` scenario and ``unicyclist campaign`` pick
one by name from :data:`RIDERS`:

==============  ================================================================
``fixed``       discrete lateral LQG with gains frozen at the design spec's lateral
                wheel speed (chapter 5 at one speed), complete longitudinal LQG
``scheduled``   the same discrete LQG with gains scheduled on the measured wheel
                speed (chapter 5, figure 5.3.2)
``bangbang``    pulse-width-modulated bang-bang heading control with friction
                estimation around the scheduled LQG (chapter 6)
``bangbang-     the same with the pulse amplitude modulated together with its width
settle``        (settle mode of :mod:`unicyclist.design.bangbang`), told the ride's
                turntable motor lag
``lqg``         the continuous-time designs of chapters 3 and 4 (longitudinal and
                lateral LQG) discretised by zero-order hold, fixed at the design speed
``robust``      the robust riding controller (:mod:`unicyclist.controllers.robust`):
                the design spec's robust design (a design file of ``unicyclist design
                --auto``), or one designed on the spot for the robot
                (:func:`robust_design`, cached per robot and sample period)
==============  ================================================================

The firmware export (:mod:`unicyclist.export.riding`) offers the same names: this is
the one registry of riding controllers.

Adding a controller is one line::

    register_rider("mine", "mypackage.mymodule:build_mine", "what it is, in one line")

where ``build_mine(setup: RideSetup)`` returns a controller with a ``bind(plant)``
method (any :class:`unicyclist.controllers.interface.Controller`). The target may also be the
function itself; a ``"module:function"`` string is imported only when the controller is
first used, so registering costs nothing and creates no import cycle.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError

# the registry itself imports no numerics (``unicyclist export --help`` lists it)
if TYPE_CHECKING:
    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import Parameters
    from unicyclist.sim.actuators import ActuatorConfig
    from unicyclist.sim.plants import Plant

__all__ = [
    "DEFAULT_RIDER",
    "RIDERS",
    "RideSetup",
    "Rider",
    "build_rider",
    "register_rider",
    "rider",
    "rider_names",
    "robust_design",
]

DEFAULT_RIDER = "robust"
"""The riding controller a ride uses when none is named."""

SCHEDULE_POINTS = 24
"""Knots of the gain schedules built for a ride (geometric grid over its speed span)."""


@dataclass(frozen=True)
class RideSetup:
    """What a riding controller's builder receives."""

    params: Parameters
    """The robot the controller is designed for (nominal: parameter errors are the
    plant's, not the design's)."""
    spec: DesignSpec
    """Design choices; ``spec.lateral.wheel_speed`` is the fixed controllers' design speed."""
    plant: Plant
    """The plant it will be bound to."""
    speed_span: tuple[float, float]
    """Wheel speeds the ride may command, rad/s (what a gain schedule must cover)."""
    actuators: ActuatorConfig
    """Motor limits and lags of the ride (a controller may check its torques against them)."""

    @property
    def sample_period(self) -> float:
        return self.spec.sample_period


@dataclass(frozen=True)
class Rider:
    """A named riding controller."""

    name: str
    target: Callable[[RideSetup], Any] | str
    """The builder, or ``"module:function"`` naming it."""
    summary: str

    def builder(self) -> Callable[[RideSetup], Any]:
        if callable(self.target):
            return self.target
        mod, _, fn = self.target.partition(":")
        try:
            return getattr(importlib.import_module(mod), fn)
        except (ModuleNotFoundError, AttributeError) as exc:
            raise SimulationError(
                f"riding controller {self.name!r}: cannot load {self.target!r} ({exc})"
            ) from None


RIDERS: dict[str, Rider] = {}


def register_rider(name: str, target: Callable[[RideSetup], Any] | str, summary: str) -> Rider:
    """Add a riding controller under ``name`` (an existing name is an error).

    Parameters
    ----------
    name
        What ``--controller`` and a campaign spec's ``controller`` call it.
    target
        ``build(setup: RideSetup) -> Controller``, or the string ``"module:function"``.
    summary
        One line for listings.

    Returns
    -------
    Rider
        The registered entry.

    Raises
    ------
    SimulationError
        When the name is taken.
    """
    if name in RIDERS:
        raise SimulationError(f"riding controller {name!r} is already registered")
    RIDERS[name] = Rider(name, target, summary)
    return RIDERS[name]


def rider_names() -> list[str]:
    """The registered riding controllers' names."""
    return list(RIDERS)


def rider(name: str) -> Rider:
    """The riding controller called ``name``; unknown names get the nearest suggestion."""
    try:
        return RIDERS[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(str(name), list(RIDERS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SimulationError(
            f"unknown riding controller {name!r}{hint}; expected one of {', '.join(RIDERS)}"
        ) from None


def build_rider(name: str, setup: RideSetup) -> Any:
    """Build the riding controller ``name`` for ``setup`` (not yet bound)."""
    return rider(name).builder()(setup)


# ------------------------------------------------------------------ built-in controllers


def _longitudinal(setup: RideSetup) -> Any:
    from unicyclist.controllers import lti as ctl
    from unicyclist.design.longitudinal import design_longitudinal

    design = design_longitudinal(setup.params, setup.spec.longitudinal)
    return ctl.longitudinal_lqg(design, setup.sample_period)


def _schedule(setup: RideSetup) -> Any:
    from unicyclist.design.schedule import build_schedule

    lo, hi = setup.speed_span
    return build_schedule(
        setup.params,
        setup.spec,
        lo=lo,
        hi=hi,
        points=SCHEDULE_POINTS,
        T=setup.sample_period,
        check=False,
    )


def fixed_lqg(setup: RideSetup) -> Any:
    """Discrete lateral LQG frozen at the spec's lateral design speed (5.2), with the
    complete longitudinal LQG (3.8)."""
    from unicyclist.controllers.lateral import ScheduledLQG

    return ScheduledLQG.fixed(setup.params, setup.spec, longitudinal=_longitudinal(setup))


def scheduled_lqg(setup: RideSetup) -> Any:
    """Discrete lateral LQG scheduled on the measured wheel speed over the ride's speed
    span (5.3), with the complete longitudinal LQG (3.8)."""
    from unicyclist.controllers.lateral import ScheduledLQG

    return ScheduledLQG.scheduled(setup.spec, _schedule(setup), longitudinal=_longitudinal(setup))


def bang_bang(setup: RideSetup) -> Any:
    """Bang-bang heading control with friction estimation (6.4, 6.5) around the
    scheduled discrete LQG, with the complete longitudinal LQG. The pulse amplitude is
    the thesis's setting, checked against the turntable motor's limit."""
    from unicyclist.controllers.bangbang import BangBangController
    from unicyclist.design.bangbang import BangBangSettings

    s = BangBangSettings(sample_period=setup.sample_period)
    limit = setup.actuators.limits.get("Gamma_t")
    if limit is not None:
        s.check_limit(limit)
    return BangBangController.scheduled(
        setup.params, setup.spec, _schedule(setup), s, longitudinal=_longitudinal(setup)
    )


def bang_bang_settle(setup: RideSetup) -> Any:
    """:func:`bang_bang` with the pulse amplitude modulated together with its width
    (``mode = "settle"`` of :class:`unicyclist.design.bangbang.BangBangSettings`), told
    the ride's turntable motor lag."""
    from unicyclist.controllers.bangbang import BangBangController

    thesis = bang_bang(setup)
    lag = float(setup.actuators.time_constants.get("Gamma_t", 0.0))
    s = thesis.settings.with_(mode="settle", motor_lag=lag)
    return BangBangController.scheduled(
        setup.params, setup.spec, thesis.schedule, s, longitudinal=thesis.longitudinal
    )


def continuous_lqg(setup: RideSetup) -> Any:
    """The continuous longitudinal (3.8) and lateral (4.8) LQG designs, discretised by
    zero-order hold, at the spec's lateral design speed."""
    from unicyclist.controllers import lti as ctl
    from unicyclist.design.lateral import design_lateral

    lat = ctl.lateral_lqg(design_lateral(setup.params, setup.spec.lateral), setup.sample_period)
    return ctl.combine(_longitudinal(setup), lat)


_ROBUST_DESIGNS: dict[tuple[tuple[float, ...], float], Any] = {}


def robust_design(params: Parameters, sample_period: float = 0.01) -> Any:
    """The automatic design (:func:`unicyclist.design.auto.auto_design`) of the robust
    controller for robot ``params`` at ``sample_period``, with the motor lags of the
    ``thesis`` actuator preset (2.2.1) in its model. Its motor limits are the chapter 2
    motors' for the thesis robot and, for any other robot, the default scaled to it
    (:func:`unicyclist.params.default_motor_limits`: a robot with its own ``[motors]``
    table is designed with ``unicyclist design --auto --params FILE --out``). Designs
    are cached per robot and sample period within the process (a campaign worker
    designs once).

    Parameters
    ----------
    params
        The robot.
    sample_period
        The controller's sample period T, s.

    Returns
    -------
    unicyclist.design.auto.AutoDesign

    Raises
    ------
    unicyclist.errors.DesignError
        For a robot no controller of this structure can ride (one line naming why).

    References
    ----------
    Thesis 2.2.1 (motor lags), 2.2 (motor ratings).
    """
    from dataclasses import astuple

    from unicyclist.design.auto import AutoChoices, auto_design
    from unicyclist.params import motor_limits, motor_preset, preset
    from unicyclist.sim.actuators import ACTUATOR_PRESETS

    key = (astuple(params), float(sample_period))
    d = _ROBUST_DESIGNS.get(key)
    if d is None:
        lags = ACTUATOR_PRESETS["thesis"]
        tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
        motors = motor_preset("thesis") if params == preset("thesis") else motor_limits(params)
        d = auto_design(
            params,
            motors,
            time_constants=tc,
            choices=AutoChoices(sample_period=float(sample_period)),
            margins=False,
        )
        if len(_ROBUST_DESIGNS) >= 16:
            _ROBUST_DESIGNS.clear()
        _ROBUST_DESIGNS[key] = d
    return d


def robust(setup: RideSetup) -> Any:
    """The robust riding controller: the spec's robust design when it holds one, else
    :func:`robust_design` for the setup's robot and sample period."""
    from unicyclist.controllers.robust import RobustController

    d = setup.spec.robust or robust_design(setup.params, setup.sample_period)
    return RobustController(d)


def mission(setup: RideSetup) -> Any:
    """The mission supervisor (:class:`unicyclist.controllers.mission.MissionSupervisor`):
    the robust riding controller of :func:`robust` and the station policy that ships for
    the robot (or the one beside the design file, written by ``design --auto
    --station-policy``), which holds at rest whenever the speed command is zero. In a
    ride it rides as the robust controller does, from the first sample."""
    from unicyclist.controllers.mission import MissionSupervisor
    from unicyclist.controllers.policy import policy_for

    policy = policy_for(setup.params, setup.spec.station_policy_file)
    policy.check_robot(setup.params, "the mission's station policy")
    return MissionSupervisor(robust(setup), policy)


register_rider("fixed", fixed_lqg, "discrete LQG, gains fixed at the design wheel speed (ch. 5)")
register_rider(
    "scheduled", scheduled_lqg, "discrete LQG scheduled on the measured wheel speed (ch. 5)"
)
register_rider("bangbang", bang_bang, "bang-bang heading control with friction estimation (ch. 6)")
register_rider(
    "bangbang-settle", bang_bang_settle, "bang-bang, pulse amplitude modulated with its width"
)
register_rider(
    "lqg", continuous_lqg, "continuous LQG designs of ch. 3-4, fixed at the design speed"
)
register_rider(
    "robust",
    robust,
    "robust riding controller (design --auto): scheduled discrete LQ "
    "with integral action, yaw friction compensated every sample, recovery mode",
)
register_rider(
    "mission",
    mission,
    "mission supervisor: the station policy at rest, the robust controller riding, "
    "starts and stops between them",
)
