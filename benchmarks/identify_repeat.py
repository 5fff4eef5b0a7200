"""Variance or bias: one robot of ``identify.py`` identified from many independent logs.

Run:  python benchmarks/identify_repeat.py --seed S --robot I [--repeats N]
                                          [--durations 60,120,240] [--start bench|truth]
                                          [--excite JSON]

Robot ``I`` of ``benchmarks/identify.py --seed S`` (the same draw: 0 is the thesis's
robot) is ridden through the ``excite`` scenario ``N`` times per log length, each with
its own sensor-noise seed, and identified from each log alone, always from the same
start (``bench``: the start ``identify.py`` gives that robot; ``truth``: the true
values). For the roll critical speed and the wheel's spin inertia ``I2_W`` it prints,
per log length, the mean error over the repeats (a bias shows as a mean that stays put
while the repeats' spread shrinks with the log's length), the repeats' spread and the
mean reported standard error (they agree where the intervals are honest).

Ends with one JSON line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import time

import numpy as np
from identify import random_robot  # benchmarks/identify.py

from unicyclist.params import Parameters, preset
from unicyclist.studies.identify import identify
from unicyclist.studies.identify.fit import derived_quantities
from unicyclist.studies.identify.synthetic import perturbed, run_experiment


def robot_of(seed: int, index: int) -> Parameters:
    """Robot ``index`` of ``identify.py --seed seed`` (every draw counted, fallen or not)."""
    rng = np.random.default_rng(seed)
    rb = preset("thesis")
    for _ in range(index):
        rb = random_robot(rng)
    return rb


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--robot", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--durations", default="60,120,240")
    ap.add_argument("--start", choices=("bench", "truth"), default="bench")
    ap.add_argument("--excite", default=None, metavar="JSON")
    a = ap.parse_args()
    options = json.loads(a.excite) if a.excite else None
    robot = robot_of(a.seed, a.robot)
    bench_seed = a.seed * 100 + a.robot
    start = perturbed(robot, np.random.default_rng(bench_seed)) if a.start == "bench" else robot
    out: dict[str, dict[str, float]] = {}
    for dur in (float(s) for s in a.durations.split(",")):
        rows = []
        for j in range(a.repeats):
            noise_seed = bench_seed + 1000 * j
            exp = run_experiment(robot, noise_seed, duration=dur, validation_duration=2.0,
                                 plant="full", options=options)  # fmt: skip
            if exp.fell:
                print(json.dumps({"duration": dur, "noise_seed": noise_seed, "fell": True}))
                continue
            t0 = time.perf_counter()
            res = identify([exp.fit], start, friction={"kinematic": exp.kinematic * 1.3},
                           model="full")  # fmt: skip
            truth = derived_quantities(robot.to_dict(), res.wheel_speed)
            q = res.quantities["roll_critical_speed"]
            e = res.estimates["I2_W"]
            row = {
                "duration": dur, "noise_seed": noise_seed,
                "seconds": round(time.perf_counter() - t0, 1),
                "vc_rel_error": (q.value - truth["roll_critical_speed"])
                / truth["roll_critical_speed"],
                "vc_rel_stderr": q.stderr / abs(q.value),
                "vc_rel_systematic": q.systematic / abs(q.value),
                "I2_W_rel_error": (e.value - robot.I2_W) / robot.I2_W,
                "I2_W_rel_stderr": e.stderr / e.value,
                "innovation_rms": res.innovation_rms,
                "rel_errors": {k: round((res.values[k] - getattr(robot, k))
                                        / getattr(robot, k), 4)
                               for k in res.fitted if k != "kinematic"},
            }  # fmt: skip
            print(json.dumps(row), flush=True)
            rows.append(row)
        if not rows:
            continue
        summary = {}
        for k in ("vc", "I2_W"):
            err = np.array([r[f"{k}_rel_error"] for r in rows])
            se = np.array([r[f"{k}_rel_stderr"] for r in rows])
            summary[f"{k}_mean_error"] = float(err.mean())
            summary[f"{k}_spread"] = float(err.std(ddof=1)) if err.size > 1 else math.nan
            summary[f"{k}_mean_stderr"] = float(se.mean())
        summary["repeats"] = len(rows)
        out[f"{dur:g}"] = summary
        print(json.dumps({"duration": dur, **summary}), flush=True)
    print(json.dumps({"seed": a.seed, "robot": a.robot, "start": a.start, "by_duration": out}))


if __name__ == "__main__":
    main()
