"""The compiled sampled-data loop: a continuous plant, a digital controller, a zero-order hold.

One explicit loop (compiled with numba, explicit loops, ``cache=True``) runs a continuous
plant ``x' = f(x, u)`` under a controller that is called once per sample period ``T``:

1. at ``t_k = k T`` the sensors sample the plant state (seeded Gaussian noise, optional
   quantisation);
2. the controller maps measurements and references to motor torque commands and updates
   its own state (one call of its step function);
3. the commands, limited to the motors' ratings, are held constant until ``t_{k+1}``
   (zero-order hold), optionally through a first-order motor lag;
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

import numba as nb
import numpy as np
from numba import types

__all__ = [
    "CONTROLLER_SIG",
    "EVENT_NAMES",
    "MODE_NAMES",
    "RHS_SIG",
    "SUMMARY_FIELDS",
    "run_batch",
    "run_one",
]

_V = types.float64[::1]
RHS_SIG = types.void(_V, _V, _V, _V)
"""Plant right-hand side ``rhs(x, u, p, xdot)``: writes ``xdot`` for state ``x``, input
``u`` (the plant's inputs, e.g. Gamma_w, Gamma_t, F) and parameter vector ``p``."""
CONTROLLER_SIG = types.void(types.float64, _V, _V, _V, _V, _V)
"""Controller step ``step(t, z, y, r, c, u)``: reads measurements ``y`` and references
``r`` at time ``t``, writes the commands ``u`` (one per plant input, zero for those it does
not drive) and replaces its state ``z`` by the next one. ``c`` holds its constants."""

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


@_jit
def _deriv(rhs, p, x, a, cmd, tau, mode, s, yaw, fidx, Fk, u, f0, f1, dx, da):
    """Time derivatives of the plant state ``x`` and actuator state ``a``; returns the
    friction torque acting in the current mode."""
    m = a.size
    n = x.size
    for j in range(m):
        u[j] = a[j]
    Ff = 0.0
    if mode == STUCK:
        # constraint torque keeping psi_ddot = 0: f(x, u + F e) is affine in F
        rhs(x, u, p, f0)
        u[fidx] = a[fidx] + 1.0
        rhs(x, u, p, f1)
        u[fidx] = a[fidx]
        bk = f1[yaw] - f0[yaw]
        Ff = -f0[yaw] / bk
        for i in range(n):
            dx[i] = f0[i] + Ff * (f1[i] - f0[i])
        dx[yaw] = 0.0
    else:
        if mode == SLIP:
            Ff = -Fk * s  # 6.2: kinematic friction opposes the motion
            u[fidx] = a[fidx] + Ff
        rhs(x, u, p, dx)
    for j in range(m):
        if tau[j] > 0.0:
            da[j] = (cmd[j] - a[j]) / tau[j]  # first-order motor lag (2.2.1)
        else:
            da[j] = 0.0
    return Ff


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


@_jit
def run_one(
    rhs, p, ctrl, cp, x0, z0, T, n_steps, n_sub, refs, uff, meas, noise_std, quant, seed,
    limits, tau, yaw, fidx, Fk, Fs, pitch_idx, roll_idx, psi_idx, pitch_limit, roll_limit,
    exact, PH, GA, omega_idx, psi_ref, omega_ref, settle_from, record, X, Z, C, A, FF, MODE,
    ev_t, ev_code, summary, Y,
):  # fmt: skip
    """Run one closed loop for ``n_steps`` samples; returns the number of recorded rows.

    ``exact``: the plant is linear and ``PH[0], GA[0]`` (free or slipping) and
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

    Tracking: ``omega_idx`` is the wheel-speed state, ``psi_ref`` / ``omega_ref`` the
    reference columns of the heading and wheel-speed commands (-1: none); the settled
    errors are the means of |psi_c - psi| and |Omega_c - Omega| over the sample instants
    from ``settle_from`` on (NaN when the run stopped before).
    """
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
    dxt = np.empty(n)
    dat = np.empty(m)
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
        for i in range(ny):
            v = x[meas[i]]
            if noise_std[i] > 0.0:
                v += noise_std[i] * np.random.standard_normal()  # noqa: NPY002
            if quant[i] > 0.0:
                v = quant[i] * math.floor(v / quant[i] + 0.5)
            y[i] = v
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
            Ff = _deriv(rhs, p, x, a, cmd, tau, mode, s, yaw, fidx, Fk, ub, f0b, f1b,
                    dxt, dat)  # fmt: skip
        if record:
            for i in range(n):
                X[k, i] = x[i]
            for i in range(nz):
                Z[k, i] = z[i]
            for j in range(m):
                C[k, j] = cmd[j]
                A[k, j] = a[j]
            if fidx >= 0:
                A[k, fidx] = a[fidx] + Ff
            FF[k] = Ff
            MODE[k] = mode if mode != SLIP else (2 if s > 0 else 3)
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
                # crossing time by linear interpolation within the substep
                t_fall = t_prev + (tt - t_prev) * (pitch_limit - p_prev) / (
                    abs(x[pitch_idx]) - p_prev
                )
            if bad == 0 and roll_idx >= 0 and abs(x[roll_idx]) > roll_limit:
                bad = EV_ROLL
                t_fall = t_prev + (tt - t_prev) * (roll_limit - r_prev) / (
                    abs(x[roll_idx]) - r_prev
                )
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
                kr = k + 1
                for i in range(n):
                    X[kr, i] = x[i]
                for i in range(nz):
                    Z[kr, i] = z[i]
                for j in range(m):
                    C[kr, j] = cmd[j]
                    A[kr, j] = a[j]
                FF[kr] = 0.0
                MODE[kr] = mode if mode != SLIP else (2 if s > 0 else 3)
                for i in range(ny):
                    Y[kr, i] = x[meas[i]]
            rows = k + 2
            if pitch_idx >= 0 and math.isfinite(x[pitch_idx]):
                max_p = max(max_p, abs(x[pitch_idx]))
            if roll_idx >= 0 and math.isfinite(x[roll_idx]):
                max_r = max(max_r, abs(x[roll_idx]))
            break
        k += 1
    ns = max(k, 1)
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
def run_batch(
    rhs, P, ctrl, CP, X0, z0, T, n_steps, n_sub, refs, uff, meas, noise_std, quant, seeds,
    limits, tau, yaw, fidx, FK, FS, pitch_idx, roll_idx, psi_idx, pitch_limit, roll_limit,
    exact, PH, GA, omega_idx, psi_ref, omega_ref, settle_from, summaries,
):  # fmt: skip
    """Many runs in parallel (summary only): row ``i`` of ``P`` (plant parameters), ``CP``
    (controller constants), ``X0``, ``FK``, ``FS``, ``seeds``, ``PH`` and ``GA`` defines
    run ``i``; ``refs`` is (runs or 1, n_steps, n_references): per-run reference tables,
    or one shared by all."""
    R = X0.shape[0]
    n = X0.shape[1]
    m = limits.size
    nz = z0.size
    n_tables = refs.shape[0]  # 1: one table shared by all runs
    for i in nb.prange(R):
        X = np.empty((0, n))
        Z = np.empty((0, nz))
        C = np.empty((0, m))
        A = np.empty((0, m))
        FF = np.empty(0)
        MODE = np.empty(0, dtype=np.int8)
        ev_t = np.empty(0)
        ev_c = np.empty(0, dtype=np.int16)
        run_one(
            rhs, P[i], ctrl, CP[i], X0[i], z0, T, n_steps, n_sub, refs[i % n_tables], uff, meas,
            noise_std, quant, seeds[i], limits, tau, yaw, fidx, FK[i], FS[i], pitch_idx,
            roll_idx, psi_idx, pitch_limit, roll_limit, exact, PH[i], GA[i], omega_idx,
            psi_ref, omega_ref, settle_from, False, X, Z, C, A, FF, MODE, ev_t, ev_c,
            summaries[i], np.empty((0, meas.size)),
        )  # fmt: skip
