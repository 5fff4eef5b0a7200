"""Chapter 3's verification rows against values computed here by other routes.

``verify.chapter3.comparisons`` puts each published number of 3.2-3.9 beside a computed
one; ``test_reference.py`` pins the verdicts. Here each computed value is worked out
independently (scipy's Riccati solver, polynomial roots of ``scipy.signal.ss2tf``,
eigenvectors checked by ``A v = lambda v``, the lag's phase maximised numerically, the
sensitivity's band edges found by root finding), each row's published value and
tolerance are checked against the reference table, and the bands within which values
read off the thesis's figures count as read (figures 3.6.2-3.6.5) are probed on both
sides.
"""

from __future__ import annotations

import copy
import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import scipy.signal

from unicyclist import linear
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.verify import chapter3
from unicyclist.verify.reference import lookup

from .rows import assert_same_set, computed


@pytest.fixture(scope="module")
def design(thesis, spec):
    return design_longitudinal(thesis, spec.longitudinal)


@pytest.fixture(scope="module")
def rows(thesis, spec):
    return {c.id: c for c in chapter3.comparisons(thesis, spec)}


def _zeros_of(A, B, C):
    """Zeros of the SISO C (sI - A)^-1 B as roots of the ss2tf numerator."""
    num, _ = scipy.signal.ss2tf(A, B, C, np.zeros((1, 1)))
    num = np.trim_zeros(np.where(np.abs(num[0]) < 1e-9 * np.abs(num[0]).max(), 0, num[0]), "f")
    return np.roots(num)


# the rows judged against the table: (path of the published value, path of its tolerance)
TABLE_ROWS = {
    "longitudinal.model.A": ("model.A", "model.tol"),
    "longitudinal.model.B": ("model.B", "model.tol"),
    "longitudinal.open_loop.eigenvector_unstable": (
        "open_loop.eigenvector_unstable",
        "open_loop.eigenvector_tol",
    ),
    "longitudinal.open_loop.eigenvector_stable": (
        "open_loop.eigenvector_stable",
        "open_loop.eigenvector_tol",
    ),
    "longitudinal.lqr.gain": ("lqr.gain", "lqr.gain_tol"),
    "longitudinal.lag.max_phase_lag_deg": ("lag.max_phase_lag_deg", "lag.max_phase_lag_deg_tol"),
    "longitudinal.lag.max_phase_lag_frequency": (
        "lag.max_phase_lag_frequency",
        "lag.max_phase_lag_frequency_tol",
    ),
    "longitudinal.outer_loop.compensated_damping": (
        "outer_loop.compensated_damping",
        "outer_loop.compensated_damping_tol",
    ),
    "longitudinal.outer_loop.compensated_natural_frequency": (
        "outer_loop.compensated_natural_frequency",
        "outer_loop.compensated_natural_frequency_tol",
    ),
    "longitudinal.kalman.gain": ("kalman.gain", "kalman.gain_tol"),
    "longitudinal.full_loop.inner_loop_zero": (
        "full_loop.inner_loop_zero",
        "full_loop.inner_loop_tol",
    ),
}

SET_ROWS = {
    "longitudinal.open_loop.eigenvalues": ("open_loop.eigenvalues", "open_loop.tol"),
    "longitudinal.transmission_zeros.zeros": ("transmission_zeros.zeros", "transmission_zeros.tol"),
    "longitudinal.lqr.poles": ("lqr.poles", "lqr.poles_tol"),
    "longitudinal.outer_loop.closed_loop_poles": (
        "outer_loop.closed_loop_poles",
        "outer_loop.closed_loop_poles_tol",
    ),
    "longitudinal.kalman.poles": ("kalman.poles", "kalman.poles_tol"),
    "longitudinal.full_loop.poles": ("full_loop.poles", "full_loop.tol"),
    "longitudinal.full_loop.zeros": ("full_loop.zeros", "full_loop.tol"),
    "longitudinal.full_loop.inner_loop_poles": (
        "full_loop.inner_loop_poles",
        "full_loop.inner_loop_tol",
    ),
}

# read off figures 3.6.2-3.6.5: (tolerance shown, band within which the value counts as read)
PLOT_ROWS = {
    "longitudinal.uncompensated_loop.oscillatory_damping": (0.03, 0.05),
    "longitudinal.uncompensated_loop.real_pole": (0.15, 0.2),
    "longitudinal.outer_loop.phase_margin_deg": (5.0, 5.0),
    "longitudinal.outer_loop.crossover_frequency": (0.1, 0.1),
    "longitudinal.outer_loop.sensitivity_amplification_band": (0.25, 0.25),
}


def test_every_row_once(rows):
    ids = [c.id for c in chapter3.comparisons(*_thesis_and_spec())]
    assert len(ids) == len(set(ids)) == 25
    assert set(TABLE_ROWS) | set(SET_ROWS) | set(PLOT_ROWS) | {
        "longitudinal.transmission_zeros.reduced_order_zeros"
    } == set(rows)


def _thesis_and_spec():
    from unicyclist import preset
    from unicyclist.design.spec import thesis_spec

    return preset("thesis"), thesis_spec()


def test_published_values_and_tolerances_from_the_table(rows):
    # 3.2-3.9 as transcribed in published.toml
    for cid, (val, tol) in TABLE_ROWS.items():
        r = rows[cid]
        assert r.published == lookup(f"longitudinal.{val}"), cid
        assert r.tolerance == lookup(f"longitudinal.{tol}"), cid
        assert r.verdict in ("match", "differs"), cid
    for cid, (val, tol) in SET_ROWS.items():
        r = rows[cid]
        assert r.tolerance == lookup(f"longitudinal.{tol}"), cid
        assert_same_set(computed(r.published), computed(lookup(f"longitudinal.{val}")), tol=0)
        assert r.verdict == "match", cid


def test_model_rows_are_the_decoupled_model(rows, thesis):
    # 3.2: A and B of the longitudinal model, B as a vector
    lon = linear.longitudinal(thesis)
    np.testing.assert_array_equal(rows["longitudinal.model.A"].computed, np.asarray(lon.A))
    np.testing.assert_array_equal(rows["longitudinal.model.B"].computed, np.asarray(lon.B).ravel())


def test_open_loop_eigenvalues_and_unit_eigenvectors(rows, thesis):
    # 3.3: eigenvalues +-lambda, 0; unit eigenvectors of +lambda and -lambda, signed like print
    A = np.asarray(linear.longitudinal(thesis).A)
    assert_same_set(
        computed(rows["longitudinal.open_loop.eigenvalues"].computed), np.linalg.eigvals(A)
    )
    lam = np.max(np.linalg.eigvals(A).real)
    for key, val in (("eigenvector_unstable", lam), ("eigenvector_stable", -lam)):
        r = rows[f"longitudinal.open_loop.{key}"]
        v = np.asarray(r.computed, float)
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(A @ v, val * v, atol=1e-9)
        assert np.dot(v, r.published) > 0
        assert r.verdict == "match"


def test_up_to_sign_follows_the_published_sign():
    # a vector is flipped exactly when it points away from the printed one
    np.testing.assert_array_equal(
        chapter3._up_to_sign([1.0, 0.0], np.array([0.5, 0.1])), [0.5, 0.1]
    )
    np.testing.assert_array_equal(
        chapter3._up_to_sign([1.0, 0.0], np.array([-0.5, 0.1])), [0.5, -0.1]
    )
    np.testing.assert_array_equal(
        chapter3._up_to_sign([1.0, 0.0], np.array([0.25 + 0.5j, 1])), [0.25, 1.0]
    )


def test_transmission_zeros_are_numerator_roots(rows, design):
    # 3.4: zeros of Omega / Gamma_w; the reduced plant (two outputs, one input) has none
    A, B = np.asarray(design.plant.A), np.asarray(design.plant.B)
    C = np.array([[1.0, 0.0, 0.0]])
    assert_same_set(
        computed(rows["longitudinal.transmission_zeros.zeros"].computed), _zeros_of(A, B, C)
    )
    r = rows["longitudinal.transmission_zeros.reduced_order_zeros"]
    assert (r.published, r.computed, r.tolerance, r.verdict) == (0, 0, 0.0, "match")


def test_lqr_rows_from_the_riccati_equation(rows, design, spec):
    # 3.5.2: g = R^-1 B' P, P from the continuous algebraic Riccati equation
    A, B = np.asarray(design.reduced_plant.A), np.asarray(design.reduced_plant.B)
    Q, R = np.asarray(spec.longitudinal.Q, float), np.atleast_2d(spec.longitudinal.R)
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    g = np.linalg.solve(R, B.T @ P).ravel()
    np.testing.assert_allclose(rows["longitudinal.lqr.gain"].computed, g, rtol=1e-8)
    assert_same_set(
        computed(rows["longitudinal.lqr.poles"].computed),
        np.linalg.eigvals(A - B @ g.reshape(1, 2)),
    )


def test_lag_network_extreme_phase(rows, spec):
    # 3.6: K1 = (b0 s + b1) / (a0 s + a1); the most negative phase, found numerically
    b0, b1 = spec.longitudinal.lag_numerator
    a0, a1 = spec.longitudinal.lag_denominator

    def phase(w):
        return np.angle((b0 * 1j * w + b1) / (a0 * 1j * w + a1))

    res = scipy.optimize.minimize_scalar(
        lambda lw: phase(10**lw), bounds=(-2, 3), method="bounded", options={"xatol": 1e-10}
    )
    w = 10**res.x
    assert rows["longitudinal.lag.max_phase_lag_frequency"].computed == pytest.approx(w, rel=1e-6)
    assert rows["longitudinal.lag.max_phase_lag_deg"].computed == pytest.approx(
        -np.degrees(phase(w)), rel=1e-9
    )


def _poles_at_gain(sys, k):
    """Roots of den(s) + k num(s): the loop u = k (r - y) closed on num / den."""
    num, den = control.tfdata(control.ss2tf(sys))
    num, den = np.asarray(num[0][0], float), np.asarray(den[0][0], float)
    num = np.r_[np.zeros(len(den) - len(num)), num]
    return np.roots(den + k * num)


def test_uncompensated_loop_at_the_printed_gain(rows, design):
    # figure 3.6.2 at k = -0.13: damping of the complex pair, the real pole nearest 0
    p = _poles_at_gain(design.uncompensated_loop, lookup("longitudinal.uncompensated_loop.gain"))
    pair = p[p.imag > 1e-6][0]
    real = p[np.abs(p.imag) < 1e-6]
    assert rows["longitudinal.uncompensated_loop.oscillatory_damping"].computed == pytest.approx(
        -pair.real / abs(pair), rel=1e-6
    )
    assert rows["longitudinal.uncompensated_loop.real_pole"].computed == pytest.approx(
        real[np.argmin(np.abs(real))].real, rel=1e-6
    )


def test_damping_of_a_pole():
    # zeta = -Re p / |p|: 3-4-5 triangles
    assert chapter3._damping(complex(-3.0, 4.0)) == pytest.approx(0.6)
    assert chapter3._damping(complex(3.0, -4.0)) == pytest.approx(-0.6)


def test_outer_loop_rows(rows, design):
    # 3.6: the poles with K0 and no filter; the dominant (smallest) complex pair
    p = design.outer_loop_poles
    assert_same_set(computed(rows["longitudinal.outer_loop.closed_loop_poles"].computed), p)
    dom = min(p[p.imag > 0], key=abs)
    assert rows["longitudinal.outer_loop.compensated_damping"].computed == pytest.approx(
        -dom.real / abs(dom), rel=1e-12
    )
    assert rows["longitudinal.outer_loop.compensated_natural_frequency"].computed == (
        pytest.approx(abs(dom), rel=1e-12)
    )


@pytest.mark.parametrize("outer_gain", [-0.05, -0.15])
def test_dominant_pair_of_other_outer_gains(thesis, spec, outer_gain):
    # K0 = -0.15: a pair with imaginary part 0.6 rad/s (below 1); K0 = -0.05: the outer
    # loop's poles are all real, and the damping and frequency are then NaN
    s = dataclasses.replace(
        spec, longitudinal=dataclasses.replace(spec.longitudinal, outer_gain=outer_gain)
    )
    d = design_longitudinal(thesis, s.longitudinal)
    r = {c.id: c for c in chapter3.comparisons(thesis, s)}
    p = d.outer_loop_poles
    cpx = p[p.imag > 1e-9]
    zeta = r["longitudinal.outer_loop.compensated_damping"].computed
    wn = r["longitudinal.outer_loop.compensated_natural_frequency"].computed
    if cpx.size:
        dom = min(cpx, key=abs)
        assert 0 < dom.imag < 1.0
        assert (zeta, wn) == pytest.approx((-dom.real / abs(dom), abs(dom)), rel=1e-12)
    else:
        assert np.isnan(zeta) and np.isnan(wn)


def test_margins_of_the_compensated_loop(rows, design):
    # figure 3.6.4: phase margin and gain crossover of K0 K1 L, from python-control
    _, pm, _, wgc = control.margin(design.compensated_loop)
    assert rows["longitudinal.outer_loop.phase_margin_deg"].computed == pytest.approx(pm)
    assert rows["longitudinal.outer_loop.crossover_frequency"].computed == pytest.approx(wgc)


def test_sensitivity_band_edges(rows, design):
    # figure 3.6.5: where 20 log10 |S| crosses 0.1 dB, S = 1 / (1 + L), by root finding
    L = design.compensated_loop

    def excess(lw):
        s_ = 1.0 / abs(1.0 + complex(np.squeeze(L(1j * 10**lw))))
        return 20 * np.log10(s_) - 0.1

    lw = np.linspace(-2, 3, 2001)
    f = np.array([excess(x) for x in lw])
    cross = np.flatnonzero(np.sign(f[:-1]) != np.sign(f[1:]))
    assert cross.size == 2
    edges = [scipy.optimize.brentq(excess, lw[i], lw[i + 1], xtol=1e-13) for i in cross]
    # compared in decades: the row holds log10 of the edges
    got = rows["longitudinal.outer_loop.sensitivity_amplification_band"].computed
    step = 5 / 4999  # the grid's spacing in decades
    assert got[0] == pytest.approx(edges[0] + step / 2, abs=step / 2 + 1e-12)
    assert got[1] == pytest.approx(edges[1] - step / 2, abs=step / 2 + 1e-12)


def test_no_amplification_band():
    # L = 1 / (s + 1): |S| = |s + 1| / |s + 2| < 1 at every frequency
    band = chapter3._amplification_band(control.tf([1.0], [1.0, 1.0]))
    assert len(band) == 2 and all(np.isnan(band))


def test_kalman_rows(rows, design):
    # 3.7: the filter gain and the poles of A - H C with both reduced states measured
    np.testing.assert_array_equal(rows["longitudinal.kalman.gain"].computed, design.kalman.gain)
    A = np.asarray(design.reduced_plant.A)
    assert_same_set(
        computed(rows["longitudinal.kalman.poles"].computed),
        np.linalg.eigvals(A - design.kalman.gain),
    )


def test_full_loop_poles_and_zeros_uncancelled(rows, design):
    # 3.9: Omega / Omega_c with the filter: every closed-loop eigenvalue is a pole, and
    # the filter poles come back as zeros (no cancellation)
    cl = design.closed_loop
    i = list(cl.input_labels).index("Omega_c")
    o = list(cl.output_labels).index("Omega")
    A, B, C = np.asarray(cl.A), np.asarray(cl.B)[:, [i]], np.asarray(cl.C)[[o], :]
    assert_same_set(
        computed(rows["longitudinal.full_loop.poles"].computed), np.linalg.eigvals(A), tol=1e-6
    )
    assert_same_set(
        computed(rows["longitudinal.full_loop.zeros"].computed), _zeros_of(A, B, C), tol=1e-5
    )


def _inner_zero(design, j):
    """3.9's inner loop solved here with the estimate first: x_hat' = A x_hat - B g x_hat
    + H (x - x_hat - r_j e_j), x' = A x - B g x_hat; output theta; zero of theta / r_j."""
    A, B = np.asarray(design.reduced_plant.A), np.asarray(design.reduced_plant.B)
    g, H = design.lqr.gain.reshape(1, 2), design.kalman.gain
    Acl = np.block([[A - B @ g - H, H], [-B @ g, A]])
    Bj = np.r_[-H[:, j], 0.0, 0.0].reshape(4, 1)
    return _zeros_of(Acl, Bj, np.array([[0.0, 0.0, 0.0, 1.0]]))


def test_inner_loop_rows(rows, design):
    # 3.9: the inner LQG loop's poles are the regulator's and the filter's (separation)
    A, B = np.asarray(design.reduced_plant.A), np.asarray(design.reduced_plant.B)
    g, H = design.lqr.gain.reshape(1, 2), design.kalman.gain
    want = np.r_[np.linalg.eigvals(A - B @ g), np.linalg.eigvals(A - H)]
    assert_same_set(computed(rows["longitudinal.full_loop.inner_loop_poles"].computed), want)
    zs = [_inner_zero(design, j) for j in range(2)]
    assert all(z.size == 1 for z in zs)
    target = lookup("longitudinal.full_loop.inner_loop_zero")
    best = min((complex(z[0]) for z in zs), key=lambda z: abs(z - target))
    assert rows["longitudinal.full_loop.inner_loop_zero"].computed == pytest.approx(best.real)
    # the two channels' zeros differ, so picking the wrong one would show
    assert abs(zs[0][0] - zs[1][0]) > 0.1
    tfs = chapter3._inner_loop_tfs(design)
    for t, z in zip(tfs, zs, strict=True):
        assert_same_set(t.zeros, z, tol=1e-8)
        assert_same_set(t.poles, want)


def _shifted(monkeypatch, frac):
    """Run the comparisons with each read-off-plot value moved ``frac`` of its band away
    from the computed one (up for one half, down for the other)."""
    thesis, spec = _thesis_and_spec()
    base = {c.id: c for c in chapter3.comparisons(thesis, spec)}
    real = chapter3.lookup

    def fake(path):
        t = copy.deepcopy(real(path))
        for cid, (_, band) in PLOT_ROWS.items():
            _, table, key = cid.split(".")
            got = base[cid].computed
            if key == "sensitivity_amplification_band":
                t[table][key] = [10 ** (g + frac * band) for g in got]
            else:
                t[table][key] = got + frac * band * (1 if key != "real_pole" else -1)
        return t

    monkeypatch.setattr(chapter3, "lookup", fake)
    return {c.id: c for c in chapter3.comparisons(thesis, spec)}


@pytest.mark.parametrize("frac", [0.98, -0.98])
def test_read_off_plot_values_inside_their_band(monkeypatch, frac):
    rows_ = _shifted(monkeypatch, frac)
    for cid, (tol, _) in PLOT_ROWS.items():
        assert rows_[cid].verdict == "read-off-plot", cid
        assert rows_[cid].tolerance == tol, cid


@pytest.mark.parametrize("frac", [1.02, -1.02])
def test_read_off_plot_values_outside_their_band_differ(monkeypatch, frac):
    rows_ = _shifted(monkeypatch, frac)
    for cid in PLOT_ROWS:
        assert rows_[cid].verdict == "differs", cid
