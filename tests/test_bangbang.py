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


def _closed_loop(ctrl, p, n, friction, noise, seed, wheel_speed=2.0, stiction=None, refs=None,
                 step=0.5):
    """Run kernel and reference side by side on a sampled lateral model with Coulomb
    yaw friction (applied per sample); returns both torque and estimate histories. With
    ``stiction`` (N m), a robot at rest stays at rest while the turntable's reaction
    ``n_t |Gamma_t|`` is at most that level; ``refs`` collects the reference object;
    ``step`` is the heading step at 0.1 s, rad."""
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
        t = i * T
        y = {nm: x[j] + noise * rng.standard_normal() for j, nm in enumerate(NAMES)}
        y["Omega"] = wheel_speed
        psi_c = step if t > 0.1 else 0.0
        u1 = k.step(t, y, psi_c)
        u2 = ref.step(t, y, psi_c)
        out.append((u1, u2, k.friction, ref.friction))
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
@pytest.mark.parametrize(("friction", "stiction", "noise", "seed"),
                         [(0.5, 0.75, 1e-3, 4), (0.5, 4.0, 1e-3, 5), (2.0, 3.0, 3e-3, 6),
                          (1.0, 9.0, 0.0, 7)])  # fmt: skip
def test_compiled_matches_reference_through_stick_slip(thesis, spec, mode, friction, stiction,
                                                       noise, seed):  # fmt: skip
    """With static friction above the kinematic level, pulses from rest are left stuck and
    the robot breaks away only on larger ones: the compiled step and the reference still
    agree sample by sample through every stick, breakaway and stop."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, motor_lag=0.00924 if seed % 2 else 0.0)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    refs: list[BangBangReference] = []
    h = _closed_loop(ctrl, thesis, 600, friction=friction, noise=noise, seed=seed,
                     stiction=stiction, refs=refs)  # fmt: skip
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


@pytest.mark.parametrize(("mode", "quant"), [("settle", "carry"), ("thesis", "carry"),
                                             ("thesis", "ceil")])  # fmt: skip
def test_compiled_matches_reference_saturated_pulses(thesis, spec, mode, quant):
    """A pulse level other than 1 N m (0.25) and a heading step large enough that pulses fill
    whole hold intervals (the carried residual then clipped at half a sample's impulse):
    compiled step and reference agree, and the clip holds."""
    from unicyclist.design.schedule import ScheduledGains, design_point

    s = BangBangSettings(mode=mode, quantisation=quant, amplitude=0.25)
    g = ScheduledGains.from_design(design_point(thesis, 2.0, spec))
    ctrl = BangBangController(thesis, s, spec.lateral.heading_gain, gains=g)
    refs: list[BangBangReference] = []
    h = _closed_loop(ctrl, thesis, 400, friction=1.0, noise=1e-3, seed=8, stiction=2.0,
                     refs=refs, step=8.0)  # fmt: skip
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
