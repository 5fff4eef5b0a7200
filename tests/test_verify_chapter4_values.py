"""Chapter 4's verification rows against values computed here by other routes.

``verify.chapter4.comparisons`` puts each published number of 4.2-4.8 beside a computed
one; ``test_reference.py`` pins the verdicts. Here each computed value is worked out
independently (eigenvectors checked by ``A v = lambda v``, ranks of the controllability
matrix by SVD, transfer functions from ``scipy.signal.ss2tf``, the Riccati gain by
scipy, the heading loop's -3 dB point by root finding), on the thesis robot and on a
large robot whose roll poles (+-1.62 1/s) sit near the turntable and yaw modes.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import scipy.signal

from unicyclist import analysis, linear
from unicyclist.design.lateral import design_lateral
from unicyclist.verify import chapter4
from unicyclist.verify.reference import lookup

from .robots import scaled_robot
from .rows import assert_same_set, computed

W = 2.0  # 4.2's operating wheel speed, rad/s


@pytest.fixture(scope="module", params=["thesis", "large"])
def robot(request, thesis):
    return thesis if request.param == "thesis" else scaled_robot(4.0, 300.0)


@pytest.fixture(scope="module")
def rows(robot, spec):
    return {c.id: c for c in chapter4.comparisons(robot, spec)}


@pytest.fixture(scope="module")
def design(robot, spec):
    return design_lateral(robot, spec.lateral)


def _tf(A, B, C):
    """(leading coefficient, zeros) of C (sI - A)^-1 B from the ss2tf polynomials."""
    num, den = scipy.signal.ss2tf(A, B, C, np.zeros((1, 1)))
    num = num[0]
    num = np.trim_zeros(np.where(np.abs(num) < 1e-9 * np.abs(num).max(), 0, num), "f")
    return num[0] / den[0], np.roots(num)


def test_model_rows(rows, robot):
    # 4.2 at Omega_o = 2 rad/s; the printed A with the signs of A(3,3), A(4,3) undone is
    # what a "misprint" verdict is judged on
    lat = linear.lateral(robot, W)
    r = rows["lateral.model.A"]
    np.testing.assert_array_equal(r.computed, np.asarray(lat.A))
    assert r.published == lookup("lateral.model.A")
    assert r.tolerance == lookup("lateral.model.tol")
    np.testing.assert_array_equal(rows["lateral.model.B"].computed, np.asarray(lat.B))


def test_printed_model_with_the_signs_undone_is_the_misprint(thesis, spec, monkeypatch):
    # replace the printed A by the thesis model with A(3,3), A(4,3) negated: the row must
    # read "misprint"; with any other entry wrong as well it must read "differs"
    A = np.asarray(linear.lateral(thesis, W).A)
    real = chapter4.lookup

    def with_model(printed):
        def fake(path):
            t = copy.deepcopy(real(path))
            t["model"]["A"] = printed.tolist()
            return t

        monkeypatch.setattr(chapter4, "lookup", fake)
        return {c.id: c for c in chapter4.comparisons(thesis, spec)}["lateral.model.A"]

    printed = A.copy()
    printed[2, 2], printed[3, 2] = -A[2, 2], -A[3, 2]
    assert with_model(printed).verdict == "misprint"
    assert with_model(A).verdict == "match"
    for i, j in ((2, 3), (3, 3), (2, 1), (0, 1)):
        bad = printed.copy()
        bad[i, j] += 1.0
        assert with_model(bad).verdict == "differs", (i, j)


def test_open_loop_eigenvectors(rows, robot):
    # 4.4: unit eigenvectors of the stable and unstable roll poles, the yaw pole and the
    # turntable's pole at 0, each signed like the print
    A = np.asarray(linear.lateral(robot, W).A)
    ev = np.linalg.eigvals(A)
    assert_same_set(computed(rows["lateral.open_loop.eigenvalues"].computed), ev)
    roll = ev.real.max()
    yaw = ev[np.argmin(np.abs(ev + 0.065))].real
    for key, val in (
        ("eigenvector_stable_roll", -roll),
        ("eigenvector_unstable_roll", roll),
        ("eigenvector_yaw", yaw),
        ("eigenvector_turntable", 0.0),
    ):
        r = rows[f"lateral.open_loop.{key}"]
        v = np.asarray(r.computed, float)
        lam = ev[np.argmin(np.abs(ev - val))].real
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-9), key
        np.testing.assert_allclose(A @ v, lam * v, atol=1e-7, err_msg=key)
        assert np.dot(v, r.published) > 0, key
        assert r.tolerance == lookup("lateral.open_loop.eigenvector_tol")


def _ctrb_rank(A, b):
    M = np.hstack([np.linalg.matrix_power(A, k) @ b for k in range(A.shape[0])])
    s = np.linalg.svd(M / np.linalg.norm(M, axis=0), compute_uv=False)
    return int(np.sum(s > 1e-9 * s[0]))


def test_controllability_demo(robot, spec):
    # 4.3.2: from the turntable torque alone, rank 3 without yaw friction and 4 with it
    # (the friction couples the turntable's pole at 0 to the yaw rate); all states measured
    d = chapter4.controllability_demo(robot, spec)
    A0 = np.asarray(linear.lateral(robot.replace(f_psi=0.0), W).A)
    b0 = np.asarray(linear.lateral(robot.replace(f_psi=0.0), W).B)[:, :1]
    A, b = np.asarray(linear.lateral(robot, W).A), np.asarray(linear.lateral(robot, W).B)[:, :1]
    assert d["rank_without_friction"] == _ctrb_rank(A0, b0) == 3
    assert d["rank_with_friction"] == _ctrb_rank(A, b) == 4
    assert d["observability_rank"] == 4
    assert d["naive_modal_says_controllable"] is True
    assert [m.controllable for m in d["pbh_without_friction"]].count(False) == 1


def test_controllability_rows(rows):
    c = lookup("lateral.controllability")
    for key, pub in (
        ("observable", 1.0),
        ("controllable_with_viscous_friction", 1.0),
        ("rank_without_friction", c["rank_without_friction"]),
    ):
        r = rows[f"lateral.controllability.{key}"]
        assert (r.published, r.computed, r.tolerance, r.verdict) == (pub, pub, 0.0, "match"), key


@pytest.mark.parametrize("rank,observable,controllable", [(3, 0.0, 0.0), (4, 1.0, 1.0)])
def test_controllability_rows_follow_the_ranks(
    thesis, spec, monkeypatch, rank, observable, controllable
):
    real = chapter4.controllability_demo

    def fake(params, spec_):
        d = dict(real(params, spec_))
        d["observability_rank"] = rank
        d["rank_with_friction"] = rank
        return d

    monkeypatch.setattr(chapter4, "controllability_demo", fake)
    r = {c.id: c for c in chapter4.comparisons(thesis, spec)}
    assert r["lateral.controllability.observable"].computed == observable
    assert r["lateral.controllability.controllable_with_viscous_friction"].computed == controllable


def test_transfer_functions_from_the_polynomials(rows, robot):
    # 4.6: Gamma_t to each state: leading coefficient and zeros of the numerator
    lat = linear.lateral(robot, W)
    A, b = np.asarray(lat.A), np.asarray(lat.B)[:, :1]
    assert rows["lateral.transfer_functions.poles"].tolerance == lookup(
        "lateral.transfer_functions.zero_tol"
    )
    assert_same_set(
        computed(rows["lateral.transfer_functions.poles"].computed), np.linalg.eigvals(A)
    )
    for key, k in (("roll_rate", 0), ("roll", 1), ("yaw_rate", 2), ("turntable_rate", 3)):
        C = np.eye(4)[[k]]
        gain, zeros = _tf(A, b, C)
        g = rows[f"lateral.transfer_functions.{key}.gain"]
        assert g.computed == pytest.approx(gain, rel=1e-9), key
        assert g.published == lookup(f"lateral.transfer_functions.{key}.gain")
        assert g.tolerance == lookup("lateral.transfer_functions.gain_tol")
        z = rows[f"lateral.transfer_functions.{key}.zeros"]
        assert_same_set(computed(z.computed), zeros, tol=1e-5)
        assert z.tolerance == lookup("lateral.transfer_functions.zero_tol")
    r = rows["lateral.transfer_functions.transmission_zeros"]
    assert (r.published, r.computed, r.tolerance) == (0, 0, 0.0)


def test_lqr_rows(rows, design, spec):
    # 4.7.2.1: G = R^-1 B' P with the Riccati P; closed-loop poles eig(A - B G)
    A, B = np.asarray(design.reduced_plant.A), np.asarray(design.reduced_plant.B)[:, :1]
    Q, R = np.asarray(spec.lateral.Q, float), np.atleast_2d(spec.lateral.R)
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    G = np.linalg.solve(R, B.T @ P)
    np.testing.assert_allclose(rows["lateral.lqr.gain"].computed, G.ravel(), rtol=1e-8)
    assert_same_set(computed(rows["lateral.lqr.poles"].computed), np.linalg.eigvals(A - B @ G))
    # 4.8.1: psi_dot / u with the regulator closed, relative degree one
    gain, zeros = _tf(A - B @ G, B, np.eye(3)[[2]])
    lg = rows["lateral.lqr.closed_inner_yaw_rate_leading_gain"]
    assert lg.computed == pytest.approx(gain, rel=1e-9)
    assert lg.computed == pytest.approx(B[2, 0], rel=1e-9)  # C B
    assert lg.tolerance == 0.005  # half a unit of the printed 97.74
    zr = rows["lateral.lqr.closed_inner_yaw_rate_zeros"]
    assert_same_set(computed(zr.computed), zeros, tol=1e-6)
    assert zr.tolerance == 0.005


def test_kalman_rows(rows, design):
    # 4.7.2.2: the filter gain and the poles of A - H (every reduced state measured)
    np.testing.assert_array_equal(rows["lateral.kalman.gain"].computed, design.kalman.gain)
    A = np.asarray(design.reduced_plant.A)
    assert_same_set(
        computed(rows["lateral.kalman.poles"].computed), np.linalg.eigvals(A - design.kalman.gain)
    )


def test_heading_loop_rows(rows, design):
    # 4.8.2: the heading loop's poles, and the first frequency where psi / psi_c, with
    # T = L / (1 + L), falls 3 dB below its low-frequency level
    assert_same_set(
        computed(rows["lateral.heading_loop.closed_loop_poles"].computed), design.heading_loop_poles
    )
    L = design.heading_loop

    def T(w):
        v = complex(np.squeeze(L(1j * w)))
        return abs(v / (1 + v))

    ref = 20 * np.log10(T(1e-6))
    lw = np.linspace(-6, 4, 4001)
    f = np.array([20 * np.log10(T(10**x)) - ref + 3.0 for x in lw])
    i = int(np.flatnonzero(f < 0)[0])
    w3 = 10 ** scipy.optimize.brentq(
        lambda x: 20 * np.log10(T(10**x)) - ref + 3.0, lw[i - 1], lw[i], xtol=1e-13
    )
    assert rows["lateral.heading_loop.bandwidth"].computed == pytest.approx(w3, rel=1e-6)


@pytest.mark.parametrize(
    "frac,verdict",
    [(0.95, "read-off-plot"), (-0.95, "read-off-plot"), (1.05, "differs"), (-1.05, "differs")],
)
def test_bandwidth_read_off_the_figure(thesis, spec, monkeypatch, frac, verdict):
    # figure 4.8.2.4: a bandwidth read off the plot counts as read within its band
    base = {c.id: c for c in chapter4.comparisons(thesis, spec)}["lateral.heading_loop.bandwidth"]
    real = chapter4.lookup
    band = lookup("lateral.heading_loop.bandwidth_tol")

    def fake(path):
        t = copy.deepcopy(real(path))
        t["heading_loop"]["bandwidth"] = base.computed + frac * band
        return t

    monkeypatch.setattr(chapter4, "lookup", fake)
    r = {c.id: c for c in chapter4.comparisons(thesis, spec)}["lateral.heading_loop.bandwidth"]
    assert r.verdict == verdict
    assert r.tolerance == band


@pytest.mark.parametrize("large", [False, True])
def test_without_yaw_friction(thesis, spec, large):
    # f_psi = 0: no yaw pole between -1 and 0 (the yaw row's vector is then one of the
    # double pole at 0, also on the large robot whose unstable roll pole, 1.62 1/s, is
    # nearer 1 than 0 is), and the turntable torque alone reaches only rank 3 (4.3.2)
    p = (scaled_robot(4.0, 300.0) if large else thesis).replace(f_psi=0.0)
    rows = {c.id: c for c in chapter4.comparisons(p, spec)}
    A = np.asarray(linear.lateral(p, W).A)
    v = np.asarray(rows["lateral.open_loop.eigenvector_yaw"].computed, float)
    np.testing.assert_allclose(A @ v, 0.0, atol=1e-9)
    assert chapter4.controllability_demo(p, spec)["rank_with_friction"] == 3
    r = rows["lateral.controllability.controllable_with_viscous_friction"]
    assert (r.computed, r.verdict) == (0.0, "differs")


def test_controllability_rows_of_a_table_saying_no(thesis, spec, monkeypatch):
    # published "not observable" and "not controllable" read 0
    real = chapter4.lookup

    def fake(path):
        t = copy.deepcopy(real(path))
        t["controllability"]["observable"] = False
        t["controllability"]["controllable_with_viscous_friction"] = False
        return t

    monkeypatch.setattr(chapter4, "lookup", fake)
    rows = {c.id: c for c in chapter4.comparisons(thesis, spec)}
    for key in ("observable", "controllable_with_viscous_friction"):
        r = rows[f"lateral.controllability.{key}"]
        assert (r.published, r.computed, r.verdict) == (0.0, 1.0, "differs"), key


def test_wrong_roll_zeros_are_not_excused_as_misprints(thesis, spec, monkeypatch):
    # the roll gains' misprint note does not cover their zeros: wrong zeros differ
    real = chapter4.lookup

    def fake(path):
        t = copy.deepcopy(real(path))
        t["transfer_functions"]["roll_rate"]["zeros"] = [0.0, 0.5]
        t["transfer_functions"]["roll"]["zeros"] = [0.5]
        return t

    monkeypatch.setattr(chapter4, "lookup", fake)
    rows = {c.id: c for c in chapter4.comparisons(thesis, spec)}
    for key in ("roll_rate", "roll"):
        assert rows[f"lateral.transfer_functions.{key}.zeros"].verdict == "differs", key


@pytest.mark.parametrize("f_psi", [0.5, 1.5])
def test_yaw_row_follows_the_yaw_mode_beyond_the_thesis_friction(thesis, spec, f_psi):
    # 4.4: the yaw row is the stable real mode led by the yaw rate. With f_psi = 0.5 N m s
    # the yaw pole (-1.33 1/s) lies beyond -1 1/s; with 1.5 N m s (-3.86 1/s) beyond the
    # stable roll pole (-3.39 1/s) too, so neither a window nor the order of the poles finds it
    p = thesis.replace(f_psi=f_psi)
    A = np.asarray(linear.lateral(p, W).A)
    ev, vecs = np.linalg.eig(A)
    v = np.asarray(
        {c.id: c for c in chapter4.comparisons(p, spec)}[
            "lateral.open_loop.eigenvector_yaw"
        ].computed,
        float,
    )
    shares = np.abs(vecs) / np.linalg.norm(vecs, axis=0)
    led = [k for k in range(4) if ev[k].real < -1e-9 and shares[2, k] > shares[0, k]]
    assert len(led) == 1 and ev[led[0]].real < -1.0
    np.testing.assert_allclose(A @ v, ev[led[0]].real * v, atol=1e-7)
    if f_psi > 1:
        assert ev[led[0]].real < min(e.real for k, e in enumerate(ev) if k != led[0])


def test_yaw_pole_rule_on_hand_built_modes():
    # 4.4's yaw row, the rule alone (states phi_dot, phi, psi_dot, eta_dot): only a stable,
    # real mode led by the yaw rate counts; a tie with the roll rate, an unstable or complex
    # mode does not, and of two led modes the one leaning more on the yaw rate wins
    def pole(values, columns):
        vecs = np.array(columns, complex).T
        return chapter4._yaw_pole(analysis.Eigenstructure(np.array(values, complex), vecs))

    led, tie, roll = [0.1, 0.0, 0.9, 0.1], [0.5, 0.5, 0.5, 0.5], [0.9, 0.3, 0.3, 0.1]
    assert pole([-0.5], [led]) == -0.5
    assert pole([-0.5], [tie]) == 0  # the yaw rate must lead, not tie
    assert pole([-0.5], [roll]) == 0
    assert pole([0.5], [led]) == 0  # unstable
    assert pole([-0.5 + 0.1j], [led]) == 0  # complex
    assert pole([-0.5, -2.0], [[0.3, 0.0, 0.5, 0.5], led]) == -2.0
    assert pole([-2.0, -0.5], [led, [0.3, 0.0, 0.5, 0.5]]) == -2.0
