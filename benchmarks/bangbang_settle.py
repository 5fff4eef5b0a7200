"""Settled heading error of the bang-bang controller: the thesis's fixed pulses against
the amplitude-modulated settle mode, over a seeded campaign of full-plant rides.

Both riders (``bangbang``, ``bangbang-settle``) ride the same draws of the campaign
spec below (the ``ride`` scenario of ``unicyclist campaign``): wheel speed 1, 2, 5 or 10
rad/s, kinematic yaw friction 0-10 N m at the contact (stiction 1.5x), initial roll and
pitch within 2 deg, the thesis's sensor noise and motor lags, the thesis robot's peak
motor torques, a 0.5 rad heading step at 2 s, 20 s. The settled heading error is the
mean |psi_c - psi| over the last 3 s; a ride "settles" when it does not fall and that
error is at most 0.02 rad.

    PYTHONPATH=src python benchmarks/bangbang_settle.py [--runs N] [--out DIR]

The same rides run with ``unicyclist campaign SPEC --out DIR`` after ``--write-specs DIR``
(the spec files). Ends with one line of JSON: per rider the fall share, the settled
share and the error's median and 90th percentile (of the rides that did not fall), by
friction level and by wheel speed.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

SPEC = """\
[campaign]
scenario = "ride"
controller = "{controller}"
plant = "full"
runs = {runs}
seed = 12
duration = 20.0
sensors = "thesis"
actuators = {{ preset = "thesis", limits = {{ Gamma_w = 3.78, Gamma_t = 1.92 }} }}
chunk = 100

[vary]
wheel_speed = {{ values = [1.0, 2.0, 5.0, 10.0] }}
friction = {{ values = [0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0] }}
stiction_ratio = {{ values = [1.5] }}
roll0_deg = {{ uniform = [-2.0, 2.0] }}
pitch0_deg = {{ uniform = [-2.0, 2.0] }}
heading_step = {{ values = [0.5] }}

[success]
heading_error = 0.02
settle_time = 3.0
"""
RIDERS = ("bangbang", "bangbang-settle")
SETTLED = 0.02  # rad


def _stats(err: np.ndarray, fell: np.ndarray) -> dict[str, float | int]:
    ok = err[~fell]
    return {
        "rides": int(fell.size),
        "fall_share": round(float(fell.mean()), 4) if fell.size else float("nan"),
        "settled_share": round(float(np.mean(~fell & (err <= SETTLED))), 4),
        "median": round(float(np.median(ok)), 4) if ok.size else float("nan"),
        "p90": round(float(np.quantile(ok, 0.9)), 4) if ok.size else float("nan"),
    }


def run(rider: str, runs: int) -> dict[str, object]:
    from unicyclist.studies import campaign as C
    from unicyclist.studies.campaign_spec import loads_campaign

    spec = loads_campaign(SPEC.format(controller=rider, runs=runs), base=Path.cwd())
    cols = C.run_chunk(spec.task_config(), 0, runs)
    C._WORKER_SIMS.clear()
    err = np.asarray(cols["heading_error"], dtype=float)
    fell = np.char.startswith(np.asarray(cols["outcome"]).astype(str), "fall")
    fr = np.asarray(cols["friction"], dtype=float)
    W = np.asarray(cols["wheel_speed"], dtype=float)
    out: dict[str, object] = {"all": _stats(err, fell)}
    out["by_friction"] = {f"{v:g}": _stats(err[fr == v], fell[fr == v]) for v in np.unique(fr)}
    out["by_wheel_speed"] = {f"{v:g}": _stats(err[W == v], fell[W == v]) for v in np.unique(W)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=400)
    ap.add_argument("--write-specs", metavar="DIR", help="write the two campaign specs and stop")
    a = ap.parse_args()
    if a.write_specs:
        d = Path(a.write_specs)
        d.mkdir(parents=True, exist_ok=True)
        for r in RIDERS:
            (d / f"{r}.toml").write_text(SPEC.format(controller=r, runs=a.runs))
        return
    t0 = time.perf_counter()
    res = {r: run(r, a.runs) for r in RIDERS}
    for r in RIDERS:
        s = res[r]["all"]
        print(f"{r:16s} {s}")
    res["seconds"] = round(time.perf_counter() - t0, 1)  # type: ignore[assignment]
    print(json.dumps(res))


if __name__ == "__main__":
    main()
