"""Kane-derived nonlinear models (thesis appendix 1): linearisation against A.14,
energy and work balances, rolling constraints, and the rolling-disc classics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from unicyclist import linear, states
from unicyclist.errors import UnicyclistError
from unicyclist.mechanics import (
    A12_STATES as THESIS_STATES,
)
from unicyclist.mechanics import (
    NONLINEAR_STATES as FULL_STATES,
)
from unicyclist.mechanics import (
    full_model,
    linearise,
    param_vector,
    thesis_model,
)
from unicyclist.params import Parameters, preset
from unicyclist.verify.model_checks import large_motion

THESIS = preset("thesis")
FULL = full_model()
TH = thesis_model()


def _assert_matches_a14(model, p: Parameters, W: float, E: float) -> None:
    A, B = linearise(model, p, W, E)
    L = linear.full(p, W, E)
    scale = max(1.0, float(np.abs(L.A).max()), float(np.abs(L.B).max()))
    np.testing.assert_allclose(A, np.asarray(L.A), rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(B, np.asarray(L.B), rtol=1e-9, atol=1e-9 * scale)


# ----------------------------------------------------------------------------- A.14


@pytest.mark.parametrize("model", [FULL, TH], ids=["full", "thesis"])
@pytest.mark.parametrize("W,E", [(0.0, 0.0), (2.0, 0.0), (2.0, 3.0), (-6.0, 10.0), (15.0, -4.0)])
def test_linearisation_reproduces_a14_thesis_robot(model, W, E):
    _assert_matches_a14(model, THESIS, W, E)


def test_linearisation_published_numbers():
    # 3.2 and 4.2: longitudinal A(1,3) and B, lateral A(1,2), A(1,3), A(3,1) at Omega_o = 2
    A, B = linearise(FULL, THESIS, 2.0, 0.0)
    i = states.FULL_STATES.index
    assert A[i("Omega"), i("theta")] == pytest.approx(-194.61, abs=0.005)
    assert B[:3, 0] == pytest.approx([37.66, -10.76, 0.0], abs=0.005)
    assert A[i("phi_dot"), i("phi")] == pytest.approx(10.898, abs=0.0005)
    assert A[i("phi_dot"), i("psi_dot")] == pytest.approx(0.4466, abs=0.00005)
    assert A[i("psi_dot"), i("phi_dot")] == pytest.approx(-0.2105, abs=0.00005)


@st.composite
def robots(draw, axisymmetric: bool = True) -> Parameters:
    f = st.floats
    r_w = draw(f(0.05, 0.6))
    m_w = draw(f(0.2, 20.0))
    a_w = draw(f(0.1, 1.0)) * m_w * r_w**2
    I2_W = draw(f(0.2, 1.0)) * 2 * a_w
    I1_W = a_w
    I3_W = a_w if axisymmetric else draw(f(max(abs(I2_W - a_w), 0.3 * a_w), a_w + I2_W))
    fa, fb = draw(f(0.05, 3.0)), draw(f(0.05, 3.0))
    fr = [fa, fb, abs(fa - fb) + draw(f(0.05, 1.0)) * (fa + fb - abs(fa - fb))]
    a_t = draw(f(0.01, 2.0))
    I3_T = draw(f(0.2, 1.0)) * 2 * a_t
    I2_T = a_t if axisymmetric else draw(f(max(abs(I3_T - a_t), 0.3 * a_t), a_t + I3_T))
    return Parameters(
        m_w=m_w,
        r_w=r_w,
        I1_W=I1_W,
        I2_W=I2_W,
        I3_W=I3_W,
        m_f=draw(f(0.5, 60.0)),
        r_f=draw(f(0.02, 1.5)),
        I1_F=fr[0],
        I2_F=fr[1],
        I3_F=fr[2],
        m_t=draw(f(0.5, 60.0)),
        l_t=draw(f(0.02, 2.0)),
        I1_T=a_t,
        I2_T=I2_T,
        I3_T=I3_T,
        f_psi=draw(f(0.0, 1.0)),
        n_w=draw(f(1.0, 50.0)),
        n_t=draw(f(1.0, 50.0)),
        g=draw(f(1.0, 25.0)),
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=robots(), W=st.floats(-30, 30), E=st.floats(-30, 30))
def test_full_model_linearisation_random_robots(p, W, E):
    _assert_matches_a14(FULL, p, W, E)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=robots(axisymmetric=False), W=st.floats(-30, 30), E=st.floats(-30, 30))
def test_thesis_model_linearisation_random_robots(p, W, E):
    # the A.12 model writes rotor inertias in carrier axes, as A.14 does: any rotor
    _assert_matches_a14(TH, p, W, E)


def test_full_model_departs_from_a14_for_unbalanced_rotors():
    # a wheel with I1_W != I3_W spinning is not the A.14 model (its inertia turns)
    p = THESIS.replace(I1_W=0.03, I3_W=0.012)
    A, _ = linearise(FULL, p, 10.0, 0.0)
    assert np.abs(A - np.asarray(linear.full(p, 10.0, 0.0).A)).max() > 1e-3


# ----------------------------------------------------------------------------- API


def test_state_names_and_upright():
    for n in ("Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "psi", "eta_dot"):
        assert n in FULL_STATES and n in THESIS_STATES
    assert FULL.input_names == ("Gamma_w", "Gamma_t", "F")
    x = TH.upright(3.0, 2.0)
    assert x[THESIS_STATES.index("Omega_o")] == 3.0
    assert x[THESIS_STATES.index("eta_dot_o")] == 2.0
    np.testing.assert_array_equal(TH.perturbation(x), np.zeros(7))
    xf = FULL.upright(3.0, 2.0)
    np.testing.assert_array_equal(FULL.perturbation(xf, 3.0, 2.0), np.zeros(7))
    # upright rolling is a steady motion: only the wheel angle, eta and x advance
    d = FULL.rhs(xf, None, THESIS)
    expect = np.zeros(12)
    expect[FULL_STATES.index("chi")] = 3.0
    expect[FULL_STATES.index("eta")] = 2.0
    expect[FULL_STATES.index("x")] = 3.0 * THESIS.r_w
    np.testing.assert_allclose(d, expect, atol=1e-12)


def test_rhs_batch_and_jit_agree():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(20, 12))
    U = rng.normal(size=(20, 3))
    D = FULL.rhs_batch(X, U, THESIS)
    p = param_vector(THESIS)
    for i in range(20):
        out = np.empty(12)
        FULL.jit_rhs(X[i], U[i], p, out)
        np.testing.assert_allclose(D[i], out, rtol=1e-14)


def test_bad_shapes_raise():
    with pytest.raises(UnicyclistError, match="12 entries"):
        FULL.rhs(np.zeros(7), None, THESIS)
    with pytest.raises(UnicyclistError, match="3 entries"):
        FULL.rhs(np.zeros(12), np.zeros(2), THESIS)
    with pytest.raises(UnicyclistError, match="finite"):
        FULL.upright(float("nan"))


# ----------------------------------------------------------------------------- energy


def _simulate(model, p, x0, u, T=10.0, n=401):
    pv = param_vector(p)
    ua = np.asarray(u, dtype=float)

    def f(t, x):
        out = np.empty(x.size)
        model.jit_rhs(x, ua, pv, out)
        return out

    sol = solve_ivp(
        f, (0.0, T), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=np.linspace(0, T, n)
    )
    assert sol.status == 0
    return sol


@pytest.mark.parametrize(
    "p",
    [THESIS.replace(f_psi=0.0), THESIS.replace(f_psi=0.0, I1_W=0.03, I3_W=0.015, I2_T=0.45)],
    ids=["thesis-robot", "unbalanced-rotors"],
)
def test_energy_conserved_without_torques(p):
    sol = _simulate(FULL, p, large_motion(FULL), np.zeros(3))
    E = np.array([FULL.energy(x, p) for x in sol.y.T])
    assert np.abs(E - E[0]).max() / abs(E[0]) < 1e-8
    # large angles and rates really happened
    assert np.abs(sol.y[FULL_STATES.index("psi")]).max() > 1.0
    assert np.abs(sol.y[FULL_STATES.index("phi")]).max() > 0.3


def test_work_of_constant_motor_torques():
    p = THESIS.replace(f_psi=0.0)
    u = np.array([0.4, -0.05, 0.0])
    x0 = large_motion(FULL, 3.0, 1.0)
    pv = param_vector(p)

    def f(t, z):  # state plus the accumulated motor work
        out = np.empty(12)
        FULL.jit_rhs(z[:12], u, pv, out)
        i = FULL_STATES.index
        power = p.n_w * u[0] * (z[i("Omega")] - z[i("theta_dot")]) - p.n_t * u[1] * z[i("eta_dot")]
        return np.append(out, power)

    sol = solve_ivp(f, (0, 3), np.append(x0, 0.0), method="DOP853", rtol=1e-12, atol=1e-12)
    E0, E1 = FULL.energy(x0, p), FULL.energy(sol.y[:12, -1], p)
    work = sol.y[12, -1]
    assert abs(work) > 1.0
    assert E1 - E0 == pytest.approx(work, rel=1e-8, abs=1e-8 * abs(E0))


def test_work_of_yaw_torque_and_friction():
    # F and -f_psi psi_dot act on the wheel about the vertical; their power is the torque
    # times the wheel's vertical spin psi_dot + Omega sin(phi)
    p = THESIS.replace(f_psi=0.3)
    u = np.array([0.0, 0.0, 0.7])
    x0 = large_motion(FULL, 2.0, 0.0)
    pv = param_vector(p)
    i = FULL_STATES.index

    def f(t, z):
        out = np.empty(12)
        FULL.jit_rhs(z[:12], u, pv, out)
        spin = z[i("psi_dot")] + z[i("Omega")] * np.sin(z[i("phi")])
        return np.append(out, (u[2] - p.f_psi * z[i("psi_dot")]) * spin)

    sol = solve_ivp(f, (0, 2), np.append(x0, 0.0), method="DOP853", rtol=1e-12, atol=1e-12)
    E0, E1 = FULL.energy(x0, p), FULL.energy(sol.y[:12, -1], p)
    assert abs(sol.y[12, -1]) > 0.1
    assert E1 - E0 == pytest.approx(sol.y[12, -1], rel=1e-8, abs=1e-8 * abs(E0))


# ----------------------------------------------------------------------------- constraints


def _rot(x):
    i = FULL_STATES.index
    psi, phi = x[i("psi")], x[i("phi")]
    cz, sz, cx, sx = np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Rx  # axle frame W in ground axes (columns W.x, W.y, W.z)


def test_rolling_constraints_hold_along_trajectory():
    p = THESIS.replace(f_psi=0.0)
    sol = _simulate(FULL, p, large_motion(FULL, 5.0, 2.0), np.zeros(3), T=3.0, n=301)
    pv = param_vector(p)
    i = FULL_STATES.index
    res = np.empty(2)
    worst = 0.0
    for x in sol.y.T:
        xd = np.empty(12)
        FULL.jit_rhs(x, np.zeros(3), pv, xd)
        _gen_constraints(x, xd, pv, res)
        worst = max(worst, float(np.abs(res).max()))
        # independent check: the wheel's material contact point is at rest
        R = _rot(x)
        heading = np.array([np.cos(x[i("psi")]), np.sin(x[i("psi")]), 0.0])
        omega_axle = x[i("psi_dot")] * np.array([0, 0, 1.0]) + x[i("phi_dot")] * heading
        omega_w = omega_axle + x[i("Omega")] * R[:, 1]
        v_contact = np.array([xd[i("x")], xd[i("y")], 0.0])
        v_centre = v_contact + np.cross(omega_axle, p.r_w * R[:, 2])
        v_material = v_centre + np.cross(omega_w, -p.r_w * R[:, 2])
        assert np.abs(v_material).max() < 1e-12 * max(1.0, abs(x[i("Omega")]))
    assert worst < 1e-12


def _gen_constraints(x, xd, pv, out):
    from unicyclist.mechanics.generated import equations

    equations.full_constraints(x, xd, pv, out)


# ----------------------------------------------------------------------------- stale code


def test_generated_code_is_current():
    from unicyclist.mechanics import codegen

    assert codegen.is_current(), (
        "generated equations are stale: run python -m unicyclist.mechanics.codegen"
    )


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=robots(axisymmetric=False), W=st.floats(-15, 15), E=st.floats(-15, 15))
def test_energy_conserved_random_robots(p, W, E):
    p = p.replace(f_psi=0.0)
    sol = _simulate(FULL, p, large_motion(FULL, W, E), np.zeros(3), T=3.0, n=61)
    En = np.array([FULL.energy(x, p) for x in sol.y.T])
    assert np.abs(En - En[0]).max() / abs(En[0]) < 1e-8


def test_source_digest_follows_the_code_not_its_formatting(tmp_path, monkeypatch):
    """Reformatting a source or editing a comment keeps the generated module current;
    a change to the code stales it."""
    from unicyclist.mechanics import codegen

    src = tmp_path / "derive.py"
    monkeypatch.setattr(codegen, "SOURCES", (src,))
    src.write_text("def f(a, b):\n    return a + b  # sum\n", encoding="utf-8")
    first = codegen.source_digest()
    src.write_text(
        "def f(\n    a,\n    b,\n):\n    # the sum\n    return (a + b)\n", encoding="utf-8"
    )
    assert codegen.source_digest() == first
    src.write_text("def f(a, b):\n    return a - b\n", encoding="utf-8")
    assert codegen.source_digest() != first
