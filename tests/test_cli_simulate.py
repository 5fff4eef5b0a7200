"""``unicyclist simulate`` under hostile input (issue 30) and on one track (issue 26.4).

Each class of the issue is a parameterised case: an option a scenario does not take, a
value of the wrong type or not finite, a size beyond memory, an output folder the command
did not write, an input inside the output folder, an option that lies (ideal sensors that
measure noise), a run that falls (its folder written, the fall reported) and a rerun that
records what the run recorded. Runs are short (a fraction of a second of simulated time).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from unicyclist.cli import main
from unicyclist.sim import scenarios


def _one_line(capsys, *argv: str) -> str:
    """Run ``unicyclist simulate ARGV`` in-process; expect exit 2 with one error line."""
    try:
        rc = main(["simulate", *argv])
    except SystemExit as exc:  # argparse's own errors exit from inside the parser
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if not ln.startswith("unicyclist: compiling")]
    assert len(lines) == 1, err
    assert "np.float64" not in lines[0] and "np.int" not in lines[0]
    return lines[0]


# ------------------------------------------------ an option the scenario does not take


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (("fig-4.8.2.5", "--turn", "2"), ("--turn", "ride-turn")),
        (("station-keeping", "--design", "x.toml"), ("--design does not apply",)),
        (("stop-and-hold", "--controller", "lqg"), ("--controller does not apply",)),
        (("station-keeping", "--hold-interval", "0.05"), ("--hold-interval", "fig-6.6.1")),
        (("fig-3.6.7", "--frobnicate", "1"), ("--frobnicate", "did you mean --friction")),
        (("fig-3.6.7", "--rerun", "x"), ("--rerun takes no scenario",)),
        (("fig-3.6.7", "stray"), ("'stray'",)),
        (("--rerun", "x", "--seed", "3"), ("--seed cannot be given",)),
        (("--seed", "3"), ("--seed", "name the scenario")),
        (("nope",), ("unknown scenario 'nope'",)),
        (("station-keeping", "--plant", "linear"), ("plants full, not 'linear'",)),
        (("ride-turn", "--plant", "linear"), ("plants full, thesis",)),
        (("fig-3.6.7", "--stiction-ratio", "1.5"), ("--stiction-ratio applies only",)),
        (("fig-3.6.7", "--out", ""), ("--out is empty",)),
        ((), ("name a scenario",)),
    ],
)
def test_an_option_the_scenario_does_not_take_is_refused_by_name(capsys, argv, words):
    line = _one_line(capsys, *argv)
    for w in words:
        assert w in line, line


# ------------------------------------------------ wrong type, not finite, out of range


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (("station-keeping", "--duration", value), "--duration")
        for value in ("nan", "inf", "-1", "0", "1e400", "abc")
    ]
    + [
        (("station-keeping", "--radius", "nan"), "--radius"),
        (("station-keeping", "--initial-deg", "x"), "--initial-deg"),
        (("station-keeping", "--preset", "moon"), "--preset"),
        (("station-keeping", "--sensors", "perfect"), "--sensors"),
        (("stop-and-hold", "--speed", "inf"), "--speed"),
        (("fig-6.6.1", "--mode", "sometimes"), "--mode"),
        (("fig-6.6.1", "--gains", "both"), "--gains"),
        (("ride", "--wheel-speed", "fast"), "--wheel-speed"),
        (("friction-stop", "--seed", "1.5"), "--seed"),
        (("friction-stop", "--friction", "-1"), "--friction"),
    ],
)
def test_a_value_of_the_wrong_type_or_not_finite_is_one_line(capsys, argv, flag):
    assert flag in _one_line(capsys, *argv)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (("stop-and-hold", "--duration", "5"), ("must exceed the 12 s",)),
        (("stop-and-hold", "--radius", "0"), ("radius = 0 m must be positive",)),
        (("stop-and-hold", "--ride", "-2"), ("ride = -2 s",)),
        (("station-keeping", "--initial-deg", "-1"), ("initial_deg = -1 deg",)),
        (("stop-and-hold", "--speed", "0"), ("speed = 0 rad/s must be finite, nonzero",)),
    ],
)
def test_a_station_option_out_of_range_is_refused_before_the_run(capsys, tmp_path, argv, words):
    line = _one_line(capsys, *argv, "--out", str(tmp_path / "o"))
    for w in words:
        assert w in line, line
    assert not (tmp_path / "o").exists()


# ------------------------------------------------ sizes checked before memory


@pytest.mark.parametrize("scenario", ["station-keeping", "stop-and-hold", "fig-3.6.7", "ride"])
def test_a_duration_beyond_memory_is_refused_with_its_size(capsys, scenario):
    line = _one_line(capsys, scenario, "--duration", "1e9")
    assert "TiB" in line and "--duration 1e+09 s" in line


def test_the_station_memory_rule_is_the_loop_s():
    """The registry's declaration and the loop's own check count the same columns."""
    from unicyclist.sim.station import HISTORY_COLUMNS

    assert scenarios.get("station-keeping").history_columns == HISTORY_COLUMNS
    assert scenarios.get("stop-and-hold").history_columns == HISTORY_COLUMNS


def test_the_python_loop_checks_its_size_itself(monkeypatch):
    from unicyclist.errors import SimulationError
    from unicyclist.params import preset
    from unicyclist.sim.station import run_python_loop

    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1000000")
    with pytest.raises(SimulationError, match="needs .* of memory"):
        run_python_loop(preset("thesis"), None, 1e4, np.zeros(12))  # type: ignore[arg-type]
    with pytest.raises(SimulationError, match="duration = inf s"):
        run_python_loop(preset("thesis"), None, float("inf"), np.zeros(12))  # type: ignore[arg-type]


# ------------------------------------------------ output folders


@pytest.mark.parametrize("own", [["index.html"], ["notes.txt", "data.csv"], ["sub/"]])
def test_out_into_a_folder_the_command_did_not_write_is_refused(capsys, tmp_path, own):
    out = tmp_path / "mine"
    out.mkdir()
    for name in own:
        if name.endswith("/"):
            (out / name).mkdir()
        else:
            (out / name).write_text("the user's own")
    line = _one_line(capsys, "friction-stop", "--duration", "0.1", "--out", str(out))
    assert "did not write" in line and "--force" in line and own[0].rstrip("/") in line
    assert sorted(p.name for p in out.iterdir()) == sorted(n.rstrip("/") for n in own)


def test_force_replaces_a_foreign_folder_and_reruns_replace_their_own(capsys, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own")
    args = ["simulate", "friction-stop", "--duration", "0.1", "--out", str(out)]
    assert main([*args, "--force"]) == 0
    assert not (out / "notes.txt").exists() and (out / "data.nc").is_file()
    assert main(args) == 0  # its own earlier result: replaced without --force
    capsys.readouterr()


def test_out_holding_the_input_is_refused(capsys, tmp_path):
    from unicyclist.params import dumps, preset

    out = tmp_path / "run"
    assert main(["simulate", "friction-stop", "--duration", "0.1", "--out", str(out)]) == 0
    robot = out / "robot.toml"
    robot.write_text(dumps(preset("thesis")))
    line = _one_line(
        capsys,
        "friction-stop",
        "--duration",
        "0.1",
        "--params",
        str(robot),
        "--out",
        str(out),
        "--force",
    )
    assert "holds the input --params" in line
    assert robot.is_file()


def test_out_of_another_kind_is_refused(capsys, tmp_path):
    from unicyclist.atomic import staged_folder

    out = tmp_path / "other"
    with staged_folder(out, "campaign") as stage:
        (stage / "summary.json").write_text("{}")
    line = _one_line(capsys, "friction-stop", "--duration", "0.1", "--out", str(out))
    assert "campaign" in line


# ------------------------------------------------ help built from the declarations


def test_help_lists_the_scenarios_not_their_options(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    for name in scenarios.names():
        assert name in text
    assert "--hold-interval" not in text and "--turn" not in text


@pytest.mark.parametrize(
    ("scenario", "shown", "absent"),
    [
        (
            "fig-6.6.1",
            ("--hold-interval", "(default: 0.05)", "--friction", "--design"),
            ("--turn", "--radius"),
        ),
        (
            "station-keeping",
            (
                "--radius",
                "(default: 0.5)",
                "--sensors",
                "(default: thesis)",
                "(default: 60)",
                "--controller NAME",
                "policy:FILE",
                "(default: nmpc)",
            ),
            ("--design", "c:DIR", "--turn"),
        ),
        ("stop-and-hold", ("--speed", "--radius"), ("--controller", "--design")),
        ("ride", ("--controller", "(default: robust)", "--top-speed"), ("--radius",)),
    ],
)
def test_a_scenario_s_help_shows_the_common_options_it_takes_and_its_own(
    capsys, scenario, shown, absent
):
    with pytest.raises(SystemExit):
        main(["simulate", scenario, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for s in shown:
        assert s in text, s
    for s in absent:
        assert s not in text, s


def test_options_before_the_scenario_still_work(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["simulate", "--out", str(out), "friction-stop", "--duration", "0.1"]) == 0
    assert (out / "data.nc").is_file()
    capsys.readouterr()


# ------------------------------------------------ one track


def test_station_scenarios_are_registered_with_their_loop():
    from unicyclist.design.spec import thesis_spec
    from unicyclist.errors import SimulationError
    from unicyclist.params import preset

    for name in ("station-keeping", "stop-and-hold"):
        sc = scenarios.get(name)
        assert sc.loop == "python" and "design" not in sc.takes
    assert scenarios.get("fig-3.6.7").loop == "engine"
    with pytest.raises(SimulationError, match="sample by sample in Python"):
        scenarios.build("station-keeping", preset("thesis"), thesis_spec())
    with pytest.raises(SimulationError, match="loop"):
        scenarios.Scenario("x", "x", "x", 1.0, lambda ctx: None, (), loop="gpu")  # type: ignore[arg-type, return-value]


def _still_controller(monkeypatch):
    """Replace the MPC's step by full torque: the robot falls within a second."""
    from unicyclist.controllers.station import StationKeeper

    monkeypatch.setattr(StationKeeper, "step", lambda self, t, y: np.array([4.0, 0.0]))


def test_a_station_run_that_falls_writes_its_folder_and_reports_the_fall(
    tmp_path, capsys, monkeypatch
):
    _still_controller(monkeypatch)
    out = tmp_path / "fall"
    rc = main(["simulate", "station-keeping", "--duration", "2", "--seed", "1", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 1
    assert "FELL: pitch past" in cap.err and "Traceback" not in cap.err
    info = json.loads(cap.out)
    assert info["status"].startswith("stopped: fall_pitch") and info["success"] is False
    assert info["solve_ms_median"] is None  # no MPC solve was timed: null, not NaN
    outcome = json.loads((out / "outcome.json").read_text())
    assert outcome["fell"] is True and outcome["success"] is False
    assert outcome["hold_time"] < 2.0
    for name in ("station-keeping.png", "data.csv", "data.nc", "events.json"):
        assert (out / name).is_file()


@pytest.mark.parametrize(("sensors", "noisy"), [("ideal", False), ("thesis", True)])
def test_station_sensors_are_what_the_option_says(tmp_path, capsys, monkeypatch, sensors, noisy):
    _still_controller(monkeypatch)
    out = tmp_path / sensors
    main(
        [
            "simulate",
            "station-keeping",
            "--duration",
            "0.2",
            "--seed",
            "2",
            "--sensors",
            sensors,
            "--out",
            str(out),
        ]
    )
    capsys.readouterr()
    df = pd.read_csv(out / "data.csv")
    gap = float(np.max(np.abs(df["phi_meas"] - df["phi"])))
    assert (gap > 1e-6) == noisy, gap


def test_a_station_rerun_records_what_the_run_recorded(tmp_path, capsys, monkeypatch):
    from unicyclist.sim.results import load_netcdf

    _still_controller(monkeypatch)
    a, b = tmp_path / "a", tmp_path / "b"
    main(
        [
            "simulate",
            "stop-and-hold",
            "--duration",
            "12.2",
            "--ride",
            "0.05",
            "--decelerate",
            "0.05",
            "--accelerate",
            "0.05",
            "--ride-off",
            "0.05",
            "--seed",
            "3",
            "--sensors",
            "ideal",
            "--out",
            str(a),
        ]
    )
    main(["simulate", "--rerun", str(a), "--out", str(b)])
    capsys.readouterr()
    ma, mb = (load_netcdf(p / "data.nc").metadata for p in (a, b))
    assert ma["scenario"] == mb["scenario"]
    assert ma["scenario"]["options"]["preset"] == "thesis"
    assert ma["sensors"] == mb["sensors"] and ma["actuators"] == mb["actuators"]
    assert (a / "data.csv").read_bytes() == (b / "data.csv").read_bytes()


def test_a_station_run_of_another_robot_takes_its_motors(tmp_path, capsys, monkeypatch):
    from unicyclist.params import dumps, preset
    from unicyclist.sim.results import load_netcdf

    _still_controller(monkeypatch)
    robot = tmp_path / "hobby.toml"
    robot.write_text(dumps(preset("hobby")))
    out = tmp_path / "hobby"
    main(
        [
            "simulate",
            "station-keeping",
            "--params",
            str(robot),
            "--duration",
            "0.1",
            "--seed",
            "1",
            "--out",
            str(out),
        ]
    )
    capsys.readouterr()
    meta = load_netcdf(out / "data.nc").metadata
    assert meta["scenario"]["options"]["preset"] == "robot"
    assert meta["actuators"]["limits"]["Gamma_w"] < 0.1  # the small robot's motors
