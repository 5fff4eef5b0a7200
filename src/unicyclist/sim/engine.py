"""The compiled sampled-data loop: a continuous plant, a digital controller, a zero-order hold.

One explicit loop (compiled with numba, explicit loops, ``cache=True``) runs a continuous
plant ``x' = f(x, u)`` under a controller that is called once per sample period ``T``:

1. at ``t_k = k T`` the sensors sample the plant state (seeded Gaussian noise, optional
   quantisation);
2. the controller maps measurements and references to motor torque commands and updates
   its own state (one call of its step function);
3. the commands, limited to the motors' ratings (peak torque and, where a top speed is
   given, the torque-speed line of :func:`speed_limited` at the motor shaft speed of
   the sample instant), reach the motors a computation delay ``d`` after the sample
   (``0 <= d <= T``; until then the previous command stays) and are held constant
   until they are replaced (zero-order hold), optionally through a first-order motor lag;
4. the plant is integrated from ``t_k`` to ``t_{k+1}`` with a fixed number of classical
   fourth-order Runge-Kutta substeps, never with a variable-step solver that steps over
   a sample instant. A linear plant without motor lags is instead stepped exactly, by
   its zero-order-hold transition matrices for the current friction mode (computed once
   per run); a sample in which a friction event occurs is finished by Runge-Kutta steps
   from the located event on.

Yaw friction (thesis 6.2, figure 6.2.1): the viscous part lives in the plant (``f_psi``);
Coulomb friction enters through the plant input ``F`` as a hybrid system with three
modes. While **stuck** the yaw rate is held at exactly zero by the constraint torque that
makes its acceleration zero (the plant is affine in ``F``, so two evaluations of ``f``
give it), and the mode ends when that torque would exceed the breakaway level. While
**slipping** the kinematic level opposes the motion, and the mode ends when the yaw rate
reaches zero. Both events are located inside the substep (Illinois root finding on the
Runge-Kutta step length), the state is advanced exactly to the event and the remainder of
the substep runs in the new mode: no chattering, and no step across a sticking event.

The friction modes, the stuck constraint torque and the Runge-Kutta step are the hybrid
kernel's (:mod:`unicyclist.sim.hybrid`), which the identification's predictor compiles
too; the summary row is the declared layout :data:`SUMMARY`.

Plants and controllers are passed as numba first-class functions (``cfunc`` objects with
the signatures :data:`RHS_SIG` and :data:`CONTROLLER_SIG`), so one cached compilation of
the loop serves every plant and every controller.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba import types
from numpy.typing import NDArray

from unicyclist.controllers.interface import CONTROLLER_SIG
from unicyclist.layout import Field, Layout
from unicyclist.sim import hybrid

__all__ = [
    "CONTROLLER_SIG",
    "EVENT_NAMES",
    "MODE_NAMES",
    "N_SUMMARY",
    "RHS_SIG",
    "SUMMARY",
    "SUMMARY_FIELDS",
    "BatchRows",
    "ControllerData",
    "FrictionData",
    "LoopData",
    "MotorData",
    "PlantData",
    "Recording",
    "SensorData",
    "run_batch",
    "run_one",
    "speed_limited",
]

_F64 = NDArray[np.float64]


class PlantData(NamedTuple):
    """The plant as the loop sees it (indices are -1 where the plant lacks the state)."""

    p: _F64
    """Parameter vector passed to the right-hand side."""
    x0: _F64
    """Initial state."""
    yaw: int
    """Index of the yaw rate psi_dot."""
    fidx: int
    """Index of the Coulomb friction input F."""
    pitch_idx: int
    """Index of theta (falls in pitch)."""
    roll_idx: int
    """Index of phi (falls in roll)."""
    psi_idx: int
    """Index of the heading psi (summary)."""
    omega_idx: int
    """Index of the wheel speed Omega (summary)."""
    exact: bool
    """Step the linear plant exactly by ``PH``, ``GA`` (see :func:`run_one`)."""
    PH: NDArray[np.float64]
    """(2, n, n) transition matrices: free or slipping, stuck."""
    GA: NDArray[np.float64]
    """(2, n, m) input matrices, same modes."""


class ControllerData(NamedTuple):
    """The bound controller's constants and initial state."""

    c: _F64
    z0: _F64


class LoopData(NamedTuple):
    """Timing, fall limits and the signals held over each sample."""

    T: float
    """Sample period, s."""
    n_steps: int
    """Samples to run."""
    n_sub: int
    """Runge-Kutta substeps per sample."""
    pitch_limit: float
    """|theta| beyond which the robot has fallen, rad."""
    roll_limit: float
    """|phi| beyond which the robot has fallen, rad."""
    refs: NDArray[np.float64]
    """(n_steps, n_references) references."""
    uff: NDArray[np.float64]
    """(n_steps, n_inputs) feed-forward torques."""
    psi_ref: int
    """Reference column of the heading command psi_c (-1: none)."""
    omega_ref: int
    """Reference column of the wheel-speed command Omega_c (-1: none)."""
    settle_from: int
    """First sample counted in the settled tracking errors."""
    delay: float
    """Computation delay d, s (0 <= d <= T): the command computed at ``t_k`` reaches the
    motors at ``t_k + d``; d = T is a delay of one whole sample."""
    held0: _F64
    """(n_inputs,) command at the motors before the first one computed arrives (used
    only with a delay; e.g. the previous command of a loop stepped one sample at a
    time)."""


class SensorData(NamedTuple):
    """What the sensors measure and how badly."""

    meas: NDArray[np.int64]
    """Plant state index of each measurement."""
    noise_std: _F64
    """Gaussian noise standard deviation per measurement."""
    quant: _F64
    """Quantisation step per measurement (0: none)."""
    seed: int
    """Noise seed (-1: the generator is not reseeded)."""


class MotorData(NamedTuple):
    """Torque limits, first-order lags and top speeds per plant input."""

    limits: _F64
    tau: _F64
    speed_max: _F64
    """Top (no-load) speed of each input's motor, rad/s at its shaft (inf: none)."""
    speed_gain: NDArray[np.float64]
    """(m, n): motor shaft speed of input ``j`` = ``p[speed_ratio[j]] * speed_gain[j] @ x``."""
    speed_ratio: NDArray[np.int64]
    """Index in the parameter vector of each input's gear ratio (-1: ratio 1)."""


class FrictionData(NamedTuple):
    """Coulomb yaw friction levels at the contact, N m."""

    kinematic: float
    stiction: float


class Recording(NamedTuple):
    """Where one run writes its history (rows of zero length when ``record`` is false)."""

    record: bool
    X: _F64
    Z: _F64
    C: _F64
    A: _F64
    FF: _F64
    MODE: NDArray[np.int8]
    ev_t: _F64
    ev_code: NDArray[np.int16]
    summary: _F64
    Y: _F64
    """Sensor readings the controller was given, one row per recorded instant (noise and
    quantisation included; a fall's last row, which no sensor sampled, holds the true
    state)."""


class BatchRows(NamedTuple):
    """What varies from run to run of a batch: row ``i`` of each array is run ``i``."""

    P: NDArray[np.float64]
    CP: NDArray[np.float64]
    X0: NDArray[np.float64]
    FK: _F64
    FS: _F64
    seeds: NDArray[np.int64]
    PH: NDArray[np.float64]
    GA: NDArray[np.float64]
    refs: NDArray[np.float64]
    """(runs or 1, n_steps, n_references): per-run reference tables, or one shared by
    all."""


_V = types.float64[::1]
RHS_SIG = types.void(_V, _V, _V, _V)
"""Plant right-hand side ``rhs(x, u, p, xdot)``: writes ``xdot`` for state ``x``, input
``u`` (the plant's inputs, e.g. Gamma_w, Gamma_t, F) and parameter vector ``p``."""

# friction modes (the hybrid kernel's)
FREE = hybrid.FREE
STUCK = hybrid.STUCK
SLIP = hybrid.SLIP
MODE_NAMES = hybrid.MODE_NAMES

# event codes (ints in the compiled loop, names in results)
EV_STICK = 1
EV_BREAKAWAY = 2
EV_REVERSE = 3
EV_PITCH = 10
EV_ROLL = 11
EV_NONFINITE = 12
EVENT_NAMES = {
    EV_STICK: "stick",
    EV_BREAKAWAY: "breakaway",
    EV_REVERSE: "reverse",
    EV_PITCH: "fall_pitch",
    EV_ROLL: "fall_roll",
    EV_NONFINITE: "non_finite",
}

SUMMARY = Layout(
    "summary",
    [
        Field(
            "status", unit="-", doc="0: ran to the end; else the code of the event that stopped it"
        ),
        Field("t_end", unit="s", doc="time reached"),
        Field("max_abs_pitch", unit="rad", doc="largest abs(theta)"),
        Field("max_abs_roll", unit="rad", doc="largest abs(phi)"),
        Field("final_heading", unit="rad", doc="psi at the end (NaN without a heading state)"),
        Field("final_yaw_rate", unit="rad/s", doc="psi_dot at the end (NaN without one)"),
        Field("rms_command_0", unit="N m", doc="RMS command of the first plant input"),
        Field("rms_command_1", unit="N m", doc="RMS command of the second plant input"),
        Field("max_abs_command", unit="N m", doc="largest abs(command) over the commanded inputs"),
        Field("stick_slip_events", unit="-", doc="number of friction mode changes"),
        Field("stuck_fraction", unit="-", doc="share of the samples spent stuck"),
        Field(
            "saturated_fraction", unit="-", doc="share of the samples with a command at its limit"
        ),
        Field("max_abs_command_0", unit="N m", doc="largest abs(command) of the first plant input"),
        Field(
            "max_abs_command_1", unit="N m", doc="largest abs(command) of the second plant input"
        ),
        Field(
            "settled_heading_error",
            unit="rad",
            doc="mean abs(psi_c - psi) from the settling sample on (NaN: none)",
        ),
        Field(
            "settled_speed_error",
            unit="rad/s",
            doc="mean abs(Omega_c - Omega) from the settling sample on (NaN: none)",
        ),
        Field("final_wheel_speed", unit="rad/s", doc="Omega at the end (NaN without one)"),
    ],
)
"""The summary row of one run (:func:`run_one` writes it; :mod:`unicyclist.sim.batch`
keeps one per run)."""
SUMMARY_FIELDS: tuple[str, ...] = SUMMARY.names
N_SUMMARY = SUMMARY.size

_S_STATUS = SUMMARY.at("status")
_S_T_END = SUMMARY.at("t_end")
_S_MAX_PITCH = SUMMARY.at("max_abs_pitch")
_S_MAX_ROLL = SUMMARY.at("max_abs_roll")
_S_HEADING = SUMMARY.at("final_heading")
_S_YAW_RATE = SUMMARY.at("final_yaw_rate")
_S_RMS_0 = SUMMARY.at("rms_command_0")
_S_RMS_1 = SUMMARY.at("rms_command_1")
_S_MAX_C = SUMMARY.at("max_abs_command")
_S_EVENTS = SUMMARY.at("stick_slip_events")
_S_STUCK = SUMMARY.at("stuck_fraction")
_S_SAT = SUMMARY.at("saturated_fraction")
_S_MAX_C0 = SUMMARY.at("max_abs_command_0")
_S_MAX_C1 = SUMMARY.at("max_abs_command_1")
_S_HEADING_ERR = SUMMARY.at("settled_heading_error")
_S_SPEED_ERR = SUMMARY.at("settled_speed_error")
_S_WHEEL = SUMMARY.at("final_wheel_speed")

# fast-math flags that keep NaN and infinity semantics (non-finite states are detected).
# The sample loop is one function on purpose: split into compiled helpers that take the
# run's structures (tried: a summary tally, one function per substep and per sample
# period, inlined or not), it ran 2 to 4 times slower, from the reference counting of
# the structures' arrays at every call. The hybrid kernel's small functions are inlined.
_FAST = {"nsz", "arcp", "contract", "reassoc"}
_jit = nb.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FAST)
_inline = nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath=_FAST)


@_inline
def _event_value(rhs, p, ct, x, a, mode, s, Fs, u, f0, f1):
    """Positive while the current friction mode holds; its zero is the mode change."""
    if mode == SLIP:
        return s * x[ct.yaw]
    if mode == STUCK:
        F = hybrid.required_torque(rhs, p, ct, x, a, u, f0, f1)
        return Fs - abs(F)
    return 1.0


@_inline
def speed_limited(c, peak, w, w_max):
    """Torque ``c`` limited by a DC motor's torque-speed line at shaft speed ``w``.

    Driving in the direction of motion (``c w > 0``) the motor delivers at most
    ``peak (1 - |w| / w_max)``: the peak torque at standstill, falling linearly to zero at
    the top (no-load) speed ``w_max``, and none above it. Braking (``c w <= 0``) it
    delivers up to ``peak``. Returns the limited torque.
    """
    if c * w > 0.0:
        lim = peak * (1.0 - abs(w) / w_max)
        if lim < 0.0:
            lim = 0.0
        if c > lim:
            c = lim
        elif c < -lim:
            c = -lim
    return c


@_inline
def _sample(x, meas, noise_std, quant, y):
    """Sensors: ``y[i]`` is state ``meas[i]`` with seeded Gaussian noise, then quantised."""
    for i in range(y.size):
        v = x[meas[i]]
        if noise_std[i] > 0.0:
            v += noise_std[i] * np.random.standard_normal()  # noqa: NPY002
        if quant[i] > 0.0:
            v = quant[i] * math.floor(v / quant[i] + 0.5)
        y[i] = v


@_inline
def _mode_code(mode, s):
    """Friction mode as recorded: free 0, stuck 1, slipping forwards 2, backwards 3."""
    return mode if mode != SLIP else (2 if s > 0 else 3)


@_inline
def _breakaway(rhs, p, ct, x, a, ub, f0b, f1b, Fs, mode, s):
    """A stuck wheel whose held torque just changed: (mode, direction, whether it broke
    away)."""
    F_req = hybrid.required_torque(rhs, p, ct, x, a, ub, f0b, f1b)
    if abs(F_req) > Fs:
        mode, s = hybrid.new_mode_at_rest(F_req, Fs)
        return mode, s, True
    return mode, s, False


@_inline
def _substeps(T, n_sub, d):
    """Substeps of a sample with a computation delay ``d``: (n1, h1, n2, h2), n1 of
    length h1 before the command arrives, then n2 of length h2 (d = 0: n1 = 0 and n2 =
    n_sub of T / n_sub, as without delay; d = T: n2 = 1 of length 0, the arrival at the
    sample's end)."""
    if d <= 0.0:
        return 0, 0.0, n_sub, T / n_sub
    n1 = max(1, math.ceil(n_sub * d / T - 1e-9))
    n2 = max(1, math.ceil(n_sub * (T - d) / T - 1e-9))
    return n1, d / n1, n2, max(T - d, 0.0) / n2


@_inline
def _record_row(X, Z, C, A, FF, MODE, k, x, z, cmd, a, Ff, code):
    """Write row ``k`` of the recorded history."""
    for i in range(x.size):
        X[k, i] = x[i]
    for i in range(z.size):
        Z[k, i] = z[i]
    for j in range(a.size):
        C[k, j] = cmd[j]
        A[k, j] = a[j]
    FF[k] = Ff
    MODE[k] = code


@_jit
def run_one(rhs, ctrl, plant, controller, loop, sensors, motors, friction, out):
    """Run one closed loop for ``loop.n_steps`` samples; returns (rows, events).

    ``rhs`` and ``ctrl`` are the plant's right-hand side (:data:`RHS_SIG`) and the
    controller's step (:data:`CONTROLLER_SIG`); the other arguments are the typed
    structures :class:`PlantData`, :class:`ControllerData`, :class:`LoopData`,
    :class:`SensorData`, :class:`MotorData`, :class:`FrictionData` and
    :class:`Recording`.

    ``loop.delay``: each command reaches the motors that long after its sample instant
    (the command before it, ``loop.held0`` at first, stays until then); the recorded
    command ``C`` of a row is the one computed at that instant, ``A`` the torque
    applied.

    ``plant.exact``: the plant is linear and ``PH[0], GA[0]`` (free or slipping) and
    ``PH[1], GA[1]`` (stuck: yaw-rate row constrained) are its exact zero-order-hold
    transition matrices over one sample period; a sample without a friction event is
    then one exact step (``n_sub`` is ignored), and a sample with an event is finished
    by Runge-Kutta steps from the event on.

    Rows of ``X`` (states), ``Z`` (controller states), ``C`` (commands), ``A`` (applied
    input torques), ``FF`` (friction torque), ``MODE`` (friction mode) are written at each
    sample instant when ``record`` is true (``n_steps + 1`` rows for a complete run), and
    ``Y`` receives the sensor readings the controller was given (noise and quantisation
    included; a fall's last row, which no sensor sampled, holds the true state).
    Events (friction transitions, falls) go to ``ev_t`` / ``ev_code`` up to their length;
    ``summary`` receives the :data:`SUMMARY_FIELDS`. Returns (rows, events).

    Tracking: ``plant.omega_idx`` is the wheel-speed state, ``loop.psi_ref`` /
    ``loop.omega_ref`` the reference columns of the heading and wheel-speed commands
    (-1: none); the settled
    errors are the means of |psi_c - psi| and |Omega_c - Omega| over the sample instants
    from ``loop.settle_from`` on (NaN when the run stopped before).
    """
    p, x0, yaw, fidx = plant.p, plant.x0, plant.yaw, plant.fidx
    pitch_idx, roll_idx, psi_idx = plant.pitch_idx, plant.roll_idx, plant.psi_idx
    omega_idx = plant.omega_idx
    exact, PH, GA = plant.exact, plant.PH, plant.GA
    cp, z0 = controller.c, controller.z0
    T, n_steps, n_sub = loop.T, loop.n_steps, loop.n_sub
    pitch_limit, roll_limit, refs, uff = loop.pitch_limit, loop.roll_limit, loop.refs, loop.uff
    psi_ref, omega_ref, settle_from = loop.psi_ref, loop.omega_ref, loop.settle_from
    delay = loop.delay
    meas, noise_std, quant, seed = sensors.meas, sensors.noise_std, sensors.quant, sensors.seed
    limits, tau = motors.limits, motors.tau
    speed_max, speed_gain, speed_ratio = motors.speed_max, motors.speed_gain, motors.speed_ratio
    Fk, Fs = friction.kinematic, friction.stiction
    record, X, Z, C, A, FF, MODE = out.record, out.X, out.Z, out.C, out.A, out.FF, out.MODE
    ev_t, ev_code, summary, Y = out.ev_t, out.ev_code, out.summary, out.Y
    n = x0.size
    m = limits.size
    ny = meas.size
    nz = z0.size
    W = hybrid.work(n, m)
    ct = hybrid.Contact(yaw, fidx, Fk, Fs, 0.0)
    ub = np.zeros(m)
    f0b = np.zeros(n)
    f1b = np.zeros(n)
    x = x0.copy()
    a = np.zeros(m)
    z = z0.copy()
    zc = np.empty(nz)
    y = np.empty(ny)
    r = np.empty(refs.shape[1])
    ucmd = np.empty(m)
    cmd = np.zeros(m)
    held = np.zeros(m)  # the command at the motors (cmd, a computation delay later)
    drive = hybrid.Drive(held, tau)
    xn = np.empty(n)
    an = np.empty(m)
    xs = np.empty(n)
    as_ = np.empty(m)
    if seed >= 0:
        np.random.seed(seed)  # noqa: NPY002 - numba: per-thread generator, seeded per run
    friction = yaw >= 0 and fidx >= 0 and Fs > 0.0
    if exact:
        n_sub = 1
    n1, h1, n2, h2 = _substeps(T, n_sub, delay)
    n_ev = 0
    n_trans = 0
    n_stuck = 0
    n_sat = 0
    max_p = 0.0
    max_r = 0.0
    sum_c0 = 0.0
    sum_c1 = 0.0
    max_c = 0.0
    max_c0 = 0.0
    max_c1 = 0.0
    sum_he = 0.0
    sum_se = 0.0
    n_set = 0
    status = 0
    t_end = 0.0
    mode = FREE
    s = 0.0
    rows = 0
    for j in range(m):
        a[j] = 0.0
        if delay > 0.0:
            held[j] = loop.held0[j]
            if tau[j] <= 0.0:
                a[j] = held[j]
    k = 0
    while True:
        t = k * T
        # ---- 1. sample the sensors
        _sample(x, meas, noise_std, quant, y)
        kk = min(k, n_steps - 1)
        for i in range(r.size):
            r[i] = refs[kk, i]
        # ---- 2. controller (on a copy at the final instant: only the command is recorded)
        for i in range(nz):
            zc[i] = z[i]
        ctrl(t, zc, y, r, cp, ucmd)
        sat = False
        for j in range(m):
            c = ucmd[j] + uff[kk, j]
            if c > limits[j]:
                c = limits[j]
                sat = True
            elif c < -limits[j]:
                c = -limits[j]
                sat = True
            if speed_max[j] < math.inf:
                # torque-speed line of the motor at its shaft speed (see speed_limited)
                w = 0.0
                for i in range(n):
                    w += speed_gain[j, i] * x[i]
                if speed_ratio[j] >= 0:
                    w *= p[speed_ratio[j]]
                cl = speed_limited(c, limits[j], w, speed_max[j])
                if cl != c:
                    c = cl
                    sat = True
            cmd[j] = c
            if delay <= 0.0:
                held[j] = c
                if tau[j] <= 0.0:
                    a[j] = c  # zero-order hold without lag
        if k == 0 and friction:
            if x[yaw] == 0.0:
                F_req = hybrid.required_torque(rhs, p, ct, x, a, ub, f0b, f1b)
                mode, s = hybrid.new_mode_at_rest(F_req, Fs)
                if mode == SLIP:
                    if n_ev < ev_t.size:
                        ev_t[n_ev] = t
                        ev_code[n_ev] = EV_BREAKAWAY
                    n_ev += 1
                    n_trans += 1
            else:
                mode, s = SLIP, (1.0 if x[yaw] > 0 else -1.0)
        elif friction and mode == STUCK and delay <= 0.0:
            # the held torque changed at the sample instant: breakaway check
            mode, s, broke = _breakaway(rhs, p, ct, x, a, ub, f0b, f1b, Fs, mode, s)
            if broke:
                if n_ev < ev_t.size:
                    ev_t[n_ev] = t
                    ev_code[n_ev] = EV_BREAKAWAY
                n_ev += 1
                n_trans += 1
        # ---- record this instant
        Ff = 0.0
        if record and friction:
            Ff = hybrid.friction_torque(rhs, p, ct, mode, s, x, a, ub, f0b, f1b)
        if record:
            _record_row(X, Z, C, A, FF, MODE, k, x, z, cmd, a, Ff, _mode_code(mode, s))
            if fidx >= 0:
                A[k, fidx] = a[fidx] + Ff
            for i in range(ny):
                Y[k, i] = y[i]
        rows = k + 1
        if pitch_idx >= 0:
            max_p = max(max_p, abs(x[pitch_idx]))
        if roll_idx >= 0:
            max_r = max(max_r, abs(x[roll_idx]))
        if k == n_steps:
            t_end = t
            break
        # statistics over the held commands
        if m > 0:
            sum_c0 += cmd[0] * cmd[0]
        if m > 1:
            sum_c1 += cmd[1] * cmd[1]
        for j in range(m):
            if j != fidx:
                max_c = max(max_c, abs(cmd[j]))
        if m > 0:
            max_c0 = max(max_c0, abs(cmd[0]))
        if m > 1:
            max_c1 = max(max_c1, abs(cmd[1]))
        if k >= settle_from:
            n_set += 1
            if psi_ref >= 0 and psi_idx >= 0:
                sum_he += abs(r[psi_ref] - x[psi_idx])
            if omega_ref >= 0 and omega_idx >= 0:
                sum_se += abs(r[omega_ref] - x[omega_idx])
        if sat:
            n_sat += 1
        if mode == STUCK:
            n_stuck += 1
        for i in range(nz):
            z[i] = zc[i]
        # ---- 3./4. integrate over the sample period
        tt = t
        stop = False
        for q in range(n1 + n2):
            if q == n1 and n1 > 0:
                # the command computed at t reaches the motors (computation delay)
                for j in range(m):
                    held[j] = cmd[j]
                    if tau[j] <= 0.0:
                        a[j] = cmd[j]
                if friction and mode == STUCK:
                    mode, s, broke = _breakaway(rhs, p, ct, x, a, ub, f0b, f1b, Fs, mode, s)
                    if broke:
                        if n_ev < ev_t.size:
                            ev_t[n_ev] = tt
                            ev_code[n_ev] = EV_BREAKAWAY
                        n_ev += 1
                        n_trans += 1
            remaining = h1 if q < n1 else h2
            guard = 0
            t_prev = tt
            p_prev = abs(x[pitch_idx]) if pitch_idx >= 0 else 0.0
            r_prev = abs(x[roll_idx]) if roll_idx >= 0 else 0.0
            while remaining > 0.0:
                if exact and guard == 0 and remaining == T:
                    # exact zero-order-hold step of the linear plant in the current mode
                    ms = 1 if mode == STUCK else 0
                    for j in range(m):
                        ub[j] = a[j]
                    if mode == SLIP:
                        ub[fidx] = a[fidx] - Fk * s
                    for i in range(n):
                        acc = 0.0
                        for q in range(n):
                            acc += PH[ms, i, q] * x[q]
                        for q in range(m):
                            acc += GA[ms, i, q] * ub[q]
                        xn[i] = acc
                    if mode == STUCK:
                        xn[yaw] = 0.0
                    for j in range(m):
                        an[j] = a[j]
                else:
                    hybrid.rk4_step(rhs, p, ct, mode, s, remaining, x, a, drive, W, xn, an)
                g_end = 1.0
                if friction and mode != FREE:
                    g_end = _event_value(rhs, p, ct, xn, an, mode, s, Fs, ub, f0b, f1b)
                if g_end < 0.0 and guard < 16:
                    guard += 1
                    # locate the event: Illinois iteration on the step length
                    lo = 0.0
                    g_lo = _event_value(rhs, p, ct, x, a, mode, s, Fs, ub, f0b, f1b)
                    if g_lo < 0.0:
                        g_lo = 0.0
                    hi = remaining
                    g_hi = g_end
                    side = 0
                    for _it in range(100):
                        if hi - lo <= 1e-14 * (1.0 + tt):
                            break
                        den = g_lo - g_hi
                        tm = (lo * (-g_hi) + hi * g_lo) / den if den > 0.0 else 0.5 * (lo + hi)
                        if not (tm > lo and tm < hi):
                            tm = 0.5 * (lo + hi)
                        hybrid.rk4_step(rhs, p, ct, mode, s, tm, x, a, drive, W, xs, as_)
                        gm = _event_value(rhs, p, ct, xs, as_, mode, s, Fs, ub, f0b, f1b)
                        if gm < 0.0:
                            hi = tm
                            g_hi = gm
                            if side == -1:
                                g_lo *= 0.5
                            side = -1
                        else:
                            lo = tm
                            g_lo = gm
                            if side == 1:
                                g_hi *= 0.5
                            side = 1
                        if gm == 0.0:
                            hi = tm
                            break
                    # advance to just past the event, in the old mode
                    hybrid.rk4_step(rhs, p, ct, mode, s, hi, x, a, drive, W, xs, as_)
                    for i in range(n):
                        x[i] = xs[i]
                    for j in range(m):
                        a[j] = as_[j]
                    tt += hi
                    remaining -= hi
                    code = 0
                    if mode == SLIP:
                        x[yaw] = 0.0  # the yaw rate reached zero exactly
                        F_req = hybrid.required_torque(rhs, p, ct, x, a, ub, f0b, f1b)
                        old_s = s
                        mode, s = hybrid.new_mode_at_rest(F_req, Fs)
                        code = EV_STICK if mode == STUCK else EV_REVERSE
                        if mode == SLIP and s == old_s:
                            code = 0  # grazed zero and carried on: no change
                    else:  # STUCK -> breakaway
                        F_req = hybrid.required_torque(rhs, p, ct, x, a, ub, f0b, f1b)
                        mode, s = SLIP, (1.0 if F_req < 0.0 else -1.0)
                        code = EV_BREAKAWAY
                    if code != 0:
                        if n_ev < ev_t.size:
                            ev_t[n_ev] = tt
                            ev_code[n_ev] = code
                        n_ev += 1
                        n_trans += 1
                else:
                    for i in range(n):
                        x[i] = xn[i]
                    for j in range(m):
                        a[j] = an[j]
                    tt += remaining
                    remaining = 0.0
            # ---- falls and non-finite values, checked after every substep
            bad = 0
            for i in range(n):
                if not math.isfinite(x[i]):
                    bad = EV_NONFINITE
            t_fall = tt
            if bad == 0 and pitch_idx >= 0 and abs(x[pitch_idx]) > pitch_limit:
                bad = EV_PITCH
                # crossing time by linear interpolation within the substep (a state
                # already beyond the limit when the substep began fell at its start)
                t_fall = t_prev
                if p_prev < pitch_limit:
                    t_fall += (tt - t_prev) * (pitch_limit - p_prev) / (abs(x[pitch_idx]) - p_prev)
            if bad == 0 and roll_idx >= 0 and abs(x[roll_idx]) > roll_limit:
                bad = EV_ROLL
                t_fall = t_prev
                if r_prev < roll_limit:
                    t_fall += (tt - t_prev) * (roll_limit - r_prev) / (abs(x[roll_idx]) - r_prev)
            if bad != 0:
                status = bad
                t_end = tt
                if n_ev < ev_t.size:
                    ev_t[n_ev] = t_fall
                    ev_code[n_ev] = bad
                n_ev += 1
                stop = True
                break
        if stop:
            if record:
                # the state at the fall, as the last row
                _record_row(X, Z, C, A, FF, MODE, k + 1, x, z, cmd, a, 0.0, _mode_code(mode, s))
                for i in range(ny):
                    Y[k + 1, i] = x[meas[i]]
            rows = k + 2
            if pitch_idx >= 0 and math.isfinite(x[pitch_idx]):
                max_p = max(max_p, abs(x[pitch_idx]))
            if roll_idx >= 0 and math.isfinite(x[roll_idx]):
                max_r = max(max_r, abs(x[roll_idx]))
            break
        k += 1
    # samples whose commands were held: k of a complete run, k + 1 when sample k fell
    ns = max(k + 1 if status != 0 else k, 1)
    summary[_S_STATUS] = status
    summary[_S_T_END] = t_end
    summary[_S_MAX_PITCH] = max_p
    summary[_S_MAX_ROLL] = max_r
    summary[_S_HEADING] = x[psi_idx] if psi_idx >= 0 else np.nan
    summary[_S_YAW_RATE] = x[yaw] if yaw >= 0 else np.nan
    summary[_S_RMS_0] = math.sqrt(sum_c0 / ns)
    summary[_S_RMS_1] = math.sqrt(sum_c1 / ns)
    summary[_S_MAX_C] = max_c
    summary[_S_EVENTS] = n_trans
    summary[_S_STUCK] = n_stuck / ns
    summary[_S_SAT] = n_sat / ns
    summary[_S_MAX_C0] = max_c0
    summary[_S_MAX_C1] = max_c1
    summary[_S_HEADING_ERR] = (
        sum_he / n_set if n_set > 0 and psi_ref >= 0 and psi_idx >= 0 else np.nan
    )
    ok_w = n_set > 0 and omega_ref >= 0 and omega_idx >= 0
    summary[_S_SPEED_ERR] = sum_se / n_set if ok_w else np.nan
    summary[_S_WHEEL] = x[omega_idx] if omega_idx >= 0 else np.nan
    return rows, n_ev


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath=_FAST)
def run_batch(rhs, ctrl, plant, z0, loop, sensors, motors, rows, summaries):
    """Many runs in parallel (summary only): row ``i`` of each array of ``rows``
    (:class:`BatchRows`: plant parameters, controller constants, initial state, friction
    levels, seed, transition matrices, reference table) defines run ``i``; ``plant``
    gives the indices (its own arrays are not used), ``loop`` the timing and limits (its
    ``refs`` are replaced by the run's table), ``summaries[i]`` receives run ``i``'s
    summary."""
    R = rows.X0.shape[0]
    n = rows.X0.shape[1]
    m = motors.limits.size
    nz = z0.size
    n_tables = rows.refs.shape[0]  # 1: one table shared by all runs
    for i in nb.prange(R):
        out = Recording(
            False,
            np.empty((0, n)),
            np.empty((0, nz)),
            np.empty((0, m)),
            np.empty((0, m)),
            np.empty(0),
            np.empty(0, dtype=np.int8),
            np.empty(0),
            np.empty(0, dtype=np.int16),
            summaries[i],
            np.empty((0, sensors.meas.size)),
        )
        pl = PlantData(
            rows.P[i],
            rows.X0[i],
            plant.yaw,
            plant.fidx,
            plant.pitch_idx,
            plant.roll_idx,
            plant.psi_idx,
            plant.omega_idx,
            plant.exact,
            rows.PH[i],
            rows.GA[i],
        )
        lp = LoopData(
            loop.T,
            loop.n_steps,
            loop.n_sub,
            loop.pitch_limit,
            loop.roll_limit,
            rows.refs[i % n_tables],
            loop.uff,
            loop.psi_ref,
            loop.omega_ref,
            loop.settle_from,
            loop.delay,
            loop.held0,
        )
        sens = SensorData(sensors.meas, sensors.noise_std, sensors.quant, rows.seeds[i])
        run_one(
            rhs,
            ctrl,
            pl,
            ControllerData(rows.CP[i], z0),
            lp,
            sens,
            motors,
            FrictionData(rows.FK[i], rows.FS[i]),
            out,
        )
