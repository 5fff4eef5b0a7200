"""Monte Carlo campaigns: spec checking, exact and resumable datasets, worker loss, a real
distributed run, the report."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from unicyclist.studies import campaign as cp
from unicyclist.studies.campaign_spec import CampaignError, loads_campaign

SPEC = """
[campaign]
controller = "scheduled"
runs = 24
seed = 7
duration = 4.0
chunk = 4
actuators = { preset = "thesis", limits = { Gamma_w = 2.0, Gamma_t = 2.0 } }
[vary]
wheel_speed = { uniform = [1.0, 10.0] }
friction = { uniform = [0.0, 1.0] }
roll0_deg = { uniform = [-3.0, 3.0] }
"params.m_t" = { relative = 0.05 }
[success]
settle_time = 1.5
"""


def _env() -> dict[str, str]:
    src = str(Path(cp.__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _cli(*args: str, timeout: float = 600, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", "campaign", *args, "--no-progress"],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=_env(),
        **kw,
    )


def _dataset(out: Path) -> pd.DataFrame:
    return cp.CampaignStore(out).read()


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("spec")
    p = d / "spec.toml"
    p.write_text(SPEC)
    return p


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory) -> Path:
    """The campaign run at once on one local worker."""
    out = tmp_path_factory.mktemp("ref") / "camp"
    r = _cli(str(spec_file), "--out", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out


# ------------------------------------------------------------------ bad specs


BAD = [
    (
        '[campaign]\ncontroler = "fixed"\n',
        "unknown key campaign.'controler' (did you mean 'controller'?)",
    ),
    ("[vary]\nwheel_sped = { uniform = [1.0, 2.0] }\n", "did you mean 'wheel_speed'?"),
    ("[vary]\nwheel_speed = { uniform = [5.0, 2.0] }\n", "lo 5.0 > hi 2.0"),
    ("[vary]\nroll0_deg = { normal = [0.0, -1.0] }\n", "standard deviation -1.0 is negative"),
    ('[vary]\n"params.m_t" = { relative = -0.1 }\n', "expected a spread >= 0"),
    ('[vary]\n"params.m_x" = { relative = 0.1 }\n', "unknown key vary.'params.m_x'"),
    ("[vary]\nfriction = { gaussian = [1.0, 0.1] }\n", "unknown key vary.friction.'gaussian'"),
    (
        '[campaign]\ncontroller = "scheduld"\n',
        "unknown riding controller 'scheduld' (did you mean 'scheduled'?)",
    ),
    (
        '[campaign]\nscenario = "fig-3.6.7"\n',
        "campaigns run 'ride', 'station-keeping', 'stop-and-hold' and 'mission'",
    ),
    ('[campaign]\nscenario = "nope"\n', "'nope' (no such scenario)"),
    ("[campaign]\nruns = 0\n", "campaign.runs = 0: expected an integer >= 1"),
    ("[campaign]\nduration = 2.0\n", "above success.settle_time"),
    ('[campaign]\nparams = "robot.toml"\n', "neither a preset"),
    ('[campaign]\nsensors = "noisy"\n', "unknown key campaign.sensors = 'noisy'"),
    ("[success]\nheading_eror = 0.1\n", "did you mean 'heading_error'?"),
    ("[vary]\nstiction_ratio = { values = [0.5] }\n", "stiction ratios must be >= 1"),
    ("[campaign\n", "not a valid TOML file"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_specs_are_one_line_errors(text, message, tmp_path):
    with pytest.raises(CampaignError) as exc:
        loads_campaign(text, source="s.toml", base=tmp_path)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_bad_spec_on_the_command_line_exits_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(BAD[2][0])
    r = _cli(str(p), "--out", str(tmp_path / "o"), timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "lo 5.0 > hi 2.0" in lines[0] and "Traceback" not in r.stderr


def test_a_folder_holding_another_campaign_is_refused(tmp_path, spec_file):
    out = tmp_path / "camp"
    with cp.CampaignStore(out).writer() as store:
        store.check_identity(loads_campaign(SPEC))
    other = tmp_path / "other.toml"
    other.write_text(SPEC.replace("seed = 7", "seed = 8"))
    r = _cli(str(other), "--out", str(out), timeout=120)
    assert r.returncode == 2
    assert "holds a different campaign (seed: 7 there, 8 now)" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_off_machine_scheduler_needs_tls_or_insecure(tmp_path, spec_file):
    with pytest.raises(CampaignError, match="off this machine"):
        cp.check_scheduler("tcp://192.0.2.7:8786", insecure=False)
    cp.check_scheduler("tcp://192.0.2.7:8786", insecure=True)  # explicit opt-out
    cp.check_scheduler("tcp://127.0.0.1:8786", insecure=False)
    cp.check_scheduler("tcp://localhost:8786", insecure=False)
    r = _cli(
        str(spec_file),
        "--out",
        str(tmp_path / "o"),
        "--scheduler",
        "tcp://192.0.2.7:8786",
        timeout=120,
    )
    assert r.returncode == 2 and "--insecure" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_example_spec_is_valid(tmp_path):
    r = _cli("--example", timeout=120)
    assert r.returncode == 0
    spec = loads_campaign(r.stdout, base=tmp_path)
    assert spec.controller == "robust" and "params.m_t" in spec.vary
    assert spec.actuators.limits == {"Gamma_w": 2.0, "Gamma_t": 2.0}


# ------------------------------------------------------------------ exactness


def test_runs_depend_on_seed_and_run_id_alone():
    """A run gives the same row whichever chunk it is computed in (no Dask here)."""
    spec = loads_campaign(SPEC)
    cfg = spec.task_config()
    a = pd.DataFrame(cp.run_chunk(cfg, 0, 6))
    b = pd.DataFrame(cp.run_chunk(cfg, 3, 6))
    pd.testing.assert_frame_equal(a.iloc[3:].reset_index(drop=True), b, check_exact=True)
    assert spec.draw(4) == spec.draw(4)
    assert spec.draw(4) != spec.draw(5)
    # Wilson interval: closed form for 0 of n is [0, z^2 / (n + z^2)]
    z = 1.959963984540054
    assert cp.wilson(0, 10) == (0.0, pytest.approx(z * z / (10 + z * z)))
    lo, hi = cp.wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)


def test_campaign_outputs(reference):
    df = _dataset(reference)
    assert list(df["run_id"]) == list(range(24))
    assert set(df["outcome"]) <= set(cp.OUTCOMES)
    for col in ("seed", "wheel_speed", "friction", "roll0_deg", "params.m_t", *cp.ROW_FIELDS):
        assert col in df.columns
    fell = df["outcome"].isin(["fall_roll", "fall_pitch"])
    assert df.loc[fell, "t_fall"].notna().all() and df.loc[~fell, "t_fall"].isna().all()
    assert (
        df.loc[fell, "max_abs_roll"].combine(df.loc[fell, "max_abs_pitch"], max) > np.radians(44.9)
    ).all()
    s = json.loads((reference / "summary.json").read_text())
    assert s["complete"] and s["runs_committed"] == 24
    assert sum(s["failure_causes"].values()) == 24
    assert s["success"]["ok"] == int((df["outcome"] == "ok").sum())
    lo, hi = s["success"]["wilson95"]
    assert lo <= s["success"]["rate"] <= hi
    for name, bands in s["bands"].items():
        assert sum(b["runs"] for b in bands) == 24, name
    page = (reference / "index.html").read_text()
    assert page.count("data:image/png;base64,") == 6  # 4 varied quantities: 6 maps
    assert "--rerun" in page
    # resuming a complete campaign runs nothing and changes nothing
    r = _cli(str(reference / "spec.toml"), "--out", str(reference), timeout=120)
    assert r.returncode == 0 and json.loads(r.stdout)["chunks_run"] == 0
    pd.testing.assert_frame_equal(_dataset(reference), df, check_exact=True)


def test_inline_run_gives_the_dask_rows(reference, tmp_path):
    """The report runs campaigns in-process: the same dataset as on Dask workers.

    Fresh worker processes agree bit for bit (the resume, worker-loss and cluster tests
    compare exactly). An in-process run shares the test process with whatever ran before
    it: after the station-keeping tests have driven the compiled engine one sample at a
    time in the same process, some rows differ in the last bit (1e-16 relative), so here
    the comparison allows a few units in the last place."""
    spec = loads_campaign((reference / "spec.toml").read_text())
    cp.run_campaign(spec, tmp_path / "inline", inline=True, progress=False)
    pd.testing.assert_frame_equal(
        _dataset(tmp_path / "inline"), _dataset(reference), check_exact=False, rtol=1e-12, atol=0.0
    )


def test_rerun_reproduces_a_recorded_run(reference):
    df = _dataset(reference)
    i = int(df.sort_values("t_fall").iloc[0]["run_id"])
    r = _cli(str(reference / "spec.toml"), "--out", str(reference), "--rerun", str(i))
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["outcome"] == df.loc[i, "outcome"]
    assert (reference / f"rerun-{i}" / "data.nc").exists()
    spec = loads_campaign((reference / "spec.toml").read_text())
    res = cp.rerun(spec, i)
    for f, col in (("max_abs_roll", "max_abs_roll"), ("settled_speed_error", "speed_error")):
        assert res.summary[f] == pytest.approx(df.loc[i, col], rel=1e-9, nan_ok=True)


# ------------------------------------------------------------------ kills and clusters


def _wait_for_parts(
    out: Path, n: int, proc: subprocess.Popen, limit: float = 300, poll: float = 0.2
) -> None:
    t0 = time.monotonic()
    while len(cp.CampaignStore(out).committed()) < n:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() - t0 < limit, "no chunk committed in time"
        time.sleep(poll)


def _popen(spec_file: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "unicyclist",
            "campaign",
            str(spec_file),
            "--out",
            str(out),
            "--no-progress",
            *extra,
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


@pytest.fixture(scope="module")
def long_spec_file(tmp_path_factory) -> Path:
    """Chunks of one run of 40 s: long enough that the workers are still busy when the
    first chunk is committed, even on a quiet machine."""
    p = tmp_path_factory.mktemp("long") / "spec.toml"
    p.write_text(
        SPEC.replace("chunk = 4", "chunk = 1").replace("duration = 4.0", "duration = 40.0")
    )
    return p


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory) -> Path:
    """The long campaign in chunks of four, at once on one local worker."""
    d = tmp_path_factory.mktemp("longref")
    (d / "spec.toml").write_text(SPEC.replace("duration = 4.0", "duration = 40.0"))
    out = d / "camp"
    r = _cli(str(d / "spec.toml"), "--out", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow
def test_sigkill_of_the_driver_then_resume_is_exact(long_spec_file, long_reference, tmp_path):
    out = tmp_path / "camp"
    proc = _popen(long_spec_file, out, "--workers", "2")
    try:
        _wait_for_parts(out, 2, proc, poll=0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # driver and its local workers, at once
        proc.communicate()
    assert len(cp.CampaignStore(out).committed()) < 24
    r = _cli(str(long_spec_file), "--out", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["chunks_skipped"] >= 2
    pd.testing.assert_frame_equal(_dataset(out), _dataset(long_reference), check_exact=True)


@pytest.mark.slow
def test_a_worker_killed_mid_run_costs_nothing(long_spec_file, long_reference, tmp_path):
    import psutil

    out = tmp_path / "camp"
    proc = _popen(long_spec_file, out, "--workers", "2")
    try:
        _wait_for_parts(out, 1, proc, poll=0.02)
        # a worker process: named "dask worker" where setproctitle is installed, else a
        # multiprocessing child of a nanny
        workers = [
            c
            for c in psutil.Process(proc.pid).children(recursive=True)
            if any(k in " ".join(c.cmdline()) for k in ("dask worker", "spawn_main"))
        ]
        assert workers, "no local worker process found"
        workers[0].kill()
        _stdout, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, stderr
    df = _dataset(out)
    assert df["run_id"].is_unique and len(df) == 24
    pd.testing.assert_frame_equal(df, _dataset(long_reference), check_exact=True)


@pytest.mark.slow
def test_distributed_run_matches_local(spec_file, reference, tmp_path):
    sched_file = tmp_path / "scheduler.json"
    env = _env()
    procs = [
        subprocess.Popen(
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
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    ]
    try:
        t0 = time.monotonic()
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert time.monotonic() - t0 < 120, "scheduler did not start"
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(
                subprocess.Popen(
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
                        "--nworkers",
                        "1",
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
        out = tmp_path / "camp"
        r = _cli(str(spec_file), "--out", str(out), "--scheduler", address)
        assert r.returncode == 0, r.stderr
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    pd.testing.assert_frame_equal(_dataset(out), _dataset(reference), check_exact=True)


def test_firmware_rides_a_campaign(tmp_path):
    """``controller = "c:DIR"``: the compiled C firmware is what the campaign judges; the
    C translation of the fixed-gain LQG gives the Python controller's rows (within 1e-9)."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.export.compiled import c_compiler
    from unicyclist.export.generate import build_firmware, write_firmware
    from unicyclist.params import preset

    if c_compiler() is None:
        pytest.skip("no C compiler on this machine: the firmware cannot be built")
    # no clipping in the firmware (by default it clips at the motors' peak torques): the
    # plant limits the torques, for the C and the Python controller alike
    fw = build_firmware(
        preset("thesis"), thesis_spec(), "fixed", torque_limits=(math.inf, math.inf)
    )
    write_firmware(fw, tmp_path / "fw")
    small = SPEC.replace("runs = 24", "runs = 6").replace(
        '"params.m_t" = { relative = 0.05 }\n', ""
    )
    (tmp_path / "c.toml").write_text(
        small.replace('controller = "scheduled"', 'controller = "c:fw"')
    )
    c_spec = loads_campaign((tmp_path / "c.toml").read_text(), base=tmp_path)
    assert c_spec.controller == "c:" + str((tmp_path / "fw").resolve())
    py_spec = loads_campaign(small.replace('controller = "scheduled"', 'controller = "fixed"'))
    cp.run_campaign(c_spec, tmp_path / "c", inline=True, progress=False)
    cp.run_campaign(py_spec, tmp_path / "py", inline=True, progress=False)
    pd.testing.assert_frame_equal(
        _dataset(tmp_path / "c"),
        _dataset(tmp_path / "py"),
        check_exact=False,
        rtol=1e-9,
        atol=1e-12,
    )
    with pytest.raises(CampaignError, match="not a firmware folder"):
        loads_campaign(
            small.replace('controller = "scheduled"', 'controller = "c:nowhere"'), base=tmp_path
        )


def test_draws_of_no_physical_robot_are_counted_apart_not_as_failures(tmp_path):
    """A turntable inertia drawn above the sum of the other two describes no body: such a
    run is ``invalid``, not ridden, and the success rate is over the runs ridden (it was
    over all of them, so that a wide parameter draw read as a poor controller)."""
    text = SPEC.replace(
        '"params.m_t" = { relative = 0.05 }', '"params.I3_T" = { uniform = [0.45, 0.75] }'
    )
    text = text.replace("runs = 24", "runs = 12").replace("duration = 4.0", "duration = 2.0")
    spec = loads_campaign(text)
    res = cp.run_campaign(spec, tmp_path / "c", inline=True, progress=False)
    df = cp.CampaignStore(tmp_path / "c").read()
    bad = int((df["outcome"] == "invalid").sum())
    assert 0 < bad < len(df)  # the range straddles I1_T + I2_T = 0.6
    assert (df.loc[df["outcome"] == "invalid", "params.I3_T"] > 0.6).all()
    s = res.summary
    assert s["runs_invalid"] == bad == s["failure_causes"]["invalid"]
    assert s["success"]["runs"] == len(df) - bad
    assert s["success"]["ok"] == int((df["outcome"] == "ok").sum())
    assert sum(b["runs"] for b in s["bands"]["wheel_speed"]) == len(df) - bad
    page = (tmp_path / "c" / "index.html").read_text()
    assert f"{bad} drew no physical robot and were not ridden" in page
