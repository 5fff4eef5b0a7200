"""Station keeping by the desktop MPC on the full plant: success rate, drift and solve time per sample.

Runs seeded ``station-keeping`` rides (and optionally ``stop-and-hold`` rides) of
:mod:`unicyclist.sim.scenarios.station` with the real-time MPC, one after the other, and
ends with one line of JSON::

    {"hold_success": ..., "max_drift_m": ..., "solve_ms_per_sample": ..., ...}

``hold_success`` is the fraction of station-keeping runs without a fall and with the
contact point within 0.5 m of its start; ``max_drift_m`` the largest drift over those
runs; ``solve_ms_per_sample`` the median wall time of one MPC step (the first,
converged, solve of each run excluded; it is reported apart). Each run also prints one
JSON line as it ends. A 60 s run takes tens of seconds of one core; use ``--runs`` and
``--duration`` to bound it, e.g.::

    nice -n 10 python benchmarks/station_nmpc.py --runs 10 --duration 60 --stop-runs 3

The MPC's linearisation and the filter's step are compiled to C (cached after the first
run, about a minute); ``--interpreted`` measures CasADi's virtual machine instead.
``wall_s_per_run`` is the wall time of one station-keeping run (its whole Python loop:
plant, filter, MPC); ``machine_load_1min`` the load average when the benchmark ended, to
read the times against. ``--workers N`` (or ``--scheduler ADDR``) spreads the runs over
a Dask cluster, one run per task; ``--summarise FILE ...`` prints the last line again
from the per-run lines of earlier (or interrupted) benchmarks.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only add hand-offs

import argparse
import json
import time
from pathlib import Path

import numpy as np

from unicyclist.controllers.nmpc import MPCSettings
from unicyclist.params import preset
from unicyclist.sim.scenarios.station import (
    plot_station_run,
    station_keeping,
    station_setup,
    stop_and_hold,
)
from unicyclist.studies.campaign import wilson


def recovery(setup, roll_deg: float) -> dict:
    """One converged MPC problem from rest at ``roll_deg`` of roll: does the optimal
    manoeuvre right the robot within the limits, and with what torques and rates?"""
    import math

    from unicyclist.controllers.nmpc import StationMPC

    m = StationMPC(setup.params, setup.limits, setup.friction.kinematic, MPCSettings(max_iter=300))
    x = np.zeros(12)
    x[4] = math.radians(roll_deg)
    sol = m.solve(x, np.zeros(12))
    X, U = sol.states, sol.inputs
    return {
        "recovery_from_roll_deg": roll_deg,
        "status": sol.status,
        "final_roll_deg": math.degrees(X[-1, 4]),
        "peak_Gamma_w": float(np.abs(U[:, 0]).max()),
        "peak_Gamma_t": float(np.abs(U[:, 1]).max()),
        "limits": [setup.limits["Gamma_w"], setup.limits["Gamma_t"]],
        "peak_wheel_speed": float(np.abs(X[:, 0]).max()),
        "peak_yaw_rate": float(np.abs(X[:, 5]).max()),
        "solve_s": sol.seconds,
    }


def one_run(kind: str, seed: int, duration: float, method: str, compiled: bool,
            position_weight: float, figure: str = "") -> dict:  # fmt: skip
    """One seeded run of ``station-keeping`` or ``stop-and-hold`` as plain data (what a
    Dask worker sends back)."""
    setup = station_setup(preset("thesis"))
    w = dict(MPCSettings().state_weights, x=position_weight, y=position_weight)
    mpc = MPCSettings(compiled=compiled, state_weights=w)
    t1 = time.perf_counter()
    if kind == "station-keeping":
        o = station_keeping(setup, seed, duration=duration, method=method, mpc=mpc)
    else:
        o = stop_and_hold(setup, seed, method=method, mpc=mpc)
    wall = time.perf_counter() - t1
    if figure:
        plot_station_run(o, figure, f"{kind}, seed {seed}")
    it = np.asarray(o.run.info.get("iterations", []))
    return {"scenario": kind, "seed": seed, **o.to_dict(),
            "iterations_per_call": float(it[1:].mean()) if it.size > 1 else None,
            "wall_s": wall}  # fmt: skip


def summarise(rows: list[dict], duration: float | None = None) -> dict:
    """The benchmark's last line from the per-run lines."""
    outs = [r for r in rows if r["scenario"] == "station-keeping"]
    stops = [r for r in rows if r["scenario"] == "stop-and-hold"]
    ok = int(sum(r["success"] for r in outs))
    sok = int(sum(r["success"] for r in stops))
    med = [r["solve_ms_median"] for r in rows]
    p95 = [r["solve_ms_p95"] for r in rows]
    iters = [r["iterations_per_call"] for r in rows if r.get("iterations_per_call")]
    return {
        "hold_success": ok / len(outs) if outs else None,
        "max_drift_m": float(max(r["max_drift"] for r in outs)) if outs else None,
        "solve_ms_per_sample": float(np.median(med)) if med else None,
        "solve_ms_p95": float(np.max(p95)) if p95 else None,
        "runs": len(outs),
        "hold_successes": ok,
        "hold_success_95ci": list(wilson(ok, len(outs))) if outs else None,
        "falls": int(sum(r["fell"] for r in outs)),
        "median_drift_m": float(np.median([r["max_drift"] for r in outs])) if outs else None,
        "duration_s": duration,
        "mean_hold_time_s": float(np.mean([r["hold_time"] for r in outs])) if outs else None,
        "stop_and_hold_success": sok / len(stops) if stops else None,
        "stop_runs": len(stops),
        "stop_successes": sok,
        "stop_success_95ci": list(wilson(sok, len(stops))) if stops else None,
        "max_hold_drift_stop_m": float(max(r["max_drift"] for r in stops)) if stops else None,
        "mean_iterations_per_call": float(np.mean(iters)) if iters else None,
        "wall_s_per_run": float(np.mean([r["wall_s"] for r in outs])) if outs else None,
        "mpc_interval_s": MPCSettings().interval,
        "machine_load_1min": os.getloadavg()[0],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="station-keeping runs (seeds 0..)")
    ap.add_argument("--duration", type=float, default=60.0, help="length of each run, s")
    ap.add_argument("--stop-runs", type=int, default=0, help="stop-and-hold runs")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--method", default="rti", choices=("rti", "ipopt"))
    ap.add_argument(
        "--recovery",
        default="",
        help="comma-separated initial rolls (deg): solve one open-loop problem from rest "
        "for each and print the torques the recovery needs",
    )
    ap.add_argument("--position-weight", type=float, default=1.0, help="MPC weight of x and y")
    ap.add_argument("--interpreted", action="store_true",
                    help="evaluate the MPC's and filter's model in CasADi's virtual machine "
                    "instead of compiling it to C (the default)")  # fmt: skip
    ap.add_argument("--figures", default="", help="folder for a PNG of each scenario's first run")
    ap.add_argument("--workers", type=int, default=0,
                    help="run on a local Dask cluster of this many worker processes "
                    "(default: one after the other in this process)")  # fmt: skip
    ap.add_argument("--scheduler", default="", help="address of a Dask scheduler to run on")
    ap.add_argument("--summarise", nargs="+", metavar="FILE", default=None,
                    help="print the last line from the per-run lines of earlier runs "
                    "(runs nothing)")  # fmt: skip
    a = ap.parse_args()
    if a.summarise:
        by_run: dict[tuple[str, int], dict] = {}  # a seed run twice counts once (the later)
        repeated = 0
        for f in a.summarise:
            for line in Path(f).read_text().splitlines():
                if line.startswith('{"scenario"'):
                    r = json.loads(line)
                    repeated += (r["scenario"], r["seed"]) in by_run
                    by_run[r["scenario"], r["seed"]] = r
        rows = list(by_run.values())
        durations = {r.get("hold_time") for r in rows if not r["fell"]}
        print(json.dumps({**summarise(rows, max(durations) if durations else None),
                          "repeated_runs": repeated, "summarised_from": a.summarise}))  # fmt: skip
        return
    setup = station_setup(preset("thesis"))
    for deg in [float(v) for v in a.recovery.split(",") if v]:
        print(json.dumps(recovery(setup, deg)), flush=True)
    seeds = range(a.first_seed, a.first_seed + a.runs)
    stop_seeds = range(a.first_seed, a.first_seed + a.stop_runs)
    jobs = [("station-keeping", s) for s in seeds] + [("stop-and-hold", s) for s in stop_seeds]
    args = (a.duration, a.method, not a.interpreted, a.position_weight)

    def figure(kind: str, s: int) -> str:
        first = a.first_seed
        return str(Path(a.figures) / f"{kind}.png") if a.figures and s == first else ""

    rows = []
    t0 = time.perf_counter()
    if a.workers or a.scheduler:
        from distributed import as_completed

        from unicyclist.studies.campaign import dask_client

        with dask_client(a.scheduler or None, a.workers or None) as client:
            futs = [client.submit(one_run, k, s, *args, figure(k, s), pure=False)
                    for k, s in jobs]  # fmt: skip
            for f in as_completed(futs):
                rows.append(f.result())
                print(json.dumps(rows[-1]), flush=True)
    else:
        for k, s in jobs:
            rows.append(one_run(k, s, *args, figure(k, s)))
            print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({**summarise(rows, a.duration), "method": a.method,
                      "compiled": not a.interpreted, "position_weight": a.position_weight,
                      "workers": a.workers or None, "wall_s": time.perf_counter() - t0}))  # fmt: skip


if __name__ == "__main__":
    main()
