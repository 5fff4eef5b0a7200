"""``unicyclist campaign`` against hostile input (issue 30): a user's files never replaced,
every key of the spec checked, a resumed campaign the one started, sizes checked before
memory is touched, bounded waits, options that do not apply refused.

Most cases run the command in this process (``unicyclist.cli.main``) and stop before
any ride; the few that ride use tiny campaigns (a few runs of 1 s), in this process
(``inline``) where the command line is not the point.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from unicyclist.cli import main
from unicyclist.studies import campaign as cp
from unicyclist.studies.campaign.spec import CampaignError, loads_campaign

TINY = """
[campaign]
controller = "fixed"
runs = 6
seed = 3
duration = 1.0
chunk = 2
sensors = "ideal"
actuators = { preset = "ideal", limits = { Gamma_w = 2.0, Gamma_t = 2.0 } }
[vary]
wheel_speed = { uniform = [5.0, 8.0] }
roll0_deg = { uniform = [-2.0, 2.0] }
[success]
settle_time = 0.5
"""


def _env() -> dict[str, str]:
    src = str(Path(cp.__file__).resolve().parents[3])
    env = dict(os.environ)
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    """Run the command in this process: (status, stdout, stderr)."""
    status = main(
        ["campaign", *args, "--no-progress"]
        if args and args[0] != "--example"
        else ["campaign", *args]
    )
    out, err = capsys.readouterr()
    return status, out, err


def _one_line_error(status: int, err: str) -> str:
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def spec_file(tmp_path) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def done(tmp_path_factory) -> Path:
    """A complete tiny campaign, run in this process (no Dask)."""
    d = tmp_path_factory.mktemp("done")
    (d / "spec.toml").write_text(TINY)
    cp.run_campaign(loads_campaign(TINY, base=d), d / "camp", inline=True, progress=False)
    return d / "camp"


# ------------------------------------------------------------------ item 2: every key


BAD_SPECS = [
    (
        "[campaign]\nsensors = { noise_std = 3 }\n",
        "campaign.sensors.noise_std = 3: expected a table",
    ),
    ("[campaign]\nactuators = { limits = 2 }\n", "campaign.actuators.limits = 2: expected a table"),
    ("[campaign]\nactuators = { limits = { Gamma_W = 0.01 } }\n", "did you mean 'Gamma_w'?"),
    ("[campaign]\nsensors = { noise_std = { Phi = 0.003 } }\n", "did you mean 'phi'?"),
    ("[campaign]\nsensors = { resolution = { phi = nan } }\n", "expected a finite number >= 0"),
    (
        "[campaign]\nactuators = { limits = { Gamma_w = -1.0 } }\n",
        "expected a number > 0 (inf: no limit)",
    ),
    (
        "[campaign]\nactuators = { time_constants = { Gamma_w = inf } }\n",
        "expected a finite number >= 0",
    ),
    ('[campaign]\nactuators = { prest = "thesis" }\n', "did you mean 'preset'?"),
    ("[campaign]\nactuators = 3\n", "campaign.actuators = 3: expected a preset name or a table"),
    ("[success]\nsettle_time = 0.0\n", "success.settle_time = 0.0 s: expected a time > 0"),
    ("[success]\nsettle_time = 1e-5\n", "at least one sample period"),
    ("[success]\nheading_error = inf\n", "expected a finite number >= 0"),
    ("[campaign]\nduration = inf\n", "expected a finite number above"),
    ("[campaign]\nruns = 1e12\n", "campaign.runs = 1000000000000.0: expected an integer >= 1"),
    ("[campaign]\nruns = 10000000000000000\n", "at most 10**15"),
    ("[campaign]\nseed = -1\n", "campaign.seed = -1: expected an integer >= 0"),
    ("[campaign]\ncontroller = 3\n", "campaign.controller = 3: expected a name"),
    ("[vary]\nwheel_speed = 3\n", "vary.wheel_speed = 3: expected one of"),
    ("[campaing]\n", "unknown key 'campaing' (did you mean 'campaign'?)"),
    ("vary = 3\n", "[vary] must be a table"),
    ("[vary]\nroll0_deg = { uniform = [-95.0, 0.0] }\n", "initial tilts must lie within ±90 deg"),
]


@pytest.mark.parametrize(("text", "message"), BAD_SPECS)
def test_every_key_of_the_spec_is_checked_before_any_work(text, message, tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    line = _one_line_error(*_cli(capsys, str(p), "--out", str(tmp_path / "o"))[::2])
    assert message in line
    assert not (tmp_path / "o").exists()  # nothing written


def test_a_robot_files_motors_table_is_honoured(tmp_path):
    """``[motors]`` gives the peak torques as limits where the spec gives none (as
    ``design --auto`` reads them); the spec's own limits win; inf is no limit."""
    from unicyclist.params import dumps, motor_preset, preset

    m = motor_preset("thesis")
    (tmp_path / "robot.toml").write_text(dumps(preset("thesis")) + m.dumps())
    head = '[campaign]\nparams = "robot.toml"\n'
    spec = loads_campaign(head, base=tmp_path)
    assert spec.actuators.limits == {"Gamma_w": m.wheel_peak, "Gamma_t": m.turntable_peak}
    spec = loads_campaign(head + "actuators = { limits = { Gamma_w = 1.5 } }\n", base=tmp_path)
    assert spec.actuators.limits == {"Gamma_w": 1.5, "Gamma_t": m.turntable_peak}
    spec = loads_campaign(head + "actuators = { limits = { Gamma_t = inf } }\n", base=tmp_path)
    assert spec.actuators.limits == {"Gamma_w": m.wheel_peak}
    # a robot without the table: no limits unless the spec gives them
    (tmp_path / "bare.toml").write_text(dumps(preset("thesis")))
    assert (
        loads_campaign('[campaign]\nparams = "bare.toml"\n', base=tmp_path).actuators.limits == {}
    )


def test_draws_that_make_no_ride_are_invalid_runs_not_a_crash():
    """A normal draw of the initial roll past 90 degrees is no ride: the run is recorded
    ``invalid`` (like a robot that is not physical) and its rerun says why."""
    text = TINY.replace(
        "roll0_deg = { uniform = [-2.0, 2.0] }", "roll0_deg = { normal = [0.0, 200.0] }"
    )
    spec = loads_campaign(text)
    rows = pd.DataFrame(cp.run_chunk(spec.task_config(), 0, 6))
    tilted = rows["roll0_deg"].abs() >= 90
    assert tilted.any() and (~tilted).any()
    assert (rows.loc[tilted, "outcome"] == "invalid").all()
    assert (rows.loc[~tilted, "outcome"] != "invalid").all()
    with pytest.raises(CampaignError, match="the drawn conditions make no ride"):
        cp.rerun(spec, int(rows.loc[tilted, "run_id"].iloc[0]))


def test_sensor_and_motor_channels_reach_the_ride(tmp_path):
    spec = loads_campaign(
        "[campaign]\nsensors = { noise_std = { phi = 0.003 } }\n"
        "actuators = { limits = { Gamma_w = 0.01 } }\n",
        base=tmp_path,
    )
    assert spec.sensors.noise_std == {"phi": 0.003}
    assert spec.actuators.limits == {"Gamma_w": 0.01}


# ------------------------------------------------------------------ item 6: sizes, reads


SIZES = [
    ("runs = 1000000000000\n", "the dataset needs"),
    ("runs = 1000000\nchunk = 1\n", "more than 100000"),
    ("runs = 1000000\nchunk = 1000000000000\n", "each worker needs"),
    ("runs = 2\nduration = 1e9\n", "each worker needs"),
]


@pytest.mark.parametrize(("text", "message"), SIZES)
def test_sizes_are_checked_before_memory_is_touched(text, message, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(2**30))
    p = tmp_path / "big.toml"
    p.write_text("[campaign]\n" + text)
    t0 = time.monotonic()
    line = _one_line_error(*_cli(capsys, str(p), "--out", str(tmp_path / "o"))[::2])
    assert message in line
    assert time.monotonic() - t0 < 30


def test_a_fifo_or_a_huge_file_is_not_read_forever(tmp_path, capsys):
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    line = _one_line_error(*_cli(capsys, str(fifo), "--out", str(tmp_path / "o"))[::2])
    assert "is not a regular file" in line and time.monotonic() - t0 < 10
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (2 << 20))
    line = _one_line_error(*_cli(capsys, str(big), "--out", str(tmp_path / "o"))[::2])
    assert "larger than 1 MiB" in line
    line = _one_line_error(*_cli(capsys, "/dev/zero", "--out", str(tmp_path / "o"))[::2])
    assert "not a regular file" in line


# ------------------------------------------------------------------ item 1: a user's files


def test_a_folder_that_is_not_this_campaigns_is_refused(spec_file, tmp_path, capsys):
    user = tmp_path / "mine"
    user.mkdir()
    files = {"index.html": "<p>my page</p>", "summary.json": "{}", "spec.toml": "# mine\n"}
    for k, v in files.items():
        (user / k).write_text(v)
    line = _one_line_error(*_cli(capsys, str(spec_file), "--out", str(user))[::2])
    assert str(user) in line and "index.html" in line and "--force" in line
    assert {k: (user / k).read_text() for k in files} == files
    other = tmp_path / "report"  # a result of another kind
    other.mkdir()
    (other / ".unicyclist-result").write_text('{"kind": "report"}\n')
    (other / "index.html").write_text("x")
    line = _one_line_error(*_cli(capsys, str(spec_file), "--out", str(other))[::2])
    assert "holds a report result, not a campaign result" in line


@pytest.mark.parametrize("force", [False, True])
def test_out_beside_the_spec_never_replaces_it(spec_file, capsys, monkeypatch, force):
    monkeypatch.chdir(spec_file.parent)
    args = ["spec.toml", "--out", "."] + (["--force"] if force else [])
    line = _one_line_error(*_cli(capsys, *args)[::2])
    assert ("--force" in line) if not force else ("give another --out" in line)
    assert spec_file.read_text() == TINY


# ------------------------------------------------------------------ item 7: options, cluster


OPTIONS = [
    (["--rerun", "0", "--workers", "2"], "--workers does not apply to --rerun"),
    (
        ["--rerun", "0", "--scheduler", "tcp://127.0.0.1:8786"],
        "--scheduler does not apply to --rerun",
    ),
    (["--rerun", "0", "--restart"], "--restart does not apply to --rerun"),
    (["--insecure"], "--insecure applies to --scheduler only"),
    (["--wait", "3"], "--wait applies to --scheduler only"),
    (["--workers", "100000"], "--workers 100000: expected an integer from 1 to"),
    (["--workers", "0"], "--workers 0: expected an integer from 1 to"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "drop one of them"),
    (["--scheduler", "inproc://x"], "protocol 'inproc' is not supported"),
    (["--scheduler", "ucx://127.0.0.1:1"], "protocol 'ucx' is not supported"),
    (["--scheduler", "tcp://192.0.2.7:8786"], "--insecure"),
]


@pytest.mark.parametrize(("extra", "message"), OPTIONS)
def test_options_that_would_be_ignored_are_refused(extra, message, spec_file, tmp_path, capsys):
    line = _one_line_error(*_cli(capsys, str(spec_file), "--out", str(tmp_path / "o"), *extra)[::2])
    assert message in line
    assert not (tmp_path / "o").exists()


def test_an_unreachable_scheduler_is_a_bounded_wait(spec_file, tmp_path, capsys):
    t0 = time.monotonic()
    status, _, err = _cli(
        capsys,
        str(spec_file),
        "--out",
        str(tmp_path / "o"),
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--wait",
        "2",
    )
    assert status == 2 and time.monotonic() - t0 < 60
    assert "connecting to the Dask scheduler at tcp://127.0.0.1:9 (waiting up to 2 s)" in err
    assert "no scheduler answered within 2 s" in err.strip().splitlines()[-1]


def test_a_scheduler_without_workers_is_a_bounded_wait(spec_file, tmp_path, capsys):
    proc, address = _scheduler(tmp_path)
    try:
        t0 = time.monotonic()
        status, _, err = _cli(
            capsys,
            str(spec_file),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            address,
            "--wait",
            "3",
        )
        assert status == 2 and time.monotonic() - t0 < 60, err
        assert f"waiting up to 3 s for a worker to join {address}" in err
        assert "has no workers (none joined in 3 s)" in err.strip().splitlines()[-1]
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def test_the_local_cluster_serves_no_dashboard():
    """Dask always starts the scheduler's HTTP server: here on a free loopback port (a
    taken 8787 costs nothing) and serving no page at all."""
    import urllib.error
    import urllib.request

    with cp.dask_client(workers=1) as client:
        info = client.scheduler_info()
        port = info.get("services", {}).get("dashboard")
        assert port != 8787
        for page in ("status", "info/main/workers.html", "metrics", "health"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(f"http://127.0.0.1:{port}/{page}", timeout=10)
        assert all(w["host"] == "127.0.0.1" for w in info["workers"].values())
        assert info["address"].startswith("tls://127.0.0.1:")  # its own certificates


# ------------------------------------------------------------------ item 3: resume


def _copy(done: Path, tmp_path: Path) -> Path:
    out = tmp_path / "camp"
    shutil.copytree(done, out)
    return out


def test_a_changed_campaign_is_refused_saying_what_changed(done, tmp_path, capsys):
    out = _copy(done, tmp_path)
    p = tmp_path / "spec.toml"
    p.write_text(TINY.replace("seed = 3", "seed = 4"))
    line = _one_line_error(*_cli(capsys, str(p), "--out", str(out))[::2])
    assert "holds a different campaign (seed: 3 there, 4 now)" in line and "--restart" in line
    p.write_text(TINY.replace("Gamma_w = 2.0", "Gamma_w = 0.3"))
    line = _one_line_error(*_cli(capsys, str(p), "--out", str(out))[::2])
    assert "actuators.limits.Gamma_w: 2.0 there, 0.3 now" in line


def test_a_changed_robot_firmware_or_version_is_another_campaign(tmp_path, monkeypatch):
    from unicyclist.params import dumps, preset

    (tmp_path / "robot.toml").write_text(dumps(preset("thesis")))
    fw = tmp_path / "fw"
    fw.mkdir()
    (fw / "manifest.json").write_text("{}")
    (fw / "unicyclist_controller.c").write_text("/* limit 3.3 */")
    text = TINY.replace('controller = "fixed"', 'controller = "c:fw"') + "\n"
    text = text.replace("[campaign]", '[campaign]\nparams = "robot.toml"')
    store = cp.CampaignStore(tmp_path / "camp")
    with store.writer():
        store.check_identity(loads_campaign(text, base=tmp_path))

    def refused(match: str) -> None:
        with pytest.raises(CampaignError, match=match), store.writer():
            store.check_identity(loads_campaign(text, base=tmp_path))

    (fw / "unicyclist_controller.c").write_text("/* limit 0.3 */")  # re-exported
    refused("the firmware files changed")
    (fw / "unicyclist_controller.c").write_text("/* limit 3.3 */")
    (tmp_path / "robot.toml").write_text(
        dumps(preset("thesis").replace(m_t=1.1 * preset("thesis").m_t))
    )
    refused(r"params\.m_t: .* there, .* now")
    (tmp_path / "robot.toml").write_text(dumps(preset("thesis")))
    monkeypatch.setattr("unicyclist.__version__", "99.0")
    refused("unicyclist version: '.*' there, '99.0' now")


def test_stray_duplicated_and_corrupt_parts_are_named_and_recomputed(done, tmp_path, capsys):
    out = _copy(done, tmp_path)
    ref = cp.CampaignStore(done).read()
    parts = out / "runs.parquet"
    shutil.copy(parts / "part-000001.parquet", parts / "part-000001 (copy).parquet")  # stray
    shutil.copy(parts / "part-000001.parquet", parts / "part-000099.parquet")  # past the end
    shutil.copy(parts / "part-000001.parquet", parts / "part-000000.parquet")  # duplicated
    # the dataset read as it lies never counts a run twice
    with pytest.raises(CampaignError, match="holds some runs twice"):
        cp.CampaignStore(out).read()
    (parts / "part-000002.parquet").write_bytes(b"PAR1 not a parquet file")  # corrupt
    res = cp.run_campaign(loads_campaign(TINY), out, inline=True, progress=False)
    err = capsys.readouterr().err
    assert "part-000000.parquet does not hold exactly runs 0..1: recomputing chunk 0" in err
    assert "part-000002.parquet cannot be read" in err and "recomputing chunk 2" in err
    assert "part-000001 (copy).parquet" in err and "part-000099.parquet" in err
    assert sorted(res.recomputed) == [0, 2] and res.ran_chunks == 2
    assert res.summary["runs_committed"] == 6 and sum(res.summary["failure_causes"].values()) == 6
    pd.testing.assert_frame_equal(cp.CampaignStore(out).read(), ref, check_exact=True)


def test_restart_discards_the_other_campaigns_runs(done, tmp_path):
    out = _copy(done, tmp_path)
    other = loads_campaign(TINY.replace("runs = 6", "runs = 4"))
    with pytest.raises(CampaignError, match="runs: 6 there, 4 now"):
        cp.run_campaign(other, out, inline=True, progress=False)
    res = cp.run_campaign(other, out, inline=True, progress=False, restart=True)
    assert res.ran_chunks == 2 and res.summary["runs_committed"] == 4
    assert sorted(p.name for p in (out / "runs.parquet").iterdir()) == [
        "part-000000.parquet",
        "part-000001.parquet",
    ]


def test_one_translation_of_a_run(done):
    """``spec.run(i)`` is what the batch recorded and what the rerun rides."""
    spec = loads_campaign(TINY)
    df = cp.CampaignStore(done).read()
    for i in (0, 5):
        r = spec.run(i)
        assert r.seed == df.loc[i, "seed"] and r.values["wheel_speed"] == df.loc[i, "wheel_speed"]
        assert r.conditions.wheel_speed == r.values["wheel_speed"] and r.kinematic == 0.0
        res = cp.rerun(spec, i)
        assert res.summary["max_abs_roll"] == pytest.approx(df.loc[i, "max_abs_roll"], rel=1e-9)
        assert math.isclose(res.metadata["ride"]["roll0_deg"], r.values["roll0_deg"])


# ------------------------------------------------------------------ the command end to end


@pytest.mark.slow
def test_ctrl_c_exits_130_and_the_campaign_resumes(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        TINY.replace("chunk = 2", "chunk = 1").replace("duration = 1.0", "duration = 30.0")
    )
    out = tmp_path / "camp"
    cmd = [
        sys.executable,
        "-m",
        "unicyclist",
        "campaign",
        str(spec),
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        t0 = time.monotonic()
        while not cp.CampaignStore(out).committed():
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() - t0 < 300, "no chunk committed in time"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, err
    kept = len(list((out / "runs.parquet").glob("part-*.parquet")))
    assert 1 <= kept < 6
    r = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["chunks_skipped"] >= kept and info["runs"] == 6 and info["chunks_recomputed"] == {}


@pytest.mark.slow
def test_a_firmware_that_crashes_its_worker_is_named(tmp_path):
    """A C controller that kills its worker process: one line naming the run that does it
    (found by bisecting its chunk) and the firmware, not a KilledWorker traceback."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.export.compiled import c_compiler
    from unicyclist.export.generate import build_firmware, write_firmware
    from unicyclist.params import preset

    if c_compiler() is None:
        pytest.skip("no C compiler on this machine: the firmware cannot be built")
    write_firmware(build_firmware(preset("thesis"), thesis_spec(), "fixed"), tmp_path / "fw")
    harness = tmp_path / "fw" / "harness.c"
    head = "void uc_host_step(void *state, double t, const double *in, double *out)\n{\n"
    text = harness.read_text()
    assert head in text
    harness.write_text(text.replace(head, head + "    if (t > 0.2) abort();\n"))
    spec = tmp_path / "spec.toml"
    spec.write_text(
        TINY.replace('controller = "fixed"', 'controller = "c:fw"').replace("runs = 6", "runs = 2")
    )
    env = {**_env(), "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "unicyclist",
            "campaign",
            str(spec),
            "--out",
            str(tmp_path / "camp"),
            "--workers",
            "1",
            "--no-progress",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "Traceback" not in r.stderr
    assert "run 0 (chunk 0, runs 0..1)" in last and "--rerun 0" in last, last
    assert str((tmp_path / "fw").resolve()) in last, last


def test_force_writes_beside_a_users_files_and_then_resumes(spec_file, tmp_path):
    """``--force``: the campaign replaces only its own names in the folder (the user's
    other files stay); the folder is then this command's own and resumes without it."""
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("keep me")
    (user / "index.html").write_text("<p>old page</p>")
    cmd = [
        sys.executable,
        "-m",
        "unicyclist",
        "campaign",
        str(spec_file),
        "--out",
        str(user),
        "--workers",
        "1",
        "--no-progress",
    ]
    r = subprocess.run([*cmd, "--force"], env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (user / "notes.txt").read_text() == "keep me"
    assert "Campaign: fixed" in (user / "index.html").read_text()
    r = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["chunks_run"] == 0 and info["runs"] == 6 and info["files_left_out"] == []


def _scheduler(tmp_path: Path) -> tuple[subprocess.Popen, str]:
    sched_file = tmp_path / "scheduler.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dask",
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        ],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    t0 = time.monotonic()
    while not sched_file.exists() or not sched_file.read_text().strip():
        assert time.monotonic() - t0 < 120, "scheduler did not start"
        time.sleep(0.2)
    return proc, json.loads(sched_file.read_text())["address"]


@pytest.mark.slow
def test_a_scheduler_that_loses_its_workers_is_a_bounded_wait(tmp_path):
    sched, address = _scheduler(tmp_path)
    worker = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dask",
            "worker",
            address,
            "--nthreads",
            "1",
            "--host",
            "127.0.0.1",
            "--no-dashboard",
            "--no-nanny",
        ],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    spec = tmp_path / "spec.toml"
    spec.write_text(
        TINY.replace("chunk = 2", "chunk = 1").replace("duration = 1.0", "duration = 20.0")
    )
    out = tmp_path / "camp"
    try:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "unicyclist",
                "campaign",
                str(spec),
                "--out",
                str(out),
                "--scheduler",
                address,
                "--wait",
                "10",
                "--no-progress",
            ],
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        t0 = time.monotonic()
        while not cp.CampaignStore(out).committed():
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() - t0 < 300, "no chunk committed in time"
            time.sleep(0.05)
        os.killpg(worker.pid, signal.SIGKILL)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=120)
        assert time.monotonic() - t0 < 60
    finally:
        for p in (worker, sched):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert proc.returncode == 2, err
    assert "has had no workers for 10 s" in err.strip().splitlines()[-1]
    assert "Traceback" not in err
    assert 1 <= len(cp.CampaignStore(out).committed()) < 6


def test_dask_s_abandoned_gathers_leave_no_traceback_after_the_error():
    """A worker lost mid-gather leaves asyncio tasks that fail with Dask's AllExit when
    collected, often after the campaign's error line (seen in CI): that record is
    dropped, any other is kept."""
    import logging

    from distributed.client import AllExit

    from unicyclist.studies.campaign import cluster

    cluster._quiet_lost_workers()
    cluster._quiet_lost_workers()
    log = logging.getLogger("asyncio")
    assert log.filters.count(cluster._NOISE) == 1

    def record(exc: BaseException) -> logging.LogRecord:
        return log.makeRecord(
            "asyncio",
            logging.ERROR,
            __file__,
            1,
            "Task exception was never retrieved",
            (),
            (type(exc), exc, None),
        )

    assert not cluster._NOISE.filter(record(AllExit()))
    assert cluster._NOISE.filter(record(RuntimeError("real")))
    assert cluster._NOISE.filter(
        log.makeRecord("asyncio", logging.ERROR, __file__, 1, "x", (), None)
    )
