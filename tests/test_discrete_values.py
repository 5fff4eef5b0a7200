"""Discrete-time design (thesis 3.12) against closed forms and hand-computed values: the
zero-order hold, the weights of 3.12.2 and their dual, the Riccati solutions, and the
observer compensator against its own recursion."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from unicyclist import linear
from unicyclist.design import discrete as dd
from unicyclist.design import lqr as lqr_mod
from unicyclist.errors import DesignError, DesignTypeError


def test_sample_period_rules():
    assert dd.check_sample_period(0.01) == 0.01
    assert type(dd.check_sample_period(1)) is float
    assert dd.check_sample_period(np.float64(0.02)) == 0.02
    for bad in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(
            DesignError,
            match=r"^sample period T = -?[0-9.naif]+ s must be (positive|a finite number)$",
        ):
            dd.check_sample_period(bad)
    for bad in (True, "0.01", None):
        with pytest.raises(DesignTypeError, match=r"must be a number of seconds"):
            dd.check_sample_period(bad)


def test_zoh_closed_forms():
    # x' = -2 x + 3 u over T = 0.1: Phi = e^-0.2, Gamma = 3 (1 - e^-0.2) / 2
    d = dd.zoh([[-2.0]], [[3.0]], 0.1)
    assert d.Phi[0, 0] == pytest.approx(math.exp(-0.2), rel=1e-14)
    assert d.Gamma[0, 0] == pytest.approx(1.5 * (1 - math.exp(-0.2)), rel=1e-13)
    assert d.T == 0.1
    # the double integrator (A singular): Phi = [[1, T], [0, 1]], Gamma = [T^2/2, T]
    Phi, Gamma = dd.zoh([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.2)  # 1-D B: one column
    np.testing.assert_allclose(Phi, [[1.0, 0.2], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(Gamma, [[0.02], [0.2]], rtol=1e-14)
    # scalars are 1 x 1, two inputs give two columns
    d = dd.zoh(0.0, [[1.0, -2.0]], 0.5)
    np.testing.assert_allclose(d.Gamma, [[0.5, -1.0]])


def test_zoh_shape_errors():
    with pytest.raises(DesignError, match=r"^A has shape \(1, 2\), expected \(1, 1\)"):
        dd.zoh([[1.0, 2.0]], [[1.0]], 0.1)
    with pytest.raises(DesignError, match=r"^B has shape \(1, 1\), expected \(2, m\)"):
        dd.zoh(np.eye(2), [[1.0]], 0.1)
    with pytest.raises(DesignError, match=r"^A must be a finite 2-D matrix"):
        dd.zoh([[math.nan]], [[1.0]], 0.1)
    with pytest.raises(DesignError, match=r"^B must be a finite 2-D matrix, got \(1, 1, 1\)"):
        dd.zoh([[1.0]], [[[1.0]]], 0.1)


def test_discretise_keeps_names_and_refuses_discrete_systems():
    sys = control.ss(
        [[-2.0]], [[3.0]], [[1.0]], [[0.5]], inputs=["u"], outputs=["y"], states=["x"], name="g"
    )
    d = dd.discretise(sys, 0.1)
    assert d.dt == 0.1 and d.name == "g_zoh"
    assert list(d.input_labels) == ["u"] and list(d.state_labels) == ["x"]
    assert d.A[0, 0] == pytest.approx(math.exp(-0.2)) and d.D[0, 0] == 0.5
    with pytest.raises(DesignError, match=r"g_zoh is already discrete \(dt = 0.1\)"):
        dd.discretise(d, 0.1)
    with pytest.raises(DesignTypeError, match=r"needs a control.StateSpace, got list"):
        dd.discretise([1.0], 0.1)  # type: ignore[arg-type]


def test_discrete_weights_hand_computed():
    # 3.12.2: Q_dt = Q T, R_dt = (R + B' Q B T^2 / 3) T; B' Q B = 1*3*1 + 2*4*2 = 19
    w = dd.discrete_weights([[1.0], [2.0]], np.diag([3.0, 4.0]), [[5.0]], 0.1)
    np.testing.assert_allclose(w.Q, np.diag([0.3, 0.4]), rtol=1e-15)
    assert w.R[0, 0] == pytest.approx((5.0 + 19.0 * 0.01 / 3.0) * 0.1, rel=1e-15)
    assert w.T == 0.1
    # two inputs: the cross term B' Q B is a full 2 x 2 matrix
    B = np.array([[1.0, 0.0], [1.0, 2.0]])
    w = dd.discrete_weights(B, np.eye(2), np.eye(2), 0.3)
    np.testing.assert_allclose(w.R, (np.eye(2) + B.T @ B * 0.09 / 3) * 0.3, rtol=1e-15)
    with pytest.raises(DesignError, match=r"^Q has shape \(1, 1\), expected \(2, 2\)"):
        dd.discrete_weights([[1.0], [2.0]], [[1.0]], [[1.0]], 0.1)
    with pytest.raises(DesignError, match=r"^R has shape \(2, 2\), expected \(1, 1\)"):
        dd.discrete_weights([[1.0], [2.0]], np.eye(2), np.eye(2), 0.1)


def test_discrete_noise_both_readings_hand_computed():
    B = np.array([[1.0], [2.0]])
    C = np.array([[1.0, 1.0], [0.0, 1.0]])  # C B = [3, 2]
    Xi, V, T = [[4.0]], np.diag([0.5, 0.25]), 0.1
    nz = dd.discrete_noise(B, C, Xi, V, T)
    assert nz.reading == "dual"
    np.testing.assert_allclose(nz.process, [[0.4]], rtol=1e-15)
    cbxbc = 4.0 * np.array([[9.0, 6.0], [6.0, 4.0]])
    np.testing.assert_allclose(nz.sensor, (V + cbxbc * T**2 / 3) * T, rtol=1e-14)
    lit = dd.discrete_noise(B, C, Xi, V, T, noise="thesis-literal")
    # B' Xi B = 4 * 5 = 20, added to every element of V
    np.testing.assert_allclose(lit.sensor, (V + 20.0 * T**2 / 3) * T, rtol=1e-14)
    assert lit.reading == "thesis-literal" and lit.T == T
    with pytest.raises(DesignError, match=r"noise reading 'other' must be one of"):
        dd.discrete_noise(B, C, Xi, V, T, noise="other")  # type: ignore[arg-type]
    with pytest.raises(DesignError, match=r"needs a single input .* B has 2 columns"):
        dd.discrete_noise(np.eye(2), C, np.eye(2), V, T, noise="thesis-literal")
    with pytest.raises(DesignError, match=r"^C has shape \(1, 3\), expected \(p, 2\)"):
        dd.discrete_noise(B, [[1.0, 0.0, 0.0]], Xi, [[1.0]], T)
    with pytest.raises(DesignError, match=r"^Xi \(process noise intensity\) has shape"):
        dd.discrete_noise(B, C, np.eye(2), V, T)
    with pytest.raises(DesignError, match=r"^V \(sensor noise intensity\) has shape"):
        dd.discrete_noise(B, C, Xi, [[1.0]], T)


# ------------------------------------------------------------------ Riccati solutions


def _plant():
    return np.array([[0.0, 1.0], [3.0, -0.5]]), np.array([[0.0], [2.0]])  # unstable


def test_discrete_lqr_satisfies_its_riccati_equation():
    A, B = _plant()
    Q, R, T = np.diag([2.0, 1.0]), np.array([[0.5]]), 0.05
    res = dd.discrete_lqr(A, B, Q, R, T)
    Phi, Gam = dd.zoh(A, B, T)
    w = dd.discrete_weights(B, Q, R, T)
    X, G = res.cost, res.gain
    np.testing.assert_allclose(G, np.linalg.solve(w.R + Gam.T @ X @ Gam, Gam.T @ X @ Phi))
    resid = Phi.T @ X @ Phi - X + w.Q - Phi.T @ X @ Gam @ G
    np.testing.assert_allclose(resid, 0.0, atol=1e-9 * np.abs(X).max())
    np.testing.assert_allclose(
        np.sort_complex(res.poles), np.sort_complex(np.linalg.eigvals(Phi - Gam @ G))
    )
    assert np.max(np.abs(res.poles)) < 1
    np.testing.assert_allclose(res.continuous_poles, np.log(res.poles) / T)
    assert res.T == T and np.array_equal(res.weights.R, w.R)


def test_discrete_lqr_tends_to_the_continuous_one():
    # with Q_dt = Q T and R_dt ~ R T, the discrete gain tends to the continuous LQR gain
    A, B = _plant()
    Q, R = np.diag([2.0, 1.0]), np.array([[0.5]])
    cont = lqr_mod.lqr(A, B, Q, R).gain
    for T, tol in ((1e-2, 5e-2), (1e-4, 5e-4)):
        np.testing.assert_allclose(dd.discrete_lqr(A, B, Q, R, T).gain, cont, rtol=tol)


def test_discrete_kalman_satisfies_its_riccati_equation_in_both_forms():
    A, B = _plant()
    C = np.array([[1.0, 0.0]])
    Xi, V, T = np.array([[3.0]]), np.array([[0.01]]), 0.05
    f = dd.discrete_kalman(A, B, C, Xi, V, T)
    p = dd.discrete_kalman(A, B, C, Xi, V, T, form="predictor")
    Phi, Gam = dd.zoh(A, B, T)
    nz = dd.discrete_noise(B, C, Xi, V, T)
    P = f.covariance
    S = C @ P @ C.T + nz.sensor
    Qw = Gam @ nz.process @ Gam.T
    resid = Phi @ P @ Phi.T - P + Qw - Phi @ P @ C.T @ np.linalg.solve(S, C @ P @ Phi.T)
    np.testing.assert_allclose(resid, 0.0, atol=1e-9 * np.abs(P).max())
    M = P @ C.T @ np.linalg.inv(S)
    np.testing.assert_allclose(f.filter_gain, M, rtol=1e-10)
    np.testing.assert_allclose(f.gain, M, rtol=1e-10)
    np.testing.assert_allclose(f.predictor_gain, Phi @ M, rtol=1e-10)
    np.testing.assert_allclose(p.gain, Phi @ M, rtol=1e-10)
    assert f.form == "filter" and p.form == "predictor"
    np.testing.assert_allclose(
        np.sort_complex(f.poles), np.sort_complex(np.linalg.eigvals(Phi - Phi @ M @ C))
    )
    np.testing.assert_allclose(np.sort_complex(p.poles), np.sort_complex(f.poles))
    np.testing.assert_allclose(f.continuous_poles, np.log(f.poles) / T)
    assert f.noise.reading == "dual" and f.T == T
    lit = dd.discrete_kalman(A, B, C, Xi, V, T, noise="thesis-literal")
    assert lit.noise.reading == "thesis-literal"
    with pytest.raises(DesignError, match=r"Kalman form 'smoother' must be one of"):
        dd.discrete_kalman(A, B, C, Xi, V, T, form="smoother")  # type: ignore[arg-type]


def test_unreachable_unstable_modes_are_refused():
    A = np.diag([0.5, -1.0])
    with pytest.raises(DesignError, match=r"for the LQ regulator of the toy"):
        dd.discrete_lqr(A, [[0.0], [1.0]], np.eye(2), [[1.0]], 0.1, what="toy")
    with pytest.raises(DesignError, match=r"for the Kalman filter of the toy"):
        dd.discrete_kalman(A, [[1.0], [1.0]], [[0.0, 1.0]], [[1.0]], [[1.0]], 0.1, what="toy")
    # a marginal mode that Q does not weigh: the DARE solution leaves it on the unit circle
    with pytest.raises(DesignError, match=r"spectral radius 1 >= 1"):
        dd.discrete_lqr([[0.0]], [[1.0]], [[0.0]], [[1.0]], 0.1)
    dd._check_stabilising(np.array([0.999999]), "x")  # inside: fine
    with pytest.raises(DesignError, match=r"spectral radius 1 >= 1"):
        dd._check_stabilising(np.array([0.5, 1.0 - 1e-13]), "x")


def test_equivalent_continuous_and_spectral_radius():
    z = np.exp(np.array([-0.5, -1.0 + 2.0j]) * 0.1)
    np.testing.assert_allclose(dd.equivalent_continuous(z, 0.1), [-0.5, -1.0 + 2.0j])
    deadbeat = dd.equivalent_continuous([0.0, 1.0], 0.1)  # a pole at z = 0: -inf, no NaN
    assert deadbeat[0] == complex(-math.inf, 0.0) and deadbeat[1] == 0.0
    assert dd.spectral_radius(np.diag([0.5, -2.0])) == 2.0
    assert dd.spectral_radius([[0.0, -0.5], [0.5, 0.0]]) == pytest.approx(0.5)


# ------------------------------------------------------------------ the compensator


def _recursion(Phi, Gam, G, K, form, v, Y):
    """The observer compensator's equations of 3.12 method (2), step by step."""
    n = Phi.shape[0]
    xh = np.zeros(n)
    out = []
    for k in range(len(v)):
        if form == "filter":
            xf = xh + K @ (Y[k] - xh)
            u = v[k] - G @ xf
            xh = Phi @ xf + Gam @ u
        else:
            u = v[k] - G @ xh
            xh = Phi @ xh + Gam @ u + K @ (Y[k] - xh)
        out.append(float(u[0]))
    return np.array(out)


@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_observer_compensator_matches_its_recursion(form):
    A, B = _plant()
    T = 0.05
    model = dd.zoh(A, B, T)
    reg = dd.discrete_lqr(A, B, np.eye(2), [[1.0]], T)
    kal = dd.discrete_kalman(A, B, np.eye(2), [[1.0]], 0.1 * np.eye(2), T, form=form)
    comp = dd.observer_compensator(model, reg, kal, measured=["a", "b"], output="u")
    assert list(comp.input_labels) == ["v", "a", "b"] and list(comp.output_labels) == ["u"]
    assert list(comp.state_labels) == ["a_hat", "b_hat"] and comp.dt == T
    assert comp.name == "discrete_lqg"
    rng = np.random.default_rng(3)
    N = 12
    v = rng.normal(size=N)
    Y = rng.normal(size=(N, 2))
    expected = _recursion(model.Phi, model.Gamma, reg.gain, kal.gain, form, v, Y)
    x = np.zeros(2)
    got = []
    Ac, Bc, Cc, Dc = (np.asarray(m) for m in (comp.A, comp.B, comp.C, comp.D))
    for k in range(N):
        inp = np.concatenate([[v[k]], Y[k]])
        got.append(float((Cc @ x + Dc @ inp)[0]))
        x = Ac @ x + Bc @ inp
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    with pytest.raises(DesignError, match=r"measured = \['a'\] must name all 2 states"):
        dd.observer_compensator(model, reg, kal, measured=["a"], output="u")


def test_kalman_stabilising_check_and_multi_input_noise(thesis):
    # a marginal mode the process noise does not excite: P = 0, M = 0, the pole stays at 1
    with pytest.raises(DesignError, match=r"Kalman filter of the plant .*spectral radius 1 >= 1"):
        dd.discrete_kalman([[0.0]], [[1.0]], [[1.0]], [[0.0]], [[1.0]], 0.1)
    with pytest.raises(DesignError, match=r"spectral radius 1 >= 1"):
        dd._check_stabilising(np.array([1.0 - 1e-12]), "x")  # at the margin: refused
    # two correlated noise inputs: Qw = Gamma Xi_dt Gamma' as a full matrix product
    A, _ = _plant()
    B = np.array([[1.0, 0.0], [0.5, 2.0]])
    Xi = np.array([[2.0, 0.5], [0.5, 1.0]])
    C, V, T = np.eye(2), np.diag([0.5, 4.0]), 0.05
    f = dd.discrete_kalman(A, B, C, Xi, V, T)
    Phi, Gam = dd.zoh(A, B, T)
    nz = dd.discrete_noise(B, C, Xi, V, T)
    P = f.covariance
    Qw = Gam @ (Xi * T) @ Gam.T
    S = C @ P @ C.T + nz.sensor
    resid = Phi @ P @ Phi.T - P + Qw - Phi @ P @ C.T @ np.linalg.solve(S, C @ P @ Phi.T)
    np.testing.assert_allclose(resid, 0.0, atol=1e-9 * np.abs(P).max())
    # the chapter 3 controller's default sample period is 10 ms (3.12)
    assert dd.discrete_longitudinal(thesis).T == 0.01


def test_discrete_longitudinal_compensator_acts_on_the_speed_error(thesis):
    # K0 (Omega_c - Omega) drives the lag network: the Omega_c and Omega columns are
    # opposite, and the direct term is K0 times the lag's b0 / a0 (= 3/8) times the inner
    # loop's unit feedthrough of its command v (3.11, 3.12 method (2))
    d = dd.discrete_longitudinal(thesis)
    comp = d.compensator
    assert list(comp.input_labels) == ["Omega_c", "Omega", "theta_dot", "theta"]
    B, D = np.asarray(comp.B), np.asarray(comp.D)
    np.testing.assert_array_equal(B[:, 0], -B[:, 1])
    assert D[0, 0] == -D[0, 1]
    lag_d = float(np.asarray(d.lag.D)[0, 0])
    assert lag_d == pytest.approx(3.0 / 8.0)
    assert D[0, 0] == pytest.approx(-0.17 * lag_d, rel=1e-12)
    assert comp.dt == 0.01 and comp.name == "longitudinal_compensator_dt"
    # the lag network's state is driven by Gamma_c K0 e; the inner loop's by B_v D_c K0 e
    nc = np.asarray(d.lag.A).shape[0]
    np.testing.assert_allclose(B[:nc, 0], -0.17 * np.asarray(d.lag.B)[:, 0], rtol=1e-12)
    inner_bv = B[nc:, 0] / (-0.17 * lag_d)
    np.testing.assert_allclose(B[nc:, 2:], np.asarray(comp.B)[nc:, 2:])
    assert np.all(np.isfinite(inner_bv)) and np.any(inner_bv != 0)
    reg, kal = d.lqr, d.kalman
    model = dd.zoh(
        np.asarray(linear.longitudinal_reduced(thesis).A),
        np.asarray(linear.longitudinal_reduced(thesis).B),
        0.01,
    )
    inner = dd.observer_compensator(
        model, reg, kal, measured=["theta_dot", "theta"], output="Gamma_w"
    )
    np.testing.assert_allclose(inner_bv, np.asarray(inner.B)[:, 0], rtol=1e-12)


def test_discrete_lqr_two_inputs():
    A, _ = _plant()
    B = np.array([[1.0, 0.0], [0.5, 2.0]])
    res = dd.discrete_lqr(A, B, np.eye(2), np.diag([1.0, 3.0]), 0.05)
    Phi, Gam = dd.zoh(A, B, 0.05)
    np.testing.assert_allclose(
        np.sort_complex(res.poles), np.sort_complex(np.linalg.eigvals(Phi - Gam @ res.gain))
    )


def test_the_one_zoh_and_dlqr_equal_python_control_to_1e_12():
    """discrete.zoh (used by design.sampled and design.auto) is python-control's c2d
    zero-order hold, and discrete.dlqr_gain (used by discrete_lqr and design.auto) its
    dlqr, to 1e-12 (python-control 0.10, control.c2d and control.dlqr)."""
    from unicyclist.design import auto, sampled
    from unicyclist.design.discrete import dlqr_gain, zoh

    A = np.array([[0.0, 1.0, 0.0], [10.9, -0.2, 0.3], [0.0, 0.0, -4.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.2], [0.0, 4.0]])
    T = 0.01
    d = zoh(A, B, T)
    ref = control.c2d(control.ss(A, B, np.eye(3), np.zeros((3, 2))), T, method="zoh")
    np.testing.assert_allclose(d.Phi, ref.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d.Gamma, ref.B, rtol=1e-12, atol=1e-15)
    for Phi, Gam in (sampled.zoh_pair(A, B, T), auto._zoh(A, B, T)):
        np.testing.assert_array_equal(Phi, d.Phi)
        np.testing.assert_array_equal(Gam, d.Gamma)
    Q, R = np.diag([1.0, 0.1, 0.01]), np.diag([2.0, 0.5])
    G, X = dlqr_gain(d.Phi, d.Gamma, Q, R)
    K, S, _ = control.dlqr(d.Phi, d.Gamma, Q, R)
    np.testing.assert_allclose(G, K, rtol=1e-12, atol=1e-12 * np.max(np.abs(K)))
    np.testing.assert_allclose(X, S, rtol=1e-12, atol=1e-12 * np.max(np.abs(S)))
    np.testing.assert_array_equal(auto._dlqr(d.Phi, d.Gamma, Q, R), G)
