"""The compiled pieces every lateral controller shares against their plain-Python
references (chapters 4.8 and 5.3): the spline lookup, the Kalman correct/predict pair
and the control law."""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist.controllers import lateral as L
from unicyclist.controllers import reference as ref
from unicyclist.design import schedule as S
from unicyclist.design.spec import thesis_spec
from unicyclist.params import preset

P = preset("thesis")
SPEC = thesis_spec()


@pytest.fixture(scope="module", params=["filter", "predictor"])
def schedule(request):
    return S.build_schedule(P, SPEC, lo=0.5, hi=20.0, points=12, form=request.param, check=False)


def _constants(sched: S.GainSchedule | None, gains: S.ScheduledGains | None) -> np.ndarray:
    class _Plant:
        kind = "linear"
        state_names = ("phi_dot", "phi", "psi_dot", "eta_dot", "psi")
        input_names = ("Gamma_t", "F")
        wheel_speed = 2.0

    form = sched.kalman_form if sched is not None else gains.kalman_form  # type: ignore[union-attr]
    _, parts = L.lateral_header(
        _Plant(),
        "test",
        heading_gain=-0.3,
        kalman_form=form,
        gains=gains,
        schedule=sched,
        longitudinal=None,
    )
    return np.ascontiguousarray(np.concatenate(parts))


def test_spline_lookup_matches_the_schedule(schedule):
    """gains_at evaluates the schedule's own spline, and holds the end values outside."""
    c = _constants(schedule, None)
    out = np.empty(L.NG)
    lo, hi = schedule.domain
    for w in np.concatenate([np.geomspace(lo, hi, 37), [0.1 * lo, 3.0 * hi]]):
        L.gains_at(c, float(w), out)
        expect = L.gain_vector(ref.clamped_lookup(schedule, float(w)))
        np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-14)


def test_fixed_gains_are_the_design(schedule):
    g = S.ScheduledGains.from_design(S.design_point(P, 3.0, SPEC, form=schedule.kalman_form))
    c = _constants(None, g)
    out = np.empty(L.NG)
    L.gains_at(c, 17.0, out)  # any speed: fixed
    np.testing.assert_array_equal(out, L.gain_vector(g))


def test_kalman_pair_and_control_law_match_the_reference(schedule):
    rng = np.random.default_rng(7)
    c = _constants(schedule, None)
    g = np.empty(L.NG)
    for _ in range(20):
        w = float(rng.uniform(*schedule.domain))
        L.gains_at(c, w, g)
        gains = schedule(w)
        xp = rng.normal(size=3)
        y = rng.normal(size=3)
        psi_c, psi = rng.normal(size=2)
        inn, xh = np.empty(3), np.empty(3)
        L.kalman_correct(c, g, xp.copy(), y, inn, xh)
        xh_ref, inn_ref = ref.kalman_correct(xp, y, gains)
        np.testing.assert_allclose(xh, xh_ref, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(inn, inn_ref, rtol=0, atol=0)
        u = L.lqg_command(c, g, xh, psi_c, psi)
        assert u == pytest.approx(ref.lqg_command(gains, xh_ref, -0.3, psi_c, psi), rel=1e-11)
        xn = np.empty(3)
        L.kalman_predict(c, g, xh, inn, u, xn)
        np.testing.assert_allclose(
            xn, ref.kalman_predict(gains, xh_ref, u, inn_ref), rtol=1e-10, atol=1e-12
        )
