"""Chapter 6 verified: the bang-bang controller's settings, its limit cycle and the
largest hold interval without degradation, against the printed numbers.

The last two rest on simulations (:mod:`unicyclist.studies.bangbang`): :func:`evidence`
runs them, and :func:`comparisons` takes them ready-made when the report already has.
"""

from __future__ import annotations

from dataclasses import dataclass

from unicyclist.design.bangbang import BangBangSettings, predict_limit_cycle
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.sim.scenarios.bangbang import DEFAULT_STICTION_RATIO
from unicyclist.studies import bangbang as BS
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, compare

__all__ = ["Evidence", "comparisons", "evidence", "largest_good_hold_interval"]


@dataclass(frozen=True)
class Evidence:
    """The simulated studies the chapter 6 comparisons rest on."""

    frictions: list[float]
    """Kinematic friction levels of the sweep, N m."""
    hold_intervals: list[float]
    """Hold intervals of the sweep, s."""
    sweep: list[BS.SweepRow]
    limit_cycles: list[BS.LimitCycleRow]


def evidence(params: Parameters, spec: DesignSpec, *, quick: bool = False) -> Evidence:
    """Run the sweep and the limit-cycle table of the chapter 6 report.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    quick : bool
        Coarser grids and shorter runs (for tests).

    Returns
    -------
    Evidence
    """
    frictions = [0.01, 0.1, 1.0, 5.0] if quick else [0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 5.0, 10.0]
    dtcs = [0.05, 0.1, 0.2] if quick else [0.02, 0.05, 0.1, 0.2]
    rows = BS.sweep(params, spec, frictions, dtcs, plant="linear", duration=6.0 if quick else 10.0)
    amps = [0.5, 1.0] if quick else [0.25, 0.5, 1.0]
    lfr = [0.05, 0.5, 2.0] if quick else [0.02, 0.05, 0.2, 0.5, 1.0, 2.0]
    lc = BS.limit_cycle_table(params, spec, amps, lfr, duration=6.0 if quick else 10.0)
    return Evidence(frictions=frictions, hold_intervals=dtcs, sweep=rows, limit_cycles=lc)


def largest_good_hold_interval(ev: Evidence) -> list[float]:
    """Hold intervals at which no sweep run up to 2 N m fell or kept a mean heading
    error above 0.2 rad ("no degradation").

    Parameters
    ----------
    ev : Evidence
        The sweep.

    Returns
    -------
    list of float
    """
    return [
        d
        for d in ev.hold_intervals
        if all(
            not r_.fell and r_.heading_error < 0.2
            for r_ in ev.sweep
            if r_.hold_interval == d and r_.friction <= 2.0
        )
    ]


def comparisons(
    params: Parameters,
    spec: DesignSpec,
    *,
    quick: bool = False,
    evidence_: Evidence | None = None,
) -> list[Comparison]:
    """Every chapter 6 number of the reference table beside the computed one.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices (sample period).
    quick : bool
        Coarser studies when ``evidence_`` is not given.
    evidence_ : Evidence, optional
        The studies, if already run.

    Returns
    -------
    list of Comparison
    """
    ev = evidence_ if evidence_ is not None else evidence(params, spec, quick=quick)
    s = BangBangSettings(sample_period=spec.sample_period)
    lc = ev.limit_cycles
    ok_dtc = largest_good_hold_interval(ev)
    dtcs = ev.hold_intervals
    lc_ref = next((x for x in lc if x.amplitude == 1.0 and x.friction == 0.05), lc[0])
    pred = predict_limit_cycle(params, s, lc_ref.friction)
    return [
        compare(
            "bang_bang.sample_period",
            "6.6",
            "sample period T (s)",
            lookup("bang_bang.sample_period"),
            s.sample_period,
            0.0,
        ),
        compare(
            "bang_bang.hold_interval",
            "6.6",
            "hold interval Delta t_c (s)",
            lookup("bang_bang.hold_interval"),
            s.hold_interval,
            0.0,
        ),
        compare(
            "bang_bang.torque_amplitude",
            "6.6",
            "pulse amplitude Gamma_f (N m, motor)",
            lookup("bang_bang.torque_amplitude"),
            s.amplitude,
            0.0,
        ),
        compare(
            "bang_bang.stiction_over_kinematic",
            "6.6",
            "stiction / kinematic friction",
            lookup("bang_bang.stiction_over_kinematic"),
            DEFAULT_STICTION_RATIO,
            0.0,
        ),
        compare(
            "bang_bang.limit_cycle_frequency",
            "6.6.1",
            "limit-cycle frequency (Hz), F_lc = 1 / Delta t_c, against the open-loop "
            "pulse train of the 6.6.1 cycle",
            lookup("bang_bang.limit_cycle_frequency"),
            lc_ref.train_frequency,
            1.0,
            note=f"the cycle of 6.6.1 reverses the yaw rate every interval, so its period "
            f"is 2 Delta t_c: the simulated train oscillates at "
            f"{lc_ref.train_frequency:.3g} Hz (prediction 1 / (2 Delta t_c) = "
            f"{pred.frequency_alternating:g} Hz; the pulses repeat at "
            f"{pred.frequency_thesis:g} Hz). In closed loop (Gamma_f = 1 N m, friction "
            f"{lc_ref.friction:g} N m) the heading oscillates at "
            f"{lc_ref.measured_frequency:.3g} Hz: pulses come in only "
            f"{100 * lc_ref.pulse_fraction:.0f}% of the intervals.",
        ),
        compare(
            "bang_bang.hold_interval_also_fine",
            "6.6",
            "largest hold interval without degradation (s)",
            lookup("bang_bang.hold_interval_also_fine"),
            max(ok_dtc) if ok_dtc else 0.0,
            0.0,
            note="largest Delta t_c of the sweep ("
            + ", ".join(f"{d:g}" for d in dtcs)
            + " s) at which no run up to 2 N m fell or kept a mean heading error above 0.2 rad; "
            "at 0.2 s roll and yaw errors grow between pulses and the heading is lost.",
        ),
    ]
