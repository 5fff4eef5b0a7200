"""The scenario ``mission``: the whole ride in one controller, rest to riding and back.

The robot stands upright at rest (initial roll and pitch ``--roll0``, ``--pitch0``), held
by its station policy for ``--hold`` seconds; the mission then commands ``--wheel-speed``
for three legs of ``--leg`` seconds, the heading changing by ``--heading-step`` after the
first leg and back after the second, commands rest and, once the robot has slowed down
and the station policy holds it again, waits another hold. The controller is the mission
supervisor (:class:`unicyclist.controllers.mission.MissionSupervisor`) of the robot's
robust riding design (``--design-file``, or designed on the spot) and station policy
(``--policy FILE``, or the one that ships for the robot), on the full plant with the
chapter 2 sensor noise, the 2.2.1 motor lags and the motors' peak torques.

A mission succeeds (:func:`judge_mission`) when the robot does not fall, the heading is
within ``heading_tolerance`` of the command at the end of each leg after a change (the
commands count from the heading the ride starts with), the supervisor is back in a hold
for the last hold's whole length, and the contact point stays within ``hold_radius`` of
where each hold began, during every hold.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.scenarios.registry import (
    COMMON_SETTINGS,
    Option,
    Scenario,
    ScenarioContext,
    register,
)

if TYPE_CHECKING:
    from unicyclist.controllers.mission import MissionSupervisor
    from unicyclist.design.auto import AutoDesign
    from unicyclist.sim.loop import Simulation
    from unicyclist.sim.results import SimulationResult

__all__ = [
    "PANELS",
    "MissionOutcome",
    "MissionPlan",
    "judge_mission",
    "mission_references",
    "mission_supervisor",
]

PANELS: tuple[tuple[str, ...], ...] = (
    ("Omega",),
    ("psi",),
    ("phi",),
    ("theta",),
    ("Gamma_t_cmd",),
    ("Gamma_w_cmd",),
)
"""The generic panels (the scenario draws its own figure, :func:`mission_figure`)."""

SETTLE = 3.0
"""Seconds allowed beyond the supervisor's slowest stop for the handover to the hold."""


@dataclass(frozen=True)
class MissionPlan:
    """What a mission commands: hold, three legs with two heading changes, stop, hold.

    Parameters
    ----------
    wheel_speed
        Commanded wheel speed W of the legs, rad/s (nonzero; negative rides backwards).
    heading_step
        The first change of the heading command, rad; the second returns by as much.
    hold
        Length of each hold, s.
    leg
        Length of each leg, s.
    heading_tolerance
        Largest heading error at the end of a leg after a change, rad.
    hold_radius
        Largest distance of the contact point from where a hold began, m.
    rolling
        A stop and hold instead: the robot rolls at ``wheel_speed`` from the start and the
        plan is one leg at it, the stop and one hold (no first hold, no heading change).
    """

    wheel_speed: float
    heading_step: float = 0.5
    hold: float = 10.0
    leg: float = 5.0
    heading_tolerance: float = 0.05
    hold_radius: float = 0.2
    rolling: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.rolling, bool):
            raise SimulationError(f"mission rolling = {self.rolling!r}: expected true or false")
        for k in ("wheel_speed", "heading_step", "hold", "leg", "heading_tolerance", "hold_radius"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise SimulationError(f"mission {k} = {v!r}: expected a finite number")
        if self.wheel_speed == 0.0:
            raise SimulationError("mission wheel_speed = 0 rad/s: a mission must ride")
        for k in ("hold", "leg", "heading_tolerance", "hold_radius"):
            if getattr(self, k) <= 0.0:
                raise SimulationError(f"mission {k} = {getattr(self, k)!r}: expected above 0")

    @property
    def ride_start(self) -> float:
        """When the first leg is commanded, s."""
        return 0.0 if self.rolling else self.hold

    @property
    def ride_end(self) -> float:
        """When rest is commanded, s."""
        return self.ride_start + (1.0 if self.rolling else 3.0) * self.leg

    def changes(self) -> list[tuple[float, float]]:
        """(time, heading command from then on) of each change, s and rad."""
        if self.rolling:
            return []
        return [
            (self.hold + self.leg, self.heading_step),
            (self.hold + 2.0 * self.leg, 0.0),
        ]

    def stop_time(self, supervisor: MissionSupervisor) -> float:
        """Seconds the supervisor may take from the rest command to its hold."""
        assert supervisor.decel is not None and supervisor.hand_speed is not None
        slow = max(abs(self.wheel_speed) - supervisor.hand_speed, 0.0) / supervisor.decel
        return slow + SETTLE

    def duration(self, supervisor: MissionSupervisor) -> float:
        """The whole mission, s: hold, legs, stop, hold."""
        return self.ride_end + self.stop_time(supervisor) + self.hold

    def to_dict(self) -> dict[str, Any]:
        return {k: v if isinstance(v, bool) else float(v) for k, v in asdict(self).items()}


def mission_references(plan: MissionPlan) -> dict[str, Any]:
    """The reference signals of ``plan`` (functions of time arrays): ``Omega_c`` the leg
    speed while riding and 0 otherwise, ``psi_c`` the heading command of each leg."""
    import numpy as np

    a, b = plan.ride_start, plan.ride_end
    changes = plan.changes()

    def omega(t: Any) -> Any:
        t = np.asarray(t, dtype=float)
        return np.where((t >= a) & (t < b), plan.wheel_speed, 0.0)

    def psi(t: Any) -> Any:
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        for tc, h in changes:
            out = np.where(t >= tc, h, out)
        return out

    return {"Omega_c": omega, "psi_c": psi}


@dataclass(frozen=True)
class MissionOutcome:
    """The verdict of a mission and what it measured."""

    success: bool
    fell: bool
    reason: str
    """Empty on success, else one line saying what failed first."""
    heading_errors: tuple[float, ...]
    """|heading error| at the end of each leg after a change, rad."""
    hold_drifts: tuple[float, ...]
    """Largest distance from the hold point of each hold, m."""
    rest_time: float
    """When the supervisor held again after the ride, s (NaN: never)."""
    t_end: float

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "success": self.success,
            "fell": self.fell,
            "reason": self.reason,
            "heading_errors": [num(v) for v in self.heading_errors],
            "hold_drifts": [num(v) for v in self.hold_drifts],
            "max_heading_error": num(max(self.heading_errors, default=math.nan)),
            "max_hold_drift": num(max(self.hold_drifts, default=math.nan)),
            "rest_time": num(self.rest_time),
            "t_end": self.t_end,
        }


def _segments(mode: Any) -> list[tuple[int, int]]:
    """(first, last + 1) sample of each run of hold mode (code 0)."""
    import numpy as np

    held = np.asarray(mode) == 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def judge_mission(result: SimulationResult, plan: MissionPlan) -> MissionOutcome:
    """Judge one mission run (see the module docstring).

    Parameters
    ----------
    result
        A run of the mission supervisor on the full plant (its controller states among
        the result's estimates).
    plan
        The mission it rode.
    """
    import numpy as np

    t = result.time
    fell = bool(result.summary.get("status", 0) != 0) or bool(getattr(result, "fell", False))
    mode = result.estimate("mode")
    origin = result.estimate("heading_origin")
    psi = result.state("psi")
    x, y = result.state("x"), result.state("y")
    T = float(t[1] - t[0]) if t.size > 1 else 0.0
    errors = []
    changes = plan.changes()
    # each leg ends at the next change, the last at the rest command
    ends = [tc for tc, _ in changes[1:]] + ([plan.ride_end] if changes else [])
    for (_, h), t_check in zip(changes, ends, strict=True):
        k = int(np.searchsorted(t, t_check - T - 1e-9))
        if k >= t.size:
            errors.append(math.nan)  # the run ended (fell) before this leg did
            continue
        e = psi[k] - origin[k] - h
        errors.append(abs(e - 2.0 * math.pi * math.floor((e + math.pi) / (2.0 * math.pi))))
    drifts = []
    rest = math.nan
    for a, b in _segments(mode):
        drifts.append(float(np.hypot(x[a:b] - x[a], y[a:b] - y[a]).max()))
        if t[a] >= plan.ride_end and not math.isfinite(rest):
            rest = float(t[a])
    reason = ""
    if fell:
        reason = f"fell at {float(t[-1]):.2f} s"
    elif any(not (e <= plan.heading_tolerance) for e in errors):
        worst = max(errors, key=lambda e: -1.0 if math.isnan(e) else e)
        reason = (
            f"the heading missed its command by {worst:.3f} rad at the end of a leg "
            f"(more than {plan.heading_tolerance:g} rad)"
        )
    elif not math.isfinite(rest) or float(t[-1]) - rest < plan.hold - 2.0 * T:
        reason = "the robot did not come to rest and hold in time after the ride"
    elif any(d > plan.hold_radius for d in drifts):
        reason = (
            f"the contact point drifted {max(drifts):.3f} m from its hold point "
            f"(more than {plan.hold_radius:g} m)"
        )
    return MissionOutcome(
        success=not reason,
        fell=fell,
        reason=reason,
        heading_errors=tuple(errors),
        hold_drifts=tuple(drifts),
        rest_time=rest,
        t_end=float(t[-1]),
    )


def mission_supervisor(
    params: Parameters, *, design: Any = None, policy: Any = None, sample_period: float = 0.01
) -> MissionSupervisor:
    """The mission supervisor of robot ``params``: its robust riding design (``design``,
    default :func:`unicyclist.sim.riders.robust_design`) and its station policy
    (``policy``, default the one that ships for it, :func:`unicyclist.controllers.policy.
    policy_for`), at the design's sample period."""
    from unicyclist.controllers.mission import MissionSupervisor
    from unicyclist.controllers.policy import policy_for
    from unicyclist.controllers.robust import RobustController
    from unicyclist.sim.riders import robust_design

    d = design if design is not None else robust_design(params, sample_period)
    pol = policy if policy is not None else policy_for(params)
    pol.check_robot(params, "the mission's station policy")
    return MissionSupervisor(RobustController(d), pol)


def default_speed(supervisor: MissionSupervisor) -> float:
    """1 m/s forward, held within the riding design's speeds and at least the start speed."""
    import numpy as np

    knots = supervisor.riding.design.knots
    W = 1.0 / supervisor.params.r_w
    assert supervisor.start_speed is not None
    return float(min(max(W, supervisor.start_speed), float(np.max(knots))))


def _plan(ctx: ScenarioContext, sup: MissionSupervisor) -> MissionPlan:
    W = float(ctx.option("wheel_speed", 0.0) or 0.0) or default_speed(sup)
    return MissionPlan(
        wheel_speed=W,
        heading_step=float(ctx.option("heading_step", 0.5)),
        hold=float(ctx.option("hold", 10.0)),
        leg=float(ctx.option("leg", 5.0)),
    )


def _supervisor(ctx: ScenarioContext) -> MissionSupervisor:
    from unicyclist.controllers.policy import policy_for
    from unicyclist.design.auto import load_design
    from unicyclist.design.spec import policy_beside

    path = str(ctx.option("design_file", "") or "")
    design: AutoDesign | None = ctx.spec.robust
    params = ctx.params
    if path:  # the design file's robot
        design = load_design(path)
        params = design.params
    pfile = str(ctx.option("policy", "") or "") or ctx.spec.station_policy_file
    if not pfile and path and policy_beside(path).is_file():
        pfile = str(policy_beside(path))  # design --auto --station-policy wrote it there
    policy = policy_for(params, pfile) if pfile else None
    return mission_supervisor(params, design=design, policy=policy, sample_period=ctx.sample_period)


def _build(ctx: ScenarioContext) -> Simulation:
    from unicyclist.sim import plants
    from unicyclist.sim.loop import LoopSettings, prepare
    from unicyclist.sim.rides import ride_actuators
    from unicyclist.sim.scenarios.registry import with_delay
    from unicyclist.sim.sensors import sensor_preset

    if ctx.plant != "full":
        raise SimulationError(f"mission runs on the full plant, not {ctx.plant!r}")
    sup = _supervisor(ctx)
    p = sup.params
    plan = _plan(ctx, sup)
    pl = plants.make_plant("full", p, 0.0)
    settings = with_delay(LoopSettings(sample_period=sup.sample_period), ctx.computation_delay)
    duration = ctx.duration if ctx.duration > 0 else plan.duration(sup)
    return prepare(
        pl,
        sup,
        duration,
        initial={
            "phi": math.radians(float(ctx.option("roll0", 1.0))),
            "theta": math.radians(float(ctx.option("pitch0", 1.0))),
        },
        references=mission_references(plan),
        friction=ctx.friction,
        sensors=ctx.sensors or sensor_preset("thesis", p),
        actuators=ctx.actuators or ride_actuators(sup.riding.design.motors),
        settings=settings,
        seed=0 if ctx.seed is None else ctx.seed,
        metadata={"mission": plan.to_dict(), "supervisor": sup.to_dict()},
    )


def mission_figure(scenario: Any, runs: dict[str, SimulationResult]) -> Any:
    """Four panels of one mission: wheel speed with the commands, heading against its
    command, roll and pitch, and the contact point's path with each hold's circle; the
    holds shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    r = next(iter(runs.values()))
    plan = MissionPlan(**r.metadata["mission"])
    o = judge_mission(r, plan)
    t = r.time
    refs = mission_references(plan)
    mode = r.estimate("mode")
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
        for lo, hi in _segments(mode):
            a.axvspan(t[lo], t[min(hi, t.size - 1)], color="0.9", lw=0)
    a = ax[0, 0]
    a.plot(t, refs["Omega_c"](t), "k--", lw=0.8, label="mission command Omega_c")
    a.plot(t, r.estimate("speed_reference"), lw=1.0, label="supervisor's speed reference")
    a.plot(t, r.state("Omega"), lw=0.8, label="wheel Omega")
    a.set(xlabel="time (s)", ylabel="wheel speed (rad/s)", title="Speed (holds shaded)")
    a.legend(fontsize=8)
    a = ax[0, 1]
    riding = mode != 0
    head = np.where(riding, r.state("psi") - r.estimate("heading_origin"), np.nan)
    a.plot(t, np.where(riding, refs["psi_c"](t), np.nan), "k--", lw=0.8, label="command psi_c")
    a.plot(t, head, lw=1.0, label="heading from where it got under way")
    a.set(xlabel="time (s)", ylabel="heading (rad)", title="Heading while riding")
    a.legend(fontsize=8)
    a = ax[1, 0]
    a.plot(t, np.degrees(r.state("phi")), lw=0.8, label="roll phi")
    a.plot(t, np.degrees(r.state("theta")), lw=0.8, label="pitch theta")
    a.set(xlabel="time (s)", ylabel="angle (deg)", title="Roll and pitch")
    a.legend(fontsize=8)
    a = ax[1, 1]
    x, y = r.state("x"), r.state("y")
    a.plot(x, y, lw=0.8, color="C0")
    for lo, _ in _segments(mode):
        circle = plt.Circle((x[lo], y[lo]), plan.hold_radius, fill=False, ls="--", color="C2")
        a.add_patch(circle)
        a.plot(x[lo], y[lo], "o", color="C2", ms=4)
    a.plot([], [], "--", color="C2", label=f"hold points, {plan.hold_radius:g} m")
    a.set(xlabel="x (m)", ylabel="y (m)", title="Contact point on the ground")
    a.set_aspect("equal", adjustable="datalim")
    a.legend(fontsize=8)
    verdict = "succeeded" if o.success else o.reason
    fig.suptitle(f"{scenario.title}: {verdict}")
    return fig


def _verdict(result: SimulationResult) -> tuple[dict[str, Any], str | None]:
    plan = MissionPlan(**result.metadata["mission"])
    o = judge_mission(result, plan)
    d = o.to_dict()
    fields = {
        "success": o.success,
        "max_heading_error_rad": d["max_heading_error"],
        "max_hold_drift_m": d["max_hold_drift"],
        "rest_time_s": d["rest_time"],
    }
    return fields, (None if o.success or o.fell else f"FAILED: {o.reason}")


register(
    Scenario(
        "mission",
        "Mission: hold, ride, stop, hold",
        "the mission supervisor holds, rides three legs with two heading changes, stops "
        "and holds (full nonlinear plant)",
        0.0,
        _build,
        PANELS,
        plants=("full",),
        default_plant="full",
        group="beyond",
        options=(
            Option("design_file", str, "", "mission: design file of design --auto"),
            Option("policy", str, "", "mission: station policy file (default: the shipped one)"),
            Option("wheel_speed", float, 0.0, "mission: wheel speed of the legs, rad/s (0: 1 m/s)"),
            Option("heading_step", float, 0.5, "mission: heading change after the first leg, rad"),
            Option("hold", float, 10.0, "mission: length of each hold, s"),
            Option("leg", float, 5.0, "mission: length of each leg, s"),
            Option("roll0", float, 1.0, "mission: initial roll, deg"),
            Option("pitch0", float, 1.0, "mission: initial pitch, deg"),
        ),
        compare_linear=False,
        verdict=_verdict,
        figure=mission_figure,
        default_sensors="thesis",
        takes=tuple(k for k in COMMON_SETTINGS if k != "controller"),
    )
)
