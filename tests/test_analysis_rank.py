"""Rank, controllability and observability routines on badly scaled and nearly degenerate
matrices, against exact (rational) ranks; and the other analysis tools on closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest
import sympy as sp

from unicyclist import analysis, linear
from unicyclist.errors import ModelError


def _exact_rank_ctrb(M, K, B1, col: int) -> int:
    """Exact rank of [b, Ab, ..., A^6 b] with A = -M^-1 K, b = -M^-1 B1[:, col], in
    rational arithmetic from the floating-point entries (no rounding, no scaling)."""
    Ms, Ks, Bs = (sp.Matrix(np.asarray(x).tolist()).applyfunc(sp.Rational) for x in (M, K, B1))
    A = -Ms.LUsolve(Ks)
    b = -Ms.LUsolve(Bs[:, col])
    blocks = [b]
    for _ in range(A.shape[0] - 1):
        blocks.append(A * blocks[-1])
    return int(sp.Matrix.hstack(*blocks).rank())


@pytest.mark.parametrize(("col", "expected"), [(0, 6), (1, 6), (2, 5)])
def test_full_model_rank_at_speed_with_spinning_turntable(thesis, col, expected):
    """The thesis's seven-state model (A.14) at Omega = 10, eta_dot = 5 rad/s from each
    input alone: the powers A^k b span eleven orders of magnitude, and an unbalanced rank
    of the wheel torque's controllability matrix comes out one short."""
    f = linear.full_matrices(thesis, 10.0, 5.0)
    assert _exact_rank_ctrb(f.M, f.K, f.B1, col) == expected
    b = f.B[:, [col]]
    assert analysis.controllability_rank(f.A, b) == expected
    # observability is the dual: the same answer from (A^T, b^T)
    assert analysis.observability_rank(f.A.T, b.T) == expected


def test_rank_invariant_under_input_scaling(thesis):
    f = linear.full_matrices(thesis, 10.0, 5.0)
    for scale in (1e-8, 1.0, 1e8):
        assert analysis.controllability_rank(f.A, scale * f.B[:, [0]]) == 6
        assert analysis.controllability_rank(f.A, scale * f.B) == 7


@pytest.mark.parametrize(
    "eigs",
    [[1e-2, 1.0, 1e2, 1e4], [1e-3, 1e-1, 10.0, 1e3], [0.1, 1.0, 10.0, 100.0, 1000.0]],
)
def test_badly_scaled_distinct_modes_are_controllable(eigs):
    # distinct real modes, each driven: controllable (Vandermonde), however spread
    A = np.diag(eigs)
    b = np.ones((len(eigs), 1))
    assert analysis.controllability_rank(A, b) == len(eigs)
    assert analysis.observability_rank(A, b.T) == len(eigs)
    assert analysis.observability_rank(A, np.ones(len(eigs))) == len(eigs)  # C as a row


def test_nearly_degenerate_modes():
    # two modes 1e-3 apart, both driven: controllable; exactly equal: rank 1
    assert analysis.controllability_rank(np.diag([1.0, 1.001]), [[1.0], [1.0]]) == 2
    assert analysis.controllability_rank(np.diag([1.0, 1.0]), [[1.0], [1.0]]) == 1
    # a mode not driven at all, beside a large one: rank 1 whatever the scales
    assert analysis.controllability_rank(np.diag([1e6, -1e-6]), [[1.0], [0.0]]) == 1
    assert analysis.controllability_rank(np.diag([1e6, -1e-6]), [[0.0], [1e-9]]) == 1
    # a driven mode of tiny coupling still counts (relative tolerance, not absolute)
    assert analysis.controllability_rank(np.diag([2.0, 3.0]), [[1.0], [1e-6]]) == 2


def test_zero_columns_and_zero_systems():
    # an input that does nothing (zero column) adds no rank and no division by zero
    assert analysis.controllability_rank(np.eye(2), [[1.0, 0.0], [0.0, 0.0]]) == 1
    assert analysis.controllability_rank(np.zeros((2, 2)), np.zeros((2, 1))) == 0
    assert analysis.controllability_rank([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]) == 2
    assert analysis.controllability_rank([[0.0, 1.0], [0.0, 0.0]], [[1.0], [0.0]]) == 1
    assert analysis.observability_rank([[0.0, 1.0], [0.0, 0.0]], [[0.0, 0.0]]) == 0
    assert analysis._rank(np.zeros((0, 3))) == 0


def test_rank_tolerance_is_relative():
    # singular values 1 and 1e-7: rank 2 at rtol 1e-9, rank 1 at rtol 1e-6
    m = np.diag([1.0, 1e-7])
    assert analysis._rank(m) == 2
    assert analysis._rank(m, rtol=1e-6) == 1
    assert analysis._rank(1e-200 * m) == 2  # scale-free
    assert analysis._rank(np.diag([1.0, 2e-9])) == 2
    assert analysis._rank(np.diag([1.0, 1e-9])) == 1  # exactly at the threshold: not counted


def test_controllability_matrix_blocks():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    b = np.array([1.0, 2.0])  # a 1-D input vector is one column
    cm = analysis.controllability_matrix(A, b)
    np.testing.assert_array_equal(cm, [[1.0, 2.0], [2.0, -8.0]])
    cm2 = analysis.controllability_matrix(np.diag([1.0, 2.0, 3.0]), np.ones((3, 1)))
    np.testing.assert_array_equal(cm2, [[1, 1, 1], [1, 2, 4], [1, 3, 9]])


# ------------------------------------------------------------------ modal (PBH) tests


def test_pbh_jordan_block_and_clusters():
    J = np.array([[0.0, 1.0], [0.0, 0.0]])
    (m,) = analysis.modal_controllability(J, [[0.0], [1.0]])
    assert (m.multiplicity, m.geometric_multiplicity, m.rank, m.controllable) == (2, 1, 2, True)
    (m,) = analysis.modal_controllability(J, [[1.0], [0.0]])
    assert (m.rank, m.controllable) == (1, False)
    # the tolerance is 1e-6 relative to max(|lambda|, |mu|, ||A||_2): with ||A|| = 1,
    # modes 1.5e-6 apart are two clusters, 0.5e-6 apart one at their mean (PBH rank there)
    ms = analysis.modal_controllability(np.diag([1.0, 0.0, 1.5e-6]), [[1.0]] * 3)
    assert len(ms) == 3 and all(m.multiplicity == 1 and m.controllable for m in ms)
    ms = analysis.modal_controllability(np.diag([1.0, 0.0, 0.5e-6]), [[1.0]] * 3)
    assert [m.multiplicity for m in ms] == [1, 2]
    assert ms[1].eigenvalue == pytest.approx(0.25e-6, abs=1e-15)
    # a slow system alone: 0 and 0.5e-6 are distinct eigenvalues of a matrix of norm 0.5e-6
    ms = analysis.modal_controllability(np.diag([0.0, 0.5e-6]), [[1.0], [1.0]])
    assert len(ms) == 2 and all(m.controllable for m in ms)
    # a defective eigenvalue of a slow system stays one cluster
    (m,) = analysis.modal_controllability(1e-9 * J, [[0.0], [1e-9]])
    assert (m.multiplicity, m.controllable) == (2, True)
    # large eigenvalues cluster relative to their size
    ms = analysis.modal_controllability(np.diag([1e6, 1e6 + 0.5]), [[1.0], [1.0]])
    assert len(ms) == 1
    ms = analysis.modal_controllability(np.diag([1e6, 1e6 + 5.0]), [[1.0], [1.0]])
    assert len(ms) == 2
    ms = analysis.modal_controllability(np.diag([2.0, 2.0 + 3e-6]), [[1.0], [1.0]])
    assert len(ms) == 2  # 3e-6 > 1e-6 x 2


def test_pbh_scale_invariance_and_couplings():
    A = np.diag([-1.0, 2.0, 5.0])
    b = np.array([[3.0], [4.0], [0.0]])
    for c in (1e-9, 1e-3, 1.0, 1e6):  # a change of time unit changes nothing
        ms = analysis.modal_controllability(c * A, c * b)
        assert [m.controllable for m in ms] == [True, True, False]
        assert [m.multiplicity for m in ms] == [1, 1, 1]
    ms = analysis.modal_controllability(A, b)
    assert [m.naive_input_coupling for m in ms] == pytest.approx([3.0, 4.0, 0.0])
    assert [m.geometric_multiplicity for m in ms] == [1, 1, 1]
    assert [m.rank for m in ms] == [3, 3, 2]
    # the naive test with a tolerance relative to the input's size
    assert not analysis.modal_controllability_naive(A, b)
    assert analysis.modal_controllability_naive(A, [[3.0], [4.0], [1e-3]])
    assert not analysis.modal_controllability_naive(A, [[3e9], [4e9], [1.0]])  # 1 < 1e-9 x 4e9
    tiny = [[3e-9], [4e-9], [1e-10]]
    assert not analysis.modal_controllability_naive(A, tiny)  # 1e-10 < 1e-9 x max(1, 4e-9)
    assert analysis.modal_controllability_naive(A, tiny, tol=1e-11)


def test_pbh_geometric_multiplicity():
    (m,) = analysis.modal_controllability(np.zeros((3, 3)), np.eye(3)[:, :2])
    assert (m.multiplicity, m.geometric_multiplicity, m.rank) == (3, 3, 2)
    (m,) = analysis.modal_controllability(np.zeros((3, 3)), np.eye(3))
    assert m.controllable and m.rank == 3


# ------------------------------------------------------------------ eigenstructure


def test_eigenstructure_order_and_phase():
    A = np.array([[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # -1, +-2j
    es = analysis.eigenstructure(A)
    np.testing.assert_allclose(es.values, [-1.0, -2j, 2j], atol=1e-12)
    for j in range(3):
        v = es.vectors[:, j]
        assert np.linalg.norm(v) == pytest.approx(1.0)
        k = int(np.argmax(np.abs(v)))
        assert v[k].imag == pytest.approx(0.0, abs=1e-12) and v[k].real > 0
        np.testing.assert_allclose(A @ v, es.values[j] * v, atol=1e-12)
    np.testing.assert_allclose(es.vector_for(-1.1), [0, 0, 1], atol=1e-12)
    es2 = analysis.eigenstructure(control.ss(np.diag([3.0, -4.0]), np.ones((2, 1)), np.eye(2), 0))
    np.testing.assert_allclose(es2.values, [-4.0, 3.0])
    np.testing.assert_allclose(es2.vector_for(2.9), [1.0, 0.0])
    # a negative dominant entry is turned positive
    es3 = analysis.eigenstructure(np.array([[1.0, 0.0], [0.0, 2.0]]))
    np.testing.assert_allclose(es3.vectors.real, np.eye(2))


# ------------------------------------------------------------------ transfer functions


def test_siso_system_selects_the_channel():
    A = np.diag([-1.0, -2.0])
    B = np.array([[1.0, 0.0], [0.0, 1.0]])
    C = np.array([[1.0, 0.0], [0.0, 3.0]])
    D = np.array([[0.0, 0.5], [0.25, 0.0]])
    sys = control.ss(A, B, C, D, inputs=["u0", "u1"], outputs=["y0", "y1"])
    s = analysis.siso_system(sys, "u1", "y1")
    np.testing.assert_array_equal(s.B, [[0.0], [1.0]])
    np.testing.assert_array_equal(s.C, [[0.0, 3.0]])
    np.testing.assert_array_equal(s.D, [[0.0]])
    s = analysis.siso_system(sys, 1, 0)
    np.testing.assert_array_equal(s.D, [[0.5]])
    tf = analysis.siso_tf(sys, "u1", "y1")  # 3 / (s + 2), cancelled mode at -1
    assert tf.gain == pytest.approx(3.0) and tf.dc_gain == pytest.approx(1.5)
    np.testing.assert_allclose(tf.poles, [-2.0])
    tf = analysis.siso_tf(sys, "u1", "y0")  # 0 + 0.5: a pure feedthrough
    assert tf.gain == 0.5 and tf.zeros.size == tf.poles.size
    tf = analysis.siso_tf(sys, output="y1")  # input 0 -> y1: the feedthrough 0.25
    assert tf.gain == 0.25 and tf.poles.size == 0 and tf.cancelled.size == 2
    zero = control.ss(A, [[1.0], [0.0]], [[0.0, 1.0]], 0)  # y never sees u
    tf = analysis.siso_tf(zero)
    assert tf.gain == 0.0 and tf.poles.size == 0 and tf.dc_gain == 0.0


def test_siso_tf_relative_degree_two_and_integrator():
    # 6 / (s (s + 3)): leading Markov parameter C A B, a pole at the origin
    g = control.ss(control.tf([6.0], [1.0, 3.0, 0.0]))
    tf = analysis.siso_tf(g)
    assert tf.gain == pytest.approx(6.0) and tf.zeros.size == 0
    assert tf.dc_gain == float("inf")
    back = tf.to_tf()
    np.testing.assert_allclose(back.num[0][0] / back.den[0][0][0], [6.0])
    np.testing.assert_allclose(
        np.asarray(back.den[0][0]) / back.den[0][0][0], [1.0, 3.0, 0.0], atol=1e-12
    )
    # -2 (s - 1)(s + 4) / ((s + 1)(s + 2)(s + 5)): signs of the gain and zeros kept
    num = -2.0 * np.poly([1.0, -4.0])
    den = np.poly([-1.0, -2.0, -5.0])
    tf = analysis.siso_tf(control.ss(control.tf(num, den)))
    assert tf.gain == pytest.approx(-2.0)
    np.testing.assert_allclose(tf.zeros.real, [-4.0, 1.0], atol=1e-9)
    assert tf.dc_gain == pytest.approx(-2.0 * (-1.0 * 4.0) / (1 * 2 * 5))
    assert str(tf) == "-2 (s+4)(s-1) / (s+5)(s+2)(s+1)"


def test_siso_tf_cancellation_tolerance():
    # a pole-zero pair 1e-3 apart is not an exact cancellation at the default 1e-6
    A = np.diag([-1.0, -4.0])
    b = np.array([[1.0], [1.0]])
    for gap, cancelled in ((1e-3, False), (1e-9, True)):
        zero = -1.0 - gap
        # (s - zero) / ((s + 1)(s + 4)) = r1/(s + 1) + r2/(s + 4)
        r1 = (-1.0 - zero) / 3.0
        r2 = (-4.0 - zero) / -3.0
        tf = analysis.siso_tf(control.ss(A, b, [[r1, r2]], 0))
        assert (tf.cancelled.size == 1) is cancelled
        assert tf.poles.size == (1 if cancelled else 2)
    tf = analysis.siso_tf(control.ss(A, b, [[r1, r2]], 0), cancel_tol=1e-2)
    assert tf.cancelled.size == 1


def test_factored_tf_string_complex_pairs():
    tf = analysis.FactoredTF(
        gain=2.0, zeros=np.array([0.0 + 0j]), poles=np.array([-1 + 2j, -1 - 2j, 3.0 + 0j])
    )
    assert str(tf) == "2 (s-0) / (s^2+2s+5)(s-3)"
    assert str(analysis.FactoredTF(1.0, np.zeros(0, complex), np.zeros(0, complex))) == "1 1 / 1"
    t = analysis.FactoredTF(1.0, np.zeros(0, complex), np.zeros(0, complex)).to_tf()
    assert complex(np.squeeze(t(0.0))) == 1.0


def test_transmission_zeros_selected_channels_and_tolerance():
    # two inputs, one output: y = (s - 2)/(s + 1)^2 u0 + 0 u1 has the zero 2 ...
    A = np.array([[0.0, 1.0], [-1.0, -2.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.0]])
    C = np.array([[-2.0, 1.0]])
    sys = control.ss(A, B, C, np.zeros((1, 2)), inputs=["a", "b"], outputs=["y"])
    np.testing.assert_allclose(analysis.transmission_zeros(sys, ["a"], ["y"]), [2.0], atol=1e-9)
    # ... and, wide, [zI - A, -B; C, D] with the idle input: still loses rank at 2
    np.testing.assert_allclose(analysis.transmission_zeros(sys), [2.0], atol=1e-8)
    # a large but finite zero is kept; zeros beyond 1e8 are infinite ones
    g = control.ss(control.tf([1.0, -1e5], [1.0, 2.0, 1.0]))
    np.testing.assert_allclose(analysis.transmission_zeros(g), [1e5], rtol=1e-6)


# ------------------------------------------------------------------ frequency domain


def test_frequency_response_values():
    g = control.tf([10.0], [1.0, 1.0])
    fr = analysis.frequency_response(g, [0.0, 1.0, 1e6])
    np.testing.assert_allclose(fr.magnitude[:2], [10.0, 10.0 / np.sqrt(2.0)])
    np.testing.assert_allclose(fr.phase_deg[:2], [0.0, -45.0], atol=1e-12)
    np.testing.assert_allclose(fr.magnitude_db[:2], [20.0, 20.0 - 10 * np.log10(2.0)])
    zero = analysis.FrequencyResponse(np.ones(1), np.zeros(1), np.zeros(1))
    assert zero.magnitude_db[0] == pytest.approx(-6000.0)


def test_crossover_and_bandwidth_edges():
    # |L| = 0.5 everywhere: no crossover; the low-pass 1/(s/100 + 1) has bandwidth 100
    assert np.isnan(analysis.crossover_frequency(control.tf([0.5], [1.0])))
    lp = control.tf([1.0], [0.01, 1.0])
    assert analysis.bandwidth(lp) == pytest.approx(100.0 * np.sqrt(10**0.3 - 1), rel=1e-8)
    assert analysis.bandwidth(lp, drop_db=-20.0) == pytest.approx(100 * np.sqrt(99.0), rel=1e-8)
    assert analysis.bandwidth(control.tf([1.0], [1.0])) == float("inf")  # never drops
    assert analysis.bandwidth(lp, drop_db=1.0) == pytest.approx(1e-6)  # below at once
    # two crossovers: 1 -> above between, the highest one is returned
    loop = control.tf([1.0, 0.0], [1.0, 0.05, 1.0]) * 0.5  # peaks at w = 1
    wc = analysis.crossover_frequency(loop)
    assert abs(abs(complex(np.squeeze(control.evalfr(loop, 1j * wc)))) - 1.0) < 1e-9
    assert wc > 1.0
    m = analysis.loop_margins(control.tf([2.0], [1.0, 1.0, 0.0]))
    assert np.isinf(m.gain_margin) and m.gain_crossover == pytest.approx(
        np.sqrt((-1 + np.sqrt(17)) / 2), rel=1e-6
    )


def test_root_locus_negative_gain_feedthrough_and_errors():
    g = control.ss(control.tf([1.0], [1.0, -1.0]))  # 1/(s - 1): pole 1 - k
    np.testing.assert_allclose(analysis.root_locus(g, [0.0, 2.0, -1.0])[:, 0].real, [1, -1, 2])
    # with feedthrough d: closed-loop A - k b c / (1 + k d)
    gd = control.ss([[-1.0]], [[1.0]], [[1.0]], [[1.0]])
    np.testing.assert_allclose(analysis.root_locus(gd, [1.0])[0].real, [-1.5])
    with pytest.raises(ModelError, match=r"k = -1.0 makes 1 \+ k D singular"):
        analysis.root_locus(gd, [-1.0])
    with pytest.raises(ModelError, match="single-input single-output"):
        analysis.root_locus(control.ss(np.eye(2), np.eye(2), np.eye(2), 0), [1.0])
    # branches are followed: the two poles of s^2 + k stay on their own side
    osc = control.ss(control.tf([1.0], [1.0, 0.0, 1.0]))
    rl = analysis.root_locus(osc, [0.0, 1.0, 3.0])
    assert np.all(np.diff(np.sign(rl.imag), axis=0) == 0)
    np.testing.assert_allclose(np.abs(rl[:, 0].imag), [1.0, np.sqrt(2.0), 2.0])


def test_roll_critical_speed_closed_form(thesis):
    # thesis 4.5: Omega_c^2 = K_phi (I3_W + I3_F) / (I2_W K_psi) with the A.14 entries
    p = thesis
    rw = p.r_w
    k_phi = (p.m_w * rw + p.m_f * (rw + p.r_f) + p.m_t * (rw + p.l_t)) * p.g
    k_psi = p.m_w * rw**2 + p.m_f * rw * (rw + p.r_f) + p.m_t * rw * (rw + p.l_t) + p.I2_W
    # a13 a31 = -K_psi I2_W / (J_phi (I3_W + I3_F)); a12 = K_phi / J_phi
    expected = np.sqrt(k_phi * (p.I3_W + p.I3_F) / (k_psi * p.I2_W))
    assert analysis.roll_critical_speed(p) == pytest.approx(expected, rel=1e-12)


def test_eigenvector_phase_is_fixed_for_real_and_complex_modes():
    # LAPACK returns [[-0.82, -0.42], [0.57, -0.91]] here: dominant entries negative
    es = analysis.eigenstructure(np.array([[1.0, 2.0], [3.0, 4.0]]))
    for j in range(2):
        v = es.vectors[:, j]
        k = int(np.argmax(np.abs(v)))
        assert v[k].real > 0 and v[k].imag == 0.0
    # a rotation: LAPACK makes the second entry real; the first is as large
    es = analysis.eigenstructure(np.array([[0.0, -2.0], [2.0, 0.0]]))
    for j in range(2):
        v = es.vectors[:, j]
        k = int(np.argmax(np.abs(v)))
        assert v[k].real > 0 and abs(v[k].imag) < 1e-15
        assert np.linalg.norm(v) == pytest.approx(1.0)


def test_modal_test_defaults_and_multi_input_naive_test():
    m = analysis.ModalTest(
        eigenvalue=1.0, multiplicity=1, geometric_multiplicity=1, rank=2, controllable=True
    )
    assert m.naive_input_coupling == 0.0
    A = np.diag([-1.0, 2.0])
    assert analysis.modal_controllability_naive(A, [[1.0, 0.0], [0.0, 1.0]])
    assert not analysis.modal_controllability_naive(A, [[1.0, 0.0], [0.0, 0.0]])


def test_frequency_search_ranges():
    # the crossover is searched in [1e-3, 1e3] rad/s and the bandwidth in [1e-6, 1e4]
    assert analysis.crossover_frequency(control.tf([0.5], [1.0, 0.0])) == pytest.approx(0.5)
    assert np.isnan(analysis.crossover_frequency(control.tf([1000.5], [1.0, 0.0])))
    assert np.isnan(analysis.crossover_frequency(control.tf([5e-4], [1.0, 0.0])))
    # a crossing in the last grid interval [1e3 x 10^(-6/3999), 1e3] is still bracketed
    assert analysis.crossover_frequency(control.tf([998.0], [1.0, 0.0])) == pytest.approx(998.0)
    wc = 10000.5 / np.sqrt(10**0.3 - 1)  # -3 dB at 10000.5 rad/s: beyond the range
    assert analysis.bandwidth(control.tf([1.0], [1.0 / wc, 1.0])) == float("inf")
    wc = 9999.5 / np.sqrt(10**0.3 - 1)
    assert analysis.bandwidth(control.tf([1.0], [1.0 / wc, 1.0])) == pytest.approx(9999.5)


def test_root_locus_needs_one_input_and_one_output():
    for B, C in ((np.eye(2), np.ones((1, 2))), (np.ones((2, 1)), np.eye(2))):
        sys = control.ss(-np.eye(2), B, C, np.zeros((C.shape[0], B.shape[1])))
        with pytest.raises(ModelError, match="single-input single-output"):
            analysis.root_locus(sys, [1.0])


def test_naive_test_threshold_floor_is_one():
    # couplings |w_i^H b| are |b_i| for a diagonal A; the threshold is tol x max(1, max|b|)
    assert analysis.modal_controllability_naive(np.diag([-1.0, 2.0]), [[1.0], [1.5e-9]])
    assert not analysis.modal_controllability_naive(np.diag([-1.0, 2.0]), [[1.0], [0.5e-9]])


def test_transmission_zeros_keeps_distinct_common_zeros_and_is_scale_free():
    # d = (s + 1)(s + 2)(s + 4) = s^3 + 7 s^2 + 14 s + 8; both outputs carry (s - 1)(s - 1.5)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-8.0, -14.0, -7.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    C = np.array([[1.5, -2.5, 1.0], [3.0, -5.0, 2.0]])
    tall = control.ss(A, b, C, np.zeros((2, 1)))
    np.testing.assert_allclose(analysis.transmission_zeros(tall).real, [1.0, 1.5], atol=1e-6)
    # the "no common zero" tall system of test_analysis, scaled down a thousandfold
    A2 = np.array([[0.0, 1.0], [-1.0, -2.0]])
    for eps in (1e-4, 1.0, 1e4):
        none = control.ss(
            eps * A2,
            eps * np.array([[0.0], [1.0]]),
            eps * np.array([[-2.0, 1.0], [5.0, 1.0]]),
            np.zeros((2, 1)),
        )
        assert analysis.transmission_zeros(none).size == 0


def test_factored_tf_defaults_and_to_tf_with_zeros():
    tf = analysis.FactoredTF(2.0, np.array([-3.0 + 0j]), np.array([-4.0 + 0j]))
    assert tf.cancelled.size == 0
    t = tf.to_tf()  # 2 (s + 3) / (s + 4)
    assert complex(np.squeeze(t(0.0))) == pytest.approx(2.0 * 3.0 / 4.0)
    assert complex(np.squeeze(t(1.0))) == pytest.approx(2.0 * 4.0 / 5.0)
    # complex pairs with a small imaginary part are quadratic factors, not real ones
    slow = analysis.FactoredTF(1.0, np.zeros(0, complex), np.array([-1 + 0.5j, -1 - 0.5j]))
    assert str(slow) == "1 1 / (s^2+2s+1.25)"


def test_siso_tf_picks_the_channel_and_static_systems():
    A = np.diag([-1.0, -2.0])
    B = np.eye(2)
    C = np.array([[1.0, 0.0], [0.0, 3.0]])
    D = np.array([[0.0, 0.5], [0.25, 0.0]])
    sys = control.ss(A, B, C, D, inputs=["u0", "u1"], outputs=["y0", "y1"])
    tf = analysis.siso_tf(sys, "u1")  # output defaults to the first, y0: the feedthrough 0.5
    assert tf.gain == 0.5 and tf.poles.size == 0
    tf = analysis.siso_tf(sys, 0, 0)  # 1 / (s + 1)
    np.testing.assert_allclose(tf.poles, [-1.0]) and tf.gain == pytest.approx(1.0)
    static = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[2.0]])
    tf = analysis.siso_tf(static)
    assert tf.gain == 2.0 and tf.poles.size == 0 and tf.zeros.size == 0
    zero = control.ss(A, [[1.0], [0.0]], [[0.0, 1.0]], 0)
    tf = analysis.siso_tf(zero)
    assert tf.zeros.size == 0 and tf.poles.size == 0


def test_siso_tf_cancels_the_matching_pole_not_the_nearest_mirror():
    # 1/(s - 1) realised with an unobservable mode at -1: the zero at -1 cancels the pole
    # at -1 (the pole at +1 is the one nearest to -z)
    tf = analysis.siso_tf(control.ss(np.diag([-1.0, 1.0]), [[1.0], [1.0]], [[0.0, 1.0]], 0))
    np.testing.assert_allclose(tf.poles, [1.0]) and tf.zeros.size == 0
    np.testing.assert_allclose(tf.cancelled, [-1.0])


@pytest.mark.parametrize(
    ("pole", "gap", "cancelled"),
    [(-100.0, 5e-5, True), (-100.0, 5e-3, False), (-1.0, 1.5e-6, False), (-1.0, 0.5e-6, True)],
)
def test_siso_tf_cancellation_tolerance_is_relative_above_one(pole, gap, cancelled):
    # (s - z) / ((s - pole)(s + 4)) with z = pole - gap: cancelled when
    # gap <= 1e-6 x max(1, |z|)
    z = pole - gap
    A = np.diag([pole, -4.0])
    r1 = (pole - z) / (pole + 4.0)
    r2 = (-4.0 - z) / (-4.0 - pole)
    tf = analysis.siso_tf(control.ss(A, [[1.0], [1.0]], [[r1, r2]], 0))
    assert (tf.cancelled.size == 1) is cancelled


def test_bandwidth_reference_and_first_bracket():
    # the reference level is |T| at the lowest frequency of the search (1e-6 rad/s)
    wc = 1e-5
    lp = control.tf([1.0], [1.0 / wc, 1.0])
    ref_db = -10 * np.log10(1 + (1e-6 / wc) ** 2)
    expected = wc * np.sqrt(10 ** (-(ref_db - 3.0) / 10) - 1)
    assert analysis.bandwidth(lp) == pytest.approx(expected, rel=1e-9)
    # a drop reached at the second grid point: bracketed by the first two
    w1 = 10 ** (-6 + 10 / 3999)
    bw = analysis.bandwidth(control.tf([1.0], [1.0, 1.0]), drop_db=-2e-14)
    assert 1e-6 <= bw <= w1


def test_roll_critical_speed_below_one_rad_s(thesis):
    # a heavy wheel (I2_W large) stabilises the roll already at slow speed
    p = thesis.replace(I1_W=200.0, I2_W=400.0, I3_W=200.0)
    rw = p.r_w
    k_phi = (p.m_w * rw + p.m_f * (rw + p.r_f) + p.m_t * (rw + p.l_t)) * p.g
    k_psi = p.m_w * rw**2 + p.m_f * rw * (rw + p.r_f) + p.m_t * rw * (rw + p.l_t) + p.I2_W
    expected = np.sqrt(k_phi * (p.I3_W + p.I3_F) / (k_psi * p.I2_W))
    assert expected < 1.0
    assert analysis.roll_critical_speed(p) == pytest.approx(expected, rel=1e-12)


def test_transmission_zero_of_a_badly_scaled_tall_system():
    # the common zero at 2 with one output 1e12 times the other: the Rosenbrock matrix's
    # singular values span 1e12 .. 4 .. 2e-5 there; the rank test is relative to the largest
    A = np.array([[0.0, 1.0], [-1.0, -2.0]])
    C = np.array([[-2.0, 1.0], [-2e12, 1e12]])
    sys = control.ss(A, [[0.0], [1.0]], C, np.zeros((2, 1)))
    np.testing.assert_allclose(analysis.transmission_zeros(sys), [2.0], rtol=1e-6)
