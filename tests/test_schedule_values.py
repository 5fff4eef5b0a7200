"""Gain scheduling (chapter 5) piece by piece against independent computations: grids and
their rules, polynomial fits of known polynomials, a spline through data that is exactly
cubic in log(Omega), the frozen closed loop stepped by hand, small exact schedules."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from unicyclist import linear
from unicyclist.design import schedule as sc
from unicyclist.design.spec import DesignSpec, LateralSpec
from unicyclist.errors import DesignTypeError, ScheduleError, ScheduleTypeError, UnicyclistError

N_EL = 25 + 5 + 3 + 9


def test_element_names():
    # 5.2.2, 5.3: Phi(i,j) and Gamma(i,1) 1-based, g1-g3, h1-h9 row by row
    names = sc.ELEMENT_NAMES
    assert len(names) == N_EL
    assert names[:2] == ("Phi_1_1", "Phi_1_2") and names[5] == "Phi_2_1"
    assert names[24] == "Phi_5_5" and names[25] == "Gamma_1_1" and names[29] == "Gamma_5_1"
    assert names[30:33] == ("g1", "g2", "g3")
    assert names[33:] == tuple(f"h{k}" for k in range(1, 10))


# ------------------------------------------------------------------ grids


def test_geometric_grid_values():
    np.testing.assert_allclose(sc.geometric_grid(1, 8, 4), [1.0, 2.0, 4.0, 8.0], rtol=1e-14)
    want = 0.5 * np.array([1.0, 3**0.5, 3.0, 3**1.5, 9.0])  # ratio sqrt(3) per step
    np.testing.assert_allclose(sc.geometric_grid(0.5, 4.5, 5), want, rtol=1e-14)


def test_geometric_grid_rules():
    for name, kw in (("lower", "lo"), ("upper", "hi")):
        for bad in (True, "1", None, math.nan, math.inf, -math.inf):
            args = {"lo": 1.0, "hi": 8.0, kw: bad}
            with pytest.raises(ScheduleError, match=rf"{name} wheel speed = .* must be a finite"):
                sc.geometric_grid(args["lo"], args["hi"], 4)
    for lo in (0.0, -1.0):
        with pytest.raises(ScheduleError, match=rf"lower wheel speed {lo:g} rad/s must be > 0"):
            sc.geometric_grid(lo, 8.0, 4)
    for hi in (1.0, 0.5):
        with pytest.raises(ScheduleError, match=rf"\[1, {hi:g}\] rad/s must have lo < hi"):
            sc.geometric_grid(1.0, hi, 4)
    for pts in (3, 0, -4, True, 4.0, "4"):
        with pytest.raises(ScheduleError, match=r"grid points = .* must be an integer >= 4"):
            sc.geometric_grid(1.0, 8.0, pts)
    assert sc.geometric_grid(1e-3, 1.0 + 1e-3, 4).size == 4


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        ("abc", "is not a list of numbers"),
        ([1.0, "x", 3.0], "is not a list of numbers"),
        ([[1.0, 2.0], [3.0, 4.0]], r"one-dimensional, got shape \(2, 2\)"),
        ([1.0, math.nan, 3.0, 4.0], "non-finite"),
        ([1.0, 2.0, math.inf, 4.0], "non-finite"),
        ([1.0, 1.0, 2.0, 3.0], "duplicate point 1 rad/s"),
        ([1.0, 2.0, 3.0, 3.0], "duplicate point 3 rad/s"),
        ([1.0, 2.0, 2.5, 2.5, 4.0], "duplicate point 2.5 rad/s"),
        ([2.0, 1.0, 3.0, 4.0], "sorted in increasing order"),
        ([1.0, 2.0, 4.0, 3.0], "sorted in increasing order"),
        ([4.0, 3.0, 2.0, 1.0], "sorted in increasing order"),
        ([0.0, 1.0, 2.0, 3.0], "starts at 0 rad/s; it must be > 0"),
        ([-1.0, 1.0, 2.0, 3.0], "starts at -1 rad/s; it must be > 0"),
    ],
)
def test_grid_rules(grid, match):
    with pytest.raises(ScheduleError, match=match):
        sc.fit_polynomial(grid, np.zeros(np.size(np.asarray(grid, dtype=object))), 0)


def test_grid_sizes():
    # a schedule needs 4 knots, polynomial fits 2 (fit_polynomials) or 1 (fit_polynomial);
    # the point count is checked before any design is made
    with pytest.raises(ScheduleError, match="has 3 points, at least 4 are needed"):
        sc.build_schedule(None, grid=[1.0, 2.0, 3.0])  # type: ignore[arg-type]
    with pytest.raises(ScheduleError, match="has 1 points, at least 2 are needed"):
        sc.fit_polynomials(None, [1.0])  # type: ignore[arg-type]
    assert sc.fit_polynomial([2.0], [5.0], 0).coefficients.tolist() == [5.0]


# ------------------------------------------------------------------ polynomial fits


def test_fit_recovers_a_polynomial():
    w = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    y = 2 * w**2 - 3 * w + 1
    f = sc.fit_polynomial(w, y, 2, name="Phi_1_3")
    np.testing.assert_allclose(f.coefficients, [2.0, -3.0, 1.0], atol=1e-12)
    assert f.order == 2 and f.name == "Phi_1_3" and f.domain == (1.0, 5.0)
    assert f.residual_max < 1e-12 and f.residual_rms < 1e-12
    assert f(10.0) == pytest.approx(171.0, rel=1e-12)
    np.testing.assert_allclose(f([0.0, -1.0]), [1.0, 6.0], atol=1e-12)
    # a higher order keeps the highest power first, with zero leading coefficients
    g = sc.fit_polynomial(w, y, 3)
    assert g.coefficients.size == 4
    np.testing.assert_allclose(g.coefficients, [0.0, 2.0, -3.0, 1.0], atol=1e-10)


def test_fit_residuals_by_hand():
    # y = [0, 1, 0] on [1, 2, 3]: the best constant and the best line are both 1/3;
    # residuals -1/3, 2/3, -1/3: rms sqrt(2/9), max 2/3
    for order in (0, 1):
        f = sc.fit_polynomial([1.0, 2.0, 3.0], [0.0, 1.0, 0.0], order)
        assert f(2.0) == pytest.approx(1.0 / 3.0, rel=1e-12)
        assert f.residual_rms == pytest.approx(math.sqrt(2.0 / 9.0), rel=1e-12)
        assert f.residual_max == pytest.approx(2.0 / 3.0, rel=1e-12)
        assert f.coefficients.size == order + 1


def test_fit_rules():
    w = [1.0, 2.0, 3.0]
    for bad in ([1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [1.0, math.nan, 3.0], [[1.0, 2.0, 3.0]]):
        with pytest.raises(ScheduleError, match=r"g1: values must be 3 finite numbers"):
            sc.fit_polynomial(w, bad, 1, name="g1")
    for bad in (-1, True, 1.0, "1"):
        with pytest.raises(ScheduleError, match=r"h2: polynomial order .* must be an integer"):
            sc.fit_polynomial(w, [1.0, 2.0, 3.0], bad, name="h2")
    with pytest.raises(
        ScheduleError, match=r"order 3 needs at least 4 grid points, the grid has 3"
    ):
        sc.fit_polynomial(w, [1.0, 2.0, 3.0], 3)
    assert sc.fit_polynomial(w, [1.0, 2.0, 5.0], 2).residual_max < 1e-12
    assert sc.fit_polynomial(w, [4.0, 4.0, 4.0], 0).coefficients.tolist() == pytest.approx([4.0])


def _lowest_order(w, y, rtol, atol, max_order):
    # independent: numpy.polyfit and the stated rule
    scale = np.max(np.abs(y))
    for k in range(max_order + 1):
        if len(y) < k + 1:
            return k - 1
        r = y - np.polyval(np.polyfit(w, y, k), w)
        if np.max(np.abs(r)) <= rtol * scale + atol:
            return k
    return max_order


def test_choose_order_is_the_lowest_that_fits():
    w = np.linspace(1.0, 5.0, 12)
    cases = [
        (3.0 + 0 * w, 1e-3),
        (5.0 - 2.0 * w, 1e-3),
        (1.0 / w, 1e-3),
        (1.0 / w, 1e-6),
        (np.exp(w / 3.0), 1e-4),
        (100.0 + 0.02 * w**2, 1e-3),  # the curvature is within 1e-3 of the scale: a line
        (100.0 + 0.2 * w**2, 1e-3),
    ]
    for y, rtol in cases:
        want = _lowest_order(w, y, rtol, 1e-12, 9)
        got = sc.choose_order(w, y, rtol=rtol, name="x")
        assert got.order == want, (y, rtol)
        if got.order < 9:
            assert got.residual_max <= rtol * np.max(np.abs(y)) + 1e-12
    assert sc.choose_order(w, 100.0 + 0.02 * w**2).order == 1
    assert sc.choose_order(w, 100.0 + 0.2 * w**2).order == 2
    # atol: a tiny curve within atol takes order 0
    assert sc.choose_order(w, 1e-9 * w, rtol=0.0, atol=1e-8).order == 0
    assert sc.choose_order(w, 1e-9 * w, rtol=0.0, atol=1e-12).order == 1
    assert sc.choose_order(w, np.zeros_like(w)).order == 0
    # a residual equal to the tolerance meets it: zero data fit exactly, tolerance zero
    assert sc.choose_order(w, np.zeros_like(w), rtol=0.0, atol=0.0).order == 0


def test_choose_order_limits():
    # no order within max_order meets the tolerance: the max_order fit
    w = np.linspace(1.0, 5.0, 12)
    y = np.where(np.arange(12) % 2 == 0, 1.0, -1.0)
    assert sc.choose_order(w, y, max_order=3).order == 3
    assert sc.choose_order(w, y, max_order=0).order == 0
    # fewer points than the orders to try: stops at the interpolating order
    assert sc.choose_order([1.0, 2.0, 3.0], [0.0, 1.0, 0.0], rtol=0.0, atol=0.0).order == 2
    with pytest.raises(ScheduleError, match="h4: no data to fit"):
        sc.choose_order([], [], name="h4")


def test_varying_elements():
    # a model element varies when its spread exceeds rtol times its largest magnitude
    vals = np.ones((3, N_EL))
    i = sc.ELEMENT_NAMES.index
    vals[:, i("Phi_1_3")] = [1.0, 1.002, 1.004]  # spread 0.004 / 1.004 > 1e-3
    vals[:, i("Phi_3_1")] = [-2.0, -2.0005, -2.001]  # 0.001 / 2.001 < 1e-3
    vals[:, i("Gamma_2_1")] = [0.0, 0.0, 0.0]  # identically zero: not varying
    vals[:, i("Gamma_1_1")] = [0.0, 1e-9, 2e-9]  # from zero: varies
    vals[:, i("g1")] = [1.0, 5.0, 9.0]  # gains are not model elements
    vals[:, i("h3")] = [1.0, 5.0, 9.0]
    assert sc.varying_elements(vals) == ["Phi_1_3", "Gamma_1_1"]
    assert sc.varying_elements(vals, rtol=1e-4) == ["Phi_1_3", "Phi_3_1", "Gamma_1_1"]
    assert sc.varying_elements(vals, rtol=0.5) == ["Gamma_1_1"]
    # with no allowance any spread counts, and a constant column still does not vary
    assert sc.varying_elements(vals, rtol=0.0) == ["Phi_1_3", "Phi_3_1", "Gamma_1_1"]


# ------------------------------------------------------------------ spline schedules


def _cubic_schedule(out_of_range="refuse"):
    """Every element exactly cubic in x = log(Omega): the not-a-knot spline is that
    cubic, so the schedule can be checked at any wheel speed."""
    knots = np.array([0.5, 1.0, 2.5, 4.0, 9.0])
    rng = np.random.default_rng(7)
    cub = rng.normal(size=(4, N_EL))  # c3, c2, c1, c0 per element

    def exact(w):
        x = np.log(w)
        return ((cub[0] * x + cub[1]) * x + cub[2]) * x + cub[3]

    values = np.array([exact(w) for w in knots])
    s = sc.GainSchedule(
        knots=knots,
        values=values,
        coefficients=sc._spline(knots, values),
        T=0.01,
        kalman_form="filter",
        out_of_range=out_of_range,
    )
    return s, exact


def test_schedule_is_the_spline_everywhere_in_its_domain():
    s, exact = _cubic_schedule()
    assert s.domain == (0.5, 9.0)
    for w in (0.5, 0.6, 1.0, 1.7, 2.5, 3.99, 4.0, 6.0, 9.0):
        np.testing.assert_allclose(s.vector(w), exact(w), rtol=1e-9, atol=1e-9)
    j = sc.ELEMENT_NAMES.index("h5")
    np.testing.assert_allclose(
        s.element("h5", [0.7, 3.0]), [exact(0.7)[j], exact(3.0)[j]], rtol=1e-9
    )
    assert s.element("g2", 2.0).shape == (1,)
    with pytest.raises(ScheduleError, match="unknown scheduled element 'g4'"):
        s.element("g4", [1.0])


def test_schedule_domain_refuse_and_clamp():
    s, exact = _cubic_schedule()
    for w in (0.4999, 9.0001, 0.0, -1.0, 100.0):
        with pytest.raises(ScheduleError, match=r"outside the schedule's domain \[0\.5, 9\] rad/s"):
            s.vector(w)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ScheduleError, match="is not finite"):
            s(bad)
    for bad in ("fast", None, [1.0]):
        with pytest.raises(ScheduleTypeError, match="is not a number"):
            s(bad)
    c, _ = _cubic_schedule("clamp")
    np.testing.assert_allclose(c.vector(0.1), exact(0.5), rtol=1e-9)
    np.testing.assert_allclose(c.vector(50.0), exact(9.0), rtol=1e-9)
    assert c(50.0).wheel_speed == 9.0 and c(0.1).wheel_speed == 0.5 and c(3.0).wheel_speed == 3.0
    with pytest.raises(ScheduleError, match=r"out_of_range = 'wrap' must be 'refuse' or 'clamp'"):
        _cubic_schedule("wrap")


def test_scheduled_gains_layout():
    v = np.arange(float(N_EL))
    g = sc.ScheduledGains.from_vector(2.0, v, "predictor")
    np.testing.assert_array_equal(g.Phi, v[:25].reshape(5, 5))
    assert g.Phi[0, 1] == 1.0 and g.Phi[1, 0] == 5.0
    assert g.Gamma.shape == (5, 1) and g.Gamma[2, 0] == 27.0
    assert g.lqr_gain.shape == (1, 3) and g.lqr_gain[0, 2] == 32.0
    assert g.kalman_gain.shape == (3, 3) and g.kalman_gain[1, 0] == 36.0
    assert g.kalman_gain[2, 2] == 41.0
    assert g.wheel_speed == 2.0 and g.kalman_form == "predictor"


def test_table_reproduces_the_schedule():
    s, exact = _cubic_schedule()
    t = s.to_table()
    assert t["domain"] == [0.5, 9.0] and t["knots"] == s.knots.tolist()
    assert (t["sample_period"], t["kalman_form"], t["out_of_range"]) == (0.01, "filter", "refuse")
    assert t["kalman_noise"] == "dual"
    assert set(t["elements"]) == set(sc.ELEMENT_NAMES)
    # the documented formula on interval i
    for w in (0.7, 3.0, 8.0):
        i = int(np.searchsorted(t["knots"], w)) - 1
        d = math.log(w) - math.log(t["knots"][i])
        for name in ("Phi_1_3", "g1", "h9"):
            e = t["elements"][name]
            v = ((e["c3"][i] * d + e["c2"][i]) * d + e["c1"][i]) * d + e["c0"][i]
            assert v == pytest.approx(exact(w)[sc.ELEMENT_NAMES.index(name)], rel=1e-9, abs=1e-9)


# ------------------------------------------------------------------ frozen designs


def test_design_point_model_is_the_zoh_of_the_lateral_heading_model(thesis, spec):
    # 5.2.2: ZOH of linear.lateral_heading's (A, B[:, Gamma_t]) by one matrix exponential
    d = sc.design_point(thesis, 3, spec)
    assert d.wheel_speed == 3.0 and type(d.wheel_speed) is float
    lat = linear.lateral_heading(thesis, 3.0)
    A, B = np.asarray(lat.A), np.asarray(lat.B)[:, :1]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 6))]]) * 0.01)
    np.testing.assert_allclose(d.model.Phi, E[:5, :5], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d.model.Gamma, E[:5, 5:], rtol=1e-12, atol=1e-15)
    v = d.vector()
    np.testing.assert_array_equal(v[:25], d.model.Phi.ravel())
    np.testing.assert_array_equal(v[30:33], d.lqr.gain.ravel())
    np.testing.assert_array_equal(v[33:], d.kalman.gain.ravel())
    assert d.kalman.gain.shape == (3, 3) and d.lqr.gain.shape == (1, 3)


def test_design_point_spec_forms_and_sample_period(thesis, spec):
    a = sc.design_point(thesis, 2.0, spec)
    assert a.model.T == 0.01 and a.lqr.T == 0.01
    # a LateralSpec alone takes the thesis's sample period; T overrides it
    b = sc.design_point(thesis, 2.0, spec.lateral)
    np.testing.assert_array_equal(a.vector(), b.vector())
    assert sc.design_point(thesis, 2.0, None).model.T == 0.01
    c = sc.design_point(thesis, 2.0, spec, T=0.02)
    assert c.model.T == 0.02 and c.lqr.T == 0.02 and c.kalman.T == 0.02
    d = sc.design_point(thesis, 2.0, DesignSpec(sample_period=0.005))
    assert d.model.T == 0.005
    # the spec's lateral weights are used: a heavier R gives smaller gains
    e = sc.design_point(thesis, 2.0, LateralSpec(R=1000.0))
    assert np.all(np.abs(e.lqr.gain) < np.abs(a.lqr.gain))
    with pytest.raises(DesignTypeError, match="spec must be a DesignSpec or LateralSpec, got dict"):
        sc.design_point(thesis, 2.0, {})  # type: ignore[arg-type]
    with pytest.raises(UnicyclistError, match="wheel speed"):
        sc.design_point(thesis, math.nan, spec)


def _step(plant, gains, k, x, xh):
    """One sample of the controller in the plant, from the equations of 5.3 and 4.9
    (psi_c = 0): the estimate, the command, the next plant state and prediction."""
    red = [0, 1, 2]
    Pr, Gr = gains.Phi[np.ix_(red, red)], gains.Gamma[red, :]
    y = x[red]
    G, H = gains.lqr_gain, gains.kalman_gain
    if gains.kalman_form == "filter":
        cur = xh + H @ (y - xh)
        u = -G @ cur - k * x[4]
        xh_next = Pr @ cur + Gr @ u
    else:
        u = -G @ xh - k * x[4]
        xh_next = Pr @ xh + Gr @ u + H @ (y - xh)
    return np.r_[plant.Phi @ x + plant.Gamma @ u, xh_next]


@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_frozen_closed_loop_is_one_sample_of_the_loop(form):
    rng = np.random.default_rng(11)
    plant = sc.ZOH(Phi=rng.normal(size=(5, 5)), Gamma=rng.normal(size=(5, 1)), T=0.01)
    gains = sc.ScheduledGains.from_vector(2.0, rng.normal(size=N_EL), form)
    A = sc.frozen_closed_loop(plant, gains, -0.06)
    assert A.shape == (8, 8)
    for _ in range(3):
        x, xh = rng.normal(size=5), rng.normal(size=3)
        np.testing.assert_allclose(
            A @ np.r_[x, xh], _step(plant, gains, -0.06, x, xh), rtol=1e-12, atol=1e-12
        )
    # frozen_eigenvalues leaves out the eta_dot row and column
    keep = [0, 1, 2, 4, 5, 6, 7]
    np.testing.assert_allclose(
        np.sort_complex(sc.frozen_eigenvalues(plant, gains, -0.06)),
        np.sort_complex(np.linalg.eigvals(A[np.ix_(keep, keep)])),
        rtol=1e-10,
        atol=1e-12,
    )


# ------------------------------------------------------------------ exact schedules


@pytest.fixture(scope="module")
def small(thesis, spec):
    return sc.build_schedule(thesis, spec, lo=1.0, hi=8.0, points=4)


def test_small_schedule_knots_and_accuracy(thesis, spec, small):
    np.testing.assert_allclose(small.knots, [1.0, 2.0, 4.0, 8.0], rtol=1e-14)
    assert small.T == 0.01 and small.kalman_form == "filter" and small.kalman_noise == "dual"
    assert small.out_of_range == "refuse"
    for i, w in enumerate(small.knots):
        exact = sc.design_point(thesis, float(w), spec).vector()
        np.testing.assert_array_equal(small.values[i], exact)
        np.testing.assert_allclose(small.vector(float(w)), exact, rtol=1e-10, atol=1e-13)
    acc = small.accuracy
    # check points at 1/4, 1/2, 3/4 of each octave in log(Omega): 2^(i + f)
    want = sorted(2.0 ** (i + f) for i in range(3) for f in (0.25, 0.5, 0.75))
    np.testing.assert_allclose(acc.check_points, want, rtol=1e-12)
    pts = acc.check_points
    exact = np.array([sc.design_point(thesis, float(w), spec).vector() for w in pts])
    approx = np.array([small.vector(float(w)) for w in pts])
    err = np.max(np.abs(approx - exact), axis=0)
    allv = np.vstack([small.values, exact])
    for j, name in enumerate(sc.ELEMENT_NAMES):
        assert acc.max_abs_error[name] == pytest.approx(err[j], rel=1e-9, abs=1e-15)
        if name[0] in "gh":
            scale = np.max(np.abs(allv[:, j]))
        else:
            mat = name.split("_")[0]
            cols = [i for i, n in enumerate(sc.ELEMENT_NAMES) if n.startswith(mat + "_")]
            scale = np.max(np.abs(allv[:, cols]))
        want_rel = err[j] / scale if scale > 0 else 0.0
        assert acc.max_rel_error[name] == pytest.approx(want_rel, rel=1e-9, abs=1e-15)
    gains = [v for k, v in acc.max_rel_error.items() if k[0] in "gh"]
    model = [v for k, v in acc.max_rel_error.items() if k[0] in "PG"]
    assert acc.worst_gain_rel_error == max(gains) and acc.worst_model_rel_error == max(model)
    assert acc.worst_gain_rel_error != acc.worst_model_rel_error


def test_schedule_options(thesis, spec):
    s = sc.build_schedule(
        thesis,
        spec,
        grid=[1.0, 2.0, 3.0, 5.0],
        T=0.02,
        form="predictor",
        out_of_range="clamp",
        check=False,
    )
    assert s.accuracy is None and s.T == 0.02 and s.kalman_form == "predictor"
    assert s.out_of_range == "clamp" and s.knots.tolist() == [1.0, 2.0, 3.0, 5.0]
    d = sc.design_point(thesis, 3.0, spec, T=0.02, form="predictor")
    np.testing.assert_array_equal(s.values[2], d.vector())
    assert s(10.0).wheel_speed == 5.0
    with pytest.raises(ScheduleError, match=r"out_of_range = 'x' must be 'refuse' or 'clamp'"):
        sc.build_schedule(thesis, spec, out_of_range="x")  # type: ignore[arg-type]
    # a LateralSpec alone: the thesis's sample period
    assert sc.build_schedule(thesis, spec.lateral, grid=[1, 2, 3, 4], check=False).T == 0.01


def test_fit_polynomials_orders(thesis, spec):
    grid = [1.0, 2.0, 3.0, 4.0, 5.0]
    fits = sc.fit_polynomials(thesis, grid, spec, orders={"g1": 2, "h1": 0}, max_order=3)
    assert set(fits) == set(sc.ELEMENT_NAMES)
    vals = np.array([sc.design_point(thesis, w, spec).vector() for w in grid])
    j = sc.ELEMENT_NAMES.index("g1")
    assert fits["g1"].order == 2
    np.testing.assert_allclose(fits["g1"].coefficients, np.polyfit(grid, vals[:, j], 2), rtol=1e-8)
    assert fits["h1"].order == 0
    assert fits["h1"].coefficients[0] == pytest.approx(vals[:, sc.ELEMENT_NAMES.index("h1")].mean())
    k = sc.ELEMENT_NAMES.index("g2")
    assert fits["g2"].order == sc.choose_order(grid, vals[:, k], max_order=3).order
    assert fits["Phi_1_1"].order == 0  # does not vary with Omega
    with pytest.raises(ScheduleError, match=r"unknown scheduled element 'g9'"):
        sc.fit_polynomials(thesis, grid, spec, orders={"g9": 2})


def test_design_point_refuses_a_wheel_speed_that_is_not_a_number(thesis, spec):
    for bad in ("2.0", True, None):
        with pytest.raises(UnicyclistError, match="wheel speed Omega_o = .* must be a finite"):
            sc.design_point(thesis, bad, spec)  # type: ignore[arg-type]


def test_default_grid_and_polynomial_order(thesis, spec):
    # the default schedule: 40 knots from 0.5 to 20 rad/s; the default fits go up to the
    # ninth order of 5.3
    s = sc.build_schedule(thesis, spec, check=False)
    np.testing.assert_allclose(s.knots, np.geomspace(0.5, 20.0, 40), rtol=1e-14)
    fits = sc.fit_polynomials(thesis, sc.geometric_grid(0.5, 20.0, 14), spec, rtol=1e-15)
    assert fits["g1"].order == 9
