"""The thesis's time-response scenarios of chapters 3 and 4, and the friction cases.

Scenarios that reproduce a thesis figure are named after it (``fig-3.6.7``). On a
nonlinear plant the robot must balance in both planes, so:

- chapter 3 scenarios (wheel speed 0) run the longitudinal loop of the figure; the
  turntable is idle and the roll stays exactly zero by symmetry (a reaction wheel about
  the vertical cannot act on roll at wheel speed 0);
- chapter 4 scenarios ride at the lateral design wheel speed with the complete
  longitudinal LQG holding it, beside the lateral loop of the figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    from unicyclist.controllers import lti as ctl
    from unicyclist.design.lateral import LateralDesign
    from unicyclist.design.longitudinal import LongitudinalDesign
    from unicyclist.sim import plants
    from unicyclist.sim.loop import Simulation

__all__: list[str] = []

DEG = math.pi / 180.0

# ---------------------------------------------------------------------- builders


def _prepare(ctx: ScenarioContext, plant: plants.Plant, controller: Any, **kw: Any) -> Simulation:
    from unicyclist.sim.loop import prepare

    return prepare(
        plant,
        controller,
        ctx.duration,
        friction=ctx.friction if ctx.friction is not None else kw.pop("friction", None),
        sensors=ctx.sensors,
        actuators=ctx.actuators,
        settings=ctx.loop_settings(),
        seed=ctx.seed,
        **kw,
    )


LongBuilder = Callable[["LongitudinalDesign", float], "ctl.LinearController"]
LatBuilder = Callable[["LateralDesign", float], "ctl.LinearController"]


def _loop(name: str) -> Callable[[Any, float], ctl.LinearController]:
    """The compensator builder :mod:`unicyclist.controllers.lti` ``.name``, imported when
    a scenario is built (listing the scenarios imports no controller)."""

    def make(design: Any, T: float) -> ctl.LinearController:
        from unicyclist.controllers import lti

        return getattr(lti, name)(design, T)

    make.__name__ = name
    return make


def _longitudinal(
    make: LongBuilder, *, theta0: float = 0.0, omega_step: float = 0.0
) -> Callable[[ScenarioContext], Simulation]:
    """A chapter 3 loop at wheel speed 0: linear plant 3.2, or a nonlinear plant."""

    def build(ctx: ScenarioContext) -> Simulation:
        from unicyclist.sim import plants

        T = ctx.sample_period
        c = make(ctx.longitudinal(), T)
        if ctx.plant == "linear":
            plant = plants.linear_longitudinal(ctx.params)
        else:
            plant = plants.make_plant(ctx.plant, ctx.params, 0.0)
        refs = {"Omega_c": omega_step} if "Omega_c" in c.input_names else {}
        return _prepare(ctx, plant, c, initial={"theta": theta0}, references=refs)

    return build


def _lateral(
    make: LatBuilder, *, phi0: float = 0.0, psi_step: float = 0.0
) -> Callable[[ScenarioContext], Simulation]:
    """A chapter 4 loop at the design wheel speed: linear plant 4.2 with heading, or a
    nonlinear plant ridden at that speed by the longitudinal LQG."""

    def build(ctx: ScenarioContext) -> Simulation:
        from unicyclist.controllers import lti as ctl
        from unicyclist.sim import plants

        T = ctx.sample_period
        W = ctx.spec.lateral.wheel_speed
        c = make(ctx.lateral(), T)
        refs = {"psi_c": psi_step} if "psi_c" in c.input_names else {}
        if ctx.plant == "linear":
            plant = plants.linear_lateral(ctx.params, W)
        else:
            plant = plants.make_plant(ctx.plant, ctx.params, W)
            c = ctl.combine(ctl.longitudinal_lqg(ctx.longitudinal(), T), c)
            refs["Omega_c"] = W
        return _prepare(ctx, plant, c, initial={"phi": phi0}, references=refs)

    return build


def _ride(ctx: ScenarioContext) -> Simulation:
    """Both controllers on a nonlinear plant: a heading change, then a speed change."""
    from unicyclist.controllers import lti as ctl
    from unicyclist.sim import plants

    T = ctx.sample_period
    W = ctx.spec.lateral.wheel_speed
    turn = float(ctx.option("turn", 1.5))
    speed = float(ctx.option("speed", 1.5 * W))
    t_turn, t_speed = 2.0, 0.5 * ctx.duration
    c = ctl.combine(ctl.longitudinal_lqg(ctx.longitudinal(), T), ctl.lateral_lqg(ctx.lateral(), T))
    plant = plants.make_plant(ctx.plant, ctx.params, W)

    def psi_c(t: Any) -> Any:
        return turn * (t >= t_turn)

    def omega_c(t: Any) -> Any:
        return W + (speed - W) * (t >= t_speed)

    return _prepare(ctx, plant, c, references={"psi_c": psi_c, "Omega_c": omega_c})


def _heading_friction(ctx: ScenarioContext) -> Simulation:
    """Figure 4.8.2.5's loop with Coulomb yaw friction (the thesis's reason for ch. 6)."""

    sim = _lateral(_loop("lateral_lqg"), psi_step=float(ctx.option("heading_step", 1.0)))(ctx)
    if ctx.friction is None:
        k = float(ctx.option("kinematic", 0.5))
        sim = sim.with_(friction=YawFriction.from_ratio(k, STICTION_RATIO))
    return sim


def _yaw_body(ctx: ScenarioContext) -> plants.Plant:
    """The robot's yaw degree of freedom alone: I psi_ddot = tau + Gamma + F - f psi_dot,
    with tau ramping at the rate given on input ``ramp``."""
    from unicyclist.sim import plants

    p = ctx.params
    inertia = p.I3_W + p.I3_F + p.I3_T
    A = [[-p.f_psi / inertia, 0.0, 1.0 / inertia], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    B = [[1.0 / inertia, 1.0 / inertia, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    return plants.linear_plant(
        A,
        B,
        ("psi_dot", "psi", "tau"),
        ("Gamma", "F", "ramp"),
        kind="yaw body",
        description=f"yaw of the whole robot, inertia {inertia:g} kg m^2 (6.2)",
    )


def _friction_levels(ctx: ScenarioContext) -> YawFriction:
    if ctx.friction is not None:
        return ctx.friction
    return YawFriction.from_ratio(float(ctx.option("kinematic", 0.5)), STICTION_RATIO)


def _friction_case(kind: str) -> Callable[[ScenarioContext], Simulation]:
    def build(ctx: ScenarioContext) -> Simulation:
        from unicyclist.controllers import lti as ctl
        from unicyclist.sim.loop import prepare

        fr = _friction_levels(ctx)
        plant = _yaw_body(ctx)
        c = ctl.zero_controller(["Gamma"], ctx.sample_period)
        if kind == "breakaway":
            # torque steps: below breakaway (stays stuck), then above (slips)
            lo, hi = 0.9 * fr.stiction, 1.2 * fr.stiction
            d = ctx.duration

            def torque(t: Any) -> Any:
                return lo * (t < d / 2) + hi * (t >= d / 2)

            ff: dict[str, Any] = {"Gamma": torque}
            init: dict[str, float] = {}
        elif kind == "stop":
            ff, init = {}, {"psi_dot": float(ctx.option("yaw_rate", 1.0))}
        else:  # torque ramp tau = k t past breakaway, then released: stick, slip, stop
            d = ctx.duration
            rate = fr.stiction / (0.3 * d)  # breaks free at 0.3 d
            # Released at the sample nearest 0.4 d. Sample instants k T carry rounding
            # error (240 * 0.01 may fall just below 2.4), so switch half a sample early:
            # the ramp stops and the release starts at the same instant, and the released
            # torque cancels the ramped one exactly.
            n_ramp = max(1, round(0.4 * d / ctx.sample_period))
            t_release = (n_ramp - 0.5) * ctx.sample_period
            peak = rate * n_ramp * ctx.sample_period

            def ramp(t: Any) -> Any:
                return rate * (t < t_release)

            def release(t: Any) -> Any:
                return -peak * (t >= t_release)

            ff = {"ramp": ramp, "Gamma": release}
            init = {}
        return prepare(
            plant,
            c,
            ctx.duration,
            initial=init,
            feedforward=ff,
            friction=fr,
            settings=ctx.loop_settings(),
            seed=ctx.seed,
        )

    return build


# ---------------------------------------------------------------------- the registry

_THETA0 = 10.0 * DEG
_PHI0 = 10.0 * DEG
_LONG_STATES = ("theta", "theta_dot")
_LAT_STATES = (("phi", "phi_dot"), ("psi_dot",))

register(
    Scenario(
        "fig-3.5.2.2",
        "Figure 3.5.2.2: two-state LQ regulator, initial pitch error 10 deg",
        "pitch LQR on the true states, theta(0) = 10 deg",
        2.0,
        _longitudinal(_loop("longitudinal_lqr"), theta0=_THETA0),
        (_LONG_STATES, ("Gamma_w",)),
    )
)
register(
    Scenario(
        "fig-3.6.7",
        "Figure 3.6.7: wheel-speed step, LQR inner loop and lag-compensated outer loop",
        "step of 1 rad/s in Omega_c, LQR inner loop (no filter) and lag outer loop",
        10.0,
        _longitudinal(_loop("longitudinal_lqr_outer"), omega_step=1.0),
        (("Omega",), ("Gamma_w",), _LONG_STATES),
    )
)
register(
    Scenario(
        "fig-3.6.8",
        "Figure 3.6.8: initial pitch error 10 deg, LQR inner loop and lag outer loop",
        "theta(0) = 10 deg, LQR inner loop (no filter) and lag outer loop",
        6.0,
        _longitudinal(_loop("longitudinal_lqr_outer"), theta0=_THETA0),
        (("Omega",), ("Gamma_w",), _LONG_STATES),
    )
)
register(
    Scenario(
        "fig-3.7.2",
        "Figure 3.7.2: LQG inner loop (Kalman filter), initial pitch error 10 deg",
        "theta(0) = 10 deg, LQG inner loop alone: states and estimates",
        2.0,
        _longitudinal(_loop("longitudinal_lqg_inner"), theta0=_THETA0),
        (("theta", "theta_hat"), ("theta_dot", "theta_dot_hat"), ("Gamma_w",)),
    )
)
register(
    Scenario(
        "fig-3.8.4",
        "Figure 3.8.4: wheel-speed step, complete longitudinal LQG controller",
        "step of 1 rad/s in Omega_c, LQG inner loop and lag outer loop",
        10.0,
        _longitudinal(_loop("longitudinal_lqg"), omega_step=1.0),
        (("Omega",), ("Gamma_w",), _LONG_STATES),
    )
)
register(
    Scenario(
        "fig-3.9.2",
        "Figure 3.9.2: initial pitch error 10 deg, complete longitudinal LQG controller",
        "theta(0) = 10 deg, LQG inner loop and lag outer loop, with estimates",
        6.0,
        _longitudinal(_loop("longitudinal_lqg"), theta0=_THETA0),
        (("Omega",), ("Gamma_w",), ("theta", "theta_hat"), ("theta_dot", "theta_dot_hat")),
    )
)
register(
    Scenario(
        "fig-4.7.2.1.1",
        "Figure 4.7.2.1.1: lateral LQ regulator, initial roll error 10 deg",
        "roll/yaw LQR on the true states at the design wheel speed, phi(0) = 10 deg",
        4.0,
        _lateral(_loop("lateral_lqr"), phi0=_PHI0),
        (*_LAT_STATES, ("Gamma_t",)),
    )
)
register(
    Scenario(
        "fig-4.8.1.3",
        "Figure 4.8.1.3: lateral LQG inner loop, initial roll error 10 deg",
        "phi(0) = 10 deg, lateral LQG inner loop: estimates, true states, torque",
        4.0,
        _lateral(_loop("lateral_lqg_inner"), phi0=_PHI0),
        (
            ("phi_hat", "phi_dot_hat"),
            ("psi_dot_hat",),
            *_LAT_STATES,
            ("Gamma_t",),
        ),
    )
)
register(
    Scenario(
        "fig-4.8.2.5",
        "Figure 4.8.2.5: heading step, lateral LQG inner loop and heading loop",
        "step of 1 rad in psi_c with the complete lateral LQG controller",
        15.0,
        _lateral(_loop("lateral_lqg"), psi_step=1.0),
        (
            ("phi_hat", "phi_dot_hat", "psi_dot_hat"),
            ("phi", "phi_dot", "psi_dot"),
            ("psi", "eta_dot"),
            ("Gamma_t",),
        ),
    )
)
register(
    Scenario(
        "ride-turn",
        "Riding on the full nonlinear model: heading change, then speed change",
        "both LQG controllers on a nonlinear plant: turn at 2 s, speed change at half time",
        30.0,
        _ride,
        (("Omega",), ("theta", "phi"), ("psi",), ("Gamma_w", "Gamma_t")),
        plants=("full", "thesis"),
        default_plant="full",
        group="beyond",
        ground_path=True,
        options=(
            Option("turn", float, 1.5, "ride-turn: heading change, rad"),
            Option("speed", float, 3.0, "ride-turn: wheel speed after the change, rad/s"),
        ),
        compare_linear=False,
    )
)
register(
    Scenario(
        "heading-stick-slip",
        "Heading step with Coulomb yaw friction (figure 4.8.2.5's loop, 6.2 friction)",
        "step of 1 rad in psi_c with stick-slip yaw friction: the linear loop limit-cycles",
        20.0,
        _heading_friction,
        (("psi",), ("psi_dot",), ("phi",), ("Gamma_t", "F")),
        group="beyond",
        compare_linear=False,
    )
)
for _kind, _title, _sum, _dur, _panels in (
    (
        "breakaway",
        "Friction test: torque below, then above breakaway",
        "yaw body under 0.9 x stiction, then 1.2 x stiction",
        4.0,
        (("psi_dot",), ("Gamma", "F")),
    ),
    (
        "stop",
        "Friction test: coasting to a stop under kinematic friction",
        "yaw body from 1 rad/s with no torque: stops and sticks",
        4.0,
        (("psi_dot",), ("F",)),
    ),
    (
        "ramp",
        "Friction test: stick-slip under a ramped torque, released after breakaway",
        "yaw body under a torque ramp, released after breakaway: stick, slip, stop",
        6.0,
        (("psi_dot",), ("tau", "Gamma", "F")),
    ),
):
    register(
        Scenario(
            f"friction-{_kind}",
            _title,
            _sum,
            _dur,
            _friction_case(_kind),
            _panels,
            plants=("linear",),
            group="friction",
            compare_linear=False,
        )
    )
