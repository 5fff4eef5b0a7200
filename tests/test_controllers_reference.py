"""The plain-Python references of :mod:`unicyclist.controllers.reference` on cases worked
by hand: the settle-mode pulse of chapter 6 (level, width and carried residual of an
impulse, at most N samples at no more than the amplitude, at least the breakaway
amplitude) and the start of the scheduled controller of 5.3 from a zero estimate."""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist.controllers.bangbang import BangBangController
from unicyclist.controllers.reference import BangBangReference, ScheduledController
from unicyclist.design import schedule as S
from unicyclist.design.bangbang import BangBangSettings
from unicyclist.design.spec import thesis_spec
from unicyclist.params import preset

P = preset("thesis")
SPEC = thesis_spec()


def _settle(**kw) -> BangBangReference:
    s = BangBangSettings(mode="settle", amplitude=1.0, sample_period=0.01, hold_interval=0.05, **kw)
    return BangBangReference(BangBangController.fixed(P, SPEC, s))


@pytest.mark.parametrize(
    ("imp", "expect"),
    [
        # 0.023 N m s: ceil(2.3) = 3 samples at 0.023 / 0.03 N m, nothing left over
        (0.023, (0.023 / 0.03, 3, 0.0)),
        (-0.023, (-0.023 / 0.03, 3, 0.0)),
        # 0.08 N m s needs 8 samples: capped at N = 5 at the full amplitude, the rest
        # 0.03 carried but clipped to half a sample at that amplitude, 0.005
        (0.08, (1.0, 5, 0.005)),
        (0.004, (0.4, 1, 0.0)),  # under one sample: one sample at 0.4 N m
    ],
)
def test_settle_pulse_hand_computed(imp, expect):
    ref = _settle()
    ref.friction = 0.0  # no breakaway floor
    lev, n, res = ref._settle_pulse(imp)
    assert (lev, n, res) == pytest.approx(expect, rel=1e-12, abs=1e-15)


def test_settle_pulse_at_least_the_breakaway_amplitude():
    """With the floor above the amplitude the impulse asks for, the pulse is raised to
    the floor and its width rounded to the nearest: 0.006 N m s at a floor of 0.9 N m is
    floor(0.006 / 0.009 + 0.5) = 1 sample, residual 0.006 - 0.009 = -0.003 (within half
    a sample, 0.0045)."""
    ref = _settle(breakaway_margin=1.0)
    ref.friction = 0.9 * P.n_t  # floor = margin * F / n_t = 0.9 N m (motor)
    lev, n, res = ref._settle_pulse(0.006)
    assert (lev, n, res) == pytest.approx((0.9, 1, -0.003), rel=1e-12)
    ref.friction = 0.0
    ref.breakaway = 0.5  # the floor learnt from stuck pulses
    lev, n, res = ref._settle_pulse(-0.002)  # 0.2 N m asked: 0.5 N m for 0 samples
    assert (lev, n, res) == pytest.approx((-0.5, 0, -0.002), rel=1e-12)


def test_scheduled_controller_starts_from_a_zero_estimate():
    pt = S.design_point(P, 2.0, SPEC)
    fresh = ScheduledController(ScheduledController.fixed(pt), SPEC.lateral.heading_gain)
    reset = ScheduledController(ScheduledController.fixed(pt), SPEC.lateral.heading_gain)
    reset.reset()
    y = [0.01, 0.02, -0.03]
    assert fresh.step(2.0, y, 0.1, 0.3) == reset.step(2.0, y, 0.1, 0.3)
    np.testing.assert_array_equal(fresh.x_pred, reset.x_pred)
    np.testing.assert_array_equal(fresh.x_hat, reset.x_hat)
    # x_hat[0|0] = 0 + M y in filter form (5.3)
    g = S.ScheduledGains.from_design(pt)
    np.testing.assert_allclose(fresh.x_hat, g.kalman_gain @ np.array(y), rtol=1e-13)


def test_scheduled_controller_estimates_before_and_after_reset():
    pt = S.design_point(P, 2.0, SPEC)
    c = ScheduledController(ScheduledController.fixed(pt), SPEC.lateral.heading_gain)
    np.testing.assert_array_equal(c.x_pred, np.zeros(3))
    np.testing.assert_array_equal(c.x_hat, np.zeros(3))
    c.reset([0.1, -0.2, 0.3])
    np.testing.assert_array_equal(c.x_pred, [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(c.x_hat, [0.1, -0.2, 0.3])


def test_bang_bang_reference_without_a_measured_wheel_speed_looks_up_zero():
    # chapter 5 gains in a chapter 6 loop: without Omega among the measurements, the
    # reference reads the schedule at 0 rad/s (its lowest knot here, 0.5 rad/s), as the
    # compiled step does on a plant whose wheel speed is total; 1 rad/s would be another design
    sch = S.build_schedule(P, SPEC, lo=0.5, hi=8.0, points=12, check=False)
    ctrl = BangBangController.scheduled(P, SPEC, sch)
    refs = [BangBangReference(ctrl) for _ in range(3)]
    out = [[], [], []]
    for k in range(40):
        t = 0.01 * k
        y = {"phi_dot": 0.02 * np.sin(5 * t), "phi": 0.01, "psi_dot": 0.05 - 0.1 * t, "psi": 0.02}
        for r, o, extra in zip(refs, out, ({}, {"Omega": 0.0}, {"Omega": 1.0}), strict=True):
            o.append((r.step(t, dict(y, **extra), 0.3), *r.x_pred))
    assert out[0] == out[1]
    assert out[0] != out[2]
