"""Loops of the chapter 3 and 4 designs against block-diagram algebra at test frequencies.

Each closed loop and compensator that the designs build by matrix assembly is evaluated
here at a few complex frequencies s and compared with the same signal relations solved
directly (figure 3.8.1 and equation 3.11 for the longitudinal controller, figure 4.8.2.1
and 4.9 for the lateral one): so a sign, a dropped term or a wrong block in the assembly
shows as a wrong frequency response, whatever the published poles.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg

from unicyclist import linear
from unicyclist.design.lateral import design_lateral, drop_turntable_mode
from unicyclist.design.longitudinal import design_longitudinal, design_ltr, lag_network
from unicyclist.design.spec import LateralSpec, LongitudinalSpec

from .robots import hobby_robot

FREQS = (0.3j, 1.0 + 2.0j, 7.0j, -0.4 + 0.5j)


def _fr(sys, s):
    """C (sI - A)^-1 B + D, outputs x inputs, by a linear solve (not python-control)."""
    A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def _col(sys, name, s):
    """Frequency response of the plant's states to one of its inputs, as a vector."""
    return _fr(sys, s)[:, list(sys.input_labels).index(name)]


def _lag(spec, s):
    b0, b1 = spec.lag_numerator
    a0, a1 = spec.lag_denominator
    return (b0 * s + b1) / (a0 * s + a1)


# ------------------------------------------------------------------ chapter 3


@pytest.fixture(scope="module", params=["thesis", "hobby"])
def lon(request, thesis, spec):
    if request.param == "thesis":
        return thesis, spec.longitudinal, design_longitudinal(thesis, spec.longitudinal)
    # another robot and a lag network, weights and gain that are not the thesis's
    s = LongitudinalSpec(
        Q=np.diag([2.0, 5.0]),
        R=30.0,
        lag_numerator=(2.0, 7.0),
        lag_denominator=(5.0, 4.0),
        outer_gain=-0.05,
    )
    p = hobby_robot()
    return p, s, design_longitudinal(p, s)


def test_lag_network_any_coefficients():
    # 3.6: K1(s) = (b0 s + b1) / (a0 s + a1), here with four different coefficients
    s_ = LongitudinalSpec(lag_numerator=(2.0, 7.0), lag_denominator=(5.0, 4.0))
    lag = lag_network(s_)
    for s in FREQS:
        assert _fr(lag, s)[0, 0] == pytest.approx((2 * s + 7) / (5 * s + 4), rel=1e-12)


def test_longitudinal_inner_loop(lon):
    # 3.6: Gamma_w = u - g [theta_dot, theta]; states = P(s) Gamma_w, P the plant's
    # [Omega, theta_dot, theta] response to Gamma_w
    p, _, d = lon
    plant = linear.longitudinal(p)
    g = d.lqr.gain.ravel()
    for s in FREQS:
        P = _col(plant, "Gamma_w", s)
        gamma = 1.0 / (1.0 + g @ P[1:])
        np.testing.assert_allclose(_fr(d.inner_loop, s)[:, 0], P * gamma, rtol=1e-9)
        # figure 3.6.1: Omega / u
        assert _fr(d.uncompensated_loop, s)[0, 0] == pytest.approx(P[0] * gamma, rel=1e-9)
        # figure 3.6.4: K0 K1(s) Omega / u
        want = d.outer_gain * _lag(lon[1], s) * P[0] * gamma
        assert _fr(d.compensated_loop, s)[0, 0] == pytest.approx(want, rel=1e-9)


def _lon_compensator(d, spec, s):
    """Gamma_w per unit of [Omega_c, Omega, theta_dot, theta] from 3.11 solved directly:
    Gamma = K0 K1 (Omega_c - Omega) - g x_hat,
    (sI - A_lr + H) x_hat = B_lr Gamma + H y   (the filter driven by the torque)."""
    A_lr, B_lr = np.asarray(d.reduced_plant.A), np.asarray(d.reduced_plant.B)
    g, H = d.lqr.gain.reshape(1, 2), d.kalman.gain
    M = np.zeros((3, 3), complex)
    M[0, 0], M[0, 1:] = 1.0, g[0]
    M[1:, 0] = -B_lr[:, 0]
    M[1:, 1:] = s * np.eye(2) - A_lr + H
    k = d.outer_gain * _lag(spec, s)
    out = []
    for rhs in (
        np.r_[k, 0.0, 0.0],
        np.r_[-k, 0.0, 0.0],
        np.r_[0.0, H[:, 0]],
        np.r_[0.0, H[:, 1]],
    ):
        out.append(np.linalg.solve(M, rhs)[0])
    return np.array(out)


def test_longitudinal_compensator(lon):
    _, spec_, d = lon
    for s in FREQS:
        np.testing.assert_allclose(
            _fr(d.compensator, s)[0], _lon_compensator(d, spec_, s), rtol=1e-9
        )


def test_longitudinal_closed_loops(lon):
    # 3.8, 3.9: plant states = P(s) Gamma_w, Gamma_w from the compensator (with the filter)
    # or from true-state feedback (3.6); Omega_c -> [Omega, theta_dot, theta, Gamma_w]
    p, spec_, d = lon
    plant = linear.longitudinal(p)
    g = d.lqr.gain.ravel()
    for s in FREQS:
        P = _col(plant, "Gamma_w", s)
        k = d.outer_gain * _lag(spec_, s)
        K = _lon_compensator(d, spec_, s)  # on [Omega_c, Omega, theta_dot, theta]
        gamma = K[0] / (1.0 - K[1:] @ P)
        want = np.r_[P * gamma, gamma]
        got = _fr(d.closed_loop, s)[:, list(d.closed_loop.input_labels).index("Omega_c")]
        np.testing.assert_allclose(got, want, rtol=1e-8)
        # true states fed back: Gamma = k (Omega_c - Omega) - g [theta_dot, theta]
        gamma = k / (1.0 + k * P[0] + g @ P[1:])
        got = _fr(d.closed_loop_lqr, s)[:, list(d.closed_loop_lqr.input_labels).index("Omega_c")]
        np.testing.assert_allclose(got, np.r_[P * gamma, gamma], rtol=1e-8)


def _marginal():
    # poles at s = 0 and s = -1: not asymptotically stable
    return control.ss(np.diag([0.0, -1.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))


def test_stable_means_strictly_left_half_plane(thesis, spec):
    d = design_longitudinal(thesis, spec.longitudinal)
    assert d.stable
    assert not dataclasses.replace(d, closed_loop=_marginal()).stable
    ltr = design_ltr(thesis)
    assert ltr.stable
    assert not dataclasses.replace(ltr, closed_loop=_marginal()).stable
    half = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]])  # pole at s = +0.5
    assert not dataclasses.replace(ltr, closed_loop=half).stable
    assert not dataclasses.replace(d, closed_loop=half).stable
    lat = design_lateral(thesis, spec.lateral)
    assert lat.stable
    assert not dataclasses.replace(lat, closed_loop=_marginal()).stable


def _care(A, B, Q, R):
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(np.atleast_2d(R), B.T @ P)


@pytest.mark.parametrize(
    ("kwargs", "xi", "v", "rho"),
    [
        ({}, 1.0, 1.0, 1e-6),
        (
            {"filter_intensity": 3.0, "sensor_intensity": 0.5, "recovery_weight": 1e-3},
            3.0,
            0.5,
            1e-3,
        ),
    ],
)
def test_ltr_design_against_riccati(thesis, kwargs, xi, v, rho):
    # 3.1: Kalman filter with process noise at the plant input and the tachometer as the
    # only sensor; cheap-control regulator Q = C'C, R = rho (the documented defaults:
    # unit intensities, rho = 1e-6); each gain from scipy's Riccati solver
    plant = linear.longitudinal(thesis)
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    C = np.array([[1.0, 0.0, 0.0]])  # Omega, the wheel tachometer
    G = _care(A, B, C.T @ C, np.array([[rho]]))
    H = _care(A.T, C.T, xi * B @ B.T, np.array([[v]])).T
    ltr = design_ltr(thesis, **kwargs)
    assert ltr.recovery_weight == rho
    np.testing.assert_allclose(ltr.lqr.gain, G, rtol=1e-6)
    np.testing.assert_allclose(ltr.kalman.gain, H, rtol=1e-6)
    for s in FREQS:
        # K(s) = G (sI - A + BG + HC)^-1 H on e = Omega_c - Omega; loop L = P K
        K = (G @ np.linalg.solve(s * np.eye(3) - A + B @ G + H @ C, H))[0, 0]
        assert _fr(ltr.compensator, s)[0, 0] == pytest.approx(K, rel=1e-6)
        L = _col(plant, "Gamma_w", s)[0] * K
        assert _fr(ltr.closed_loop, s)[0, 0] == pytest.approx(L / (1 + L), rel=1e-6)


# ------------------------------------------------------------------ chapter 4

Y_LAT = [0, 1, 2, 4]  # phi_dot, phi, psi_dot, psi among the lateral-with-heading states


@pytest.fixture(scope="module", params=["thesis", "hobby"])
def lat(request, thesis, spec):
    if request.param == "thesis":
        return thesis, design_lateral(thesis, spec.lateral)
    s = LateralSpec(
        wheel_speed=3.5,
        Q=np.diag([1.0, 4.0, 2.0]),
        R=20.0,
        sensor_covariance=np.diag([5.0, 2.0, 8.0]),
        heading_gain=-0.02,
    )
    p = hobby_robot()
    return p, design_lateral(p, s)


def _lat_compensator(d, s):
    """Gamma_t per unit of [psi_c, phi_dot, phi, psi_dot, psi] from 4.9 solved directly:
    Gamma = K_psi (psi_c - psi) - G x_hat,  (sI - A_lr + H) x_hat = B_lr Gamma + H y."""
    A_lr, B_lr = np.asarray(d.reduced_plant.A), np.asarray(d.reduced_plant.B)
    G, H, k = d.lqr.gain.reshape(1, 3), d.kalman.gain, d.heading_gain
    M = np.zeros((4, 4), complex)
    M[0, 0], M[0, 1:] = 1.0, G[0]
    M[1:, 0] = -B_lr[:, 0]
    M[1:, 1:] = s * np.eye(3) - A_lr + H
    rhs = [np.r_[k, 0, 0, 0], *(np.r_[0.0, H[:, j]] for j in range(3)), np.r_[-k, 0, 0, 0]]
    return np.array([np.linalg.solve(M, r)[0] for r in rhs])


def test_lateral_compensator(lat):
    _, d = lat
    assert list(d.compensator.input_labels) == ["psi_c", "phi_dot", "phi", "psi_dot", "psi"]
    for s in FREQS:
        np.testing.assert_allclose(_fr(d.compensator, s)[0], _lat_compensator(d, s), rtol=1e-9)


def test_lateral_inner_loops(lat):
    # 4.7.2.1: Gamma_t = u - G x on the reduced plant; 4.8.1: Gamma_t = u - G x_hat on
    # the four-state lateral plant with the filter fed by [phi_dot, phi, psi_dot]
    p, d = lat
    G = d.lqr.gain.ravel()
    red = linear.lateral_reduced(p, d.wheel_speed)
    plant4 = linear.lateral(p, d.wheel_speed)
    for s in FREQS:
        P = _col(red, "Gamma_t", s)
        np.testing.assert_allclose(_fr(d.inner_loop_lqr, s)[:, 0], P / (1 + G @ P), rtol=1e-9)
        P4 = _col(plant4, "Gamma_t", s)
        K = _lat_compensator(d, s)
        # u enters as K_psi psi_c does (into the torque and so into the filter)
        gamma = K[0] / d.heading_gain / (1.0 - K[1:4] @ P4[:3])
        np.testing.assert_allclose(_fr(d.inner_loop_lqg, s)[:, 0], P4 * gamma, rtol=1e-8)
        # 4.8.2: open heading loop K_psi psi / u, psi = psi_dot / s
        want = d.heading_gain * P4[2] * gamma / s
        assert _fr(d.heading_loop, s)[0, 0] == pytest.approx(want, rel=1e-8)


def test_lateral_closed_loop(lat):
    # plant states = P_G Gamma_t + P_F F; Gamma_t from the compensator on psi_c and the
    # measured states; inputs [psi_c, F], outputs the five states and Gamma_t
    p, d = lat
    plant = linear.lateral_heading(p, d.wheel_speed)
    assert list(d.closed_loop.input_labels) == ["psi_c", "F"]
    for s in FREQS:
        PG, PF = _col(plant, "Gamma_t", s), _col(plant, "F", s)
        K = _lat_compensator(d, s)
        den = 1.0 - K[1:] @ PG[Y_LAT]
        for j, (ref, force) in enumerate(((1.0, 0.0), (0.0, 1.0))):
            gamma = (K[0] * ref + K[1:] @ PF[Y_LAT] * force) / den
            want = np.r_[PG * gamma + PF * force, gamma]
            np.testing.assert_allclose(_fr(d.closed_loop, s)[:, j], want, rtol=1e-8)


def test_lateral_poles_leave_out_the_turntable_mode(lat):
    # the closed loop has one more pole, at s = 0 (the turntable rate, never fed back),
    # than closed_loop_poles; heading_loop_poles leaves out the three filter poles too
    _, d = lat
    every = np.linalg.eigvals(np.asarray(d.closed_loop.A))
    assert every.size == d.closed_loop_poles.size + 1 == 5 + 3
    assert np.min(np.abs(every)) < 1e-9
    rest = list(every)
    rest.pop(int(np.argmin(np.abs(every))))
    np.testing.assert_allclose(
        np.sort_complex(rest), np.sort_complex(d.closed_loop_poles), atol=1e-9
    )
    assert list(d.closed_loop_poles.real) == sorted(d.closed_loop_poles.real)
    h = d.heading_loop_poles
    assert h.size == 4
    # appendix 2: they are the poles of the heading loop with the true states fed back,
    # Gamma = -G x_lr - K_psi psi, psi' = psi_dot
    A_lr, B_lr = np.asarray(d.reduced_plant.A), np.asarray(d.reduced_plant.B)
    Ah = np.zeros((4, 4))
    Ah[:3, :3] = A_lr - B_lr @ d.lqr.gain.reshape(1, 3)
    Ah[:3, 3] = -B_lr[:, 0] * d.heading_gain
    Ah[3, 2] = 1.0
    np.testing.assert_allclose(
        np.sort_complex(h), np.sort_complex(np.linalg.eigvals(Ah)), rtol=1e-6, atol=1e-8
    )
    for f in d.kalman.poles:
        assert np.min(np.abs(d.closed_loop_poles - f)) < 1e-6
    assert d.stable == bool(np.all(d.closed_loop_poles.real < 0))


def test_drop_turntable_mode_cases():
    A = np.array([[-1.0, 0.0, 2.0], [3.0, -2.0, 0.0], [0.0, 1.0, -4.0]])
    B = np.array([[1.0], [2.0], [3.0]])
    C = np.eye(3)
    sys = control.ss(A, B, C, np.zeros((3, 1)), states=["a", "eta_dot", "b"])
    # eta_dot (column 1) feeds b: kept
    assert drop_turntable_mode(sys) is sys
    A2 = A.copy()
    A2[:, 1] = 0.0
    A2[1, 1] = 0.0
    sys2 = control.ss(
        A2,
        B,
        C,
        np.zeros((3, 1)),
        states=["a", "eta_dot", "b"],
        inputs=["u"],
        outputs=["y1", "y2", "y3"],
    )
    out = drop_turntable_mode(sys2)
    np.testing.assert_array_equal(out.A, A2[np.ix_([0, 2], [0, 2])])
    np.testing.assert_array_equal(out.B, B[[0, 2]])
    np.testing.assert_array_equal(out.C, C[:, [0, 2]])
    assert list(out.state_labels) == ["a", "b"]
    assert list(out.output_labels) == ["y1", "y2", "y3"] and list(out.input_labels) == ["u"]
    # the diagonal entry of eta_dot itself does not count as feeding another state
    A3 = A2.copy()
    A3[1, 1] = -5.0
    out3 = drop_turntable_mode(control.ss(A3, B, C, np.zeros((3, 1)), states=["a", "eta_dot", "b"]))
    assert list(out3.state_labels) == ["a", "b"]
    # no eta_dot at all: the same system
    plain = control.ss(A, B, C, np.zeros((3, 1)), states=["a", "c", "b"])
    assert drop_turntable_mode(plain) is plain
