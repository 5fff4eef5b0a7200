"""Throughput, overhead, parallel efficiency and driver memory of ``unicyclist campaign``.

Run:  python benchmarks/campaign.py [--runs N] [--memory-runs M]

The campaign is the one that measured the thesis controllers first: the scheduled discrete
LQG on the full nonlinear plant, 20 s rides at 0.5-20 rad/s, kinematic yaw friction
0-10 N m with stiction 1.5x, roll and pitch 0-5 deg, chapter 2 sensor noise and motor
lags, 2 N m motor limits, a 0.5 rad heading step at 2 s. Measures

- full_runs_per_s: runs per second of a 2-worker local Dask campaign of N runs (default
  2000, chunks of 100), workers started and warmed beforehand (their numba caches
  loaded), from the first task submitted to the last chunk committed (the summary and
  the report's success maps, written after, are not counted);
- overhead_vs_batch: the 2-worker campaign's time over the in-process batch kernel's on
  the same N runs with 2 numba threads, minus one;
- efficiency_2_workers: 2-worker throughput over twice the 1-worker throughput;
- driver_mib_per_1e5_runs: peak resident memory of the driver process of
  ``unicyclist campaign`` (2 local workers, sampled every 0.1 s) over a campaign of
  M = 100,000 runs (0.2 s rides, so that it finishes in minutes), in MiB; printed beside
  it, the same for M / 10 runs (flat: the rows stream to the store).

Every figure depends on the machine and on what else runs on it: rerun on a quiet
machine to compare with the targets. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from unicyclist.studies import campaign as cp
from unicyclist.studies.campaign import loads_campaign

SPEC = """
[campaign]
controller = "scheduled"
runs = {runs}
seed = 1
duration = {duration}
chunk = {chunk}
sensors = "thesis"
actuators = {{ preset = "thesis", limits = {{ Gamma_w = 2.0, Gamma_t = 2.0 }} }}
[vary]
wheel_speed = {{ uniform = [0.5, 20.0] }}
friction = {{ uniform = [0.0, 10.0] }}
stiction_ratio = {{ values = [1.5] }}
roll0_deg = {{ uniform = [-5.0, 5.0] }}
pitch0_deg = {{ uniform = [-5.0, 5.0] }}
heading_step = {{ values = [0.5] }}
[success]
settle_time = {settle}
"""


def _warm(config: dict) -> int:
    cp.run_chunk(config, 0, 2)
    return os.getpid()


def campaign_seconds(spec, workers: int, tmp: Path) -> float:
    import logging

    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None,
                           silence_logs=logging.CRITICAL)  # fmt: skip
    try:
        with Client(cluster) as client:
            client.run(_warm, spec.task_config())
            out = tmp / f"w{workers}"
            shutil.rmtree(out, ignore_errors=True)
            res = cp.run_campaign(spec, out, client=client, progress=False)
            return res.compute_seconds
    finally:
        cluster.close()


def batch_seconds(spec) -> float:
    cfg = spec.task_config()
    cp.run_chunk(cfg, 0, 4, threads=2)  # warm
    t0 = time.perf_counter()
    for lo in range(0, spec.runs, spec.chunk):
        cp.run_chunk(cfg, lo, min(spec.runs, lo + spec.chunk), threads=2)
    return time.perf_counter() - t0


def driver_peak_mib(runs: int, tmp: Path) -> tuple[float, int]:
    """Peak RSS (MiB) of a ``unicyclist campaign`` driver over ``runs`` short rides."""
    import subprocess

    import psutil

    spec = tmp / f"memory-{runs}.toml"
    spec.write_text(SPEC.format(runs=runs, duration=0.2, chunk=2000, settle=0.1))
    proc = subprocess.Popen(
        [sys.executable, "-m", "unicyclist", "campaign", str(spec), "--out",
         str(tmp / f"memory-{runs}"), "--workers", "2", "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    driver = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        try:
            peak = max(peak, driver.memory_info().rss)
        except psutil.NoSuchProcess:
            break
        time.sleep(0.1)
    if proc.wait() != 0:
        raise SystemExit(f"memory campaign failed with status {proc.returncode}")
    return peak / 2**20, runs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--memory-runs", type=int, default=100_000)
    a = ap.parse_args()
    spec = loads_campaign(SPEC.format(runs=a.runs, duration=20.0, chunk=100, settle=3.0))
    tmp = Path(tempfile.mkdtemp(prefix="bench-campaign-"))
    try:
        t_batch = batch_seconds(spec)
        t1 = campaign_seconds(spec, 1, tmp)
        t2 = campaign_seconds(spec, 2, tmp)
        rss0, _ = driver_peak_mib(a.memory_runs // 10, tmp)
        t0 = time.perf_counter()
        rss, _ = driver_peak_mib(a.memory_runs, tmp)
        t_mem = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"in-process batch (2 threads): {a.runs / t_batch:.1f} runs/s; campaign 1 worker "
          f"{a.runs / t1:.1f} runs/s, 2 workers {a.runs / t2:.1f} runs/s; "
          f"{a.memory_runs} short runs in {t_mem:.1f} s, driver peak RSS {rss:.0f} MiB "
          f"({rss0:.0f} MiB for {a.memory_runs // 10} runs); load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores", file=sys.stderr)  # fmt: skip
    print(json.dumps({
        "full_runs_per_s": round(a.runs / t2, 1),
        "overhead_vs_batch": round(t2 / t_batch - 1.0, 3),
        "efficiency_2_workers": round(t1 / (2 * t2), 3),
        "driver_mib_per_1e5_runs": round(rss, 1),  # peak RSS over a.memory_runs runs
        "memory_runs": a.memory_runs,
        "driver_mib_at_one_tenth": round(rss0, 1),
        "runs": a.runs,
        "batch_runs_per_s": round(a.runs / t_batch, 1),
        "runs_per_s_1_worker": round(a.runs / t1, 1),
        "load_average": round(os.getloadavg()[0], 2),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
