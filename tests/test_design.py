"""Continuous designs of chapters 3 and 4: published values, appendix 2, bad input."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given

from unicyclist import DesignError, analysis
from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal, design_ltr
from unicyclist.design.lqr import lqr
from unicyclist.design.spec import LateralSpec, loads_spec
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import as_complex_list

from .strategies import robots


def _same_set(a, b, tol):
    a = sorted(as_complex_list(a), key=lambda z: (z.real, z.imag))
    b = sorted(np.asarray(b, complex), key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose(np.array(a), np.array(b), atol=tol)


def test_longitudinal_published(thesis, spec):
    # thesis 3.5.2, 3.6, 3.7, 3.9
    d = design_longitudinal(thesis, spec.longitudinal)
    ref = lookup("longitudinal")
    np.testing.assert_allclose(d.lqr.gain.ravel(), ref["lqr"]["gain"], atol=ref["lqr"]["gain_tol"])
    _same_set(ref["lqr"]["poles"], d.lqr.poles, ref["lqr"]["poles_tol"])
    np.testing.assert_allclose(d.kalman.gain, ref["kalman"]["gain"], atol=ref["kalman"]["gain_tol"])
    _same_set(ref["kalman"]["poles"], d.kalman.poles, ref["kalman"]["poles_tol"])
    _same_set(
        ref["outer_loop"]["closed_loop_poles"],
        d.outer_loop_poles,
        ref["outer_loop"]["closed_loop_poles_tol"],
    )
    _same_set(ref["full_loop"]["poles"], d.closed_loop_poles, ref["full_loop"]["tol"])
    tf = analysis.siso_tf(d.closed_loop, "Omega_c", "Omega", cancel=False)
    _same_set(ref["full_loop"]["zeros"], tf.zeros, ref["full_loop"]["tol"])
    assert d.stable


def test_lateral_published(thesis, spec):
    # thesis 4.7.2.1, 4.7.2.2, 4.8.2
    d = design_lateral(thesis, spec.lateral)
    ref = lookup("lateral")
    np.testing.assert_allclose(d.lqr.gain.ravel(), ref["lqr"]["gain"], atol=ref["lqr"]["gain_tol"])
    _same_set(ref["lqr"]["poles"], d.lqr.poles, ref["lqr"]["poles_tol"])
    H = np.array(ref["kalman"]["gain"])
    H[2, 2] = 29.89  # reference note: the model gives 29.89 where 30.02 is printed
    np.testing.assert_allclose(d.kalman.gain, H, atol=ref["kalman"]["gain_tol"])
    _same_set(ref["kalman"]["poles"], d.kalman.poles, ref["kalman"]["poles_tol"])
    _same_set(
        ref["heading_loop"]["closed_loop_poles"],
        d.heading_loop_poles,
        ref["heading_loop"]["closed_loop_poles_tol"],
    )
    assert d.stable


def test_lag_network_is_k1(spec):
    # 3.6: K1(s) = 3 (s + 8) / (8 (s + 3))
    from unicyclist.design.longitudinal import lag_network

    lag = lag_network(spec.longitudinal)
    for s in (0.0, 1j, 5j, 100j):
        assert complex(np.squeeze(lag(s))) == pytest.approx(3 * (s + 8) / (8 * (s + 3)))


def _filter_cancels_in_outer_loop(p, W=2.0):
    """Appendix 2: the outer-loop transfer function with the Kalman filter in the inner
    loop equals the one with true-state feedback; the filter modes cancel."""
    d = design_lateral(p, LateralSpec(wheel_speed=W))
    lqr_tf = analysis.siso_tf(d.inner_loop_lqr, "u", "psi_dot")
    # roots of a 7th-order polynomial pair with near-coincident values are only
    # accurate to about sqrt(machine epsilon) relative: compare them loosely, and the
    # frequency responses (the real statement) tightly
    lqg_tf = analysis.siso_tf(d.inner_loop_lqg, "u", "psi_dot", cancel_tol=1e-4)
    assert lqg_tf.gain == pytest.approx(lqr_tf.gain, rel=1e-8)
    scale = max(1.0, float(np.max(np.abs(lqr_tf.poles))))
    _same_set(lqr_tf.poles, lqg_tf.poles, 1e-4 * scale)
    _same_set(lqr_tf.zeros, lqg_tf.zeros, 1e-4 * scale)
    # and the cancelled pairs are the filter poles (plus the turntable integrator)
    for f in d.kalman.poles:
        assert np.min(np.abs(lqg_tf.cancelled - f)) < 1e-4 * max(1.0, abs(f))
    # frequency responses agree everywhere
    w = np.logspace(-2, 2, 50)
    a = analysis.frequency_response(d.inner_loop_lqr[2, 0], w)
    b = analysis.frequency_response(d.inner_loop_lqg[2, 0], w)
    np.testing.assert_allclose(a.magnitude, b.magnitude, rtol=1e-7)
    return d


def test_appendix2_thesis_robot(thesis):
    _filter_cancels_in_outer_loop(thesis)


def test_appendix2_longitudinal_outer_loop(thesis, spec):
    # 3.9: Omega/Omega_c is the same with and without the filter
    d = design_longitudinal(thesis, spec.longitudinal)
    w = np.logspace(-2, 2, 60)
    a = analysis.frequency_response(analysis.siso_system(d.closed_loop, "Omega_c", "Omega"), w)
    b = analysis.frequency_response(analysis.siso_system(d.closed_loop_lqr, "Omega_c", "Omega"), w)
    np.testing.assert_allclose(a.magnitude, b.magnitude, rtol=1e-8)


@given(robots())
def test_appendix2_random_robots(p):
    _filter_cancels_in_outer_loop(p, W=1.0)


def test_inner_loop_shows_the_filter(thesis, spec):
    # 3.9: from a reference on the filter input the filter poles do not cancel
    from unicyclist.verify.chapter3 import _inner_loop_tfs

    d = design_longitudinal(thesis, spec.longitudinal)
    for tf in _inner_loop_tfs(d):
        assert tf.poles.size == 4
        for f in d.kalman.poles:
            assert np.min(np.abs(tf.poles - f)) < 1e-8


@given(robots())
def test_random_robots_designs_exist_and_inner_loops_stable(p):
    lon = design_longitudinal(p)
    lat = design_lateral(p)
    for r in (lon.lqr, lon.kalman, lat.lqr, lat.kalman):
        assert r.stable
    # the outer gains are the thesis's, tuned for its robot: the closed loop may be
    # unstable for another robot, and then it must say so
    assert lon.stable == bool(np.all(lon.closed_loop_poles.real < 0))
    assert lat.stable == bool(np.all(lat.closed_loop_poles.real < 0))


def test_wrong_sign_heading_gain_is_reported_unstable(thesis):
    # 4.8.2: positive K_psi (negative feedback) drives the integrator towards the
    # non-minimum-phase zero
    d = design_lateral(thesis, LateralSpec(heading_gain=+0.06))
    assert not d.stable


def test_unstabilisable_plant_is_refused():
    A = np.diag([1.0, -1.0])
    b = np.array([[0.0], [1.0]])
    with pytest.raises(DesignError, match="mode at s = 1.*not controllable"):
        lqr(A, b, np.eye(2), 1.0)


def test_frictionless_full_lateral_plant_is_not_stabilisable_for_turntable(thesis):
    # the reduced plant is fine, but the 4-state frictionless lateral plant has an
    # uncontrollable marginal mode (4.3.2): LQR on it must refuse
    from unicyclist import linear

    lat = linear.lateral(thesis.replace(f_psi=0.0), 2.0)
    with pytest.raises(DesignError, match="not controllable"):
        lqr(lat.A, np.asarray(lat.B)[:, :1], np.eye(4), 1.0, what="frictionless lateral plant")


def test_ltr_design_shows_the_undershoot(thesis):
    # 3.1 / figure 3.1.1: the tachometer-only LQG/LTR closed loop undershoots
    ltr = design_ltr(thesis)
    assert ltr.stable
    resp = control.step_response(ltr.closed_loop, np.linspace(0, 8, 2000))
    y = np.squeeze(resp.outputs)
    assert y.min() < -0.5  # large initial undershoot (non-minimum phase)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("[longitudinal]\nR = -1.0", "longitudinal.R = -1.0 must be positive"),
        ("[longitudinal]\nQ = [[1.0, 2.0], [0.0, 1.0]]", "must be symmetric"),
        ("[longitudinal]\nQ = [[1.0, 0.0, 0.0]]", "shape"),
        ("[lateral]\nsensor_covariance = [10.0, 0.0, 1.0]", "positive definite"),
        ("[lateral]\nheading_gain = 0.0", "must be non-zero"),
        ("[lateral]\nheadinggain = -0.1", "did you mean 'heading_gain'"),
        ("[longitudinal]\nlag_denominator = [8.0, -24.0]", "left half plane"),
        ("[lateral\nR = 1", "not a valid TOML"),
        ("sample_period = 0.0", "must be positive"),
        ("[laterl]\nR = 1.0", "did you mean 'lateral'"),
    ],
)
def test_bad_design_spec(text, pattern):
    with pytest.raises(DesignError, match=pattern):
        loads_spec(text)


def test_design_spec_overrides():
    s = loads_spec("[lateral]\nwheel_speed = 3.0\nR = 50.0\n[longitudinal]\nouter_gain = -0.2")
    assert s.lateral.wheel_speed == 3.0 and s.lateral.R == 50.0
    assert s.longitudinal.outer_gain == -0.2
    assert s.longitudinal.R == 100.0  # untouched keys keep the thesis's values


def _toml(d):
    lines = [f"sample_period = {d['sample_period']!r}"]
    for sec in ("longitudinal", "lateral"):
        lines.append(f"[{sec}]")
        for k, v in d[sec].items():
            lines.append(f"{k} = {v!r}")
    return "\n".join(lines)


def test_design_spec_round_trip(spec):
    again = loads_spec(_toml(spec.to_dict()))
    assert again.to_dict() == spec.to_dict()
