"""Seeded full-plant ride campaigns: the robust controller against the thesis's.

Envelopes (``unicyclist.sim.rides``): E1 (0.2-2 m/s forward, i.e. W 1-10 rad/s on the
thesis robot; yaw friction 0-2 N m at the thesis robot's scale, stiction 1.5x; |roll0|,
|pitch0| <= 2 deg) and E2 (0.1-4 m/s, 0-10 N m, 5 deg); every ride runs 20 s on the full
nonlinear plant with the chapter 2 sensor noise, the 2.2.1 motor lags and the motors'
peak torques, with a 0.5 rad heading step at 2 s. Success: no fall, mean |heading error|
<= 0.02 rad and mean |speed error| <= max(0.1 rad/s, 5 %) over the last 3 s.

Controllers: ``robust`` (``unicyclist design --auto``), the chapter 5 scheduled discrete
LQG, the lateral LQG fixed at the design speed, and the chapter 6 bang-bang controller
(each with the chapter 3 longitudinal LQG). Robots: the thesis's, the ``hobby`` preset
(6 cm wheel, 2.5 kg) and one seeded random valid robot; the robust controller is also
ridden with +-10 % parameter error on the thesis robot.

The campaign runs on the simulator's compiled engine (two threads), self-contained: no
campaign command is used. Run ``nice -n 10 python benchmarks/robust.py [--runs N]``; it
writes ``benchmarks/robust_results.json`` and success maps beside it and ends with
one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist.controllers.robust import RobustController
from unicyclist.design.auto import auto_design
from unicyclist.design.bangbang import BangBangSettings
from unicyclist.design.spec import thesis_spec
from unicyclist.params import Parameters, motor_limits, motor_preset, preset
from unicyclist.sim.actuators import ACTUATOR_PRESETS
from unicyclist.sim.rides import E1, E2, Envelope, RideSet, random_robot, run_rides, sample_rides
from unicyclist.sim.scenarios.bangbang import bang_bang_controller
from unicyclist.sim.scenarios.schedule_ramp import ramp_controller

HERE = Path(__file__).resolve().parent
LAGS = ACTUATOR_PRESETS["thesis"]
TC = (LAGS["Gamma_w_time_constant"], LAGS["Gamma_t_time_constant"])


def controllers(p: Parameters, motors: Any, which: tuple[str, ...]) -> dict[str, Any]:
    """Factories plant -> BoundController, designed for robot p."""
    out: dict[str, Any] = {}
    if "robust" in which:
        d = auto_design(p, motors, time_constants=TC, margins=False)
        out["robust"] = lambda pl: RobustController(d).bind(pl)
    spec = thesis_spec()
    # the thesis designs at 2 rad/s on a 0.2 m wheel: the same forward speed here
    spec = spec.with_wheel_speed(0.4 / p.r_w)
    if "scheduled_lqg" in which:
        out["scheduled_lqg"] = lambda pl: ramp_controller(p, spec, pl, gains="scheduled").bind(pl)
    if "fixed_lqg" in which:
        out["fixed_lqg"] = lambda pl: ramp_controller(p, spec, pl, gains="fixed").bind(pl)
    if "bangbang" in which:
        amp = min(1.0, 0.5 * motors.turntable_peak)
        s = BangBangSettings(amplitude=amp, saturation=motors.turntable_peak)
        out["bangbang"] = lambda pl: bang_bang_controller(p, spec, pl, s).bind(pl)
    return out


def causes(r: RideSet, env: Envelope) -> dict[str, float]:
    """Share of rides by outcome: success, fell (roll/pitch), heading or speed unsettled."""
    assert r.status is not None and r.heading_error is not None and r.speed_error is not None
    tol = np.maximum(env.speed_tolerance, env.speed_fraction * r.wheel_speed)
    up = r.status == 0
    return {
        "success": r.rate(),
        "fell_roll": float(np.mean(r.status == 11)),
        "fell_pitch": float(np.mean(r.status == 10)),
        "non_finite": float(np.mean(r.status == 12)),
        "heading_unsettled": float(np.mean(up & (r.heading_error > env.heading_tolerance))),
        "speed_unsettled": float(np.mean(up & (r.speed_error > tol))),
    }


def campaign(
    name: str,
    p: Parameters,
    motors: Any,
    env: Envelope,
    runs: dict[str, int],
    seed: int,
    results: dict[str, Any],
) -> dict[str, RideSet]:
    """Ride every controller named in ``runs`` that many times (seeded draws)."""
    out = {}
    for cname, make in controllers(p, motors, tuple(runs)).items():
        n = runs[cname]
        rides = sample_rides(p, env, n, seed)
        t0 = time.perf_counter()
        r = run_rides(p, make, rides, env, motors)
        dt = time.perf_counter() - t0
        out[cname] = r
        he = r.heading_error[np.isfinite(r.heading_error)] if r.heading_error is not None else []
        c = causes(r, env)
        key = f"{name}/{env.name}/{cname}"
        results[key] = {
            **c,
            "runs": n,
            "heading_error_p95": float(np.percentile(he, 95)) if len(he) else math.nan,
            "seconds": dt,
        }
        print(f"{key:40s} success {c['success']:.3f}  fell {c['fell_roll'] + c['fell_pitch']:.3f}"
              f"  heading {c['heading_unsettled']:.3f}  speed {c['speed_unsettled']:.3f}"
              f"  ({n} rides, {dt:.0f} s)", flush=True)  # fmt: skip
    return out


def success_map(sets: dict[str, RideSet], env: Envelope, path: Path, title: str) -> None:
    """Success rate over (wheel speed, friction) bins, one panel per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(sets)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.8), squeeze=False)
    for ax, n in zip(axes[0], names, strict=True):
        r = sets[n]
        assert r.success is not None
        wb = np.linspace(r.wheel_speed.min(), r.wheel_speed.max() + 1e-9, 9)
        fb = np.linspace(r.kinematic.min(), r.kinematic.max() + 1e-9, 7)
        M = np.full((fb.size - 1, wb.size - 1), np.nan)
        for i in range(fb.size - 1):
            for j in range(wb.size - 1):
                m = ((r.kinematic >= fb[i]) & (r.kinematic < fb[i + 1])
                     & (r.wheel_speed >= wb[j]) & (r.wheel_speed < wb[j + 1]))  # fmt: skip
                if m.any():
                    M[i, j] = r.success[m].mean()
        im = ax.pcolormesh(wb, fb, M, vmin=0, vmax=1, cmap="RdYlGn")
        ax.set_title(f"{n}: {r.rate():.1%}", fontsize=9)
        ax.set_xlabel("wheel speed W (rad/s)")
        ax.set_ylabel("kinematic yaw friction (N m)")
    fig.colorbar(im, ax=axes[0].tolist(), label="success rate")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2000, help="rides of the robust controller "
                    "per envelope on the thesis robot")  # fmt: skip
    ap.add_argument("--thesis-runs", type=int, default=2000, help="rides of each thesis "
                    "controller per envelope")  # fmt: skip
    ap.add_argument("--other-runs", type=int, default=500, help="rides per other robot")
    ap.add_argument("--seed", type=int, default=2026)
    a = ap.parse_args()
    results: dict[str, Any] = {}
    thesis = preset("thesis")
    mot = motor_preset("thesis")
    th = a.thesis_runs
    every = {"robust": a.runs, "scheduled_lqg": th, "fixed_lqg": th, "bangbang": th}
    t0 = time.perf_counter()
    e1 = campaign("thesis", thesis, mot, E1, every, a.seed, results)
    e2 = campaign("thesis", thesis, mot, E2, every, a.seed + 1, results)
    for env, sets in ((E1, e1), (E2, e2)):
        success_map(sets, env, HERE / f"robust_map_{env.name.lower()}.png",
                    f"{env.name} success on the thesis robot (seeded full-plant rides)")  # fmt: skip
    o = a.other_runs
    campaign("thesis+-10%", thesis, mot, replace(E1, parameter_error=0.1), {"robust": o},
             a.seed + 2, results)  # fmt: skip
    pair = {"robust": o, "scheduled_lqg": max(o // 4, 1)}
    hobby = preset("hobby")
    campaign("hobby", hobby, motor_limits(hobby), E1, pair, a.seed + 3, results)
    rnd = random_robot(a.seed)
    campaign("random", rnd, motor_limits(rnd), E1, pair, a.seed + 4, results)
    (HERE / "robust_results.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    r1 = results["thesis/E1/robust"]
    print(json.dumps({
        "e1_success": r1["success"],
        "e2_success": results["thesis/E2/robust"]["success"],
        "e1_heading_error_p95": r1["heading_error_p95"],
        "thesis_scheduled_e1_success": results["thesis/E1/scheduled_lqg"]["success"],
        "bangbang_e1_success": results["thesis/E1/bangbang"]["success"],
        "e1_runs": a.runs,
        "thesis_runs": th,
        "e1_parameter_error_10pct_success": results["thesis+-10%/E1/robust"]["success"],
        "hobby_e1_success": results["hobby/E1/robust"]["success"],
        "random_e1_success": results["random/E1/robust"]["success"],
        "seconds": time.perf_counter() - t0,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
