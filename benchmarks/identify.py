"""Speed and accuracy of the grey-box identification on synthetic logs.

Run:  python benchmarks/identify.py [--robots N] [--seed S] [--measured-wheel-inertia REL]
                                   [--excite JSON]

For the thesis's robot and ``N - 1`` random physically valid robots of its size (see
``random_robot``; a drawn robot that the thesis's designs cannot ride through the
excitation is replaced by the next draw, and counted), each ridden through the ``excite``
scenario on the full nonlinear plant (60 s at 100 Hz: 20 s at the design wheel speed,
20 s at twice it, 20 s back, heading turns of 1 rad; chapter 2 sensor noise, stick-slip
friction scaled to the robot; a 20 s validation ride with another seed; ``--excite``
changes the scenario's options), identification on the full model from starting values
off by up to 20 %, from the logs alone. With ``--measured-wheel-inertia REL`` the
wheel's spin inertia ``I2_W`` is also measured on the bench (a pendulum or spin-down
test) with a relative error drawn from a normal law of deviation ``REL`` and given to
the fit as a measurement of that deviation (the logs leave ``I2_W``, and with it the
roll critical speed, the least determined):

- seconds: wall time of identifying the 60 s log of the thesis's robot (compilation
  excluded: a warm-up run comes first);
- max_rel_error_identifiable: the largest relative error, over all robots, of the derived
  quantities marked determined (A.14 coefficients, pitch eigenvalue, roll critical
  speed);
- coverage: share of those quantities whose 95 % interval contains the truth (over
  all robots); coverage_without_systematic: the same with the intervals' random part
  alone (without the predictor-dependence part, see ``identify``);
- fits_failed: fits whose prediction errors stayed well above the sensors' noise;
- also printed per robot: kinematic friction error, stiction error (and whether its
  95 % interval holds the truth), validation prediction error against the true
  parameters', roll critical speed and pitch eigenvalue errors, the intervals that
  missed (error in standard errors) and the fit's notes.

Ends with one JSON line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only cost
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import time

import numpy as np

from unicyclist.params import FIELD_NAMES, Parameters, preset
from unicyclist.studies.identify import identify
from unicyclist.studies.identify.fit import derived_quantities, predict
from unicyclist.studies.identify.synthetic import perturbed, run_experiment


def random_robot(rng: np.random.Generator) -> Parameters:
    """A random physically valid robot of the thesis robot's size: every mass, length and
    body (its three moments together, so that they stay a rigid body's) and both gear
    ratios drawn within +-35 % of the thesis's (the thesis's designs ride it)."""
    p = perturbed(preset("thesis"), rng, 0.35)
    return p.replace(
        r_w=p.r_w * float(rng.uniform(0.8, 1.2)),
        n_w=p.n_w * float(rng.uniform(0.7, 1.3)),
        n_t=p.n_t * float(rng.uniform(0.7, 1.3)),
    )


def one(robot: Parameters, seed: int, wheel_inertia_rel: float = 0.0,
        options: dict | None = None) -> dict:  # fmt: skip
    exp = run_experiment(robot, seed, plant="full", options=options)
    if exp.fell:
        return {"skipped": "fell during the excitation"}
    rng = np.random.default_rng(seed)
    start = perturbed(robot, rng)
    measured = None
    if wheel_inertia_rel > 0:
        i2w = robot.I2_W * (1.0 + wheel_inertia_rel * float(rng.standard_normal()))
        measured = {"I2_W": (i2w, wheel_inertia_rel)}
    t0 = time.perf_counter()
    res = identify([exp.fit], start, friction={"kinematic": exp.kinematic * 1.3}, model="full",
                   measured=measured)  # fmt: skip
    secs = time.perf_counter() - t0
    truth = derived_quantities(robot.to_dict(), res.wheel_speed)
    errs, hits, zs, hits_random = [], [], [], []
    missed = {}
    for k, q in res.quantities.items():
        if not q.determined or not math.isfinite(truth[k]) or truth[k] == 0:
            continue
        errs.append(abs(q.value - truth[k]) / abs(truth[k]))
        lo, hi = q.interval
        hits.append(lo <= truth[k] <= hi)
        zs.append(abs(q.value - truth[k]) / q.stderr / q.quantile)
        random_se = math.sqrt(max(q.stderr**2 - q.systematic**2, 0.0))
        hits_random.append(abs(q.value - truth[k]) <= q.quantile * random_se)
        if not hits[-1]:
            missed[k] = round((q.value - truth[k]) / q.stderr, 2)  # error in s.e.
    fk = res.friction["kinematic"]
    pv = predict(res.values, fk, exp.validation, model="full")
    truth_values = {k: getattr(robot, k) for k in FIELD_NAMES}
    pt = predict(truth_values, exp.kinematic, exp.validation, model="full")

    def rel(name: str) -> float:
        return abs(res.quantities[name].value - truth[name]) / abs(truth[name])

    return {
        "seconds": secs,
        "max_rel_error": max(errs) if errs else math.nan,
        "hits": int(sum(hits)),
        "n": len(hits),
        "hits_random_only": int(sum(hits_random)),
        "failed": res.failed,
        "innovation_rms": res.innovation_rms,
        "missed": missed,
        "error_over_half_width": sorted(round(z, 2) for z in zs),
        "notes": res.notes,
        "kinematic_rel_error": abs(fk - exp.kinematic) / exp.kinematic,
        "stiction_rel_error": abs(res.friction["stiction"] - exp.stiction) / exp.stiction,
        "stiction_in_interval": bool(
            res.stiction is not None
            and abs(res.stiction[0] - exp.stiction) <= 1.96 * res.stiction[1]
        ),
        "stiction_rel_stderr": (res.stiction[1] / exp.stiction) if res.stiction else math.nan,
        "validation_ratio": pv.ahead_rms / pt.ahead_rms,
        "validation_one_step_ratio": pv.one_step_rms / pt.one_step_rms,
        "roll_critical_speed_rel_error": rel("roll_critical_speed"),
        "roll_critical_speed_in_interval": bool(
            res.quantities["roll_critical_speed"].interval[0]
            <= truth["roll_critical_speed"]
            <= res.quantities["roll_critical_speed"].interval[1]
        ),
        "roll_critical_speed_rel_stderr": res.quantities["roll_critical_speed"].stderr
        / abs(res.quantities["roll_critical_speed"].value),
        "I2_W_rel_error": abs(res.values["I2_W"] - robot.I2_W) / robot.I2_W,
        "pitch_eigenvalue_rel_error": rel("pitch_eigenvalue"),
        "fitted": list(res.fitted),
        "physical": res.params is not None,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--measured-wheel-inertia", type=float, default=0.0, metavar="REL",
                    help="relative error of the bench measurement of I2_W given to the fit "
                    "(0: none, the logs alone)")  # fmt: skip
    ap.add_argument(
        "--excite",
        default=None,
        metavar="JSON",
        help="options of the excite scenario, e.g. '{\"turn\": 1.0}'",
    )
    a = ap.parse_args()
    options = json.loads(a.excite) if a.excite else None
    rng = np.random.default_rng(a.seed)
    # warm-up: compile the predictor and the simulator
    exp = run_experiment(preset("thesis"), 99, duration=5.0, validation_duration=2.0,
                         plant="full")  # fmt: skip
    identify([exp.fit], preset("thesis"), max_evaluations=1, model="full")
    rows = []
    fell = 0
    i = 0
    while len(rows) < a.robots and fell <= 3 * a.robots:
        rb = preset("thesis") if i == 0 else random_robot(rng)
        r = one(rb, a.seed * 100 + i, a.measured_wheel_inertia, options)
        print(json.dumps({"robot": i, **r}), flush=True)
        i += 1
        if "skipped" in r:
            fell += 1
            continue
        rows.append(r)
    ok = [r for r in rows if "skipped" not in r]
    hits = sum(r["hits"] for r in ok)
    n = sum(r["n"] for r in ok)
    print(
        json.dumps(
            {
                "seconds": ok[0]["seconds"] if ok else math.nan,
                "max_seconds": max(r["seconds"] for r in ok),
                "max_rel_error_identifiable": max(r["max_rel_error"] for r in ok),
                "coverage": hits / n if n else math.nan,
                "coverage_without_systematic": sum(r["hits_random_only"] for r in ok) / n
                if n
                else math.nan,
                "fits_failed": sum(r["failed"] for r in ok),
                "robots": len(ok),
                "robots_that_fell": fell,
                "intervals": n,
                "max_kinematic_rel_error": max(r["kinematic_rel_error"] for r in ok),
                "max_stiction_rel_error": max(r["stiction_rel_error"] for r in ok),
                "stiction_coverage": sum(r["stiction_in_interval"] for r in ok) / len(ok),
                "max_validation_ratio": max(r["validation_ratio"] for r in ok),
                "max_roll_critical_speed_rel_error": max(
                    r["roll_critical_speed_rel_error"] for r in ok
                ),
                "roll_critical_speed_coverage": sum(
                    r["roll_critical_speed_in_interval"] for r in ok
                )
                / len(ok),
                "measured_wheel_inertia": a.measured_wheel_inertia,
                "max_pitch_eigenvalue_rel_error": max(r["pitch_eigenvalue_rel_error"] for r in ok),
            }
        )
    )


if __name__ == "__main__":
    main()
