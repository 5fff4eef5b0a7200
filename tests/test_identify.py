"""Identification from sensor logs (unicyclist.studies.identify): the sensor columns of
the simulator, the excite scenario, the friction modes, the derived quantities, the
[friction] table, the command line, and the whole fit on synthetic logs of robots whose
parameters are known."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import settings as hsettings

from unicyclist import analysis, linear, states
from unicyclist.errors import ParameterError, SimulationError
from unicyclist.params import FIELD_NAMES, Parameters, load, load_friction, loads, preset
from unicyclist.studies.identify import fit as idf
from unicyclist.studies.identify import predictor as pr
from unicyclist.studies.identify.synthetic import friction_for, perturbed

from .strategies import robots

# ------------------------------------------------------------------ simulator sensor columns


def test_simulate_records_what_the_sensors_read(thesis, spec):
    from unicyclist.sim import scenarios
    from unicyclist.sim.sensors import SensorConfig

    noise = {"theta": 1e-3, "theta_dot": 2e-3, "Omega": 5e-3}
    sens = SensorConfig(noise_std=noise, resolution={"Omega": 1e-3})
    run = lambda seed: scenarios.run(  # noqa: E731
        "fig-3.9.2", thesis, spec, duration=2.0, seed=seed, sensors=sens
    ).to_dataframe()
    a, b, c = run(4), run(4), run(5)
    for s in ("Omega", "theta_dot", "theta"):
        assert f"{s}_meas" in a.columns
        err = a[f"{s}_meas"] - a[s]
        assert err.std() == pytest.approx(noise[s], rel=0.15)  # 201 samples
    assert np.array_equal(a["theta_meas"], b["theta_meas"])  # same seed, same readings
    assert not np.array_equal(a["theta_meas"], c["theta_meas"])
    q = a["Omega_meas"].to_numpy() / 1e-3
    assert np.allclose(q, np.round(q), atol=1e-6)  # on the resolution's grid
    assert {"Gamma_w", "Gamma_t"} <= set(a.columns) or "Gamma_w" in a.columns


def test_ideal_sensors_read_the_true_states(thesis, spec, tmp_path):
    from unicyclist.sim import results, scenarios

    r = scenarios.run("ride-turn", thesis, spec, plant="thesis", duration=0.5)
    df = r.to_dataframe()
    for s in states.MEASURED_STATES:
        assert np.array_equal(df[f"{s}_meas"], df[s])
    r.to_netcdf(tmp_path / "r.nc")
    back = results.load_netcdf(tmp_path / "r.nc")
    assert back.measurement_names == states.MEASURED_STATES
    assert np.array_equal(
        back.measurements, r.to_dataframe()[[f"{s}_meas" for s in states.MEASURED_STATES]]
    )


# ------------------------------------------------------------------ excite scenario


def test_multisine_peak_and_interleaved_lines():
    from unicyclist.sim.scenarios.excite import multisine

    t = np.arange(0, 10.0, 0.01)
    h = np.arange(1, 41)
    w = multisine(t, 10.0, h[h % 2 == 1], 0.7)
    g = multisine(t, 10.0, h[h % 2 == 0], 0.3)
    assert np.max(np.abs(w)) == pytest.approx(0.7, rel=1e-3)
    assert np.max(np.abs(g)) == pytest.approx(0.3, rel=1e-3)
    W, G = np.abs(np.fft.rfft(w)), np.abs(np.fft.rfft(g))
    assert np.all(W[2:41:2] < 1e-9 * W.max()) and np.all(G[1:41:2] < 1e-9 * G.max())
    assert np.all(W[1:40:2] > 0.1 * W.max()) and np.all(G[2:41:2] > 0.1 * G.max())


@given(robots())
@hsettings(max_examples=10)
def test_excitation_amplitudes_scale_with_the_robot(robot):
    from unicyclist.sim.scenarios.excite import excitation_amplitudes

    a = excitation_amplitudes(robot, {}, fraction=0.3, lean_deg=0.5)
    mfl = robot.m_f * robot.r_f + robot.m_t * robot.l_t
    assert a["Gamma_w"] * robot.n_w == pytest.approx(mfl * robot.g * math.sin(math.radians(0.5)))
    assert excitation_amplitudes(robot, {"Gamma_t": 2.0}, fraction=0.3, lean_deg=0.5)[
        "Gamma_t"
    ] == pytest.approx(0.6)


def test_excite_rides_and_shows_stick_and_slip(thesis, spec):
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction

    r = scenarios.run(
        "excite", thesis, spec, plant="thesis", duration=20.0, friction=YawFriction(0.5, 0.75)
    )
    assert r.completed
    kinds = {e.kind for e in r.events}
    assert {"stick", "breakaway"} <= kinds
    modes = set(r.to_dataframe()["friction_mode"])
    assert {"stuck", "slipping+", "slipping-"} <= modes
    assert np.max(np.abs(r.state("theta"))) < math.radians(10)
    # heading turns of 1 rad by default, a new heading every 4 s (the gyroscopic yaw-roll
    # terms that show the wheel's spin inertia grow with the yaw rates they drive); the
    # stick-slip friction leaves each hold off its command by some tenths of a radian
    assert next(o for o in scenarios.get("excite").options if o.name == "turn").default == 1.0
    psi, t = r.state("psi"), r.time
    holds = [np.mean(psi[(t > a - 1.0) & (t < a)]) for a in (4.0, 8.0, 12.0, 16.0)]
    assert np.mean(np.abs(np.diff(holds))) == pytest.approx(1.0, abs=0.35)


# ------------------------------------------------------------------ pieces of the method


def test_friction_modes_from_a_yaw_rate_log():
    T = 0.01
    rng = np.random.default_rng(0)
    w = np.concatenate(
        [np.zeros(50), 0.01 * np.arange(1, 101), 1.0 - 0.01 * np.arange(100), np.zeros(60)]
    ) + rng.normal(0, 1e-4, 310)
    mode, sgn, brk = idf.friction_modes(w, 1e-4, T)
    assert np.all(mode[:48] == pr.STUCK) and np.all(mode[60:140] == pr.SLIP)
    assert np.all(sgn[60:140] == 1.0) and np.all(mode[-50:] == pr.STUCK)
    assert len(brk) == 1 and 45 <= brk[0][1] <= 50
    # a reversal passing through zero is not a stick
    t = np.arange(300) * T
    mode, _, brk = idf.friction_modes(
        np.sin(2 * np.pi * 0.5 * t) + rng.normal(0, 1e-4, 300), 1e-4, T
    )
    assert np.all(mode == pr.SLIP) and not brk


@given(robots())
@hsettings(max_examples=10)
def test_derived_quantities_agree_with_linear_and_analysis(robot):
    q = idf.derived_quantities(robot.to_dict(), 2.0)
    A = np.asarray(linear.full(robot, 2.0).A)
    i = states.FULL_STATES.index
    assert q["A[phi_dot,phi]"] == pytest.approx(A[i("phi_dot"), i("phi")], rel=1e-12)
    assert q["A[psi_dot,phi_dot]"] == pytest.approx(A[i("psi_dot"), i("phi_dot")], rel=1e-12)
    lon = np.linalg.eigvals(np.asarray(linear.longitudinal(robot).A))
    assert q["pitch_eigenvalue"] == pytest.approx(max(lon.real), rel=1e-9)
    assert q["roll_critical_speed"] == pytest.approx(analysis.roll_critical_speed(robot), rel=1e-9)


@given(robots())
@hsettings(max_examples=20)
def test_perturbed_start_is_a_physical_robot(robot):
    p = perturbed(robot, np.random.default_rng(1), 0.3)
    assert isinstance(p, Parameters) and p.n_w == robot.n_w and p.r_w == robot.r_w
    k, s = friction_for(robot)
    assert 0 < k < s


@pytest.mark.parametrize(
    ("model", "duration", "options"),
    [("thesis", 5.0, {"turn": 0.6}), ("full", 6.0, {"speed_period": 2.5})],
)
def test_predictor_is_exact_for_the_true_model_without_noise(
    thesis, spec, tmp_path, model, duration, options
):
    """With ideal sensors and no Coulomb friction the filter's one-step predictions at the
    true parameters match the readings to the integration error (the predictor
    integrates the same model the simulator does); on the full model through a change
    of wheel speed too (the thesis's A.12 is expanded about a reference wheel speed, the
    median of the log here, and drifts from a ride at two speeds; its ride turns by
    0.6 rad, which keeps that median at the plant's reference speed within 1e-4)."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.studies.identify.logs import read_log

    r = scenarios.run(
        "excite",
        thesis,
        spec,
        plant=model,
        duration=duration,
        friction=YawFriction(),
        options=options,
    )
    r.to_csv(tmp_path / "l.csv")
    log = read_log(tmp_path / "l.csv")
    if "speed_period" in options:
        om = log.column("Omega")
        assert np.median(om[-50:]) > 1.5 * np.median(om[100:250])  # two speeds ridden
    mdl, rhs = idf._model(model)
    d = idf.prepare(log, mdl)
    E, _ = idf.run_filter(rhs, mdl.param_vector(thesis), 0.0, d, mdl)
    raw = E[d.skip :] * np.sqrt(d.R)  # back to sensor units
    assert np.max(np.abs(raw)) < 1e-5


def test_excite_alternates_two_wheel_speeds(thesis, spec):
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction

    r = scenarios.run(
        "excite",
        thesis,
        spec,
        plant="thesis",
        duration=12.0,
        seed=3,
        friction=YawFriction(0.5, 0.75),
        options={"speed_ratio": 1.5, "speed_period": 4.0},
    )
    assert r.completed
    om, t = r.state("Omega"), r.time
    W = spec.lateral.wheel_speed
    for lo, hi, level in ((1.0, 4.0, W), (5.0, 8.0, 1.5 * W), (9.0, 12.0, W)):
        seg = om[(t >= lo) & (t < hi)]
        assert np.mean(seg) == pytest.approx(level, rel=0.1)
    with pytest.raises(SimulationError, match="speed ratio"):
        scenarios.run(
            "excite", thesis, spec, plant="thesis", duration=1.0, options={"speed_ratio": -1.0}
        )


def test_predictor_shifts_are_the_alternative_predictors_estimates():
    """The systematic part of the uncertainty: for each alternative process noise the
    estimate moves by one Gauss-Newton step, which for residuals linear in ``z`` is the
    exact change of the (prior-regularised) least-squares minimiser; residuals that do
    not depend on the predictor give no shift, and the filters are left at the fit's
    last stage."""
    from types import SimpleNamespace

    rng = np.random.default_rng(7)
    A = rng.standard_normal((40, 3))
    b0, db = rng.standard_normal(40), rng.standard_normal(40)
    d = SimpleNamespace(qscale=np.ones(2), Qd=np.zeros(2))

    def share() -> float:
        return float(math.sqrt(d.Qd[0]))

    def dfun(z):  # a "model error": the data move with the predictor's process noise
        return A @ z - b0 - db * share()

    w = np.array([0.5, 0.0, 2.0])
    z0 = np.zeros(3)

    def minimiser(s: float) -> np.ndarray:
        H = A.T @ A + np.diag(w**2)
        return np.linalg.solve(H, A.T @ (b0 + db * s) + w**2 * z0)

    d.Qd = np.full(2, idf._Q_STAGES[-1] ** 2)
    z = minimiser(idf._Q_STAGES[-1])
    shifts = idf._predictor_shifts(dfun, z, z0, w, [d], workers=1)
    assert shifts.shape == (len(idf._Q_ALTERNATIVES), 3)
    for sh, q in zip(shifts, idf._Q_ALTERNATIVES, strict=True):
        assert np.allclose(z + sh, minimiser(q), atol=1e-6)
    assert share() == pytest.approx(idf._Q_STAGES[-1])
    still = idf._predictor_shifts(lambda z: A @ z - b0, minimiser(0.0), z0, w, [d], workers=1)
    assert np.allclose(still, 0.0, atol=1e-6)


def test_rigid_projection_keeps_what_the_logs_determine():
    """A fit that breaks a body's triangle inequality moves to the nearest rigid body in
    the information metric: the well-determined combination (here the sum of the ln of
    two moments) keeps its value, the loosely determined ones take the change."""
    values = {**preset("thesis").to_dict()}
    values["I1_T"], values["I2_T"], values["I3_T"] = 0.2, 0.25, 0.6  # 0.45 < 0.6
    names = ["I1_T", "I2_T", "I3_T"]
    v = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)  # ln I1_T + ln I2_T: pinned down
    H = 1e6 * np.outer(v, v) + np.eye(3)
    before = math.log(values["I1_T"]) + math.log(values["I2_T"])
    notes: list[str] = []
    assert idf._make_rigid(values, names, H, notes)
    assert values["I1_T"] + values["I2_T"] >= values["I3_T"] * (1 - 1e-9)
    after = math.log(values["I1_T"]) + math.log(values["I2_T"])
    assert after == pytest.approx(before, abs=1e-3)
    assert values["I3_T"] < 0.6 and notes and "nearest rigid body" in notes[0]
    assert not idf._make_rigid(values, names, H, [])  # already rigid: nothing to do


# ------------------------------------------------------------------ parameter files


def test_friction_table_is_read_and_checked(tmp_path):
    base = preset("thesis")
    text = "[parameters]\n" + "\n".join(f"{k} = {getattr(base, k)!r}" for k in FIELD_NAMES)
    good = text + "\n[friction]\nkinematic = 0.4\nstiction = 0.6\n"
    assert loads(good) == base
    f = tmp_path / "r.toml"
    f.write_text(good)
    assert load(f) == base and load_friction(f) == {"kinematic": 0.4, "stiction": 0.6}
    f.write_text(text)
    assert load_friction(f) is None
    for bad, msg in (
        ("kinematic = 0.4\nstiction = 0.2", "below kinematic"),
        ("kinematic = -1\nstiction = 0.2", "must be a number >= 0"),
        ("kinematic = 0.4", "lacks 'stiction'"),
        ("kinematic = 0.4\nstiction = 0.6\nviscous = 1", "unknown \\[friction\\] key"),
    ):
        with pytest.raises(ParameterError, match=msg):
            loads(text + "\n[friction]\n" + bad + "\n")
    with pytest.raises(ParameterError, match="unexpected top-level key 'other'"):
        loads(text + "\n[other]\nx = 1\n")


# ------------------------------------------------------------------ command line


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def _log(tmp_path, **changes) -> str:
    t = np.arange(200) * 0.01
    df = pd.DataFrame(
        {
            "time": t,
            "Gamma_w": 0.1 * np.sin(t),
            "Gamma_t": 0.0 * t,
            "theta_meas": 0.01 * np.sin(t),
            "theta_dot_meas": 0.01 * np.cos(t),
        }
    )
    for k, v in changes.items():
        df[k] = v
    path = tmp_path / "log.csv"
    df.to_csv(path, index=False)
    return str(path)


def test_cli_bad_logs_exit_2_in_one_line(tmp_path):
    out = str(tmp_path / "f.toml")
    theta = 0.01 * np.sin(np.arange(200) * 0.01)
    theta[7] = np.nan
    cases = [
        (_log(tmp_path).replace("log.csv", "none.csv"), "does not exist"),
    ]
    for path, msg in cases:
        r = _cli("identify", path, "--out", out)
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = _cli("identify", _log(tmp_path, theta_meas=theta), "--out", out)
    assert r.returncode == 2 and "1 row(s) with a missing" in r.stderr
    r = _cli(
        "identify",
        _log(tmp_path, Gamma_w=np.full(200, 9.0)),
        "--out",
        out,
        "--torque-limit",
        "Gamma_w=5",
    )
    assert r.returncode == 2 and "exceeds the motor limit 5" in r.stderr
    r = _cli("identify", _log(tmp_path), "--out", out, "--fit", "I2_FF")
    assert r.returncode == 2 and "did you mean 'I2_F'" in r.stderr
    r = _cli("identify", _log(tmp_path), "--out", out, "--torque-limit", "Gamma_q=5")
    assert r.returncode == 2 and "Gamma_w=NM" in r.stderr
    for bad, msg in (
        ("I2_W=0.01", "NAME=VALUE:REL"),
        ("I2_W=-1:0.03", "must be positive"),
        ("I2_W=0.01:2", "within (0, 1)"),
        ("I2_WW=0.01:0.03", "not a parameter"),
    ):
        r = _cli("identify", _log(tmp_path), "--out", out, "--measured", bad)
        assert r.returncode == 2 and msg in r.stderr, (bad, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "f.toml").exists()


# ------------------------------------------------------------------ the whole method


def _robot(seed: int) -> Parameters:
    """A random physically valid robot of the thesis robot's size (each mass, length,
    body and gear ratio within +-35 %), which the thesis's design weights ride; seeded
    numpy draw: each ride takes a minute, so no shrinking."""
    rng = np.random.default_rng(seed)
    p = perturbed(preset("thesis"), rng, 0.35)
    return p.replace(
        n_w=p.n_w * float(rng.uniform(0.7, 1.3)), n_t=p.n_t * float(rng.uniform(0.7, 1.3))
    )


def test_a_measured_parameter_enters_as_a_measurement(tmp_path):
    """A parameter measured apart from the logs (the wheel's spin inertia, on which the
    roll critical speed rests: 4.5) replaces the start and weighs in with its stated
    deviation: fitted, its standard error is at most the measurement's (the log only
    adds information) and it lands near the truth; not fitted, it keeps the measured
    value; the parameter file says which."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.sensors import sensor_preset
    from unicyclist.studies.identify.logs import read_log

    robot = _robot(3)
    k, s = friction_for(robot)
    r = scenarios.run(
        "excite",
        robot,
        thesis_spec(),
        plant="full",
        duration=8.0,
        seed=3,
        friction=YawFriction(k, s),
        sensors=sensor_preset("thesis", robot),
    )
    assert r.completed
    r.to_csv(tmp_path / "a.csv")
    log = read_log(tmp_path / "a.csv")
    start = perturbed(robot, np.random.default_rng(4))
    i2w = 1.01 * robot.I2_W
    # the rest at the truth: the log and the measurement alone set I2_W
    res = idf.identify(
        [log],
        robot,
        fit=["I2_W", "kinematic"],
        friction={"kinematic": k},
        measured={"I2_W": (i2w, 0.02)},
        max_evaluations=6,
    )
    e = res.estimates["I2_W"]
    assert e.measured and e.fitted and e.determined and e.start == i2w
    assert e.value == pytest.approx(robot.I2_W, rel=0.04)
    assert e.stderr < 0.04 * e.value
    assert "measured" in res.toml().split("I2_W = ")[1].splitlines()[0]
    kept = idf.identify(
        [log], start, fit=["I3_F"], measured={"I2_W": (i2w, 0.02)}, max_evaluations=2
    )
    assert kept.values["I2_W"] == i2w and kept.estimates["I2_W"].measured
    with pytest.raises(idf.IdentificationError, match="relative standard deviation"):
        idf.identify([log], start, fit=["I3_F"], measured={"I2_W": (i2w, 0.0)})


def test_a_fit_that_does_not_follow_the_logs_is_reported_failed(
    thesis, spec, tmp_path, monkeypatch, capsys
):
    """A fit left far from the robot (a turntable mass 80 % off, one evaluation per stage)
    predicts the log far worse than its sensors' noise: it is marked failed, with a note
    saying so, while a fit from the truth follows the log to about the noise level; the
    command line exits 1 in one line and writes nothing for a failed fit."""
    from unicyclist.cli import main
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.sensors import sensor_preset
    from unicyclist.studies.identify.logs import read_log

    k, s = friction_for(thesis)
    r = scenarios.run(
        "excite",
        thesis,
        spec,
        plant="full",
        duration=6.0,
        seed=2,
        friction=YawFriction(k, s),
        sensors=sensor_preset("thesis", thesis),
    )
    assert r.completed
    r.to_csv(tmp_path / "a.csv")
    log = read_log(tmp_path / "a.csv")
    far = thesis.replace(m_t=1.8 * thesis.m_t)
    bad = idf.identify(
        [log], far, fit=["m_t", "kinematic"], friction={"kinematic": k}, max_evaluations=1
    )
    assert bad.failed and bad.innovation_rms > idf._FIT_RMS_LIMIT, bad.innovation_rms
    assert any(n.startswith("FIT FAILED") for n in bad.notes)
    assert bad.summary()["failed"] is True
    good = idf.identify(
        [log], thesis, fit=["m_t", "kinematic"], friction={"kinematic": k}, max_evaluations=1
    )
    assert not good.failed and 0.7 < good.innovation_rms < 1.3, good.innovation_rms
    for q in good.quantities.values():  # the systematic part is within the standard error
        assert len(q.shifts) == len(idf._Q_ALTERNATIVES)
        assert 0.0 <= q.systematic <= q.stderr * (1 + 1e-9)
        assert q.systematic == pytest.approx(
            math.sqrt(sum(x * x for x in q.shifts)), rel=1e-6, abs=1e-15
        )
    # the command line: a fit counted failed (limit lowered below any fit) writes nothing
    monkeypatch.setattr(idf, "_FIT_RMS_LIMIT", 0.0)
    from unicyclist.params import save

    save(thesis, tmp_path / "start.toml")
    out = tmp_path / "fitted.toml"
    code = main(
        [
            "identify",
            str(tmp_path / "a.csv"),
            "--params",
            str(tmp_path / "start.toml"),
            "--fit",
            "m_t",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and not out.exists()
    assert "did not follow the logs" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_identifies_a_random_robot_through_the_command_line(tmp_path):
    """A random robot's 40 s excite log, identified from starting values 20 % off:
    determined quantities within their intervals (most of them: coverage over seeds is
    the benchmark's), kinematic friction within 10 %, pitch eigenvalue and validation
    prediction as the issue asks, and a fitted file every command reads."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.params import save
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.sensors import sensor_preset

    robot = _robot(11)
    k, s = friction_for(robot)
    sens = sensor_preset("thesis", robot)
    for name, dur, seed in (("fit", 40.0, 1), ("val", 15.0, 2)):
        r = scenarios.run(
            "excite",
            robot,
            thesis_spec(),
            plant="full",
            duration=dur,
            seed=seed,
            friction=YawFriction(k, s),
            sensors=sens,
        )
        assert r.completed
        r.to_csv(tmp_path / f"{name}.csv")
    save(perturbed(robot, np.random.default_rng(5)), tmp_path / "start.toml")
    res = _cli(
        "identify",
        "fit.csv",
        "--params",
        "start.toml",
        "--validate",
        "val.csv",
        "--out",
        "fitted.toml",
        "--report",
        "rep",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    fitted = load(tmp_path / "fitted.toml")
    fr = load_friction(tmp_path / "fitted.toml")
    assert fr is not None and fr["kinematic"] == pytest.approx(k, rel=0.10)
    truth = idf.derived_quantities(robot.to_dict(), out["wheel_speed"])
    q = out["quantities"]
    det = [n for n, v in q.items() if v["determined"]]
    assert "pitch_eigenvalue" in det and len(det) >= 8
    inside = [q[n]["interval"][0] <= truth[n] <= q[n]["interval"][1] for n in det]
    assert sum(inside) >= 0.7 * len(inside)
    pitch = idf.derived_quantities(fitted.to_dict(), 0.0)["pitch_eigenvalue"]
    assert pitch == pytest.approx(truth["pitch_eigenvalue"], rel=0.05)
    # prediction on the validation log: as good as the true parameters' (1.2x at most)
    from unicyclist.studies.identify.logs import read_log

    val = read_log(tmp_path / "val.csv")
    p_true = idf.predict(robot.to_dict(), k, val)
    p_fit = idf.predict(fitted.to_dict(), fr["kinematic"], val)
    assert p_fit.ahead_rms <= 1.2 * p_true.ahead_rms
    assert (tmp_path / "rep" / "index.html").exists()
    # the fitted file drives the simulator, friction included
    sim = _cli("simulate", "friction-stop", "--params", "fitted.toml", "--out", "s", cwd=tmp_path)
    assert sim.returncode == 0, sim.stderr


@pytest.mark.slow
def test_intervals_cover_the_truth_over_seeds():
    """Random robots drawn here, each ridden through ``excite`` on the full plant (40 s:
    the design wheel speed, then twice it) with its own seeds and identified from its
    own wrong start: the 95 % intervals of the determined quantities, pooled, contain
    the truth in about 95 % of cases (at least 85 % of some 40 intervals here; the
    benchmark pools more), kinematic friction within 10 %, the pitch eigenvalue within
    5 % and the validation prediction within 1.2x the true parameters'."""
    from unicyclist.studies.identify.synthetic import run_experiment

    hits, n, done, seed = 0, 0, 0, 20
    while done < 3 and seed < 30:
        robot = _robot(seed)
        exp = run_experiment(robot, seed, duration=40.0, validation_duration=10.0)
        seed += 1
        if exp.fell:  # the thesis's designs do not ride every drawn robot
            continue
        start = perturbed(robot, np.random.default_rng(seed))
        res = idf.identify([exp.fit], start, friction={"kinematic": 1.3 * exp.kinematic})
        truth = idf.derived_quantities(robot.to_dict(), res.wheel_speed)
        for name, q in res.quantities.items():
            if q.determined:
                n += 1
                hits += q.interval[0] <= truth[name] <= q.interval[1]
        assert res.friction["kinematic"] == pytest.approx(exp.kinematic, rel=0.10)
        pitch = res.quantities["pitch_eigenvalue"].value
        assert pitch == pytest.approx(truth["pitch_eigenvalue"], rel=0.05)
        p_fit = idf.predict(res.values, res.friction["kinematic"], exp.validation)
        p_true = idf.predict(robot.to_dict(), exp.kinematic, exp.validation)
        assert p_fit.ahead_rms <= 1.2 * p_true.ahead_rms
        done += 1
    assert done == 3 and n >= 25
    assert hits >= 0.85 * n, f"{hits} of {n} intervals contain the truth"
