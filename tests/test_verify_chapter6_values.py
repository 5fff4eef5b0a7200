"""Chapter 6's verification rows from studies given by hand.

``verify.chapter6`` judges the bang-bang settings (6.6), the limit cycle (6.6.1) and the
largest hold interval "without degradation" on simulated studies. Here the studies are
replaced by rows written out in the test, so that every rule (which runs count, at
which friction, with which heading error) and every row's value can be checked in
milliseconds; the study grids the report runs are checked on recorded calls.
"""

from __future__ import annotations

import pytest

from unicyclist.design.bangbang import BangBangSettings
from unicyclist.sim.scenarios.bangbang import DEFAULT_STICTION_RATIO
from unicyclist.studies.bangbang import LimitCycleRow, SweepRow
from unicyclist.verify import chapter6
from unicyclist.verify.reference import lookup


def _run(friction, dtc, *, fell=False, err=0.05):
    return SweepRow(
        friction=friction,
        hold_interval=dtc,
        fell=fell,
        heading_error=err,
        limit_cycle_amplitude=0.0,
        friction_estimate=friction,
        friction_estimate_error=0.0,
        stuck_fraction=0.0,
    )


def _cycle(amplitude, friction, train=19.0, measured=7.0):
    return LimitCycleRow(
        amplitude=amplitude,
        friction=friction,
        predicted_frequency=20.0,
        predicted_alternating_frequency=10.0,
        measured_frequency=measured,
        predicted_rate=0.0,
        measured_rate=0.0,
        predicted_heading_amplitude=0.0,
        measured_heading_amplitude=0.0,
        pulse_fraction=0.5,
        typical_width=0.01,
        slides=True,
        train_frequency=train,
    )


def _ev(sweep, cycles=None, dtcs=(0.05, 0.1, 0.2)):
    return chapter6.Evidence(
        frictions=sorted({r.friction for r in sweep}),
        hold_intervals=list(dtcs),
        sweep=sweep,
        limit_cycles=cycles or [_cycle(1.0, 0.05)],
    )


GOOD = [_run(f, d) for f in (0.01, 1.0, 2.0) for d in (0.05, 0.1, 0.2)]


def _without(dtc, friction, **kw):
    return [r for r in GOOD if (r.hold_interval, r.friction) != (dtc, friction)] + [
        _run(friction, dtc, **kw)
    ]


def test_every_hold_interval_good():
    assert chapter6.largest_good_hold_interval(_ev(GOOD)) == [0.05, 0.1, 0.2]


@pytest.mark.parametrize(
    "bad,kept",
    [
        ({"fell": True}, [0.05, 0.1]),  # a fall at 0.2 s, friction 1 N m
        ({"err": 0.2}, [0.05, 0.1]),  # a mean heading error of 0.2 rad is too much
        ({"err": 0.199}, [0.05, 0.1, 0.2]),  # just under it is fine
        ({"fell": True, "err": 0.0}, [0.05, 0.1]),  # falling is enough, whatever the error
    ],
)
def test_one_bad_run_removes_its_hold_interval(bad, kept):
    assert chapter6.largest_good_hold_interval(_ev(_without(0.2, 1.0, **bad))) == kept


def test_runs_above_2_Nm_do_not_count():
    # "no degradation" is judged on frictions up to 2 N m: at 2 N m a run counts, above not
    sweep = _without(0.2, 2.0, fell=True)
    assert chapter6.largest_good_hold_interval(_ev(sweep)) == [0.05, 0.1]
    above = [*GOOD, _run(2.5, 0.2, fell=True, err=3.0), _run(5.0, 0.1, err=3.0)]
    assert chapter6.largest_good_hold_interval(_ev(above)) == [0.05, 0.1, 0.2]


def test_a_bad_run_only_removes_its_own_interval():
    sweep = _without(0.05, 0.01, err=1.0)
    assert chapter6.largest_good_hold_interval(_ev(sweep)) == [0.1, 0.2]


def _rows(thesis, spec, ev):
    return {c.id: c for c in chapter6.comparisons(thesis, spec, evidence_=ev)}


@pytest.fixture
def no_studies(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("the studies were given: nothing to simulate")

    monkeypatch.setattr(chapter6, "evidence", refuse)


def test_settings_rows(thesis, spec, no_studies):
    # 6.6: T, Delta t_c, Gamma_f and the stiction ratio, each exact
    r = _rows(thesis, spec, _ev(GOOD))
    s = BangBangSettings(sample_period=spec.sample_period)
    want = {
        "bang_bang.sample_period": (lookup("bang_bang.sample_period"), spec.sample_period),
        "bang_bang.hold_interval": (lookup("bang_bang.hold_interval"), s.hold_interval),
        "bang_bang.torque_amplitude": (lookup("bang_bang.torque_amplitude"), s.amplitude),
        "bang_bang.stiction_over_kinematic": (
            lookup("bang_bang.stiction_over_kinematic"),
            DEFAULT_STICTION_RATIO,
        ),
    }
    for cid, (pub, com) in want.items():
        assert (r[cid].published, r[cid].computed, r[cid].tolerance) == (pub, com, 0.0), cid
        assert r[cid].verdict == "match", cid


def test_limit_cycle_row_takes_the_1_Nm_0_05_Nm_cycle(thesis, spec, no_studies):
    # 6.6.1's cycle: pulses of 1 N m against 0.05 N m of friction; its open-loop train
    cycles = [
        _cycle(0.5, 0.05, train=11.0),
        _cycle(1.0, 0.5, train=12.0),
        _cycle(1.0, 0.05, train=19.5),
        _cycle(2.0, 0.05, train=13.0),
    ]
    row = _rows(thesis, spec, _ev(GOOD, cycles))["bang_bang.limit_cycle_frequency"]
    assert (row.published, row.computed) == (lookup("bang_bang.limit_cycle_frequency"), 19.5)
    assert row.tolerance == 1.0  # Hz
    assert row.verdict == "match"
    cycles[2] = _cycle(1.0, 0.05, train=18.9)
    row = _rows(thesis, spec, _ev(GOOD, cycles))["bang_bang.limit_cycle_frequency"]
    assert row.verdict == "differs"


def test_limit_cycle_row_without_that_cycle_takes_the_first(thesis, spec, no_studies):
    cycles = [
        _cycle(0.5, 0.5, train=15.0),
        _cycle(1.0, 0.5, train=12.0),
        _cycle(0.5, 0.05, train=11.0),
    ]
    row = _rows(thesis, spec, _ev(GOOD, cycles))["bang_bang.limit_cycle_frequency"]
    assert row.computed == 15.0


@pytest.mark.parametrize(
    "sweep,largest",
    [
        (GOOD, 0.2),
        (_without(0.2, 1.0, fell=True), 0.1),
        ([_run(1.0, d, fell=True) for d in (0.05, 0.1, 0.2)], 0.0),
    ],
)
def test_largest_hold_interval_row(thesis, spec, no_studies, sweep, largest):
    # 6.6: "0.1 s also fine"; nothing good at all reads 0
    row = _rows(thesis, spec, _ev(sweep))["bang_bang.hold_interval_also_fine"]
    assert (row.published, row.computed, row.tolerance) == (
        lookup("bang_bang.hold_interval_also_fine"),
        largest,
        0.0,
    )
    assert row.verdict == ("match" if largest == 0.1 else "differs")


class _Recorder:
    def __init__(self):
        self.calls = []

    def sweep(self, params, spec, frictions, dtcs, **kw):
        self.calls.append(("sweep", list(frictions), list(dtcs), kw))
        return [_run(f, d) for f in frictions for d in dtcs]

    def table(self, params, spec, amps, frictions, **kw):
        self.calls.append(("table", list(amps), list(frictions), kw))
        return [_cycle(a, f) for a in amps for f in frictions]


@pytest.fixture
def recorder(monkeypatch):
    rec = _Recorder()
    monkeypatch.setattr(chapter6.BS, "sweep", rec.sweep)
    monkeypatch.setattr(chapter6.BS, "limit_cycle_table", rec.table)
    return rec


def test_the_studies_the_report_runs(thesis, spec, recorder):
    # the full study: frictions 0.01-10 N m (the "up to 2 N m" rule cuts it), hold
    # intervals 0.02-0.2 s around the thesis's 0.05 and 0.1 s, 10 s runs on the linear
    # plant; limit cycles at 0.25-1 N m pulses, including 6.6.1's 1 N m at 0.05 N m
    ev = chapter6.evidence(thesis, spec)
    assert recorder.calls == [
        (
            "sweep",
            [0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 5.0, 10.0],
            [0.02, 0.05, 0.1, 0.2],
            {"plant": "linear", "duration": 10.0},
        ),
        ("table", [0.25, 0.5, 1.0], [0.02, 0.05, 0.2, 0.5, 1.0, 2.0], {"duration": 10.0}),
    ]
    assert ev.frictions == [0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 5.0, 10.0]
    assert ev.hold_intervals == [0.02, 0.05, 0.1, 0.2]
    assert len(ev.sweep) == 32 and len(ev.limit_cycles) == 18


def test_the_quick_studies(thesis, spec, recorder):
    ev = chapter6.evidence(thesis, spec, quick=True)
    assert recorder.calls == [
        ("sweep", [0.01, 0.1, 1.0, 5.0], [0.05, 0.1, 0.2], {"plant": "linear", "duration": 6.0}),
        ("table", [0.5, 1.0], [0.05, 0.5, 2.0], {"duration": 6.0}),
    ]
    assert ev.frictions == [0.01, 0.1, 1.0, 5.0] and ev.hold_intervals == [0.05, 0.1, 0.2]


@pytest.mark.parametrize("quick", [False, True])
def test_comparisons_run_the_studies_when_not_given(thesis, spec, recorder, quick):
    kw = {"quick": True} if quick else {}
    rows = {c.id: c for c in chapter6.comparisons(thesis, spec, **kw)}
    assert recorder.calls[0][2] == ([0.05, 0.1, 0.2] if quick else [0.02, 0.05, 0.1, 0.2])
    assert rows["bang_bang.hold_interval_also_fine"].computed == 0.2
    # both tables hold 6.6.1's cycle (1 N m against 0.05 N m), recorded at 19 Hz
    assert rows["bang_bang.limit_cycle_frequency"].computed == 19.0
