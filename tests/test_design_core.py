"""LQR, Kalman filter and loop closing against closed forms (thesis 3.5.2, 3.7, 4.7.2)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from unicyclist.design import kalman as kalman_mod
from unicyclist.design import loops
from unicyclist.design import lqr as lqr_mod
from unicyclist.errors import DesignError

# ------------------------------------------------------------------ LQR


def test_scalar_lqr_closed_form():
    # x' = a x + b u, cost q x^2 + r u^2: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2,
    # G = b P / r, pole -sqrt(a^2 + b^2 q / r); a=1, b=2, q=3, r=4: P = 3, G = 1.5, pole -2
    res = lqr_mod.lqr([[1.0]], [[2.0]], [[3.0]], [[4.0]])
    assert res.riccati[0, 0] == pytest.approx(3.0, rel=1e-12)
    assert res.gain[0, 0] == pytest.approx(1.5, rel=1e-12)
    assert res.poles[0] == pytest.approx(-2.0, rel=1e-12)
    assert res.stable and res.gain.shape == (1, 1) and res.poles.dtype == complex


def test_double_integrator_lqr_closed_form():
    # x'' = u, Q = diag(1, 0), R = 1: G = [1, sqrt 2], poles (-1 +- j) / sqrt 2
    res = lqr_mod.lqr([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.diag([1.0, 0.0]), 1.0)
    np.testing.assert_allclose(res.gain, [[1.0, np.sqrt(2.0)]], rtol=1e-10)
    np.testing.assert_allclose(res.poles, [(-1 - 1j) / np.sqrt(2), (-1 + 1j) / np.sqrt(2)])
    P = np.array([[np.sqrt(2.0), 1.0], [1.0, np.sqrt(2.0)]])
    np.testing.assert_allclose(res.riccati, P, rtol=1e-10)


def test_lqr_poles_sorted_and_two_inputs():
    A = np.diag([1.0, -3.0, 2.0])
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # mode -3 not driven but stable
    res = lqr_mod.lqr(A, B, np.eye(3), np.diag([1.0, 2.0]))
    assert list(res.poles.real) == sorted(res.poles.real)
    assert res.poles.real[0] == pytest.approx(-3.0)  # the undriven stable mode stays
    # scalar LQR of each driven mode: r = 1 and 2, q = 1
    assert res.gain[0, 0] == pytest.approx(1 + np.sqrt(2.0), rel=1e-10)
    assert res.gain[1, 2] == pytest.approx(2 + np.sqrt(4 + 1 / 2), rel=1e-10)
    assert res.gain[0, 1] == pytest.approx(0.0, abs=1e-12)


def test_lqr_refuses_an_uncontrollable_unstable_mode():
    A = np.diag([-1.0, 0.5])
    with pytest.raises(
        DesignError, match=r"LQR for the roll loop: the mode at s = 0.5\+0j is not "
    ):
        lqr_mod.lqr(A, [[1.0], [0.0]], np.eye(2), 1.0, what="roll loop")
    with pytest.raises(DesignError, match=r"the mode at s = 0\+0j is not controllable"):
        lqr_mod.lqr(np.diag([-1.0, 0.0]), [[1.0], [0.0]], np.eye(2), 1.0)
    # an undriven mode that decays is fine, however slowly
    res = lqr_mod.lqr(np.diag([-1e-6, 0.5]), [[0.0], [1.0]], np.eye(2), 1.0)
    assert res.stable and res.poles[-1].real == pytest.approx(-1e-6)
    res = lqr_mod.lqr(np.diag([-0.5, 0.5]), [[0.0], [1.0]], np.eye(2), 1.0)
    assert res.poles.real[0] == pytest.approx(-np.sqrt(1.25))  # -sqrt(a^2 + b^2 q / r)
    assert res.poles.real[1] == pytest.approx(-0.5)


def test_lqr_no_solution_and_no_stabilising_gain():
    with pytest.raises(DesignError, match=r"Riccati equation has no solution"):
        lqr_mod.lqr([[1.0]], [[1.0]], [[1.0]], [[0.0]])  # R singular
    # a marginal mode that Q does not see: P = 0, G = 0, the pole stays at 0
    with pytest.raises(DesignError, match=r"no stabilising gain .*poles would be 0"):
        lqr_mod.lqr([[0.0]], [[1.0]], [[0.0]], [[1.0]])


def test_result_stability_flags():
    r = lqr_mod.LQRResult(np.zeros((1, 1)), np.array([-1.0 + 0j, 0.0 + 0j]), np.zeros((1, 1)))
    assert not r.stable
    k = kalman_mod.KalmanResult(np.zeros((1, 1)), np.array([-1e-9 + 0j]), np.zeros((1, 1)))
    assert k.stable
    assert not kalman_mod.KalmanResult(np.zeros((1, 1)), np.array([0j]), np.zeros((1, 1))).stable


# ------------------------------------------------------------------ Kalman filter


def test_scalar_kalman_closed_form():
    # x' = a x + g w, y = c x + v: S = v (a + sqrt(a^2 + g^2 xi c^2 / v)) / c^2, H = S c / v;
    # a=1, g=2, c=1, xi=3, v=4: S = 12, H = 3, filter pole a - H c = -2
    res = kalman_mod.kalman([[1.0]], [[2.0]], [[1.0]], [[3.0]], [[4.0]])
    assert res.covariance[0, 0] == pytest.approx(12.0, rel=1e-12)
    assert res.gain[0, 0] == pytest.approx(3.0, rel=1e-12)
    assert res.poles[0] == pytest.approx(-2.0, rel=1e-12)
    assert res.stable
    # c = 2 halves the gain needed per unit of measurement: S = 4 (1 + sqrt(1 + 12)) / 4
    res = kalman_mod.kalman([[1.0]], [[2.0]], [[2.0]], [[3.0]], [[4.0]])
    s = 4.0 * (1 + np.sqrt(1 + 4 * 3 * 4 / 4)) / 4
    assert res.covariance[0, 0] == pytest.approx(s, rel=1e-12)
    assert res.gain[0, 0] == pytest.approx(s * 2 / 4, rel=1e-12)


def test_kalman_is_the_dual_of_lqr():
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    G = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.5]])
    xi, v = np.array([[2.0]]), np.array([[0.5]])
    k = kalman_mod.kalman(A, G, C, xi, v)
    dual = lqr_mod.lqr(A.T, C.T, G @ xi @ G.T, v)
    np.testing.assert_allclose(k.gain, dual.gain.T, rtol=1e-10)
    np.testing.assert_allclose(k.covariance, dual.riccati, rtol=1e-10)
    np.testing.assert_allclose(np.sort_complex(k.poles), np.sort_complex(dual.poles))
    assert list(k.poles.real) == sorted(k.poles.real)
    # two sensors with different noise: H = S C' V^-1
    C2 = np.array([[1.0, 0.0], [0.0, 1.0]])
    V2 = np.diag([0.5, 4.0])
    k2 = kalman_mod.kalman(A, G, C2, xi, V2)
    np.testing.assert_allclose(k2.gain, k2.covariance @ C2.T @ np.linalg.inv(V2), rtol=1e-12)
    res = A @ k2.covariance + k2.covariance @ A.T + G @ xi @ G.T
    res -= k2.covariance @ C2.T @ np.linalg.inv(V2) @ C2 @ k2.covariance
    np.testing.assert_allclose(res, 0.0, atol=1e-9)


def test_kalman_refuses_an_unobservable_unstable_mode_and_bad_noise():
    A = np.diag([-1.0, 0.5])
    with pytest.raises(DesignError, match=r"Kalman filter for the yaw: the mode at s = 0.5\+0j is"):
        kalman_mod.kalman(A, np.eye(2), [[1.0, 0.0]], np.eye(2), 1.0, what="yaw")
    with pytest.raises(DesignError, match=r"mode at s = 0\+0j is not observable"):
        kalman_mod.kalman(np.diag([-1.0, 0.0]), np.eye(2), [[1.0, 0.0]], np.eye(2), 1.0)
    res = kalman_mod.kalman(np.diag([-0.5, 0.5]), np.eye(2), [[0.0, 1.0]], np.eye(2), 1.0)
    assert res.poles.real[0] == pytest.approx(-np.sqrt(1.25), rel=1e-9)
    assert res.poles.real[1] == pytest.approx(-0.5)
    with pytest.raises(DesignError, match=r"Riccati equation has no solution"):
        kalman_mod.kalman([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(DesignError, match=r"no stable filter .*poles would be 0"):
        kalman_mod.kalman([[0.0]], [[1.0]], [[1.0]], [[0.0]], [[1.0]])


# ------------------------------------------------------------------ closing loops


def _plant():
    # two states, outputs y1 = x1 and y2 = x1 + x2, inputs u (driven) and F (external)
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0, 1.0], [1.0, 0.5]])
    C = np.array([[1.0, 0.0], [1.0, 1.0]])
    return control.ss(
        A,
        B,
        C,
        np.zeros((2, 2)),
        states=["x1", "x2"],
        inputs=["u", "F"],
        outputs=["y1", "y2"],
        name="plant",
    )


def test_close_loop_by_names_hand_computed():
    # compensator: xk' = -5 xk + 2 y2 + 3 r ; u = 7 xk + 11 y2 + 13 r
    comp = control.ss(
        [[-5.0]],
        [[2.0, 3.0]],
        [[7.0]],
        [[11.0, 13.0]],
        states=["xk"],
        inputs=["y2", "r"],
        outputs=["u"],
        name="comp",
    )
    cl = loops.close_loop(_plant(), comp)
    # u = 7 xk + 11 (x1 + x2) + 13 r drives B[:, 0] = [0, 1]
    A = np.array([[0.0, 1.0, 0.0], [-2.0 + 11.0, -3.0 + 11.0, 7.0], [2.0, 2.0, -5.0]])
    B = np.array([[0.0, 1.0], [13.0, 0.5], [3.0, 0.0]])  # inputs r, then external F
    C = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [11.0, 11.0, 7.0]])
    D = np.array([[0.0, 0.0], [0.0, 0.0], [13.0, 0.0]])
    np.testing.assert_allclose(cl.A, A)
    np.testing.assert_allclose(cl.B, B)
    np.testing.assert_allclose(cl.C, C)
    np.testing.assert_allclose(cl.D, D)
    assert list(cl.input_labels) == ["r", "F"]
    assert list(cl.output_labels) == ["y1", "y2", "u"]
    assert list(cl.state_labels) == ["x1", "x2", "xk"]
    assert cl.name == "plant+comp"


def test_close_loop_static_gain_and_errors():
    gain = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 1)),
        np.zeros((1, 0)),
        [[-4.0]],
        inputs=["y1"],
        outputs=["u"],
        name="k",
    )
    cl = loops.close_loop(_plant(), gain)
    np.testing.assert_allclose(cl.A, [[0.0, 1.0], [-6.0, -3.0]])
    np.testing.assert_allclose(cl.B, [[1.0], [0.5]])  # only F is left
    assert loops.poles(cl) == pytest.approx(np.sort(np.roots([1.0, 3.0, 6.0])))
    assert loops.is_stable(cl) and loops.is_stable(cl, margin=1.4)
    assert not loops.is_stable(cl, margin=1.5)  # real parts -1.5
    bad = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 1)),
        np.zeros((1, 0)),
        [[1.0]],
        inputs=["y1"],
        outputs=["Gamma"],
        name="k",
    )
    with pytest.raises(DesignError, match=r"compensator output 'Gamma' is not a plant input"):
        loops.close_loop(_plant(), bad)
    p = _plant()
    fed = control.ss(p.A, p.B, p.C, np.ones((2, 2)), inputs=["u", "F"], outputs=["y1", "y2"])
    with pytest.raises(DesignError, match=r"without direct feedthrough"):
        loops.close_loop(fed, gain)


def test_poles_sorted_by_real_part_then_imaginary():
    sys = control.ss(
        np.array([[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        np.zeros((3, 1)),
        np.eye(3),
        0,
    )
    np.testing.assert_allclose(loops.poles(sys), [-1.0, -2j, 2j], atol=1e-12)
    assert not loops.is_stable(sys)


def test_close_loop_mimo_against_its_equations():
    """Two measured outputs, two driven inputs, a reference and an external input; three
    plant outputs from two states: the closed loop's derivatives and outputs at random
    points are those of the plant and compensator equations evaluated by hand."""
    rng = np.random.default_rng(5)
    Ap, Bp = rng.normal(size=(2, 2)), rng.normal(size=(2, 3))
    Cp = rng.normal(size=(3, 2))
    plant = control.ss(
        Ap,
        Bp,
        Cp,
        np.zeros((3, 3)),
        states=["x1", "x2"],
        inputs=["u1", "F", "u2"],
        outputs=["y1", "y2", "y3"],
        name="p",
    )
    Ak, Bk = rng.normal(size=(2, 2)), rng.normal(size=(2, 3))
    Ck, Dk = rng.normal(size=(2, 2)), rng.normal(size=(2, 3))
    comp = control.ss(
        Ak,
        Bk,
        Ck,
        Dk,
        states=["k1", "k2"],
        inputs=["y3", "r", "y1"],
        outputs=["u2", "u1"],
        name="k",
    )
    cl = loops.close_loop(plant, comp)
    assert list(cl.input_labels) == ["r", "F"]
    assert list(cl.output_labels) == ["y1", "y2", "y3", "u2", "u1"]
    for _ in range(3):
        x, xk = rng.normal(size=2), rng.normal(size=2)
        r, F = rng.normal(), rng.normal()
        y = Cp @ x
        v = np.array([y[2], r, y[0]])  # compensator inputs in its order
        u2, u1 = Ck @ xk + Dk @ v
        xdot = Ap @ x + Bp @ np.array([u1, F, u2])
        xkdot = Ak @ xk + Bk @ v
        z = np.concatenate([x, xk])
        w = np.array([r, F])
        np.testing.assert_allclose(cl.A @ z + cl.B @ w, np.concatenate([xdot, xkdot]))
        np.testing.assert_allclose(cl.C @ z + cl.D @ w, np.concatenate([y, [u2, u1]]))


def test_is_stable_default_margin_is_zero():
    slow = control.ss([[-0.5]], [[1.0]], [[1.0]], 0)
    assert loops.is_stable(slow) and not loops.is_stable(control.ss([[0.0]], [[1.0]], [[1.0]], 0))


def test_marginal_threshold_of_the_uncontrollable_mode():
    # a mode at -1e-12 counts as marginal (not stable enough to leave alone)
    A = np.diag([-1e-12, 1.0])
    with pytest.raises(DesignError, match=r"is not controllable"):
        lqr_mod.lqr(A, [[0.0], [1.0]], np.eye(2), [[1.0]])
    with pytest.raises(DesignError, match=r"is not observable"):
        kalman_mod.kalman(A, np.eye(2), [[0.0, 1.0]], np.eye(2), [[1.0]])


def test_kalman_with_correlated_multi_input_noise():
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    G = np.array([[1.0, 0.0], [0.5, 2.0]])
    Xi = np.array([[2.0, 0.5], [0.5, 1.0]])
    C = np.eye(2)
    V = np.diag([0.5, 4.0])
    k = kalman_mod.kalman(A, G, C, Xi, V)
    S = k.covariance
    resid = A @ S + S @ A.T + G @ Xi @ G.T - S @ C.T @ np.linalg.inv(V) @ C @ S
    np.testing.assert_allclose(resid, 0.0, atol=1e-9)
    np.testing.assert_allclose(
        np.sort_complex(k.poles), np.sort_complex(np.linalg.eigvals(A - k.gain @ C))
    )
    r = lqr_mod.lqr(A, G, np.eye(2), np.array([[1.0, 0.2], [0.2, 2.0]]))
    np.testing.assert_allclose(
        np.sort_complex(r.poles), np.sort_complex(np.linalg.eigvals(A - G @ r.gain))
    )
