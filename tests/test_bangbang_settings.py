"""Bang-bang actuator block settings (6.4, 6.5): every rule at its edge, and the limit
cycle prediction of 6.6.1 against hand-computed values."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from unicyclist.design.bangbang import (
    MODES,
    QUANTISATIONS,
    BangBangSettings,
    predict_limit_cycle,
    yaw_inertia,
)
from unicyclist.errors import DesignError, DesignTypeError

NOT_NUMBERS = (True, False, "1.0", None, [1.0])


@pytest.mark.parametrize("name", ["amplitude", "hold_interval", "sample_period"])
def test_positive_times_and_amplitude(name):
    for bad in (*NOT_NUMBERS, math.nan, math.inf, -math.inf):
        with pytest.raises(DesignError, match=rf"bang-bang {name} = .* must be a finite number"):
            BangBangSettings(**{name: bad})
    for bad in (0.0, -0.01, 0):
        with pytest.raises(DesignError, match=rf"bang-bang {name} = .* must be positive"):
            BangBangSettings(**{name: bad})


def test_integer_settings_are_taken():
    s = BangBangSettings(amplitude=2, hold_interval=2, sample_period=1, saturation=3)
    assert s.samples_per_interval == 2


def test_saturation():
    for bad in (True, "3", None):
        with pytest.raises(DesignTypeError, match=r"bang-bang saturation = .* must be a number"):
            BangBangSettings(saturation=bad)
    for bad in (0.0, -1.0, math.nan, -math.inf):
        with pytest.raises(DesignError, match=r"saturation = .* N m must be positive"):
            BangBangSettings(saturation=bad)
    # the amplitude must stay strictly below it
    with pytest.raises(DesignError, match=r"Gamma_f = 2 N m is at or above .* torque 2 N m"):
        BangBangSettings(amplitude=2.0, saturation=2.0)
    with pytest.raises(DesignError, match=r"Gamma_f = 3 N m is at or above .* torque 2 N m"):
        BangBangSettings(amplitude=3.0, saturation=2.0)
    assert BangBangSettings(amplitude=1.999, saturation=2.0).saturation == 2.0
    assert BangBangSettings(saturation=1.5).saturation == 1.5
    assert BangBangSettings().saturation == math.inf


def test_hold_interval_whole_samples():
    # a whole multiple of T to within 1e-9 relative (of the ratio), at least two samples
    assert BangBangSettings(hold_interval=0.05 * (1 + 1e-11)).samples_per_interval == 5
    with pytest.raises(
        DesignError,
        match=r"Delta t_c = 0\.05 s is not a whole multiple .*"
        r"T = 0\.01 s \(ratio 5\)",
    ):
        BangBangSettings(hold_interval=0.05 * (1 + 1e-8))
    with pytest.raises(DesignError, match=r"not a whole multiple .* \(ratio 5\.5\)"):
        BangBangSettings(hold_interval=0.055)
    with pytest.raises(DesignError, match=r"not a whole multiple .* \(ratio 4\.5\)"):
        BangBangSettings(hold_interval=0.045)
    # the allowance is relative to the ratio once it exceeds 1: 10 s of 1 ms samples,
    # off by 4e-6 samples (allowed: 1e-5) and by 4e-5 (not)
    assert (
        BangBangSettings(hold_interval=10.0 + 4e-9, sample_period=0.001).samples_per_interval
        == 10000
    )
    with pytest.raises(DesignError, match="not a whole multiple"):
        BangBangSettings(hold_interval=10.0 + 4e-8, sample_period=0.001)
    for hold in (0.01, 0.015 - 0.005):
        with pytest.raises(DesignError, match=r"Delta t_c = 0\.01 s must span at least two"):
            BangBangSettings(hold_interval=hold)
    assert BangBangSettings(hold_interval=0.02).samples_per_interval == 2
    assert BangBangSettings(hold_interval=0.07).samples_per_interval == 7
    assert BangBangSettings(hold_interval=0.5, sample_period=0.25).samples_per_interval == 2


def test_choices():
    for q in QUANTISATIONS:
        assert BangBangSettings(quantisation=q).quantisation == q
    assert set(QUANTISATIONS) == {"nearest", "carry", "ceil"}
    with pytest.raises(DesignError, match=r"quantisation = 'floor' must be one of"):
        BangBangSettings(quantisation="floor")
    for m in MODES:
        assert BangBangSettings(mode=m).mode == m
    assert set(MODES) == {"thesis", "settle"}
    with pytest.raises(DesignError, match=r"bang-bang mode = 'fast' must be one of"):
        BangBangSettings(mode="fast")


def test_breakaway_margin_and_motor_lag():
    for bad in (*NOT_NUMBERS, math.nan, math.inf, 0.999, 0.0, -2.0):
        with pytest.raises(
            DesignError, match=r"breakaway_margin = .* must be a finite number >= 1"
        ):
            BangBangSettings(breakaway_margin=bad)
    for ok in (1.0, 1, 1.5, 100.0):
        assert BangBangSettings(breakaway_margin=ok).breakaway_margin == ok
    for bad in (*NOT_NUMBERS, math.nan, math.inf, -1e-6):
        with pytest.raises(DesignError, match=r"motor_lag = .* s must be finite and >= 0"):
            BangBangSettings(motor_lag=bad)
    for ok in (0.0, 0, 0.00924, 5.0):
        assert BangBangSettings(motor_lag=ok).motor_lag == ok


def test_estimator_gain():
    for bad in (*NOT_NUMBERS, math.nan, 0.0, -0.1, 1.0 + 1e-12, 2.0, math.inf):
        with pytest.raises(DesignError, match=r"estimator_gain = .* must be in \(0, 1\]"):
            BangBangSettings(estimator_gain=bad)
    for ok in (1.0, 1, 1e-9, 0.5):
        assert BangBangSettings(estimator_gain=ok).estimator_gain == ok


@pytest.mark.parametrize("name", ["rate_threshold", "initial_estimate"])
def test_non_negative_estimator_settings(name):
    for bad in (*NOT_NUMBERS, math.nan, math.inf):
        with pytest.raises(DesignError, match=rf"bang-bang {name} = .* must be a finite number"):
            BangBangSettings(**{name: bad})
    for bad in (-1e-9, -1.0):
        with pytest.raises(DesignError, match=rf"bang-bang {name} = .* must be zero or positive"):
            BangBangSettings(**{name: bad})
    for ok in (0.0, 0, 0.3):
        assert getattr(BangBangSettings(**{name: ok}), name) == ok


def test_max_estimate():
    assert BangBangSettings().max_estimate is None
    for bad in (True, "2", math.nan, math.inf, 0.0, -1.0):
        with pytest.raises(
            DesignError, match=r"max_estimate = .* N m must be positive \(or None\)"
        ):
            BangBangSettings(max_estimate=bad)
    assert BangBangSettings(max_estimate=2).max_estimate == 2
    # the initial estimate may reach the bound, not exceed it
    assert BangBangSettings(initial_estimate=2.0, max_estimate=2.0).initial_estimate == 2.0
    with pytest.raises(DesignError, match=r"initial_estimate = 2\.5 N m exceeds max_estimate = 2"):
        BangBangSettings(initial_estimate=2.5, max_estimate=2.0)
    # without a bound any initial estimate is fine
    assert BangBangSettings(initial_estimate=1e3).initial_estimate == 1e3


def test_bound_limit_and_copies():
    p = SimpleNamespace(n_t=4.0, I3_W=0.25, I3_F=0.5)
    s = BangBangSettings(amplitude=1.5)
    assert s.estimate_bound(p) == 6.0  # n_t Gamma_f
    assert s.with_(max_estimate=2.5).estimate_bound(p) == 2.5
    assert type(s.with_(max_estimate=2).estimate_bound(p)) is float
    assert yaw_inertia(p) == 0.75 and type(yaw_inertia(p)) is float
    with pytest.raises(
        DesignError,
        match=r"Gamma_f = 1\.5 N m is at or above the turntable "
        r"motor limit 1\.5 N m",
    ):
        s.check_limit(1.5)
    with pytest.raises(DesignError, match="turntable motor limit 1 N m"):
        s.check_limit(1.0)
    assert s.check_limit(1.5000001) is None
    t = s.with_(mode="settle", motor_lag=0.01)
    assert (t.mode, t.motor_lag, t.amplitude) == ("settle", 0.01, 1.5)
    assert s.mode == "thesis"
    with pytest.raises(DesignError, match="estimator_gain"):
        s.with_(estimator_gain=0.0)
    d = t.to_dict()
    assert d["mode"] == "settle" and d["amplitude"] == 1.5 and d["max_estimate"] is None
    assert BangBangSettings(**d) == t


# ----------------------------------------------------------------------- limit cycle

# numbers exact in binary: I3 = 1, n_t Gamma_f = 4 N m at the frame, T = 0.25 s,
# Delta t_c = 0.5 s
ROBOT = SimpleNamespace(I3_W=0.5, I3_F=0.5, n_t=4.0)
SETTINGS = BangBangSettings(amplitude=1.0, hold_interval=0.5, sample_period=0.25)


def test_limit_cycle_values_by_hand():
    # 6.6.1.1: a + b = 4 x 0.25 / 1 = 1; a - b = F (0.5 - 0.25) / 1 = 0.25 F
    lc = predict_limit_cycle(ROBOT, SETTINGS, 2.0)
    assert lc.rate_after_pulse == 0.75 and lc.rate_before_pulse == 0.25
    assert lc.frequency_thesis == 2.0 and lc.frequency_alternating == 1.0
    assert lc.width == 0.25
    # heading: the rate falls linearly from a to b over 0.25 s: 0.5 (a + b) 0.25 swing
    assert lc.heading_amplitude == 0.5 * 0.5 * 1.0 * 0.25
    assert lc.slides
    # a pulse over the whole interval: no friction phase
    full = predict_limit_cycle(ROBOT, SETTINGS, 2.0, width=0.5)
    assert full.rate_after_pulse == full.rate_before_pulse == 1.0
    assert full.heading_amplitude == 0.0 and full.width == 0.5
    # without friction the rate keeps its value between pulses
    free = predict_limit_cycle(ROBOT, SETTINGS, 0.0)
    assert free.rate_after_pulse == free.rate_before_pulse == 0.5


def test_limit_cycle_sticks_when_friction_stops_the_yaw():
    # b = 0.5 (1 - 0.25 F) reaches zero at F = 4: from there the robot sticks between
    # pulses
    assert not predict_limit_cycle(ROBOT, SETTINGS, 4.0).slides
    assert predict_limit_cycle(ROBOT, SETTINGS, 4.0).rate_before_pulse == 0.0
    assert predict_limit_cycle(ROBOT, SETTINGS, 3.99).slides
    assert not predict_limit_cycle(ROBOT, SETTINGS, 5.0).slides


def test_limit_cycle_bad_input():
    for bad in (-1e-9, -1.0, math.nan, math.inf):
        with pytest.raises(DesignError, match=r"friction = .* N m must be finite and >= 0"):
            predict_limit_cycle(ROBOT, SETTINGS, bad)
    for w in (0.0, -0.25, 0.5 + 1e-9, 1.0):
        with pytest.raises(
            DesignError,
            match=r"pulse width = .* s must be in \(0, Delta t_c "
            r"= 0\.5\] s",
        ):
            predict_limit_cycle(ROBOT, SETTINGS, 1.0, width=w)
    assert predict_limit_cycle(ROBOT, SETTINGS, 1.0, width=1e-6).width == 1e-6


def test_documented_defaults():
    # 6.5: the pulse is stretched by the friction estimate; the estimator refinements
    # (the observer told of the friction, the model's own deceleration subtracted) are on;
    # settle mode: the smallest pulse twice the kinematic friction (stiction is about
    # 1.5 times it, 6.6), no motor lag unless given
    s = BangBangSettings()
    assert s.compensate is True
    assert s.observer_friction is True and s.subtract_model is True
    assert s.breakaway_margin == 2.0 and s.motor_lag == 0.0
    assert s.mode == "thesis" and s.quantisation == "carry"
    assert s.estimator_gain == 0.5 and s.rate_threshold == 0.01
    assert s.initial_estimate == 0.0 and s.max_estimate is None


def test_small_positive_limits_are_fine():
    # below one N m: a small motor's saturation, a small friction bound
    assert BangBangSettings(amplitude=0.3, saturation=0.5).saturation == 0.5
    assert BangBangSettings(max_estimate=0.5).max_estimate == 0.5
    # a hold interval just off one sample is not a whole multiple (rather than too short)
    with pytest.raises(DesignError, match=r"not a whole multiple .* \(ratio 1\)"):
        BangBangSettings(hold_interval=0.01 * (1 + 1.5e-9))
