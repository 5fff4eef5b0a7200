"""Station keeping: the CasADi model against the generated one, the Python-level loop
against the compiled engine, the EKF's dead reckoning, the MPC recovering a roll error at
rest (which no linear controller can, thesis chapter 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.controllers.lti import zero_controller
from unicyclist.controllers.nmpc import MPCSettings
from unicyclist.controllers.station import StationKeeper, stop_and_hold_plan
from unicyclist.errors import DesignError, SimulationError
from unicyclist.linear import full
from unicyclist.mechanics.casadi_model import full_rhs_casadi
from unicyclist.mechanics.models import NONLINEAR_STATES, full_model, param_vector
from unicyclist.sim.actuators import actuator_preset
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import prepare, simulate
from unicyclist.sim.plants import nonlinear_plant
from unicyclist.sim.sensors import SensorConfig
from unicyclist.sim.station import run_python_loop

I = {n: i for i, n in enumerate(NONLINEAR_STATES)}


def test_casadi_model_equals_generated_numba_model(thesis):
    """Appendix 1: the optimiser's model is the simulator's, to rounding (random states,
    inputs and robots)."""
    f = full_rhs_casadi()
    m = full_model()
    p0 = param_vector(thesis)
    rng = np.random.default_rng(3)
    scale = np.array([3, 1, 0.5, 1, 0.5, 1, 3, 5, 3, 3, 1, 1])
    worst = 0.0
    for k in range(100):
        x = rng.normal(size=12) * scale
        u = rng.normal(size=3)
        p = p0 * (1 + 0.3 * rng.uniform(-1, 1, size=p0.size)) if k % 2 else p0
        a = np.asarray(f(x, u, p)).ravel()
        b = np.empty(12)
        m.jit_rhs(x, u, p, b)
        worst = max(worst, float(np.max(np.abs(a - b) / (1 + np.abs(b)))))
    assert worst < 1e-10


def test_roll_is_uncontrollable_at_rest_in_the_linear_model(thesis):
    """A.14 at zero wheel speed: the turntable torque reaches no roll state (chapter 7)."""
    sys = full(thesis, 0.0)
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, :2]
    n = A.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    names = list(sys.state_labels)
    roll = [names.index("phi_dot"), names.index("phi")]
    assert np.allclose(ctrb[roll], 0.0)
    assert np.linalg.matrix_rank(ctrb) < n


def _compiled_reference(thesis, x0, torque, friction, duration):
    plant = nonlinear_plant("full", thesis)
    acts = actuator_preset("thesis")
    sim = prepare(
        plant,
        zero_controller(("Gamma_w", "Gamma_t"), 0.01),
        duration,
        initial=x0,
        feedforward={"Gamma_w": torque[0], "Gamma_t": torque[1]},
        friction=friction,
        actuators=acts,
    )
    return simulate(sim)


class _Constant:
    def __init__(self, u):
        self.u = np.asarray(u, float)

    def reset(self, x0):
        pass

    def step(self, t, y):
        return self.u


@pytest.mark.parametrize("torque", [(0.0, 0.05), (0.3, 0.2)])
def test_python_loop_matches_the_compiled_engine(thesis, torque):
    """Stepping the engine sample by sample (lags as plant states, friction mode carried
    over) reproduces one compiled run: stuck (1.8 N m < 3 N m stiction) and slipping."""
    fr = YawFriction.from_ratio(2.0, 1.5)
    x0 = np.zeros(12)
    x0[I["phi"]] = math.radians(0.2)
    ref = _compiled_reference(thesis, x0, torque, fr, 0.5)
    run = run_python_loop(
        thesis, _Constant(torque), 0.5, x0, friction=fr, actuators=actuator_preset("thesis")
    )
    Xr = ref.states[: run.states.shape[0]]
    assert run.states.shape == Xr.shape
    assert np.max(np.abs(run.states - Xr)) < 1e-9
    if torque[1] > 0.1:
        assert any(e.startswith("breakaway") for e in run.events)
    else:
        assert np.all(run.states[:, I["psi_dot"]] == 0.0)


def test_python_loop_rejects_a_bad_state(thesis):
    with pytest.raises(SimulationError, match="12 finite"):
        run_python_loop(thesis, _Constant((0, 0)), 0.1, np.zeros(5))


def test_stop_and_hold_plan():
    plan = stop_and_hold_plan(1.0, ride=2, decelerate=2, hold=4, accelerate=2)
    assert plan.wheel_speed(1.0) == 1.0 and not plan.hold(1.0)
    assert plan.wheel_speed(3.0) == pytest.approx(0.5)
    assert plan.wheel_speed(5.0) == 0.0 and plan.hold(5.0)
    assert plan.wheel_speed(9.0) == pytest.approx(0.5) and not plan.hold(9.0)
    with pytest.raises(DesignError, match="hold"):
        stop_and_hold_plan(1.0, 1, 1, 0, 1)


def test_bad_mpc_settings():
    with pytest.raises(DesignError, match="intervals"):
        MPCSettings(intervals=0)
    with pytest.raises(DesignError, match="'zeta'"):
        MPCSettings(state_weights={"zeta": 1.0})


@pytest.mark.slow
def test_mpc_recovers_a_roll_error_at_rest(thesis):
    """Chapter 7's open problem, nominal case: from 1 degree of roll at rest (no linear
    controller holds it: every roll coupling of A.14 vanishes), the MPC on the exact
    model, through the EKF, rights the robot within 1.5 s and keeps the contact point
    within 0.2 m (ideal sensors, motor lags, limits of 4 and 1 N m, no Coulomb friction)."""
    lim = {"Gamma_w": 4.0, "Gamma_t": 1.0}
    ctrl = StationKeeper(thesis, lim, SensorConfig(), 0.01, mpc=MPCSettings(intervals=24))
    x0 = np.zeros(12)
    x0[I["phi"]] = math.radians(1.0)
    run = run_python_loop(
        thesis,
        ctrl,
        2.0,
        x0,
        actuators=actuator_preset("thesis", limits=lim),
        controller_initial=x0,
    )
    assert not run.fell
    assert abs(run.states[-1, I["phi"]]) < math.radians(0.2)
    assert run.drift().max() < 0.2
    # it moved: the recovery is a manoeuvre (wheel and yaw), not a linear correction
    assert np.max(np.abs(run.states[:, I["Omega"]])) > 0.2
    assert np.max(np.abs(run.states[:, I["psi_dot"]])) > 0.2


def test_station_setup_and_figure(thesis, tmp_path):
    """The preset's conditions, an unknown preset's error, and the run figure."""
    from unicyclist.sim.scenarios.station import StationOutcome, plot_station_run, station_setup

    s = station_setup(thesis)
    assert s.limits == {"Gamma_w": 4.0, "Gamma_t": 1.0}
    assert s.friction.stiction == pytest.approx(3.0)
    assert s.sensors.noise_std["phi"] > 0
    with pytest.raises(SimulationError, match="unknown station preset 'moon'"):
        station_setup(thesis, "moon")
    x0 = np.zeros(12)
    x0[I["phi"]] = math.radians(0.5)
    run = run_python_loop(thesis, _Constant((0.0, 0.0)), 0.3, x0)
    out = StationOutcome(
        success=True,
        fell=False,
        hold_time=0.3,
        max_drift=0.0,
        solve_ms_median=0.0,
        solve_ms_p95=0.0,
        cold_starts=0,
        run=run,
    )
    path = tmp_path / "run.png"
    plot_station_run(out, path, "test")
    assert path.stat().st_size > 10_000


def test_compiled_function_equals_the_interpreted_one_and_is_cached(tmp_path, monkeypatch):
    """The C-compiled CasADi function gives the interpreted values, its library is kept
    in the cache folder, and ``build=False`` uses it only once it is there."""
    import casadi as ca

    from unicyclist.mechanics import casadi_codegen as cg

    if cg.system_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("UNICYCLIST_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(ca.sin(x[0]) * x[1] ** 2, ca.tanh(x[2] / 0.05))
    fn = ca.Function("station_test_fn", [x], [y, ca.jacobian(y, x)])
    assert cg.compiled(fn, build=False) is fn  # nothing cached yet
    fc = cg.compiled(fn)
    assert fc is not fn
    assert len(list((tmp_path / "casadi").glob("station_test_fn-*.so"))) == 1
    v = np.array([0.3, -1.2, 0.01])
    for a, b in zip(fn(v), fc(v), strict=True):
        assert np.allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-14)
    assert cg.compiled(fn, build=False) is not fn  # now cached


def test_without_a_compiler_the_function_is_interpreted(monkeypatch):
    import casadi as ca

    from unicyclist.mechanics import casadi_codegen as cg

    monkeypatch.setattr(cg, "system_compiler", lambda: None)
    x = ca.SX.sym("x")
    fn = ca.Function("station_test_plain", [x], [x**2])
    assert cg.compiled(fn) is fn


def test_more_bad_mpc_settings():
    with pytest.raises(DesignError, match="compiled"):
        MPCSettings(compiled="maybe")
    with pytest.raises(DesignError, match="rti_damping"):
        MPCSettings(rti_damping=0.0)
    with pytest.raises(DesignError, match="rti_iterations"):
        MPCSettings(rti_iterations=0)


def test_damped_gauss_newton_reaches_an_optimum_of_the_nlp(thesis):
    """The real-time solver's first plan (damped Gauss-Newton from scratch, 0.5 deg of
    roll at rest, yaw friction) is a local optimum of the exact problem: IPOPT started
    there stays there. (The problem is symmetric: mirror manoeuvres are equally good, so
    two solvers started apart may find mirror optima.)"""
    from unicyclist.controllers.nmpc import RealTimeMPC, StationMPC

    lim = {"Gamma_w": 4.0, "Gamma_t": 1.0}
    s = MPCSettings(intervals=12)
    x = np.zeros(12)
    x[I["phi"]] = math.radians(0.5)
    x[I["theta"]] = math.radians(0.3)
    rt = RealTimeMPC(thesis, lim, 2.0, s)
    a = rt.solve(x, np.zeros(12))
    assert a.status == "Gauss-Newton converged" and rt.ipopt_solves == 0
    exact = StationMPC(thesis, lim, 2.0, s)
    # start IPOPT from the Gauss-Newton plan, shifted back by the interval it will shift
    X = np.concatenate([a.states[:1], a.states[:-1]]).T
    U = np.concatenate([a.inputs[:1], a.inputs[:-1]]).T
    exact._w = np.concatenate([X.ravel(order="F"), U.ravel(order="F")])
    b = exact.solve(x, np.zeros(12))
    assert b.success
    assert np.max(np.abs(a.inputs - b.inputs)) < 0.1  # N m, against limits of 4 and 1
    assert np.max(np.abs(a.command - b.command)) < 0.05


def test_a_run_converts_to_a_result_with_its_fall(thesis, tmp_path):
    """A run of the Python loop as a SimulationResult: true states, applied torques with
    the friction torque, sensor readings, the fall as the stopping event; the animation
    timeline reads it."""
    from unicyclist.animation.timeline import timeline
    from unicyclist.controllers.station import MEASURED_STATES
    from unicyclist.sim.sensors import sensor_preset

    x0 = np.zeros(12)
    x0[I["phi"]] = math.radians(3.0)
    fr = YawFriction.from_ratio(2.0, 1.5)
    run = run_python_loop(
        thesis,
        _Constant((0.0, 0.0)),
        4.0,
        x0,
        friction=fr,
        sensors=sensor_preset("thesis", thesis),
        actuators=actuator_preset("thesis"),
    )
    assert run.fell and run.t_end < 4.0
    res = run.to_result(
        {"parameters": thesis.to_dict(), "plant": {"kind": "full"}}, MEASURED_STATES
    )
    assert res.stop_event is not None and res.stop_event.kind == "fall_roll"
    assert res.time.size == res.states.shape[0] == res.applied.shape[0]
    df = res.to_dataframe()
    for col in ("phi", "Gamma_w", "Gamma_t_cmd", "F", "phi_meas", "friction_mode"):
        assert col in df.columns
    assert "x_meas" not in df.columns  # no sensor measures the contact point
    assert np.allclose(df["Gamma_w"], 0.0) and set(df["friction_mode"]) == {"stuck"}
    tl = timeline(res, fps=20.0, params=thesis)
    assert tl.frames >= 2 and "fall" in tl.status


def test_station_scenario_errors(thesis):
    from unicyclist.sim.scenarios.station import run_station_scenario

    with pytest.raises(SimulationError, match="unknown station scenario 'hover'"):
        run_station_scenario("hover", thesis, seed=0)
    with pytest.raises(SimulationError, match="duration = -1"):
        run_station_scenario("station-keeping", thesis, seed=0, duration=-1.0)
    with pytest.raises(SimulationError, match="must exceed the 12 s"):
        run_station_scenario("stop-and-hold", thesis, seed=0, duration=10.0)
    with pytest.raises(SimulationError, match="phase 'coast'"):
        run_station_scenario("stop-and-hold", thesis, seed=0, phases={"coast": 1.0})


def _cli(*args, cwd):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "unicyclist", "simulate", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


@pytest.mark.slow
def test_simulate_station_keeping_command(tmp_path):
    """``unicyclist simulate station-keeping`` writes the usual result files and the
    outcome; ``--rerun`` repeats it; options that do not apply are one-line errors."""
    import json

    p = _cli("station-keeping", "--duration", "0.3", "--seed", "4", "--out", "run", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "run"
    for name in ("station-keeping.png", "data.csv", "data.nc", "events.json", "outcome.json"):
        assert (out / name).is_file()
    first = json.loads((out / "outcome.json").read_text())
    assert first["success"] and not first["fell"]
    p = _cli("--rerun", "run", "--out", "again", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    again = json.loads((tmp_path / "again" / "outcome.json").read_text())
    assert again["max_drift"] == first["max_drift"]
    p = _cli("station-keeping", "--plant", "linear", cwd=tmp_path)
    assert p.returncode == 2 and "plants full, not 'linear'" in p.stderr
    assert "Traceback" not in p.stderr
    p = _cli("stop-and-hold", "--design", "x.toml", cwd=tmp_path)
    assert p.returncode == 2 and "--design does not apply" in p.stderr


@pytest.mark.slow
def test_report_section_station(thesis, tmp_path):
    """The report's station section: both runs' figures, animations and the table, and the
    learned policy that ships for the thesis robot beside the MPC (for a robot without
    one, what makes one)."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.report.build import build_report

    rep = build_report(tmp_path, thesis, thesis_spec(), sections=["station"], quick=True)
    sec = rep.sections[0]
    assert [f.path for f in sec.figures] == [
        "figures/station-station-keeping.png",
        "figures/station-stop-and-hold.png",
        "figures/station-policy.png",
        "figures/station-mission.png",
    ]
    page_text = " ".join(sec.blocks)
    assert "mission, supervisor" in page_text and "The whole ride" in page_text
    assert "station-keeping, learned policy" in page_text
    assert "4800 multiply-adds, 128 tanh per call" in page_text
    assert "it knows nothing of the yaw friction" in page_text
    for f in sec.figures:
        assert (tmp_path / f.path).stat().st_size > 10_000
    for name in ("station-keeping", "stop-and-hold"):
        page = tmp_path / "animations" / f"station-{name}.html"
        assert page.stat().st_size > 10_000
    text = rep.index.read_text()
    assert "station-station-keeping.html" in text and "<td>held</td>" in text


def test_mpc_interval_follows_the_robot(thesis):
    """A fifth of the pendulum time, in whole samples: 0.05 s for the thesis robot, finer
    for the hobby robot, which falls about twice as fast."""
    from unicyclist.params import preset

    assert MPCSettings.for_robot(thesis, 0.01).interval == pytest.approx(0.05)
    assert MPCSettings.for_robot(preset("hobby"), 0.01).interval == pytest.approx(0.02)
    assert MPCSettings.for_robot(thesis, 0.01, intervals=10).intervals == 10
    with pytest.raises(DesignError, match="sample period"):
        MPCSettings.for_robot(thesis, 0.0)


@pytest.mark.slow
def test_another_robot_holds_at_rest():
    """The hobby robot (3 cm wheel, 2.5 kg; its default motor limits and friction scaled
    from the thesis robot's) held at rest for 3 s with noise, lags, limits and friction."""
    from unicyclist.params import preset
    from unicyclist.sim.scenarios.station import run_station_scenario

    out, res = run_station_scenario(
        "station-keeping", preset("hobby"), seed=1, duration=3.0, preset="robot"
    )
    assert out.success, out.to_dict()
    assert res.metadata["actuators"]["limits"]["Gamma_w"] < 0.1  # the small robot's motors
