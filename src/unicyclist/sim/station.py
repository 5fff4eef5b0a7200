"""A Python-level sampled-data loop for controllers that run in Python (the station-keeping MPC).

The compiled engine (:mod:`unicyclist.sim.engine`) calls numba controllers; an optimiser
such as IPOPT cannot run inside it. This loop keeps the engine for everything physical
and steps it **one sample at a time**: each call of
:func:`unicyclist.sim.engine.run_one` integrates the plant over one sample period with
the engine's Runge-Kutta substeps, its stick-slip yaw friction (the friction mode is
carried over exactly: a stuck wheel leaves the call with its yaw rate exactly zero and
re-enters stuck, a slipping one re-enters slipping in the direction of its yaw rate),
its torque limits and its fall detection. The held command enters as the engine's
feed-forward torque under a zero controller. Between calls, Python samples the sensors
(the :class:`~unicyclist.sim.sensors.SensorConfig` noise and quantisation, seeded by
``numpy.random.default_rng(seed)``) and calls the controller.

The motor lags of :class:`~unicyclist.sim.actuators.ActuatorConfig` would restart from
zero torque in each one-sample call of the engine, so they are carried instead as two
plant states: :func:`lagged_full_plant` appends the applied torques to the full model's
state, ``a' = (command - a) / tau``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import SimulationError
from unicyclist.mechanics.generated.equations import full_rhs
from unicyclist.mechanics.models import FULL_STATES, INPUTS
from unicyclist.params import Parameters
from unicyclist.sim import engine
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.controllers import zero_controller
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import LoopSettings, prepare
from unicyclist.sim.plants import Plant, params_vector
from unicyclist.sim.sensors import SensorConfig

__all__ = [
    "LAGGED_STATES",
    "PythonController",
    "StationRun",
    "lagged_full_plant",
    "run_python_loop",
]

Array = NDArray[np.float64]

LAGGED_STATES: tuple[str, ...] = (*FULL_STATES, "Gamma_w_applied", "Gamma_t_applied")
"""States of :func:`lagged_full_plant`: the full model's, then the applied motor torques."""

_NX = len(FULL_STATES)


@nb.cfunc(engine.RHS_SIG, cache=True)
def _lagged_rhs(x, u, p, out):  # pragma: no cover - compiled
    """Full model with first-order motor lags: p = [params (19), tau_w, tau_t]."""
    ua = np.empty(3)
    tw = p[19]
    tt = p[20]
    ua[0] = x[12] if tw > 0.0 else u[0]
    ua[1] = x[13] if tt > 0.0 else u[1]
    ua[2] = u[2]
    full_rhs(x[:12], ua, p[:19], out[:12])
    out[12] = (u[0] - x[12]) / tw if tw > 0.0 else 0.0
    out[13] = (u[1] - x[13]) / tt if tt > 0.0 else 0.0


def lagged_full_plant(params: Parameters, actuators: ActuatorConfig) -> Plant:
    """The full nonlinear plant with the motor lags of ``actuators`` as two more states.

    Parameters
    ----------
    params
        The robot.
    actuators
        Time constants per input (``Gamma_w``, ``Gamma_t``; zero or absent: no lag).

    Returns
    -------
    Plant
        States :data:`LAGGED_STATES`, inputs ``Gamma_w, Gamma_t, F`` (commands).
    """
    tw = float(actuators.time_constants.get("Gamma_w", 0.0))
    tt = float(actuators.time_constants.get("Gamma_t", 0.0))
    return Plant(
        kind="full",
        state_names=LAGGED_STATES,
        input_names=INPUTS,
        rhs=_lagged_rhs,
        p=np.concatenate([params_vector(params), [tw, tt]]),
        description="full nonlinear model with first-order motor lags as states",
    )


class PythonController(Protocol):
    """A controller called once per sample from Python."""

    def reset(self, x0: Array) -> None:
        """Start a run; ``x0`` is the controller's knowledge of the initial state."""

    def step(self, t: float, y: Array) -> Array:
        """Motor torque commands (Gamma_w, Gamma_t) from the measurements ``y``."""


@dataclass
class StationRun:
    """One run of :func:`run_python_loop`."""

    time: Array
    states: Array
    """(k, 12) plant states at the sample instants (full-model order)."""
    commands: Array
    """(k, 2) held commands (after the limits)."""
    fell: bool
    t_end: float
    events: list[str]
    info: dict[str, Any] = field(default_factory=dict)
    """Whatever the controller reports (estimates, solve times)."""

    def drift(self) -> Array:
        """Distance of the contact point from its start at each sample, m."""
        ix, iy = FULL_STATES.index("x"), FULL_STATES.index("y")
        return np.hypot(self.states[:, ix] - self.states[0, ix],
                        self.states[:, iy] - self.states[0, iy])  # fmt: skip


def run_python_loop(
    params: Parameters,
    controller: PythonController,
    duration: float,
    x0: Array,
    *,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    seed: int = 0,
    controller_initial: Array | None = None,
    stop: Callable[[float, Array], bool] | None = None,
) -> StationRun:
    """Run ``controller`` on the full plant, stepping the compiled engine sample by sample.

    Parameters
    ----------
    params
        The robot.
    controller
        Called once per sample with the measured states (full-model order; every state
        with a sensor, the others read zero) and returning the two motor commands.
    duration
        Run length, s.
    x0
        Initial state (12 entries, :data:`unicyclist.mechanics.models.FULL_STATES`).
    friction, sensors, actuators, settings
        As for :func:`unicyclist.sim.loop.prepare`.
    seed
        Seed of the sensor noise.
    controller_initial
        What the controller is told of the initial state (default: ``x0`` with the
        unmeasured position at zero).
    stop
        Optional early end: called with ``(t, state)`` after each sample.

    Returns
    -------
    StationRun

    Raises
    ------
    SimulationError
        If ``x0`` has the wrong shape or is not finite.
    """
    x0 = np.asarray(x0, float)
    if x0.shape != (_NX,) or not np.all(np.isfinite(x0)):
        raise SimulationError(f"initial state must be {_NX} finite values {FULL_STATES}")
    act = actuators or ActuatorConfig()
    sens = sensors or SensorConfig()
    plant = lagged_full_plant(params, act)
    st = settings or LoopSettings()
    T = st.sample_period
    # the lags live in the plant: the engine applies only the limits
    sim = prepare(plant, zero_controller(("Gamma_w", "Gamma_t"), T), T, friction=friction,
                  actuators=ActuatorConfig(limits=dict(act.limits)), settings=st)  # fmt: skip
    args = sim.engine_args()
    args["n_sub"] = max(st.substeps, math.ceil(2.0 * T / act.min_time_constant())
                        if math.isfinite(act.min_time_constant()) else 1)  # fmt: skip
    args["n_steps"] = 1
    args["seed"] = -1
    args["noise_std"] = np.zeros(plant.n)
    args["quant"] = np.zeros(plant.n)
    uff = np.zeros((1, 3))
    args["uff"] = uff
    args["refs"] = np.zeros((1, 0))
    lim = np.array([act.limits.get("Gamma_w", math.inf), act.limits.get("Gamma_t", math.inf)])
    std, q = sens.arrays(FULL_STATES)
    rng = np.random.default_rng(seed)
    n_steps = max(1, round(duration / T))
    X = np.zeros((n_steps + 1, _NX))
    Cm = np.zeros((n_steps + 1, 2))
    x = np.concatenate([x0, [0.0, 0.0]])
    buf: list[Any] = [np.zeros((3, plant.n)), np.zeros((3, 0)), np.zeros((3, 3)), np.zeros((3, 3)),
           np.zeros(3), np.zeros(3, dtype=np.int8), np.zeros(64), np.zeros(64, dtype=np.int16),
           np.zeros(engine.N_SUMMARY), np.zeros((3, args["meas"].size))]  # fmt: skip
    if controller_initial is None:
        controller_initial = x0.copy()
        controller_initial[FULL_STATES.index("x")] = 0.0
        controller_initial[FULL_STATES.index("y")] = 0.0
    controller.reset(np.asarray(controller_initial, float))
    events: list[str] = []
    fell = False
    k_end = n_steps
    run_one: Any = engine.run_one
    for k in range(n_steps):
        t = k * T
        X[k] = x[:_NX]
        y = x[:_NX] + std * rng.standard_normal(_NX)
        y = np.where(q > 0, q * np.floor(y / np.where(q > 0, q, 1.0) + 0.5), y)
        cmd = np.clip(np.asarray(controller.step(t, y), float), -lim, lim)
        Cm[k] = cmd
        uff[0, 0], uff[0, 1] = cmd
        args["x0"] = x
        rows, n_ev = run_one(*args.values(), True, *buf)
        Xr, summary = buf[0], buf[8]
        for i in range(min(n_ev, 64)):
            events.append(f"{engine.EVENT_NAMES[int(buf[7][i])]}@{t + buf[6][i]:.3f}")
        x = Xr[rows - 1].copy()
        if summary[0] != 0:
            fell = True
            k_end = k + 1
            X[k + 1] = x[:_NX]
            break
        if stop is not None and stop(t + T, x[:_NX]):
            k_end = k + 1
            X[k + 1] = x[:_NX]
            break
    else:
        X[n_steps] = x[:_NX]
        Cm[n_steps] = Cm[n_steps - 1]
    info = controller.report() if hasattr(controller, "report") else {}
    return StationRun(
        time=np.arange(k_end + 1, dtype=float) * T,
        states=X[: k_end + 1],
        commands=Cm[: k_end + 1],
        fell=fell,
        t_end=k_end * T,
        events=events,
        info=info,
    )
