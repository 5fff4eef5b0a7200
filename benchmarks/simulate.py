"""Speed, accuracy and memory of the sampled-data simulator.

Run:  python benchmarks/simulate.py [--runs R] [--repeat N] [--no-python-control]
(``--runs 2000 --repeat 2 --no-python-control`` is a quick check of a few seconds).
Measures, for the thesis robot:

- linear_ms: the linear lateral plant (4.2 with heading), 20 s at 100 Hz, stick-slip yaw
  friction (kinematic 0.5 N m, stiction 0.75 N m), the complete lateral LQG controller
  with its heading loop, one heading step: best time per run of ``simulate``;
- full_ms: the fully nonlinear plant with both LQG controllers, 20 s, heading step;
- batch_runs_per_s: the first case over 20,000 friction levels in one call (all cores);
- python_control_ratio: the same closed loop run with python-control's
  input_output_response (called once per sample with the held command; its plant
  models stick-slip friction by the Karnopp band |psi_dot| < 1e-6), time over ours, and
  the largest heading difference between the two;
- accuracy_rad: largest heading and roll difference over 20 s from a solve_ivp reference
  (DOP853, rtol 1e-10, friction events located), for the linear case and the full case;
- bytes_per_summary_run: memory per run of a summary-only batch (and, printed, of a run
  with full time histories).

Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
import timeit
import warnings

import control
import numpy as np

from unicyclist.design.spec import thesis_spec
from unicyclist.params import preset
from unicyclist.sim import batch, loop, reference, scenarios
from unicyclist.sim.friction import YawFriction


def best(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def python_control_run(sim: loop.Simulation) -> tuple[np.ndarray, float]:
    """The same loop with python-control: one input_output_response per sample."""
    plant = sim.plant
    A, B = plant.matrices
    yaw, fidx = plant.index("psi_dot"), plant.input_index("F")
    Fk, Fs = sim.friction.kinematic, sim.friction.stiction
    b = B[:, fidx]

    def upd(t, x, u, params):
        d = A @ x + B @ u
        if abs(x[yaw]) < 1e-6:  # Karnopp stick band
            F = -d[yaw] / b[yaw]
            if abs(F) <= Fs:
                return d + F * b
            return d + Fk * np.sign(F) * b  # breaks free: kinematic level opposes the drive
        return d - Fk * np.sign(x[yaw]) * b

    sys = control.nlsys(upd, None, states=plant.n, inputs=plant.m, outputs=plant.n)
    from unicyclist.sim.reference import _unpack

    Phi, Gam, C, D, gather, scatter = _unpack(sim.controller.constants)
    z = np.zeros(Phi.shape[0])
    x = sim.x0.copy()
    T = sim.settings.sample_period
    out = [x.copy()]
    t0 = time.perf_counter()
    for k in range(sim.n_steps):
        v = np.concatenate([sim.references[k], x])[gather]
        u = np.zeros(plant.m)
        u[scatter] += C @ z + D @ v
        z = Phi @ z + Gam @ v
        resp = control.input_output_response(
            sys,
            [0.0, T],
            np.column_stack([u, u]),
            x,
            solve_ivp_method="RK45",
            solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-10},
        )
        x = np.asarray(resp.states)[:, -1].copy()
        out.append(x.copy())
    return np.array(out), time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="speed, accuracy and memory of the simulator")
    ap.add_argument("--runs", type=int, default=20000, help="runs of the batch (default 20000)")
    ap.add_argument("--repeat", type=int, default=5, help="timing repeats (default 5)")
    ap.add_argument(
        "--no-python-control", action="store_true", help="skip the python-control comparison"
    )
    args = ap.parse_args(argv)
    if args.runs < 10 or args.repeat < 1:
        ap.error("--runs must be at least 10 and --repeat at least 1")
    warnings.simplefilter("ignore")
    p, s = preset(), thesis_spec()
    friction = YawFriction(kinematic=0.5, stiction=0.75)
    lin = scenarios.build("heading-stick-slip", p, s, duration=20.0, friction=friction)
    full = scenarios.build("fig-4.8.2.5", p, s, plant="full", duration=20.0)

    t = time.perf_counter()
    r_lin = loop.simulate(lin)
    r_full = loop.simulate(full)
    print(f"first calls (compile or load from cache): {time.perf_counter() - t:.1f} s")
    rep = args.repeat
    linear_ms = 1e3 * best(lambda: loop.simulate(lin), 20, rep)
    full_ms = 1e3 * best(lambda: loop.simulate(full), 5, rep)
    rk4 = lin.with_(settings=loop.LoopSettings(integrator="rk4"))
    rk4_ms = 1e3 * best(lambda: loop.simulate(rk4), 10, rep)
    print(
        f"linear lateral + LQG heading loop, stick-slip, 20 s: {linear_ms:.2f} ms/run "
        f"({len(r_lin.events)} friction events; {rk4_ms:.2f} ms with RK4 substeps)"
    )
    print(f"full nonlinear, both LQG controllers, 20 s: {full_ms:.2f} ms/run")

    # batch over friction levels
    R = args.runs
    kin = np.linspace(0.0, 1.0, R)
    batch.run_batch(lin, kinematic=kin[:10], stiction=1.5 * kin[:10], progress=False)
    t = time.perf_counter()
    b = batch.run_batch(lin, kinematic=kin, stiction=1.5 * kin)
    dt = time.perf_counter() - t
    runs_per_s = R / dt
    print(f"batch of {R} linear runs (summary only): {dt:.2f} s, {runs_per_s:.0f} runs/s")
    per_summary = b.bytes_per_run
    full_hist = (
        r_lin.states.nbytes + r_lin.estimates.nbytes + r_lin.commands.nbytes
        + r_lin.applied.nbytes + r_lin.friction_torque.nbytes + r_lin.friction_mode.nbytes
        + r_lin.time.nbytes
    )  # fmt: skip
    print(
        f"memory per run: {per_summary:.0f} B summary only ({per_summary * 1e5 / 2**20:.1f} "
        f"MiB per 100,000 runs), {full_hist / 1024:.0f} KiB with full time histories"
    )

    # python-control baseline
    ip, jr = lin.plant.index("psi"), lin.plant.index("phi")
    ratio = float("nan")
    if not args.no_python_control:
        X_pc, t_pc = python_control_run(lin)
        agree = float(np.max(np.abs(X_pc[:, ip] - r_lin.states[:, ip])))
        ratio = t_pc / (linear_ms / 1e3)
        roll = float(np.max(np.abs(X_pc[:, jr] - r_lin.states[:, jr])))
        print(
            f"python-control input_output_response, same loop: {t_pc:.2f} s, ratio "
            f"{ratio:.0f}; heading agreement {agree:.2e} rad, roll {roll:.2e} rad"
        )
        smooth = lin.with_(friction=YawFriction())
        X_s, _ = python_control_run(smooth)
        agree_s = float(np.max(np.abs(X_s[:, ip] - loop.simulate(smooth).states[:, ip])))
        print(
            f"  without Coulomb friction the two agree to {agree_s:.2e} rad in heading (the "
            "difference above is the Karnopp band against located stick-slip events)"
        )

    # accuracy against a tight reference
    errs = []
    for sim, r in ((lin, r_lin), (full, r_full)):
        X_ref, _ = reference.reference_states(sim)
        i, j = sim.plant.index("psi"), sim.plant.index("phi")
        e = max(np.max(np.abs(r.states[:, i] - X_ref[:, i])),
                np.max(np.abs(r.states[:, j] - X_ref[:, j])))  # fmt: skip
        errs.append(float(e))
        print(f"accuracy vs solve_ivp rtol 1e-10 ({sim.plant.kind}): {e:.2e} rad")
    X_ref, _ = reference.reference_states(rk4)
    e_rk4 = float(np.max(np.abs(loop.simulate(rk4).states[:, ip] - X_ref[:, ip])))
    print(f"accuracy of the RK4 path on the linear case: {e_rk4:.2e} rad")

    print(
        json.dumps(
            {
                "linear_ms": round(linear_ms, 3),
                "full_ms": round(full_ms, 3),
                "batch_runs_per_s": round(runs_per_s, 1),
                "python_control_ratio": None if ratio != ratio else round(ratio, 1),
                "accuracy_rad": max(errs),
                "bytes_per_summary_run": round(per_summary, 1),
                "batch_runs": R,
            }
        )
    )


if __name__ == "__main__":
    main()
