"""The physical checks of :mod:`unicyclist.verify.model_checks` against hand-computed
values: the rolling disc's closed forms (Routh; McDonald, Am. J. Phys. 2000), the thin
disc's parameters, the energy run's bookkeeping and the roll modes of the lateral model
(4.2, 4.5) from the printed-form linear model of appendix 1."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist import linear
from unicyclist.errors import ModelError
from unicyclist.mechanics import full_model
from unicyclist.params import preset
from unicyclist.verify import model_checks as mc

FULL = full_model()


def test_disc_closed_forms_hand_computed():
    # m = 2 kg, r = 0.3 m, A = 0.05, C = 0.07 kg m^2, g = 9.81 m/s^2:
    # Omega^2 = A m g r / (C (C + m r^2)) = 0.2943 / (0.07 * 0.25)
    assert mc.disc_critical_speed(2.0, 0.3, 0.05, 0.07, 9.81) == pytest.approx(
        math.sqrt(0.2943 / 0.0175), rel=1e-14
    )
    # s^2 = m g r / (A + m r^2) = 5.886 / 0.23
    assert mc.disc_fall_rate(2.0, 0.3, 0.05, 9.81) == pytest.approx(
        math.sqrt(5.886 / 0.23), rel=1e-14
    )


def test_thin_disc_parameters():
    p = mc.thin_disc(mass=2.0, radius=0.3, g=9.0, negligible=1e-6)
    A, C = 2.0 * 0.09 / 4, 2.0 * 0.09 / 2
    assert (p.m_w, p.r_w, p.g) == (2.0, 0.3, 9.0)
    assert (p.I1_W, p.I2_W, p.I3_W) == pytest.approx((A, C, A), rel=1e-15)
    assert (p.m_f, p.m_t) == pytest.approx((2e-6, 2e-6), rel=1e-15)
    for name in ("I1_F", "I2_F", "I3_F", "I1_T", "I2_T", "I3_T"):
        assert getattr(p, name) == pytest.approx(1e-6 * A, rel=1e-15)
    assert (p.r_f, p.l_t) == (0.3, 0.3)
    assert (p.f_psi, p.n_w, p.n_t) == (0.0, 1.0, 1.0)
    # the defaults: a 2 kg disc of radius 0.3 m under 9.81 m/s^2, the rest 1e-9 of it
    assert mc.thin_disc() == mc.thin_disc(2.0, 0.3, 9.81, 1e-9)


def test_roll_growth_is_the_frictionless_lateral_roll_mode():
    """s^2 of the roll modes: the eigenvalues of the friction-free lateral model of 4.2
    are 0, 0, +-s; with the thesis's yaw friction the model is not used (f_psi -> 0)."""
    p = preset("thesis")
    for W in (0.0, 2.0, 6.0):
        lam = np.linalg.eigvals(np.asarray(linear.lateral(p.replace(f_psi=0.0), W).A))
        s2 = lam[np.argmax(np.abs(lam))] ** 2
        assert mc.roll_growth(FULL, p, W) == pytest.approx(s2.real, rel=1e-8)


def test_energy_run_bookkeeping():
    p = mc.thin_disc()
    x0 = FULL.upright(8.0)
    x0[FULL.state_names.index("phi")] = 0.1
    run = mc.energy_run(FULL, p, x0, duration=0.5, n=11)
    np.testing.assert_allclose(run.t, np.linspace(0.0, 0.5, 11), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(run.states[0], x0)
    assert run.states.shape == (11, x0.size)
    E = np.array([FULL.energy(x, p) for x in run.states])
    np.testing.assert_array_equal(run.energy, E)
    assert run.relative_drift == np.max(np.abs(E - E[0])) / abs(E[0])
    assert 0 < run.relative_drift < 1e-9
    # looser tolerance: a larger drift, still far below the energy itself
    loose = mc.energy_run(FULL, p, x0, duration=0.5, n=11, rtol=1e-5)
    assert run.relative_drift < loose.relative_drift < 1e-3


def test_energy_run_defaults_ten_seconds_in_501_samples():
    run = mc.energy_run(FULL, mc.thin_disc(), FULL.upright(8.0))
    assert run.t.size == 501 and run.t[-1] == 10.0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_energy_run_needs_a_positive_finite_duration(bad):
    with pytest.raises(ModelError, match="duration"):
        mc.energy_run(FULL, mc.thin_disc(), FULL.upright(8.0), duration=bad)


def test_large_motion_is_far_from_upright():
    x0 = mc.large_motion(FULL, 3.0, 1.0)
    up = FULL.upright(3.0, 1.0)
    i = FULL.state_names.index
    for name in ("theta_dot", "theta", "phi_dot", "phi", "psi_dot"):
        assert abs(x0[i(name)]) >= 0.3
        assert up[i(name)] == 0.0
    for name in ("Omega", "eta_dot"):
        assert x0[i(name)] == up[i(name)]
