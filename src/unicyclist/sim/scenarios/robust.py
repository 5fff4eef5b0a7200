"""The scenario ``robust-ride``: one ride of the robust controller on a nonlinear plant.

The robot starts upright rolling at ``--wheel-speed`` (default: 1 m/s forward) with an
initial roll ``--roll0`` (deg), commands that speed and steps the heading command by
``--heading-step`` at 2 s, with the yaw friction given on the command line (none by
default), the chapter 2 sensor noise, the 2.2.1 motor lags and the motors' peak torques.
The controller is :class:`unicyclist.controllers.robust.RobustController`, designed on the
spot by :func:`unicyclist.design.auto.auto_design`, or the design file's (``--design`` or
``--design-file``, written by ``unicyclist design --auto --out``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    from unicyclist.design.auto import AutoDesign
    from unicyclist.sim.loop import Simulation

__all__ = ["PANELS", "robust_design_for"]

PANELS: tuple[tuple[str, ...], ...] = (
    ("psi",),
    ("phi",),
    ("theta",),
    ("Omega",),
    ("Gamma_t_cmd",),
    ("Gamma_w_cmd",),
)


def robust_design_for(params: Parameters, sample_period: float | None = None) -> AutoDesign:
    """The automatic design for ``params`` with the chapter 2.2.1 motor lags; the thesis
    robot gets its chapter 2 motor limits, any other the scaled default
    (:func:`unicyclist.sim.riders.robust_design`, cached)."""
    from unicyclist.sim.riders import robust_design

    return robust_design(params, 0.01 if sample_period is None else sample_period)


def _build(ctx: ScenarioContext) -> Simulation:
    from unicyclist.controllers.robust import RobustController
    from unicyclist.design.auto import load_design
    from unicyclist.sim import plants
    from unicyclist.sim.loop import LoopSettings, prepare
    from unicyclist.sim.rides import ride_actuators
    from unicyclist.sim.sensors import sensor_preset

    if ctx.plant not in ("full", "thesis"):
        raise SimulationError(f"robust-ride runs on the plants full, thesis, not {ctx.plant!r}")
    path = str(ctx.option("design_file", "") or "")
    given = load_design(path) if path else ctx.spec.robust
    d = given or robust_design_for(ctx.params, ctx.spec.sample_period)
    p = d.params if path else ctx.params
    W = float(ctx.option("wheel_speed", 0.0) or 0.0) or 1.0 / p.r_w
    if not (math.isfinite(W) and W > 0):
        raise SimulationError(f"robust-ride wheel speed = {W!r} rad/s must be positive")
    step = float(ctx.option("heading_step", 0.5))
    pl = plants.make_plant(ctx.plant, p, W)
    refs: dict[str, Any] = {"psi_c": lambda t: step * (t >= 2.0), "Omega_c": W}
    return prepare(
        pl,
        RobustController(d),
        ctx.duration,
        initial={"phi": math.radians(float(ctx.option("roll0", 1.0)))},
        references=refs,
        friction=ctx.friction,
        sensors=ctx.sensors or sensor_preset("thesis", p),
        actuators=ctx.actuators or ride_actuators(d.motors),
        settings=LoopSettings(sample_period=d.sample_period),
        seed=0 if ctx.seed is None else ctx.seed,
        metadata={"robust_ride": {"wheel_speed": W, "heading_step": step}},
    )


register(
    Scenario(
        "robust-ride",
        "Robust riding controller: heading step with yaw friction, sensor noise, motor "
        "lags and limits (full nonlinear plant)",
        "the robust controller (design --auto) rides a 0.5 rad heading step at 2 s",
        20.0,
        _build,
        PANELS,
        plants=("full", "thesis"),
        default_plant="full",
        group="beyond",
        options=(
            Option("design_file", str, "", "robust-ride: design file of design --auto"),
            Option("wheel_speed", float, 0.0, "robust-ride: wheel speed, rad/s (0: 1 m/s)"),
            Option("roll0", float, 1.0, "robust-ride: initial roll, deg"),
            Option("heading_step", float, 0.5, "robust-ride: heading step at 2 s, rad"),
        ),
        compare_linear=False,
    )
)
