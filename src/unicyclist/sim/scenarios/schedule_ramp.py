"""The scenario ``schedule-ramp``: the wheel speed ramps up through the gain schedule's
range while the heading command steps back and forth, on a nonlinear plant (chapter 5,
beyond figure 5.3.3).

The lateral controller is the discrete LQG of
:class:`unicyclist.controllers.lateral.ScheduledLQG`, with gains scheduled on the measured
wheel speed (``--gains scheduled``, the default) or frozen at the lateral design speed
(``--gains fixed``); the complete longitudinal LQG compensator is packed into the same
step, balancing the robot in pitch and driving it along the commanded wheel-speed ramp.
The comparison of both (:func:`unicyclist.studies.schedule_ramp.compare_ramp`) is a study.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    from unicyclist.controllers.lateral import ScheduledLQG
    from unicyclist.design.spec import DesignSpec
    from unicyclist.sim import plants
    from unicyclist.sim.loop import LoopSettings, Simulation

__all__ = [
    "PANELS",
    "SCHEDULE_POINTS",
    "SCHEDULE_SPAN",
    "RampSettings",
    "build_ramp",
    "ramp_controller",
]

SCHEDULE_SPAN = (0.25, 12.0)
"""The schedule of ``schedule-ramp`` covers these multiples of the lateral design wheel
speed (0.5 to 24 rad/s for the thesis's 2 rad/s)."""
SCHEDULE_POINTS = 24
"""Knots of that schedule (geometric grid)."""
PANELS: tuple[tuple[str, ...], ...] = (
    ("Omega", "schedule_speed"),
    ("psi", "psi_c"),
    ("phi",),
    ("theta",),
    ("Gamma_t",),
    ("Gamma_w",),
)
"""Wheel speed (measured, and the speed the gains were looked up at), heading and its
command, roll, pitch, the two motor torques."""


@dataclass(frozen=True)
class RampSettings:
    """The commanded wheel-speed ramp and heading steps of ``schedule-ramp``."""

    top_ratio: float = 8.0
    """Final commanded wheel speed as a multiple of the lateral design speed (the ramp
    starts at the design speed)."""
    ramp_time: float = 30.0
    """Duration of the ramp, s; the command holds the final speed afterwards."""
    heading_step: float = 0.5
    """The heading command alternates between +heading_step and -heading_step, rad ..."""
    heading_period: float = 5.0
    """... every heading_period s (starting at +heading_step at t = 0)."""

    def __post_init__(self) -> None:
        for name in ("top_ratio", "ramp_time", "heading_period"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (math.isfinite(v) and v > 0)
            ):
                raise SimulationError(f"schedule-ramp {name} = {v!r} must be a positive number")
        v = self.heading_step
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SimulationError(f"schedule-ramp heading_step = {v!r} rad must be finite")

    def wheel_speed(self, W: float) -> Any:
        """Omega_c(t) for lateral design speed ``W``."""
        import numpy as np

        top = self.top_ratio * W
        T_r = self.ramp_time

        def omega_c(t: Any) -> Any:
            return W + (top - W) * np.clip(np.asarray(t, float) / T_r, 0.0, 1.0)

        return omega_c

    def heading(self) -> Any:
        """psi_c(t)."""
        import numpy as np

        a, P = self.heading_step, self.heading_period

        def psi_c(t: Any) -> Any:
            return np.where((np.asarray(t, float) // P) % 2 == 0, a, -a)

        return psi_c

    def to_dict(self) -> dict[str, float]:
        return {
            "top_ratio": self.top_ratio,
            "ramp_time": self.ramp_time,
            "heading_step": self.heading_step,
            "heading_period": self.heading_period,
        }


def ramp_controller(
    params: Parameters, spec: DesignSpec, plant: plants.Plant, *, gains: str = "scheduled"
) -> ScheduledLQG:
    """The lateral controller of ``schedule-ramp``, scheduled over
    :data:`SCHEDULE_SPAN` or frozen at the lateral design speed, with the complete
    longitudinal LQG packed in on a plant that has a wheel."""
    from unicyclist.controllers import lti as ctl
    from unicyclist.controllers.lateral import ScheduledLQG
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.design.schedule import build_schedule

    T = spec.sample_period
    lon = None
    if "theta" in plant.state_names:
        lon = ctl.longitudinal_lqg(design_longitudinal(params, spec.longitudinal), T)
    if gains == "scheduled":
        W = spec.lateral.wheel_speed
        lo, hi = SCHEDULE_SPAN
        sch = build_schedule(
            params, spec, lo=lo * W, hi=hi * W, points=SCHEDULE_POINTS, T=T, check=False
        )
        return ScheduledLQG.scheduled(spec, sch, longitudinal=lon)
    if gains == "fixed":
        return ScheduledLQG.fixed(params, spec, longitudinal=lon)
    raise SimulationError(f"gains = {gains!r} must be 'scheduled' or 'fixed'")


def build_ramp(
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str = "full",
    gains: str = "scheduled",
    ramp: RampSettings | None = None,
    duration: float = 40.0,
    settings: LoopSettings | None = None,
    seed: int | None = None,
    **kw: Any,
) -> Simulation:
    """One ``schedule-ramp`` closed loop on a nonlinear plant, ready to run
    (``kw``: friction, sensors, actuators for :func:`unicyclist.sim.loop.prepare`)."""
    from unicyclist.sim import plants
    from unicyclist.sim.loop import LoopSettings, prepare

    if plant not in ("full", "thesis"):
        raise SimulationError(f"schedule-ramp runs on the plants full, thesis, not {plant!r}")
    rs = ramp or RampSettings()
    W = spec.lateral.wheel_speed
    if not W > 0:
        raise SimulationError(f"lateral design wheel speed {W!r} rad/s must be positive")
    pl = plants.make_plant(plant, params, W)
    c = ramp_controller(params, spec, pl, gains=gains)
    return prepare(
        pl,
        c,
        duration,
        references={"psi_c": rs.heading(), "Omega_c": rs.wheel_speed(W)},
        settings=settings or LoopSettings(sample_period=spec.sample_period),
        seed=seed,
        metadata={"ramp": rs.to_dict(), "gains": gains},
        **kw,
    )


def _build(ctx: ScenarioContext) -> Simulation:
    return build_ramp(
        ctx.params,
        ctx.spec,
        plant=ctx.plant,
        gains=str(ctx.option("gains", "scheduled")),
        ramp=RampSettings(
            top_ratio=float(ctx.option("top_ratio", 8.0)),
            ramp_time=float(ctx.option("ramp_time", 30.0)),
            heading_step=float(ctx.option("heading_step", 0.5)),
            heading_period=float(ctx.option("heading_period", 5.0)),
        ),
        duration=ctx.duration,
        settings=ctx.loop_settings(),
        seed=ctx.seed,
        friction=ctx.friction,
        sensors=ctx.sensors,
        actuators=ctx.actuators,
    )


register(
    Scenario(
        "schedule-ramp",
        "Wheel-speed ramp with heading steps: discrete lateral LQG, gains scheduled on the "
        "measured wheel speed (chapter 5) or fixed (--gains fixed)",
        "Omega_c ramps from the design speed to 8x it over 30 s, psi_c = +-0.5 rad every 5 s",
        40.0,
        _build,
        PANELS,
        plants=("full", "thesis"),
        default_plant="full",
        group="beyond",
        options=(
            Option(
                "gains",
                str,
                "scheduled",
                "schedule-ramp: lateral gains, scheduled or fixed",
                choices=("scheduled", "fixed"),
            ),
            Option(
                "top_ratio", float, 8.0, "schedule-ramp: final wheel speed / lateral design speed"
            ),
            Option("ramp_time", float, 30.0, "schedule-ramp: ramp duration, s"),
            Option("heading_step", float, 0.5, "schedule-ramp: heading command +-, rad"),
            Option("heading_period", float, 5.0, "schedule-ramp: heading switch period, s"),
        ),
        compare_linear=False,
    )
)
