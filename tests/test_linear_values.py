"""Every entry of the A.14 matrices against hand-computed values for a robot whose
quantities are all different (so that a swapped inertia or mass shows), and the blocks
cut from them (thesis appendix 1, A.13-A.15)."""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist import Parameters, linear, states

ROBOT = Parameters(
    m_w=1.0,
    r_w=0.5,
    I1_W=0.1,
    I2_W=0.2,
    I3_W=0.15,
    m_f=2.0,
    r_f=1.0,
    I1_F=0.3,
    I2_F=0.4,
    I3_F=0.5,
    m_t=3.0,
    l_t=2.0,
    I1_T=0.6,
    I2_T=0.7,
    I3_T=0.8,
    f_psi=0.05,
    n_w=10.0,
    n_t=20.0,
    g=10.0,
)
W, ETA = 3.0, 2.0

# by hand from A.14 (with the corrections of linear.py's docstring):
# m_f r_f + m_t l_t = 8, total mass 6
M = np.zeros((7, 7))
M[0, 0] = -(6 * 0.25 + 0.2)  # -(M r_w^2 + I2_W) = -1.7
M[0, 1] = M[1, 0] = -8 * 0.5  # -(m_f r_f + m_t l_t) r_w = -4
M[1, 1] = -(2 * 1 + 3 * 4 + 0.7 + 0.4)  # -(m_f r_f^2 + m_t l_t^2 + I2_T + I2_F) = -15.1
M[2, 2] = 1.0
M[3, 3] = -(0.25 + 2 * 1.5**2 + 3 * 2.5**2 + 0.1 + 0.3 + 0.6)  # = -24.5
M[4, 4] = -1.0
M[5, 5] = -(0.15 + 0.5 + 0.8)  # -(I3_W + I3_F + I3_T)
M[5, 6] = M[6, 5] = M[6, 6] = -0.8  # -I3_T
K = np.zeros((7, 7))
K[1, 2] = 80.0  # (m_f r_f + m_t l_t) g
K[2, 1] = -1.0
K[1, 3] = 0.8 * ETA  # I3_T eta_dot
K[3, 1] = -0.8 * ETA
K[3, 4] = (0.5 + 2 * 1.5 + 3 * 2.5) * 10  # (m_w r_w + m_f (r_w + r_f) + m_t (r_w + l_t)) g
K[3, 5] = (0.25 + 2 * 0.5 * 1.5 + 3 * 0.5 * 2.5 + 0.2) * W  # 5.7 Omega
K[4, 3] = 1.0
K[5, 3] = -0.2 * W  # -I2_W Omega
K[5, 5] = -0.05  # -f_psi
B1 = np.zeros((7, 3))
B1[0, 0], B1[1, 0], B1[5, 2], B1[6, 1] = 10.0, -10.0, 1.0, -20.0


def test_second_order_form_every_entry():
    f = linear.full_matrices(ROBOT, W, ETA)
    np.testing.assert_allclose(f.M, M, rtol=1e-14, atol=0)
    np.testing.assert_allclose(f.K, K, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(f.B1, B1)
    A = -np.linalg.solve(M, K)
    B = -np.linalg.solve(M, B1)
    np.testing.assert_allclose(f.A, A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f.B, B, rtol=1e-12, atol=1e-14)
    # no negative zeros in A and B (they print as "-0")
    assert not np.any(np.signbit(f.A[f.A == 0.0])) and not np.any(np.signbit(f.B[f.B == 0.0]))


def test_full_state_space_and_defaults():
    sys = linear.full(ROBOT, W, ETA)
    f = linear.full_matrices(ROBOT, W, ETA)
    np.testing.assert_array_equal(sys.A, f.A)
    np.testing.assert_array_equal(sys.B, f.B)
    np.testing.assert_array_equal(sys.C, np.eye(7))
    np.testing.assert_array_equal(sys.D, np.zeros((7, 3)))
    assert list(sys.state_labels) == list(states.FULL_STATES)
    assert list(sys.input_labels) == list(states.FULL_INPUTS)
    assert list(sys.output_labels) == list(states.FULL_STATES)
    assert sys.name == "unicycle"
    # the default operating point is at rest
    at_rest = linear.full(ROBOT)
    np.testing.assert_array_equal(at_rest.A, linear.full_matrices(ROBOT, 0.0, 0.0).A)
    np.testing.assert_array_equal(at_rest.B, linear.full_matrices(ROBOT, 0.0, 0.0).B)
    rest = linear.full_matrices(ROBOT)
    assert rest.K[1, 3] == 0.0 and rest.K[3, 5] == 0.0 and rest.K[5, 3] == 0.0


@pytest.mark.parametrize(
    ("fn", "speed", "st", "inp", "name"),
    [
        (
            linear.longitudinal,
            None,
            states.LONGITUDINAL_STATES,
            states.LONGITUDINAL_INPUTS,
            "longitudinal",
        ),
        (
            linear.longitudinal_reduced,
            None,
            states.LONGITUDINAL_REDUCED_STATES,
            states.LONGITUDINAL_INPUTS,
            "longitudinal_reduced",
        ),
        (linear.lateral, W, states.LATERAL_STATES, states.LATERAL_INPUTS, "lateral"),
        (linear.lateral_reduced, W, states.LATERAL_REDUCED_STATES, ("Gamma_t",), "lateral_reduced"),
    ],
)
def test_blocks_are_cut_from_the_full_model(fn, speed, st, inp, name):
    sys = fn(ROBOT) if speed is None else fn(ROBOT, speed)
    full = linear.full_matrices(ROBOT, 0.0 if speed is None else speed, 0.0)
    si = [states.FULL_STATES.index(s) for s in st]
    ii = [states.FULL_INPUTS.index(u) for u in inp]
    np.testing.assert_array_equal(sys.A, full.A[np.ix_(si, si)])
    np.testing.assert_array_equal(sys.B, full.B[np.ix_(si, ii)])
    np.testing.assert_array_equal(sys.C, np.eye(len(st)))
    np.testing.assert_array_equal(sys.D, np.zeros((len(st), len(inp))))
    assert list(sys.state_labels) == list(st) and list(sys.input_labels) == list(inp)
    assert sys.name == name


def test_lateral_heading_appends_the_heading():
    sys = linear.lateral_heading(ROBOT, W)
    lat = linear.lateral(ROBOT, W)
    A = np.asarray(sys.A)
    np.testing.assert_array_equal(A[:4, :4], lat.A)
    expected_row = np.zeros(5)
    expected_row[2] = 1.0  # psi' = psi_dot
    np.testing.assert_array_equal(A[4], expected_row)
    np.testing.assert_array_equal(A[:, 4], np.zeros(5))  # nothing depends on the heading
    np.testing.assert_array_equal(np.asarray(sys.B)[:4], lat.B)
    np.testing.assert_array_equal(np.asarray(sys.B)[4], [0.0, 0.0])
    assert list(sys.state_labels) == list(states.LATERAL_HEADING_STATES)
    assert list(sys.input_labels) == list(states.LATERAL_INPUTS)
    assert sys.name == "lateral_heading"


def test_lateral_depends_on_wheel_speed_only_through_the_gyroscopic_terms():
    a0 = np.asarray(linear.lateral(ROBOT, 0.0).A)
    a1 = np.asarray(linear.lateral(ROBOT, 1.0).A)
    a3 = np.asarray(linear.lateral(ROBOT, 3.0).A)
    np.testing.assert_allclose(a3 - a0, 3.0 * (a1 - a0), rtol=1e-12, atol=1e-14)  # linear in W
