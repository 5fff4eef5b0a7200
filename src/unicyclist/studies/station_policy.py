"""Training the learned station policy: imitating the MPC with DAgger, on Dask.

The teacher is the desktop station keeper (:mod:`unicyclist.controllers.station`: the
EKF on the full model and the real-time nonlinear MPC, its model compiled to C), told
the middle of the friction range; the student is the network of
:class:`unicyclist.controllers.policy.StationPolicy`, fitted by scikit-learn's
``MLPRegressor`` (two tanh layers, Adam, seeded) on standardised inputs and outputs.

DAgger (Ross, Gordon and Bagnell 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning"): ``expert`` rollouts of the teacher first, then
``rounds`` rounds of ``rollouts`` rollouts in which the student drives (or, with
probability ``beta`` of each call, the teacher) while the teacher labels every state
visited, its EKF fed the torques actually applied; each round refits on all the data so
far. The student thus learns the states its own mistakes lead to, which plain behaviour
cloning never sees. Every rollout holds the robot on the full plant (chapter 2 sensor
noise, motor lags, the torque limits, stick-slip yaw friction drawn uniformly up to the
setup's kinematic level, stiction :data:`~unicyclist.sim.friction.STICTION_RATIO` times
it) from a seeded roll and pitch within ``tilt_deg``. The rollouts of a round run on a
Dask cluster (:func:`unicyclist.studies.campaign.dask_client`); results come back in
seed order, so that a seed gives the same policy on any number of workers.

Why scikit-learn: the network is small (two layers of 64), the data a few ten thousand
samples, and the training must run on a CPU in minutes from a seed; scikit-learn's
``MLPRegressor`` is a well-kept, dependency-light implementation whose fit is
deterministic for a ``random_state``, and its weights are plain arrays that the compiled
step and the C export read directly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from unicyclist import checks
from unicyclist.controllers.policy import StationPolicy, features, robot_fingerprint
from unicyclist.errors import DesignError, ParameterError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import Parameters
from unicyclist.sim.friction import STICTION_RATIO, YawFriction

__all__ = [
    "MASSES_AND_INERTIAS",
    "PolicyTraining",
    "evaluate_policy",
    "fit_policy",
    "rollout",
    "train_station_policy",
]

_I = {n: i for i, n in enumerate(NONLINEAR_STATES)}
_TEACHERS: dict[Any, Any] = {}


@dataclass(frozen=True)
class PolicyTraining:
    """How a station policy is trained (see the module docstring)."""

    expert: int = 40
    """Teacher rollouts before the first fit."""
    rounds: int = 5
    """DAgger rounds."""
    rollouts: int = 30
    """Rollouts per round."""
    duration: float = 10.0
    """Length of the teacher's and the first two rounds' rollouts, s."""
    later_duration: float = 30.0
    """Length of the rollouts of the rounds after the second, s (a student that falls
    late is trained on longer holds)."""
    betas: tuple[float, ...] = (0.5, 0.2)
    """Share of the teacher's calls in the first rounds (0 after them)."""
    hidden: tuple[int, int] = (64, 64)
    tilt_deg: float = 2.0
    """Bound of the uniform initial roll and pitch, degrees."""
    model_error: float = 0.1
    """Each mass and inertia of a rollout's plant is the robot's times a factor drawn
    uniformly in ``1 +- model_error`` (the teacher knows only the robot's)."""
    computation_delay: float = 0.001
    """Of every rollout's loop, s (each command reaches the motors this long after its
    sample)."""
    max_iter: int = 400
    """Training epochs of each fit (the fit's budget)."""
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("expert", "rounds", "rollouts", "max_iter"):
            v = checks.integer_at_least(
                f"policy training: {name}",
                getattr(self, name),
                0 if name == "rounds" else 1,
                error=DesignError,
            )
            object.__setattr__(self, name, v)
        for name in ("duration", "later_duration", "tilt_deg"):
            x = checks.positive(f"policy training: {name}", getattr(self, name), error=DesignError)
            object.__setattr__(self, name, x)
        e = checks.nonnegative("policy training: model_error", self.model_error, error=DesignError)
        if not e < 0.5:
            raise DesignError(f"policy training: model_error = {e!r} must be below 0.5")
        if len(self.hidden) != 2 or any(int(h) < 1 for h in self.hidden):
            raise DesignError(f"policy training: hidden = {self.hidden!r} must be two sizes >= 1")

    def beta(self, r: int) -> float:
        """Teacher share of round ``r`` (1-based)."""
        return float(self.betas[r - 1]) if r <= len(self.betas) else 0.0


def _teacher(setup: Any, model_friction: float) -> tuple[Any, Any, int]:
    """The teacher's MPC and EKF (built once per process and conditions) and the samples
    per call."""
    from unicyclist.controllers.ekf import StationEKF
    from unicyclist.controllers.nmpc import MPCSettings, RealTimeMPC
    from unicyclist.controllers.station import MEASURED_STATES

    p, T = setup.params, setup.settings.sample_period
    key = (
        robot_fingerprint(p),
        T,
        repr(sorted(setup.sensors.to_dict().items())),
        repr(sorted(setup.limits.items())),
        model_friction,
    )
    if key not in _TEACHERS:
        ms = MPCSettings.for_robot(p, T, compiled=True)
        mpc = RealTimeMPC(p, setup.limits, model_friction, ms)
        meas = {k: float(setup.sensors.noise_std.get(k, 0.0)) for k in MEASURED_STATES}
        ekf = StationEKF(p, T, meas, model_friction, None, compiled=True)
        _TEACHERS[key] = (mpc, ekf, max(1, round(ms.interval / T)))
    return _TEACHERS[key]


class _Labeller:
    """One rollout's controller: the student or the teacher drives; the teacher labels
    each call of the network when ``label``."""

    def __init__(
        self,
        setup: Any,
        model_friction: float,
        student: StationPolicy | None,
        beta: float,
        seed: int,
        label: bool,
    ) -> None:
        self.setup, self.student, self.beta, self.label = setup, student, beta, label
        self.rng = np.random.default_rng([seed, 11])
        self.mpc, self.ekf, self.every = _teacher(setup, model_friction)
        self.T, self.r_w = setup.settings.sample_period, setup.params.r_w
        self.X: list[np.ndarray] = []
        self.U: list[np.ndarray] = []

    def reset(self, x0: np.ndarray) -> None:
        from unicyclist.controllers.station import MEASURED_STATES

        self.mpc.reset()
        self.ekf.reset(x0)
        self._meas = [_I[k] for k in MEASURED_STATES]
        self.k = 0
        self.u = np.zeros(2)
        self.pos = np.zeros(2)  # dead reckoning, as the compiled policy does it

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        if self.k > 0:
            self.ekf.predict(self.u)
            v = self.T * self.r_w * y[_I["Omega"]]
            self.pos += v * np.array([math.cos(y[_I["psi"]]), math.sin(y[_I["psi"]])])
        self.ekf.update(np.asarray(y, float)[self._meas])
        if self.k % self.every == 0:
            f = features(y, self.pos)
            teach = None
            if self.label or self.student is None:
                teach = np.asarray(self.mpc.solve(self.ekf.x, np.zeros(12), 1.0).command, float)
                self.X.append(f)
                self.U.append(teach)
            if self.student is None or self.rng.random() < self.beta:
                assert teach is not None
                self.u = teach
            else:
                self.u = self.student.command(f)
        self.k += 1
        return self.u


MASSES_AND_INERTIAS = (
    *tuple(f"{kind}{part}" for part in ("W", "F", "T") for kind in ("I1_", "I2_", "I3_")),
    "m_w",
    "m_f",
    "m_t",
)
"""The parameters a rollout's plant draws around the robot's (``model_error``)."""


def _draw(
    setup: Any, seed: int, tilt_deg: float, model_error: float
) -> tuple[Parameters, YawFriction, np.ndarray]:
    """A rollout's plant robot, friction (uniform up to the setup's level) and initial
    state."""
    rng = np.random.default_rng([seed, 7])
    k = rng.uniform(0.0, setup.friction.kinematic)
    x0 = np.zeros(len(NONLINEAR_STATES))
    x0[_I["theta"]] = math.radians(rng.uniform(-tilt_deg, tilt_deg))
    x0[_I["phi"]] = math.radians(rng.uniform(-tilt_deg, tilt_deg))
    p = setup.params
    if model_error > 0:
        for _ in range(100):  # redraw a combination that is not a physical body
            f = rng.uniform(1.0 - model_error, 1.0 + model_error, len(MASSES_AND_INERTIAS))
            try:
                p = setup.params.replace(
                    **{
                        n: getattr(setup.params, n) * v
                        for n, v in zip(MASSES_AND_INERTIAS, f, strict=False)
                    }
                )
                break
            except ParameterError:
                continue
    return p, YawFriction(kinematic=k, stiction=STICTION_RATIO * k), x0


def rollout(
    setup: Any,
    student: StationPolicy | None,
    beta: float,
    seed: int,
    duration: float,
    training: PolicyTraining,
) -> dict[str, Any]:
    """One seeded training rollout: the labelled data, whether it fell, its drift."""
    from unicyclist.sim.station import run_python_loop

    plant, friction, x0 = _draw(setup, seed, training.tilt_deg, training.model_error)
    model_friction = 0.5 * setup.friction.kinematic
    c = _Labeller(replace(setup, friction=friction), model_friction, student, beta, seed, True)
    run = run_python_loop(
        plant,
        c,
        duration,
        x0,
        friction=friction,
        sensors=setup.sensors,
        actuators=setup.actuators,
        settings=setup.settings,
        seed=seed,
        controller_initial=np.zeros(len(NONLINEAR_STATES)),
    )
    return {
        "X": np.array(c.X, float).reshape(-1, 9),
        "U": np.array(c.U, float).reshape(-1, 2),
        "fell": bool(run.fell),
        "drift": float(run.drift().max()),
        "every": c.every,
    }


def fit_policy(
    X: np.ndarray,
    U: np.ndarray,
    setup: Any,
    every: int,
    training: PolicyTraining,
    seed: int,
    info: dict[str, Any] | None = None,
) -> StationPolicy:
    """Fit the network to the labelled calls ``X -> U`` (one fit, seeded)."""
    import warnings

    from sklearn.neural_network import MLPRegressor
    from sklearn.preprocessing import StandardScaler

    sx, su = StandardScaler().fit(X), StandardScaler().fit(U)
    net = MLPRegressor(
        hidden_layer_sizes=tuple(int(h) for h in training.hidden),
        activation="tanh",
        max_iter=training.max_iter,
        random_state=seed,
        alpha=1e-4,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the epoch cap is the training budget
        net.fit(sx.transform(X), su.transform(U))
    lo, hi = X.min(axis=0), X.max(axis=0)
    widen = 0.1 * (hi - lo)
    lim = setup.limits
    return StationPolicy(
        weights=tuple(np.asarray(w, float) for w in net.coefs_),  # type: ignore[arg-type]
        biases=tuple(np.asarray(b, float) for b in net.intercepts_),  # type: ignore[arg-type]
        x_mean=sx.mean_,
        x_scale=sx.scale_,
        x_lo=lo - widen,
        x_hi=hi + widen,
        u_mean=su.mean_,
        u_scale=su.scale_,
        limits=np.array([lim["Gamma_w"], lim["Gamma_t"]], float),
        sample_period=float(setup.settings.sample_period),
        every=int(every),
        wheel_radius=float(setup.params.r_w),
        robot=robot_fingerprint(setup.params),
        info=dict(info or {}),
    )


def train_station_policy(
    params: Parameters,
    setup: Any = None,
    *,
    training: PolicyTraining | None = None,
    workers: int = 2,
    client: Any = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> StationPolicy:
    """Train a station policy for ``params`` by DAgger on Dask (module docstring).

    Parameters
    ----------
    params
        The robot.
    setup
        The plant-side conditions of the holds
        (:class:`~unicyclist.sim.scenarios.station.StationSetup`; default
        :func:`~unicyclist.sim.scenarios.station.station_setup` with the ``thesis``
        preset for the thesis robot, else ``robot``: its motors' peak torques and the
        friction scaled to it). Its friction is the top of the drawn range.
    training
        Rollout counts, lengths, network size, seed.
    workers
        Local Dask workers when no ``client`` is given.
    client
        A ``distributed.Client`` to run the rollouts on.
    progress
        Called with one dictionary per round (round, samples, falls, seconds).

    Returns
    -------
    StationPolicy
        Its ``info`` records the training and the rounds.
    """
    from unicyclist.params import preset
    from unicyclist.sim.scenarios.station import station_setup
    from unicyclist.studies.campaign import dask_client

    tr = training or PolicyTraining()
    if setup is None:
        thesis = robot_fingerprint(params) == robot_fingerprint(preset("thesis"))
        setup = station_setup(params, "thesis" if thesis else "robot")
    setup = replace(setup, settings=replace(setup.settings, computation_delay=tr.computation_delay))
    t0 = time.perf_counter()
    log: list[dict[str, Any]] = []

    def run_all(c: Any) -> StationPolicy:
        def batch(student: StationPolicy | None, beta: float, seeds: list[int], dur: float) -> Any:
            n = len(seeds)
            futs = c.map(
                rollout,
                [setup] * n,
                [student] * n,
                [beta] * n,
                seeds,
                [dur] * n,
                [tr] * n,
                pure=False,
            )
            return c.gather(futs)

        base = 1_000_000 * tr.seed
        data = batch(None, 1.0, [base + i for i in range(tr.expert)], tr.duration)
        every = data[0]["every"]
        X = np.vstack([d["X"] for d in data])
        U = np.vstack([d["U"] for d in data])
        student = fit_policy(X, U, setup, every, tr, tr.seed)
        for r in range(1, tr.rounds + 1):
            seeds = [base + 1000 * r + i for i in range(tr.rollouts)]
            dur = tr.duration if r <= 2 else tr.later_duration
            data = batch(student, tr.beta(r), seeds, dur)
            X = np.vstack([X, *[d["X"] for d in data]])
            U = np.vstack([U, *[d["U"] for d in data]])
            student = fit_policy(X, U, setup, every, tr, tr.seed + r)
            log.append(
                {
                    "round": r,
                    "beta": tr.beta(r),
                    "samples": len(X),
                    "fell": int(sum(d["fell"] for d in data)),
                    "max_drift_m": float(max(d["drift"] for d in data)),
                    "seconds": round(time.perf_counter() - t0, 1),
                }
            )
            if progress is not None:
                progress(log[-1])
        import sklearn

        info = {
            "method": "DAgger imitation of the real-time nonlinear MPC",
            "training": {**asdict(tr), "hidden": list(tr.hidden), "betas": list(tr.betas)},
            "conditions": {
                "sample_period": setup.settings.sample_period,
                "computation_delay": setup.settings.computation_delay,
                "limits": dict(setup.limits),
                "friction_max": setup.friction.kinematic,
                "model_friction": 0.5 * setup.friction.kinematic,
                "sensors": setup.sensors.to_dict(),
                "actuators": setup.actuators.to_dict(),
            },
            "rounds": log,
            "samples": len(X),
            "train_seconds": round(time.perf_counter() - t0, 1),
            "scikit_learn": sklearn.__version__,
        }
        return replace(student, info=info)

    if client is not None:
        return run_all(client)
    with dask_client(workers=workers) as c:
        return run_all(c)


def evaluate_policy(
    policy: StationPolicy,
    params: Parameters,
    setup: Any = None,
    *,
    runs: int = 200,
    duration: float = 60.0,
    radius: float = 0.1,
    training: PolicyTraining | None = None,
    seed: int = 1_000_000_007,
) -> dict[str, Any]:
    """Held-out holds of ``policy`` in the compiled engine, drawn as the training's are
    (friction, initial tilt, mass and inertia errors, computation delay) from seeds the
    training never used: how many hold, how many stay within ``radius``.

    Returns
    -------
    dict
        ``runs``, ``held``, ``within``, ``success`` (share within ``radius``),
        ``wilson_low`` (its 95 % Wilson lower bound), ``max_drift_m`` (of the runs that
        held; None when none did), ``radius_m``, ``duration_s``.
    """
    from unicyclist.params import preset
    from unicyclist.sim.station import run_compiled_loop
    from unicyclist.studies.campaign.summary import wilson

    tr = training or PolicyTraining()
    if setup is None:
        from unicyclist.sim.scenarios.station import station_setup

        thesis = robot_fingerprint(params) == robot_fingerprint(preset("thesis"))
        setup = station_setup(params, "thesis" if thesis else "robot")
    setup = replace(setup, settings=replace(setup.settings, computation_delay=tr.computation_delay))
    policy.check_robot(params)
    held = within = 0
    drifts = []
    for i in range(runs):
        plant, friction, x0 = _draw(setup, seed + i, tr.tilt_deg, tr.model_error)
        run = run_compiled_loop(
            plant,
            policy,
            duration,
            x0,
            friction=friction,
            sensors=setup.sensors,
            actuators=setup.actuators,
            settings=setup.settings,
            seed=seed + i,
        )
        if not run.fell:
            held += 1
            d = float(run.drift().max())
            drifts.append(d)
            within += d <= radius
    lo, _ = wilson(within, runs)
    return {
        "runs": runs,
        "held": held,
        "within": within,
        "success": within / runs,
        "wilson_low": lo,
        "max_drift_m": max(drifts) if drifts else None,
        "radius_m": radius,
        "duration_s": duration,
    }
