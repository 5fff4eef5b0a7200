"""Scenarios and the `unicyclist simulate` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from unicyclist.cli import main
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim import scenarios
from unicyclist.sim.friction import YawFriction

P = preset("thesis")
SPEC = thesis_spec()
THESIS_FIGURES = [
    "fig-3.5.2.2",
    "fig-3.6.7",
    "fig-3.6.8",
    "fig-3.7.2",
    "fig-3.8.4",
    "fig-3.9.2",
    "fig-4.7.2.1.1",
    "fig-4.8.1.3",
    "fig-4.8.2.5",
]


def test_every_thesis_figure_has_a_scenario():
    assert set(THESIS_FIGURES) <= set(scenarios.names())
    for n in THESIS_FIGURES:
        assert scenarios.get(n).title.startswith("Figure " + n.removeprefix("fig-"))


@pytest.mark.parametrize("name", THESIS_FIGURES)
def test_linear_scenarios_settle(name):
    """On the linear plant every thesis response is stable and returns to rest."""
    r = scenarios.run(name, P, SPEC, plant="linear")
    assert r.completed
    for s in ("theta", "phi", "theta_dot", "phi_dot"):
        if s in r.state_names:
            assert abs(r.state(s)[-1]) < 0.02 * max(1e-3, np.abs(r.state(s)).max())
    assert r.metadata["scenario"]["name"] == name
    assert r.metadata["parameters"] == P.to_dict()


def test_published_initial_conditions():
    r = scenarios.run("fig-3.5.2.2", P, SPEC)
    assert r.state("theta")[0] == pytest.approx(math.radians(10))
    r = scenarios.run("fig-4.8.2.5", P, SPEC)
    assert r.state("psi")[-1] == pytest.approx(1.0, abs=1e-3)  # heading reaches the step
    # non-minimum phase: the heading first moves the wrong way (4.8.2)
    assert r.state("psi")[1:30].min() < -1e-3


def test_nonlinear_plant_agrees_with_linear_for_small_motions():
    lin = scenarios.run("fig-4.8.2.5", P, SPEC, plant="linear")
    full = scenarios.run("fig-4.8.2.5", P, SPEC, plant="full")
    assert full.completed
    assert np.max(np.abs(lin.state("psi") - full.state("psi"))) < 0.05
    assert np.max(np.abs(lin.state("phi") - full.state("phi"))) < 0.005
    lin = scenarios.run("fig-3.8.4", P, SPEC, plant="linear")
    full = scenarios.run("fig-3.8.4", P, SPEC, plant="full")
    assert np.max(np.abs(lin.state("theta") - full.state("theta"))) < 1e-3
    assert np.all(full.state("phi") == 0.0)  # symmetric: no roll at wheel speed 0


def test_ride_turn_moves_along_the_new_heading():
    r = scenarios.run("ride-turn", P, SPEC, plant="full", duration=20.0)
    assert r.completed
    assert r.state("psi")[-1] == pytest.approx(1.5, abs=0.01)
    assert r.state("Omega")[-1] == pytest.approx(3.0, abs=0.01)
    dx = np.diff(r.state("x")[-100:])
    dy = np.diff(r.state("y")[-100:])
    assert math.atan2(dy.sum(), dx.sum()) == pytest.approx(1.5, abs=0.01)


def test_heading_with_friction_sticks_and_slips():
    r = scenarios.run("heading-stick-slip", P, SPEC, friction=YawFriction.from_ratio(0.5, 1.5))
    kinds = {e.kind for e in r.events}
    assert {"stick", "breakaway"} <= kinds
    assert np.all(r.state("psi_dot")[r.friction_mode == 1] == 0.0)


def test_friction_scenarios_events():
    r = scenarios.run("friction-ramp", P, SPEC)
    assert [e.kind for e in r.events] == ["breakaway", "stick"]
    r = scenarios.run("friction-breakaway", P, SPEC)
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(2.0)


def test_unknown_scenario_and_plant():
    with pytest.raises(SimulationError, match="did you mean 'fig-3.6.7'"):
        scenarios.get("fig-3.6.77")
    with pytest.raises(SimulationError, match="runs on the plants"):
        scenarios.build("ride-turn", P, SPEC, plant="linear")


def test_cli_list(capsys):
    assert main(["simulate", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(scenarios.names())  # the station scenarios are registered too
    assert lines[0].startswith("fig-3.5.2.2 ")
    assert lines[-1].startswith("mission ")


def test_cli_writes_figures_and_data(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "simulate",
            "fig-4.8.2.5",
            "--plant",
            "thesis",
            "--duration",
            "3",
            "--seed",
            "4",
            "--sensors",
            "thesis",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["status"] == "completed"
    assert (out / "fig-4.8.2.5.png").stat().st_size > 10_000
    df = pd.read_csv(out / "data.csv")
    for col in (
        "time",
        "Omega",
        "theta_dot",
        "theta",
        "phi_dot",
        "phi",
        "psi_dot",
        "psi",
        "eta_dot",
        "x",
        "y",
        "phi_hat",
        "Gamma_w",
        "Gamma_t",
        "F",
    ):
        assert col in df.columns
    assert df["time"].iloc[-1] == pytest.approx(3.0)
    assert (out / "data.nc").exists()
    ev = json.loads((out / "events.json").read_text())
    assert ev["completed"] is True


def test_cli_errors(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:  # refused while parsing
        main(["simulate", "nope", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "unknown scenario" in capsys.readouterr().err
    assert main(["simulate", "ride-turn", "--plant", "linear"]) == 2
    assert (
        main(["simulate", "heading-stick-slip", "--friction", "0.5", "--stiction-ratio", "0.5"])
        == 2
    )
    assert "stiction ratio" in capsys.readouterr().err


def test_rerun_from_netcdf_reproduces_the_run(tmp_path):
    from unicyclist.sim.results import load_netcdf
    from unicyclist.sim.sensors import sensor_preset

    r = scenarios.run(
        "heading-stick-slip",
        P.replace(m_t=22.0),
        SPEC.with_wheel_speed(2.5),
        plant="thesis",
        duration=3.0,
        seed=7,
        sensors=sensor_preset("thesis", P),
        friction=YawFriction.from_ratio(0.4, 1.3),
    )
    r.to_netcdf(tmp_path / "run.nc")
    back = load_netcdf(tmp_path / "run.nc")
    again = scenarios.rerun(back.metadata)
    assert np.array_equal(again.states, r.states)
    assert [e.time for e in again.events] == [e.time for e in r.events]
    with pytest.raises(SimulationError, match="lacks"):
        scenarios.rerun({"scenario": {"name": "fig-3.6.7"}})
