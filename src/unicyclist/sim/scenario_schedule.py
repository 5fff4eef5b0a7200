"""The scenario ``schedule-ramp``: the wheel speed ramps up through the gain schedule's
range while the heading command steps back and forth, on a nonlinear plant (chapter 5,
beyond figure 5.3.3).

The lateral controller is the discrete LQG of :class:`unicyclist.sim.scheduled.ScheduledLQG`,
with gains scheduled on the measured wheel speed (``--gains scheduled``, the default) or
frozen at the lateral design speed (``--gains fixed``); the complete longitudinal LQG
compensator is packed into the same step, balancing the robot in pitch and driving it along
the commanded wheel-speed ramp. :func:`compare_ramp` runs both, :func:`outcome` says whether
each held or how it fell, and :func:`plot_ramp` draws them side by side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.schedule import build_schedule
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim import controllers as ctl
from unicyclist.sim import plants
from unicyclist.sim.loop import LoopSettings, Simulation, prepare, simulate
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.scenarios import Option, Scenario, ScenarioContext, register
from unicyclist.sim.scheduled import ScheduledLQG

__all__ = [
    "ONSET_ROLL",
    "PANELS",
    "SCHEDULE_POINTS",
    "SCHEDULE_SPAN",
    "SETTLE_FRACTION",
    "RampOutcome",
    "RampSettings",
    "build_ramp",
    "compare_ramp",
    "describe_outcome",
    "outcome",
    "plot_ramp",
    "ramp_controller",
]

SCHEDULE_SPAN = (0.25, 12.0)
"""The schedule of ``schedule-ramp`` covers these multiples of the lateral design wheel
speed (0.5 to 24 rad/s for the thesis's 2 rad/s)."""
SCHEDULE_POINTS = 24
"""Knots of that schedule (geometric grid)."""
ONSET_ROLL = 0.2
"""|phi|, rad, taken as the onset of a roll divergence in :class:`RampOutcome`."""
SETTLE_FRACTION = 0.4
"""The part of each heading hold over which :class:`RampOutcome` measures the heading
error (its end, once the turn should be over)."""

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
        top = self.top_ratio * W
        T_r = self.ramp_time

        def omega_c(t: Any) -> Any:
            return W + (top - W) * np.clip(np.asarray(t, float) / T_r, 0.0, 1.0)

        return omega_c

    def heading(self) -> Any:
        """psi_c(t)."""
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
            Option("gains", str, "scheduled", "schedule-ramp: lateral gains, scheduled or fixed"),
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


# ----------------------------------------------------------------------- comparison


@dataclass(frozen=True)
class RampOutcome:
    """What one ramp run did."""

    gains: str
    """``scheduled`` or ``fixed``."""
    held: bool
    """True when the run completed without a fall event."""
    fall_kind: str | None
    """``fall_roll``, ``fall_pitch`` or ``non_finite`` (the stopping event), or None."""
    fall_time: float
    """Time of that event, s (NaN if it held)."""
    speed_at_fall: float
    """Measured wheel speed at the fall, rad/s (NaN if it held)."""
    max_roll: float
    """Largest |phi| over the run, rad."""
    onset_time: float
    """First time |phi| exceeded :data:`ONSET_ROLL`, s (NaN if never)."""
    onset_speed: float
    """Measured wheel speed then, rad/s (NaN if never)."""
    onset_command: float
    """Commanded wheel speed then, rad/s (NaN if never)."""
    final_speed: float
    """Measured wheel speed in the last row, rad/s."""
    heading_error: float
    """Mean |psi_c - psi| over the last :data:`SETTLE_FRACTION` of every heading hold
    that ended before the run stopped, rad (NaN if none did): how well it still steers."""


def outcome(result: SimulationResult, ramp: RampSettings, W: float) -> RampOutcome:
    """Summarise a ``schedule-ramp`` run (``W``: the lateral design wheel speed)."""
    phi = np.abs(result.state("phi"))
    Om = result.state("Omega")
    stop = result.stop_event
    on = np.flatnonzero(phi > ONSET_ROLL)
    i = int(on[0]) if on.size else -1
    nan = math.nan
    t = result.time
    P = ramp.heading_period
    t_end = float(t[-1]) if stop is None else float(stop.time)
    settled = ((t % P) >= (1.0 - SETTLE_FRACTION) * P) & (np.floor(t / P) + 1.0 <= t_end / P)
    err = np.abs(ramp.heading()(t) - result.state("psi"))[settled]
    return RampOutcome(
        gains=str(result.metadata.get("gains", "")),
        held=stop is None,
        fall_kind=None if stop is None else stop.kind,
        fall_time=nan if stop is None else float(stop.time),
        speed_at_fall=nan if stop is None else float(Om[-1]),
        max_roll=float(np.max(phi)),
        onset_time=float(result.time[i]) if i >= 0 else nan,
        onset_speed=float(Om[i]) if i >= 0 else nan,
        onset_command=float(ramp.wheel_speed(W)(result.time[i])) if i >= 0 else nan,
        final_speed=float(Om[-1]),
        heading_error=float(np.mean(err)) if err.size else nan,
    )


def compare_ramp(
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str = "full",
    ramp: RampSettings | None = None,
    duration: float = 40.0,
) -> dict[str, tuple[SimulationResult, RampOutcome]]:
    """The ramp with scheduled and with fixed gains (keys ``"scheduled"``, ``"fixed"``)."""
    rs = ramp or RampSettings()
    W = spec.lateral.wheel_speed
    out = {}
    for g in ("scheduled", "fixed"):
        r = simulate(build_ramp(params, spec, plant=plant, gains=g, ramp=rs, duration=duration))
        out[g] = (r, outcome(r, rs, W))
    return out


def describe_outcome(o: RampOutcome) -> str:
    """One line: held, or how and where it fell."""
    he = f"settled heading error {o.heading_error:.3f} rad"
    if o.held:
        return f"held (largest roll {o.max_roll:.3f} rad, {he})"
    s = f"fell ({o.fall_kind} at t = {o.fall_time:.2f} s, {he} before"
    if math.isfinite(o.onset_time):
        s += (
            f"; |phi| > {ONSET_ROLL:g} rad from t = {o.onset_time:.2f} s, "
            f"Omega = {o.onset_speed:.1f} rad/s"
        )
    return s + ")"


def plot_ramp(
    runs: dict[str, tuple[SimulationResult, RampOutcome]], *, plant: str, title: str = ""
) -> Figure:
    """Wheel speed, heading, roll and pitch of both runs; each legend says held or fell."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    styles = {"scheduled": "b-", "fixed": "r--"}
    for g, (r, o) in runs.items():
        W0 = r.metadata.get("controller", {}).get("design_wheel_speed")
        lab = "scheduled" if g == "scheduled" else f"fixed ({W0:g} rad/s design)"
        lab += ": " + describe_outcome(o)
        st = styles.get(g, "k-")
        axes[0].plot(r.time, r.state("Omega"), st, lw=1.2, label=lab)
        axes[1].plot(r.time, r.state("psi"), st, lw=1.2, label=lab)
        axes[2].plot(r.time, r.state("phi"), st, lw=1.2, label=lab)
        axes[3].plot(r.time, r.state("theta"), st, lw=1.2, label=lab)
        for e in r.events:
            if e.stops_run:
                for a in axes:
                    a.axvline(e.time, color="r", lw=0.8, ls=":")
                axes[2].annotate(e.kind.replace("_", " "), (e.time, 0.0), fontsize=8,
                                 color="r", xytext=(-40, 20), textcoords="offset points")  # fmt: skip
    r0 = runs["scheduled"][0] if "scheduled" in runs else next(iter(runs.values()))[0]
    ramp = RampSettings(**r0.metadata["ramp"])
    W = float(r0.metadata["plant"]["wheel_speed"])
    axes[0].plot(r0.time, ramp.wheel_speed(W)(r0.time), "k:", lw=1.0, label="command")
    axes[1].plot(r0.time, ramp.heading()(r0.time), "k:", lw=1.0, label="command")
    axes[0].set_ylabel(r"wheel speed $\Omega$ (rad/s)")
    axes[1].set_ylabel(r"heading $\psi$ (rad)")
    axes[2].set_ylabel(r"roll $\phi$ (rad)")
    axes[3].set_ylabel(r"pitch $\theta$ (rad)")
    axes[3].set_xlabel("time t (s)")
    top = ramp.top_ratio * W
    axes[0].set_ylim(0.0, 1.6 * top)
    axes[1].set_ylim(-2.0 * abs(ramp.heading_step) - 0.1, 2.0 * abs(ramp.heading_step) + 0.1)
    axes[2].set_ylim(-0.8, 0.8)
    axes[3].set_ylim(-0.8, 0.8)
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle(title or f"Wheel-speed ramp {W:g} to {top:g} rad/s with heading steps, "
                 f"scheduled against fixed lateral gains ({plant} nonlinear plant)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    return fig
