"""Closed-form cases: the rolling disc (Routh; McDonald, Am. J. Phys. 2000) and the roll
critical speed of the lateral model (4.2, 4.5), through the Kane-derived models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from unicyclist import linear, states
from unicyclist.mechanics import full_model, linearise, thesis_model
from unicyclist.params import preset
from unicyclist.verify.model_checks import (
    disc_critical_speed,
    disc_fall_rate,
    energy_run,
    roll_critical_speed,
    roll_growth,
    thin_disc,
)

FULL = full_model()
TH = thesis_model()
LAT = states.index(states.FULL_STATES, *states.LATERAL_STATES)


def _lateral_eigs(model, p, W):
    A, _ = linearise(model, p, W, 0.0)
    return np.linalg.eigvals(A[np.ix_(LAT, LAT)])


@pytest.mark.parametrize("m,r", [(2.0, 0.3), (0.5, 0.05), (10.0, 1.2)])
def test_thin_disc_critical_speed_is_g_over_3r(m, r):
    p = thin_disc(m, r)
    expect = math.sqrt(p.g / (3 * r))
    assert disc_critical_speed(m, r, m * r**2 / 4, m * r**2 / 2, p.g) == pytest.approx(expect)
    # root of the roll modes' s^2 from the nonlinear model's linearisation
    Wc = brentq(lambda W: roll_growth(FULL, p, W), 0.3 * expect, 3 * expect, xtol=1e-14)
    assert Wc == pytest.approx(expect, rel=1e-7)  # frame, turntable: 1e-9 of the wheel
    # below: a real unstable root; above: neutral (purely imaginary) roll modes
    below = _lateral_eigs(FULL, p, 0.98 * expect)
    above = _lateral_eigs(FULL, p, 1.02 * expect)
    assert below.real.max() > 0.05 * math.sqrt(p.g / r)
    assert np.abs(above.real).max() < 1e-9
    assert np.abs(above.imag).max() > 0.05 * math.sqrt(p.g / r)


def test_thick_disc_critical_speed_formula():
    # any axisymmetric wheel: Omega^2 = A m g r / (C (C + m r^2))
    m, r, A, C = 3.0, 0.25, 0.06, 0.08
    p = thin_disc(m, r).replace(I1_W=A, I3_W=A, I2_W=C)
    Wc = brentq(lambda W: roll_growth(FULL, p, W), 0.5, 50.0, xtol=1e-14)
    assert Wc == pytest.approx(disc_critical_speed(m, r, A, C, p.g), rel=1e-7)


@pytest.mark.parametrize("r", [0.1, 0.3, 0.7])
def test_static_disc_falls_at_sqrt_4g_over_5r(r):
    p = thin_disc(1.0, r)
    lam = _lateral_eigs(FULL, p, 0.0)
    expect = math.sqrt(4 * p.g / (5 * r))
    assert disc_fall_rate(1.0, r, r**2 / 4, p.g) == pytest.approx(expect)
    assert lam.real.max() == pytest.approx(expect, rel=1e-8)


def test_disc_energy_conserved_in_a_wobbling_roll():
    p = thin_disc(2.0, 0.3)
    W = 2.5 * math.sqrt(p.g / (3 * 0.3))
    x0 = FULL.upright(W)
    i = FULL.state_names.index
    x0[i("phi")], x0[i("phi_dot")] = 0.2, 0.3
    run = energy_run(FULL, p, x0, duration=5.0, n=201)
    assert run.relative_drift < 1e-8
    # above the critical speed the disc stays up
    assert np.abs(run.states[:, i("phi")]).max() < 0.6


def test_roll_critical_speed_thesis_robot():
    # closed form from the lateral coefficients published in 4.2 (Omega_o = 2):
    # a12 = 10.898, a13 = 0.4466, a31 = -0.2105
    p = preset("thesis")
    Wc = roll_critical_speed(p)
    assert Wc == pytest.approx(math.sqrt(10.898 * 4 / (0.4466 * 0.2105)), rel=2e-4)
    # physical form
    G = (p.m_w * p.r_w + p.m_f * (p.r_w + p.r_f) + p.m_t * (p.r_w + p.l_t)) * p.g
    k = p.m_w * p.r_w**2 + p.m_f * p.r_w * (p.r_w + p.r_f) + p.m_t * p.r_w * (p.r_w + p.l_t)
    k += p.I2_W
    assert Wc == pytest.approx(math.sqrt(G * (p.I3_W + p.I3_F) / (p.I2_W * k)), rel=1e-12)


@settings(max_examples=15, deadline=None)
@given(
    scale=st.floats(0.5, 2.0),
    I2_W=st.floats(0.01, 0.2),
    r_f=st.floats(0.1, 1.0),
)
def test_roll_instability_vanishes_at_closed_form_speed(scale, I2_W, r_f):
    p = preset("thesis").replace(m_t=24.0 * scale, I2_W=I2_W, I1_W=I2_W / 2, I3_W=I2_W / 2, r_f=r_f)
    Wc = roll_critical_speed(p)
    for model in (FULL, TH):
        assert roll_growth(model, p, Wc) == pytest.approx(
            0.0, abs=1e-9 * abs(roll_growth(model, p, 0.0))
        )
        assert roll_growth(model, p, 0.95 * Wc) > 0
        assert roll_growth(model, p, 1.05 * Wc) < 0
    # the same crossing in the A.14 lateral model itself
    lat = np.asarray(linear.lateral(p.replace(f_psi=0.0), 1.05 * Wc).A)
    assert np.linalg.eigvals(lat).real.max() < 1e-9


@pytest.mark.parametrize("psi_dot", [0.5, 3.0, -8.0])
def test_thesis_model_exact_in_yaw_rate(psi_dot):
    # A.12 keeps the yaw rate to all orders: at zero perturbations (upright, reference
    # rates) but any yaw rate, it agrees with the full model exactly
    p = preset("thesis")
    xf = FULL.upright(5.0, 2.0)
    xf[FULL.state_names.index("psi_dot")] = psi_dot
    xt = np.concatenate([xf, [5.0, 2.0]])
    df = FULL.rhs(xf, None, p)
    dt = TH.rhs(xt, None, p)
    np.testing.assert_allclose(dt[:12], df, rtol=1e-12, atol=1e-12)
    # and the roll is really driven by the turn (centripetal and gyroscopic moments)
    assert abs(df[FULL.state_names.index("phi_dot")]) > 0.1 * abs(psi_dot)
