"""How much an ``excite`` log says about the roll critical speed: Fisher information per design.

Run:  python benchmarks/identify_information.py [--robot thesis|SEED|S:I] [--designs JSON]
                                                [--q SHARE]

Rides one robot (the thesis's, ``random_robot`` of ``benchmarks/identify.py`` drawn with
the given seed, or robot ``I`` of ``identify.py --seed S``) through the ``excite``
scenario on the full plant (chapter 2 sensor noise, stick-slip friction scaled to the
robot, 60 s unless a design says ``duration``) once per design (a JSON object: name ->
scenario options), and evaluates at the true parameters the Jacobian of the
identification's scaled prediction errors (its second filter stage, or a filter of
process noise ``--q`` times the sensor noise) with respect to the logarithms of every
parameter ``fit="auto"`` fits. ``J'J / s^2`` is the Fisher information (Gaussian
errors); with the fit's weak prior on the other parameters added, its inverse gives the
standard deviation of ``ln I2_W`` and of the roll critical speed (delta method, 4.5),
for the design alone and with its prior. This is the information at the truth with
independent errors: the fit's cluster-robust intervals are wider where the errors are
correlated.

Prints one JSON line per design, then one JSON line with them all.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from unicyclist.design.spec import thesis_spec
from unicyclist.params import FIELD_NAMES, preset
from unicyclist.sim import scenarios
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.sensors import sensor_preset
from unicyclist.studies.identify import fit as idf
from unicyclist.studies.identify.logs import read_log
from unicyclist.studies.identify.synthetic import friction_for

sys.path.insert(0, str(Path(__file__).parent))
from identify import random_robot

DEFAULT_DESIGNS = {
    "default (turns of 1 rad)": {},
    "turns of 0.6 rad": {"turn": 0.6},
    "turns of 1.2 rad": {"turn": 1.2},
    "second speed 2.5x": {"speed_ratio": 2.5},
    "120 s": {"duration": 120.0},
}


def information(robot, options: dict, seed: int = 100, q_share: float | None = None) -> dict:
    opts = dict(options)
    duration = float(opts.pop("duration", 60.0))
    k, s = friction_for(robot)
    r = scenarios.run("excite", robot, thesis_spec(), plant="full", duration=duration,
                      seed=seed, friction=YawFriction(kinematic=k, stiction=s),
                      sensors=sensor_preset("thesis", robot), options=opts)  # fmt: skip
    if r.fell:
        return {"fell": True}
    with tempfile.TemporaryDirectory() as tmp:
        r.to_csv(Path(tmp) / "log.csv")
        log = read_log(Path(tmp) / "log.csv")
    mdl, rhs = idf._model("full")
    d = idf.prepare(log, mdl)
    d.Qd = ((idf._Q_STAGES[-1] if q_share is None else q_share) * d.qscale) ** 2
    cands = [n for n in FIELD_NAMES if n not in idf.FIXED_BY_DEFAULT] + ["kinematic"]
    vals = {**robot.to_dict(), "kinematic": k}

    def fun(z: np.ndarray) -> np.ndarray:
        v = {n: vals[n] * math.exp(zi) for n, zi in zip(cands, z, strict=True)}
        v = {**vals, **v}
        p = np.array([v[n] for n in FIELD_NAMES])
        return idf.prediction_errors(rhs, p, v["kinematic"], [d], mdl)

    z = np.zeros(len(cands))
    r0 = fun(z)
    J = idf._jacobian(fun, z, r0)
    H = J.T @ J / float(np.mean(r0**2))
    prior = np.diag([1.0 / idf.PRIOR_SPREAD.get(n, idf.PRIOR_DEFAULT) ** 2 for n in cands])
    C = np.linalg.inv(H + prior)
    W = float(np.median(log.column("Omega")))
    base = robot.to_dict()
    q0 = idf.derived_quantities(base, W)["roll_critical_speed"]
    g = np.zeros(len(cands))
    for j, n in enumerate(cands):
        if n != "kinematic":
            q = idf.derived_quantities({**base, n: base[n] * math.exp(1e-6)}, W)
            g[j] = (q["roll_critical_speed"] - q0) / 1e-6 / q0
    i = cands.index("I2_W")
    return {
        "sd_ln_I2_W_alone": 1.0 / math.sqrt(H[i, i]),
        "sd_ln_I2_W": math.sqrt(C[i, i]),
        "sd_ln_roll_critical_speed": math.sqrt(float(g @ C @ g)),
        "dln_roll_critical_speed": {
            cands[j]: round(float(g[j]), 3) for j in np.argsort(-np.abs(g))[:4]
        },
        "wheel_speed_range": [
            float(np.min(log.column("Omega"))),
            float(np.max(log.column("Omega"))),
        ],
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", default="thesis",
                    help="'thesis', a random robot's seed, or S:I for robot I of "
                    "identify.py --seed S")  # fmt: skip
    ap.add_argument("--designs", default=None, help="JSON: name -> excite options")
    ap.add_argument(
        "--q",
        type=float,
        default=None,
        help="process noise share of the predictor (default: the fit's)",
    )
    a = ap.parse_args()
    if a.robot == "thesis":
        robot = preset("thesis")
    elif ":" in a.robot:
        from identify_repeat import robot_of

        s, i = (int(v) for v in a.robot.split(":"))
        robot = robot_of(s, i)
    else:
        robot = random_robot(np.random.default_rng(int(a.robot)))
    designs = json.loads(a.designs) if a.designs else DEFAULT_DESIGNS
    out = {}
    for name, opts in designs.items():
        out[name] = information(robot, opts, q_share=a.q)
        print(json.dumps({"design": name, **out[name]}), flush=True)
    print(json.dumps({"robot": a.robot, "designs": out}))


if __name__ == "__main__":
    main()
