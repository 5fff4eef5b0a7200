"""The sampled-data closed loop (thesis 3.12, 2.2.1) against an independent construction:
its transition matrix over one period, integrated column by column with a held command."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from unicyclist.design import sampled
from unicyclist.errors import DesignError


def _plant():
    # x1' = x2, x2' = 2 x1 - 0.5 x2 + 3 u + F, psi' = x1 (drives nothing; dropped unless read)
    A = np.array([[0.0, 1.0, 0.0], [2.0, -0.5, 0.0], [1.0, 0.0, 0.0]])
    B = np.array([[0.0, 0.0], [3.0, 1.0], [0.0, 0.0]])
    return control.ss(
        A,
        B,
        np.eye(3),
        np.zeros((3, 2)),
        states=["x1", "x2", "psi"],
        inputs=["u", "F"],
        outputs=["x1", "x2", "psi"],
    )


def _comp():
    # xc' = -4 xc + x1 - r ; u = -6 x1 - 2 x2 + 0.5 xc  (r, an unset reference, is zero)
    return control.ss(
        [[-4.0]],
        [[1.0, 0.0, -1.0]],
        [[0.5]],
        [[-6.0, -2.0, 0.0]],
        states=["xc"],
        inputs=["x1", "x2", "r"],
        outputs=["u"],
    )


def _transition(T, tau):
    """Columns of the one-period map of [x1, x2, (a), xc] by numerical integration."""
    lag = tau > 0
    n = 4 if lag else 3

    def step(z0):
        x1, x2 = z0[0], z0[1]
        a0 = z0[2] if lag else None
        xc = z0[-1]
        u = -6 * x1 - 2 * x2 + 0.5 * xc  # held over the period
        y = (x1, x2)  # held compensator input

        def f(t, z):
            x1, x2 = z[0], z[1]
            a = z[2] if lag else u
            dz = [x2, 2 * x1 - 0.5 * x2 + 3 * a]
            if lag:
                dz.append((u - z[2]) / tau)
            dz.append(-4 * z[-1] + y[0])
            return dz

        del a0
        sol = solve_ivp(f, (0.0, T), z0, rtol=1e-12, atol=1e-14, method="DOP853")
        return sol.y[:, -1]

    return np.column_stack([step(np.eye(n)[:, j]) for j in range(n)])


@pytest.mark.parametrize(("T", "tau"), [(0.01, 0.0), (0.05, 0.0), (0.05, 0.019), (0.2, 0.05)])
def test_eigenvalues_match_the_integrated_transition(T, tau):
    loop = sampled.sampled_closed_loop(_plant(), _comp(), T, time_constants={"u": tau})
    M = _transition(T, tau)
    expected = np.linalg.eigvals(M)
    np.testing.assert_allclose(
        np.sort_complex(loop.eigenvalues), np.sort_complex(expected), rtol=1e-8, atol=1e-10
    )
    lagnames = ("lag_u",) if tau > 0 else ()
    assert loop.state_names == ("x1", "x2", *lagnames, "xc")  # psi drives nothing: dropped
    assert loop.time_constants == ({"u": tau} if tau > 0 else {})
    assert loop.sample_period == T
    mags = np.abs(loop.eigenvalues)
    assert list(mags) == sorted(mags, reverse=True)
    assert loop.spectral_radius == pytest.approx(max(np.abs(expected)), rel=1e-8)
    assert loop.stable is (loop.spectral_radius < 1)


def test_static_gain_scalar_closed_form():
    # x' = x + u, u = -3 x sampled at T: z = e^T - 3 (e^T - 1)
    plant = control.ss([[1.0]], [[1.0]], [[1.0]], 0, states=["x"], inputs=["u"], outputs=["x"])
    gain = control.ss(
        np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-3.0]], inputs=["x"], outputs=["u"]
    )
    for T in (0.1, 0.5, 0.8):
        loop = sampled.sampled_closed_loop(plant, gain, T)
        z = math.exp(T) - 3 * (math.exp(T) - 1)
        assert loop.eigenvalues[0] == pytest.approx(z, rel=1e-12)
        assert loop.stable is (abs(z) < 1)
        assert loop.equivalent_poles[0] == pytest.approx(np.log(complex(z)) / T)
    # the heading read by the compensator is kept
    psi = _plant()
    reads = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 3)),
        np.zeros((1, 0)),
        [[-6.0, -2.0, -0.1]],
        inputs=["x1", "x2", "psi"],
        outputs=["u"],
    )
    assert sampled.sampled_closed_loop(psi, reads, 0.01).state_names == ("x1", "x2", "psi")


def test_sampled_loop_properties():
    empty = sampled.SampledLoop(0.1, np.zeros(0, complex), ())
    assert empty.spectral_radius == 0.0 and empty.stable
    at_one = sampled.SampledLoop(0.1, np.array([1.0 + 0j, 0.5 + 0j]), ("a", "b"))
    assert not at_one.stable and at_one.spectral_radius == 1.0
    assert not sampled.SampledLoop(0.1, np.array([complex(np.inf)]), ("a",)).stable
    loop = sampled.SampledLoop(0.5, np.array([0.0 + 0j, np.exp(-1.0) + 0j, -0.5 + 0j]), ())
    s = loop.equivalent_poles
    assert s[0].real == pytest.approx(np.log(np.finfo(float).tiny) / 0.5)  # z = 0: finite
    assert s[1] == pytest.approx(-2.0)
    assert s[2] == pytest.approx(complex(np.log(0.5), np.pi) / 0.5)
    assert list(s.real) == sorted(s.real)


def test_sampled_loop_errors():
    for bad in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(DesignError, match=r"sample period T = .* must be a positive number"):
            sampled.sampled_closed_loop(_plant(), _comp(), bad)
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(DesignError, match=r"motor time constant for 'u' = .* must be >= 0"):
            sampled.sampled_closed_loop(_plant(), _comp(), 0.01, time_constants={"u": bad})
    wrong = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["x1"], outputs=["Gamma"])
    with pytest.raises(DesignError, match=r"compensator output 'Gamma' is not a plant input"):
        sampled.sampled_closed_loop(_plant(), wrong, 0.01)


def test_zoh_pair_closed_form():
    Phi, Gam = sampled.zoh_pair(np.array([[-2.0]]), np.array([[3.0]]), 0.1)
    assert Phi[0, 0] == pytest.approx(math.exp(-0.2), rel=1e-14)
    assert Gam[0, 0] == pytest.approx(1.5 * (1 - math.exp(-0.2)), rel=1e-13)
    Phi, Gam = sampled.zoh_pair(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), 0.2)
    np.testing.assert_allclose(Gam, [[0.02], [0.2]], rtol=1e-14)


def test_two_lagged_inputs_and_a_dynamic_two_output_compensator():
    """x' = A x + B [a1, a2], each a_j lagging its command u_j; u = Cc xc + Dc [x1, x2, x3];
    xc' = -3 xc + x2. Against the one-period map integrated column by column."""
    A = np.array([[0.0, 1.0, 0.0], [1.5, -0.2, 0.3], [0.0, 0.0, -1.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.5], [0.2, 1.0]])
    taus = {"u1": 0.02, "u2": 0.05}
    plant = control.ss(
        A,
        B,
        np.eye(3),
        np.zeros((3, 2)),
        states=["x1", "x2", "x3"],
        inputs=["u1", "u2"],
        outputs=["x1", "x2", "x3"],
    )
    Cc = np.array([[0.4], [-0.3]])
    Dc = np.array([[-5.0, -2.0, 0.1], [0.5, -0.2, -1.5]])
    comp = control.ss(
        [[-3.0]],
        [[0.0, 1.0, 0.0]],
        Cc,
        Dc,
        states=["xc"],
        inputs=["x1", "x2", "x3"],
        outputs=["u1", "u2"],
    )
    T = 0.03
    loop = sampled.sampled_closed_loop(plant, comp, T, time_constants=taus)
    assert loop.state_names == ("x1", "x2", "x3", "lag_u1", "lag_u2", "xc")
    tau = np.array([taus["u1"], taus["u2"]])

    def one_period(z0):
        x, a, xc = z0[:3], z0[3:5], z0[5]
        u = Cc[:, 0] * xc + Dc @ x  # held
        y2 = x[1]

        def f(t, z):
            return np.concatenate([A @ z[:3] + B @ z[3:5], (u - z[3:5]) / tau, [-3 * z[5] + y2]])

        del a
        return solve_ivp(f, (0.0, T), z0, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]

    M = np.column_stack([one_period(np.eye(6)[:, j]) for j in range(6)])
    np.testing.assert_allclose(
        np.sort_complex(loop.eigenvalues),
        np.sort_complex(np.linalg.eigvals(M)),
        rtol=1e-8,
        atol=1e-10,
    )


def test_an_unread_state_that_drives_others_is_kept():
    # psi is not read by the compensator, but it drives x2: it stays in the loop
    A = np.array([[0.0, 1.0, 0.0], [2.0, -0.5, 0.7], [1.0, 0.0, 0.0]])
    B = np.array([[0.0], [3.0], [0.0]])
    plant = control.ss(
        A,
        B,
        np.eye(3),
        np.zeros((3, 1)),
        states=["x1", "x2", "psi"],
        inputs=["u"],
        outputs=["x1", "x2", "psi"],
    )
    gain = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((1, 0)),
        [[-6.0, -2.0]],
        inputs=["x1", "x2"],
        outputs=["u"],
    )
    loop = sampled.sampled_closed_loop(plant, gain, 0.01)
    assert loop.state_names == ("x1", "x2", "psi")
