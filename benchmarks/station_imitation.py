"""Imitating the station-keeping MPC: the learned policy against its teacher, on the same holds.

Trains a station policy for the thesis robot with the library's DAgger
(:func:`unicyclist.studies.station_policy.train_station_policy`: the EKF and real-time
MPC as teacher, rollouts on a local Dask cluster), then holds ``--eval`` held-out seeds of
``--eval-duration`` s twice, with the student (compiled, in the engine) and with the
teacher (in the Python loop), on the same draws: friction uniform up to 2 N m kinematic
(stiction 1.5 times it), masses and inertias within +-10 %, roll and pitch within +-2
deg, the chapter 2 noise, motor lags, a 1 ms computation delay.

Run ``nice -n 10 python benchmarks/station_imitation.py [--rounds 5] [--rollouts 30]
[--expert 40] [--later-duration 30] [--eval 20] [--eval-duration 30] [--workers 2]
[--out DIR]``: it writes the policy (``policy.json``), ``results.json`` and
``station_imitation.png`` into ``--out`` (default ``build/benchmarks/station_imitation``)
and ends with one line of JSON.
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

ROOT = Path(__file__).resolve().parent.parent
SEED0 = 100_000


def teacher_hold(setup: Any, seed: int, duration: float, tr: Any) -> dict[str, Any]:
    """One held-out hold by the teacher (EKF + real-time MPC), drawn as the student's."""
    from unicyclist.controllers.nmpc import MPCSettings
    from unicyclist.sim.scenarios.station import station_keeping
    from unicyclist.studies.station_policy import _draw

    plant, friction, x0 = _draw(setup, seed, tr.tilt_deg, tr.model_error)
    s = replace(setup, params=plant, friction=friction)
    ms = MPCSettings.for_robot(setup.params, setup.settings.sample_period, compiled=True)
    o = station_keeping(
        s, seed, duration=duration, mpc=ms, x0=x0, model=setup.params,
        model_friction=0.5 * setup.friction.kinematic,
    )  # fmt: skip
    return {"fell": o.fell, "drift": o.max_drift, "states": o.run.states}


def student_hold(policy: Any, setup: Any, seed: int, duration: float, tr: Any) -> dict[str, Any]:
    from unicyclist.sim.station import run_compiled_loop
    from unicyclist.studies.station_policy import _draw

    plant, friction, x0 = _draw(setup, seed, tr.tilt_deg, tr.model_error)
    run = run_compiled_loop(
        plant, policy, duration, x0, friction=friction, sensors=setup.sensors,
        actuators=setup.actuators, settings=setup.settings, seed=seed,
    )  # fmt: skip
    return {"fell": run.fell, "drift": float(run.drift().max()), "states": run.states}


def stats(ev: list[dict[str, Any]]) -> dict[str, Any]:
    drift = [d["drift"] for d in ev if not d["fell"]]
    return {
        "held": sum(not d["fell"] for d in ev),
        "runs": len(ev),
        "within_0_1_m": sum(1 for d in ev if not d["fell"] and d["drift"] <= 0.1),
        "max_drift_m": float(max(drift)) if drift else math.nan,
        "median_drift_m": float(np.median(drift)) if drift else math.nan,
    }


def main() -> None:
    from unicyclist.params import preset
    from unicyclist.sim.scenarios.station import station_setup
    from unicyclist.studies.campaign import dask_client
    from unicyclist.studies.station_policy import PolicyTraining, train_station_policy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--expert", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--rollouts", type=int, default=30)
    ap.add_argument("--later-duration", type=float, default=30.0)
    ap.add_argument("--eval", type=int, default=20)
    ap.add_argument("--eval-duration", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks" / "station_imitation")
    a = ap.parse_args()
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    tr = PolicyTraining(expert=a.expert, rounds=a.rounds, rollouts=a.rollouts,
                        later_duration=a.later_duration)  # fmt: skip
    p = preset("thesis")
    setup = station_setup(p, "thesis")
    setup = replace(setup, settings=replace(setup.settings, computation_delay=tr.computation_delay))
    t0 = time.perf_counter()
    with dask_client(workers=a.workers) as client:
        policy = train_station_policy(p, training=tr, client=client,
                                      progress=lambda r: print(json.dumps(r), flush=True))  # fmt: skip
        train_s = time.perf_counter() - t0
        policy.save(out / "policy.json")
        seeds = [SEED0 + i for i in range(a.eval)]
        n = len(seeds)
        teacher = client.gather(client.map(teacher_hold, [setup] * n, seeds,
                                           [a.eval_duration] * n, [tr] * n, pure=False))  # fmt: skip
    student = [student_hold(policy, setup, s, a.eval_duration, tr) for s in seeds]
    s_st, s_te = stats(student), stats(teacher)
    res = {"student": s_st, "teacher": s_te, "policy": policy.summary(), "train_seconds": train_s,
           "rounds": policy.info.get("rounds"), "samples": policy.info.get("samples")}  # fmt: skip
    (out / "results.json").write_text(json.dumps(res, indent=1), encoding="utf-8")
    figure(student, teacher, out / "station_imitation.png", s_st, s_te, setup)
    print(json.dumps({
        "student_held": s_st["held"], "student_within_0_1_m": s_st["within_0_1_m"],
        "teacher_held": s_te["held"], "teacher_within_0_1_m": s_te["within_0_1_m"],
        "student_max_drift_m": s_st["max_drift_m"], "teacher_max_drift_m": s_te["max_drift_m"],
        "runs": n, "eval_duration_s": a.eval_duration, "samples": policy.info.get("samples"),
        "train_seconds": round(train_s, 1), "seconds": round(time.perf_counter() - t0, 1),
    }))  # fmt: skip


def figure(student: list, teacher: list, path: Path, s_st: dict, s_te: dict, setup: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from unicyclist.mechanics.models import NONLINEAR_STATES

    ix, iy, ir = (NONLINEAR_STATES.index(k) for k in ("x", "y", "phi"))
    T = setup.settings.sample_period
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for who, ev, colour in (("student", student, "C0"), ("teacher", teacher, "C2")):
        for d in ev:
            X = d["states"]
            c = "C3" if d["fell"] else colour
            ax[0 if who == "student" else 1].plot(X[:, ix] - X[0, ix], X[:, iy] - X[0, iy],
                                                  lw=0.6, color=c)  # fmt: skip
            if who == "student":
                ax[2].plot(np.arange(X.shape[0]) * T, np.degrees(X[:, ir]), lw=0.5, color=c)
    for a, who, s in (
        (ax[0], "learned policy (compiled)", s_st),
        (ax[1], "teacher (EKF + MPC)", s_te),
    ):
        a.set(xlabel="x (m)", ylabel="y (m)")
        a.set_aspect("equal", adjustable="datalim")
        a.set_title(f"{who}: {s['held']}/{s['runs']} held, {s['within_0_1_m']} within 0.1 m",
                    fontsize=9)  # fmt: skip
        a.grid(alpha=0.3)
    ax[2].set(xlabel="time (s)", ylabel="roll (deg)", title="learned policy: roll")
    ax[2].grid(alpha=0.3)
    fig.suptitle("Contact point from the hold point, same held-out draws (red: fell)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
