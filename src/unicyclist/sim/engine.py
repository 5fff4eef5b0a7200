"""The compiled sampled-data loop: a continuous plant, a digital controller, a zero-order hold.

One explicit loop (compiled with numba, explicit loops, ``cache=True``) runs a continuous
plant ``x' = f(x, u)`` under a controller that is called once per sample period ``T``:

1. at ``t_k = k T`` the sensors sample the plant state (seeded Gaussian noise, optional
   quantisation);
2. the controller maps measurements and references to motor torque commands and updates
   its own state (one call of its step function);
3. the commands, limited to the motors' ratings (peak torque and, where a top speed is
   given, the torque-speed line of :func:`speed_limited` at the motor shaft speed of
   the sample instant), are held constant until ``t_{k+1}`` (zero-order hold),
   optionally through a first-order motor lag;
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

__all__ = [
    "CONTROLLER_SIG",
    "EVENT_NAMES",
    "MODE_NAMES",
    "RHS_SIG",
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

# friction modes
FREE = 0
STUCK = 1
SLIP = 2
MODE_NAMES = {FREE: "free", STUCK: "stuck", SLIP: "slipping"}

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

SUMMARY_FIELDS: tuple[str, ...] = (
    "status",  # 0: ran to the end; otherwise the code of the event that stopped it
    "t_end",  # time reached, s
    "max_abs_pitch",  # rad
    "max_abs_roll",  # rad
    "final_heading",  # rad (NaN without a heading state)
    "final_yaw_rate",  # rad/s (NaN without a yaw-rate state)
    "rms_command_0",  # N m, first plant input
    "rms_command_1",  # N m, second plant input
    "max_abs_command",  # N m, over all commanded inputs
    "stick_slip_events",  # number of friction mode changes
    "stuck_fraction",  # fraction of samples spent stuck
    "saturated_fraction",  # fraction of samples with a command at its limit
    "max_abs_command_0",  # N m, largest |command| of the first plant input
    "max_abs_command_1",  # N m, largest |command| of the second plant input
    "settled_heading_error",  # rad, mean |psi_c - psi| from the settling sample on (NaN: none)
    "settled_speed_error",  # rad/s, mean |Omega_c - Omega| from the settling sample on
    "final_wheel_speed",  # rad/s, Omega at the end (NaN without a wheel-speed state)
)
N_SUMMARY = len(SUMMARY_FIELDS)

# fast-math flags that keep NaN and infinity semantics (non-finite states are detected)
_FAST = {"nsz", "arcp", "contract", "reassoc"}
_jit = nb.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FAST)
_inline = nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath=_FAST)


@_inline
def _required_torque(rhs, p, x, a, yaw, fidx, u, f0, f1):
    """Friction torque that would keep the yaw rate's derivative at zero."""
    for j in range(a.size):
        u[j] = a[j]
    rhs(x, u, p, f0)
    u[fidx] = a[fidx] + 1.0
    rhs(x, u, p, f1)
    u[fidx] = a[fidx]
    return -f0[yaw] / (f1[yaw] - f0[yaw])


@_inline
def _friction_torque(rhs, p, x, a, mode, s, yaw, fidx, Fk, u, f0, f1):
    """The yaw friction torque acting at the contact of a plant with friction, whose mode
    is then stuck or slipping: the constraint torque while stuck, else kinematic friction
    against the motion."""
    if mode == STUCK:
        return _required_torque(rhs, p, x, a, yaw, fidx, u, f0, f1)
    return -Fk * s  # 6.2: kinematic friction opposes the motion


@_inline
def _rk4(rhs, p, x, a, h, cmd, tau, mode, s, yaw, fidx, Fk, W, xo, ao):
    """One classical Runge-Kutta step of length ``h`` in a fixed friction mode.

    ``W`` holds the work arrays: stage slopes ``K`` (4 x n), ``KA`` (4 x m), and 1-D
    buffers ``xt``, ``at``, ``u``, ``f0``, ``f1``."""
    K, KA, xt, at, u, f0, f1 = W
    n = x.size
    m = a.size
    for st in range(4):
        if st == 0:
            for i in range(n):
                xt[i] = x[i]
            for j in range(m):
                at[j] = a[j]
        else:
            c = 0.5 * h if st < 3 else h
            for i in range(n):
                xt[i] = x[i] + c * K[st - 1, i]
            for j in range(m):
                at[j] = a[j] + c * KA[st - 1, j]
        for j in range(m):
            u[j] = at[j]
        if mode == STUCK:
            # constraint torque keeping psi_ddot = 0 (f is affine in F)
            rhs(xt, u, p, f0)
            u[fidx] = at[fidx] + 1.0
            rhs(xt, u, p, f1)
            Ff = -f0[yaw] / (f1[yaw] - f0[yaw])
            for i in range(n):
                K[st, i] = f0[i] + Ff * (f1[i] - f0[i])
            K[st, yaw] = 0.0
        else:
            if mode == SLIP:
                u[fidx] = at[fidx] - Fk * s  # 6.2: kinematic friction opposes the motion
            rhs(xt, u, p, f0)
            for i in range(n):
                K[st, i] = f0[i]
        for j in range(m):
            KA[st, j] = (cmd[j] - at[j]) / tau[j] if tau[j] > 0.0 else 0.0  # motor lag
    c6 = h / 6.0
    for i in range(n):
        xo[i] = x[i] + c6 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
    for j in range(m):
        ao[j] = a[j] + c6 * (KA[0, j] + 2.0 * KA[1, j] + 2.0 * KA[2, j] + KA[3, j])
    if mode == STUCK:
        xo[yaw] = 0.0


@_inline
def _event_value(rhs, p, x, a, mode, s, yaw, fidx, Fs, u, f0, f1):
    """Positive while the current friction mode holds; its zero is the mode change."""
    if mode == SLIP:
        return s * x[yaw]
    if mode == STUCK:
        F = _required_torque(rhs, p, x, a, yaw, fidx, u, f0, f1)
        return Fs - abs(F)
    return 1.0


@_inline
def _new_mode_at_rest(F_req, Fs):
    """Mode and slip direction of a body at rest whose constraint torque would be F_req."""
    if abs(F_req) <= Fs:
        return STUCK, 0.0
    # slips towards the driving torque, which is -F_req
    return SLIP, (1.0 if F_req < 0.0 else -1.0)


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
    W = (np.zeros((4, n)), np.zeros((4, m)), np.zeros(n), np.zeros(m), np.zeros(m),
         np.zeros(n), np.zeros(n))  # fmt: skip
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
    xn = np.empty(n)
    an = np.empty(m)
    xs = np.empty(n)
    as_ = np.empty(m)
    if seed >= 0:
        np.random.seed(seed)  # noqa: NPY002 - numba: per-thread generator, seeded per run
    friction = yaw >= 0 and fidx >= 0 and Fs > 0.0
    if exact:
        n_sub = 1
    h = T / n_sub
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
            if tau[j] <= 0.0:
                a[j] = c  # zero-order hold without lag
        if k == 0 and friction:
            if x[yaw] == 0.0:
                F_req = _required_torque(rhs, p, x, a, yaw, fidx, ub, f0b, f1b)
                mode, s = _new_mode_at_rest(F_req, Fs)
                if mode == SLIP:
                    if n_ev < ev_t.size:
                        ev_t[n_ev] = t
                        ev_code[n_ev] = EV_BREAKAWAY
                    n_ev += 1
                    n_trans += 1
            else:
                mode, s = SLIP, (1.0 if x[yaw] > 0 else -1.0)
        elif friction and mode == STUCK:
            # the held torque changed at the sample instant: breakaway check
            F_req = _required_torque(rhs, p, x, a, yaw, fidx, ub, f0b, f1b)
            if abs(F_req) > Fs:
                mode, s = _new_mode_at_rest(F_req, Fs)
                if n_ev < ev_t.size:
                    ev_t[n_ev] = t
                    ev_code[n_ev] = EV_BREAKAWAY
                n_ev += 1
                n_trans += 1
        # ---- record this instant
        Ff = 0.0
        if record and friction:
            Ff = _friction_torque(rhs, p, x, a, mode, s, yaw, fidx, Fk, ub, f0b, f1b)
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
        for _q in range(n_sub):
            remaining = h
            guard = 0
            t_prev = tt
            p_prev = abs(x[pitch_idx]) if pitch_idx >= 0 else 0.0
            r_prev = abs(x[roll_idx]) if roll_idx >= 0 else 0.0
            while remaining > 0.0:
                if exact and guard == 0:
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
                    _rk4(rhs, p, x, a, remaining, cmd, tau, mode, s, yaw, fidx, Fk, W, xn, an)
                g_end = 1.0
                if friction and mode != FREE:
                    g_end = _event_value(rhs, p, xn, an, mode, s, yaw, fidx, Fs, ub, f0b, f1b)
                if g_end < 0.0 and guard < 16:
                    guard += 1
                    # locate the event: Illinois iteration on the step length
                    lo = 0.0
                    g_lo = _event_value(rhs, p, x, a, mode, s, yaw, fidx, Fs, ub, f0b, f1b)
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
                        _rk4(rhs, p, x, a, tm, cmd, tau, mode, s, yaw, fidx, Fk, W, xs, as_)
                        gm = _event_value(rhs, p, xs, as_, mode, s, yaw, fidx, Fs, ub, f0b, f1b)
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
                    _rk4(rhs, p, x, a, hi, cmd, tau, mode, s, yaw, fidx, Fk, W, xs, as_)
                    for i in range(n):
                        x[i] = xs[i]
                    for j in range(m):
                        a[j] = as_[j]
                    tt += hi
                    remaining -= hi
                    code = 0
                    if mode == SLIP:
                        x[yaw] = 0.0  # the yaw rate reached zero exactly
                        F_req = _required_torque(rhs, p, x, a, yaw, fidx, ub, f0b,
                                                 f1b)  # fmt: skip
                        old_s = s
                        mode, s = _new_mode_at_rest(F_req, Fs)
                        code = EV_STICK if mode == STUCK else EV_REVERSE
                        if mode == SLIP and s == old_s:
                            code = 0  # grazed zero and carried on: no change
                    else:  # STUCK -> breakaway
                        F_req = _required_torque(rhs, p, x, a, yaw, fidx, ub, f0b,
                                                 f1b)  # fmt: skip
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
    summary[0] = status
    summary[1] = t_end
    summary[2] = max_p
    summary[3] = max_r
    summary[4] = x[psi_idx] if psi_idx >= 0 else np.nan
    summary[5] = x[yaw] if yaw >= 0 else np.nan
    summary[6] = math.sqrt(sum_c0 / ns)
    summary[7] = math.sqrt(sum_c1 / ns)
    summary[8] = max_c
    summary[9] = n_trans
    summary[10] = n_stuck / ns
    summary[11] = n_sat / ns
    summary[12] = max_c0
    summary[13] = max_c1
    summary[14] = sum_he / n_set if n_set > 0 and psi_ref >= 0 and psi_idx >= 0 else np.nan
    ok_w = n_set > 0 and omega_ref >= 0 and omega_idx >= 0
    summary[15] = sum_se / n_set if ok_w else np.nan
    summary[16] = x[omega_idx] if omega_idx >= 0 else np.nan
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
            False, np.empty((0, n)), np.empty((0, nz)), np.empty((0, m)), np.empty((0, m)),
            np.empty(0), np.empty(0, dtype=np.int8), np.empty(0), np.empty(0, dtype=np.int16),
            summaries[i], np.empty((0, sensors.meas.size)),
        )  # fmt: skip
        pl = PlantData(
            rows.P[i], rows.X0[i], plant.yaw, plant.fidx, plant.pitch_idx, plant.roll_idx,
            plant.psi_idx, plant.omega_idx, plant.exact, rows.PH[i], rows.GA[i],
        )  # fmt: skip
        lp = LoopData(
            loop.T, loop.n_steps, loop.n_sub, loop.pitch_limit, loop.roll_limit,
            rows.refs[i % n_tables], loop.uff, loop.psi_ref, loop.omega_ref, loop.settle_from,
        )  # fmt: skip
        sens = SensorData(sensors.meas, sensors.noise_std, sensors.quant, rows.seeds[i])
        run_one(
            rhs, ctrl, pl, ControllerData(rows.CP[i], z0), lp, sens, motors,
            FrictionData(rows.FK[i], rows.FS[i]), out,
        )  # fmt: skip
