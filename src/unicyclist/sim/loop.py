"""Setting up and running one sampled-data simulation (the Python side of the engine).

:func:`prepare` checks and packs everything one run needs into a :class:`Simulation`;
:func:`simulate` runs it through the compiled loop of :mod:`unicyclist.sim.engine` and
returns a :class:`unicyclist.sim.results.SimulationResult`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist import checks
from unicyclist.controllers.interface import BoundController, Controller
from unicyclist.design.discrete import zoh
from unicyclist.errors import SimulationError, UnicyclistError
from unicyclist.memory import check_history_memory
from unicyclist.params import FIELD_NAMES
from unicyclist.seeds import check_seed, engine_seed
from unicyclist.sim import engine
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.plants import Plant
from unicyclist.sim.results import Event, SimulationResult
from unicyclist.sim.sensors import SensorConfig

__all__ = ["LoopSettings", "Signal", "Simulation", "check_delay", "prepare", "simulate"]

Signal = float | Callable[[NDArray[np.float64]], Any]
"""A reference or feed-forward signal: a constant from t = 0, or a function of the sample
times returning one value per time."""


@dataclass(frozen=True)
class LoopSettings:
    """Numerical settings of the loop."""

    sample_period: float = 0.01
    """Controller sample period T, s (3.12)."""
    substeps: int = 2
    """Runge-Kutta substeps per sample period (raised automatically for fast motor lags)."""
    pitch_limit: float = math.radians(45.0)
    """|theta| beyond which the robot has fallen, rad."""
    roll_limit: float = math.radians(45.0)
    """|phi| beyond which the robot has fallen, rad."""
    event_capacity: int = 10000
    """Most events kept per run (later ones are counted only)."""
    integrator: str = "auto"
    """``"auto"``: a linear plant without motor lags steps exactly (zero-order-hold
    transition matrices per friction mode), others by Runge-Kutta substeps;
    ``"rk4"``: Runge-Kutta substeps for every plant."""
    settle_time: float = 3.0
    """Final stretch of a run over which the summary's settled heading and wheel-speed
    errors are averaged, s."""
    computation_delay: float = 0.0
    """Time from a sample instant to the moment its command reaches the motors, s
    (0 to one sample period; the previous command stays until then)."""

    def __post_init__(self) -> None:
        for name in ("sample_period", "pitch_limit", "roll_limit"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise SimulationError(f"{name} = {v!r} must be a positive number")
        if (
            isinstance(self.substeps, bool)
            or not isinstance(self.substeps, int)
            or (self.substeps < 1)
        ):
            raise SimulationError(f"substeps = {self.substeps!r} must be a positive integer")
        cap = self.event_capacity
        if isinstance(cap, bool) or not isinstance(cap, int) or cap < 0:
            raise SimulationError(f"event_capacity = {cap!r} must be an integer >= 0")
        st = self.settle_time
        if isinstance(st, bool) or not isinstance(st, int | float) or not st >= 0:
            raise SimulationError(f"settle_time = {st!r} s must be a number >= 0")
        if self.integrator not in ("auto", "rk4"):
            raise SimulationError(f"integrator = {self.integrator!r}: expected 'auto' or 'rk4'")
        check_delay(self.computation_delay, self.sample_period)

    def to_dict(self) -> dict[str, Any]:
        return {
            "sample_period": self.sample_period,
            "substeps": self.substeps,
            "pitch_limit": self.pitch_limit,
            "roll_limit": self.roll_limit,
            "event_capacity": self.event_capacity,
            "integrator": self.integrator,
            "settle_time": self.settle_time,
            "computation_delay": self.computation_delay,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LoopSettings:
        """The settings :meth:`to_dict` recorded (other keys, such as what a result adds
        about the run, are ignored).

        Parameters
        ----------
        data : dict
            At least the fields of :class:`LoopSettings` that differ from the defaults.

        Returns
        -------
        LoopSettings
        """
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})


@dataclass(frozen=True)
class Simulation:
    """Everything one run needs, packed for the engine."""

    plant: Plant
    controller: BoundController
    duration: float
    x0: NDArray[np.float64]
    references: NDArray[np.float64]
    """(n_steps, n_references), the value held over each sample period."""
    feedforward: NDArray[np.float64]
    """(n_steps, n_inputs) torques added to the commands (before the limits)."""
    friction: YawFriction
    sensors: SensorConfig
    actuators: ActuatorConfig
    settings: LoopSettings
    seed: int | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_steps(self) -> int:
        return int(self.references.shape[0])

    @property
    def substeps(self) -> int:
        T = self.settings.sample_period
        tau = self.actuators.min_time_constant()
        need = math.ceil(2.0 * T / tau) if math.isfinite(tau) else 1
        return max(self.settings.substeps, need)

    @property
    def exact(self) -> bool:
        """Whether the engine steps this plant exactly (see LoopSettings.integrator; a
        computation delay inside the sample period splits each sample, which then runs
        by Runge-Kutta substeps)."""
        d, T = self.settings.computation_delay, self.settings.sample_period
        return (
            self.settings.integrator == "auto"
            and self.plant.is_linear
            and not math.isfinite(self.actuators.min_time_constant())
            and (d == 0.0 or d == T)
        )

    def transition_matrices(
        self, plant: Plant | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Exact ZOH matrices (free/slipping, stuck) of a linear plant; dummies otherwise.

        Parameters
        ----------
        plant : Plant, optional
            Another plant of the same shape (a batch over robots); default this
            simulation's.

        Returns
        -------
        tuple of ndarray
            ``(PH, GA)``, shapes (2, n, n) and (2, n, m).
        """
        pl = plant or self.plant
        key = f"zoh-{id(pl)}"
        if key not in self._cache:
            self._cache[key] = (pl, self._transition_matrices(pl))
        return self._cache[key][1]

    def _transition_matrices(self, pl: Plant) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        n, m = pl.n, pl.m
        if not (self.exact and pl.matrices is not None):
            return np.zeros((2, n, n)), np.zeros((2, n, m))
        A, B = pl.matrices
        T = self.settings.sample_period
        PH = np.zeros((2, n, n))
        GA = np.zeros((2, n, m))
        d = zoh(A, B, T)
        PH[0], GA[0] = d.Phi, d.Gamma
        k, f = pl.index("psi_dot"), pl.input_index("F")
        if k >= 0 and f >= 0 and B[k, f] != 0.0:
            # stuck: F = -(A_k x + B_k u) / b_k keeps psi_ddot = 0, i.e. x' = Pr (A x + B u)
            b = B[:, f]
            Pr = np.eye(n) - np.outer(b, np.eye(n)[k]) / b[k]
            d = zoh(Pr @ A, Pr @ B, T)
            PH[1], GA[1] = d.Phi, d.Gamma
        else:
            PH[1], GA[1] = PH[0], GA[0]
        return PH, GA

    def with_(self, **changes: Any) -> Simulation:
        return replace(self, _cache={}, **changes)

    def engine_inputs(
        self,
    ) -> tuple[
        engine.PlantData,
        engine.ControllerData,
        engine.LoopData,
        engine.SensorData,
        engine.MotorData,
        engine.FrictionData,
    ]:
        """The engine's typed inputs (shared by single runs and batches)."""
        p = self.plant
        std, q = self.sensors.arrays(p.state_names)
        lim, tau = self.actuators.arrays(p.input_names)
        # gear ratios sit in a nonlinear plant's parameter vector (FIELD_NAMES order)
        gears = {g: FIELD_NAMES.index(g) for g in ("n_w", "n_t")} if p.model is not None else {}
        w_max, w_gain, w_ratio = self.actuators.speed_arrays(p.input_names, p.state_names, gears)
        s = self.settings
        PH, GA = self.transition_matrices()
        return (
            engine.PlantData(
                p=p.p,
                x0=self.x0,
                yaw=p.index("psi_dot"),
                fidx=p.input_index("F"),
                pitch_idx=p.index("theta"),
                roll_idx=p.index("phi"),
                psi_idx=p.index("psi"),
                omega_idx=p.index("Omega"),
                exact=self.exact,
                PH=PH,
                GA=GA,
            ),
            engine.ControllerData(c=self.controller.constants, z0=self.controller.initial_state),
            engine.LoopData(
                T=s.sample_period,
                n_steps=self.n_steps,
                n_sub=self.substeps,
                pitch_limit=s.pitch_limit,
                roll_limit=s.roll_limit,
                refs=self.references,
                uff=self.feedforward,
                psi_ref=_position(self.controller.reference_names, "psi_c"),
                omega_ref=_position(self.controller.reference_names, "Omega_c"),
                settle_from=max(0, self.n_steps - round(s.settle_time / s.sample_period)),
                delay=float(s.computation_delay),
                held0=np.zeros(p.m),
            ),
            engine.SensorData(
                meas=np.arange(p.n, dtype=np.int64),
                noise_std=std,
                quant=q,
                seed=engine_seed(self.seed),
            ),
            engine.MotorData(
                limits=lim, tau=tau, speed_max=w_max, speed_gain=w_gain, speed_ratio=w_ratio
            ),
            engine.FrictionData(kinematic=self.friction.kinematic, stiction=self.friction.stiction),
        )


def check_delay(delay: Any, sample_period: float, what: str = "computation_delay") -> float:
    """A computation delay as a float, checked: a number from 0 to the sample period.

    Parameters
    ----------
    delay : float
        Seconds from a sample to its command's arrival at the motors.
    sample_period : float
        The loop's sample period, s.
    what : str
        The setting's name in the message.

    Returns
    -------
    float

    Raises
    ------
    SimulationError
        On anything else, naming ``what``.
    """
    delay = checks.finite(what, delay, error=SimulationError, unit="s")
    if not 0.0 <= delay <= sample_period * (1.0 + 1e-12):
        raise SimulationError(
            f"{what} = {delay:g} s must be from 0 to one sample period ({sample_period:g} s)"
        )
    return float(min(delay, sample_period))


def _position(names: tuple[str, ...], name: str) -> int:
    return names.index(name) if name in names else -1


def _signal_table(
    names: tuple[str, ...], signals: Mapping[str, Signal], t: NDArray[Any], what: str
) -> NDArray[np.float64]:
    out = np.zeros((t.size, len(names)))
    for k, v in signals.items():
        if k not in names:
            raise SimulationError(f"{what} {k!r} is not one of {', '.join(names) or '(none)'}")
        if callable(v):
            try:
                col = np.asarray(v(t), dtype=float)
                if col.shape != t.shape:
                    col = np.broadcast_to(col, t.shape)
            except (TypeError, ValueError):
                got = np.shape(v(t)) if not isinstance(v(t), str) else "text"
                raise SimulationError(
                    f"{what} {k!r} gives {got} values for {t.size} sample times; expected "
                    "one number per sample time (or one for all)"
                ) from None
        else:
            col = np.full(t.shape, float(v))
        if not np.all(np.isfinite(col)):
            raise SimulationError(f"{what} {k!r} has non-finite values")
        out[:, names.index(k)] = col
    return out


def prepare(
    plant: Plant,
    controller: Controller | BoundController,
    duration: float,
    *,
    initial: Mapping[str, float] | NDArray[np.float64] | None = None,
    references: Mapping[str, Signal] | None = None,
    feedforward: Mapping[str, Signal] | None = None,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    seed: int | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> Simulation:
    """Check and pack one closed-loop run.

    ``initial`` sets states by name (the rest at the plant's upright operating point) or
    gives the whole state vector. ``references`` are held per sample (e.g.
    ``{"psi_c": 0.5}``); unset references are zero. ``feedforward`` adds open-loop torques
    to plant inputs by name (for example an external yaw torque on ``F``).

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller or BoundController
        The controller (bound to ``plant`` here if it is not yet).
    duration : float
        Simulated time, s.
    initial : mapping or ndarray, optional
        Initial states by name, or the whole state vector.
    references : mapping, optional
        Reference signals by name (constants or functions of time).
    feedforward : mapping, optional
        Open-loop torques added to plant inputs by name.
    friction : YawFriction, optional
        Coulomb yaw friction (default none).
    sensors : SensorConfig, optional
        Sensor noise and quantisation (default ideal).
    actuators : ActuatorConfig, optional
        Motor limits and lags (default ideal).
    settings : LoopSettings, optional
        Sample period, substeps, fall limits.
    seed : int, optional
        Seed of the sensor noise.
    metadata : mapping, optional
        Recorded in the result.

    Returns
    -------
    Simulation
    """
    settings = settings or LoopSettings()
    T = settings.sample_period
    checks.positive("duration", duration, error=SimulationError, unit="s")
    n_steps = max(1, round(duration / T))
    if seed is not None:
        try:
            seed = check_seed(seed)
        except UnicyclistError as exc:
            raise SimulationError(str(exc)) from None
    check_history_memory(n_steps, plant.n + 2 * plant.m + 4, what=f"duration {duration:g} s")
    bound = controller if isinstance(controller, BoundController) else controller.bind(plant)
    if isinstance(initial, np.ndarray):
        x0 = np.ascontiguousarray(initial, dtype=float)
        if x0.shape != (plant.n,):
            raise SimulationError(f"initial state has shape {x0.shape}, expected ({plant.n},)")
    else:
        x0 = plant.initial_state(dict(initial or {}))
    if not np.all(np.isfinite(x0)):
        raise SimulationError("initial state must be finite")
    t = np.arange(n_steps) * T
    refs = _signal_table(bound.reference_names, references or {}, t, "reference")
    ff = _signal_table(plant.input_names, feedforward or {}, t, "feed-forward input")
    if refs.shape[1] == 0:
        refs = np.zeros((n_steps, 0))
    return Simulation(
        plant=plant,
        controller=bound,
        duration=n_steps * T,
        x0=x0,
        references=np.ascontiguousarray(refs),
        feedforward=np.ascontiguousarray(ff),
        friction=friction or YawFriction(),
        sensors=sensors or SensorConfig(),
        actuators=actuators or ActuatorConfig(),
        settings=settings,
        seed=seed,
        metadata=dict(metadata or {}),
    )


def simulate(sim: Simulation) -> SimulationResult:
    """Run one simulation and collect its full time history.

    Parameters
    ----------
    sim : Simulation
        A prepared run (:func:`prepare`).

    Returns
    -------
    SimulationResult
    """
    plant, controller, loop, sensors, motors, friction = sim.engine_inputs()
    N = sim.n_steps + 2
    n, m, nz = sim.plant.n, sim.plant.m, sim.controller.initial_state.size
    check_history_memory(N, n + nz + 2 * m + 2, what=f"duration {sim.duration:g} s")
    X = np.zeros((N, n))
    Z = np.zeros((N, nz))
    C = np.zeros((N, m))
    A = np.zeros((N, m))
    FF = np.zeros(N)
    MODE = np.zeros(N, dtype=np.int8)
    cap = sim.settings.event_capacity
    ev_t = np.zeros(cap)
    ev_c = np.zeros(cap, dtype=np.int16)
    summary = np.zeros(engine.N_SUMMARY)
    Y = np.zeros((N, sensors.meas.size))
    out = engine.Recording(True, X, Z, C, A, FF, MODE, ev_t, ev_c, summary, Y)
    run_one: Any = engine.run_one
    rows, n_ev = run_one(
        sim.plant.rhs, sim.controller.step, plant, controller, loop, sensors, motors, friction, out
    )
    T = sim.settings.sample_period
    time = np.arange(rows) * T
    if summary[0] != 0:
        time[-1] = summary[1]  # the end of the substep in which it fell
    events = [
        Event(time=float(ev_t[i]), kind=engine.EVENT_NAMES[int(ev_c[i])])
        for i in range(min(n_ev, cap))
    ]
    return SimulationResult(
        time=time,
        states=X[:rows],
        state_names=sim.plant.state_names,
        estimates=Z[:rows, : len(sim.controller.state_names)],
        estimate_names=sim.controller.state_names,
        commands=C[:rows],
        applied=A[:rows],
        input_names=sim.plant.input_names,
        friction_torque=FF[:rows],
        friction_mode=MODE[:rows],
        events=events,
        events_dropped=max(0, n_ev - cap),
        summary=dict(zip(engine.SUMMARY_FIELDS, summary.tolist(), strict=True)),
        metadata=describe(sim),
        measurements=Y[:rows],
        measurement_names=tuple(sim.plant.state_names[i] for i in sensors.meas),
    )


def describe(sim: Simulation) -> dict[str, Any]:
    """Everything needed to reproduce the run, as plain data."""
    meta = {
        "plant": {
            "kind": sim.plant.kind,
            "description": sim.plant.description,
            "wheel_speed": sim.plant.wheel_speed,
            "states": list(sim.plant.state_names),
            "inputs": list(sim.plant.input_names),
        },
        "controller": sim.controller.description,
        "duration": sim.duration,
        "initial_state": dict(zip(sim.plant.state_names, sim.x0.tolist(), strict=True)),
        "friction": sim.friction.to_dict(),
        "sensors": sim.sensors.to_dict(),
        "actuators": sim.actuators.to_dict(),
        "settings": {
            **sim.settings.to_dict(),
            "substeps_used": 1 if sim.exact else sim.substeps,
            "exact_linear_steps": sim.exact,
        },
        "seed": sim.seed,
    }
    meta.update(sim.metadata)
    return meta
