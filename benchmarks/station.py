"""Station keeping on the full plant: success rate, drift and MPC solve time per sample.

Runs seeded ``station-keeping`` rides (and optionally ``stop-and-hold`` rides) of
:mod:`unicyclist.sim.scenarios.station` with the real-time MPC, one after the other, and
ends with one line of JSON::

    {"hold_success": ..., "max_drift_m": ..., "solve_ms_per_sample": ..., ...}

``hold_success`` is the fraction of station-keeping runs without a fall and with the
contact point within 0.5 m of its start; ``max_drift_m`` the largest drift over those
runs; ``solve_ms_per_sample`` the median wall time of one MPC step (the first,
converged, solve of each run excluded; it is reported apart). Each run also prints one
JSON line as it ends. A 60 s run takes minutes in Python; use ``--runs`` and
``--duration`` to bound it, e.g.::

    nice -n 10 python benchmarks/station.py --runs 10 --duration 60 --stop-runs 3

The MPC's linearisation and the filter's step are compiled to C (cached after the first
run, about a minute); ``--interpreted`` measures CasADi's virtual machine instead.
``wall_s_per_run`` is the wall time of one station-keeping run (its whole Python loop:
plant, filter, MPC); ``machine_load_1min`` the load average when the benchmark ended, to
read the times against.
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
    a = ap.parse_args()
    setup = station_setup(preset("thesis"))
    w = dict(MPCSettings().state_weights, x=a.position_weight, y=a.position_weight)
    mpc = MPCSettings(compiled=not a.interpreted, state_weights=w)
    for deg in [float(v) for v in a.recovery.split(",") if v]:
        print(json.dumps(recovery(setup, deg)), flush=True)
    outs = []
    walls: list[float] = []
    t0 = time.perf_counter()
    for s in range(a.first_seed, a.first_seed + a.runs):
        t1 = time.perf_counter()
        o = station_keeping(setup, s, duration=a.duration, method=a.method, mpc=mpc)
        outs.append(o)
        walls.append(time.perf_counter() - t1)
        if a.figures and len(outs) == 1:
            plot_station_run(
                o, Path(a.figures) / "station-keeping.png", f"Station keeping, seed {s}"
            )
        print(json.dumps({"scenario": "station-keeping", "seed": s, **o.to_dict(),
                          "wall_s": time.perf_counter() - t1}), flush=True)  # fmt: skip
    stops = []
    for s in range(a.first_seed, a.first_seed + a.stop_runs):
        t1 = time.perf_counter()
        o = stop_and_hold(setup, s, method=a.method, mpc=mpc)
        stops.append(o)
        if a.figures and len(stops) == 1:
            plot_station_run(o, Path(a.figures) / "stop-and-hold.png", f"Stop and hold, seed {s}")
        print(json.dumps({"scenario": "stop-and-hold", "seed": s, **o.to_dict(),
                          "wall_s": time.perf_counter() - t1}), flush=True)  # fmt: skip
    med = [o.solve_ms_median for o in outs + stops]
    iters = [float(np.mean(o.run.info["iterations"][1:])) for o in outs + stops
             if len(o.run.info.get("iterations", [])) > 1]  # fmt: skip
    p95 = [o.solve_ms_p95 for o in outs + stops]
    print(
        json.dumps(
            {
                "hold_success": float(np.mean([o.success for o in outs])) if outs else None,
                "max_drift_m": float(max(o.max_drift for o in outs)) if outs else None,
                "solve_ms_per_sample": float(np.median(med)) if med else None,
                "solve_ms_p95": float(np.max(p95)) if p95 else None,
                "runs": len(outs),
                "duration_s": a.duration,
                "mean_hold_time_s": float(np.mean([o.hold_time for o in outs])) if outs else None,
                "stop_and_hold_success": float(np.mean([o.success for o in stops]))
                if stops
                else None,
                "stop_runs": len(stops),
                "method": a.method,
                "compiled": not a.interpreted,
                "hold_successes": int(sum(o.success for o in outs)),
                "hold_success_95ci": list(wilson(int(sum(o.success for o in outs)), len(outs)))
                if outs
                else None,
                "falls": int(sum(o.fell for o in outs)),
                "median_drift_m": float(np.median([o.max_drift for o in outs])) if outs else None,
                "stop_successes": int(sum(o.success for o in stops)),
                "mean_iterations_per_call": float(np.mean(iters)) if iters else None,
                "wall_s_per_run": float(np.mean(walls)) if walls else None,
                "position_weight": a.position_weight,
                "mpc_interval_s": 0.05,
                "machine_load_1min": os.getloadavg()[0],
                "wall_s": time.perf_counter() - t0,
            }
        )
    )


if __name__ == "__main__":
    main()
