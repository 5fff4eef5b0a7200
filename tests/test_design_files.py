"""The design file of ``design --auto --out`` is accepted by every command that takes a
design: ``design --design``, ``schedule``, ``simulate``, ``campaign`` (spec key
``design``) and ``export firmware --design``; a malformed one is a one-line error with
exit status 2. The robot is the hobby preset (6 cm wheel, 2.5 kg), so that each command
is seen to take the design's robot when no ``--params`` is given."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from unicyclist.design.auto import load_design
from unicyclist.design.spec import load_spec, loads_spec
from unicyclist.errors import UnicyclistError
from unicyclist.params import preset, save
from unicyclist.studies.campaign_spec import loads_campaign


def _cli(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )


@pytest.fixture(scope="module")
def design_dir(tmp_path_factory):
    """A folder holding hobby.toml and design.toml (``design --auto --json --out``)."""
    d = tmp_path_factory.mktemp("designs")
    save(preset("hobby"), d / "hobby.toml")
    r = _cli("design", "--auto", "--params", "hobby.toml", "--out", "design.toml", "--json", cwd=d)
    assert r.returncode == 0, r.stderr
    (d / "auto.json").write_text(r.stdout)
    return d


def test_spec_holds_the_robust_design(design_dir):
    spec = load_spec(design_dir / "design.toml")
    d = load_design(design_dir / "design.toml")
    assert spec.robust is not None and spec.robust.params == preset("hobby")
    assert spec.sample_period == d.sample_period
    np.testing.assert_array_equal(spec.robust.lateral_gains, d.lateral_gains)
    # the recorded form (campaign task configs, --rerun metadata) reads back exactly
    again = type(spec).from_dict(spec.to_dict())
    assert again.robust is not None
    np.testing.assert_array_equal(again.robust.lateral_gains, d.lateral_gains)
    np.testing.assert_array_equal(again.robust.longitudinal_gain, d.longitudinal_gain)
    assert again.robust.motors.to_dict().keys() == d.motors.to_dict().keys()


def test_design_command_reads_it_and_recomputes_the_margins(design_dir):
    r = _cli("design", "--design", "design.toml", "--json", cwd=design_dir)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    auto = json.loads((design_dir / "auto.json").read_text())
    assert [m["point"] for m in got["margins"]] == [m["point"] for m in auto["margins"]]
    for a, b in zip(got["margins"], auto["margins"], strict=True):
        assert a["disk_margin"] == pytest.approx(b["disk_margin"], rel=1e-9)
        assert a["disk_margin"] > 0


def test_schedule_command_gives_the_designed_gains(design_dir):
    d = load_design(design_dir / "design.toml")
    W = float(d.knots[3])
    r = _cli("schedule", "--design", "design.toml", "--eval", repr(W), cwd=design_dir)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["controller"] == "robust"
    np.testing.assert_allclose(list(got["lateral_gain"].values()), d.lateral_gains[3], rtol=1e-12)
    r = _cli("schedule", "--design", "design.toml", "--out", "sched.toml", cwd=design_dir)
    assert r.returncode == 0, r.stderr
    assert "robust_schedule" in (design_dir / "sched.toml").read_text()


def test_simulate_rides_the_design_on_its_robot_and_reruns_exactly(design_dir):
    args = (
        "simulate",
        "ride",
        "--design",
        "design.toml",
        "--duration",
        "3",
        "--seed",
        "4",
        "--sensors",
        "thesis",
        "--wheel-speed",
        "20",
        "--friction",
        "0.01",
    )
    r = _cli(*args, "--out", "sim1", cwd=design_dir)
    assert r.returncode == 0, r.stderr
    import xarray as xr

    with xr.open_dataset(design_dir / "sim1" / "data.nc") as ds:
        text = ds.attrs["metadata"]
    assert '"riding_controller": "robust"' in text
    assert repr(preset("hobby").r_w) in text  # the design's robot, not the thesis's
    r = _cli("simulate", "--rerun", "sim1", "--out", "sim2", cwd=design_dir)
    assert r.returncode == 0, r.stderr
    assert (design_dir / "sim1" / "data.csv").read_bytes() == (
        design_dir / "sim2" / "data.csv"
    ).read_bytes()


CAMPAIGN = """\
[campaign]
design = "design.toml"
runs = 2
chunk = 1
duration = 4.0
[vary]
wheel_speed = { uniform = [10.0, 30.0] }
"""


def test_campaign_spec_takes_the_design_and_its_robot(design_dir):
    spec = loads_campaign(CAMPAIGN, base=design_dir)
    assert spec.controller == "robust"  # the default riding controller
    assert spec.params == preset("hobby") and spec.params_source == "design"
    assert spec.design.robust is not None
    again = loads_campaign(spec.to_toml(), base=design_dir)
    assert again.key == spec.key
    with pytest.raises(UnicyclistError, match="holds no robust design"):
        loads_campaign('[campaign]\nparams = "design"\n', base=design_dir)


@pytest.mark.slow
def test_campaign_command_rides_the_design(design_dir):
    (design_dir / "c.toml").write_text(CAMPAIGN)
    r = _cli(
        "campaign", "c.toml", "--out", "camp", "--workers", "1", "--no-progress", cwd=design_dir
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((design_dir / "camp" / "summary.json").read_text())
    assert s["controller"] == "robust" and s["runs_committed"] == 2
    assert s["failure_causes"]["fall_roll"] == 0 and s["failure_causes"]["fall_pitch"] == 0


def test_export_firmware_of_the_design(design_dir):
    r = _cli(
        "export", "firmware", "--design", "design.toml", "--no-check", "--out", "fw", cwd=design_dir
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["controller"] == "robust"
    manifest = json.loads((design_dir / "fw" / "manifest.json").read_text())
    assert repr(preset("hobby").m_f) in json.dumps(manifest)


def _malformed(text: str, drop: str | None = None, change: tuple[str, str] | None = None) -> str:
    lines = text.splitlines()
    if drop:
        lines = [ln for ln in lines if not ln.startswith(drop)]
    out = "\n".join(lines) + "\n"
    if change:
        out = out.replace(change[0], change[1], 1)
    return out


BROKEN = {
    "not-toml": lambda t: t + "\n[robust\n",
    "no-knots": lambda t: _malformed(t, drop="knots ="),
    "nan-gain": lambda t: _malformed(
        t, change=("lateral_gains = [\n  [", "lateral_gains = [\n  [nan, ")
    ),
    "unknown-choice": lambda t: t.replace("[robust.choices]\n", "[robust.choices]\nrol = 0.1\n"),
    "no-robot": lambda t: t.split("[parameters]")[0],
}


COMMANDS = {
    "design": ("design", "--design", "{bad}"),
    "schedule": ("schedule", "--design", "{bad}"),
    "simulate": ("simulate", "ride", "--design", "{bad}", "--out", "s-bad"),
    "export": ("export", "firmware", "--design", "{bad}", "--no-check", "--out", "fw-bad"),
    "campaign": ("campaign", "bad-{kind}-spec.toml", "--out", "bad-camp"),
}
"""Each command is given one kind of malformed file (the loader is the same for all)."""


@pytest.mark.parametrize(("kind", "command"), list(zip(BROKEN, COMMANDS, strict=True)))
def test_malformed_design_is_a_one_line_error(design_dir, kind, command):
    bad = design_dir / f"bad-{kind}.toml"
    bad.write_text(BROKEN[kind]((design_dir / "design.toml").read_text()))
    with pytest.raises(UnicyclistError, match=bad.name):
        loads_spec(bad.read_text(), source=str(bad))
    (design_dir / f"bad-{kind}-spec.toml").write_text(CAMPAIGN.replace("design.toml", bad.name))
    cmd = [a.format(bad=bad.name, kind=kind) for a in COMMANDS[command]]
    r = _cli(*cmd, cwd=design_dir, timeout=120)
    assert r.returncode == 2, (cmd, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, (cmd, r.stderr)
    assert bad.name in lines[0], (cmd, lines[0])


def test_robust_ride_does_not_depend_on_the_speed_it_was_bound_at():
    """A campaign binds the controller once, at the nominal wheel speed, and varies the
    initial state per run: the robust controller's wheel-speed estimate starts from the
    first tachometer reading, so the run is the one built at its own speed."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim.loop import simulate
    from unicyclist.sim.scenarios.ride import (
        RideConditions,
        build_ride,
        ride_initial_state,
        ride_references,
    )

    P, spec = preset("hobby"), thesis_spec()
    ride = RideConditions(wheel_speed=50.0, roll0_deg=1.0, pitch0_deg=-1.0)
    own = build_ride(P, spec, ride, controller="robust", duration=1.0, seed=3)
    nominal = build_ride(
        P, spec, RideConditions(wheel_speed=2.0), controller="robust", duration=1.0, seed=3
    )
    T = nominal.settings.sample_period
    moved = nominal.with_(
        x0=ride_initial_state(nominal.plant, ride),
        references=np.ascontiguousarray(
            ride_references(nominal.controller.reference_names, ride, nominal.n_steps, T)
        ),
    )
    a, b = simulate(own), simulate(moved)
    assert a.stop_event is None
    np.testing.assert_array_equal(np.asarray(a.states), np.asarray(b.states))


@pytest.fixture(scope="module")
def robust_tables():
    from unicyclist.design import auto

    return auto.design_tables(auto.auto_design(preset("hobby"), margins=False))


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        (lambda t: t["robust"].__setitem__("lateral_gainz", 1), "did you mean 'lateral_gains'"),
        (lambda t: t["robust"].__setitem__("sample_period", "0.01"), "is not a number"),
        (lambda t: t.__setitem__("robust", 3), "[robust] must be a table"),
        (lambda t: t["robust"].pop("knots"), "knots = None: expected at least two"),
    ],
)
def test_a_robust_design_file_checks_every_key(robust_tables, tmp_path, change, fragment):
    """Issue 30.2: an unknown or mistyped key of a design file's [robust] table is one
    line naming it, not a design silently read without it."""
    import copy

    import tomli_w

    tables = copy.deepcopy(robust_tables)
    change(tables)
    path = tmp_path / "design.toml"
    path.write_text(tomli_w.dumps(tables), encoding="utf-8")
    with pytest.raises(UnicyclistError, match=__import__("re").escape(fragment)):
        load_design(path)


def test_a_design_file_that_is_a_fifo_is_refused_not_waited_on(tmp_path):
    import os

    path = tmp_path / "design.toml"
    os.mkfifo(path)
    with pytest.raises(UnicyclistError, match="not a regular file"):
        load_design(path)
