"""Riding with late commands: the robust controller over E1 and E2 at several computation delays.

Every ride is a ``unicyclist campaign`` run (seeded draws, chunks on a local Dask
cluster): the thesis robot, its ``design --auto`` robust design (the same design file as
``benchmarks/robust.py``), the full nonlinear plant with the chapter 2 sensor noise, the
2.2.1 motor lags and the motors' peak torques, envelopes E1 and E2 of
:mod:`unicyclist.sim.rides`, each with ``computation_delay`` = 0, 1 ms, half a sample and
one whole sample (the design's sample period T = 10 ms): each command reaches the motors
that long after its sample, the previous one staying until then. The same seeds ride at
every delay, so the differences are the delay's alone.

Run ``nice -n 10 python benchmarks/delay.py [--runs N] [--out DIR]``; it writes the
campaign folders, ``results.json`` and ``delay.png`` (success against the delay with 95 %
Wilson intervals, and per wheel-speed band) into ``--out`` (default
``build/benchmarks/delay``; an existing folder resumes its campaigns) and ends with one
line of JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from unicyclist.params import motor_preset, preset
from unicyclist.sim.rides import E1, E2
from unicyclist.studies.campaign import dask_client, run_campaign
from unicyclist.studies.campaign_spec import loads_campaign
from unicyclist.studies.envelope_campaigns import envelope_spec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from robust import ROOT, robot_files  # the same robot and design files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="rides per envelope and delay")
    ap.add_argument("--delays", type=float, nargs="+", default=[0.0, 0.001, 0.005, 0.01],
                    help="computation delays, s (default: 0, 1 ms, T/2, T)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--workers", type=int, default=2, help="Dask worker processes")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks" / "delay",
                    help="output folder (default: build/benchmarks/delay)")  # fmt: skip
    a = ap.parse_args()
    out: Path = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    thesis, mot = preset("thesis"), motor_preset("thesis")
    pfile, rfile, _ = robot_files(out, "thesis", thesis, mot)
    results: dict[str, Any] = {}
    t0 = time.perf_counter()
    with dask_client(workers=a.workers) as client:
        for i, env in enumerate((E1, E2)):
            for d in a.delays:
                name = f"{env.name}-delay-{d * 1e3:g}ms"
                text = envelope_spec(
                    env, thesis, mot, controller="robust", params_source=pfile,
                    design_source=rfile, runs=a.runs, seed=a.seed + i,
                    chunk=max(10, min(100, a.runs // 8)), computation_delay=d,
                )  # fmt: skip
                path = out / "specs" / f"{name}.toml"
                path.write_text(text, encoding="utf-8")
                spec = loads_campaign(text, source=str(path), base=path.parent)
                t1 = time.perf_counter()
                res = run_campaign(spec, out / "campaigns" / name, client=client, progress=False)
                s = res.summary
                results[name] = {
                    "envelope": env.name,
                    "delay_s": d,
                    "success": s["success"]["rate"],
                    "wilson95": s["success"]["wilson95"],
                    "runs": s["success"]["runs"],
                    "causes": s["failure_causes"],
                    "wheel_speed_bands": s["bands"].get("wheel_speed", []),
                    "seconds": time.perf_counter() - t1,
                }
                print(f"{name:22s} success {s['success']['rate']:.4f} "
                      f"({results[name]['seconds']:.0f} s)", flush=True)  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    figure(results, a.delays, out / "delay.png")
    line: dict[str, Any] = {"delays_s": a.delays, "runs": a.runs}
    for env in ("E1", "E2"):
        line[f"{env.lower()}_success"] = [
            results[f"{env}-delay-{d * 1e3:g}ms"]["success"] for d in a.delays
        ]
        line[f"{env.lower()}_wilson95"] = [
            results[f"{env}-delay-{d * 1e3:g}ms"]["wilson95"] for d in a.delays
        ]
    line["seconds"] = time.perf_counter() - t0
    print(json.dumps(line))


def figure(results: dict[str, Any], delays: list[float], path: Path) -> None:
    """Success against the delay (both envelopes) and per wheel-speed band (E2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for env, colour in (("E1", "C0"), ("E2", "C3")):
        rows = [results[f"{env}-delay-{d * 1e3:g}ms"] for d in delays]
        ms = np.array(delays) * 1e3
        rate = np.array([r["success"] for r in rows])
        lo = np.array([r["wilson95"][0] for r in rows])
        hi = np.array([r["wilson95"][1] for r in rows])
        ax.errorbar(ms, 100 * rate, yerr=100 * np.array([rate - lo, hi - rate]), fmt="o-",
                    color=colour, capsize=3, label=f"{env} ({rows[0]['runs']} rides each)")  # fmt: skip
    ax.set_xlabel("computation delay, ms (sample period 10 ms)")
    ax.set_ylabel("rides that succeed, %")
    ax.set_title("Robust controller, thesis robot, full plant")
    ax.grid(alpha=0.3)
    ax.legend()
    for k, d in enumerate(delays):
        bands = results[f"E2-delay-{d * 1e3:g}ms"]["wheel_speed_bands"]
        if not bands:
            continue
        mid = [0.5 * (b["lo"] + b["hi"]) for b in bands]
        bx.plot(mid, [100 * (b["rate"] if b["rate"] is not None else np.nan) for b in bands],
                "o-", color=plt.cm.viridis(k / max(len(delays) - 1, 1)),
                label=f"{d * 1e3:g} ms")  # fmt: skip
    bx.set_xlabel("commanded wheel speed, rad/s (band centre)")
    bx.set_ylabel("rides that succeed, %")
    bx.set_title("E2 per wheel-speed band")
    bx.grid(alpha=0.3)
    bx.legend(title="delay")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
