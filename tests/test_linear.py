"""Linear models of A.14: published matrices, decoupling, labels."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from unicyclist import UnicyclistError, linear, states
from unicyclist.verify.reference import lookup

from .strategies import robots


def test_longitudinal_matches_section_3_2(thesis):
    # thesis 3.2: numerical A and B of the longitudinal model
    ref = lookup("longitudinal.model")
    sys = linear.longitudinal(thesis)
    np.testing.assert_allclose(sys.A, ref["A"], atol=ref["tol"])
    np.testing.assert_allclose(np.asarray(sys.B).ravel(), ref["B"], atol=ref["tol"])


def test_lateral_matches_section_4_2(thesis):
    # thesis 4.2 at Omega_o = 2 rad/s; A(3,3) and A(4,3) printed with the wrong sign
    # (the reference note): the stable yaw pole at -0.065 of 4.4 needs A(3,3) < 0.
    ref = lookup("lateral.model")
    sys = linear.lateral(thesis, ref["wheel_speed"])
    A = np.array(ref["A"])
    A[2, 2], A[3, 2] = -A[2, 2], -A[3, 2]
    np.testing.assert_allclose(sys.A, A, atol=ref["tol"])
    np.testing.assert_allclose(sys.B, ref["B"], atol=ref["tol"])


def test_yaw_friction_term_is_minus_f_over_inertia(thesis):
    # K22(3,3) = -f_psi (A.14 misprint "-f psi_dot"): with the yaw equations of 4.2,
    # A(3,3) = -f_psi * I3_T / (I3_T (I3_W + I3_F)) = -f_psi / (I3_W + I3_F)
    A = np.asarray(linear.lateral(thesis, 0.0).A)
    assert A[2, 2] == pytest.approx(-thesis.f_psi / (thesis.I3_W + thesis.I3_F), rel=1e-12)


def test_labels_come_from_states(thesis):
    sys = linear.full(thesis, 1.0, 0.5)
    assert list(sys.state_labels) == list(states.FULL_STATES)
    assert list(sys.input_labels) == list(states.FULL_INPUTS)
    lat = linear.lateral_heading(thesis, 2.0)
    assert list(lat.state_labels) == list(states.LATERAL_HEADING_STATES)


def _blocks(p, W, eta):
    full = linear.full(p, W, eta)
    A, B = np.asarray(full.A), np.asarray(full.B)
    lon = states.index(states.FULL_STATES, *states.LONGITUDINAL_STATES)
    lat = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    return A, B, lon, lat


@given(robots(), st.floats(-15, 15))
def test_decouples_at_zero_turntable_speed(p, W):
    # A.15.1: with eta_dot_o = 0 the model is exactly the two partitions
    A, B, lon, lat = _blocks(p, W, 0.0)
    assert np.all(A[np.ix_(lon, lat)] == 0) and np.all(A[np.ix_(lat, lon)] == 0)
    np.testing.assert_array_equal(A[np.ix_(lon, lon)], linear.longitudinal(p).A)
    np.testing.assert_array_equal(A[np.ix_(lat, lat)], linear.lateral(p, W).A)
    np.testing.assert_array_equal(B[np.ix_(lon, [0])], linear.longitudinal(p).B)
    np.testing.assert_array_equal(B[np.ix_(lat, [1, 2])], linear.lateral(p, W).B)
    assert np.all(B[np.ix_(lon, [1, 2])] == 0) and np.all(B[np.ix_(lat, [0])] == 0)


@given(robots(), st.floats(-15, 15), st.floats(0.5, 50) | st.floats(-50, -0.5))
def test_couples_when_turntable_spins(p, W, eta):
    A, _, lon, lat = _blocks(p, W, eta)
    assert np.any(A[np.ix_(lon, lat)] != 0) and np.any(A[np.ix_(lat, lon)] != 0)


@given(robots(), st.floats(0.5, 50))
def test_turntable_coupling_is_gyroscopic(p, eta):
    # the eta_dot_o terms of K are skew-symmetric between pitch and roll rates: a
    # gyroscopic coupling does no work
    f = linear.full_matrices(p, 0.0, eta)
    assert f.K[1, 3] == -f.K[3, 1] == pytest.approx(p.I3_T * eta)


def test_mass_matrix_is_negative_definite(thesis):
    # the rows of the dynamic equations carry minus the generalised mass (A.14); the
    # kinematic rows theta' = theta_dot and phi' = phi_dot are +1 and -1
    M = linear.full_matrices(thesis, 3.0, 1.0).M
    dyn = [0, 1, 3, 5, 6]
    Md = M[np.ix_(dyn, dyn)]
    np.testing.assert_array_equal(Md, Md.T)
    assert np.all(np.linalg.eigvalsh(Md) < 0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "2"])
def test_bad_operating_point(thesis, bad):
    with pytest.raises(UnicyclistError, match="must be a finite number"):
        linear.full(thesis, bad)
