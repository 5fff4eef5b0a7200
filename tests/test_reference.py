"""Every chapter 3 and 4 number of the reference table, compared within its tolerance.

The comparisons are the ones the report publishes (report/sections/chapter3.py and
chapter4.py); this test pins their verdicts so that a regression in the models or
designs shows up as a changed verdict.
"""

from __future__ import annotations

import pytest

from unicyclist.verify import chapter3, chapter4

# verdicts other than "match", each explained in the comparison's note
EXPECTED_NOT_MATCH = {
    # read off figures 3.6.2 to 3.6.5: approximate by nature
    "longitudinal.uncompensated_loop.oscillatory_damping": "read-off-plot",
    "longitudinal.uncompensated_loop.real_pole": "read-off-plot",
    "longitudinal.outer_loop.phase_margin_deg": "read-off-plot",
    "longitudinal.outer_loop.crossover_frequency": "read-off-plot",
    "longitudinal.outer_loop.sensitivity_amplification_band": "read-off-plot",
    # 3.9: which channel has the zero at -8.44 is not stated; none of them does
    "longitudinal.full_loop.inner_loop_zero": "differs",
    # 4.2 signs of A(3,3), A(4,3); 4.6 gains and the sign of a zero; 4.8.1 leading gain
    "lateral.model.A": "misprint",
    "lateral.transfer_functions.roll_rate.gain": "misprint",
    "lateral.transfer_functions.roll.gain": "misprint",
    "lateral.transfer_functions.turntable_rate.zeros": "misprint",
    "lateral.lqr.closed_inner_yaw_rate_leading_gain": "misprint",
    # 4.7.2.2: H(3,3) = 29.89 from the model, 30.02 printed
    "lateral.kalman.gain": "differs",
    # figure 4.8.2.4: 0.4 rad/s is not the -3 dB point of the printed closed loop
    "lateral.heading_loop.bandwidth": "differs",
}


@pytest.fixture(scope="module")
def rows(thesis, spec):
    return {
        c.id: c for c in chapter3.comparisons(thesis, spec) + chapter4.comparisons(thesis, spec)
    }


def test_every_chapter_3_and_4_value_is_compared(rows):
    from unicyclist.verify.reference import published

    ref = published()
    expected = set()
    skip = {
        "tol",
        "note",
        "gain_tol",
        "poles_tol",
        "eigenvector_tol",
        "zero_tol",
        "inner_loop_tol",
        "closed_loop_poles_tol",
        "wheel_speed",
        "Q",
        "R",
        "process_intensity",
        "sensor_covariance",
        "numerator",
        "denominator",
        "margin_note",
        "sensitivity_note",
        "max_phase_lag_deg_tol",
        "max_phase_lag_frequency_tol",
        "compensated_damping_tol",
        "compensated_natural_frequency_tol",
        "oscillatory_damping_tol",
        "real_pole_tol",
        "bandwidth_tol",
        "gain",
    }
    for chapter in ("longitudinal", "lateral"):
        for table, entries in ref[chapter].items():
            for key in entries:
                if key in skip:
                    continue
                expected.add(f"{chapter}.{table}.{key}")
    covered = {r for r in rows}
    # transfer-function entries are tables of gain and zeros
    covered |= {r.rsplit(".", 1)[0] for r in rows if ".transfer_functions." in r}
    missing = sorted(e for e in expected if e not in covered)
    assert not missing, f"published values without a comparison: {missing}"


def test_gains_are_compared(rows):
    for gid in (
        "longitudinal.lqr.gain",
        "longitudinal.kalman.gain",
        "lateral.lqr.gain",
        "lateral.kalman.gain",
    ):
        assert gid in rows


@pytest.mark.parametrize("cid", sorted(EXPECTED_NOT_MATCH))
def test_known_exceptions(rows, cid):
    row = rows[cid]
    assert row.verdict == EXPECTED_NOT_MATCH[cid], row
    assert row.note, "every non-match carries an explanation"


def test_everything_else_matches(rows):
    bad = {
        k: (r.published, r.computed)
        for k, r in rows.items()
        if k not in EXPECTED_NOT_MATCH and r.verdict != "match"
    }
    assert not bad
