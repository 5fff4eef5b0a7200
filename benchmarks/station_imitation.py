"""Imitating the station-keeping MPC: a policy of fixed cost per call, learned by DAgger.

A feasibility study for issue 25 (station keeping on the robot's own computer). The
teacher is the desktop station keeper (:mod:`unicyclist.controllers.station`: the EKF on
the full model and the real-time nonlinear MPC, compiled); the student is a small
multilayer perceptron (scikit-learn ``MLPRegressor``, two tanh layers of 64) from nine
yaw-invariant features of what the robot measures to the two motor torques, called at
the MPC's interval (0.05 s on the thesis robot) and clipped to the torque limits:

    Omega, theta_dot, theta, phi_dot, phi, psi_dot, eta_dot (measured, with the chapter 2
    noise unless --noise ideal), and the contact point's offset from the hold point in
    the heading frame, dead-reckoned by the student itself from the measured wheel rate
    and heading (x' = r_w Omega cos psi, y' = r_w Omega sin psi).

Its cost is fixed: 9 x 64 + 64 x 64 + 64 x 2 multiply-adds and 128 tanh per call, no
iteration. Training (DAgger, Ross, Gordon and Bagnell 2011): ``--expert`` rollouts of the
teacher, then ``--rounds`` rounds of ``--rollouts`` rollouts in which the student (or, with
probability beta, the teacher) drives and the teacher labels every state visited (its
EKF fed the torques actually applied), each round refitting on all the data. Every
rollout is 10 s on the full plant (motor lags, stick-slip yaw friction drawn uniformly
up to 2 N m kinematic, stiction 1.5 times it, the teacher's models assuming 1 N m; the
thesis preset's 4 and 1 N m limits), from
a seeded roll and pitch within +-2 deg; the rollouts of a round run on a local Dask
cluster. Evaluation: ``--eval`` held-out seeds of ``--eval-duration`` s, student alone and
teacher alone on the same draws.

Run ``nice -n 10 python benchmarks/station_imitation.py [--noise thesis|ideal]
[--expert 40] [--rounds 3] [--rollouts 30] [--later-duration 10] [--eval 20]
[--eval-duration 30]
[--workers 2] [--out DIR]``: it writes ``results.json`` and ``station_imitation.png``
into ``--out`` (default ``build/benchmarks/station_imitation``) and ends with one line of
JSON. The first run compiles the MPC's model to C (about a minute, cached).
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
DURATION = 10.0
"""Length of each training rollout, s."""
TILT_DEG = 2.0
FRICTION_MAX = 2.0
MODEL_FRICTION = 0.5 * FRICTION_MAX
"""The kinematic friction in the teacher's models, N m (the middle of the drawn range)."""
HIDDEN = (64, 64)

_TEACHERS: dict[str, Any] = {}


def _setup(noise: bool) -> Any:
    from unicyclist.params import preset
    from unicyclist.sim.scenarios.station import station_setup

    return station_setup(preset("thesis"), "thesis", noise=noise)


def _index(name: str) -> int:
    from unicyclist.mechanics.models import NONLINEAR_STATES

    return NONLINEAR_STATES.index(name)


class Student:
    """The policy: features of the measurements (and its own dead reckoning) to torques."""

    def __init__(self, model: Any, sx: Any, su: Any, limits: np.ndarray, r_w: float) -> None:
        self.model, self.sx, self.su, self.limits, self.r_w = model, sx, su, limits, r_w
        W = [*model.coefs_]
        b = [*model.intercepts_]
        # the forward pass written out (what firmware would do): scaled input, two tanh
        # layers, a linear output, unscaled and clipped
        self.W, self.b = W, b

    def __call__(self, f: np.ndarray) -> np.ndarray:
        h = (f - self.sx.mean_) / self.sx.scale_
        for W, b in zip(self.W[:-1], self.b[:-1], strict=True):
            h = np.tanh(h @ W + b)
        u = (h @ self.W[-1] + self.b[-1]) * self.su.scale_ + self.su.mean_
        return np.clip(u, -self.limits, self.limits)


class Rollout:
    """One rollout's controller: the student or the teacher drives; the teacher (its EKF
    fed the applied torques, its MPC) labels each call when ``label``."""

    def __init__(self, setup: Any, student: Student | None, beta: float, seed: int, label: bool):
        self.setup, self.student, self.beta, self.label = setup, student, beta, label
        self.rng = np.random.default_rng(seed)
        self.mpc, self.ekf, self.every, self.r_w = _teacher(setup)
        self.X: list[np.ndarray] = []
        self.U: list[np.ndarray] = []
        self.position_error = 0.0

    def reset(self, x0: np.ndarray) -> None:
        self.mpc.reset()
        self.ekf.reset(x0)
        self.k = 0
        self.u = np.zeros(2)
        self.pos = np.zeros(2)  # dead-reckoned contact point (the hold point is the start)

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        from unicyclist.controllers.station import MEASURED_STATES

        if self.k > 0:
            self.ekf.predict(self.u)
            T = self.setup.settings.sample_period
            v = self.r_w * y[_index("Omega")]
            self.pos += T * v * np.array([math.cos(y[_index("psi")]), math.sin(y[_index("psi")])])
        self.ekf.update(np.asarray(y, float)[[_index(k) for k in MEASURED_STATES]])
        true_pos = y[[_index("x"), _index("y")]]  # unmeasured: the loop passes the truth
        self.position_error = max(self.position_error, float(np.hypot(*(self.pos - true_pos))))
        if self.k % self.every == 0:
            f = features(y, self.pos)
            ue = None
            if self.label or self.student is None:
                ref = np.zeros(12)
                xh = self.ekf.x
                ue = np.asarray(self.mpc.solve(xh, ref, 1.0).command, float)
                self.X.append(f)
                self.U.append(ue)
            if self.student is None or self.rng.random() < self.beta:
                self.u = ue
            else:
                self.u = self.student(f)
        self.k += 1
        return self.u


def features(y: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The nine yaw-invariant features (see the module docstring)."""
    c, s = math.cos(y[_index("psi")]), math.sin(y[_index("psi")])
    dx, dy = pos
    return np.array(
        [
            y[_index("Omega")],
            y[_index("theta_dot")],
            y[_index("theta")],
            y[_index("phi_dot")],
            y[_index("phi")],
            y[_index("psi_dot")],
            y[_index("eta_dot")],
            c * dx + s * dy,
            -s * dx + c * dy,
        ]
    )


def _teacher(setup: Any) -> Any:
    """The teacher's MPC and EKF, built once per process (the MPC's model compiled)."""
    key = repr(setup.sensors.to_dict())
    if key not in _TEACHERS:
        from unicyclist.controllers.ekf import StationEKF
        from unicyclist.controllers.nmpc import MPCSettings, RealTimeMPC
        from unicyclist.controllers.station import MEASURED_STATES

        p, T = setup.params, setup.settings.sample_period
        ms = MPCSettings.for_robot(p, T, compiled=True)
        # the teacher knows the middle of the friction range, not each rollout's level
        mpc = RealTimeMPC(p, setup.limits, MODEL_FRICTION, ms)
        meas = {k: float(setup.sensors.noise_std.get(k, 0.0)) for k in MEASURED_STATES}
        ekf = StationEKF(p, T, meas, MODEL_FRICTION, None, compiled=True)
        _TEACHERS[key] = (mpc, ekf, round(ms.interval / T), p.r_w)
    return _TEACHERS[key]


def rollout(noise: bool, student: Student | None, beta: float, seed: int, duration: float,
            label: bool = True) -> dict[str, Any]:  # fmt: skip
    """One seeded rollout: its data, whether it fell, its drift and dead-reckoning error."""
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.station import run_python_loop

    setup = _setup(noise)
    rng = np.random.default_rng([seed, 7])
    k = rng.uniform(0.0, FRICTION_MAX)
    setup = replace(setup, friction=YawFriction(kinematic=k, stiction=1.5 * k))
    x0 = np.zeros(12)
    x0[_index("theta")] = math.radians(rng.uniform(-TILT_DEG, TILT_DEG))
    x0[_index("phi")] = math.radians(rng.uniform(-TILT_DEG, TILT_DEG))
    c = Rollout(setup, student, beta, seed, label)
    run = run_python_loop(
        setup.params, c, duration, x0, friction=setup.friction, sensors=setup.sensors,
        actuators=setup.actuators, settings=setup.settings, seed=seed,
        controller_initial=np.zeros(12),
    )  # fmt: skip
    return {
        "X": np.array(c.X).reshape(-1, 9),
        "U": np.array(c.U).reshape(-1, 2),
        "fell": bool(run.fell),
        "t_end": float(run.t_end),
        "drift": float(run.drift().max()),
        "position_error": c.position_error,
        "states": run.states if not label else None,
        "commands": run.commands if not label else None,
    }


def fit(X: np.ndarray, U: np.ndarray, seed: int, limits: np.ndarray, r_w: float) -> Student:
    from sklearn.neural_network import MLPRegressor
    from sklearn.preprocessing import StandardScaler

    sx, su = StandardScaler().fit(X), StandardScaler().fit(U)
    m = MLPRegressor(hidden_layer_sizes=HIDDEN, activation="tanh", max_iter=400,
                     random_state=seed, alpha=1e-4)  # fmt: skip
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the iteration cap is the training budget
        m.fit(sx.transform(X), su.transform(U))
    return Student(m, sx, su, limits, r_w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", choices=("thesis", "ideal"), default="thesis")
    ap.add_argument("--expert", type=int, default=40, help="teacher rollouts first")
    ap.add_argument("--rounds", type=int, default=3, help="DAgger rounds")
    ap.add_argument("--rollouts", type=int, default=30, help="rollouts per round")
    ap.add_argument("--later-duration", type=float, default=DURATION,
                    help="length of the rollouts of the rounds after the second, s (default "
                         "10: a student that falls after the training length is trained "
                         "on longer holds with more)")  # fmt: skip
    ap.add_argument("--eval", type=int, default=20, help="held-out evaluation seeds")
    ap.add_argument("--eval-duration", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks" / "station_imitation")
    a = ap.parse_args()
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    noise = a.noise == "thesis"
    setup = _setup(noise)
    limits = np.array([setup.limits["Gamma_w"], setup.limits["Gamma_t"]])
    from unicyclist.studies.campaign import dask_client

    t0 = time.perf_counter()
    log: list[dict[str, Any]] = []
    with dask_client(workers=a.workers) as client:
        def batch(student: Student | None, beta: float, seeds: list[int], duration: float,
                  label: bool = True) -> list[dict[str, Any]]:  # fmt: skip
            futs = client.map(rollout, [noise] * len(seeds), [student] * len(seeds),
                              [beta] * len(seeds), seeds, [duration] * len(seeds),
                              [label] * len(seeds), pure=False)  # fmt: skip
            return client.gather(futs)

        data = batch(None, 1.0, list(range(a.expert)), DURATION)
        X = np.vstack([d["X"] for d in data])
        U = np.vstack([d["U"] for d in data])
        student = fit(X, U, 0, limits, setup.params.r_w)
        betas = [0.5, 0.2] + [0.0] * max(0, a.rounds - 2)
        for r in range(1, a.rounds + 1):
            seeds = [1000 * r + i for i in range(a.rollouts)]
            data = batch(student, betas[r - 1], seeds, DURATION if r <= 2 else a.later_duration)
            X = np.vstack([X, *[d["X"] for d in data]])
            U = np.vstack([U, *[d["U"] for d in data]])
            fell = sum(d["fell"] for d in data)
            student = fit(X, U, r, limits, setup.params.r_w)
            log.append({"round": r, "beta": betas[r - 1], "samples": len(X), "fell": fell,
                        "seconds": time.perf_counter() - t0})  # fmt: skip
            print(json.dumps(log[-1]), flush=True)
        train_s = time.perf_counter() - t0
        seeds = [100_000 + i for i in range(a.eval)]
        ev_student = batch(student, 0.0, seeds, a.eval_duration, label=False)
        ev_teacher = batch(None, 1.0, seeds, a.eval_duration, label=True)

    def stats(ev: list[dict[str, Any]]) -> dict[str, Any]:
        held = [not d["fell"] for d in ev]
        drift = [d["drift"] for d in ev if not d["fell"]]
        return {
            "held": int(sum(held)),
            "runs": len(ev),
            "max_drift_m": float(max(drift)) if drift else math.nan,
            "median_drift_m": float(np.median(drift)) if drift else math.nan,
            "within_0_1_m": int(sum(1 for d in ev if not d["fell"] and d["drift"] <= 0.1)),
            "fall_times_s": [d["t_end"] for d in ev if d["fell"]],
            "dead_reckoning_error_m": float(max(d["position_error"] for d in ev)),
        }

    s_st, s_te = stats(ev_student), stats(ev_teacher)
    results = {"student": s_st, "teacher": s_te, "rounds": log, "samples": len(X),
               "train_seconds": train_s, "noise": a.noise}  # fmt: skip
    (out / "results.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    figure(ev_student, out / "station_imitation.png", a, s_st, s_te)
    macs = 9 * HIDDEN[0] + HIDDEN[0] * HIDDEN[1] + HIDDEN[1] * 2
    print(json.dumps({
        "student_held": s_st["held"], "student_within_0_1_m": s_st["within_0_1_m"],
        "teacher_held": s_te["held"], "teacher_within_0_1_m": s_te["within_0_1_m"],
        "runs": a.eval, "eval_duration_s": a.eval_duration,
        "student_max_drift_m": s_st["max_drift_m"], "teacher_max_drift_m": s_te["max_drift_m"],
        "multiply_adds_per_call": macs, "tanh_per_call": sum(HIDDEN), "samples": len(X),
        "noise": a.noise, "rounds": a.rounds, "later_duration_s": a.later_duration,
        "train_seconds": round(train_s, 1),
        "seconds": round(time.perf_counter() - t0, 1),
    }))  # fmt: skip


def figure(ev: list[dict[str, Any]], path: Path, a: Any, s_st: dict, s_te: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    T = _setup(False).settings.sample_period
    for d in ev:
        X = d["states"]
        t = np.arange(X.shape[0]) * T
        ax.plot(t, np.degrees(X[:, _index("phi")]), lw=0.6, color="C3" if d["fell"] else "C0")
        bx.plot(X[:, _index("x")] - X[0, _index("x")], X[:, _index("y")] - X[0, _index("y")],
                lw=0.6, color="C3" if d["fell"] else "C0")  # fmt: skip
    ax.set_xlabel("time (s)")
    ax.set_ylabel("roll (deg)")
    ax.set_title(f"Learned policy alone: {s_st['held']}/{s_st['runs']} held "
                 f"(teacher {s_te['held']}/{s_te['runs']}), {a.noise} sensors", fontsize=9)  # fmt: skip
    ax.grid(alpha=0.3)
    bx.set_xlabel("x (m)")
    bx.set_ylabel("y (m)")
    bx.set_aspect("equal", adjustable="datalim")
    bx.set_title("contact point from the hold point (red: fell)", fontsize=9)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
