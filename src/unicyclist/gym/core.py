"""The compiled step shared by every environment: N robots advanced by one control interval.

An environment's action is a pair of motor torques held constant over one control
interval (a zero-order hold, as the sampled-data engine holds a controller's command).
:func:`step_batch` advances every robot of a batch over that interval by calling the
engine's own loop (:func:`unicyclist.sim.engine.run_one`) for one sample with a
controller that simply replays the action, so an environment integrates exactly as the
engine does: the full nonlinear plant by fixed Runge-Kutta substeps, the stick-slip yaw
friction of thesis 6.2 with its events located inside the substep, the motors' peak
torques and torque-speed lines, and falls detected after every substep.

The single call into the engine is :func:`_advance_one`; pointing the environments at
another integration kernel means changing that one function.

:class:`Robot` packs, once per environment, everything the kernel needs for one robot
model (plant, parameter vector, motor limits, loop settings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.params import (
    MotorLimits,
    Parameters,
    load,
    load_motor_limits,
    motor_limits,
    motor_preset,
    preset,
    preset_names,
)
from unicyclist.sim import engine
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.loop import LoopSettings, prepare
from unicyclist.sim.plants import Plant, nonlinear_plant

__all__ = [
    "ACTION_NAMES",
    "Robot",
    "Stepper",
    "check_actions",
    "make_robot",
    "resolve_params",
    "step_batch",
    "step_batch_parallel",
]

ACTION_NAMES: tuple[str, ...] = ("Gamma_w", "Gamma_t")
"""The two motor torques an action holds, N m at the motor shafts (plant input order)."""

_F64 = NDArray[np.float64]


def _held_controller(m: int) -> BoundController:
    """The held action as a bound controller (for :func:`prepare`'s checks and packing)."""
    return BoundController(
        name="held action",
        step=_held,
        constants=np.zeros(m),
        initial_state=np.zeros(0),
        state_names=(),
        reference_names=(),
        description={"name": "held action"},
    )


@dataclass(frozen=True)
class Robot:
    """One robot model as the kernel sees it (built by :func:`make_robot`)."""

    params: Parameters
    motors: MotorLimits
    plant: Plant
    limits: _F64
    """Peak motor torques of the two actions, N m (motor shaft)."""
    sample_period: float
    """Control interval, s."""
    fall_angle: float
    """|pitch| or |roll| beyond which the robot has fallen, rad."""
    inputs: tuple[Any, ...]
    """The kernel's settings: plant indices and substeps, timing and fall limits, the
    motors' peaks, top speeds and shaft-speed rows (see :func:`step_batch`)."""

    @property
    def n(self) -> int:
        return self.plant.n

    def index(self, name: str) -> int:
        return self.plant.index(name)


def resolve_params(params: Parameters | str | Path | None) -> tuple[Parameters, MotorLimits]:
    """A robot and its motors from a :class:`Parameters`, a preset name or a TOML path.

    A preset gets its motor preset where there is one (``"thesis"``: chapter 2), other
    robots the limits of their file's ``[motors]`` table or, failing that,
    :func:`unicyclist.params.default_motor_limits`.
    """
    given: MotorLimits | None = None
    if params is None:
        params = "thesis"
    if isinstance(params, Parameters):
        p = params
    elif isinstance(params, str) and params in preset_names():
        p = preset(params)
    elif isinstance(params, str | Path):
        path = Path(params)
        if not path.is_file():
            raise SimulationError(
                f"params = {str(params)!r} is neither a preset ({', '.join(preset_names())}) "
                "nor a parameter file"
            )
        p = load(path)
        given = load_motor_limits(path)
    else:
        raise SimulationTypeError(
            f"params = {params!r}: expected a Parameters, a preset name or a TOML file path"
        )
    if given is None and p == preset("thesis"):
        given = motor_preset("thesis")
    return p, motor_limits(p, given)


def make_robot(
    params: Parameters,
    motors: MotorLimits,
    *,
    sample_period: float,
    substeps: int = 2,
    fall_angle: float = math.radians(45.0),
    top_speeds: bool = True,
) -> Robot:
    """Pack robot ``params`` with ``motors`` for :func:`step_batch`.

    Parameters
    ----------
    params, motors
        The robot and its motors (peak torques bound the actions).
    sample_period
        Control interval, s (the action is held over it).
    substeps
        Runge-Kutta substeps per interval.
    fall_angle
        |pitch| or |roll| beyond which the robot has fallen, rad.
    top_speeds
        Apply the motors' torque-speed lines where their top speeds are finite.
    """
    settings = LoopSettings(
        sample_period=sample_period,
        substeps=substeps,
        pitch_limit=fall_angle,
        roll_limit=fall_angle,
        event_capacity=0,
    )
    top = {"Gamma_w": motors.wheel_speed_max, "Gamma_t": motors.turntable_speed_max}
    act = ActuatorConfig(
        limits={"Gamma_w": motors.wheel_peak, "Gamma_t": motors.turntable_peak},
        speed_limits={k: v for k, v in top.items() if top_speeds and math.isfinite(v)},
    )
    plant = nonlinear_plant("full", params)
    sim = prepare(plant, _held_controller(plant.m), sample_period, actuators=act, settings=settings)
    pl, _ctrl, loop, _sensors, mot, _fr = sim.engine_inputs()
    ci = np.array(
        [pl.yaw, pl.fidx, pl.pitch_idx, pl.roll_idx, pl.psi_idx, pl.omega_idx, loop.n_sub],
        dtype=np.int64,
    )
    cf = np.array([loop.T, loop.pitch_limit, loop.roll_limit])
    return Robot(
        params=params,
        motors=motors,
        plant=plant,
        limits=np.array([motors.wheel_peak, motors.turntable_peak]),
        sample_period=float(sample_period),
        fall_angle=float(fall_angle),
        inputs=(ci, cf, mot.limits, mot.speed_max, mot.speed_gain, mot.speed_ratio),
    )


# ------------------------------------------------------------------------------ kernel

_jit = nb.njit(cache=True, nogil=True)


@nb.cfunc(CONTROLLER_SIG, cache=True)
def _held(t, z, y, r, c, u):  # pragma: no cover - compiled
    """A 'controller' replaying its constants as the command: the action being held."""
    for j in range(u.size):
        u[j] = c[j] if j < c.size else 0.0


# layout of the integer and float settings vectors the kernel takes
_I_NAMES = ("yaw", "fidx", "pitch_idx", "roll_idx", "psi_idx", "omega_idx", "n_sub")
_F_NAMES = ("T", "pitch_limit", "roll_limit")


@_jit
def _advance_one(rhs, ctrl, p, x, cmd, fk, fs, ci, cf, motors, fixed, out):
    """Advance one robot's state ``x`` (in place) over one interval holding ``cmd``.

    The one call into the integration kernel (the engine's loop run for one sample).
    ``fixed`` holds the arrays that are the same for every robot (no transition
    matrices, no references, ideal sensors). Returns the engine's status: 0, or the code
    of the fall or non-finite state that stopped the interval (``x`` is then the state
    at that substep).
    """
    PH, GA, refs, uff, meas, zeros, z0 = fixed
    pl = engine.PlantData(p, x, ci[0], ci[1], ci[2], ci[3], ci[4], ci[5], False, PH, GA)
    loop = engine.LoopData(cf[0], 1, ci[6], cf[1], cf[2], refs, uff, -1, -1, 0, 0.0, cmd)
    sensors = engine.SensorData(meas, zeros, zeros, -1)
    rows, _ = engine.run_one(
        rhs,
        ctrl,
        pl,
        engine.ControllerData(cmd, z0),
        loop,
        sensors,
        motors,
        engine.FrictionData(fk, fs),
        out,
    )
    X = out.X
    for i in range(x.size):
        x[i] = X[rows - 1, i]
    return int(out.summary[0])


@_jit
def _step_range(rhs, ctrl, settings, P, X, U, F, active, out, lo, hi):
    """:func:`step_batch` for robots ``lo`` to ``hi - 1``."""
    ci, cf, limits, speed_max, speed_gain, speed_ratio = settings
    n = X.shape[1]
    m = limits.size
    motors = engine.MotorData(limits, np.zeros(m), speed_max, speed_gain, speed_ratio)
    fixed = (
        np.zeros((2, n, n)),
        np.zeros((2, n, m)),
        np.zeros((1, 0)),
        np.zeros((1, m)),
        np.arange(n),
        np.zeros(n),
        np.zeros(0),
    )
    rec = engine.Recording(
        True,
        np.zeros((3, n)),
        np.zeros((3, 0)),
        np.zeros((3, m)),
        np.zeros((3, m)),
        np.zeros(3),
        np.zeros(3, dtype=np.int8),
        np.zeros(0),
        np.zeros(0, dtype=np.int16),
        np.zeros(engine.N_SUMMARY),
        np.zeros((3, n)),
    )
    cmd = np.zeros(m)
    x = np.zeros(n)
    for i in range(lo, hi):
        if not active[i]:
            continue
        for j in range(m):
            c = U[i, j] if j < U.shape[1] else 0.0
            cmd[j] = c if math.isfinite(c) else 0.0  # the environments refuse non-finite
        for k in range(n):
            x[k] = X[i, k]
        out[i, 0] = _advance_one(
            rhs, ctrl, P[i], x, cmd, F[i, 0], F[i, 1], ci, cf, motors, fixed, rec
        )
        for k in range(n):
            X[i, k] = x[k]
        for j in range(out.shape[1] - 1):
            out[i, 1 + j] = rec.C[0, j]


@_jit
def step_batch(rhs, ctrl, settings, P, X, U, F, active, out):
    """Advance every active robot ``i`` over one control interval.

    ``settings`` (:attr:`Robot.inputs`) holds ``ci``, ``cf``: the plant's state indices,
    substeps and timing (``_I_NAMES``, ``_F_NAMES``), then ``limits``, ``speed_max``,
    ``speed_gain``, ``speed_ratio``: the motors
    (:class:`unicyclist.sim.engine.MotorData`). Row ``i`` of ``P`` (parameter
    vector), ``X`` (state, replaced by the state at the interval's end), ``U`` (the two
    motor torques, clipped to the peaks by the engine), ``F`` (kinematic and stiction
    friction, N m) defines robot ``i``; ``out[i]`` receives the engine's status and the
    two torques the motors delivered (after the torque-speed lines). Inactive rows are
    left as they are.
    """
    _step_range(rhs, ctrl, settings, P, X, U, F, active, out, 0, X.shape[0])


@nb.njit(cache=True, nogil=True, parallel=True)
def step_batch_parallel(rhs, ctrl, settings, P, X, U, F, active, out, shares):
    """:func:`step_batch` split into ``shares`` parts run on numba's threads."""
    R = X.shape[0]
    k = max(1, min(shares, R))
    for c in nb.prange(k):
        _step_range(rhs, ctrl, settings, P, X, U, F, active, out, c * R // k, (c + 1) * R // k)


class _Address(nb.types.WrapperAddressProtocol):
    """A compiled function passed by its address (numba's wrapper address protocol):
    what a ``cfunc`` argument is unboxed to, without the signature check and address
    look-up numba repeats on every call for a ``cfunc`` itself."""

    def __init__(self, fn: Any) -> None:
        self._fn = fn  # keeps the compiled code alive
        self._addr = int(fn.address)
        self._sig = fn._sig

    def __wrapper_address__(self) -> int:
        return self._addr

    def signature(self) -> Any:
        return self._sig


class Stepper:
    """Calls :func:`step_batch` for one robot model with arrays it owns.

    The first call goes through numba's dispatcher (which compiles and checks the
    argument types); later calls reuse the compiled entry point found for those types,
    which skips the per-call type dispatch (a large part of a single robot's step).
    Every array passed is float64 / bool / int64 and C-contiguous, allocated by the
    environments, so the types never change. ``threads`` above 1 steps the robots in
    that many shares on numba's threads (:func:`step_batch_parallel`, compiled on first
    use).
    """

    def __init__(self, robot: Robot, threads: int = 1) -> None:
        self.robot = robot
        self.threads = int(threads)
        self._fixed = (_Address(robot.plant.rhs), _Address(_held), robot.inputs)
        self._entry: Any = None

    def __call__(
        self, P: _F64, X: _F64, U: _F64, F: _F64, active: NDArray[np.bool_], out: _F64
    ) -> None:
        args: tuple[Any, ...] = (*self._fixed, P, X, U, F, active, out)
        fn: Any = step_batch
        if self.threads > 1:
            args = (*args, self.threads)
            fn = step_batch_parallel
        if self._entry is not None:
            self._entry(*args)
            return
        fn(*args)
        sigs = list(fn.signatures)
        if len(sigs) == 1:
            self._entry = fn.overloads[sigs[0]].entry_point


def check_actions(action: Any, low: _F64, high: _F64, *, clip: bool, what: str = "action") -> _F64:
    """``action`` as a float64 array of the bounds' shape, or one clear error.

    Refused: a non-numeric value, the wrong shape, NaN or infinity, and (unless
    ``clip``) a value outside ``[low, high]`` by more than 1e-6 of the bound (float32
    rounding of a bound is clipped silently). With ``clip`` the action is clipped to the
    bounds.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise SimulationTypeError(
            f"{what} = {action!r} is not numeric; expected {low.shape} motor torques, N m"
        ) from None
    if a.shape != low.shape:
        raise SimulationError(
            f"{what} has shape {a.shape}, expected {low.shape} ({', '.join(ACTION_NAMES)} per "
            "robot, N m at the motor shafts)"
        )
    if bool(np.all((a >= low) & (a <= high))):
        return a.copy()  # the common case: finite and within the box
    if not np.all(np.isfinite(a)):
        raise SimulationError(f"{what} holds a non-finite value: {a.tolist()!r}")
    if not clip:
        slack = 1e-6 * np.maximum(np.abs(low), np.abs(high))
        bad = (a < low - slack) | (a > high + slack)
        if np.any(bad):
            i = np.unravel_index(int(np.argmax(bad)), a.shape)
            raise SimulationError(
                f"{what}{list(i)} = {a[i]!r} N m is outside the motor's range "
                f"[{low[i]:g}, {high[i]:g}] (clip_actions=True clips instead)"
            )
    return np.clip(a, low, high)
