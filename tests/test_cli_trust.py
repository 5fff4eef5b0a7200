"""Trustworthy outputs through the command line, run as a user runs it (subprocesses).

One test (or a few) per way the outputs were found untrustworthy: partial results,
concurrent writers, late checks of ``--out``, tracebacks from numbers, runs that cannot be
repeated, options ignored, an inaccurate schedule written silently, a false STABLE, falls
with exit status 0, a traceback on a closed pipe, file errors without the file, model
table columns running together. Exit statuses: 0 good, 1 physics went wrong, 2 bad input
(README, ``unicyclist.cli.exits``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from unicyclist.atomic import MARKER
from unicyclist.cli import main
from unicyclist.outlock import output_lock

from .robots import hobby_robot, write_robot

SEED_BOUND = 2**63


def cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
    )


def inproc(capsys, *args: str) -> subprocess.CompletedProcess:
    """The same command in this process (for the many variants of one check)."""
    try:
        rc = main(list(args))
    except SystemExit as exc:  # argparse's own errors
        rc = int(exc.code or 0)
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(list(args), rc, cap.out, cap.err)


def one_line_error(r: subprocess.CompletedProcess, *, status: int = 2) -> str:
    assert r.returncode == status, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.fixture(scope="module")
def hobby(tmp_path_factory) -> Path:
    """The hobby robot of the report: wheel radius 6 cm, 2.5 kg (thesis bodies scaled)."""
    p = hobby_robot()
    assert p.r_w == pytest.approx(0.06) and p.total_mass == pytest.approx(2.5)
    return write_robot(p, tmp_path_factory.mktemp("robot") / "hobby.toml")


# --------------------------------------------------------------- 1. whole results only


def test_rerun_into_a_folder_replaces_it_whole(tmp_path):
    """A second run into a folder leaves nothing of the first (no stale figure)."""
    out = tmp_path / "run"
    assert cli("simulate", "friction-stop", "--out", str(out)).returncode == 0
    assert (out / "friction-stop.png").is_file()
    r = cli("simulate", "friction-breakaway", "--out", str(out))
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([MARKER, "data.csv", "data.nc", "events.json", "friction-breakaway.png"])
    leftovers = [p.name for p in tmp_path.iterdir() if p.name not in ("run",)]
    assert all(n.endswith(".unicyclist-lock") for n in leftovers), leftovers


def test_a_failed_run_leaves_the_old_result(tmp_path, hobby):
    out = tmp_path / "run"
    assert cli("simulate", "friction-stop", "--out", str(out)).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # refused before any work: the old result stays exactly as it was
    r = cli("simulate", "friction-stop", "--duration", "-1", "--out", str(out))
    one_line_error(r)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


# --------------------------------------------------------------- 2. one writer per folder


def test_a_folder_in_use_is_refused_in_one_line(tmp_path):
    out = tmp_path / "run"
    with output_lock(out):
        r = cli("simulate", "friction-stop", "--out", str(out))
    line = one_line_error(r)
    assert "another unicyclist run" in line and str(out) in line
    assert not out.exists()


def test_two_runs_into_one_folder_never_mix(tmp_path):
    """Two processes at once: each succeeds or is refused; the folder is one whole run."""
    out = tmp_path / "run"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    cmds = [
        [
            sys.executable,
            "-m",
            "unicyclist",
            "simulate",
            "friction-stop",
            "--duration",
            d,
            "--out",
            str(out),
        ]
        for d in ("2", "3")
    ]
    procs = [
        subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        for c in cmds
    ]
    results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    codes = [rc for rc, _, _ in results]
    assert 0 in codes and set(codes) <= {0, 2}, results
    for rc, _out, err in results:
        if rc == 2:
            assert "another unicyclist run" in err and err.count("\n") == 1
    rows = len((out / "data.csv").read_text().splitlines()) - 1
    assert rows in (201, 301)  # one whole run: 2 s or 3 s at 100 Hz
    t = np.loadtxt(out / "data.csv", delimiter=",", skiprows=1, usecols=0)
    assert np.all(np.diff(t) > 0), "time runs forward"
    from unicyclist.sim.results import load_netcdf

    assert load_netcdf(out / "data.nc").time.size == rows


# --------------------------------------------------------------- 3. --out checked first


def test_out_is_checked_before_the_work(tmp_path):
    f = tmp_path / "existing.txt"
    f.write_text("mine")
    r = cli("simulate", "fig-4.8.2.5", "--plant", "full", "--out", str(f))
    line = one_line_error(r)
    assert "--out" in line and str(f) in line
    assert r.stdout == "" and f.read_text() == "mine"


@pytest.mark.parametrize("kind", ["file", "under-a-file", "foreign-folder", "cwd"])
def test_out_variants(tmp_path, kind, capsys, monkeypatch):
    f = tmp_path / "existing.txt"
    f.write_text("mine")
    target = {
        "file": f,
        "under-a-file": f / "sub",
        "foreign-folder": tmp_path,
        "cwd": Path("."),
    }[kind]
    monkeypatch.chdir(tmp_path)
    r = inproc(capsys, "simulate", "fig-4.8.2.5", "--plant", "full", "--out", str(target))
    line = one_line_error(r)
    assert "--out" in line
    assert r.stdout == "" and f.read_text() == "mine"


def test_schedule_out_checked_before_the_work(tmp_path, capsys):
    (tmp_path / "d.toml").mkdir()
    line = one_line_error(inproc(capsys, "schedule", "--out", str(tmp_path / "d.toml")))
    assert "is a folder" in line


# --------------------------------------------------------------- 4. numbers


def test_huge_integer_parameter(tmp_path):
    from unicyclist.params import dumps, preset

    f = tmp_path / "big.toml"
    f.write_text(dumps(preset("thesis")).replace("m_w = 2.1", "m_w = " + "9" * 400))
    line = one_line_error(cli("design", "--params", str(f)))
    assert str(f) in line and "'m_w'" in line and "too large" in line


def test_duration_too_long_for_memory_says_the_size():
    line = one_line_error(cli("simulate", "fig-3.6.7", "--duration", "1e9"))
    assert "GiB" in line and "--duration" in line


def test_seed_out_of_range():
    line = one_line_error(cli("simulate", "friction-stop", "--seed", "18446744073709551616"))
    assert "2**63" in line


@pytest.mark.parametrize("seed", ["-1", "1.5", "9223372036854775808", "1e3", ""])
def test_seed_variants(seed, capsys):
    line = one_line_error(inproc(capsys, "simulate", "friction-stop", "--seed", seed))
    assert "2**63" in line


@pytest.mark.parametrize("value", ["nan", "inf", "-3", "0", "1e400"])
def test_duration_must_be_a_positive_number(value, capsys):
    one_line_error(inproc(capsys, "simulate", "friction-stop", "--duration", value))


# --------------------------------------------------------------- 5. every run repeatable


def test_noisy_run_without_seed_draws_records_and_reruns_byte_for_byte(tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    args = ("simulate", "fig-3.9.2", "--sensors", "thesis", "--duration", "1")
    ra = cli(*args, "--out", str(a))
    assert ra.returncode == 0, ra.stderr
    seed = json.loads(ra.stdout)["seed"]
    assert isinstance(seed, int) and 0 <= seed < SEED_BOUND
    from unicyclist.sim.results import load_netcdf

    assert load_netcdf(a / "data.nc").metadata["seed"] == seed
    # from the result's metadata
    rb = cli("simulate", "--rerun", str(a), "--out", str(b))
    assert rb.returncode == 0, rb.stderr
    # from the printed seed
    rc = cli(*args, "--seed", str(seed), "--out", str(c))
    assert rc.returncode == 0, rc.stderr
    for name in ("data.csv", "data.nc", "events.json", "fig-3.9.2.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes() == (c / name).read_bytes()
    # a second unseeded run draws another seed: other noise
    rd = cli(*args, "--out", str(tmp_path / "d"))
    assert json.loads(rd.stdout)["seed"] != seed
    assert (tmp_path / "d" / "data.csv").read_bytes() != (a / "data.csv").read_bytes()


def test_rerun_refuses_settings_beside_it(tmp_path, capsys):
    line = one_line_error(inproc(capsys, "simulate", "--rerun", str(tmp_path), "--seed", "3"))
    assert "--seed" in line
    line = one_line_error(inproc(capsys, "simulate", "--rerun", str(tmp_path / "nothing.nc")))
    assert "nothing.nc" in line


# --------------------------------------------------------------- 6. no option ignored


def test_stiction_ratio_without_friction_is_an_error():
    line = one_line_error(cli("simulate", "heading-stick-slip", "--stiction-ratio", "nan"))
    assert "--stiction-ratio" in line


@pytest.mark.parametrize("ratio", ["0", "-1", "3", "1.5"])
def test_stiction_ratio_variants(ratio, capsys):
    line = one_line_error(
        inproc(capsys, "simulate", "heading-stick-slip", "--stiction-ratio", ratio)
    )
    assert "--stiction-ratio" in line


@pytest.mark.parametrize("ratio", ["nan", "0", "0.5"])
def test_stiction_ratio_with_friction_is_checked(ratio, capsys):
    one_line_error(
        inproc(
            capsys, "simulate", "heading-stick-slip", "--friction", "0.3", "--stiction-ratio", ratio
        )
    )


def test_option_of_another_scenario_is_an_error():
    line = one_line_error(cli("simulate", "fig-4.8.2.5", "--turn", "2"))
    assert "--turn" in line and "ride-turn" in line


def test_friction_on_a_plant_without_yaw_is_an_error(capsys, tmp_path):
    out = str(tmp_path / "x")
    line = one_line_error(
        inproc(capsys, "simulate", "fig-3.6.7", "--friction", "0.5", "--out", out)
    )
    assert "--friction" in line


# --------------------------------------------------------------- 7. inaccurate schedule


def test_inaccurate_schedule_is_refused_or_forced(tmp_path):
    big = tmp_path / "big.toml"
    args = ("schedule", "--range", "0.5", "1e9", "--points", "5", "--out", str(big))
    line = one_line_error(cli(*args), status=1)
    assert line.startswith("INACCURATE:") and "tolerance" in line
    assert not big.exists()
    r = cli(*args, "--force")
    line = one_line_error(r, status=1)
    assert "written anyway" in line and big.is_file()


def test_accurate_schedule_exits_0(tmp_path):
    out = tmp_path / "s.json"
    r = cli("schedule", "--range", "1", "5", "--points", "6", "--out", str(out))
    assert r.returncode == 0 and r.stderr == ""
    acc = json.loads(out.read_text())["schedule"]["accuracy"]
    assert acc["max_rel_error_gains"] <= acc["tolerance"]


# --------------------------------------------------------------- 8. honest verdicts


def test_false_stable_of_the_hobby_robot(hobby):
    """Lateral loop stable as a continuous loop, unstable at 100 Hz: UNSTABLE, exit 1."""
    r = cli("design", "--params", str(hobby), "--json")
    assert r.returncode == 1
    lat = json.loads(r.stdout)["lateral"]
    assert lat["continuous_stable"] is True
    assert lat["implemented"]["stable"] is False and lat["implemented"]["spectral_radius"] > 1
    assert lat["stable"] is False
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("UNSTABLE:") and "lateral" in line and "T = 0.01 s" in line


def test_thesis_robot_stable_both_ways():
    r = cli("design", "--actuators", "thesis", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for k in ("longitudinal", "lateral"):
        assert out[k]["continuous_stable"] and out[k]["implemented"]["stable"]
        assert out[k]["implemented"]["motor_time_constants"]


# --------------------------------------------------------------- 9. falls say so


def test_fall_exits_1_with_one_line(hobby, tmp_path):
    r = cli("simulate", "fig-4.8.2.5", "--params", str(hobby), "--out", str(tmp_path / "f"))
    line = one_line_error(r, status=1)
    assert line.startswith("FELL: roll past 45 deg at t = ") and line.endswith(" s")
    assert json.loads(r.stdout)["status"].startswith("stopped: fall_roll")
    assert (tmp_path / "f" / "data.csv").is_file()  # the result is still written


# --------------------------------------------------------------- 10. pipes, files, tables


def test_closed_stdout_ends_quietly():
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    with subprocess.Popen(
        [
            sys.executable,
            "-m",
            "unicyclist",
            "schedule",
            "--range",
            "1",
            "10",
            "--points",
            "8",
            "--eval",
            "3",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    ) as p:
        assert p.stdout is not None and p.stderr is not None
        head = p.stdout.read(10)
        p.stdout.close()
        err = p.stderr.read().decode()
        assert p.wait(timeout=300) == 0
    assert head.startswith(b"{") and err == ""


def _thesis_with(line: str) -> str:
    from unicyclist.params import dumps, preset

    return dumps(preset("thesis")).replace("m_w = 2.1", line)


@pytest.mark.parametrize(
    "option, text, expect",
    [
        ("--params", _thesis_with("m_w = 'heavy'"), "'m_w'"),
        ("--params", _thesis_with("m_w = 1e999"), "m_w"),
        ("--params", _thesis_with("m_w = 0.0"), "'m_w'"),
        ("--params", "[parameters\n", "not a valid TOML"),
        ("--design", "sample_period = -1", "sample_period"),
        ("--design", "[lateral]\nQ = 'x'", "lateral.Q"),
    ],
)
def test_errors_from_a_file_name_the_file(tmp_path, option, text, expect, capsys):
    f = tmp_path / "input.toml"
    f.write_text(text)
    line = one_line_error(inproc(capsys, "design", option, str(f)))
    assert str(f) in line and expect in line


def test_bad_parameter_value_names_the_file(tmp_path):
    from unicyclist.params import dumps, preset

    f = tmp_path / "neg.toml"
    f.write_text(dumps(preset("thesis")).replace("m_f = 23.2", "m_f = -23.2"))
    line = one_line_error(cli("simulate", "friction-stop", "--params", str(f)))
    assert str(f) in line and "'m_f'" in line


def test_model_columns_never_run_together():
    r = cli("model", "--model", "linear", "--wheel-speed", "1e300")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    head = lines[1].split()
    rows = [ln for ln in lines[2:] if ln.strip().endswith(tuple("0123456789"))][:7]
    assert len(rows) == 7
    for row in rows:
        cells = row.replace("|", " ").split()
        assert len(cells) == len(head) - 1 + 1  # label + every column ("|" dropped)
        for c in cells[1:]:
            float(c)


@pytest.mark.parametrize("flag", [["--force"], ["--tolerance", "0.1"]])
def test_schedule_options_that_do_not_apply_to_eval(flag, capsys):
    line = one_line_error(inproc(capsys, "schedule", "--eval", "3", *flag))
    assert flag[0] in line
