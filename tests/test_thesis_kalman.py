"""The chapter 5 Kalman polynomials h1-h9 and the reading of 3.12.2 that reproduces them.

Source: thesis 3.12 (eq. 3.12.2 and its dual for the filter weights) and 5.3 (the printed
polynomials h1..h9, transcribed in ``report/data/published.toml``).
"""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist.design import schedule as S
from unicyclist.design.discrete import discrete_kalman, discrete_noise
from unicyclist.errors import DesignError
from unicyclist.report.reference import lookup
from unicyclist.report.sections.chapter5 import THESIS_FIT_GRID, half_unit

REPRODUCED = ("h1", "h2", "h3", "h4", "h5", "h7", "h8", "h9")


@pytest.fixture(scope="module")
def literal_fits(thesis, spec):
    orders = {k: len(lookup(f"schedule.{k}")) - 1 for k in (*REPRODUCED, "h6")}
    return S.fit_polynomials(
        thesis, THESIS_FIT_GRID, spec, form="filter", noise="thesis-literal", orders=orders
    )


@pytest.mark.parametrize("name", REPRODUCED)
def test_printed_kalman_polynomials_reproduced(literal_fits, name):
    """5.3: every printed coefficient within one unit of its last printed digit."""
    pub = lookup(f"schedule.{name}")
    fitted = literal_fits[name].coefficients
    for printed, ours in zip(pub, fitted, strict=True):
        assert abs(printed - ours) <= 2 * half_unit(printed), (name, pub, fitted)


def test_h6_is_not_reproduced_but_bracketed(thesis, spec, literal_fits):
    """5.3 prints h6 = -5e-4; the refit constant is -6.5e-4 and the exact gains pass
    through -5e-4 inside the grid (the misprint the report states)."""
    pub = lookup("schedule.h6")[0]
    assert abs(literal_fits["h6"].coefficients[0] - pub) > 2 * half_unit(pub)
    j = S.ELEMENT_NAMES.index("h6")
    exact = [
        S.design_point(thesis, w, spec, noise="thesis-literal").vector()[j] for w in THESIS_FIT_GRID
    ]
    assert min(exact) < pub < max(exact)


def test_dual_reading_does_not_reproduce_the_print(thesis, spec):
    """The project's default reading misses h8 by two orders of magnitude (5.3)."""
    fits = S.fit_polynomials(thesis, THESIS_FIT_GRID, spec, orders={"h8": 2})
    pub = lookup("schedule.h8")
    assert abs(fits["h8"].coefficients[-1] - pub[-1]) > 0.04


def test_literal_reading_correlates_the_sensors(thesis, spec):
    """The broadcast scalar B'XiB = Xi |B|^2 lands on every element of V (issue finding:
    off-diagonal 0.2992 before the final factor T for the thesis robot at 2 rad/s)."""
    d = S.design_point(thesis, 2.0, spec, noise="thesis-literal")
    T = spec.sample_period
    V = np.asarray(spec.lateral.sensor_covariance, float)
    off = d.kalman.noise.sensor / T - V
    assert np.allclose(off, off[0, 1])  # the same scalar everywhere
    assert off[0, 1] == pytest.approx(0.2992, abs=5e-5)
    assert d.kalman.noise.reading == "thesis-literal"
    dual = S.design_point(thesis, 2.0, spec).kalman.noise.sensor / T - V
    assert dual[0, 1] == 0.0 and dual[2, 2] > 0.0  # the dual reading only adds to yaw rate


def test_cross_gains_vanish_at_low_speed_only_with_independent_noise(thesis, spec):
    """Independent physics: roll and yaw decouple as Omega -> 0 (A(1,3), A(3,1) ~ Omega,
    thesis 5.2.1), so with uncorrelated sensor noise the roll/yaw cross gains vanish."""
    j = S.ELEMENT_NAMES.index("h8")
    w = 1e-3
    dual = S.design_point(thesis, w, spec).vector()[j]
    lit = S.design_point(thesis, w, spec, noise="thesis-literal").vector()[j]
    assert abs(dual) < 1e-4
    assert lit == pytest.approx(-0.050, abs=2e-3)


def test_literal_reading_equals_dual_when_the_scalar_is_the_only_term():
    """With one measured state the two readings coincide (C B Xi B' C' = Xi B'B)."""
    B = np.array([[0.0], [3.0]])
    C = np.array([[0.0, 1.0]])
    a = discrete_noise(B, C, 2.0, 0.5, 0.01)
    b = discrete_noise(B, C, 2.0, 0.5, 0.01, noise="thesis-literal")
    assert np.allclose(a.sensor, b.sensor)


def test_literal_reading_refuses_several_inputs():
    with pytest.raises(DesignError, match="single input"):
        discrete_noise(np.eye(2), np.eye(2), np.eye(2), np.eye(2), 0.01, noise="thesis-literal")
    with pytest.raises(DesignError, match="noise reading"):
        discrete_kalman(
            [[0.0, 1.0], [2.0, 0.0]],
            [[0.0], [1.0]],
            np.eye(2),
            1.0,
            np.eye(2),
            0.01,
            noise="literal",  # type: ignore[arg-type]
        )


def test_literal_schedule_records_its_reading(thesis, spec):
    sched = S.build_schedule(thesis, spec, lo=1.0, hi=4.0, points=6, noise="thesis-literal")
    assert sched.kalman_noise == "thesis-literal"
    assert sched.to_table()["kalman_noise"] == "thesis-literal"
    exact = S.design_point(thesis, 2.5, spec, noise="thesis-literal").kalman.gain
    assert np.allclose(sched(2.5).kalman_gain, exact, rtol=1e-3, atol=1e-6)


def test_report_verdicts_for_the_kalman_rows(thesis, spec, tmp_path):
    """The chapter 5 comparisons judge h1..h9 on the thesis-literal reading (5.3)."""
    from unicyclist.report.build import ReportContext
    from unicyclist.report.sections import chapter5

    ctx = ReportContext(params=thesis, spec=spec, out_dir=tmp_path)
    rows = {c.id: c for c in chapter5.comparisons(ctx) if c.id.startswith("schedule.h")}
    assert len(rows) == 18
    for k in REPRODUCED:
        assert rows[f"schedule.{k}"].verdict == "match", rows[f"schedule.{k}"]
        assert rows[f"schedule.{k}.values"].verdict == "match", rows[f"schedule.{k}.values"]
    for cid in ("schedule.h6", "schedule.h6.values"):
        assert rows[cid].verdict == "misprint"
        assert "7.5 rad/s" in rows["schedule.h6"].note
