"""Gain schedule over wheel speed (thesis chapter 5) and the `schedule` command."""

from __future__ import annotations

import json
import math
import tomllib
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist import states
from unicyclist.cli import main
from unicyclist.controllers.reference import ScheduledController
from unicyclist.design import schedule as S
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import ScheduleError, SimulationError
from unicyclist.params import preset
from unicyclist.sim.lpv import simulate_heading
from unicyclist.verify.reference import lookup

P = preset("thesis")
K_PSI = thesis_spec().lateral.heading_gain
# The thesis's fit grid: Omega = 1, 2, ..., 20 rad/s reproduces its printed g1, g2, g3 and
# Phi/Gamma coefficients to every printed digit (found by trying grids; not stated in 5.3).
THESIS_GRID = np.arange(1.0, 21.0)


def half_unit(x: float) -> float:
    """Half a unit of the last printed digit of a transcribed value."""
    return 0.5 * 10.0 ** Decimal(repr(float(x))).as_tuple().exponent


@pytest.fixture(scope="module")
def sched():
    return S.build_schedule(P, lo=0.5, hi=20.0, points=40)


@pytest.fixture(scope="module")
def thesis_fits():
    orders = {k: len(lookup(f"schedule.{k}")) - 1 for k in ("g1", "g2", "g3")}
    return S.fit_polynomials(P, THESIS_GRID, orders=orders)


# ----------------------------------------------------------------- published values


def test_5_2_2_varying_elements():
    """5.2.2: nine elements of Phi and two of Gamma vary with wheel speed."""
    values = np.array([S.design_point(P, w).vector() for w in THESIS_GRID])
    published = sorted(k for k in lookup("schedule") if k.startswith(("Phi_", "Gamma_")))
    assert sorted(S.varying_elements(values)) == published


@pytest.mark.parametrize(
    "name",
    [
        "Phi_3_1",
        "Phi_4_1",
        "Phi_5_1",
        "Phi_3_2",
        "Phi_4_2",
        "Phi_5_2",
        "Phi_1_3",
        "Phi_2_3",
        "Gamma_1_1",
        "Gamma_2_1",
    ],
)
def test_5_2_2_slopes(name):
    """5.2.2: the linear elements' slopes, to the five printed digits."""
    pub = lookup(f"schedule.{name}")
    fit = S.fit_polynomials(P, THESIS_GRID, orders={name: 1})[name]
    assert fit.coefficients[0] == pytest.approx(pub[0], rel=1e-4)
    assert abs(fit.coefficients[1]) < 1e-3 * abs(pub[0])  # the thesis drops the intercept


def test_5_2_2_phi_4_3_quadratic():
    """Phi(4,3): quadratic and constant terms match; the printed linear term 1.9464e-9 is
    a transposition of 1.9646e-9."""
    pub = lookup("schedule.Phi_4_3")
    c = S.fit_polynomials(P, THESIS_GRID, orders={"Phi_4_3": 2})["Phi_4_3"].coefficients
    assert c[0] == pytest.approx(pub[0], rel=1e-4)
    assert c[2] == pytest.approx(pub[2], rel=1e-4)
    assert c[1] == pytest.approx(1.9646e-9, rel=1e-3)


@pytest.mark.parametrize("name", ["g1", "g2", "g3"])
def test_5_3_lqr_gain_polynomials(thesis_fits, name):
    """5.3: g1 (order 9), g2 (9), g3 (2): every coefficient to its printed 3-4 digits,
    and the values in 1-4 rad/s."""
    pub = np.array(lookup(f"schedule.{name}"))
    fit = thesis_fits[name]
    # within one unit of the last printed digit (3.46549 against a printed 3.466)
    tol = np.array([2 * half_unit(c) for c in pub])
    assert np.all(np.abs(fit.coefficients - pub) <= tol * (1 + 1e-9))
    # values in 1-4 rad/s: the printed polynomial can be trusted only to the rounding of
    # its coefficients, sum_k (half a unit of c_k) Omega^k, which grows fast with Omega
    w = np.linspace(1, 4, 13)
    bound = sum(half_unit(c) * w ** (len(pub) - 1 - k) for k, c in enumerate(pub))
    assert np.all(np.abs(fit(w) - np.polyval(pub, w)) <= bound)
    assert np.all(np.abs(fit(w) - np.polyval(pub, w)) <= 0.07 * np.abs(fit(w)))


def test_printed_polynomials_diverge_beyond_5_rad_s():
    """The printed g1 (rounded coefficients) drifts from the exact designs beyond ~5 rad/s."""
    pub = lookup("schedule.g1")
    exact = {w: S.design_point(P, w).lqr.gain[0, 0] for w in (2.0, 8.0)}
    assert np.polyval(pub, 2.0) == pytest.approx(exact[2.0], rel=0.01)
    assert abs(np.polyval(pub, 8.0) - exact[8.0]) > 0.5


def test_kalman_form_filter_is_closer_to_the_thesis():
    """The thesis's h3 slope (1.635e-3) is the filter (current estimate) gain's, not the
    predictor's (5.3 does not say which; MATLAB's dlqe returns the filter form)."""
    pub = lookup("schedule.h3")[1]
    slope = {}
    for form in ("filter", "predictor"):
        fit = S.fit_polynomials(P, THESIS_GRID, form=form, orders={"h3": 2})["h3"]
        slope[form] = fit.coefficients[1]
    assert abs(slope["filter"] - pub) < 0.1 * pub < abs(slope["predictor"] - pub)


def test_ninth_order_adequate_seventh_not():
    """Figure 5.3.1: over the fit grid the 7th-order residual is several times the 9th's."""
    g1 = np.array([S.design_point(P, w).lqr.gain[0, 0] for w in THESIS_GRID])
    r7 = S.fit_polynomial(THESIS_GRID, g1, 7).residual_max
    r9 = S.fit_polynomial(THESIS_GRID, g1, 9).residual_max
    assert r7 > 3 * r9


# ----------------------------------------------------------------- schedule vs frozen designs


def test_schedule_equals_frozen_designs_at_knots(sched):
    for w in sched.knots[::7]:
        exact = S.design_point(P, float(w)).vector()
        np.testing.assert_allclose(sched.vector(float(w)), exact, rtol=1e-11, atol=1e-14)
    g = sched(float(sched.knots[3]))
    d = S.design_point(P, float(sched.knots[3]))
    np.testing.assert_allclose(g.lqr_gain, d.lqr.gain, rtol=1e-11)
    np.testing.assert_allclose(g.kalman_gain, d.kalman.filter_gain, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(g.Phi, d.model.Phi, rtol=1e-12, atol=1e-15)
    assert g.kalman_form == "filter"


def test_error_between_knots_within_reported_bound(sched):
    acc = sched.accuracy
    assert acc is not None
    assert acc.worst_gain_rel_error < 1e-4  # reported in chapter 5 of the report
    rng = np.random.default_rng(5)
    ws = np.exp(rng.uniform(np.log(0.5), np.log(20.0), 12))
    scale = np.max(np.abs(sched.values), axis=0)
    for w in ws:
        err = np.abs(sched.vector(float(w)) - S.design_point(P, float(w)).vector())
        for j, name in enumerate(S.ELEMENT_NAMES):
            if name[0] in "gh":
                assert err[j] <= 1.5 * acc.max_abs_error[name] + 1e-12 * scale[j], name


def test_polynomials_extrapolate_badly_spline_does_not(sched, thesis_fits):
    """Beyond the thesis range the schedule holds; a 9th-order polynomial in Omega does
    not, even fitted over the same 1-20 rad/s grid (it misses between points near 1)."""
    w = 1.25
    exact = S.design_point(P, w).lqr.gain[0, 0]
    assert sched(w).lqr_gain[0, 0] == pytest.approx(exact, rel=1e-5)
    assert abs(thesis_fits["g1"](w) - exact) > 1e-3 * exact


def test_out_of_range_refuse_and_clamp(sched):
    with pytest.raises(ScheduleError, match=r"25 rad/s is outside .*\[0.5, 20\]"):
        sched(25.0)
    with pytest.raises(ScheduleError, match="not finite"):
        sched(math.nan)
    with pytest.raises(ScheduleError, match="not a number"):
        sched("fast")  # type: ignore[arg-type]
    clamp = S.build_schedule(P, lo=1.0, hi=4.0, points=6, out_of_range="clamp", check=False)
    np.testing.assert_array_equal(clamp.vector(10.0), clamp.vector(4.0))
    np.testing.assert_array_equal(clamp.vector(0.1), clamp.vector(1.0))
    assert clamp(10.0).wheel_speed == 4.0
    with pytest.raises(ScheduleError, match="refuse"):
        S.build_schedule(P, out_of_range="wrap")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "grid, match",
    [
        ([1.0, 2.0, 3.0], "at least 4"),
        ([1.0, 3.0, 2.0, 4.0], "sorted"),
        ([1.0, 2.0, 2.0, 4.0], "duplicate point 2"),
        ([1.0, 2.0, math.nan, 4.0], "non-finite"),
        ([0.0, 1.0, 2.0, 3.0], "must be > 0"),
        ([-1.0, 1.0, 2.0, 3.0], "must be > 0"),
        ([[1.0, 2.0], [3.0, 4.0]], "one-dimensional"),
        (["a", "b", "c", "d"], "not a list of numbers"),
    ],
)
def test_degenerate_grids(grid, match):
    with pytest.raises(ScheduleError, match=match):
        S.build_schedule(P, grid=grid, check=False)


def test_degenerate_ranges_and_fits():
    with pytest.raises(ScheduleError, match="lo < hi"):
        S.geometric_grid(4.0, 2.0, 10)
    with pytest.raises(ScheduleError, match=r"must be > 0"):
        S.geometric_grid(0.0, 2.0, 10)
    with pytest.raises(ScheduleError, match="finite"):
        S.geometric_grid(1.0, math.inf, 10)
    with pytest.raises(ScheduleError, match="integer >= 4"):
        S.geometric_grid(1.0, 2.0, 2)
    with pytest.raises(ScheduleError, match="order 9 needs at least 10 grid points"):
        S.fit_polynomial([1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0], 9, name="g1")
    with pytest.raises(ScheduleError, match="unknown scheduled element"):
        S.fit_polynomials(P, [1.0, 2.0, 3.0], orders={"g7": 2})


def test_zero_wheel_speed_design_is_refused_clearly():
    """At Omega = 0 roll is uncontrollable from the turntable: no stabilising design."""
    from unicyclist.errors import DesignError

    with pytest.raises(DesignError, match="Omega = 0 rad/s has no stabilising solution"):
        S.design_point(P, 0.0)


# ----------------------------------------------------------------- closed loops


def test_frozen_loops_stable_over_range_fixed_design_not(sched):
    fixed = S.ScheduledGains.from_design(S.design_point(P, 2.0))
    ws = np.geomspace(0.5, 20.0, 25)
    rho_s = [
        np.max(np.abs(S.frozen_eigenvalues(S.lateral_discrete_model(P, w, 0.01), sched(w), K_PSI)))
        for w in ws
    ]
    rho_f = [
        np.max(np.abs(S.frozen_eigenvalues(S.lateral_discrete_model(P, w, 0.01), fixed, K_PSI)))
        for w in ws
    ]
    assert max(rho_s) < 1
    assert max(rho_f) > 1  # one design does not suffice over the range (4.10, 5.1)


def test_turntable_mode_is_the_excluded_unit_eigenvalue(sched):
    pl = S.lateral_discrete_model(P, 3.0, 0.01)
    A = S.frozen_closed_loop(pl, sched(3.0), K_PSI)
    full = np.linalg.eigvals(A)
    assert np.min(np.abs(full - 1.0)) < 1e-12
    assert len(S.frozen_eigenvalues(pl, sched(3.0), K_PSI)) == A.shape[0] - 1


@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_controller_steps_match_frozen_closed_loop(form):
    """The sample-by-sample controller and the closed-loop matrix are the same system."""
    d = S.design_point(P, 3.0, form=form)
    g = S.ScheduledGains.from_design(d)
    pl = S.lateral_discrete_model(P, 3.0, 0.01)
    x0 = np.array([0.0, 0.05, 0.0, 0.0, 0.0])
    run = simulate_heading(
        P,
        ScheduledController(ScheduledController.fixed(d), K_PSI),
        wheel_speed=3.0,
        heading_command=0.0,
        duration=0.5,
        T=0.01,
        initial_state=x0,
    )
    A = S.frozen_closed_loop(pl, g, K_PSI)
    z = np.concatenate([x0, np.zeros(3)])
    for k in range(len(run.time)):
        np.testing.assert_allclose(run.states[k], z[:5], atol=1e-12)
        z = A @ z


def test_heading_step_figure_5_3_3(sched):
    """Figure 5.3.3: the scheduled controller at 100 Hz turns the unicycle to the new
    heading with a small roll excursion and tiny motor torque."""
    run = simulate_heading(
        P,
        ScheduledController(sched, K_PSI),
        wheel_speed=2.0,
        heading_command=1.0,
        duration=10.0,
        T=0.01,
    )
    psi = run.states[:, states.LATERAL_HEADING_STATES.index("psi")]
    assert not run.diverged
    assert psi[-1] == pytest.approx(1.0, abs=0.02)
    assert psi[5] < 0  # non-minimum phase: heading first moves the wrong way (4.8.2)
    assert np.max(np.abs(run.torque)) < 0.1  # N m at the motor (figure 4.8.2.5c scale)
    # at the design speed the scheduled gains are the frozen ones: same run
    fixed = ScheduledController(ScheduledController.fixed(S.design_point(P, 2.0)), K_PSI)
    run2 = simulate_heading(P, fixed, wheel_speed=2.0, heading_command=1.0, duration=10.0, T=0.01)
    np.testing.assert_allclose(run.states, run2.states, atol=1e-6)


def test_wheel_speed_ramp_scheduled_holds_fixed_fails(sched):
    def ramp(t: float) -> float:
        return 2.0 + 18.0 * min(t / 40.0, 1.0)

    def command(t: float) -> float:
        return 0.5 if (t // 10) % 2 == 0 else -0.5

    runs = {}
    for name, gains in (
        ("scheduled", sched),
        ("fixed", ScheduledController.fixed(S.design_point(P, 2.0))),
    ):
        runs[name] = simulate_heading(
            P,
            ScheduledController(gains, K_PSI),
            wheel_speed=ramp,
            heading_command=command,
            duration=50.0,
            T=0.01,
        )
    assert not runs["scheduled"].diverged
    assert runs["fixed"].diverged


def test_simulation_bad_input(sched):
    c = ScheduledController(sched, K_PSI)
    with pytest.raises(SimulationError, match="duration"):
        simulate_heading(P, c, wheel_speed=2.0, heading_command=0.0, duration=-1, T=0.01)
    with pytest.raises(SimulationError, match="initial_state"):
        simulate_heading(
            P, c, wheel_speed=2.0, heading_command=0.0, duration=1, T=0.01, initial_state=[0.0, 0.0]
        )
    with pytest.raises(ScheduleError, match="outside"):
        simulate_heading(P, c, wheel_speed=40.0, heading_command=0.0, duration=1, T=0.01)


@settings(max_examples=5, deadline=None)
@given(scale=st.lists(st.floats(0.7, 1.4), min_size=4, max_size=4))
def test_random_robots_schedule_through_designs_and_stable(scale):
    """For other robots the schedule passes through its designs and the frozen loops
    are stable at the knots."""
    t, w = scale[2], scale[3]  # scale each body's inertias together: still a rigid body
    p = P.replace(
        m_t=P.m_t * scale[0],
        l_t=P.l_t * scale[1],
        I1_T=P.I1_T * t,
        I2_T=P.I2_T * t,
        I3_T=P.I3_T * t,
        I1_W=P.I1_W * w,
        I2_W=P.I2_W * w,
        I3_W=P.I3_W * w,
    )
    sc = S.build_schedule(p, lo=1.0, hi=10.0, points=6, check=False)
    w = float(sc.knots[2])
    np.testing.assert_allclose(sc.vector(w), S.design_point(p, w).vector(), rtol=1e-10, atol=1e-14)
    for w in sc.knots:
        pl = S.lateral_discrete_model(p, float(w), sc.T)
        assert np.max(np.abs(S.frozen_eigenvalues(pl, sc(float(w)), K_PSI))) < 1


# ----------------------------------------------------------------- command line


def test_cli_eval_json(capsys):
    assert main(["schedule", "--range", "1", "10", "--points", "12", "--eval", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["wheel_speed", "lqr_gain", "kalman_gain", "kalman_form", "Phi", "Gamma"]
    assert out["wheel_speed"] == 3.0
    assert len(out["lqr_gain"]) == 3
    assert np.shape(out["kalman_gain"]) == (3, 3)
    assert np.shape(out["Phi"]) == (5, 5)
    assert np.shape(out["Gamma"]) == (5, 1)
    assert out["kalman_form"] == "filter"
    d = S.design_point(P, 3.0)
    np.testing.assert_allclose(out["lqr_gain"], d.lqr.gain[0], rtol=1e-4)


def test_cli_eval_predictor(capsys):
    assert (
        main(
            [
                "schedule",
                "--range",
                "1",
                "10",
                "--points",
                "8",
                "--form",
                "predictor",
                "--eval",
                "2",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["kalman_form"] == "predictor"


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--range", "1", "10", "--eval", "12"], "outside the schedule's domain"),
        (["--range", "0", "10", "--eval", "2"], "must be > 0"),
        (["--range", "5", "1", "--eval", "2"], "lo < hi"),
        (["--points", "2", "--eval", "2"], "integer >= 4"),
        (["--out", "table.csv"], "must end in .toml or .json"),
    ],
)
def test_cli_bad_input_one_line_exit_2(capsys, argv, match):
    assert main(["schedule", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err and "Traceback" not in err


def test_cli_bad_params_file(capsys, tmp_path):
    assert main(["schedule", "--params", str(tmp_path / "missing.toml"), "--eval", "2"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def _firmware_eval(table: dict, name: str, w: float) -> float:
    """What firmware would compute from the written tables."""
    knots = table["knots"]
    i = max(0, min(np.searchsorted(knots, w, side="right") - 1, len(knots) - 2))
    d = math.log(w) - math.log(knots[i])
    e = table["elements"][name]
    return ((e["c3"][i] * d + e["c2"][i]) * d + e["c1"][i]) * d + e["c0"][i]


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_cli_out_tables_reproduce_eval(tmp_path, capsys, suffix):
    path = tmp_path / f"schedule{suffix}"
    assert main(["schedule", "--range", "1", "10", "--points", "10", "--out", str(path)]) == 0
    capsys.readouterr()
    data = (tomllib.loads if suffix == ".toml" else json.loads)(path.read_text())
    table = data["schedule"]
    assert table["domain"] == [1.0, 10.0] and table["kalman_form"] == "filter"
    assert table["accuracy"]["max_rel_error_gains"] < 1e-2
    assert main(["schedule", "--range", "1", "10", "--points", "10", "--eval", "2.7"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert _firmware_eval(table, "g1", 2.7) == pytest.approx(ev["lqr_gain"][0], rel=1e-12)
    assert _firmware_eval(table, "h9", 2.7) == pytest.approx(ev["kalman_gain"][2][2], rel=1e-12)
    assert _firmware_eval(table, "Phi_3_1", 2.7) == pytest.approx(ev["Phi"][2][0], rel=1e-12)


def test_cli_summary(capsys):
    assert main(["schedule", "--range", "1", "5", "--points", "6"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["domain"] == [1.0, 5.0] and out["knots"] == 6


# ----------------------------------------------------------------- report section


def test_report_section_covers_the_schedule_table(tmp_path):
    from unicyclist.report.build import build_report

    rep = build_report(tmp_path, P, thesis_spec(), sections=["chapter5"], quick=True)
    ids = {c.id for c in rep.comparisons}
    # (notes and the misprint readings are not numbers of the print)
    numbers = [k for k, v in lookup("schedule").items() if not isinstance(v, (str, dict))]
    assert all(f"schedule.{k}" in ids for k in numbers)
    assert all(f"schedule.{k}.values" in ids for k in numbers if k[0] in "gh")
    verdicts = {c.id: c.verdict for c in rep.comparisons}
    for k in ("g1", "g2", "g3", "Phi_3_1", "Gamma_2_1", "sample_period"):
        assert verdicts[f"schedule.{k}"] == "match", k
    assert verdicts["schedule.Phi_4_3"] == "misprint"
    values = json.loads((tmp_path / "values.json").read_text())
    assert len(values) == len(rep.comparisons)
    for f in rep.sections[0].figures:
        assert (tmp_path / f.path).stat().st_size > 10_000
