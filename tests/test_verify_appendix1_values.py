"""Appendix 1's verification rows against closed forms of A.14 and the rolling disc.

``verify.appendix1`` puts each misprint of the printed A.13/A.14 beside what the
derivation gives, the published 3.2/4.2 models beside the Kane model's linearisation,
the derived linear form beside ``unicyclist.linear``, and a thin rolling disc beside its
closed forms. Most tests here hand it a linear form assembled from
``unicyclist.linear.full_matrices`` (A.14 is affine in Omega_o and eta_dot_o), so that
they take milliseconds; the last one runs the symbolic derivation itself (seconds) and
checks the same closed forms on it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from unicyclist import linear, states
from unicyclist.mechanics import derive, full_model, linearise
from unicyclist.verify import appendix1
from unicyclist.verify.model_checks import roll_growth
from unicyclist.verify.reference import lookup

from .robots import hobby_robot

W_, E_ = sp.Symbol("Omega_o"), sp.Symbol("eta_dot_o")


def _affine(m0, mw, me):
    """A sympy matrix m0 + mw Omega_o + me eta_dot_o, terms with a zero factor left out
    (so that an entry without Omega_o evaluates without it)."""
    rows = []
    for a, b, c in zip(m0.ravel(), (mw - m0).ravel(), (me - m0).ravel(), strict=True):
        e = sp.Float(a)
        e += sp.Float(b) * W_ if b != 0 else 0
        e += sp.Float(c) * E_ if c != 0 else 0
        rows.append(e)
    return sp.Matrix(m0.shape[0], m0.shape[1], rows)


def numeric_form(p):
    """A.14 of ``unicyclist.linear`` as a SymbolicLinearForm in Omega_o, eta_dot_o."""
    f0, fw, fe = (linear.full_matrices(p, w, e) for w, e in ((0, 0), (1, 0), (0, 1)))
    mats = {k: _affine(getattr(f0, k), getattr(fw, k), getattr(fe, k)) for k in ("M", "K", "B1")}
    return derive.SymbolicLinearForm(
        **mats,
        states=[sp.Symbol(s) for s in states.FULL_STATES],
        inputs=[sp.Symbol(u) for u in states.FULL_INPUTS],
    )


@pytest.fixture(scope="module", params=["thesis", "hobby"])
def robot(request, thesis):
    return thesis if request.param == "thesis" else hobby_robot()


def _by_id(rows):
    return {c.id: c for c in rows}


def closed_forms(p):
    """(printed, derived) of each misprint row, from A.13/A.14 and the reference notes."""
    k_yaw = (
        p.m_w * p.r_w**2
        + p.m_f * p.r_w * (p.r_w + p.r_f)
        + p.m_t * p.r_w * (p.r_w + p.l_t)
        + p.I2_W
    )
    return {
        "appendix1.M12": (
            -(p.m_w * p.r_f + p.m_t * p.l_t) * p.r_w,
            -(p.m_f * p.r_f + p.m_t * p.l_t) * p.r_w,
        ),
        "appendix1.A13_pitch_turntable": ([0.0, p.I3_T], [p.I3_T, 0.0]),
        "appendix1.A13_roll_turntable": ([-p.I3_W, 0.0], [0.0, -p.I3_T]),
        "appendix1.A13_roll_yaw_rate": ([k_yaw, 0.0], [0.0, k_yaw]),
        "appendix1.A13_yaw_gyro": ([0.0, -p.I2_W], [-p.I2_W, 0.0]),
        "appendix1.A13_turntable": ([-p.I3_T, 0.0], [0.0, -p.I3_T]),
    }


def _check_misprints(rows, p):
    for cid, (printed, derived) in closed_forms(p).items():
        r = rows[cid]
        np.testing.assert_allclose(r.published, printed, rtol=1e-12, atol=1e-15, err_msg=cid)
        np.testing.assert_allclose(r.computed, derived, rtol=1e-12, atol=1e-12, err_msg=cid)
        assert r.tolerance == 1e-9, cid  # identities of the model: equal up to rounding
        assert r.verdict == "misprint", cid
    k = rows["appendix1.K22_33"]
    assert (k.published, k.tolerance, k.verdict) == ("-f psi_dot", 0.0, "misprint")
    assert k.computed == pytest.approx(-p.f_psi, rel=1e-12)
    assert k.note.startswith(lookup("appendix1.notes")[3])
    assert rows["appendix1.M12"].note.startswith(lookup("appendix1.notes")[0])
    assert rows["appendix1.A13_pitch_turntable"].note.startswith(lookup("appendix1.notes")[1])
    assert rows["appendix1.A13_roll_turntable"].note.startswith(lookup("appendix1.notes")[2])


def test_misprints_against_closed_forms(robot):
    # 3.2 M(1,2), five A.13 couplings, A.14 K22(3,3)
    _check_misprints(_by_id(appendix1.misprints(numeric_form(robot), robot)), robot)


def test_symbolic_number_substitutes_parameters_and_operating_point(thesis):
    ps = derive.param_symbols()
    e = ps["m_w"] * ps["r_w"] ** 2 + 3 * W_ - E_ / 2
    assert appendix1.symbolic_number(e, thesis, Omega_o=2.0, eta_dot_o=5.0) == pytest.approx(
        2.1 * 0.2**2 + 6.0 - 2.5, rel=1e-14
    )


def test_derived_vs_linear_at_the_operating_point(robot):
    # A.14 at Omega_o = 2, eta_dot_o = 3, entry by entry, for M, K and B1
    rows = appendix1.derived_vs_linear(numeric_form(robot), robot)
    ref = linear.full_matrices(robot, 2.0, 3.0)
    assert [r.id for r in rows] == [f"appendix1.derived_vs_linear.{n}" for n in ("M", "K", "B1")]
    for r, want in zip(rows, (ref.M, ref.K, ref.B1), strict=True):
        np.testing.assert_allclose(r.computed, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(r.published, want)
        assert (r.tolerance, r.verdict) == (1e-9, "match")


def test_derived_vs_linear_shows_a_wrong_entry(thesis):
    lf = numeric_form(thesis)
    lf.K[5, 3] = lf.K[5, 3] + 1e-6  # a yaw-row entry off by a millionth
    v = {r.id: r.verdict for r in appendix1.derived_vs_linear(lf, thesis)}
    assert v == {
        "appendix1.derived_vs_linear.M": "match",
        "appendix1.derived_vs_linear.K": "differs",
        "appendix1.derived_vs_linear.B1": "match",
    }


def test_published_models_against_the_kane_model(thesis):
    # 3.2 and 4.2 against the full model linearised at rest and at Omega_o = 2 rad/s
    rows = _by_id(appendix1.published_models(thesis))
    A, B = linearise(full_model(), thesis, 0.0, 0.0)
    lon = states.index(states.FULL_STATES, *states.LONGITUDINAL_STATES)
    np.testing.assert_allclose(rows["appendix1.kane_longitudinal.A"].computed, A[np.ix_(lon, lon)])
    np.testing.assert_allclose(rows["appendix1.kane_longitudinal.B"].computed, B[lon, 0])
    A2, B2 = linearise(full_model(), thesis, 2.0, 0.0)
    lat = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    inp = states.index(states.FULL_INPUTS, *states.LATERAL_INPUTS)
    np.testing.assert_allclose(rows["appendix1.kane_lateral.A"].computed, A2[np.ix_(lat, lat)])
    np.testing.assert_allclose(rows["appendix1.kane_lateral.B"].computed, B2[np.ix_(lat, inp)])
    for cid, table in (
        ("kane_longitudinal.A", "longitudinal.model.A"),
        ("kane_longitudinal.B", "longitudinal.model.B"),
        ("kane_lateral.A", "lateral.model.A"),
        ("kane_lateral.B", "lateral.model.B"),
    ):
        r = rows[f"appendix1.{cid}"]
        assert r.published == lookup(table), cid
        assert r.tolerance == lookup(table.rsplit(".", 1)[0] + ".tol"), cid
    assert rows["appendix1.kane_longitudinal.A"].verdict == "match"
    assert rows["appendix1.kane_longitudinal.B"].verdict == "match"
    assert rows["appendix1.kane_lateral.B"].verdict == "match"
    # the printed 4.2 A with the signs of A(3,3), A(4,3) undone matches: a misprint
    assert rows["appendix1.kane_lateral.A"].verdict == "misprint"


def test_kane_lateral_misprint_needs_the_corrected_signs(thesis, monkeypatch):
    # a printed lateral A whose other entries are wrong as well is not a misprint
    real = appendix1.lookup

    def fake(path):
        v = real(path)
        if path == "lateral.model":
            v = dict(v)
            v["A"] = [list(r) for r in v["A"]]
            v["A"][0][1] += 1.0
        return v

    monkeypatch.setattr(appendix1, "lookup", fake)
    assert _by_id(appendix1.published_models(thesis))["appendix1.kane_lateral.A"].verdict == (
        "differs"
    )


@pytest.mark.parametrize("quick,n", [(True, 9), (False, 41)])
def test_disc_check_against_closed_forms(thesis, quick, n):
    # thin uniform disc, m = 2 kg, r = 0.3 m: Omega_c^2 = g / (3 r) (McDonald 2000),
    # static fall rate sqrt(4 g / (5 r)); the roll mode s^2 is the fall rate squared at
    # rest and crosses zero at Omega_c
    c = appendix1.disc_check(thesis, quick=quick)
    g = thesis.g
    assert (c.mass, c.radius) == (2.0, 0.3)
    assert c.critical_speed == pytest.approx(math.sqrt(g / (3 * 0.3)), rel=1e-12)
    assert c.critical_speed_model == pytest.approx(c.critical_speed, rel=1e-7)
    assert c.fall_rate == pytest.approx(math.sqrt(4 * g / (5 * 0.3)), rel=1e-12)
    assert c.fall_rate_model == pytest.approx(c.fall_rate, rel=1e-7)
    np.testing.assert_allclose(c.spin_rates, np.linspace(0, 2 * c.critical_speed, n), rtol=1e-14)
    assert c.roll_mode[0] == pytest.approx(c.fall_rate**2, rel=1e-7)
    d = appendix1.thin_disc(2.0, 0.3, g=g)
    np.testing.assert_allclose(c.roll_mode, [roll_growth(full_model(), d, w) for w in c.spin_rates])
    # Omega_c itself is a grid point, where s^2 is zero up to rounding
    off = np.abs(c.spin_rates - c.critical_speed) > 1e-6 * c.critical_speed
    assert np.all((c.roll_mode > 0)[off] == (c.spin_rates < c.critical_speed)[off])


def test_disc_check_default_is_the_full_curve(thesis):
    assert appendix1.disc_check(thesis).spin_rates.size == 41


def test_disc_check_with_other_gravity():
    # the disc takes g from the robot: the closed forms scale with sqrt(g)
    p = hobby_robot().replace(g=3.7)
    c = appendix1.disc_check(p, quick=True)
    assert c.critical_speed_model == pytest.approx(math.sqrt(3.7 / 0.9), rel=1e-7)
    assert c.fall_rate_model == pytest.approx(math.sqrt(4 * 3.7 / 1.5), rel=1e-7)


def _disc(crit, crit_model, fall, fall_model):
    return appendix1.DiscCheck(
        mass=2.0,
        radius=0.3,
        critical_speed=crit,
        critical_speed_model=crit_model,
        fall_rate=fall,
        fall_rate_model=fall_model,
        spin_rates=np.zeros(0),
        roll_mode=np.zeros(0),
    )


def test_disc_rows_relative_tolerance():
    # a millionth of the closed form: inside matches, outside differs
    rows = appendix1.disc_comparisons(_disc(4.0, 4.0 * (1 + 0.9e-6), 8.0, 8.0 * (1 - 0.9e-6)))
    assert [(r.id, r.published, r.tolerance, r.verdict) for r in rows] == [
        ("appendix1.disc.critical_speed", 4.0, pytest.approx(4e-6), "match"),
        ("appendix1.disc.fall_rate", 8.0, pytest.approx(8e-6), "match"),
    ]
    rows = appendix1.disc_comparisons(_disc(4.0, 4.0 * (1 + 1.1e-6), 8.0, 8.0 * (1 - 1.1e-6)))
    assert [r.verdict for r in rows] == ["differs", "differs"]
    assert [r.computed for r in rows] == [4.0 * (1 + 1.1e-6), 8.0 * (1 - 1.1e-6)]


def test_comparisons_use_what_is_given(thesis, spec, monkeypatch):
    # a derivation and a disc check given are used as they are, nothing is rederived
    def refuse(*a, **k):
        raise AssertionError("given: not to be recomputed")

    monkeypatch.setattr(appendix1.derive, "derive", refuse)
    monkeypatch.setattr(appendix1, "disc_check", refuse)
    lf, dc = numeric_form(thesis), _disc(4.0, 4.0, 8.0, 8.0)
    rows = appendix1.comparisons(thesis, spec, linear_form=lf, disc=dc)
    want = (
        appendix1.misprints(lf, thesis)
        + appendix1.published_models(thesis)
        + appendix1.derived_vs_linear(lf, thesis)
        + appendix1.disc_comparisons(dc)
    )
    assert [r.id for r in rows] == [r.id for r in want]
    assert len(rows) == 16
    for a, b in zip(rows, want, strict=True):
        assert a.verdict == b.verdict and a.note == b.note, a.id
        np.testing.assert_array_equal(
            np.asarray(a.computed, dtype=object), np.asarray(b.computed, dtype=object)
        )


@pytest.mark.parametrize("quick", [False, True])
def test_comparisons_derive_when_not_given(thesis, spec, monkeypatch, quick):
    # without them: the derivation in its fast (inexact-arithmetic) form, the disc check
    # with the same quick setting
    calls = []
    lf = numeric_form(thesis)
    monkeypatch.setattr(appendix1.derive, "derive", lambda exact=True: calls.append(exact) or "eq")
    monkeypatch.setattr(appendix1.derive, "linear_form", lambda eq: calls.append(eq) or lf)
    real = appendix1.disc_check
    monkeypatch.setattr(
        appendix1,
        "disc_check",
        lambda p, quick=False: calls.append(("disc", quick)) or real(p, quick=True),
    )
    kw = {"quick": True} if quick else {}
    rows = _by_id(appendix1.comparisons(thesis, spec, **kw))
    assert calls == [False, "eq", ("disc", quick)]
    _check_misprints(rows, thesis)


def test_misprints_of_the_derivation_itself(thesis):
    # the symbolic derivation (seconds): the same closed forms, and A.14 entry by entry
    lf = derive.linear_form(derive.derive(exact=False))
    _check_misprints(_by_id(appendix1.misprints(lf, thesis)), thesis)
    for r in appendix1.derived_vs_linear(lf, thesis):
        assert r.verdict == "match", r.id
