"""Time the chapter 6 bang-bang controller: one compiled step, whole closed-loop runs on
the linear and the full nonlinear plant, and the report's chapter 6 section.

Run:  python benchmarks/bangbang.py
Prints one line per measurement (best of several repeats, after a warm-up run that
compiles) and a JSON summary line.
"""

from __future__ import annotations

import json
import tempfile
import timeit
from types import SimpleNamespace

import numpy as np

from unicyclist import preset
from unicyclist.controllers import bangbang as bb
from unicyclist.design.spec import thesis_spec
from unicyclist.report.build import build_report
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.scenarios import bangbang as SB


def best(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    p, s = preset(), thesis_spec()
    ctrl = bb.BangBangController.fixed(p, s)
    plant = SimpleNamespace(
        state_names=("phi_dot", "phi", "psi_dot", "eta_dot", "psi"),
        input_names=("Gamma_t", "F"), kind="linear", wheel_speed=2.0,
    )  # fmt: skip
    c = ctrl.constants(plant)
    z = ctrl.initial_state()
    y = np.array([0.0, 0.01, 0.3, 0.0, 0.1])
    r = np.array([1.0])
    u = np.zeros(2)
    bb.bang_bang_kernel(0.0, z, y, r, c, u)
    n = 20000

    def steps() -> None:
        for k in range(n):
            bb.bang_bang_kernel(k * 0.01, z, y, r, c, u)

    out = {"kernel_step_us (from Python)": 1e6 * best(steps, 1, 3) / n}
    fr = YawFriction.from_ratio(2.0, 1.5)
    for kind in ("linear", "full"):
        sim = SB.build_simulation(p, s, plant=kind, friction=fr, duration=10.0)
        from unicyclist.sim.loop import simulate

        simulate(sim)  # compile
        out[f"run_10s_{kind}_ms"] = 1e3 * best(lambda sim=sim: simulate(sim), 1, 5)
    with tempfile.TemporaryDirectory() as d:
        out["report_ch6_quick_s"] = best(
            lambda: build_report(d, p, s, sections=["chapter6"], quick=True), 1, repeat=2
        )
    for k, v in out.items():
        print(f"{k:>30}: {v:.3f}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
