"""The bang-bang actuator block of chapter 6: settings, friction estimator, compiled step
against the Python reference, limit-cycle prediction."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist.controllers import bangbang as bb
from unicyclist.controllers.bangbang import BangBangController
from unicyclist.controllers.reference import BangBangReference
from unicyclist.design.bangbang import (
    BangBangSettings,
    predict_limit_cycle,
    yaw_inertia,
)
from unicyclist.design.schedule import build_schedule, lateral_discrete_model
from unicyclist.errors import DesignError
from unicyclist.verify.reference import lookup

from .strategies import robots

NAMES = ("phi_dot", "phi", "psi_dot", "eta_dot", "psi")


def fake_plant(names=NAMES, wheel_speed=2.0, kind="linear"):
    """Just what binding needs: names, kind, operating wheel speed."""
    return SimpleNamespace(
        state_names=names, input_names=("Gamma_t", "F"), kind=kind, wheel_speed=wheel_speed
    )


class Kernel:
    """The compiled kernel driven sample by sample from Python."""

    def __init__(self, ctrl: BangBangController, plant=None) -> None:
        self.plant = plant or fake_plant()
        self.c = ctrl.constants(self.plant)
        self.z = ctrl.initial_state()
        self.u = np.zeros(len(self.plant.input_names))
        self.T = ctrl.settings.sample_period

    def step(self, t: float, y: dict[str, float], psi_c: float) -> float:
        yy = np.array([y.get(n, 0.0) for n in self.plant.state_names])
        bb.bang_bang_kernel(t, self.z, yy, np.array([psi_c]), self.c, self.u)
        return float(self.u[0])

    @property
    def friction(self) -> float:
        return float(self.z[bb.Z_F])


# ----------------------------------------------------------------------- settings


def test_defaults_are_the_published_values():
    """6.6: T = 0.01 s, Delta t_c = 0.05 s, Gamma_f = 1 N m; F_lc = 1 / Delta t_c = 20 Hz."""
    s = BangBangSettings()
    assert s.sample_period == lookup("bang_bang.sample_period")
    assert s.hold_interval == lookup("bang_bang.hold_interval")
    assert s.amplitude == lookup("bang_bang.torque_amplitude")
    assert s.samples_per_interval == 5
    BangBangSettings(hold_interval=lookup("bang_bang.hold_interval_also_fine"))
    p = SimpleNamespace(I3_W=0.02, I3_F=0.36, n_t=36.0)
    lc = predict_limit_cycle(p, s, 0.5)  # type: ignore[arg-type]
    assert lc.frequency_thesis == pytest.approx(lookup("bang_bang.limit_cycle_frequency"))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"hold_interval": 0.055}, "not a whole multiple"),
        ({"hold_interval": 0.01}, "at least two"),
        ({"amplitude": 2.0, "saturation": 2.0}, "at or above the motor saturation"),
        ({"amplitude": 0.0}, "amplitude = 0.0 must be positive"),
        ({"amplitude": -1.0}, "must be positive"),
        ({"sample_period": 0.0}, "sample_period"),
        ({"hold_interval": float("nan")}, "finite"),
        ({"saturation": -1.0}, "saturation"),
        ({"quantisation": "floor"}, "quantisation"),
        ({"estimator_gain": 0.0}, "estimator_gain"),
        ({"estimator_gain": 1.5}, "estimator_gain"),
        ({"rate_threshold": -0.1}, "rate_threshold"),
        ({"max_estimate": 0.0}, "max_estimate"),
        ({"initial_estimate": 3.0, "max_estimate": 2.0}, "exceeds"),
    ],
)
def test_invalid_settings(kw, match):
    with pytest.raises(DesignError, match=match):
        BangBangSettings(**kw)


def test_limit_check_and_bound(thesis):
    s = BangBangSettings()
    with pytest.raises(DesignError, match="turntable motor limit"):
        s.check_limit(0.8)
    s.check_limit(1.5)
    assert s.estimate_bound(thesis) == pytest.approx(thesis.n_t * s.amplitude)
    assert s.with_(max_estimate=3.0).estimate_bound(thesis) == 3.0
    assert yaw_inertia(thesis) == pytest.approx(thesis.I3_W + thesis.I3_F)


def test_binding_needs_the_lateral_states(thesis, spec):
    ctrl = BangBangController.fixed(thesis, spec)
    from unicyclist.errors import SimulationError

    with pytest.raises(SimulationError, match="'psi'"):
        ctrl.constants(fake_plant(names=("phi_dot", "phi", "psi_dot")))


# ----------------------------------------------------------------------- estimator


def _controller(thesis, spec, **kw):
    return BangBangController.fixed(thesis, spec, BangBangSettings(**kw))


def _drive(k, T, w_of_t, n, psi_c=0.0):
    """Feed measured yaw rates w(t) (other states zero); return the applied torques."""
    us = []
    for i in range(n):
        t = i * T
        us.append(k.step(t, {"psi_dot": w_of_t(t)}, psi_c))
    return np.array(us)


def test_estimate_is_exact_for_linear_decay(thesis, spec):
    """Closed form: with the yaw rate falling at F / I3 while the torque is zero, one
    interval's measurement is F (estimator gain 1, 6.5)."""
    F = 0.7
    I3 = yaw_inertia(thesis)
    c = _controller(thesis, spec, estimator_gain=1.0, compensate=False, subtract_model=False)
    k = Kernel(c)
    us = _drive(k, 0.01, lambda t: 0.8 - F / I3 * t, 6)
    assert np.count_nonzero(us[:5]) < 4  # a zero-torque part exists
    assert k.friction == pytest.approx(F, rel=1e-9)


def test_estimator_smoothing(thesis, spec):
    """Gain g: after each interval the estimate moves the fraction g to the measurement."""
    F = 0.4
    I3 = yaw_inertia(thesis)
    k = Kernel(
        _controller(thesis, spec, estimator_gain=0.25, compensate=False, subtract_model=False)
    )
    _drive(k, 0.01, lambda t: 2.0 - F / I3 * t, 11)  # two intervals finished
    assert k.friction == pytest.approx(F * (1 - 0.75**2), rel=1e-9)


def test_stuck_interval_keeps_the_estimate(thesis, spec):
    k = Kernel(_controller(thesis, spec, initial_estimate=0.3))
    _drive(k, 0.01, lambda t: 0.0, 30)
    assert k.friction == 0.3
    assert np.all(np.isfinite(k.z))


def test_stop_gives_a_lower_bound(thesis, spec):
    """The yaw rate reaches zero within the zero-torque part: friction at least
    I3 (w0 - threshold) / (t_stop - t0)."""
    I3 = yaw_inertia(thesis)
    k = Kernel(_controller(thesis, spec, estimator_gain=1.0, compensate=False))
    # 0.5 rad/s, then stuck from t = 0.02 s on
    us = _drive(k, 0.01, lambda t: 0.5 if t < 0.015 else 0.0, 6)
    first_zero = int(np.flatnonzero(us[:5] == 0)[0])
    t0 = first_zero * 0.01
    assert t0 < 0.02
    assert k.friction >= I3 * (0.5 - 0.01) / (0.02 - t0) - 1e-9


def test_no_zero_torque_part_keeps_the_estimate(thesis, spec):
    """A command larger than the pulse can deliver fills the interval: nothing measured."""
    k = Kernel(_controller(thesis, spec, amplitude=0.01, initial_estimate=0.2))
    us = _drive(k, 0.01, lambda t: 0.3 - 5.0 * t, 10, psi_c=-3.0)
    assert np.all(us != 0)
    assert k.friction == 0.2


def test_estimate_is_bounded(thesis, spec):
    k = Kernel(_controller(thesis, spec, estimator_gain=1.0, max_estimate=1.5))
    _drive(k, 0.01, lambda t: 3.0 - 40.0 * t, 6)
    assert k.friction == 1.5
    k = Kernel(_controller(thesis, spec, estimator_gain=1.0))
    _drive(k, 0.01, lambda t: 0.1 + 5.0 * t, 6)  # speeding up unforced: no negative friction
    assert k.friction == 0.0


def test_pulse_width_is_the_impulse_over_the_amplitude(thesis, spec):
    """6.4: Delta t_t = Gamma_c Delta t_c / Gamma_f, rounded to samples, signed by Gamma_c."""
    c = _controller(thesis, spec, quantisation="nearest", amplitude=0.2, compensate=False)
    k = Kernel(c)
    us = _drive(k, 0.01, lambda t: 0.0, 5, psi_c=2.0)
    gc = k.z[bb.Z_GC]
    n = math.floor(abs(gc) * 0.05 / (0.2 * 0.01) + 0.5)
    assert n > 0
    assert np.count_nonzero(us) == min(n, 5)
    assert np.all(us[:n] == pytest.approx(np.sign(gc) * 0.2))
    assert np.all(us[n:] == 0)


def test_carry_delivers_the_impulse_on_average(thesis, spec):
    """With the residual carried, the delivered impulse tracks the commanded one to
    within half a sample's pulse."""
    k = Kernel(_controller(thesis, spec, compensate=False))
    total, asked = 0.0, 0.0
    for i in range(200):
        total += 0.01 * k.step(i * 0.01, {"psi": 0.3}, 0.0)
        if i % 5 == 0:
            asked += k.z[bb.Z_GC] * 0.05  # the command of the interval just started
    assert abs(total - asked) <= 0.5 * 1.0 * 0.01 + 1e-12


# ----------------------------------------------------------------------- compiled vs reference


def _assert_same_state(k: Kernel, ref: BangBangReference) -> None:
    """The compiled step's state vector (:data:`bb.STATE_NAMES`) holds what the reference
    keeps as attributes: estimate, pulse, phase, residual, segment length, motor lag,
    breakaway floor, rest flag."""
    z = k.z
    np.testing.assert_allclose(z[bb.Z_XP : bb.Z_XP + 3], ref.x_pred, rtol=1e-9, atol=1e-9)
    assert z[bb.Z_GC] == pytest.approx(ref.gamma_c, rel=1e-9, abs=1e-12)
    assert z[bb.Z_LEVEL] == pytest.approx(ref.level, rel=1e-9, abs=1e-15)
    assert (z[bb.Z_NP], z[bb.Z_PH], z[bb.Z_SN]) == (ref.width, ref.phase, len(ref.segment))
    assert z[bb.Z_RES] == pytest.approx(ref.residual, rel=1e-9, abs=1e-12)
    assert z[bb.Z_UL] == pytest.approx(ref.lag_torque, rel=1e-9, abs=1e-12)
    assert z[bb.Z_UIMP] == pytest.approx(ref.lag_impulse, rel=1e-9, abs=1e-12)
    assert z[bb.Z_BRK] == pytest.approx(ref.breakaway, rel=1e-9, abs=1e-12)
    assert z[bb.Z_REST] == (1.0 if ref.from_rest else 0.0)


def _closed_loop(
    ctrl,
    p,
    n,
    friction,
    noise,
    seed,
    wheel_speed=2.0,
    stiction=None,
    refs=None,
    step=0.5,
    clock=0.0,
):
    """Run kernel and reference side by side on a sampled lateral model with Coulomb
    yaw friction (applied per sample); returns both torque and estimate histories, and
    checks that both keep the same state. With ``stiction`` (N m), a robot at rest stays
    at rest while the turntable's reaction ``n_t |Gamma_t|`` is at most that level;
    ``refs`` collects the reference object; ``step`` is the heading step 0.1 s into the
    run, rad; ``clock`` the time of the first sample, s."""
    T = ctrl.settings.sample_period
    d = lateral_discrete_model(p, wheel_speed, T)
    I3 = yaw_inertia(p)
    rng = np.random.default_rng(seed)
    x = np.zeros(5)
    x[1] = 0.02
    k = Kernel(ctrl, fake_plant(names=(*NAMES, "Omega"), wheel_speed=0.0, kind="thesis"))
    ref = BangBangReference(ctrl)
    if refs is not None:
        refs.append(ref)
    out = []
    for i in range(n):
        t = clock + i * T
        y = {nm: x[j] + noise * rng.standard_normal() for j, nm in enumerate(NAMES)}
        y["Omega"] = wheel_speed
        psi_c = step if i * T > 0.1 else 0.0
        u1 = k.step(t, y, psi_c)
        u2 = ref.step(t, y, psi_c)
        out.append((u1, u2, k.friction, ref.friction))
        _assert_same_state(k, ref)
        stuck = x[2] == 0.0
        x = d.Phi @ x + d.Gamma[:, 0] * u1
        if stiction is not None and stuck and p.n_t * abs(u1) <= stiction:
            x[2] = 0.0  # held by static friction
            continue
        # Coulomb friction over the sample: decelerate, stop at zero (stick)
        dw = friction / I3 * T
        x[2] = 0.0 if abs(x[2]) <= dw else x[2] - math.copysign(dw, x[2])
    return np.array(out)


@pytest.mark.parametrize("quant", ["carry", "nearest", "ceil"])
@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_compiled_matches_reference(thesis, spec, quant, form):
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(quantisation=quant)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec, form=form))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    h = _closed_loop(ctrl, thesis, 400, friction=0.5, noise=1e-3, seed=1)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    assert np.count_nonzero(h[:, 0]) > 5
    if quant != "nearest":
        assert h[-1, 2] > 0.2  # the friction was seen


def test_scheduled_matches_reference_and_fixed(thesis, spec):
    sch = build_schedule(thesis, spec, lo=0.5, hi=8.0, points=12, check=False)
    ctrl = BangBangController.scheduled(thesis, spec, sch)
    h = _closed_loop(ctrl, thesis, 300, friction=0.3, noise=0.0, seed=2, wheel_speed=3.0)
    np.testing.assert_allclose(h[:, 0], h[:, 1], atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], atol=1e-9)
    # at a knot, the scheduled gains are the fixed design's
    fixed = BangBangController.fixed(thesis, spec, wheel_speed=float(sch.knots[5]))
    hf = _closed_loop(fixed, thesis, 300, 0.3, 0.0, 2, wheel_speed=float(sch.knots[5]))
    hs = _closed_loop(ctrl, thesis, 300, 0.3, 0.0, 2, wheel_speed=float(sch.knots[5]))
    np.testing.assert_allclose(hs[:, 0], hf[:, 0], atol=1e-9)


@settings(max_examples=8)
@given(robots())
def test_compiled_matches_reference_random_robots(p):
    from unicyclist.design.spec import thesis_spec

    spec = thesis_spec()
    try:
        ctrl = BangBangController.fixed(p, spec)
    except DesignError:
        return  # a robot the lateral weights cannot stabilise: nothing to compare
    h = _closed_loop(ctrl, p, 150, friction=0.05 * p.n_t, noise=1e-3, seed=3)
    np.testing.assert_allclose(h[:, 0], h[:, 1], atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)


@settings(max_examples=10)
@given(robots())
def test_friction_enters_like_the_turntable_torque(p):
    """The observer feeds friction as motor torque F / n_t: valid because in A.14 both
    act on the reduced lateral states as yaw torques on wheel and frame."""
    from unicyclist import linear

    s = linear.lateral_heading(p, 2.0)
    B = np.asarray(s.B)
    idx = [list(s.state_labels).index(n) for n in ("phi_dot", "phi", "psi_dot")]
    np.testing.assert_allclose(B[idx, 0], p.n_t * B[idx, 1], rtol=1e-12, atol=1e-12)
    assert B[idx[2], 1] == pytest.approx(1.0 / yaw_inertia(p))


# ----------------------------------------------------------------------- limit cycle


def test_limit_cycle_impulse_balance(thesis):
    """6.6.1.1 with psi_dot_2 = -psi_dot_1: a + b = n_t Gamma_f width / I3 and
    a - b = F (Delta t_c - width) / I3."""
    s = BangBangSettings()
    I3 = yaw_inertia(thesis)
    lc = predict_limit_cycle(thesis, s, 0.5)
    assert lc.rate_after_pulse + lc.rate_before_pulse == pytest.approx(36.0 * 0.01 / I3)
    assert lc.rate_after_pulse - lc.rate_before_pulse == pytest.approx(0.5 * 0.04 / I3)
    assert lc.frequency_thesis == pytest.approx(20.0)
    assert lc.frequency_alternating == pytest.approx(10.0)
    # thesis's form: psi_dot_1c = (Gamma_t Delta t_t - F Delta t_c) / (2 I3), to O(width)
    thesis_form = (36.0 * 0.01 - 0.5 * 0.05) / (2 * I3)
    assert lc.rate_before_pulse == pytest.approx(thesis_form, rel=0.05)
    assert lc.slides
    assert not predict_limit_cycle(thesis, s, 20.0).slides
    with pytest.raises(DesignError, match="friction"):
        predict_limit_cycle(thesis, s, -1.0)
    with pytest.raises(DesignError, match="pulse width"):
        predict_limit_cycle(thesis, s, 0.1, width=0.2)


@given(st.floats(0.0, 5.0), st.sampled_from([0.02, 0.05, 0.1, 0.2]))
def test_limit_cycle_heading_swing_grows_with_the_pulse(F, dtc):
    p = SimpleNamespace(I3_W=0.02, I3_F=0.36, n_t=36.0)
    lo = predict_limit_cycle(p, BangBangSettings(hold_interval=dtc, amplitude=0.5), F)  # type: ignore[arg-type]
    hi = predict_limit_cycle(p, BangBangSettings(hold_interval=dtc, amplitude=1.0), F)  # type: ignore[arg-type]
    assert hi.heading_amplitude > lo.heading_amplitude > 0


@pytest.mark.parametrize("lag", [0.0, 0.00924])
def test_compiled_matches_reference_settle_mode(thesis, spec, lag):
    """The amplitude-modulated mode: the compiled step and the plain-Python reference
    agree sample by sample (pulse levels, widths, the lag-corrected friction estimate)."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode="settle", motor_lag=lag)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    h = _closed_loop(ctrl, thesis, 400, friction=0.5, noise=1e-3, seed=1)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    levels = np.unique(np.round(np.abs(h[:, 0][h[:, 0] != 0]), 9))
    assert levels.size > 3  # the amplitude varies: not the fixed thesis level
    assert np.all(np.abs(h[:, 0]) <= s.amplitude)
    assert h[-1, 2] > 0.2  # the friction was seen


@pytest.mark.parametrize("mode", ["settle", "thesis"])
@pytest.mark.parametrize(
    ("friction", "stiction", "noise", "seed"),
    [(0.5, 0.75, 1e-3, 4), (0.5, 4.0, 1e-3, 5), (2.0, 3.0, 3e-3, 6), (1.0, 9.0, 0.0, 7)],
)
def test_compiled_matches_reference_through_stick_slip(
    thesis, spec, mode, friction, stiction, noise, seed
):
    """With static friction above the kinematic level, pulses from rest are left stuck and
    the robot breaks away only on larger ones: the compiled step and the reference still
    agree sample by sample through every stick, breakaway and stop."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, motor_lag=0.00924 if seed % 2 else 0.0)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    refs: list[BangBangReference] = []
    h = _closed_loop(
        ctrl, thesis, 600, friction=friction, noise=noise, seed=seed, stiction=stiction, refs=refs
    )
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    assert np.count_nonzero(h[:, 0]) > 5
    if mode == "settle" and stiction >= 4.0:
        assert refs[0].breakaway > 0.0  # a pulse from rest was left stuck: the floor rose


@pytest.mark.parametrize("mode", ["settle", "thesis"])
@pytest.mark.parametrize("compensate", [True, False])
def test_compiled_matches_reference_exact_rest(thesis, spec, mode, compensate):
    """Noise-free rates that are exactly zero while the robot sticks, a zero rate
    threshold, and (without friction compensation) intervals whose impulse is exactly
    zero: compiled step and reference agree at these edges too."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, rate_threshold=0.0, compensate=compensate)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    h = _closed_loop(ctrl, thesis, 500, friction=1.0, noise=0.0, seed=9, stiction=6.0)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    # at rest with nothing to correct, the impulse is exactly zero: no pulse in either
    k, ref = Kernel(ctrl), BangBangReference(ctrl)
    y = {nm: 0.0 for nm in NAMES}
    for i in range(3 * s.samples_per_interval):
        assert k.step(i * s.sample_period, y, 0.0) == ref.step(i * s.sample_period, y, 0.0)
    assert ref.width == 0 and ref.level == 0.0


@pytest.mark.parametrize(
    ("mode", "quant"), [("settle", "carry"), ("thesis", "carry"), ("thesis", "ceil")]
)
def test_compiled_matches_reference_saturated_pulses(thesis, spec, mode, quant):
    """A pulse level other than 1 N m (0.25) and a heading step large enough that pulses fill
    whole hold intervals (the carried residual then clipped at half a sample's impulse):
    compiled step and reference agree, and the clip holds."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, quantisation=quant, amplitude=0.25)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    refs: list[BangBangReference] = []
    h = _closed_loop(
        ctrl, thesis, 400, friction=1.0, noise=1e-3, seed=8, stiction=2.0, refs=refs, step=8.0
    )
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(h[:, 0])) == pytest.approx(0.25)
    full = np.convolve(np.abs(h[:, 0]) > 0, np.ones(s.samples_per_interval), "valid")
    assert np.max(full) == s.samples_per_interval  # some interval was all pulse
    assert abs(refs[0].residual) <= 0.5 * 0.25 * s.sample_period + 1e-15


def test_settle_pulse_delivers_the_impulse(thesis, spec):
    """Settle mode, no friction: each interval delivers the linear command's impulse
    Gamma_c Delta t_c exactly (carry residual zero), in the fewest samples at no more
    than the amplitude."""
    k = Kernel(_controller(thesis, spec, mode="settle", compensate=False))
    for i in range(100):
        u = k.step(i * 0.01, {"psi": 0.3, "psi_dot": 0.5}, 0.0)  # moving: never stuck
        if i % 5 == 0:
            gc = k.z[bb.Z_GC]
            n = int(k.z[bb.Z_NP])
            assert n == math.ceil(abs(gc) * 0.05 / (1.0 * 0.01))
            assert k.z[bb.Z_LEVEL] * n * 0.01 == pytest.approx(gc * 0.05, rel=1e-12, abs=1e-15)
            assert abs(u) <= 1.0


@pytest.mark.parametrize("mode", ["thesis", "settle"])
@pytest.mark.parametrize("clock", [-5.0, 3600.0])
def test_compiled_matches_reference_on_any_clock(thesis, spec, mode, clock):
    """The step reads the sample time: a clock that starts before zero (a run timed from
    its heading step) or an hour into a ride gives the same pulses and estimates as the
    reference, whose segment times are counted from each segment's first point (6.5)."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    h = _closed_loop(ctrl, thesis, 500, friction=0.5, noise=1e-3, seed=11, clock=clock)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    assert h[-1, 2] > 0.2  # the friction was seen


@pytest.mark.parametrize("mode", ["thesis", "settle"])
def test_compiled_matches_reference_with_the_switches_off(thesis, spec, mode):
    """No friction fed to the observer, no compensation (6.4 alone), the model's unforced
    deceleration lumped into the estimate (the thesis's 6.5): still the reference's
    pulses, estimates and states sample by sample."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(
        mode=mode,
        observer_friction=False,
        compensate=False,
        subtract_model=False,
        estimator_gain=1.0,
    )
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    h = _closed_loop(ctrl, thesis, 400, friction=0.5, noise=1e-3, seed=12, stiction=0.75)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(h[:, 2], h[:, 3], rtol=1e-9, atol=1e-12)
    assert h[-1, 2] > 0.2


@pytest.mark.parametrize("mode", ["thesis", "settle"])
def test_compiled_matches_reference_stuck_under_full_pulses(thesis, spec, mode):
    """A heading error so large that every pulse fills its hold interval, on a robot held
    by stiction beyond the pulse: those intervals have no zero-torque part (6.4: the
    estimate needs an unforced stretch), so they measure nothing and leave the settle
    mode's breakaway floor and lagged-torque impulse as the reference does (the floor
    rose, to Gamma_f, on the partial pulses before the step, which left a stuck stretch)."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, amplitude=0.25, initial_estimate=0.4)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    refs: list[BangBangReference] = []
    h = _closed_loop(
        ctrl, thesis, 60, friction=1.0, noise=0.0, seed=13, stiction=1e9, refs=refs, step=8.0
    )
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=0, atol=1e-12)
    assert np.all(np.abs(h[20:, 0]) == pytest.approx(0.25))  # every sample a pulse
    assert refs[0].friction == 0.4  # stuck from the start of every segment: nothing learnt


# ----------------------------------------------------------------------- kernel parts


def _parts(thesis, spec, **kw):
    """Constant vector and initial state of a fixed-gain controller (thesis robot)."""
    ctrl = _controller(thesis, spec, **kw)
    return ctrl.constants(fake_plant()), ctrl.initial_state()


def test_sign_function():
    """sign(0) = 0: a zero impulse gives a zero pulse level, a zero rate no direction."""
    assert bb._sgn(0.0) == 0.0 and bb._sgn(-0.0) == 0.0
    for v, s in [(0.5, 1.0), (1e-300, 1.0), (3.0, 1.0), (-0.5, -1.0), (-1e-300, -1.0)]:
        assert bb._sgn(v) == s


def test_initial_state_and_segment_reset(thesis, spec):
    """Every state starts at zero but the friction estimate (the initial estimate) and the
    stop time, whose -1 means "no stop yet"; a segment reset clears the segment's
    entries alone and sets that -1 again."""
    _, z = _parts(thesis, spec, initial_estimate=0.3)
    assert z.size == len(bb.STATE_NAMES) == bb.NS
    assert bb.STATE_NAMES[bb.Z_TSTOP] == "seg_t_stop" and bb.STATE_NAMES[bb.Z_F] == (
        "friction_estimate"
    )
    expect = np.zeros(bb.NS)
    expect[bb.Z_F], expect[bb.Z_TSTOP] = 0.3, -1.0
    np.testing.assert_array_equal(z, expect)
    z = np.arange(1.0, bb.NS + 1.0)
    bb._segment_reset(z)
    expect = np.arange(1.0, bb.NS + 1.0)
    expect[bb.Z_SN : bb.Z_SA + 1] = 0.0
    expect[bb.Z_TSTOP] = -1.0
    np.testing.assert_array_equal(z, expect)


@pytest.mark.parametrize("on", [True, False])
def test_constant_vector_entries(thesis, spec, on):
    """The bang-bang entries of the constant vector (module docstring): switches as 0/1,
    mode and quantisation codes, the estimate bound n_t Gamma_f, I3 = I3_W + I3_F, and the
    motor lag's decay per sample exp(-T / lag) (0 without a lag)."""
    kw = dict(
        compensate=on,
        observer_friction=on,
        subtract_model=on,
        mode="settle" if on else "thesis",
        quantisation="ceil" if on else "nearest",
        motor_lag=0.02 if on else 0.0,
        amplitude=0.8,
        estimator_gain=0.3,
        rate_threshold=0.02,
        breakaway_margin=1.7,
        hold_interval=0.04,
    )
    c, _ = _parts(thesis, spec, **kw)
    flag = 1.0 if on else 0.0
    assert (c[bb.C_COMP], c[bb.C_OBSF], c[bb.C_DRIFT], c[bb.C_MODE]) == (flag,) * 4
    assert c[bb.C_QUANT] == (2.0 if on else 0.0)
    assert c[bb.C_LAGA] == (math.exp(-0.01 / 0.02) if on else 0.0)
    assert c[bb.C_LAG] == kw["motor_lag"]
    assert (c[bb.C_N], c[bb.C_T], c[bb.C_GF]) == (4.0, 0.01, 0.8)
    assert (c[bb.C_ALPHA], c[bb.C_THR], c[bb.C_AMIN]) == (0.3, 0.02, 1.7)
    assert c[bb.C_FMAX] == pytest.approx(thesis.n_t * 0.8)
    assert (c[bb.C_I3], c[bb.C_NT]) == (yaw_inertia(thesis), thesis.n_t)
    c, _ = _parts(thesis, spec, quantisation="carry")
    assert c[bb.C_QUANT] == 1.0


def test_empty_reference_means_heading_command_zero(thesis, spec):
    """Called with no reference entries, the step commands the heading 0 (the values
    stored past the end of the reference vector are not read)."""
    ctrl = _controller(thesis, spec)
    c = ctrl.constants(fake_plant())
    y = np.array([0.0, 0.0, 0.2, 0.0, 0.3])
    out = []
    for r in (np.array([0.0, 7.0])[1:][:0], np.array([0.0])):
        z, u = ctrl.initial_state(), np.zeros(2)
        bb.bang_bang_kernel(0.0, z, y, r, c, u)
        out.append((u[0], z[bb.Z_PSIC], z[bb.Z_GC]))
    assert out[0] == out[1] and out[0][1] == 0.0


def test_segment_points_and_the_stop_at_the_threshold(thesis, spec):
    """Segment sums (6.5) over the moving points, times counted from the first point; a
    rate exactly at the threshold counts as stuck and ends the motion there; the lagged
    motor impulse restarts from zero at a segment's first point."""
    c, z = _parts(thesis, spec, rate_threshold=0.25)
    z[bb.Z_UIMP] = 0.7  # left from the last pulse
    t0 = 5.0
    pts = [(t0, 1.0, 0.1), (t0 + 0.01, 0.75, 0.2), (t0 + 0.02, 0.5, 0.3)]
    for t, w, a in pts:
        bb._segment_point(z, t, w, 0.25, a, c)
    assert z[bb.Z_UIMP] == 0.0
    assert (z[bb.Z_SN], z[bb.Z_SM], z[bb.Z_SSTATE], z[bb.Z_T0], z[bb.Z_W0]) == (
        3.0,
        3.0,
        0.0,
        t0,
        1.0,
    )
    tt = [t - t0 for t, _, _ in pts]
    ww = [w for _, w, _ in pts]
    assert z[bb.Z_ST] == pytest.approx(sum(tt), rel=1e-12)
    assert z[bb.Z_STT] == pytest.approx(sum(x * x for x in tt), rel=1e-12)
    assert z[bb.Z_SW] == pytest.approx(sum(ww), rel=1e-12)
    assert z[bb.Z_STW] == pytest.approx(sum(x * w for x, w in zip(tt, ww, strict=True)), rel=1e-12)
    assert z[bb.Z_SA] == pytest.approx(0.6, rel=1e-12)
    bb._segment_point(z, t0 + 0.03, 0.25, 0.25, 0.4, c)  # exactly the threshold: stuck
    assert (z[bb.Z_SN], z[bb.Z_SM], z[bb.Z_SSTATE], z[bb.Z_TSTOP]) == (4.0, 3.0, 2.0, t0 + 0.03)
    bb._segment_point(z, t0 + 0.04, 0.6, 0.25, 0.4, c)  # after the stop: counted, not fitted
    assert (z[bb.Z_SN], z[bb.Z_SM], z[bb.Z_SA]) == (5.0, 3.0, pytest.approx(0.6))
    # a reversal ends the motion too, a rate just above the threshold does not
    _, z = _parts(thesis, spec)
    for t, w in [(0.0, -0.5), (0.01, -np.nextafter(0.25, 1.0)), (0.02, 0.3)]:
        bb._segment_point(z, t, w, 0.25, 0.0, c)
    assert (z[bb.Z_SM], z[bb.Z_SSTATE], z[bb.Z_TSTOP]) == (2.0, 2.0, 0.02)


def test_segment_measurement_by_hand(thesis, spec):
    """6.5 on hand-made segments: the least-squares deceleration times I3, the stop's
    lower bound I3 (|w0| - threshold) / (t_stop - t0), and no measurement at all where the
    segment's times do not advance (no division by a zero time) or run before zero."""
    I3 = yaw_inertia(thesis)
    c, z0 = _parts(thesis, spec, estimator_gain=1.0, subtract_model=False, initial_estimate=0.2)

    def finish(points, thr=0.01):
        z = z0.copy()
        for t, w in points:
            bb._segment_point(z, t, w, thr, 0.0, c)
        bb._finish_segment(z, c)
        return z[bb.Z_F]

    # linear decay at 0.5 / I3 from 0.8 rad/s: F = 0.5, on a clock before zero too
    for t0 in (0.0, -5.0, -1.5):
        pts = [(t0 + 0.01 * i, 0.8 - 0.5 / I3 * 0.01 * i) for i in range(4)]
        assert finish(pts) == pytest.approx(0.5, rel=1e-9)
    # constant rate on a clock before zero: no deceleration, estimate 0 (no stop, no bound)
    assert finish([(-5.0 + 0.01 * i, 0.8) for i in range(4)]) == pytest.approx(0.0, abs=1e-9)
    # a stop after one moving point: the lower bound alone
    got = finish([(1.0, 0.5), (1.02, 0.0), (1.03, 0.0)])
    assert got == pytest.approx(I3 * (0.5 - 0.01) / 0.02, rel=1e-12)
    # a clock that does not advance: nothing measured, the estimate kept and finite
    assert finish([(2.0, 0.8), (2.0, 0.7), (2.0, 0.6)]) == 0.2
    assert finish([(2.0, 0.8), (2.0, 0.0)]) == 0.2


@pytest.mark.parametrize("mode", ["thesis", "settle"])
def test_a_clock_that_does_not_advance_measures_nothing(thesis, spec, mode):
    """Driven with one fixed sample time (thesis mode reads it), the step never divides
    by a zero time: the estimate keeps its initial value in thesis mode and stays finite."""
    k = Kernel(_controller(thesis, spec, mode=mode, initial_estimate=0.2, compensate=False))
    for i in range(40):
        k.step(1.0, {"psi_dot": 0.8 - 0.02 * i if i < 30 else 0.0, "psi": 0.1}, 0.0)
        assert np.all(np.isfinite(k.z))
    if mode == "thesis":
        assert k.friction == 0.2


def _pulse(fn, imp, *args):
    z = np.zeros(bb.NS)
    fn(z, imp, *args)
    return z[bb.Z_LEVEL], int(z[bb.Z_NP]), z[bb.Z_RES]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_thesis_pulse_by_hand(sign):
    """6.4: Delta t_t = |I_m| / Gamma_f on the grid of T (N = 5, T = 0.01 s, Gamma_f =
    0.8 N m, so one sample carries 0.008 N m s): nearest rounding, rounding with the
    residual carried (clipped at half a sample), or the next whole sample up (a width
    within 1e-9 of a whole number is that number); at most the whole interval."""
    N, T, Gf = 5, 0.01, 0.8
    q = 0.008  # N m s in one sample
    near, carry, ceil = 0.0, 1.0, 2.0
    cases = [  # impulse, quantisation: level, width, residual
        (2.4 * q, near, Gf, 2, 0.0),
        (2.6 * q, near, Gf, 3, 0.0),
        (2.4 * q, carry, Gf, 2, 0.4 * q),
        (2.6 * q, carry, Gf, 3, -0.4 * q),
        (7.0 * q, carry, Gf, 5, 0.5 * q),  # saturated: the residual clipped at half a sample
        (7.0 * q, near, Gf, 5, 0.0),
        (2.4 * q, ceil, Gf, 3, 0.0),
        (3.0 * q, ceil, Gf, 3, 0.0),  # a whole number of samples: no sample more
        ((3.0 + 5e-10) * q, ceil, Gf, 3, 0.0),
        ((3.0 + 5e-9) * q, ceil, Gf, 4, 0.0),
        (5e-10 * q, ceil, Gf, 0, 0.0),  # below the tolerance: no pulse
        (0.0, ceil, 0.0, 0, 0.0),
        (0.0, near, 0.0, 0, 0.0),
    ]
    for imp, quant, lev, n, res in cases:
        z = np.zeros(bb.NS)
        z[bb.Z_RES] = sign * 0.3 * q  # carried from the last interval: "carry" adds it
        imp_in = sign * imp - (sign * 0.3 * q if quant == carry else 0.0)
        bb._thesis_pulse(z, imp_in, N, T, Gf, quant)
        got = (z[bb.Z_LEVEL], int(z[bb.Z_NP]), z[bb.Z_RES])
        assert got[1] == n, (imp, quant)
        assert got[0] == sign * lev and got[2] == pytest.approx(sign * res, abs=1e-15), (imp, quant)


def test_settle_pulse_by_hand():
    """Settle mode (6.4's amplitude with the width): the fewest whole samples at no more
    than Gamma_f, at the amplitude that delivers the impulse exactly, never below the
    breakaway amplitude (then rounded on its grid and the rest carried, clipped at half
    a sample); saturated at Gamma_f over the whole interval whatever that floor."""
    N, T, Gf = 5, 0.01, 0.8
    cases = [  # impulse, floor: level, width, residual
        (0.02, 0.0, 0.02 / 0.03, 3, 0.0),  # 2.5 samples at Gf -> 3 samples at 2/3 N m
        (-0.02, 0.3, -0.02 / 0.03, 3, 0.0),
        (0.004, 0.6, 0.6, 1, -0.002),  # 0.67 samples at the floor: one, 0.002 N m s owed
        (0.002, 0.6, 0.6, 0, 0.002),  # 0.33 samples at the floor: none, all carried
        (0.1, 0.0, Gf, 5, 0.004),  # beyond the interval: saturated, clipped residual
        (0.1, 5.0, Gf, 5, 0.004),  # ... with a floor at (or above) Gamma_f
        (0.0, 0.0, 0.0, 0, 0.0),
    ]
    for imp, amin, lev, n, res in cases:
        got = _pulse(bb._settle_pulse, imp, N, T, Gf, amin)
        assert got[1] == n, (imp, amin)
        assert got[0] == pytest.approx(lev, rel=1e-12), (imp, amin)
        assert got[2] == pytest.approx(min(res, 0.5 * abs(lev) * T), abs=1e-15), (imp, amin)


def test_observer_friction_above_the_threshold_only(thesis, spec):
    """The observer's time update gets the friction -F sign(psi_dot_hat) / n_t of motor
    torque only while the estimated yaw rate is above the threshold (at it, the robot
    counts as stuck): x_hat[k+1|k] = Phi_r x_hat + Gamma_r (Gamma_t - that friction)."""
    from unicyclist.controllers.reference import reduced_model

    thr, F = 0.25, 2.0
    ctrl = _controller(thesis, spec, rate_threshold=thr, initial_estimate=F, compensate=False)
    assert ctrl.gains is not None
    Pr, Gr = reduced_model(ctrl.gains)
    c = ctrl.constants(fake_plant())
    for w, fed in [(thr, False), (-thr, False), (np.nextafter(thr, 1.0), True), (-0.3, True)]:
        z, u = ctrl.initial_state(), np.zeros(2)
        xh = np.array([0.0, 0.0, w])
        z[bb.Z_XP : bb.Z_XP + 3] = xh  # prediction = measurement: the estimate is exactly xh
        bb.bang_bang_kernel(0.0, z, np.array([0.0, 0.0, w, 0.0, 0.0]), np.zeros(1), c, u)
        um = u[0] - (math.copysign(F / thesis.n_t, w) if fed else 0.0)
        np.testing.assert_allclose(
            z[bb.Z_XP : bb.Z_XP + 3], Pr @ xh + Gr * um, rtol=1e-12, atol=1e-15
        )


def test_compensation_direction_at_the_threshold(thesis, spec):
    """6.5: the pulse carries (Gamma_c + s F / n_t) Delta t_c, s the sign of the yaw rate
    expected without friction, psi_dot_hat + n_t Gamma_c Delta t_c / I3, while that is
    above the threshold, else the sign of Gamma_c. Here the two signs differ and the
    friction term outweighs the command, so s sets the pulse's direction."""
    F, w = 10.0, 1.0
    ctrl = _controller(thesis, spec, quantisation="nearest", initial_estimate=F)
    c0 = ctrl.constants(fake_plant())
    nt, I3, N, T, Gf = c0[bb.C_NT], c0[bb.C_I3], int(c0[bb.C_N]), c0[bb.C_T], c0[bb.C_GF]
    y = np.array([0.0, 0.0, w, 0.0, 0.0])

    def first_sample(psi_c, thr):
        c, z, u = c0.copy(), ctrl.initial_state(), np.zeros(2)
        c[bb.C_THR] = thr
        z[bb.Z_XP : bb.Z_XP + 3] = (0.0, 0.0, w)  # the estimate is exactly the measurement
        bb.bang_bang_kernel(0.0, z, y, np.array([psi_c]), c, u)
        return z

    gc0 = first_sample(0.0, 0.01)[bb.Z_GC]
    psi_c = (-0.1 - gc0) / ctrl.heading_gain  # a command of about -0.1 N m
    gc = first_sample(psi_c, 0.01)[bb.Z_GC]
    pred = w + nt / I3 * gc * (N * T)  # the step's own arithmetic, so exactly its value
    assert gc < 0.0 < pred and F / nt > abs(gc)
    for thr, s in [(abs(pred), -1.0), (np.nextafter(abs(pred), 0.0), 1.0)]:
        z = first_sample(psi_c, thr)
        imp = (gc + s * F / nt) * (N * T)
        n = min(math.floor(abs(imp) / (Gf * T) + 0.5), N)
        assert (z[bb.Z_LEVEL], z[bb.Z_NP]) == (math.copysign(Gf, imp), n)
        assert np.sign(imp) == s and n > 0


def test_schedule_sample_period_must_be_the_settings(thesis, spec):
    """The gain schedule is designed at one sample period: a schedule at another one is
    refused; periods within 1e-12 s of each other (that bound included) count as one."""
    from unicyclist.errors import ControllerError

    sch = SimpleNamespace(T=0.02, kalman_form="filter")  # what the check reads
    with pytest.raises(ControllerError, match="sample period 0.02 s differs"):
        BangBangController(thesis, BangBangSettings(), 0.5, schedule=sch)  # type: ignore[arg-type]
    d = 1e-12
    assert abs(d - 2 * d) == d  # the periods below differ by exactly the bound
    s = BangBangSettings(sample_period=2 * d, hold_interval=4 * d)
    ok = BangBangController(thesis, s, 0.5, schedule=SimpleNamespace(T=d, kalman_form="filter"))  # type: ignore[arg-type]
    assert ok.kalman_form == "filter"
    with pytest.raises(ControllerError, match="differs"):
        BangBangController(
            thesis, s, 0.5, schedule=SimpleNamespace(T=0.5 * d, kalman_form="filter")
        )  # type: ignore[arg-type]


def test_description_carries_every_field(thesis, spec):
    """``to_dict`` (the bound controller's description): settings (which rebuild the same
    settings), heading gain, I3, estimate bound, Kalman form, metadata, the fixed gains
    and the packed longitudinal compensator, all plain JSON."""
    import json

    from unicyclist.controllers import lti

    s = BangBangSettings(mode="settle", amplitude=0.7, motor_lag=0.005)
    lon = lti.zero_controller(["Gamma_w"], s.sample_period)
    ctrl = BangBangController.fixed(thesis, spec, s, wheel_speed=3.0, longitudinal=lon)
    d = json.loads(json.dumps(ctrl.to_dict()))
    assert BangBangSettings(**d["settings"]) == s
    assert d["heading_gain"] == spec.lateral.heading_gain
    assert d["yaw_inertia"] == yaw_inertia(thesis)
    assert d["estimate_bound"] == pytest.approx(thesis.n_t * 0.7)
    assert d["kalman_form"] == ctrl.kalman_form and d["name"] == "bang_bang"
    assert (d["gains"], d["design_wheel_speed"]) == ("fixed", 3.0)
    assert ctrl.gains is not None
    np.testing.assert_array_equal(np.array(d["lqr_gain"]), ctrl.gains.lqr_gain)
    np.testing.assert_array_equal(np.array(d["kalman_gain"]), ctrl.gains.kalman_gain)
    assert d["longitudinal"] == json.loads(json.dumps(lon.to_dict()))
    bare = BangBangController.fixed(thesis, spec, s).to_dict()
    assert "longitudinal" not in bare and "lqr_gain" in bare
