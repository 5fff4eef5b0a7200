"""Seeded full-plant rides over an envelope, and whether each one succeeded.

A *ride* starts upright rolling at wheel speed ``W`` with a small initial roll and pitch,
commands that speed, steps the heading command by ``heading_step`` at ``step_time`` and
runs ``duration`` seconds on the full nonlinear plant with stick-slip yaw friction
(6.2), the chapter 2 sensor noise, the motor lags of 2.2.1 and the motors' peak torques
(their top speeds too when asked: ``top_speeds=True``).
It *succeeds* when the robot does not fall and, over the last ``settle_window`` seconds,
the mean heading error is at most ``heading_tolerance`` and the mean wheel-speed error at
most ``max(speed_tolerance, speed_fraction W)``.

An :class:`Envelope` gives the ranges in forward speed (m/s) and in friction at the thesis
robot's scale, so that it applies to any robot: friction levels are multiplied by
``M g r_w / (49.3 kg g 0.2 m)``. :func:`sample_rides` draws rides from it (seeded) and
:func:`run_rides` runs them, two threads at a time, through the compiled engine.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.interface import BoundController
from unicyclist.errors import SimulationError
from unicyclist.params import FIELD_NAMES, MotorLimits, Parameters, friction_scale
from unicyclist.sim import engine, plants
from unicyclist.sim.actuators import ACTUATOR_PRESETS, ActuatorConfig
from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.loop import LoopSettings, Simulation, prepare
from unicyclist.sim.sensors import sensor_preset

__all__ = [
    "E1",
    "E2",
    "Envelope",
    "RideSet",
    "friction_scale",
    "random_robot",
    "ride_actuators",
    "run_rides",
    "sample_rides",
]


@dataclass(frozen=True)
class Envelope:
    """Ranges a campaign draws its rides from (uniformly)."""

    name: str
    speed: tuple[float, float]
    """Forward speed r_w W, m/s."""
    friction: tuple[float, float]
    """Kinematic yaw friction at the reference robot's scale, N m."""
    stiction_ratio: float = STICTION_RATIO
    attitude: float = math.radians(2.0)
    """Largest |initial roll| and |initial pitch|, rad."""
    heading_step: float = 0.5
    step_time: float = 2.0
    duration: float = 20.0
    settle_window: float = 3.0
    heading_tolerance: float = 0.02
    speed_tolerance: float = 0.1
    speed_fraction: float = 0.05
    parameter_error: float = 0.0
    """Each plant parameter is drawn within +-this fraction of the design's."""


E1 = Envelope("E1", (0.2, 2.0), (0.0, 2.0), attitude=math.radians(2.0))
"""W 1-10 rad/s on the thesis robot, friction 0-2 N m, 2 deg (the riding envelope)."""
E2 = Envelope("E2", (0.1, 4.0), (0.0, 10.0), attitude=math.radians(5.0))
"""W 0.5-20 rad/s on the thesis robot, friction 0-10 N m, 5 deg (the design aim)."""


def random_robot(seed: int) -> Parameters:
    """A seeded random physically valid robot: wheel radius 5-40 cm, 4-65 kg, each
    body's principal moments built from second moments a, b, c >= 0 (so they obey the
    triangle inequality), gear ratios 5-40."""
    rng = np.random.default_rng(seed)

    def inert(lo: float, hi: float) -> tuple[float, float, float]:
        a, b, c = rng.uniform(lo, hi, 3)
        return b + c, a + c, a + b

    r_w = rng.uniform(0.05, 0.4)
    m_w = rng.uniform(0.3, 5.0)
    i2w = m_w * r_w**2 * rng.uniform(0.5, 1.0)
    i1f, i2f, i3f = inert(0.01, 0.8)
    i1t, i2t, i3t = inert(0.01, 0.4)
    return Parameters(
        m_w=m_w,
        r_w=r_w,
        I1_W=i2w / 2,
        I2_W=i2w,
        I3_W=i2w / 2,
        m_f=rng.uniform(2.0, 30.0),
        r_f=rng.uniform(0.1, 0.6),
        I1_F=i1f,
        I2_F=i2f,
        I3_F=i3f,
        m_t=rng.uniform(2.0, 30.0),
        l_t=rng.uniform(0.2, 1.0),
        I1_T=i1t,
        I2_T=i2t,
        I3_T=i3t,
        f_psi=rng.uniform(0.005, 0.05),
        n_w=rng.uniform(5.0, 40.0),
        n_t=rng.uniform(5.0, 40.0),
        g=9.81,
    )


@dataclass
class RideSet:
    """Inputs and outcomes of a set of rides (one row each)."""

    wheel_speed: NDArray[np.float64]
    kinematic: NDArray[np.float64]
    stiction: NDArray[np.float64]
    roll0: NDArray[np.float64]
    pitch0: NDArray[np.float64]
    seed: NDArray[np.int64]
    plant_params: NDArray[np.float64]
    """(runs, parameters) of the plant each ride runs on."""
    status: NDArray[np.float64] | None = None
    heading_error: NDArray[np.float64] | None = None
    speed_error: NDArray[np.float64] | None = None
    max_roll: NDArray[np.float64] | None = None
    success: NDArray[np.bool_] | None = None

    @property
    def runs(self) -> int:
        return int(self.wheel_speed.size)

    def rate(self, mask: NDArray[np.bool_] | None = None) -> float:
        """Success rate over the rides in ``mask`` (all by default)."""
        assert self.success is not None
        s = self.success if mask is None else self.success[mask]
        return float(np.mean(s)) if s.size else math.nan


def sample_rides(p: Parameters, env: Envelope, runs: int, seed: int) -> RideSet:
    """Draw ``runs`` rides for robot ``p`` from ``env`` (seeded)."""
    if runs < 1:
        raise SimulationError(f"runs = {runs!r} must be at least 1")
    rng = np.random.default_rng(seed)
    W = rng.uniform(env.speed[0], env.speed[1], runs) / p.r_w
    fk = rng.uniform(env.friction[0], env.friction[1], runs) * friction_scale(p)
    roll0 = rng.uniform(-env.attitude, env.attitude, runs)
    pitch0 = rng.uniform(-env.attitude, env.attitude, runs)
    seeds = rng.integers(0, 2**31 - 1, runs)
    base = np.array([getattr(p, k) for k in FIELD_NAMES])
    P = np.repeat(base[None, :], runs, axis=0)
    if env.parameter_error > 0:
        e = env.parameter_error
        keep = [FIELD_NAMES.index(k) for k in ("g", "n_w", "n_t")]
        fac = rng.uniform(1 - e, 1 + e, P.shape)
        fac[:, keep] = 1.0
        P = P * fac
        # keep inertias physical: scale each body's three moments together
        for body in ("W", "F", "T"):
            idx = [FIELD_NAMES.index(f"I{j}_{body}") for j in (1, 2, 3)]
            P[:, idx] = base[idx][None, :] * fac[:, idx[0]][:, None]
    return RideSet(W, fk, fk * env.stiction_ratio, roll0, pitch0, seeds.astype(np.int64), P)


def ride_actuators(motors: MotorLimits, *, top_speeds: bool = False) -> ActuatorConfig:
    """Peak torque limits and the chapter 2.2.1 motor lags; with ``top_speeds``, also the
    motors' torque-speed lines where their top speeds are given.

    Parameters
    ----------
    motors : MotorLimits
        The robot's motors.
    top_speeds : bool
        Enforce ``wheel_speed_max`` and ``turntable_speed_max`` where finite (see
        :mod:`unicyclist.sim.actuators`).

    Returns
    -------
    ActuatorConfig
    """
    tc = {k.removesuffix("_time_constant"): v for k, v in ACTUATOR_PRESETS["thesis"].items()}
    top = {"Gamma_w": motors.wheel_speed_max, "Gamma_t": motors.turntable_speed_max}
    return ActuatorConfig(
        limits={"Gamma_w": motors.wheel_peak, "Gamma_t": motors.turntable_peak},
        time_constants=tc,
        speed_limits={k: v for k, v in top.items() if top_speeds and math.isfinite(v)},
    )


def _prepare(
    p: Parameters,
    controller: BoundController,
    env: Envelope,
    motors: MotorLimits,
    W: float,
    T: float,
    top_speeds: bool = False,
) -> Simulation:
    pl = plants.make_plant("full", p, W)
    refs: dict[str, Any] = {}
    for name in controller.reference_names:
        if name == "psi_c":
            refs[name] = lambda t: env.heading_step * (t >= env.step_time)
        elif name == "Omega_c":
            refs[name] = W
    return prepare(
        pl,
        controller,
        env.duration,
        references=refs,
        friction=YawFriction(1.0, STICTION_RATIO),
        sensors=sensor_preset("thesis", p),
        actuators=ride_actuators(motors, top_speeds=top_speeds),
        settings=LoopSettings(sample_period=T),
        seed=0,
    )


def run_rides(
    p: Parameters,
    make_controller: Callable[[plants.Plant], BoundController],
    rides: RideSet,
    env: Envelope,
    motors: MotorLimits,
    *,
    sample_period: float = 0.01,
    threads: int = 2,
    top_speeds: bool = False,
) -> RideSet:
    """Run every ride of ``rides`` and fill in its outcome (returns a new RideSet).

    ``make_controller(plant)`` binds the controller under test (designed for ``p``, the
    nominal robot) to a full plant; each ride's plant parameters come from ``rides``.
    ``top_speeds``: also enforce the motors' top speeds where ``motors`` gives them
    (:func:`ride_actuators`).
    """
    pl0 = plants.make_plant("full", p, float(rides.wheel_speed[0]))
    bound = make_controller(pl0)
    sim0 = _prepare(p, bound, env, motors, float(rides.wheel_speed[0]), sample_period, top_speeds)
    plant0, ctrl0, loop0, sensors0, motors0, _ = sim0.engine_inputs()
    names = pl0.state_names
    i_psi, i_om = names.index("psi"), names.index("Omega")
    n_steps = sim0.n_steps
    T = sample_period
    t = np.arange(n_steps + 2) * T
    settle = t >= env.duration - env.settle_window - 1e-9
    R = rides.runs
    status = np.zeros(R)
    herr = np.full(R, np.nan)
    serr = np.full(R, np.nan)
    mroll = np.zeros(R)
    ref_idx = {n: i for i, n in enumerate(bound.reference_names)}
    run_one: Any = engine.run_one

    def one(i: int) -> None:
        W = float(rides.wheel_speed[i])
        x0 = pl0.initial_state({"phi": float(rides.roll0[i]), "theta": float(rides.pitch0[i])})
        x0[i_om] = W
        refs = np.array(loop0.refs, copy=True)
        if "Omega_c" in ref_idx:
            refs[:, ref_idx["Omega_c"]] = W
        plant = plant0._replace(p=np.ascontiguousarray(rides.plant_params[i]), x0=x0)
        loop = loop0._replace(refs=refs)
        sensors = sensors0._replace(seed=int(rides.seed[i]))
        friction = engine.FrictionData(float(rides.kinematic[i]), float(rides.stiction[i]))
        N = n_steps + 2
        n, m, nz = pl0.n, pl0.m, bound.initial_state.size
        X = np.zeros((N, n))
        Z = np.zeros((N, nz))
        C = np.zeros((N, m))
        A = np.zeros((N, m))
        FF = np.zeros(N)
        MODE = np.zeros(N, dtype=np.int8)
        ev_t = np.zeros(16)
        ev_c = np.zeros(16, dtype=np.int16)
        summ = np.zeros(engine.N_SUMMARY)
        Y = np.zeros((N, sensors.meas.size))  # sensor readings (not used here)
        out = engine.Recording(True, X, Z, C, A, FF, MODE, ev_t, ev_c, summ, Y)
        rows, _ = run_one(
            sim0.plant.rhs,
            sim0.controller.step,
            plant,
            ctrl0,
            loop,
            sensors,
            motors0,
            friction,
            out,
        )
        status[i] = summ[0]
        mroll[i] = summ[3]
        if summ[0] == 0:
            s = settle[:rows]
            psi_c = env.heading_step * (t[:rows] >= env.step_time)
            dpsi = X[:rows, i_psi][s] - psi_c[s]
            dpsi = (dpsi + math.pi) % (2.0 * math.pi) - math.pi  # a heading, not a winding
            herr[i] = float(np.mean(np.abs(dpsi)))
            serr[i] = float(np.mean(np.abs(X[:rows, i_om][s] - W)))

    one(0)  # compiles on first use
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        list(pool.map(one, range(1, R)))
    tol = np.maximum(env.speed_tolerance, env.speed_fraction * rides.wheel_speed)
    ok = (status == 0) & (herr <= env.heading_tolerance) & (serr <= tol)
    return replace(
        rides, status=status, heading_error=herr, speed_error=serr, max_roll=mroll, success=ok
    )
