"""Chapter 5's verification rows on a schedule whose every element is known exactly.

``verify.chapter5`` fits the discrete designs over 1-20 rad/s (5.2.2, 5.3) and judges
each printed coefficient to its own last digit. The designs take seconds; here
``chapter5.S`` is replaced by a schedule whose elements are given polynomials (model
slopes with a small intercept, the printed gains themselves, a dual noise reading 10 %
above the thesis-literal one and a predictor form 10 % below), so that every fitted
coefficient, tolerance and verdict is known by hand: a match, one printed digit off,
the transposed 1.9464e-9 of Phi(4,3), and h6's constant that the exact gain only
crosses. The last test runs the real designs once.
"""

from __future__ import annotations

import types
from decimal import Decimal

import numpy as np
import pytest

from unicyclist.design import schedule as S
from unicyclist.verify import chapter5
from unicyclist.verify.reference import lookup

THESIS = lookup("schedule")
GRID = np.arange(1.0, 21.0)  # 5.3: the fits' wheel speeds, rad/s
SPEEDS = (1.0, 2.0, 3.0, 4.0)
H6_CROSSING = 3.4  # rad/s, where the fake exact h6 equals the printed -5e-4


def _h(x):
    """Half a unit of the last digit, from the decimal digits of the number."""
    return 0.5 * 10.0 ** Decimal(repr(float(x))).as_tuple().exponent


def test_half_unit():
    assert chapter5.half_unit(0.146) == pytest.approx(5e-4, rel=1e-12)
    assert chapter5.half_unit(-1.0523e-3) == pytest.approx(5e-8, rel=1e-12)
    assert chapter5.half_unit(28.86) == pytest.approx(5e-3, rel=1e-12)
    assert chapter5.half_unit(1e-9) == pytest.approx(5e-10, rel=1e-12)
    assert chapter5.half_unit(250.0) == pytest.approx(0.05, rel=1e-12)  # '250.0'
    assert chapter5.half_unit(float("nan")) == 0.0
    assert chapter5.half_unit(float("inf")) == 0.0


def test_rounding_bound():
    # sum_k half a unit of c_k times Omega^k, highest power first
    assert chapter5.rounding_bound([1.0, 0.25, 3.0], 2.0) == pytest.approx(
        0.05 * 4 + 0.005 * 2 + 0.05, rel=1e-12
    )
    assert chapter5.rounding_bound([0.0114], 7.0) == pytest.approx(5e-5, rel=1e-12)
    assert chapter5.rounding_bound([1.5, 0.0], 3.0) == pytest.approx(0.05 * 3 + 0.05, rel=1e-12)


def test_symbol():
    assert chapter5.symbol("Phi_3_1") == "Phi(3,1)"
    assert chapter5.symbol("Gamma_2_1") == "Gamma(2,1)"
    assert chapter5.symbol("h7") == "h7"


def test_the_thesis_grids():
    np.testing.assert_array_equal(chapter5.THESIS_FIT_GRID, GRID)
    assert chapter5.VALUE_SPEEDS == SPEEDS


# ----------------------------------------------------------------- a schedule known exactly


def _literal_h(name, w, table):
    if name == "h6":  # the printed constant is crossed at 3.4 rad/s, not fitted
        return -5e-4 + 1e-4 * (w - H6_CROSSING)
    return np.polyval(THESIS[name], w)


def exact(name, w, table, noise="dual", form="filter"):
    """The fake design's element ``name`` at wheel speed ``w``."""
    if name in chapter5.MODEL:
        pub = table[name]
        if len(pub) == 2:
            return THESIS[name][0] * (w + 0.01)  # a slope and a small intercept
        return np.polyval([1.1747e-6, 1.9646e-9, 6.4452e-4], w)  # Phi(4,3) as fitted
    if name.startswith("g"):
        return np.polyval(THESIS[name], w)
    if name.startswith("h"):
        v = _literal_h(name, w, table)
        return v * (1.1 if noise == "dual" else 1.0) * (0.9 if form == "predictor" else 1.0)
    return 0.5  # held constant


class FakeSchedule:
    """Stands in for ``unicyclist.design.schedule`` (the fits are the real ones)."""

    ELEMENT_NAMES = S.ELEMENT_NAMES
    PolynomialFit = S.PolynomialFit

    def __init__(self, table, fn=None):
        self.table = table
        self.exact = fn or exact
        self.fits = []
        self.points = []
        self.fit_polynomial = S.fit_polynomial
        self.varying_elements = S.varying_elements

    def design_point(self, params, w, spec, *, noise="dual", form="filter"):
        self.points.append((float(w), noise))
        v = np.array([self.exact(n, w, self.table, noise, form) for n in S.ELEMENT_NAMES])
        return types.SimpleNamespace(vector=lambda: v)

    def fit_polynomials(self, params, grid, spec, *, form="filter", noise="dual", orders=None):
        self.fits.append((np.array(grid), form, noise, dict(orders)))
        return {
            n: S.fit_polynomial(
                grid,
                [self.exact(n, w, self.table, noise, form) for w in grid],
                orders.get(n, 0),
                name=n,
            )
            for n in S.ELEMENT_NAMES
        }


def _run(monkeypatch, thesis, spec, overrides=(), fn=None):
    table = dict(THESIS, **dict(overrides))
    fake = FakeSchedule(table, fn)
    monkeypatch.setattr(chapter5, "S", fake)

    def fake_lookup(path):
        assert path == "schedule" or path.startswith("schedule.")
        return table if path == "schedule" else table[path.split(".", 1)[1]]

    monkeypatch.setattr(chapter5, "lookup", fake_lookup)
    return fake, {c.id: c for c in chapter5.comparisons(thesis, spec)}


BASE_VERDICTS = {
    "schedule.Phi_4_3": "misprint",
    "schedule.h6": "misprint",
    "schedule.h6.values": "misprint",
}


def _verdicts(rows, changes=None):
    want = {k: BASE_VERDICTS.get(k, "match") for k in rows}
    want.update(changes or {})
    return {k: r.verdict for k, r in rows.items()}, want


def test_rows_and_verdicts_of_the_exact_schedule(monkeypatch, thesis, spec):
    _, rows = _run(monkeypatch, thesis, spec)
    ids = ["schedule.sample_period", "schedule.varying_elements"]
    ids += [f"schedule.{k}" for k in chapter5.MODEL]
    for k in chapter5.GAINS:
        ids += [f"schedule.{k}", f"schedule.{k}.values"]
    ids.append("schedule.seventh_order_note")
    assert list(rows) == ids
    got, want = _verdicts(rows)
    assert got == want


def test_the_fits_asked_for(monkeypatch, thesis, spec):
    # the printed orders (model elements with an intercept: at least 1), on 1-20 rad/s,
    # filter form with the dual reading, its predictor form, and the thesis-literal reading
    fake, _ = _run(monkeypatch, thesis, spec)
    orders = {k: len(THESIS[k]) - 1 for k in chapter5.GAINS}
    orders.update({k: max(len(THESIS[k]) - 1, 1) for k in chapter5.MODEL})
    assert orders["Phi_4_3"] == 2 and orders["Phi_3_1"] == 1 and orders["g1"] == 9
    assert [(f[1], f[2]) for f in fake.fits] == [
        ("filter", "dual"),
        ("predictor", "dual"),
        ("filter", "thesis-literal"),
    ]
    for grid, _, _, o in fake.fits:
        np.testing.assert_array_equal(grid, GRID)
        assert o == orders
    # exact designs on the grid and at 1-4 rad/s, in both readings
    pts = fake.points
    assert pts == (
        [(w, "dual") for w in GRID]
        + [(w, "dual") for w in SPEEDS]
        + [(w, "thesis-literal") for w in GRID]
        + [(w, "thesis-literal") for w in SPEEDS]
    )


def test_sample_period_and_varying_elements(monkeypatch, thesis, spec):
    _, rows = _run(monkeypatch, thesis, spec)
    r = rows["schedule.sample_period"]
    assert (r.published, r.computed, r.tolerance) == (THESIS["sample_period"], 0.01, 0.0)
    r = rows["schedule.varying_elements"]
    assert (r.published, r.computed, r.tolerance) == ([9, 2], [9, 2], 0.0)


def test_varying_elements_counted_by_kind(monkeypatch, thesis, spec):
    # with Gamma(2,1) held constant only one Gamma element varies

    def fewer(name, w, table, noise="dual", form="filter"):
        return 0.25 if name == "Gamma_2_1" else exact(name, w, table, noise, form)

    _, rows = _run(monkeypatch, thesis, spec, fn=fewer)
    r = rows["schedule.varying_elements"]
    assert r.computed == [9, 1] and r.verdict == "differs"


def test_model_rows(monkeypatch, thesis, spec):
    # slopes judged to half a unit of their printed digit; Phi(4,3) coefficient by
    # coefficient, a misprint when 1.9646e-9 (transposed in print) makes it match
    _, rows = _run(monkeypatch, thesis, spec)
    for k in chapter5.MODEL:
        r = rows[f"schedule.{k}"]
        pub = THESIS[k]
        if len(pub) == 2:
            assert r.published == pub[0]
            assert r.computed == pytest.approx(pub[0], rel=1e-9)
            assert r.tolerance == pytest.approx(_h(pub[0]), rel=1e-12)
        else:
            assert r.published == pub
            np.testing.assert_allclose(r.computed, [1.1747e-6, 1.9646e-9, 6.4452e-4], rtol=1e-7)
            assert r.tolerance == pytest.approx(_h(pub[1]), rel=1e-12)
            # the note names the one coefficient read otherwise, as the table reads it
            assert r.note.startswith("1.9464e-09 is read as 1.9646e-09 (a transposition")
            assert r.note.count(" is read as ") == 1


@pytest.mark.parametrize(
    "overrides,changes",
    [
        # Phi(4,3) printed as fitted: a match; with its leading coefficient off: differs
        ({"Phi_4_3": [1.1747e-6, 1.9646e-9, 6.4452e-4]}, {"schedule.Phi_4_3": "match"}),
        ({"Phi_4_3": [1.1757e-6, 1.9464e-9, 6.4452e-4]}, {"schedule.Phi_4_3": "differs"}),
        ({"Phi_4_3": [1.1747e-6, 1.9464e-9, 6.4462e-4]}, {"schedule.Phi_4_3": "differs"}),
        # without the table's reading of the transposed digit the print differs; read at
        # another coefficient it does not explain the print either
        ({"misprint_readings": {}}, {"schedule.Phi_4_3": "differs"}),
        (
            {"misprint_readings": {"Phi_4_3": {"index": 0, "read_as": 1.9646e-9}}},
            {"schedule.Phi_4_3": "differs"},
        ),
        (
            {"misprint_readings": {"Phi_4_3": {"index": 1, "read_as": 1.9656e-9}}},
            {"schedule.Phi_4_3": "differs"},
        ),
        # a slope one unit of its last digit off (half a unit allowed)
        ({"Phi_3_1": [-1.0524e-3, 0.0]}, {"schedule.Phi_3_1": "differs"}),
        ({"Gamma_2_1": [3.5253e-6, 0.0]}, {"schedule.Gamma_2_1": "differs"}),
        # a gain's constant exactly one unit off still matches (one unit allowed), three not;
        # its values differ in both cases (what rounding allows is half a unit), and stay
        # "differs" (there is no misprint to follow from)
        ({"g3": [3.794e-6, 1.737e-5, 0.17]}, {"schedule.g3.values": "differs"}),
        (
            {"g3": [3.794e-6, 1.737e-5, 0.19]},
            {"schedule.g3": "differs", "schedule.g3.values": "differs"},
        ),
        ({"g1": [*THESIS["g1"][:-1], 8.746]}, {"schedule.g1": "differs"}),
        # a Kalman gain one and a half units off: differs, and so do its values
        (
            {"h9": [-8.123e-6, -4.843e-5, 0.2565]},
            {"schedule.h9": "differs", "schedule.h9.values": "differs"},
        ),
    ],
)
def test_verdicts_when_a_printed_number_moves(monkeypatch, thesis, spec, overrides, changes):
    _, rows = _run(monkeypatch, thesis, spec, overrides)
    got, want = _verdicts(rows, changes)
    assert got == want


def test_gain_rows(monkeypatch, thesis, spec):
    # g: the dual fits (the LQ gains do not depend on the noise reading); h: the
    # thesis-literal fits; tolerance one unit of the coarsest printed digit
    _, rows = _run(monkeypatch, thesis, spec)
    for k in chapter5.GAINS:
        pub = THESIS[k]
        r = rows[f"schedule.{k}"]
        assert r.published == pub
        assert r.tolerance == pytest.approx(max(2 * _h(x) for x in pub), rel=1e-12)
        want = np.polyval(pub, GRID) if k != "h6" else [_literal_h("h6", w, THESIS) for w in GRID]
        fitted = np.polyval(r.computed, GRID)
        np.testing.assert_allclose(
            fitted, want if k != "h6" else np.mean(want), rtol=1e-6, atol=1e-12, err_msg=k
        )


def test_value_rows(monkeypatch, thesis, spec):
    # at 1-4 rad/s: the printed polynomial against the fit, within what the printed
    # rounding allows there or 1e-4 of the exact design, whichever is larger
    _, rows = _run(monkeypatch, thesis, spec)
    for k in chapter5.GAINS:
        pub = THESIS[k]
        r = rows[f"schedule.{k}.values"]
        np.testing.assert_allclose(r.published, [np.polyval(pub, w) for w in SPEEDS], rtol=1e-12)
        noise = "dual" if k.startswith("g") else "thesis-literal"
        ex = [exact(k, w, THESIS, noise) for w in SPEEDS]
        if k == "h6":
            np.testing.assert_allclose(
                r.computed, [np.mean([_literal_h("h6", w, THESIS) for w in GRID])] * 4, rtol=1e-9
            )
        else:
            np.testing.assert_allclose(r.computed, ex, rtol=1e-6, atol=1e-12, err_msg=k)
        bound = max(sum(_h(c) * w ** (len(pub) - 1 - i) for i, c in enumerate(pub)) for w in SPEEDS)
        assert r.tolerance == pytest.approx(max(bound, 1e-4 * max(abs(v) for v in ex)), rel=1e-9), k


def test_h_values_judged_on_the_thesis_literal_reading(monkeypatch, thesis, spec):
    # h values 1e-4 relative apart from their print: inside the 1e-4-of-exact tolerance
    # for the literal reading; the dual reading is 10 % away and would differ
    _, rows = _run(monkeypatch, thesis, spec)
    assert rows["schedule.h5.values"].tolerance == pytest.approx(5e-5, rel=1e-9)
    assert rows["schedule.h5.values"].verdict == "match"


def test_kalman_constant_crossed_by_the_exact_gain(monkeypatch, thesis, spec):
    # h6: the literal fit's constant is the mean; the exact gain crosses -5e-4 at 3.4 rad/s
    _, rows = _run(monkeypatch, thesis, spec)
    r = rows["schedule.h6"]
    mean = np.mean([_literal_h("h6", w, THESIS) for w in GRID])
    assert r.computed == [pytest.approx(mean, rel=1e-9)]
    assert "only near Omega = 3.4 rad/s" in r.note
    assert "follows from the misprinted constant of h6" in rows["schedule.h6.values"].note


def _fit(coefs):
    return S.fit_polynomial(GRID, np.polyval(coefs, GRID), len(coefs) - 1)


def _row(pub, lit_coefs, exact_lit):
    lit = _fit(lit_coefs)
    dual = _fit([1.1 * c for c in lit_coefs])
    pred = _fit([0.9 * c for c in lit_coefs])
    return chapter5._kalman_row("hx", pub, lit, dual, pred, np.asarray(exact_lit, float))


@pytest.mark.parametrize(
    "pub,lit,exact_lit,verdict",
    [
        ([0.0265], [0.0265], np.full(20, 0.0265), "match"),
        ([0.0265], [0.0266], np.full(20, 0.0266), "match"),  # one unit
        ([0.0265], [0.02665], np.full(20, 0.02665), "differs"),  # 1.5 units, not crossed
        # crossed by the exact gain, at the end points of its range too
        ([0.0265], [0.0275], 0.0265 + 1e-4 * (GRID - 1), "misprint"),
        ([0.0265], [0.0255], 0.0265 - 1e-4 * (GRID - 1), "misprint"),
        ([0.0265], [0.0275], 0.0266 + 1e-4 * (GRID - 1), "differs"),
        # a polynomial is not judged as a crossed constant, even inside the range
        ([1e-3, 0.0265], [1e-3, 0.0285], np.linspace(0.0, 0.1, 20), "differs"),
    ],
)
def test_kalman_row_verdicts(pub, lit, exact_lit, verdict):
    r = _row(pub, lit, exact_lit)
    assert r.verdict == verdict
    np.testing.assert_allclose(r.computed, lit, rtol=1e-9)
    assert r.tolerance == pytest.approx(max(2 * _h(x) for x in pub), rel=1e-12)


@pytest.mark.parametrize("w0", [1.0, 2.5, 7.3, 19.5])
def test_kalman_row_crossing_speed(w0):
    # exact gain falling through the printed constant at w0 (linear: interpolation exact)
    r = _row([0.0265], [0.03], 0.0265 - 1e-4 * (GRID - w0))
    assert r.verdict == "misprint"
    assert f"only near Omega = {w0:.1f} rad/s" in r.note


@pytest.mark.parametrize("r7,r9,adequate", [(3.5, 1.0, 1.0), (3.0, 1.0, 0.0), (1e-3, 1e-3, 0.0)])
def test_seventh_order_note(monkeypatch, thesis, spec, r7, r9, adequate):
    # figure 5.3.1: 7th order inadequate when its largest residual is over 3 times the 9th's
    orders = []

    def residual(grid, values, order):
        orders.append(order)
        np.testing.assert_array_equal(grid, GRID)
        np.testing.assert_allclose(values, np.polyval(THESIS["g1"], GRID))
        return types.SimpleNamespace(residual_max={7: r7, 9: r9}[order])

    fake = FakeSchedule(THESIS)
    fake.fit_polynomial = residual
    monkeypatch.setattr(chapter5, "S", fake)
    r = {c.id: c for c in chapter5.comparisons(thesis, spec)}["schedule.seventh_order_note"]
    assert orders == [7, 9]
    assert (r.published, r.computed, r.tolerance) == (1.0, adequate, 0.0)


def test_the_real_designs(thesis, spec):
    # the discrete designs of the thesis robot (seconds): verdicts as published
    rows = {c.id: c for c in chapter5.comparisons(thesis, spec)}
    assert {k: r.verdict for k, r in rows.items() if r.verdict != "match"} == BASE_VERDICTS
    fits = chapter5.polynomial_fits(thesis, spec, "filter")
    np.testing.assert_allclose(rows["schedule.g1"].computed, fits["g1"].coefficients)


def test_model_elements_fitted_with_an_intercept(monkeypatch, thesis, spec):
    # a model element printed as a bare constant is still fitted with a slope (order 1)
    table = dict(THESIS, Phi_3_1=[-1.0523e-3])
    fake = FakeSchedule(table)
    monkeypatch.setattr(chapter5, "S", fake)
    monkeypatch.setattr(chapter5, "lookup", lambda path: table[path.split(".", 1)[1]])
    chapter5.polynomial_fits(thesis, spec, "filter")
    ((_, form, noise, orders),) = fake.fits
    assert (form, noise) == ("filter", "dual")
    assert orders["Phi_3_1"] == 1 and orders["h4"] == 0 and orders["g3"] == 2


@pytest.mark.parametrize("w0", [2.5, 7.3, 15.6])
def test_kalman_row_crossing_interpolated_in_its_interval(w0):
    # a curved exact gain: the crossing is interpolated linearly between the two grid
    # speeds that bracket it (an extrapolation from any other interval would miss it)
    exact_lit = 0.0265 - 1e-5 * (GRID**2 - w0**2)
    d = exact_lit - 0.0265
    i = int(np.searchsorted(GRID, w0)) - 1  # GRID[i] < w0 < GRID[i + 1]
    want = GRID[i] + d[i] * (GRID[i + 1] - GRID[i]) / (d[i] - d[i + 1])
    assert abs(want - w0) < 0.2
    r = _row([0.0265], [0.03], exact_lit)
    assert r.verdict == "misprint"
    assert f"only near Omega = {want:.1f} rad/s" in r.note


def _with(**polys):
    def fn(name, w, table, noise="dual", form="filter"):
        if name in polys:
            return np.polyval(polys[name], w)
        return exact(name, w, table, noise, form)

    return fn


@pytest.mark.parametrize(
    "fitted,printed,verdict",
    [
        # Phi(4,3)'s leading coefficient fitted half a unit of its printed digit away: still
        # a match of that digit (the transposition stays the only misprint); 1.5 half units: not
        ([1.17475e-6, 1.9646e-9, 6.4452e-4], None, "misprint"),
        ([1.174775e-6, 1.9646e-9, 6.4452e-4], None, "differs"),
        ([1.174775e-6, 1.9646e-9, 6.4452e-4], [1.1747e-6, 1.9646e-9, 6.4452e-4], "differs"),
        ([1.17475e-6, 1.9646e-9, 6.4452e-4], [1.1747e-6, 1.9646e-9, 6.4452e-4], "match"),
    ],
)
def test_quadratic_model_row_to_half_a_unit(monkeypatch, thesis, spec, fitted, printed, verdict):
    over = {"Phi_4_3": printed} if printed else {}
    _, rows = _run(monkeypatch, thesis, spec, over, fn=_with(Phi_4_3=fitted))
    assert rows["schedule.Phi_4_3"].verdict == verdict


@pytest.mark.parametrize("constant,verdict", [(0.17, "match"), (0.172, "differs")])
def test_gain_coefficient_to_one_unit(monkeypatch, thesis, spec, constant, verdict):
    # g3's printed 0.16 against a fit of 0.17 (one unit) and 0.172 (1.2 units)
    _, rows = _run(monkeypatch, thesis, spec, fn=_with(g3=[3.794e-6, 1.737e-5, constant]))
    assert rows["schedule.g3"].verdict == verdict


def test_value_notes_name_the_readings(monkeypatch, thesis, spec):
    # the h values are judged on the thesis-literal reading and say what the dual gives
    _, rows = _run(monkeypatch, thesis, spec)
    for k in chapter5.GAINS:
        note = rows[f"schedule.{k}.values"].note
        assert ("the project's dual reading gives" in note) == k.startswith("h"), k
