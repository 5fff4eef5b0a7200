"""E1 and E2 success of the robust controller on the thesis robot with design choices changed.

A quick way to measure a variant of the controller before a full ``benchmarks/robust.py``
run: the thesis robot's ``design --auto`` design, its choices overridden from a JSON
object (any :class:`unicyclist.design.auto.AutoChoices` field), rides the same seeded
envelope rides (:mod:`unicyclist.sim.rides`: full nonlinear plant, chapter 2 sensor noise,
2.2.1 motor lags, peak torques, the chapter 2 motors' assumed top speeds enforced; with
``--no-top-speed`` the same motors without them). E2 is also broken down by friction (N m:
0-2, 2-4, 4-6, 6-8, 8-10) and at wheel speeds below 2 rad/s.

Run ``nice -n 10 python benchmarks/robust_choices.py '{"heading_hop": 0.08}' [--envs
E2,E1] [--runs 400] [--seed 7]``; 400 E2 rides take about 15-40 s on a loaded 2-core
machine. It ends with one line of JSON.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from dataclasses import replace

import numpy as np

from unicyclist.controllers.robust import RobustController
from unicyclist.design.auto import auto_design
from unicyclist.params import motor_preset, preset
from unicyclist.sim.actuators import ACTUATOR_PRESETS
from unicyclist.sim.rides import E1, E2, run_rides, sample_rides


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("choices", nargs="?", default="{}", help="JSON object of choice overrides")
    ap.add_argument("--envs", default="E2", help="comma-separated envelopes (E1, E2)")
    ap.add_argument("--runs", type=int, default=400, help="rides per envelope")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--no-top-speed", action="store_true",
                    help="the same motors without top speeds")  # fmt: skip
    a = ap.parse_args()
    p = preset("thesis")
    motors = motor_preset("thesis")
    if a.no_top_speed:
        motors = replace(motors, wheel_speed_max=math.inf, turntable_speed_max=math.inf)
    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    d = auto_design(p, motors, time_constants=tc, margins=False)
    over = json.loads(a.choices)
    d = replace(d, choices=replace(d.choices, **over))
    out: dict[str, object] = {"choices": over, "runs": a.runs, "seed": a.seed}
    t0 = time.perf_counter()
    for name in a.envs.split(","):
        env = {"E1": E1, "E2": E2}[name]
        rides = sample_rides(p, env, a.runs, a.seed)
        r = run_rides(p, lambda pl: RobustController(d).bind(pl), rides, env, d.motors,
                      sample_period=d.sample_period, top_speeds=not a.no_top_speed)  # fmt: skip
        out[f"{name.lower()}_success"] = r.rate()
        if name == "E2":
            F, W = r.kinematic, r.wheel_speed
            edges = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0 + 1e-9)
            out["e2_by_friction"] = [r.rate((F >= lo) & (F < hi))
                                     for lo, hi in itertools.pairwise(edges)]  # fmt: skip
            out["e2_below_2rad_s"] = r.rate(W < 2.0)
            assert r.status is not None
            out["e2_falls"] = int(np.sum(r.status != 0))
    out["seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
