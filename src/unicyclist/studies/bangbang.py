"""Chapter 6 studies of the bang-bang controller over many runs.

* :func:`contrast`: the linear heading loop of 4.8.2 and the bang-bang loop under the
  same Coulomb friction;
* :func:`sweep`: unknown friction levels by hold intervals, summarised per run
  (:class:`SweepRow`);
* :func:`limit_cycle_table`: the limit cycle of 6.6.1 predicted against measured
  (:class:`LimitCycleRow`), measured by :func:`measure_limit_cycle`;
* :func:`friction_map`: friction level by hold interval from batch runs
  (:class:`FrictionMap`);
* :func:`pulse_train`: the open-loop pulse train that validates the impulse balance of
  6.6.1.

Each closed loop is the scenario ``fig-6.6.1`` of
:mod:`unicyclist.sim.scenarios.bangbang`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unicyclist.controllers import lti as ctl
from unicyclist.design.bangbang import BangBangSettings, predict_limit_cycle, yaw_inertia
from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim import plants
from unicyclist.sim.batch import run_batch
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import LoopSettings, Simulation, prepare, simulate
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.scenarios.bangbang import (
    DEFAULT_KINEMATIC,
    DEFAULT_STICTION_RATIO,
    build_simulation,
    run_bang_bang,
    scenario_plant,
)

__all__ = [
    "FrictionMap",
    "LimitCycleMeasurement",
    "LimitCycleRow",
    "SweepRow",
    "contrast",
    "friction_map",
    "limit_cycle_table",
    "measure_limit_cycle",
    "pulse_train",
    "sweep",
]


@dataclass(frozen=True)
class LimitCycleMeasurement:
    """A limit cycle measured on the tail of a simulated run."""

    frequency: float
    """Dominant frequency of the yaw rate, Hz (largest FFT peak)."""
    heading_amplitude: float
    """Half the peak-to-peak heading swing about its mean, rad."""
    rate_amplitude: float
    """Largest |yaw rate|, rad/s."""
    rate_before_pulse: float
    """Median |yaw rate| at the sample instants where a pulse starts, rad/s."""
    pulse_fraction: float
    """Fraction of hold intervals with a pulse."""
    typical_width: float
    """Median width of the pulses, s."""
    heading_mean: float
    """Mean heading over the window, rad."""


def measure_limit_cycle(
    time: ArrayLike,
    psi: ArrayLike,
    psi_dot: ArrayLike,
    torque: ArrayLike,
    settings: BangBangSettings,
    *,
    window: float,
) -> LimitCycleMeasurement:
    """Measure the limit cycle over the last ``window`` seconds of a run.

    Parameters
    ----------
    time : array_like
        Sample times, s.
    psi : array_like
        Heading, rad.
    psi_dot : array_like
        Yaw rate, rad/s.
    torque : array_like
        Turntable motor torque applied, N m.
    settings : BangBangSettings
        The actuator block of the run (sample period, hold interval).
    window : float
        Length of the tail measured, s.

    Returns
    -------
    LimitCycleMeasurement
    """
    t = np.asarray(time, float)
    x = np.asarray(psi, float)
    w = np.asarray(psi_dot, float)
    u = np.asarray(torque, float)
    sel = t >= t[-1] - window
    if sel.sum() < 4:
        raise SimulationError(f"limit-cycle window {window:g} s holds fewer than 4 samples")
    T = settings.sample_period
    ts, xs, ws, us = t[sel], x[sel], w[sel], u[sel]
    ww = ws - ws.mean()
    spec = np.abs(np.fft.rfft(ww * np.hanning(ww.size)))
    freqs = np.fft.rfftfreq(ww.size, T)
    spec[0] = 0.0
    f = 0.0
    if spec.max() > 0:
        i = int(np.argmax(spec))
        f = float(freqs[i])
        if 0 < i < spec.size - 1 and spec[i - 1] > 0 and spec[i + 1] > 0:
            # parabolic interpolation of the log spectrum around its peak
            a, b, c = np.log(spec[i - 1 : i + 2])
            den = a - 2 * b + c
            if den < 0:
                f += 0.5 * (a - c) / den * float(freqs[1] - freqs[0])
    N = settings.samples_per_interval
    k = np.rint(ts / T).astype(int)
    starts = k % N == 0
    starts[-1] = False  # the last row ends the run: no interval starts there
    on = np.abs(us) > 1e-12
    n_int = max(int(starts.sum()), 1)
    pulse_starts = starts & on
    widths = []
    for i0 in np.flatnonzero(pulse_starts):
        j = int(i0)
        while j < on.size and on[j] and (j == i0 or k[j] % N != 0):
            j += 1
        widths.append((j - int(i0)) * T)
    return LimitCycleMeasurement(
        frequency=f,
        heading_amplitude=0.5 * float(xs.max() - xs.min()),
        rate_amplitude=float(np.max(np.abs(ws))),
        rate_before_pulse=float(np.median(np.abs(ws[pulse_starts]))) if widths else 0.0,
        pulse_fraction=float(pulse_starts.sum()) / n_int,
        typical_width=float(np.median(widths)) if widths else 0.0,
        heading_mean=float(xs.mean()),
    )


def contrast(
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str = "full",
    friction: YawFriction | None = None,
    duration: float = 15.0,
    heading_step: float = 1.0,
) -> dict[str, SimulationResult]:
    """The linear heading controller of 4.8.2 and the bang-bang controller, same plant,
    same Coulomb friction, same heading step (keys ``"linear"`` and ``"bang-bang"``).

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    plant : str
        Plant kind.
    friction : YawFriction, optional
        Coulomb yaw friction (default the scenario's).
    duration : float
        Simulated time, s.
    heading_step : float
        Heading command, rad.

    Returns
    -------
    dict of SimulationResult
        Keyed ``"linear"`` and ``"bang-bang"``.
    """
    fr = friction or YawFriction.from_ratio(DEFAULT_KINEMATIC, DEFAULT_STICTION_RATIO)
    T = spec.sample_period
    W = spec.lateral.wheel_speed
    pl = scenario_plant(plant, params, W)
    lin = ctl.lateral_lqg(design_lateral(params, spec.lateral), T)
    refs: dict[str, Any] = {"psi_c": heading_step}
    if "theta" in pl.state_names:
        lon = ctl.longitudinal_lqg(design_longitudinal(params, spec.longitudinal), T)
        lin = ctl.combine(lon, lin)
        refs["Omega_c"] = W
    r_lin = simulate(
        prepare(
            pl, lin, duration, references=refs, friction=fr, settings=LoopSettings(sample_period=T)
        )
    )
    r_bb = run_bang_bang(
        params, spec, plant=plant, friction=fr, duration=duration, heading_step=heading_step
    )
    return {"linear": r_lin, "bang-bang": r_bb}


@dataclass(frozen=True)
class SweepRow:
    """One run of :func:`sweep`, measured over its last ``window`` seconds."""

    friction: float
    """Kinematic friction, N m at the contact (stiction 1.5 times it by default)."""
    hold_interval: float
    """Delta t_c, s."""
    fell: bool
    heading_error: float
    """Mean |psi_c - psi| over the window, rad."""
    limit_cycle_amplitude: float
    """Half the peak-to-peak heading swing over the window, rad."""
    friction_estimate: float
    """Mean friction estimate over the window, N m."""
    friction_estimate_error: float
    """(estimate - kinematic level) / kinematic level."""
    stuck_fraction: float
    """Fraction of samples with the yaw motion stuck."""


def _tail(r: SimulationResult, window: float) -> Any:
    return r.time >= r.time[-1] - window


def sweep(
    params: Parameters,
    spec: DesignSpec,
    frictions: Sequence[float],
    hold_intervals: Sequence[float],
    *,
    plant: str = "linear",
    duration: float = 10.0,
    window: float = 3.0,
    heading_step: float = 1.0,
    stiction_ratio: float = DEFAULT_STICTION_RATIO,
) -> list[SweepRow]:
    """Heading steps under friction levels the controller does not know in advance,
    for each hold interval (the controller starts with a zero friction estimate).

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    frictions : sequence of float
        Kinematic friction levels, N m.
    hold_intervals : sequence of float
        Hold intervals Delta t_c, s.
    plant : str
        Plant kind.
    duration : float
        Simulated time per run, s.
    window : float
        Tail over which each run is measured, s.
    heading_step : float
        Heading command, rad.
    stiction_ratio : float
        Stiction / kinematic friction.

    Returns
    -------
    list of SweepRow
    """
    rows = []
    for dtc in hold_intervals:
        s = BangBangSettings(hold_interval=float(dtc), sample_period=spec.sample_period)
        for F in frictions:
            r = run_bang_bang(
                params,
                spec,
                plant=plant,
                friction=YawFriction.from_ratio(F, stiction_ratio),
                settings=s,
                duration=duration,
                heading_step=heading_step,
                gains="fixed",
            )
            fell = r.fell
            sel = _tail(r, window)
            psi = r.state("psi")[sel]
            est = r.estimate("friction_estimate")[sel]
            mode = r.friction_mode[sel]
            e = float(np.mean(est)) if not fell else math.nan
            rows.append(
                SweepRow(
                    friction=float(F),
                    hold_interval=float(dtc),
                    fell=fell,
                    heading_error=float(np.mean(np.abs(heading_step - psi)))
                    if not fell
                    else math.nan,
                    limit_cycle_amplitude=0.5 * float(np.ptp(psi)) if not fell else math.nan,
                    friction_estimate=e,
                    friction_estimate_error=(e - F) / F if F > 0 else math.nan,
                    stuck_fraction=float(np.mean(mode == 1)),
                )
            )
    return rows


@dataclass(frozen=True)
class LimitCycleRow:
    """Predicted (6.6.1) and measured limit cycle for one amplitude and friction."""

    amplitude: float
    """Gamma_f, motor N m."""
    friction: float
    """Kinematic friction, N m at the contact."""
    predicted_frequency: float
    """1 / Delta t_c (6.6.1), Hz."""
    predicted_alternating_frequency: float
    """1 / (2 Delta t_c), Hz."""
    measured_frequency: float
    """Dominant frequency of the simulated yaw rate, Hz."""
    predicted_rate: float
    """Yaw rate before a one-sample pulse, rad/s (6.6.1.1)."""
    measured_rate: float
    """Median |yaw rate| where a pulse starts, rad/s."""
    predicted_heading_amplitude: float
    """rad."""
    measured_heading_amplitude: float
    """rad."""
    pulse_fraction: float
    """Fraction of hold intervals with a pulse in the window."""
    typical_width: float
    """Median pulse width, s."""
    slides: bool
    """Whether the prediction's alternating cycle exists (friction does not stop it)."""
    train_frequency: float = math.nan
    """The same three measured on the open-loop pulse train of :func:`pulse_train` (the
    cycle 6.6.1 describes): dominant yaw-rate frequency, Hz, ..."""
    train_rate: float = math.nan
    """... |yaw rate| before a pulse, rad/s, ..."""
    train_heading_amplitude: float = math.nan
    """... and heading amplitude, rad."""


def limit_cycle_table(
    params: Parameters,
    spec: DesignSpec,
    amplitudes: Sequence[float],
    frictions: Sequence[float],
    *,
    plant: str = "linear",
    hold_interval: float = 0.05,
    duration: float = 8.0,
    window: float = 4.0,
    stiction_ratio: float = DEFAULT_STICTION_RATIO,
) -> list[LimitCycleRow]:
    """Hold the heading (psi_c = 0) from a small roll error and measure the cycle the
    pulses settle into, against :func:`unicyclist.design.bangbang.predict_limit_cycle`.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    amplitudes : sequence of float
        Pulse amplitudes Gamma_f, N m (motor).
    frictions : sequence of float
        Kinematic friction levels, N m.
    plant : str
        Plant kind.
    hold_interval : float
        Delta t_c, s.
    duration : float
        Simulated time per run, s.
    window : float
        Tail over which each cycle is measured, s.
    stiction_ratio : float
        Stiction / kinematic friction.

    Returns
    -------
    list of LimitCycleRow
    """
    rows = []
    for A in amplitudes:
        s = BangBangSettings(
            amplitude=float(A), hold_interval=hold_interval, sample_period=spec.sample_period
        )
        for F in frictions:
            r = run_bang_bang(
                params,
                spec,
                plant=plant,
                friction=YawFriction.from_ratio(F, stiction_ratio),
                settings=s,
                duration=duration,
                heading_step=0.0,
                gains="fixed",
                initial={"phi": 0.02},
            )
            if r.fell:
                raise SimulationError(f"limit-cycle run fell (Gamma_f = {A:g}, F = {F:g})")
            m = measure_limit_cycle(
                r.time,
                r.state("psi"),
                r.state("psi_dot"),
                r.torque("Gamma_t"),
                s,
                window=window,
            )
            pr = predict_limit_cycle(params, s, F)
            tr = pulse_train(params, s, F, stiction_ratio=stiction_ratio)
            rows.append(
                LimitCycleRow(
                    amplitude=float(A),
                    friction=float(F),
                    predicted_frequency=pr.frequency_thesis,
                    predicted_alternating_frequency=pr.frequency_alternating,
                    measured_frequency=m.frequency,
                    predicted_rate=pr.rate_before_pulse,
                    measured_rate=m.rate_before_pulse,
                    predicted_heading_amplitude=pr.heading_amplitude,
                    measured_heading_amplitude=m.heading_amplitude,
                    pulse_fraction=m.pulse_fraction,
                    typical_width=m.typical_width,
                    slides=pr.slides,
                    train_frequency=tr.frequency,
                    train_rate=tr.rate_before_pulse,
                    train_heading_amplitude=tr.heading_amplitude,
                )
            )
    return rows


@dataclass(frozen=True)
class FrictionMap:
    """Summary metrics over a grid of friction levels (rows) and hold intervals
    (columns), from the simulator's batch runs (:func:`unicyclist.sim.batch.run_batch`)."""

    frictions: Any
    """Kinematic friction levels, N m at the contact."""
    hold_intervals: Any
    """Delta t_c, s."""
    fell: Any
    """bool (frictions x hold intervals)."""
    final_heading_error: Any
    """|psi_c - psi| at the end of the run, rad (NaN where it fell)."""
    stuck_fraction: Any
    """Fraction of samples with the yaw motion stuck."""
    linear_final_heading_error: Any
    """The same for the linear heading loop of 4.8.2 (one value per friction level)."""
    linear_stuck_fraction: Any


def friction_map(
    params: Parameters,
    spec: DesignSpec,
    frictions: ArrayLike,
    hold_intervals: ArrayLike,
    *,
    plant: str = "linear",
    duration: float = 10.0,
    heading_step: float = 1.0,
    stiction_ratio: float = DEFAULT_STICTION_RATIO,
) -> FrictionMap:
    """Falls and final heading error of the bang-bang loop on a friction x hold-interval
    grid, and of the linear heading loop per friction level (batch runs: summary only).

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    frictions : array_like
        Kinematic friction levels, N m.
    hold_intervals : array_like
        Hold intervals Delta t_c, s.
    plant : str
        Plant kind.
    duration : float
        Simulated time per run, s.
    heading_step : float
        Heading command, rad.
    stiction_ratio : float
        Stiction / kinematic friction.

    Returns
    -------
    FrictionMap
    """

    F = np.asarray(frictions, float)
    D = np.asarray(hold_intervals, float)
    fell = np.zeros((F.size, D.size), bool)
    err = np.full((F.size, D.size), np.nan)
    stuck = np.zeros((F.size, D.size))

    def metrics(sim: Simulation) -> Any:
        b = run_batch(sim, kinematic=F, stiction=stiction_ratio * F, progress=False)
        fl = b.fell
        e = np.abs(heading_step - b.column("final_heading"))
        return fl, np.where(fl, np.nan, e), b.column("stuck_fraction")

    for j, dtc in enumerate(D):
        s = BangBangSettings(hold_interval=float(dtc), sample_period=spec.sample_period)
        sim = build_simulation(
            params,
            spec,
            plant=plant,
            settings=s,
            duration=duration,
            heading_step=heading_step,
            gains="fixed",
        )
        fell[:, j], err[:, j], stuck[:, j] = metrics(sim)
    T = spec.sample_period
    W = spec.lateral.wheel_speed
    pl = scenario_plant(plant, params, W)
    lin: Any = ctl.lateral_lqg(design_lateral(params, spec.lateral), T)
    refs: dict[str, Any] = {"psi_c": heading_step}
    if "theta" in pl.state_names:
        lon = ctl.longitudinal_lqg(design_longitudinal(params, spec.longitudinal), T)
        lin = ctl.combine(lon, lin)
        refs["Omega_c"] = W
    sim_lin = prepare(
        pl,
        lin,
        duration,
        references=refs,
        friction=YawFriction.from_ratio(1.0, 1.0),
        settings=LoopSettings(sample_period=T),
    )
    _, lerr, lstuck = metrics(sim_lin)
    return FrictionMap(
        frictions=F,
        hold_intervals=D,
        fell=fell,
        final_heading_error=err,
        stuck_fraction=stuck,
        linear_final_heading_error=lerr,
        linear_stuck_fraction=lstuck,
    )


def pulse_train(
    params: Parameters,
    settings: BangBangSettings,
    friction: float,
    *,
    intervals: int = 40,
    stiction_ratio: float = DEFAULT_STICTION_RATIO,
) -> Any:
    """The cycle 6.6.1 analyses, driven open loop: one-sample pulses of alternating sign
    at the start of every hold interval on the yaw motion of wheel and frame alone
    (I3 psi_ddot = n_t Gamma_t + F - f_psi psi_dot, stick-slip F), started on the
    predicted cycle (yaw rate -b). Returns the
    :class:`LimitCycleMeasurement` of the second half.

    Parameters
    ----------
    params : Parameters
        The robot.
    settings : BangBangSettings
        Pulse amplitude, hold interval, sample period.
    friction : float
        Kinematic friction at the contact, N m.
    intervals : int
        Hold intervals simulated.
    stiction_ratio : float
        Stiction / kinematic friction.

    Returns
    -------
    LimitCycleMeasurement
        Of the second half of the train.
    """

    I3 = yaw_inertia(params)
    nt = params.n_t
    pl = plants.linear_plant(
        [[-params.f_psi / I3, 0.0], [1.0, 0.0]],
        [[nt / I3, 1.0 / I3], [0.0, 0.0]],
        ("psi_dot", "psi"),
        ("Gamma_t", "F"),
        kind="yaw of wheel and frame",
    )
    T = settings.sample_period
    N = settings.samples_per_interval
    A = settings.amplitude

    def train(t: Any) -> Any:
        k = np.rint(np.asarray(t) / T).astype(int)
        first = (k % N) == 0
        sign = np.where((k // N) % 2 == 0, 1.0, -1.0)
        return A * sign * first

    pred = predict_limit_cycle(params, settings, friction)
    sim = prepare(
        pl,
        ctl.zero_controller(["Gamma_t"], T),
        intervals * settings.hold_interval,
        initial={"psi_dot": -pred.rate_before_pulse},
        feedforward={"Gamma_t": train},
        friction=YawFriction.from_ratio(friction, stiction_ratio),
        settings=LoopSettings(sample_period=T),
    )
    r = simulate(sim)
    return measure_limit_cycle(
        r.time,
        r.state("psi"),
        r.state("psi_dot"),
        r.torque("Gamma_t"),
        settings,
        window=0.5 * intervals * settings.hold_interval,
    )
