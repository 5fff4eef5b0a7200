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

from unicyclist.controllers.lti import zero_controller
from unicyclist.errors import SimulationError
from unicyclist.mechanics.generated.equations import full_rhs
from unicyclist.mechanics.models import INPUTS, NONLINEAR_STATES
from unicyclist.params import Parameters
from unicyclist.sim import engine
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import LoopSettings, prepare
from unicyclist.sim.plants import Plant, params_vector
from unicyclist.sim.results import Event, SimulationResult
from unicyclist.sim.sensors import SensorConfig

__all__ = [
    "HISTORY_COLUMNS",
    "LAGGED_STATES",
    "PythonController",
    "StationRun",
    "lagged_full_plant",
    "run_compiled_loop",
    "run_python_loop",
]

Array = NDArray[np.float64]

LAGGED_STATES: tuple[str, ...] = (*NONLINEAR_STATES, "Gamma_w_applied", "Gamma_t_applied")
"""States of :func:`lagged_full_plant`: the full model's, then the applied motor torques."""

_NX = len(NONLINEAR_STATES)

HISTORY_COLUMNS = 48
"""Floats a run keeps per sample (states, measurements, commands, applied torques, the
controller's estimates, and the result built from them), for the memory check."""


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
    applied: Array
    """(k, 3) torques acting on the plant at each sample: the two motor torques after
    their lags, and the contact's yaw friction torque."""
    friction_mode: NDArray[np.int8]
    """0 no Coulomb friction, 1 stuck, 2 slipping with psi_dot > 0, 3 with psi_dot < 0."""
    measurements: Array
    """(k, 12) what the sensors read (noise and resolution applied; a state without a
    sensor reads its true value, which the controller does not use)."""
    fell: bool
    t_end: float
    events: list[str]
    info: dict[str, Any] = field(default_factory=dict)
    """Whatever the controller reports (estimates, solve times)."""

    def drift(self) -> Array:
        """Distance of the contact point from its start at each sample, m."""
        ix, iy = NONLINEAR_STATES.index("x"), NONLINEAR_STATES.index("y")
        return np.hypot(
            self.states[:, ix] - self.states[0, ix], self.states[:, iy] - self.states[0, iy]
        )

    def to_result(
        self, metadata: dict[str, Any], measured: tuple[str, ...] = ()
    ) -> SimulationResult:
        """The run as a :class:`~unicyclist.sim.results.SimulationResult` (CSV, NetCDF,
        events and the animation read it).

        Parameters
        ----------
        metadata
            Recorded with the result (parameters, scenario, settings, seed).
        measured
            States with a sensor: their readings become ``<state>_meas`` columns.

        Returns
        -------
        SimulationResult
            States :data:`~unicyclist.mechanics.models.NONLINEAR_STATES`, the
            controller's estimates of them (``<state>_hat``, where the controller reports
            ``estimates``), inputs ``Gamma_w, Gamma_t, F`` (commands, and applied torques
            with the friction torque as ``F``).
        """
        k = self.time.size
        est = np.asarray(self.info.get("estimates", np.zeros((0, _NX))), float)
        if est.shape[0]:
            E = np.full((k, _NX), np.nan)
            m = min(k, est.shape[0])
            E[:m] = est[:m]
            if m < k:
                E[m:] = est[m - 1]  # a fall's last row: the last estimate
            est_names: tuple[str, ...] = tuple(f"{n}_hat" for n in NONLINEAR_STATES)
        else:
            E, est_names = np.zeros((k, 0)), ()
        events = []
        for e in self.events:
            name, _, at = e.partition("@")
            events.append(Event(time=float(at), kind=name))
        if self.fell:
            ip, ir = NONLINEAR_STATES.index("theta"), NONLINEAR_STATES.index("phi")
            kind = (
                "fall_pitch"
                if abs(self.states[-1, ip]) >= abs(self.states[-1, ir])
                else "fall_roll"
            )
            if not np.all(np.isfinite(self.states[-1])):
                kind = "non_finite"
            if not any(ev.stops_run for ev in events):
                events.append(Event(time=self.t_end, kind=kind))
        idx = [NONLINEAR_STATES.index(n) for n in measured]
        d = self.drift()
        summary = {
            "t_end": float(self.t_end),
            "fell": float(self.fell),
            "max_drift": float(d.max()) if d.size else 0.0,
        }
        return SimulationResult(
            time=self.time,
            states=self.states,
            state_names=NONLINEAR_STATES,
            estimates=E,
            estimate_names=est_names,
            commands=np.column_stack([self.commands, np.zeros(k)]),
            applied=self.applied,
            input_names=INPUTS,
            friction_torque=self.applied[:, 2],
            friction_mode=self.friction_mode,
            events=events,
            summary=summary,
            metadata=metadata,
            measurements=self.measurements[:, idx] if idx else None,
            measurement_names=tuple(measured),
        )


def _history(rows: int) -> tuple[Array, Array, Array, NDArray[np.int8], Array]:
    """Zeroed arrays of a run: states, commands, applied torques (the lagged motor torques
    and the friction torque), friction modes and measurements."""
    return (
        np.zeros((rows, _NX)),
        np.zeros((rows, 2)),
        np.zeros((rows, 3)),
        np.zeros(rows, dtype=np.int8),
        np.zeros((rows, _NX)),
    )


def _measure(x: Array, std: Array, q: Array, rng: np.random.Generator) -> Array:
    """What the sensors read of the state ``x``: noise of deviation ``std``, then
    rounding to the resolution ``q`` (where positive)."""
    y = x + std * rng.standard_normal(_NX)
    return np.where(q > 0, q * np.floor(y / np.where(q > 0, q, 1.0) + 0.5), y)


def _sample_engine(
    plant: Plant, act: ActuatorConfig, st: LoopSettings, friction: YawFriction | None
) -> tuple[Any, tuple[Any, ...], Array, list[Any]]:
    """The compiled engine set up to integrate one sample under a held command: the
    simulation, its engine inputs, the feed-forward torque row the command is written to
    and the recording buffers of one call."""
    T = st.sample_period
    # the lags live in the plant: the engine applies only the limits
    sim = prepare(
        plant,
        zero_controller(("Gamma_w", "Gamma_t"), T),
        T,
        friction=friction,
        actuators=ActuatorConfig(limits=dict(act.limits)),
        settings=st,
    )
    plant_d, ctrl_d, loop_d, sensors_d, motors_d, friction_d = sim.engine_inputs()
    n_sub = max(
        st.substeps,
        math.ceil(2.0 * T / act.min_time_constant())
        if math.isfinite(act.min_time_constant())
        else 1,
    )
    uff = np.zeros((1, 3))
    loop_d = loop_d._replace(n_sub=n_sub, n_steps=1, uff=uff, refs=np.zeros((1, 0)))
    sensors_d = sensors_d._replace(seed=-1, noise_std=np.zeros(plant.n), quant=np.zeros(plant.n))
    buf: list[Any] = [
        np.zeros((3, plant.n)),
        np.zeros((3, 0)),
        np.zeros((3, 3)),
        np.zeros((3, 3)),
        np.zeros(3),
        np.zeros(3, dtype=np.int8),
        np.zeros(64),
        np.zeros(64, dtype=np.int16),
        np.zeros(engine.N_SUMMARY),
        np.zeros((3, sensors_d.meas.size)),
    ]
    return sim, (plant_d, ctrl_d, loop_d, sensors_d, motors_d, friction_d), uff, buf


def _checked_start(duration: Any, x0: Array) -> Array:
    """``x0`` as a float array, after checking it and the duration (one line each)."""
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        shown = f"{float(duration):g}" if isinstance(duration, int | float) else repr(duration)
        raise SimulationError(f"duration = {shown} s must be a positive number")
    x = np.asarray(x0, float)
    if x.shape != (_NX,) or not np.all(np.isfinite(x)):
        raise SimulationError(f"initial state must be {_NX} finite values {NONLINEAR_STATES}")
    return x


def _told_start(x0: Array, controller_initial: Array | None) -> Array:
    """What the controller is told of the start: by default ``x0`` with the position at
    zero (it is not measured)."""
    if controller_initial is not None:
        return np.asarray(controller_initial, float)
    told = x0.copy()
    told[[NONLINEAR_STATES.index("x"), NONLINEAR_STATES.index("y")]] = 0.0
    return told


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
        Initial state (12 entries, :data:`unicyclist.mechanics.models.NONLINEAR_STATES`).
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
        If ``x0`` has the wrong shape or is not finite, the duration is not a positive
        number, or its history would not fit in memory
        (:func:`unicyclist.memory.check_history_memory`).
    """
    from unicyclist.memory import check_history_memory

    x0 = _checked_start(duration, x0)
    act = actuators or ActuatorConfig()
    sens = sensors or SensorConfig()
    plant = lagged_full_plant(params, act)
    st = settings or LoopSettings()
    T = st.sample_period
    check_history_memory(round(duration / T) + 1, HISTORY_COLUMNS, what=f"a run of {duration:g} s")
    sim, (plant_d, ctrl_d, loop_d, sensors_d, motors_d, friction_d), uff, buf = _sample_engine(
        plant, act, st, friction
    )
    lim = np.array([act.limits.get("Gamma_w", math.inf), act.limits.get("Gamma_t", math.inf)])
    std, q = sens.arrays(NONLINEAR_STATES)
    rng = np.random.default_rng(seed)
    n_steps = max(1, round(duration / T))
    X, Cm, Ap, Md, Ym = _history(n_steps + 1)
    x = np.concatenate([x0, [0.0, 0.0]])
    controller.reset(_told_start(x0, controller_initial))
    events: list[str] = []
    fell = False
    k_end = n_steps
    run_one: Any = engine.run_one
    lagged = np.array([act.time_constants.get(n, 0.0) > 0 for n in ("Gamma_w", "Gamma_t")])
    held = loop_d.held0  # with a computation delay: the command at the motors when a call starts
    for k in range(n_steps):
        t = k * T
        X[k] = x[:_NX]
        Ym[k] = y = _measure(x[:_NX], std, q, rng)
        cmd = np.clip(np.asarray(controller.step(t, y), float), -lim, lim)
        Cm[k] = cmd
        uff[0, 0], uff[0, 1] = cmd
        rows, n_ev = run_one(
            sim.plant.rhs,
            sim.controller.step,
            plant_d._replace(x0=x),
            ctrl_d,
            loop_d,
            sensors_d,
            motors_d,
            friction_d,
            engine.Recording(True, *buf),
        )
        Xr, summary = buf[0], buf[8]
        Ap[k, :2] = np.where(lagged, x[_NX:], held[:2] if st.computation_delay > 0 else cmd)
        Ap[k, 2] = buf[4][0]
        held[:2] = cmd
        Md[k] = buf[5][0]
        for i in range(min(n_ev, 64)):
            events.append(f"{engine.EVENT_NAMES[int(buf[7][i])]}@{t + buf[6][i]:.3f}")
        x = Xr[rows - 1].copy()
        if summary[0] != 0 or (stop is not None and stop(t + T, x[:_NX])):
            fell = bool(summary[0] != 0)
            k_end = k + 1
            break
    k = k_end
    X[k], Ym[k], Cm[k] = x[:_NX], x[:_NX], Cm[k - 1]
    Ap[k, :2] = np.where(lagged, x[_NX:], Cm[k - 1])
    Ap[k, 2], Md[k] = Ap[k - 1, 2], Md[k - 1]
    info = controller.report() if hasattr(controller, "report") else {}
    return StationRun(
        time=np.arange(k_end + 1, dtype=float) * T,
        states=X[: k_end + 1],
        commands=Cm[: k_end + 1],
        applied=Ap[: k_end + 1],
        friction_mode=Md[: k_end + 1],
        measurements=Ym[: k_end + 1],
        fell=fell,
        t_end=k_end * T,
        events=events,
        info=info,
    )


def run_compiled_loop(
    params: Parameters,
    controller: Any,
    duration: float,
    x0: Array,
    *,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    seed: int = 0,
) -> StationRun:
    """Run a compiled controller (one with a ``bind``, e.g. the learned station policy)
    on the full plant in the compiled engine, whole, and return what
    :func:`run_python_loop` returns.

    The motor lags are the engine's own (not plant states), the sensors the engine's
    (seeded per run by ``seed``), the computation delay that of ``settings``; otherwise
    the physics is the same as :func:`run_python_loop`'s.

    Raises
    ------
    SimulationError
        As :func:`run_python_loop`.
    """
    from unicyclist.sim.loop import simulate
    from unicyclist.sim.plants import nonlinear_plant

    x0 = _checked_start(duration, x0)
    plant = nonlinear_plant("full", params)
    sim = prepare(
        plant,
        controller,
        duration,
        initial=x0,
        friction=friction,
        sensors=sensors,
        actuators=actuators,
        settings=settings,
        seed=seed,
    )
    res = simulate(sim)
    k = res.time.size
    Y = np.array(res.states, copy=True)
    if res.measurements is not None:
        for j, name in enumerate(res.measurement_names):
            Y[:, NONLINEAR_STATES.index(name)] = res.measurements[:, j]
    applied = np.column_stack([res.applied[:, :2], res.friction_torque])
    return StationRun(
        time=np.arange(k, dtype=float) * sim.settings.sample_period,
        states=res.states,
        commands=res.commands[:, :2],
        applied=applied,
        friction_mode=res.friction_mode,
        measurements=Y,
        fell=res.fell,
        t_end=float(res.summary["t_end"]),
        events=[f"{e.kind}@{e.time:.3f}" for e in res.events],
        info={"controller": res.metadata.get("controller", {})},
    )
