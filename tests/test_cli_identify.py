"""``unicyclist identify`` against hostile input (issue 30): every output checked before
any work and never a file replaced that the command did not write (unless ``--force``);
every column of a log's header, every value's type and finiteness checked; sizes checked
before memory (a gap in a log to resample); a FIFO or a device never read; an
uninformative log refused with exit 1 naming what it cannot determine. Each bad input
is one line on stderr and exit 2 (exit 1 for a log that determines nothing), and nothing
is written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from unicyclist.cli import main
from unicyclist.params import preset, save

N = 200
T = 0.01


def _frame(**changes: object) -> pd.DataFrame:
    """A small smooth log (not a ride: for the checks made before any fit)."""
    t = np.arange(N) * T
    rng = np.random.default_rng(1)
    df = pd.DataFrame(
        {
            "time": t,
            "Gamma_w": 0.1 * np.sin(3 * t),
            "Gamma_t": 0.05 * np.cos(2 * t),
            "theta_meas": 0.01 * np.sin(t) + rng.normal(0, 1e-4, N),
            "theta_dot_meas": 0.01 * np.cos(t) + rng.normal(0, 1e-4, N),
            "psi_dot_meas": 0.2 * np.sin(t),
        }
    )
    for k, v in changes.items():
        df[k] = v
    return df


def _write(tmp_path: Path, df: pd.DataFrame, name: str = "log.csv") -> str:
    path = tmp_path / name
    df.to_csv(path, index=False)
    return str(path)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(["identify", *argv])
    return code, capsys.readouterr().err.strip()


def _one_line(err: str) -> bool:
    return len(err.splitlines()) == 1 and "Traceback" not in err


# ------------------------------------------------------------------ outputs, before any work


def test_empty_out_is_refused(tmp_path, capsys):
    code, err = _run(capsys, _write(tmp_path, _frame()), "--out", "")
    assert code == 2 and _one_line(err) and "--out is empty" in err


@pytest.mark.parametrize("force", [False, True])
def test_out_onto_a_users_file(tmp_path, capsys, monkeypatch, force):
    """A file the command did not write is refused before any work, or with --force
    replaced (the fit itself stubbed out here: only the order of checks is on trial)."""
    from unicyclist.studies.identify import fit as idf

    mine = tmp_path / "notes.toml"
    mine.write_text("my own notes\n")
    calls: list[int] = []

    def stub(*a: object, **k: object) -> object:
        calls.append(1)
        raise idf.IdentificationError("stub reached")

    monkeypatch.setattr(idf, "identify", stub)
    argv = [_write(tmp_path, _frame()), "--out", str(mine)] + (["--force"] if force else [])
    code, err = _run(capsys, *argv)
    assert code == 2 and _one_line(err)
    if force:
        assert calls and "stub reached" in err
    else:
        assert not calls and "not written by unicyclist identify" in err and "--force" in err
        assert mine.read_text() == "my own notes\n"


@pytest.mark.parametrize("kind", ["file", "user folder", "the log's folder"])
def test_report_onto_something_it_did_not_write(tmp_path, capsys, kind):
    """--report onto an existing file, a folder of the user's own files, or the folder
    holding the log: refused before any work, and the fitted file is not written."""
    log = _write(tmp_path, _frame())
    out = tmp_path / "fitted.toml"
    if kind == "file":
        target = tmp_path / "report.html"
        target.write_text("mine")
    elif kind == "user folder":
        target = tmp_path / "rep"
        target.mkdir()
        (target / "index.html").write_text("mine")
    else:
        target = tmp_path
    code, err = _run(capsys, log, "--out", str(out), "--report", str(target))
    assert code == 2 and _one_line(err) and "--report" in err
    assert not out.exists()
    if kind != "the log's folder":
        assert "mine" in (target if kind == "file" else target / "index.html").read_text()


def test_out_onto_the_log_itself(tmp_path, capsys):
    log = _write(tmp_path, _frame(), "log.toml")
    before = Path(log).read_text()
    code, err = _run(capsys, log, "--out", log, "--force")
    assert code == 2 and _one_line(err) and "is one of the logs" in err
    assert Path(log).read_text() == before


# ------------------------------------------------------------------ the log's header and values


@pytest.mark.parametrize(
    ("rename", "message"),
    [
        ({"Gamma_w": "Gamma_W"}, "did you mean 'Gamma_w'"),
        ({"theta_meas": "theta_mes"}, "did you mean 'theta_meas'"),
        ({"psi_dot_meas": "spin_meas"}, "unknown column 'spin_meas'"),
        ({"time": "tme"}, "did you mean 'time'"),
    ],
)
def test_unknown_header_key_with_a_suggestion(tmp_path, capsys, rename, message):
    log = _write(tmp_path, _frame().rename(columns=rename))
    code, err = _run(capsys, log, "--out", str(tmp_path / "f.toml"))
    assert code == 2 and _one_line(err) and message in err, err


def test_duplicate_header_key(tmp_path, capsys):
    path = tmp_path / "log.csv"
    text = _frame().to_csv(index=False).splitlines()
    text[0] = text[0].replace("psi_dot_meas", "theta_meas")
    path.write_text("\n".join(text) + "\n")
    code, err = _run(capsys, str(path), "--out", str(tmp_path / "f.toml"))
    assert code == 2 and _one_line(err) and "appears twice" in err


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        ("theta_meas", "abc", "'abc' is not a number"),
        ("time", "1.2.3", "is not a number"),
        ("Gamma_t", "inf", "non-finite"),
        ("theta_dot_meas", "-inf", "non-finite"),
    ],
)
def test_wrong_type_and_non_finite_values(tmp_path, capsys, column, value, message):
    df = _frame().astype(object)
    df.loc[5, column] = value
    code, err = _run(capsys, _write(tmp_path, df), "--out", str(tmp_path / "f.toml"))
    assert code == 2 and _one_line(err) and message in err, err
    assert column in err and "row" in err


def test_text_is_refused_even_with_drop_nan(tmp_path, capsys):
    df = _frame().astype(object)
    df.loc[5, "theta_meas"] = "abc"
    code, err = _run(capsys, _write(tmp_path, df), "--out", str(tmp_path / "f.toml"), "--drop-nan")
    assert code == 2 and "'abc' is not a number" in err


def test_time_messages_print_plain_numbers(tmp_path, capsys):
    t = np.arange(N) * T
    t[10] = t[9]
    code, err = _run(capsys, _write(tmp_path, _frame(time=t)), "--out", str(tmp_path / "f"))
    assert code == 2 and _one_line(err) and "does not increase" in err
    assert "np." not in err and "float64" not in err


@pytest.mark.parametrize("span", ["gap", "overflow"])
def test_a_huge_gap_to_resample_is_refused_before_memory(tmp_path, capsys, monkeypatch, span):
    """A 1e9 s gap would need a grid of 1e11 samples (hundreds of GiB): refused by the
    memory rule of :mod:`unicyclist.memory` before anything is allocated (a log from
    -1.5e308 s to 1.5e308 s too, whose span overflows to infinity)."""
    t = np.arange(N) * T
    if span == "gap":
        t[100:] += 1e9
    else:
        t[0], t[-1] = -1.5e308, 1.5e308
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(2**30))
    code, err = _run(
        capsys, _write(tmp_path, _frame(time=t)), "--out", str(tmp_path / "f"), "--resample"
    )
    assert code == 2 and _one_line(err) and "more than the 1 GiB allowed" in err
    assert "gap" in err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_fifo_or_a_device_is_never_read(tmp_path, kind):
    """A FIFO would block and /dev/zero never end: both refused at once (a bounded
    wait here, so that a regression fails instead of hanging)."""
    if kind == "fifo":
        path = str(tmp_path / "log.csv")
        os.mkfifo(path)
    else:
        path = "/dev/zero"
        if not os.path.exists(path):
            pytest.skip("no /dev/zero")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    r = subprocess.run(
        [sys.executable, "-m", "unicyclist", "identify", path, "--out", str(tmp_path / "f")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert r.returncode == 2 and _one_line(r.stderr.strip()) and "not a regular file" in r.stderr


def test_an_oversized_log_is_refused_before_reading(tmp_path, capsys, monkeypatch):
    log = _write(tmp_path, _frame())
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1000")
    code, err = _run(capsys, log, "--out", str(tmp_path / "f.toml"))
    assert code == 2 and _one_line(err) and "split the log" in err


# ------------------------------------------------------------------ honest identification


@pytest.mark.parametrize("fit", ["auto", "m_t,I3_T"])
def test_an_all_zero_log_is_not_identified(tmp_path, capsys, fit):
    """A robot standing still with no torque says nothing about its parameters: exit 1
    naming what cannot be determined, nothing written (before issue 30: exit 0, every
    parameter "determined" on 0/0 standard errors)."""
    zeros = pd.DataFrame(
        {
            c: np.zeros(N)
            for c in ("Gamma_w", "Gamma_t", "theta_meas", "theta_dot_meas", "psi_dot_meas")
        }
    )
    zeros.insert(0, "time", np.arange(N) * T)
    save(preset("thesis"), tmp_path / "start.toml")
    out = tmp_path / "fitted.toml"
    code, err = _run(
        capsys,
        _write(tmp_path, zeros),
        "--params",
        str(tmp_path / "start.toml"),
        "--fit",
        fit,
        "--out",
        str(out),
    )
    assert code == 1 and _one_line(err), err
    assert "determine" in err and "nothing written" in err
    for name in ("m_t", "I3_T"):
        assert name in err
    assert not out.exists()


def test_the_library_reports_undetermined_not_zero_errors(tmp_path):
    """The same log through the library: no parameter determined, no zero standard
    error, rank 0, a refusal naming the candidates."""
    from unicyclist.studies.identify import identify
    from unicyclist.studies.identify.logs import read_log

    zeros = pd.DataFrame(
        {c: np.zeros(N) for c in ("Gamma_w", "Gamma_t", "theta_meas", "theta_dot_meas")}
    )
    zeros.insert(0, "time", np.arange(N) * T)
    res = identify(
        [read_log(_write(tmp_path, zeros))], preset("thesis"), fit=["m_t", "l_t"], max_evaluations=2
    )
    assert res.determined_rank == 0 and res.refusal and "m_t" in res.refusal
    assert set(res.undetermined) == {"m_t", "l_t"}
    for k in ("m_t", "l_t"):
        assert not res.estimates[k].determined
    assert not np.any(np.isfinite(res.singular_stderr) & (res.singular_stderr == 0))
    assert not any(q.determined for q in res.quantities.values())


# ------------------------------------------------------------------ what it writes, and again


def test_writes_its_file_and_report_and_replaces_only_its_own(tmp_path, capsys):
    """A short ride's log (3 s, the thesis robot): the fitted file and a report folder,
    both replaced without --force on a second run (they are this command's own), the
    report a marked result folder; the JSON names the final paths, not a staging one."""
    import json

    from unicyclist.atomic import result_kind
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.sensors import sensor_preset
    from unicyclist.studies.identify.synthetic import friction_for

    robot = preset("thesis")
    k, s = friction_for(robot)
    r = scenarios.run(
        "excite",
        robot,
        thesis_spec(),
        plant="full",
        duration=3.0,
        seed=4,
        friction=YawFriction(k, s),
        sensors=sensor_preset("thesis", robot),
    )
    assert r.completed
    r.to_csv(tmp_path / "ride.csv")
    save(robot, tmp_path / "start.toml")
    out, rep = tmp_path / "fitted.toml", tmp_path / "rep"
    argv = [
        str(tmp_path / "ride.csv"),
        "--params",
        str(tmp_path / "start.toml"),
        "--fit",
        "I3_T,l_t,kinematic",
        "--out",
        str(out),
        "--report",
        str(rep),
    ]
    for _ in range(2):
        code = main(["identify", *argv])
        cap = capsys.readouterr()
        assert code == 0, cap.err
        summary = json.loads(cap.out)
        assert out.read_text().startswith("# Identified by unicyclist identify")
        assert (rep / "index.html").is_file() and result_kind(rep) == "identify-report"
        assert str(rep / "index.html") in summary["files"]
        assert all(".unicyclist" not in f for f in summary["files"])
        assert summary["refusal"] is None and summary["undetermined"] == []
