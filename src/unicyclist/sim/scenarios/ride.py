"""The scenario ``ride``: any riding controller on a nonlinear plant at a commanded wheel
speed, from an initial roll and pitch, with a heading step and optionally a speed step.

The controller is picked by name from :mod:`unicyclist.sim.riders` (``robust``, the
default, ``fixed``, ``scheduled``, ``bangbang``, ``lqg`` and whatever else is registered
there). The robot
starts upright-rolling at the commanded wheel speed ``W`` (total wheel rate), tilted by
``roll0`` and ``pitch0``; the heading command steps by ``heading_step`` at
``heading_time`` and the wheel-speed command by ``speed_step`` at ``speed_time``.

:class:`RideConditions` holds one ride's conditions as plain data; :func:`build_ride`
turns them into a :class:`unicyclist.sim.loop.Simulation`, and :func:`ride_initial_state`
/ :func:`ride_references` give the two per-run tables that a campaign varies on top of one
prepared simulation, so that a campaign run and ``unicyclist simulate ride`` with the same
conditions run the same loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.sim.actuators import ActuatorConfig, actuator_preset
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import Parameters
    from unicyclist.sim import plants
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings, Simulation
    from unicyclist.sim.sensors import SensorConfig

__all__ = [
    "SCHEDULE_SPAN",
    "RideConditions",
    "build_ride",
    "ride_initial_state",
    "ride_references",
    "speed_span",
]

DEG = math.pi / 180.0

SCHEDULE_SPAN = (0.25, 12.0)
"""A ride's gain schedules cover at least these multiples of the lateral design wheel
speed, widened to every speed the ride commands."""


def _number(name: str, v: Any, *, positive: bool = False, unit: str = "") -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SimulationError(f"ride {name} = {v!r}{unit} must be a finite number")
    if positive and not v > 0:
        raise SimulationError(f"ride {name} = {v!r}{unit} must be positive")
    return float(v)


@dataclass(frozen=True)
class RideConditions:
    """One ride's commanded speed, initial tilt and command steps (plain data)."""

    wheel_speed: float
    """Commanded (and initial) total wheel rate W, rad/s."""
    roll0_deg: float = 0.0
    """Initial roll, degrees."""
    pitch0_deg: float = 0.0
    """Initial pitch, degrees."""
    heading_step: float = 0.5
    """Step of the heading command, rad."""
    heading_time: float = 2.0
    """Time of the heading step, s."""
    speed_step: float = 0.0
    """Step of the wheel-speed command, rad/s."""
    speed_time: float = 10.0
    """Time of the speed step, s."""

    def __post_init__(self) -> None:
        _number("wheel_speed", self.wheel_speed, unit=" rad/s")
        _number("roll0_deg", self.roll0_deg, unit=" deg")
        _number("pitch0_deg", self.pitch0_deg, unit=" deg")
        _number("heading_step", self.heading_step, unit=" rad")
        _number("heading_time", self.heading_time, unit=" s")
        _number("speed_step", self.speed_step, unit=" rad/s")
        _number("speed_time", self.speed_time, unit=" s")
        for k in ("roll0_deg", "pitch0_deg"):
            if abs(getattr(self, k)) >= 90.0:
                raise SimulationError(f"ride {k} = {getattr(self, k)!r} deg must be within ±90")

    @property
    def final_speed(self) -> float:
        """The wheel speed commanded at the end, rad/s."""
        return self.wheel_speed + self.speed_step

    def to_dict(self) -> dict[str, float]:
        return {
            "wheel_speed": self.wheel_speed,
            "roll0_deg": self.roll0_deg,
            "pitch0_deg": self.pitch0_deg,
            "heading_step": self.heading_step,
            "heading_time": self.heading_time,
            "speed_step": self.speed_step,
            "speed_time": self.speed_time,
        }


def speed_span(spec: DesignSpec, speeds: tuple[float, float]) -> tuple[float, float]:
    """The wheel speeds a ride's gain schedule covers: :data:`SCHEDULE_SPAN` times the
    lateral design speed, widened to the commanded ``speeds`` (lowest, highest; speeds at
    or below zero are left to the schedule's end value)."""
    W = spec.lateral.wheel_speed
    if not W > 0:
        raise SimulationError(f"lateral design wheel speed {W!r} rad/s must be positive")
    lo, hi = SCHEDULE_SPAN[0] * W, SCHEDULE_SPAN[1] * W
    if speeds[0] > 0:
        lo = min(lo, speeds[0])
    return lo, max(hi, speeds[1])


def ride_initial_state(plant: plants.Plant, ride: RideConditions) -> NDArray[np.float64]:
    """Upright rolling at the ride's wheel speed, tilted by its initial roll and pitch."""
    return replace(plant, wheel_speed=ride.wheel_speed).initial_state(
        {"phi": ride.roll0_deg * DEG, "theta": ride.pitch0_deg * DEG}
    )


def ride_references(
    names: tuple[str, ...], ride: RideConditions, n_steps: int, T: float
) -> NDArray[np.float64]:
    """The (n_steps, len(names)) reference table of a ride: ``psi_c`` and ``Omega_c``
    (other references stay zero)."""
    import numpy as np

    t = np.arange(n_steps) * T
    out = np.zeros((n_steps, len(names)))
    if "psi_c" in names:
        out[:, names.index("psi_c")] = ride.heading_step * (t >= ride.heading_time)
    if "Omega_c" in names:
        out[:, names.index("Omega_c")] = ride.wheel_speed + ride.speed_step * (t >= ride.speed_time)
    return out


def build_ride(
    params: Parameters,
    spec: DesignSpec,
    ride: RideConditions,
    *,
    controller: str = "robust",
    plant: str = "full",
    duration: float = 20.0,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    seed: int | None = None,
    **design: Any,
) -> Simulation:
    """One ride, ready to run.

    Parameters
    ----------
    params
        The robot simulated (the plant).
    spec
        Design choices of the controller.
    ride
        Commanded speed, initial tilt, command steps.
    controller
        A riding controller's name (:mod:`unicyclist.sim.riders`; default ``robust``,
        which rides ``spec.robust`` when the spec holds a robust design).
    plant
        ``full`` or ``thesis`` (a nonlinear plant: the robot balances in both planes).
    duration, friction, sensors, actuators, settings, seed
        As for :func:`unicyclist.sim.loop.prepare`.
    **design
        What the controller is designed for: ``speeds``, the lowest and highest wheel
        speeds it must handle (default: those of ``ride``; gain schedules cover them,
        :func:`speed_span`), and ``design_params``, the robot (default ``params``).

    Returns
    -------
    Simulation

    Raises
    ------
    SimulationError
        For an unknown plant or controller, or invalid conditions.
    """
    import numpy as np

    from unicyclist.sim import plants
    from unicyclist.sim.loop import LoopSettings, prepare
    from unicyclist.sim.riders import RideSetup, build_rider

    if plant not in ("full", "thesis"):
        raise SimulationError(f"the ride scenario runs on the plants full, thesis, not {plant!r}")
    unknown = sorted(set(design) - {"speeds", "design_params"})
    if unknown:
        raise TypeError(f"build_ride() got an unexpected keyword argument {unknown[0]!r}")
    speeds: tuple[float, float] | None = design.get("speeds")
    design_params: Parameters | None = design.get("design_params")
    act = actuators or ActuatorConfig()
    lo_hi = speeds or (
        min(ride.wheel_speed, ride.final_speed),
        max(ride.wheel_speed, ride.final_speed),
    )
    pl = plants.make_plant(plant, params, ride.wheel_speed)
    setup = RideSetup(
        params=design_params or params,
        spec=spec,
        plant=pl,
        speed_span=speed_span(spec, lo_hi),
        actuators=act,
    )
    c = build_rider(controller, setup)
    st = settings or LoopSettings(sample_period=spec.sample_period)
    sim = prepare(
        pl,
        c,
        duration,
        friction=friction,
        sensors=sensors,
        actuators=act,
        settings=st,
        seed=seed,
        metadata={"ride": ride.to_dict(), "riding_controller": controller},
    )
    bound = sim.controller
    refs = ride_references(bound.reference_names, ride, sim.n_steps, st.sample_period)
    return sim.with_(x0=ride_initial_state(pl, ride), references=np.ascontiguousarray(refs))


def _actuators(ctx: ScenarioContext) -> ActuatorConfig:
    if ctx.actuators is not None:
        return ctx.actuators
    limit = float(ctx.option("motor_limit", 0.0))
    if limit < 0 or not math.isfinite(limit):
        raise SimulationError(f"ride motor_limit = {limit!r} N m must be >= 0 (0: no limit)")
    limits = {"Gamma_w": limit, "Gamma_t": limit} if limit > 0 else {}
    act = actuator_preset(str(ctx.option("actuators", "ideal")), limits=limits)
    top = float(ctx.option("top_speed", 0.0))
    if top < 0 or math.isnan(top):
        raise SimulationError(f"ride top_speed = {top!r} rad/s must be >= 0 (0: none)")
    if top > 0:
        if limit <= 0:
            raise SimulationError(
                f"ride top_speed = {top!r} rad/s needs a motor_limit (the peak torque of "
                "the motors' torque-speed line)"
            )
        act = replace(act, speed_limits={"Gamma_w": top, "Gamma_t": top})
    return act


def _build(ctx: ScenarioContext) -> Simulation:
    W = ctx.option("wheel_speed")
    t_speed = ctx.option("speed_time")
    ride = RideConditions(
        wheel_speed=float(ctx.spec.lateral.wheel_speed if W is None else W),
        roll0_deg=float(ctx.option("roll0", 0.0)),
        pitch0_deg=float(ctx.option("pitch0", 0.0)),
        heading_step=float(ctx.option("heading_step", 0.5)),
        heading_time=float(ctx.option("heading_time", 2.0)),
        speed_step=float(ctx.option("speed_step", 0.0)),
        speed_time=float(0.5 * ctx.duration if t_speed is None else t_speed),
    )
    return build_ride(
        ctx.params,
        ctx.spec,
        ride,
        controller=str(ctx.option("controller", "robust")),
        plant=ctx.plant,
        duration=ctx.duration,
        friction=ctx.friction,
        sensors=ctx.sensors,
        actuators=_actuators(ctx),
        settings=ctx.loop_settings(),
        seed=ctx.seed,
    )


register(
    Scenario(
        "ride",
        "Riding at a commanded wheel speed: heading step, optional speed step",
        "any riding controller (--controller) at wheel speed W from an initial roll/pitch, "
        "heading step at 2 s",
        20.0,
        _build,
        (("Omega",), ("psi",), ("theta", "phi"), ("Gamma_w", "Gamma_t")),
        plants=("full", "thesis"),
        default_plant="full",
        group="beyond",
        ground_path=True,
        options=(
            Option(
                "controller",
                str,
                "robust",
                "ride: riding controller (robust, fixed, scheduled, bangbang, lqg, ...)",
            ),
            Option(
                "wheel_speed",
                float,
                None,
                "ride: commanded wheel speed W, rad/s (None: the lateral design speed)",
            ),
            Option("roll0", float, 0.0, "ride: initial roll, deg"),
            Option("pitch0", float, 0.0, "ride: initial pitch, deg"),
            Option("heading_time", float, 2.0, "ride: time of the heading step, s"),
            Option("speed_step", float, 0.0, "ride: step of the wheel-speed command, rad/s"),
            Option("speed_time", float, None, "ride: time of the speed step, s (None: half time)"),
            Option(
                "actuators",
                str,
                "ideal",
                "ride: motor preset, ideal or thesis (lags)",
                choices=("ideal", "thesis"),
            ),
            Option("motor_limit", float, 0.0, "ride: torque limit of both motors, N m (0: none)"),
            Option(
                "top_speed",
                float,
                0.0,
                "ride: top speed of both motors, rad/s at the shaft (0: none)",
            ),
            Option("heading_step", float, 0.5, "ride: heading command step, rad"),
        ),
        compare_linear=False,
    )
)
