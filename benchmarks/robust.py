"""Envelope campaigns of the robust riding controller against the thesis's, on Dask.

Every number comes from ``unicyclist campaign``'s engine (:mod:`unicyclist.studies.
campaign`: seeded draws per run, chunks on a local Dask cluster, one parquet file per
chunk): the specs are written by :func:`unicyclist.studies.envelope_campaigns.
envelope_spec` into ``OUT/specs/`` and each can be rerun alone with
``unicyclist campaign OUT/specs/NAME.toml --out DIR``.

Envelopes (:mod:`unicyclist.sim.rides`): E1 (0.2-2 m/s forward, i.e. W 1-10 rad/s on the
thesis robot; yaw friction 0-2 N m at the thesis robot's scale, stiction 1.5x; |roll0|,
|pitch0| <= 2 deg) and E2 (0.1-4 m/s, 0-10 N m, 5 deg); 20 s rides on the full nonlinear
plant with the chapter 2 sensor noise, the 2.2.1 motor lags and the motors' peak torques
as limits, a 0.5 rad heading step at 2 s. Success: no fall, mean |heading error| <= 0.02
rad and mean |speed error| <= max(0.1 rad/s, 5 %) over the last 3 s.

Controllers: ``robust`` (designed by ``design --auto`` for each robot: the campaign's
design file; the thesis robot is ridden twice, with its chapter 2 motors' assumed top
speeds, which the design and the controller respect, and with the same motors without
top speeds, ``*_no_top_speed``), and the thesis's ``scheduled`` (chapter 5), ``fixed`` (lateral LQG at the
design speed) and ``bangbang`` (chapter 6), designed at 0.4 m/s forward (2 rad/s on the
thesis robot). Robots: the thesis's, the ``hobby`` preset (6 cm wheel, 2.5 kg) and one
seeded random valid robot (E1 scaled to each robot); the robust controller also rides
E1 with every plant parameter but g and the gear ratios drawn within +-10 % of the design's
(its success rate is over the draws that are physical robots: about three in four break
the triangle inequality of the thesis's disk-shaped wheel or turntable and are not run).

Run ``nice -n 10 python benchmarks/robust.py [--runs N] [--out DIR]``; it writes the
campaign folders, ``results.json`` and the success maps ``map_e1.png``, ``map_e2.png``
into ``--out`` (default ``build/benchmarks/robust`` under the repository, ignored by git;
an existing folder resumes its campaigns) and ends with one line of JSON.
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

from unicyclist.design.auto import auto_design, dumps_design
from unicyclist.params import Parameters, dumps, motor_limits, motor_preset, preset
from unicyclist.sim.actuators import ACTUATOR_PRESETS
from unicyclist.sim.rides import E1, E2, Envelope, random_robot
from unicyclist.studies.campaign import CampaignStore, dask_client, run_campaign
from unicyclist.studies.campaign_maps import failure_causes, success_maps
from unicyclist.studies.campaign_spec import loads_campaign
from unicyclist.studies.envelope_campaigns import envelope_spec

ROOT = Path(__file__).resolve().parent.parent
THESIS_CONTROLLERS = ("scheduled", "fixed", "bangbang")
DESIGN_SPEED = 0.4
"""Forward speed, m/s, at which the thesis controllers' lateral loop is designed."""


def robot_files(out: Path, name: str, p: Parameters, motors: Any) -> tuple[str, str, str]:
    """Write the robot's parameter file, its robust design file (``design --auto``) and
    the thesis controllers' design file; return their names relative to ``out/specs``."""
    specs = out / "specs"
    specs.mkdir(parents=True, exist_ok=True)
    (specs / f"{name}.toml").write_text(dumps(p) + motors.dumps(), encoding="utf-8")
    tc = (ACTUATOR_PRESETS["thesis"]["Gamma_w_time_constant"],
          ACTUATOR_PRESETS["thesis"]["Gamma_t_time_constant"])  # fmt: skip
    d = auto_design(p, motors, time_constants=tc, margins=False)  # what robust_design does
    (specs / f"{name}-robust-design.toml").write_text(dumps_design(d), encoding="utf-8")
    W = DESIGN_SPEED / p.r_w
    (specs / f"{name}-thesis-design.toml").write_text(f"[lateral]\nwheel_speed = {W!r}\n",
                                                      encoding="utf-8")  # fmt: skip
    return f"{name}.toml", f"{name}-robust-design.toml", f"{name}-thesis-design.toml"


def campaign(
    client: Any, out: Path, robot: str, p: Parameters, motors: Any, env: Envelope,
    controller: str, runs: int, seed: int, results: dict[str, Any], frames: dict[str, Any],
) -> None:  # fmt: skip
    """Write one envelope campaign's spec, run it on the Dask ``client``, record it."""
    pfile, rfile, tfile = robot_files(out, robot, p, motors)
    label = env.name + ("+-10%" if env.parameter_error else "")
    key = f"{robot}/{label}/{controller}"
    name = key.replace("/", "-").replace("+-", "pe")
    text = envelope_spec(
        env, p, motors, controller=controller, params_source=pfile,
        design_source=rfile if controller == "robust" else tfile, runs=runs, seed=seed,
        chunk=max(10, min(100, runs // 8)),
    )  # fmt: skip
    spec_path = out / "specs" / f"{name}.toml"
    spec_path.write_text(text, encoding="utf-8")
    spec = loads_campaign(text, source=str(spec_path), base=spec_path.parent)
    t0 = time.perf_counter()
    res = run_campaign(spec, out / "campaigns" / name, client=client, progress=False)
    dt = time.perf_counter() - t0
    df = CampaignStore(out / "campaigns" / name).read()
    frames[key] = df
    he = df["heading_error"].to_numpy()
    he = he[np.isfinite(he)]
    s = res.summary["success"]
    causes = failure_causes({key: df})[key]
    valid = int((df["outcome"] != "invalid").sum())
    results[key] = {
        "success": s["rate"],
        "success_of_valid": float((df["outcome"] == "ok").sum()) / valid if valid else math.nan,
        "valid_runs": valid,
        "wilson95": s["wilson95"],
        "runs": int(s["runs"]),
        "causes": causes,
        "heading_error_p95": float(np.percentile(he, 95)) if he.size else math.nan,
        "seconds": dt,
        "spec": str(spec_path),
    }
    fell = causes["fall_roll"] + causes["fall_pitch"] + causes["nonfinite"]
    print(f"{key:32s} success {s['rate']:.3f}  fell {fell:.3f}  tracking "
          f"{causes['tracking']:.3f}  invalid {causes['invalid']:.3f}  ({runs} rides, "
          f"{dt:.0f} s)", flush=True)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2000,
                    help="rides of the robust controller per envelope, thesis robot")  # fmt: skip
    ap.add_argument("--thesis-runs", type=int, default=1000,
                    help="rides of each thesis controller per envelope")  # fmt: skip
    ap.add_argument("--other-runs", type=int, default=500,
                    help="rides per other robot and of the parameter-error campaign")  # fmt: skip
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--workers", type=int, default=2, help="Dask worker processes")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks" / "robust",
                    help="output folder (default: build/benchmarks/robust)")  # fmt: skip
    a = ap.parse_args()
    out: Path = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {}
    frames: dict[str, Any] = {}
    thesis, mot = preset("thesis"), motor_preset("thesis")
    free = replace(mot, wheel_speed_max=math.inf, turntable_speed_max=math.inf)
    hobby = preset("hobby")
    rnd = random_robot(a.seed)
    t0 = time.perf_counter()
    with dask_client(workers=a.workers) as client:
        for i, env in enumerate((E1, E2)):
            campaign(client, out, "thesis", thesis, mot, env, "robust", a.runs, a.seed + i,
                     results, frames)  # fmt: skip
            for c in THESIS_CONTROLLERS:
                campaign(client, out, "thesis", thesis, mot, env, c, a.thesis_runs, a.seed + i,
                         results, frames)  # fmt: skip
            # the same robot with motors that have no top speed (torque limits only): its
            # design keeps the default heading clips and ignores torque-speed lines
            campaign(client, out, "thesis-no-top-speed", thesis, free, env, "robust", a.runs,
                     a.seed + i, results, frames)  # fmt: skip
        o = a.other_runs
        # the thesis's wheel and turntable are thin disks (I1 + I3 = I2 exactly): about
        # three draws in four are no rigid body and are not ridden ("invalid"), hence 4x
        campaign(client, out, "thesis", thesis, mot, replace(E1, parameter_error=0.1), "robust",
                 4 * o, a.seed + 2, results, frames)  # fmt: skip
        for j, (name, p) in enumerate((("hobby", hobby), ("random", rnd))):
            for c in ("robust", "scheduled"):
                campaign(client, out, name, p, motor_limits(p), E1, c,
                         o if c == "robust" else max(o // 4, 1), a.seed + 3 + j, results, frames)  # fmt: skip
    for env in ("E1", "E2"):
        names = ["robust", *THESIS_CONTROLLERS]
        fig = success_maps({c: frames[f"thesis/{env}/{c}"] for c in names},
                           title=f"{env} on the thesis robot: rides that succeed "
                                 "(unicyclist campaign, seeded)")  # fmt: skip
        fig.savefig(out / f"map_{env.lower()}.png", dpi=100)
        import matplotlib.pyplot as plt

        plt.close(fig)
    (out / "results.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    r1 = results["thesis/E1/robust"]
    print(json.dumps({
        "e1_success": r1["success"],
        "e2_success": results["thesis/E2/robust"]["success"],
        "e1_heading_error_p95": r1["heading_error_p95"],
        "thesis_scheduled_e1_success": results["thesis/E1/scheduled"]["success"],
        "bangbang_e1_success": results["thesis/E1/bangbang"]["success"],
        "fixed_e1_success": results["thesis/E1/fixed"]["success"],
        "thesis_scheduled_e2_success": results["thesis/E2/scheduled"]["success"],
        "bangbang_e2_success": results["thesis/E2/bangbang"]["success"],
        "e1_success_no_top_speed": results["thesis-no-top-speed/E1/robust"]["success"],
        "e2_success_no_top_speed": results["thesis-no-top-speed/E2/robust"]["success"],
        "e1_wilson95": r1["wilson95"],
        "e1_runs": a.runs,
        "thesis_runs": a.thesis_runs,
        "e1_parameter_error_10pct_success": results["thesis/E1+-10%/robust"]["success_of_valid"],
        "e1_parameter_error_valid_runs": results["thesis/E1+-10%/robust"]["valid_runs"],
        "hobby_e1_success": results["hobby/E1/robust"]["success"],
        "random_e1_success": results["random/E1/robust"]["success"],
        "hobby_scheduled_e1_success": results["hobby/E1/scheduled"]["success"],
        "other_runs": a.other_runs,
        "seconds": time.perf_counter() - t0,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
