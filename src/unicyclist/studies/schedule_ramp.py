"""Chapter 5 study: scheduled against fixed lateral gains along a wheel-speed ramp.

:func:`compare_ramp` runs the scenario ``schedule-ramp``
(:mod:`unicyclist.sim.scenarios.schedule_ramp`) with both and :func:`outcome` says whether
each held or how it fell (:func:`unicyclist.report.scenario_figures.plot_ramp` draws them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.sim.loop import simulate
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.scenarios.schedule_ramp import RampSettings, build_ramp

__all__ = [
    "ONSET_ROLL",
    "SETTLE_FRACTION",
    "RampOutcome",
    "compare_ramp",
    "describe_outcome",
    "outcome",
]

ONSET_ROLL = 0.2
"""|phi|, rad, taken as the onset of a roll divergence in :class:`RampOutcome`."""
SETTLE_FRACTION = 0.4
"""The part of each heading hold over which :class:`RampOutcome` measures the heading
error (its end, once the turn should be over)."""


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
    """Summarise a ``schedule-ramp`` run (``W``: the lateral design wheel speed).

    Parameters
    ----------
    result : SimulationResult
        A ``schedule-ramp`` run.
    ramp : RampSettings
        Its ramp and heading steps.
    W : float
        The lateral design wheel speed, rad/s.

    Returns
    -------
    RampOutcome
    """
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
    """The ramp with scheduled and with fixed gains (keys ``"scheduled"``, ``"fixed"``).

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    plant : str
        Plant kind (nonlinear).
    ramp : RampSettings, optional
        The ramp (default :class:`RampSettings`).
    duration : float
        Simulated time, s.

    Returns
    -------
    dict
        ``{gains: (result, outcome)}``.
    """
    rs = ramp or RampSettings()
    W = spec.lateral.wheel_speed
    out = {}
    for g in ("scheduled", "fixed"):
        r = simulate(build_ramp(params, spec, plant=plant, gains=g, ramp=rs, duration=duration))
        out[g] = (r, outcome(r, rs, W))
    return out


def describe_outcome(o: RampOutcome) -> str:
    """One line: held, or how and where it fell.

    Parameters
    ----------
    o : RampOutcome
        What the run did.

    Returns
    -------
    str
    """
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
