"""Chapter 6 scenario: the bang-bang controller under stick-slip yaw friction.

Registers the scenario ``fig-6.6.1`` (figure 6.6.1 a to j: a heading step with the
pulse-width-modulated bang-bang controller of :mod:`unicyclist.controllers.bangbang`
wrapped around the discrete lateral LQG controller, scheduled on the wheel speed, against
yaw friction with stiction) and builds one such closed loop for any plant kind
(:func:`build_simulation`, :func:`run_bang_bang`). The studies over many runs (sweeps,
friction maps, limit cycles) are in :mod:`unicyclist.studies.bangbang`.

On a nonlinear plant the wheel is balanced and held at the lateral design speed by the
complete longitudinal LQG compensator, packed into the same compiled step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from unicyclist.design.bangbang import BangBangSettings
from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    from unicyclist.controllers.bangbang import BangBangController
    from unicyclist.design.spec import DesignSpec
    from unicyclist.sim import plants
    from unicyclist.sim.loop import Simulation
    from unicyclist.sim.results import SimulationResult
    from unicyclist.sim.sensors import SensorConfig

__all__ = [
    "DEFAULT_KINEMATIC",
    "DEFAULT_STICTION_RATIO",
    "PANELS",
    "SCHEDULE_POINTS",
    "SCHEDULE_SPAN",
    "bang_bang_controller",
    "build_simulation",
    "run_bang_bang",
    "scenario_plant",
]

DEFAULT_KINEMATIC = 2.0
"""Kinematic yaw friction of the scenario when none is given, N m at the contact. The
thesis states no level. With the default stiction ratio the breakaway torque is 3 N m,
above the largest torque the linear heading loop exerts at the frame for a 1 rad step
(|K_psi| x 1 rad x n_t = 2.16 N m, figure 4.8.2.5c), so the linear loop stalls, while one
pulse (n_t Gamma_f = 36 N m) breaks free at once."""
DEFAULT_STICTION_RATIO = STICTION_RATIO
"""Stiction / kinematic friction when only the kinematic level is given (6.6 assumes
about 1.5)."""

SCHEDULE_SPAN = (0.25, 4.0)
"""The gain schedule of ``fig-6.6.1`` covers these multiples of the design wheel speed."""
SCHEDULE_POINTS = 16
"""Knots of that schedule (geometric grid)."""

PANELS: tuple[tuple[str, ...], ...] = (
    ("psi", "psi_c"),  # a
    ("phi_dot_hat",),  # b
    ("phi_hat",),  # c
    ("psi_dot_hat",),  # d
    ("phi_dot",),  # e
    ("phi",),  # f
    ("psi_dot",),  # g
    ("eta_dot",),  # h
    ("Gamma_t",),  # i
    ("friction_estimate", "F"),  # j (estimate, and the friction torque acting)
)
"""Figure 6.6.1 a to j, one panel each."""


def bang_bang_controller(
    params: Parameters,
    spec: DesignSpec,
    plant: plants.Plant,
    settings: BangBangSettings,
    *,
    gains: str = "scheduled",
) -> BangBangController:
    """The bang-bang controller for ``plant``: scheduled (chapter 5) or fixed gains, with
    the longitudinal LQG packed in on a plant that has a wheel."""
    from unicyclist.controllers import lti as ctl
    from unicyclist.controllers.bangbang import BangBangController
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.design.schedule import build_schedule

    T = settings.sample_period
    longitudinal = None
    if "theta" in plant.state_names:
        longitudinal = ctl.longitudinal_lqg(design_longitudinal(params, spec.longitudinal), T)
    if gains == "scheduled":
        W = spec.lateral.wheel_speed
        lo, hi = SCHEDULE_SPAN
        sch = build_schedule(
            params, spec, lo=lo * W, hi=hi * W, points=SCHEDULE_POINTS, T=T, check=False
        )
        return BangBangController.scheduled(params, spec, sch, settings, longitudinal=longitudinal)
    if gains == "fixed":
        return BangBangController.fixed(params, spec, settings, longitudinal=longitudinal)
    raise SimulationError(f"gains = {gains!r} must be 'scheduled' or 'fixed'")


def scenario_plant(kind: str, params: Parameters, W: float) -> plants.Plant:
    """The plant ``kind`` at wheel speed ``W``: the linear lateral plant for ``linear``."""
    from unicyclist.sim import plants

    if kind == "linear":
        return plants.linear_lateral(params, W)
    return plants.make_plant(kind, params, W)


def build_simulation(
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str = "full",
    friction: YawFriction | None = None,
    settings: BangBangSettings | None = None,
    duration: float = 10.0,
    heading_step: float = 1.0,
    gains: str = "scheduled",
    initial: dict[str, float] | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    seed: int | None = None,
) -> Simulation:
    """One bang-bang closed loop, ready to run: a heading step of ``heading_step`` rad at
    the start, at the lateral design wheel speed."""
    from unicyclist.sim.loop import LoopSettings, prepare

    s = settings or BangBangSettings(sample_period=spec.sample_period)
    W = spec.lateral.wheel_speed
    pl = scenario_plant(plant, params, W)
    if actuators is not None and "Gamma_t" in actuators.limits:
        s.check_limit(actuators.limits["Gamma_t"])
    c = bang_bang_controller(params, spec, pl, s, gains=gains)
    refs: dict[str, Any] = {"psi_c": lambda t: heading_step * (t >= 0.0)}
    if "theta" in pl.state_names:
        refs["Omega_c"] = W
    fr = friction or YawFriction.from_ratio(DEFAULT_KINEMATIC, DEFAULT_STICTION_RATIO)
    return prepare(
        pl,
        c,
        duration,
        initial=initial,
        references=refs,
        friction=fr,
        sensors=sensors,
        actuators=actuators,
        settings=LoopSettings(sample_period=s.sample_period),
        seed=seed,
        metadata={"bang_bang": s.to_dict(), "heading_step": heading_step},
    )


def run_bang_bang(params: Parameters, spec: DesignSpec, **kw: Any) -> SimulationResult:
    """Build (:func:`build_simulation`) and run one bang-bang closed loop."""
    from unicyclist.sim.loop import simulate

    return simulate(build_simulation(params, spec, **kw))


def _settings_from(ctx: ScenarioContext) -> BangBangSettings:
    mode = str(ctx.option("mode", "thesis"))
    lag = 0.0
    if mode == "settle" and ctx.actuators is not None:
        lag = float(ctx.actuators.time_constants.get("Gamma_t", 0.0))
    return BangBangSettings(
        amplitude=float(ctx.option("amplitude", 1.0)),
        hold_interval=float(ctx.option("hold_interval", 0.05)),
        sample_period=ctx.sample_period,
        mode=mode,  # type: ignore[arg-type]
        motor_lag=lag,
    )


def _build(ctx: ScenarioContext) -> Simulation:
    return build_simulation(
        ctx.params,
        ctx.spec,
        plant=ctx.plant,
        friction=ctx.friction,
        settings=_settings_from(ctx),
        duration=ctx.duration,
        heading_step=float(ctx.option("heading_step", 1.0)),
        gains=str(ctx.option("gains", "scheduled")),
        sensors=ctx.sensors,
        actuators=ctx.actuators,
        seed=ctx.seed,
    )


register(
    Scenario(
        "fig-6.6.1",
        "Figure 6.6.1: heading step, gain-scheduled bang-bang controller, stick-slip friction",
        "step of 1 rad in psi_c, 1 N m pulses over 0.05 s, friction estimated online",
        10.0,
        _build,
        PANELS,
        default_plant="full",
        group="thesis",
        options=(
            Option("hold_interval", float, 0.05, "fig-6.6.1: hold interval Delta t_c, s"),
            Option("amplitude", float, 1.0, "fig-6.6.1: pulse amplitude Gamma_f, motor N m"),
            Option("heading_step", float, 1.0, "fig-6.6.1: heading step, rad"),
            Option(
                "gains",
                str,
                "scheduled",
                "fig-6.6.1: lateral gains, scheduled or fixed",
                choices=("scheduled", "fixed"),
            ),
            Option(
                "mode",
                str,
                "thesis",
                "fig-6.6.1: pulses of fixed amplitude (thesis) or amplitude modulated (settle)",
                choices=("thesis", "settle"),
            ),
        ),
        compare_linear=False,
    )
)
