"""Discrete-time controllers (thesis 3.12): zero-order hold, discrete LQR and Kalman."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist import linear
from unicyclist.design import discrete as D
from unicyclist.errors import DesignError
from unicyclist.params import preset


@pytest.fixture(scope="module")
def lat():
    """Thesis reduced lateral plant at 2 rad/s and its weights (4.7.2)."""
    s = linear.lateral_reduced(preset("thesis"), 2.0)
    return {
        "A": np.asarray(s.A),
        "B": np.asarray(s.B),
        "Q": np.eye(3),
        "R": 100.0,
        "Xi": 1.0,
        "V": np.diag([10.0, 1.0, 10.0]),
    }


# ----------------------------------------------------------------- closed-form cases


def test_zoh_scalar_closed_form():
    a, b, T = -2.0, 3.0, 0.1
    d = D.zoh([[a]], [[b]], T)
    assert d.Phi[0, 0] == pytest.approx(math.exp(a * T), rel=1e-14)
    assert d.Gamma[0, 0] == pytest.approx((math.exp(a * T) - 1) / a * b, rel=1e-13)


def test_zoh_double_integrator_singular_A():
    T = 0.05
    d = D.zoh([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], T)
    np.testing.assert_allclose(d.Phi, [[1.0, T], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(d.Gamma, [[T**2 / 2], [T]], atol=1e-15)


def test_zoh_matches_python_control(lat):
    sys = control.ss(lat["A"], lat["B"], np.eye(3), np.zeros((3, 1)))
    ref = control.sample_system(sys, 0.01, method="zoh")
    d = D.zoh(lat["A"], lat["B"], 0.01)
    np.testing.assert_allclose(d.Phi, ref.A, atol=1e-13)
    np.testing.assert_allclose(d.Gamma, ref.B, atol=1e-13)


def test_discrete_weights_formula():
    B = np.array([[0.0], [2.0]])
    Q = np.diag([1.0, 3.0])
    w = D.discrete_weights(B, Q, 5.0, 0.1)
    np.testing.assert_allclose(w.Q, Q * 0.1)
    # 3.12.2: (R + B'QB T^2/3) T = (5 + 12 * 0.01 / 3) * 0.1
    assert w.R[0, 0] == pytest.approx((5 + 12 * 0.01 / 3) * 0.1)


def test_discrete_noise_is_the_conformable_dual():
    B = np.array([[0.0], [0.0], [3.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])  # p = 2 measurements
    n = D.discrete_noise(B, C, 2.0, np.eye(2), 0.1)
    assert n.process[0, 0] == pytest.approx(0.2)
    cb = C @ B
    np.testing.assert_allclose(n.sensor, (np.eye(2) + cb @ cb.T * 2.0 * 0.01 / 3) * 0.1)


# ----------------------------------------------------------------- consistency checks


def test_discretise_keeps_names_and_sample_time():
    sys = linear.lateral_reduced(preset("thesis"), 2.0)
    d = D.discretise(sys, 0.01)
    assert d.dt == 0.01
    assert list(d.state_labels) == list(sys.state_labels)
    assert list(d.input_labels) == list(sys.input_labels)
    assert list(d.output_labels) == list(sys.output_labels)
    with pytest.raises(DesignError, match="already discrete"):
        D.discretise(d, 0.01)
    with pytest.raises(DesignError, match="StateSpace"):
        D.discretise("not a system", 0.01)  # type: ignore[arg-type]


def test_discrete_lqr_matches_dlqr(lat):
    r = D.discrete_lqr(lat["A"], lat["B"], lat["Q"], lat["R"], 0.01)
    d = D.zoh(lat["A"], lat["B"], 0.01)
    K, _, E = control.dlqr(d.Phi, d.Gamma, r.weights.Q, r.weights.R)
    np.testing.assert_allclose(r.gain, K, rtol=1e-10)
    assert np.all(np.abs(r.poles) < 1)
    np.testing.assert_allclose(np.sort_complex(r.poles), np.sort_complex(E), rtol=1e-10)


def test_kalman_forms_and_python_control(lat):
    """python-control's dlqe returns the predictor gain L = Phi M."""
    k = D.discrete_kalman(lat["A"], lat["B"], np.eye(3), lat["Xi"], lat["V"], 0.01)
    assert k.form == "filter"
    np.testing.assert_array_equal(k.gain, k.filter_gain)
    d = D.zoh(lat["A"], lat["B"], 0.01)
    L, _, _ = control.dlqe(d.Phi, d.Gamma, np.eye(3), k.noise.process, k.noise.sensor)
    np.testing.assert_allclose(k.predictor_gain, L, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(k.predictor_gain, d.Phi @ k.filter_gain, atol=1e-15)
    # same error poles in both forms: eig(Phi - L C) = eig(Phi (I - M C))
    z2 = np.linalg.eigvals(d.Phi @ (np.eye(3) - k.filter_gain))
    np.testing.assert_allclose(np.sort_complex(k.poles), np.sort_complex(z2), atol=1e-12)
    p = D.discrete_kalman(
        lat["A"], lat["B"], np.eye(3), lat["Xi"], lat["V"], 0.01, form="predictor"
    )
    assert p.form == "predictor"
    np.testing.assert_array_equal(p.gain, p.predictor_gain)


def test_filter_gain_is_measurement_update(lat):
    """M minimises the a-posteriori covariance: P+ = (I - M C) P is the Joseph form."""
    k = D.discrete_kalman(lat["A"], lat["B"], np.eye(3), lat["Xi"], lat["V"], 0.01)
    P, M, V = k.covariance, k.filter_gain, k.noise.sensor
    I = np.eye(3)
    joseph = (I - M) @ P @ (I - M).T + M @ V @ M.T
    np.testing.assert_allclose(joseph, (I - M) @ P, rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("which", ["lqr", "kalman"])
def test_discrete_poles_converge_to_continuous(lat, which):
    """3.12: the discrete designs tend to the continuous ones as T -> 0 (error ~ T)."""
    A, B = lat["A"], lat["B"]
    if which == "lqr":
        K, _, _ = control.lqr(A, B, lat["Q"], lat["R"])
        cont = np.linalg.eigvals(A - B @ K)
    else:
        H, _, _ = control.lqe(A, B, np.eye(3), lat["Xi"], lat["V"])
        cont = np.linalg.eigvals(A - H)
    errs = []
    for T in (0.04, 0.01, 0.0025):
        if which == "lqr":
            s = D.discrete_lqr(A, B, lat["Q"], lat["R"], T).continuous_poles
        else:
            s = D.discrete_kalman(A, B, np.eye(3), lat["Xi"], lat["V"], T).continuous_poles
        errs.append(np.max(np.abs(np.sort_complex(s) - np.sort_complex(cont))))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.01 * np.max(np.abs(cont))
    # at least first order in T (with the weights of 3.12.2 it is nearer second order)
    assert errs[1] / errs[2] > 3


def test_kalman_gain_over_T_tends_to_continuous(lat):
    A, B = lat["A"], lat["B"]
    H, _, _ = control.lqe(A, B, np.eye(3), lat["Xi"], lat["V"])
    T = 1e-4
    k = D.discrete_kalman(A, B, np.eye(3), lat["Xi"], lat["V"], T)
    np.testing.assert_allclose(k.filter_gain / T, H, rtol=1e-2, atol=2e-2)
    r = D.discrete_lqr(A, B, lat["Q"], lat["R"], T)
    K, _, _ = control.lqr(A, B, lat["Q"], lat["R"])
    np.testing.assert_allclose(r.gain, K, rtol=1e-3)


def _lqg_heading_compensator(p, W, spec_heading=-0.06):
    """A continuous lateral LQG compensator with heading loop, built here (4.9): inputs
    psi_c and the measured phi_dot, phi, psi_dot, psi; output Gamma_t."""
    red = linear.lateral_reduced(p, W)
    A, B = np.asarray(red.A), np.asarray(red.B)
    G, _, _ = control.lqr(A, B, np.eye(3), 100.0)
    H, _, _ = control.lqe(A, B, np.eye(3), 1.0, np.diag([10.0, 1.0, 10.0]))
    Ak = A - B @ G - H
    # u = -G xh + K (psi_c - psi);  xh' = Ak xh + H y + B K (psi_c - psi)
    k = spec_heading
    Bk = np.hstack([B * k, H, -B * k])
    Dk = np.hstack([[[k]], np.zeros((1, 3)), [[-k]]])
    return control.ss(
        Ak,
        Bk,
        -G,
        Dk,
        inputs=["psi_c", "phi_dot", "phi", "psi_dot", "psi"],
        outputs=["Gamma_t"],
        states=["phi_dot_hat", "phi_hat", "psi_dot_hat"],
        name="comp",
    )


def _loop_matrix(Ap, Bp, comp, measured_rows):
    Ak, Bk, Ck, Dk = (np.asarray(m) for m in (comp.A, comp.B, comp.C, comp.D))
    Cm = np.eye(Ap.shape[0])[measured_rows]  # phi_dot, phi, psi_dot, psi
    Bm, Dm = Bk[:, 1:], Dk[:, 1:]
    return np.block([[Ap + Bp @ Dm @ Cm, Bp @ Ck], [Bm @ Cm, Ak]])


def test_zoh_compensator_method_1_converges_and_parts():
    """3.12 method (1): the ZOH'd continuous compensator with the ZOH'd plant tends to
    the continuous closed loop as T -> 0 and parts from it (here: goes unstable) as T
    grows."""
    p = preset("thesis")
    comp = _lqg_heading_compensator(p, 2.0)
    plant = linear.lateral_heading(p, 2.0)
    A, B = np.asarray(plant.A), np.asarray(plant.B)[:, [0]]
    keep = [0, 1, 2, 4]  # drop eta_dot: it drives nothing (a fixed s = 0, z = 1 mode)
    Ar, Br = A[np.ix_(keep, keep)], B[keep]
    cont = np.linalg.eigvals(_loop_matrix(Ar, Br, comp, [0, 1, 2, 3]))
    errs = {}
    for T in (0.004, 0.001, 0.2):
        dp = D.zoh(Ar, Br, T)
        dk = D.discretise(comp, T)
        z = np.linalg.eigvals(_loop_matrix(dp.Phi, dp.Gamma, dk, [0, 1, 2, 3]))
        s = D.equivalent_continuous(z, T)
        errs[T] = (np.max(np.abs(np.sort_complex(s) - np.sort_complex(cont))), max(abs(z)))
    # first order in T, and slow for the 30 rad/s filter pole (T |s| matters)
    assert errs[0.001][0] < errs[0.004][0] / 2
    assert errs[0.001][0] < 0.05 * np.max(np.abs(cont))
    assert errs[0.001][1] < 1 and errs[0.004][1] < 1
    assert errs[0.2][1] > 1  # at 5 Hz the 30 rad/s filter pole is lost: unstable


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize("T", [0.0, -0.01, math.nan, math.inf, True, "0.01"])
def test_bad_sample_period(T):
    with pytest.raises(DesignError, match="sample period"):
        D.zoh([[0.0]], [[1.0]], T)


def test_bad_shapes():
    with pytest.raises(DesignError, match="B has shape"):
        D.zoh(np.eye(2), np.ones((3, 1)), 0.1)
    with pytest.raises(DesignError, match="Q has shape"):
        D.discrete_weights(np.ones((2, 1)), np.eye(3), 1.0, 0.1)
    with pytest.raises(DesignError, match="Kalman form"):
        D.discrete_kalman(np.eye(2), np.ones((2, 1)), np.eye(2), 1.0, np.eye(2), 0.1, form="x")  # type: ignore[arg-type]


def test_unstabilisable_plant_gets_design_error():
    # an unstable mode the input cannot reach
    with pytest.raises(DesignError, match="Riccati"):
        D.discrete_lqr(np.diag([1.0, -1.0]), [[0.0], [1.0]], np.eye(2), 1.0, 0.1)


# ----------------------------------------------------------------- properties


@settings(max_examples=30, deadline=None)
@given(
    a=st.lists(st.floats(-5, 5), min_size=4, max_size=4),
    b=st.lists(st.floats(-5, 5), min_size=2, max_size=2),
    T=st.floats(1e-3, 0.2),
)
def test_zoh_semigroup(a, b, T):
    """Holding u for 2T equals two holds of T: Phi(2T) = Phi^2, Gamma(2T) = Phi Gamma + Gamma."""
    A = np.array(a).reshape(2, 2)
    B = np.array(b).reshape(2, 1)
    one, two = D.zoh(A, B, T), D.zoh(A, B, 2 * T)
    np.testing.assert_allclose(two.Phi, one.Phi @ one.Phi, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(two.Gamma, one.Phi @ one.Gamma + one.Gamma, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(one.Phi, scipy.linalg.expm(A * T), rtol=1e-12, atol=1e-14)


# ----------------------------------------------------------------- method (2) compensators


def _sorted_poles(sys) -> np.ndarray:
    return np.sort_complex(np.linalg.eigvals(np.asarray(sys.A)))


def test_observer_compensator_matches_the_schedule_closed_loop():
    """Two independent assemblies of the discrete lateral loop agree: the generic
    observer compensator with a heading loop, closed by signal names, and the closed-loop
    matrix of :func:`unicyclist.design.schedule.frozen_closed_loop`."""
    from unicyclist.design import schedule as S
    from unicyclist.design.lateral import drop_turntable_mode
    from unicyclist.design.loops import close_loop

    p = preset("thesis")
    k = -0.06
    for form in ("filter", "predictor"):
        d = S.design_point(p, 3.0, form=form)
        red = D.zoh(
            *(
                np.asarray(m)
                for m in (linear.lateral_reduced(p, 3.0).A, linear.lateral_reduced(p, 3.0).B)
            ),
            0.01,
        )
        inner = D.observer_compensator(
            red, d.lqr, d.kalman, measured=["phi_dot", "phi", "psi_dot"], output="Gamma_t"
        )
        # heading loop: v = k (psi_c - psi)
        A, B, C, Dm = (np.asarray(m) for m in (inner.A, inner.B, inner.C, inner.D))
        comp = control.ss(
            A,
            np.hstack([B[:, :1] * k, B[:, 1:], -B[:, :1] * k]),
            C,
            np.hstack([Dm[:, :1] * k, Dm[:, 1:], -Dm[:, :1] * k]),
            0.01,
            inputs=["psi_c", "phi_dot", "phi", "psi_dot", "psi"],
            outputs=["Gamma_t"],
            states=list(inner.state_labels),
        )
        plant = D.discretise(drop_turntable_mode(linear.lateral_heading(p, 3.0)), 0.01)
        cl = close_loop(plant, comp)
        z = S.frozen_eigenvalues(
            S.lateral_discrete_model(p, 3.0, 0.01), S.ScheduledGains.from_design(d), k
        )
        np.testing.assert_allclose(_sorted_poles(cl), np.sort_complex(z), atol=1e-10)


def test_longitudinal_method_2_converges_and_keeps_the_filter_poles():
    """3.12 for the chapter 3 controller: the discrete redesign tends to the continuous
    closed loop, and at 100 Hz its filter poles (-9.34, -7.12 continuous, 3.7) sit where
    the continuous ones are."""
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.design.loops import close_loop

    p = preset("thesis")
    d = design_longitudinal(p)
    cont = d.closed_loop_poles
    errs = []
    for T in (0.04, 0.01, 0.0025):
        dl = D.discrete_longitudinal(p, None, T)
        assert dl.compensator.dt == T
        cl = close_loop(D.discretise(d.plant, T), dl.compensator)
        z = np.linalg.eigvals(np.asarray(cl.A))
        assert np.max(np.abs(z)) < 1
        s = D.equivalent_continuous(z, T)
        errs.append(max(min(abs(c - x) for x in s) for c in cont))
        if T == 0.01:
            for f in d.kalman.poles:
                assert min(abs(f - x) for x in s) < 0.01 * abs(f)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.05 * np.max(np.abs(cont))


def test_longitudinal_method_1_stable_at_100_hz_converges_slowly():
    """The ZOH'd chapter 3 compensator is stable at 100 Hz but its closely spaced poles
    (-9.34, -8.07, -7.12) are far off there; it reaches the continuous loop only at very
    small T."""
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.design.loops import close_loop

    d = design_longitudinal(preset("thesis"))
    cont = d.closed_loop_poles
    err = {}
    for T in (0.01, 1e-5):
        cl = close_loop(D.discretise(d.plant, T), D.discretise(d.compensator, T))
        z = np.linalg.eigvals(np.asarray(cl.A))
        assert np.max(np.abs(z)) < 1
        s = D.equivalent_continuous(z, T)
        err[T] = max(min(abs(c - x) for x in s) for c in cont)
    assert err[0.01] > 0.5
    assert err[1e-5] < 0.02 * np.max(np.abs(cont))
