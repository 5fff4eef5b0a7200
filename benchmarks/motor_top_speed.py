"""What the motors' top speeds cost the robust riding controller on the thesis robot.

The same seeded E1 and E2 rides (:mod:`unicyclist.sim.rides`: full nonlinear plant,
chapter 2 sensor noise, 2.2.1 motor lags, peak torque limits, unknown yaw friction) are
run twice with the controller ``design --auto`` makes for the thesis robot: once with
peak torques only, once with each motor also on its DC torque-speed line (top speeds of
:func:`unicyclist.params.motor_preset`, 314 rad/s at each shaft: 3000 rpm, assumed, see
:data:`unicyclist.params.MOTOR_BASIS`). It also reports the largest motor shaft speeds
the unlimited rides reach.

Run ``nice -n 10 python benchmarks/motor_top_speed.py [--runs N] [--seed S]``; it ends
with one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from unicyclist.controllers.robust import RobustController
from unicyclist.design.auto import auto_design
from unicyclist.params import motor_preset, preset
from unicyclist.sim import plants
from unicyclist.sim.actuators import ACTUATOR_PRESETS
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import simulate
from unicyclist.sim.rides import E1, E2, _prepare, run_rides, sample_rides


def _peak_shaft_speeds(p, d, W: float) -> tuple[float, float]:
    """Largest |wheel|, |turntable| motor shaft speed of one E1-like ride at ``W``."""
    pl = plants.make_plant("full", p, W)
    sim = _prepare(p, RobustController(d).bind(pl), E1, d.motors, W, d.sample_period)
    x0 = pl.initial_state({"phi": math.radians(2.0)})
    r = simulate(sim.with_(x0=x0, friction=YawFriction(1.5, 2.25), seed=5))
    ww = p.n_w * (r.state("Omega") - r.state("theta_dot"))
    wt = -p.n_t * r.state("eta_dot")
    return float(np.max(np.abs(ww))), float(np.max(np.abs(wt)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="rides per envelope")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    p = preset("thesis")
    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    d = auto_design(p, motor_preset("thesis"), time_constants=tc, margins=False)
    t0 = time.perf_counter()
    out: dict[str, float] = {}
    for name, env in (("e1", E1), ("e2", E2)):
        rides = sample_rides(p, env, args.runs, args.seed)
        for top in (False, True):
            r = run_rides(p, lambda pl: RobustController(d).bind(pl), rides, env, d.motors,
                          sample_period=d.sample_period, top_speeds=top)  # fmt: skip
            out[f"{name}_success{'_top_speed' if top else ''}"] = r.rate()
    ww, wt = _peak_shaft_speeds(p, d, 5.0)
    out["wheel_shaft_speed_max_5rad_s"] = ww
    out["turntable_shaft_speed_max_5rad_s"] = wt
    out["top_speed"] = d.motors.turntable_speed_max
    out["runs"] = args.runs
    out["seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
