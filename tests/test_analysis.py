"""Analysis tools against closed-form cases and the thesis's 4.3.2 pitfall."""

from __future__ import annotations

import control
import numpy as np
import pytest

from unicyclist import analysis, linear


def test_eigenvectors_unit_norm_and_signed():
    A = np.array([[0.0, 1.0], [4.0, 0.0]])  # eigenvalues +-2
    es = analysis.eigenstructure(A)
    np.testing.assert_allclose(es.values, [-2, 2])
    np.testing.assert_allclose(np.linalg.norm(es.vectors, axis=0), 1.0)
    v = es.vector_for(2.0)
    np.testing.assert_allclose(A @ v, 2.0 * v, atol=1e-12)


def test_rank_tests_closed_form():
    # double integrator from force: controllable; from velocity only the position
    # is steerable only through velocity -> still rank 2; two decoupled identical modes
    # from one input: rank 1
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    assert analysis.controllability_rank(A, [[0.0], [1.0]]) == 2
    assert analysis.observability_rank(A, [[1.0, 0.0]]) == 2
    assert analysis.observability_rank(A, [[0.0, 1.0]]) == 1
    A2 = -np.eye(2)
    assert analysis.controllability_rank(A2, [[1.0], [1.0]]) == 1


def test_naive_modal_test_is_fooled_by_repeated_eigenvalues():
    # two identical decoupled integrators driven by one input: any eigenvector basis
    # of the double eigenvalue has non-zero input couplings, yet the rank is 1
    A = np.zeros((2, 2))
    b = np.array([[1.0], [1.0]])
    assert analysis.modal_controllability_naive(A, b)
    assert analysis.controllability_rank(A, b) == 1
    (m,) = analysis.modal_controllability(A, b)
    assert m.multiplicity == 2 and m.geometric_multiplicity == 2 and not m.controllable


def test_frictionless_lateral_model_section_4_3_2(thesis):
    # thesis 4.3.2: without friction the naive modal test says controllable, the
    # controllability matrix has rank 3; viscous yaw friction restores rank 4
    lat0 = linear.lateral(thesis.replace(f_psi=0.0), 2.0)
    b0 = np.asarray(lat0.B)[:, :1]
    assert analysis.modal_controllability_naive(lat0.A, b0)
    assert analysis.controllability_rank(lat0.A, b0) == 3
    assert not all(m.controllable for m in analysis.modal_controllability(lat0.A, b0))
    lat = linear.lateral(thesis, 2.0)
    assert analysis.controllability_rank(lat.A, np.asarray(lat.B)[:, :1]) == 4
    assert analysis.observability_rank(lat.A, np.eye(4)) == 4


def test_siso_tf_closed_form():
    # G(s) = 3 (s + 1) / ((s + 2)(s + 3))
    g = control.ss(control.tf([3.0, 3.0], [1.0, 5.0, 6.0]))
    tf = analysis.siso_tf(g)
    assert tf.gain == pytest.approx(3.0)
    np.testing.assert_allclose(tf.zeros, [-1.0], atol=1e-10)
    np.testing.assert_allclose(sorted(tf.poles.real), [-3.0, -2.0], atol=1e-10)
    assert tf.dc_gain == pytest.approx(0.5)


def test_siso_tf_removes_exact_cancellation():
    # (s + 1) / ((s + 1)(s + 4)) realised non-minimally
    A = np.diag([-1.0, -4.0])
    b = np.array([[0.0], [1.0]])
    c = np.array([[1.0, 1.0]])
    tf = analysis.siso_tf(control.ss(A, b, c, 0))
    assert tf.zeros.size == 0 and tf.poles.size == 1
    np.testing.assert_allclose(tf.poles, [-4.0])
    np.testing.assert_allclose(tf.cancelled, [-1.0])
    full = analysis.siso_tf(control.ss(A, b, c, 0), cancel=False)
    assert full.poles.size == 2 and full.zeros.size == 1


def test_transmission_zeros_square_and_tall():
    # square: (s - 2)/(s + 1)^2 has a zero at 2
    g = control.ss(control.tf([1.0, -2.0], [1.0, 2.0, 1.0]))
    np.testing.assert_allclose(analysis.transmission_zeros(g), [2.0], atol=1e-9)
    # tall: outputs (s-2)/d and (s+5)/d share no zero; (s-2)/d and (s-2)(s+1)/d do
    A = np.array([[0.0, 1.0], [-1.0, -2.0]])
    b = np.array([[0.0], [1.0]])
    none = control.ss(A, b, [[-2.0, 1.0], [5.0, 1.0]], [[0.0], [0.0]])
    assert analysis.transmission_zeros(none).size == 0
    common = control.ss(A, b, [[-2.0, 1.0], [-2.0, 1.0]], [[0.0], [0.0]])
    np.testing.assert_allclose(analysis.transmission_zeros(common), [2.0], atol=1e-8)


def test_root_locus_closed_form():
    # 1/(s (s + 2)) with u = k (r - y): s^2 + 2 s + k = 0
    g = control.ss(control.tf([1.0], [1.0, 2.0, 0.0]))
    for k in (0.5, 1.0, 5.0):
        p = analysis.root_locus(g, [k])[0]
        np.testing.assert_allclose(
            sorted(p, key=lambda z: (z.real, z.imag)),
            sorted(np.roots([1, 2, k]), key=lambda z: (z.real, z.imag)),
            atol=1e-10,
        )


def test_bandwidth_and_margins_closed_form():
    first = control.tf([1.0], [1.0, 1.0])
    # |1/(jw + 1)|^2 = 10^(-3/10)  ->  w = sqrt(10^0.3 - 1)
    assert analysis.bandwidth(first) == pytest.approx(np.sqrt(10**0.3 - 1), rel=1e-8)
    # L = 2/(s (s + 1)): |L| = 1 at w^4 + w^2 - 4 = 0
    loop = control.tf([2.0], [1.0, 1.0, 0.0])
    wc = np.sqrt((-1 + np.sqrt(17)) / 2)
    assert analysis.crossover_frequency(loop) == pytest.approx(wc, rel=1e-8)
    m = analysis.loop_margins(loop)
    assert m.phase_margin_deg == pytest.approx(180 - 90 - np.degrees(np.arctan(wc)), rel=1e-4)
