"""One-step-ahead predictor for the prediction-error fit: an extended Kalman filter.

The robot is open-loop unstable, so a simulation of the logged torques alone drifts away
from the log within a second whatever the parameters; the prediction-error method
instead compares each sample with its prediction from the past samples, made by a
state estimator running the model under test (Ljung, *System Identification*, 7.3, and
the extended Kalman filter as its nonlinear predictor). The estimator here:

- integrates the project's nonlinear model (``thesis``: A.12, or ``full``) over each
  sample period with the logged torques held (zero-order hold), by classical
  fourth-order Runge-Kutta substeps; where the yaw rate may reach the friction ramp
  within the period (below), the substeps are shortened so as to resolve it
  (:func:`substeps`);
- follows the yaw friction's mode read from the log: while **stuck** the yaw rate is
  held at zero by the constraint torque (the plant is affine in the contact torque F,
  as in :mod:`unicyclist.sim.engine`); while **slipping** the kinematic level ``Fk``
  opposes the predicted motion (thesis 6.2), so that a reversal flips it at the right
  instant; viscous friction ``f_psi`` is part of the model. Within ``veps`` of a zero
  rate the Coulomb level ramps linearly through zero, a viscous term of rate
  ``Fk |b| / veps`` (``b`` the yaw acceleration per unit contact torque): with ``veps``
  a fraction of the gyro's noise that rate is some hundred per second, too fast for one
  Runge-Kutta step of a 100 Hz sample period, which overshoots zero and leaves the
  filter's yaw and turntable states off by a good share of the noise after every stop
  and reversal: correlated prediction errors in the very channel that carries the
  wheel's spin inertia (its gyroscopic yaw moment is a hundredth of the friction);
- propagates the covariance of the measured states with the transition matrix of the
  linearised model over the period (third-order series of ``exp(A T)``; ``A`` by
  forward differences of the right-hand side) and updates with each sensor in turn
  (diagonal measurement noise).

:func:`innovations` returns the innovations, scaled by each sensor's noise deviation,
and the filtered states. It is compiled with numba and takes the model's right-hand side
as a first-class function (:data:`unicyclist.sim.engine.RHS_SIG`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["FREE", "MAX_SUBSTEPS", "RAMP_STEP", "SLIP", "STUCK", "innovations", "substeps"]

FREE = 0
STUCK = 1
SLIP = 2

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")

RAMP_STEP = 0.25
"""Largest product of a substep and the friction ramp's rate (``h Fk |b| / veps``): the
fourth-order Runge-Kutta step is accurate to a fraction of a percent of the step's
change there."""
MAX_SUBSTEPS = 64
"""Most substeps per sample period."""


@_jit
def _deriv(rhs, p, x, u, mode, s, Fk, veps, yaw, fidx, ub, f0, f1, dx):  # pragma: no cover
    """dx/dt in the given friction mode (``s`` the slip direction)."""
    for j in range(u.size):
        ub[j] = u[j]
    if mode == STUCK:
        rhs(x, ub, p, f0)
        ub[fidx] = u[fidx] + 1.0
        rhs(x, ub, p, f1)
        ub[fidx] = u[fidx]
        Ff = -f0[yaw] / (f1[yaw] - f0[yaw])
        for i in range(x.size):
            dx[i] = f0[i] + Ff * (f1[i] - f0[i])
        dx[yaw] = 0.0
    else:
        if mode == SLIP:
            # 6.2: kinematic friction opposes the motion; the predicted rate gives its
            # direction (a reversal flips it when it happens), the log's where it is zero.
            # Within veps of zero the level ramps linearly through zero, so that the
            # predictions depend smoothly on the parameters (a sign that flips with a
            # parameter's last digit would make the Jacobian meaningless)
            w = x[yaw]
            if w == 0.0:
                d = s
            elif w >= veps:
                d = 1.0
            elif w <= -veps:
                d = -1.0
            else:
                d = w / veps
            ub[fidx] = u[fidx] - Fk * d
        rhs(x, ub, p, dx)


@_jit
def substeps(rhs, p, x, u, mode, Fk, veps, yaw, fidx, T, n_sub, rate, ub, f0, f1):  # pragma: no cover
    """Runge-Kutta substeps for one sample period from ``x``.

    ``n_sub`` unless the period slips and the yaw rate may come within ``veps`` of zero
    in it (``|psi_dot| < veps + 2 T |rate|``, ``rate`` the yaw acceleration at ``x``):
    then enough substeps that each is at most :data:`RAMP_STEP` over the ramp's rate
    ``Fk |b| / veps``, ``b`` the yaw acceleration per unit contact torque (at most
    :data:`MAX_SUBSTEPS`). Away from the ramp the model is smooth and the step length
    hardly matters; near it a single step of a 100 Hz period overshoots the zero.
    """
    if mode != SLIP or yaw < 0 or veps <= 0.0 or Fk <= 0.0:
        return n_sub
    if abs(x[yaw]) > veps + 2.0 * T * abs(rate):
        return n_sub
    for j in range(u.size):
        ub[j] = u[j]
    rhs(x, ub, p, f0)
    ub[fidx] = u[fidx] + 1.0
    rhs(x, ub, p, f1)
    lam = Fk * abs(f1[yaw] - f0[yaw]) / veps
    m = math.ceil(lam * T / RAMP_STEP)
    if m > MAX_SUBSTEPS:
        m = MAX_SUBSTEPS
    return max(n_sub, m)


@_jit
def required_torque(rhs, p, x, u, yaw, fidx):  # pragma: no cover - compiled
    """Contact torque that holds the yaw rate's derivative at zero (the stuck mode's)."""
    n = x.size
    f0 = np.empty(n)
    f1 = np.empty(n)
    ub = u.copy()
    rhs(x, ub, p, f0)
    ub[fidx] = u[fidx] + 1.0
    rhs(x, ub, p, f1)
    return -f0[yaw] / (f1[yaw] - f0[yaw])


@_jit
def innovations(
    rhs, p, x0, P0, U, Y, hidx, R, Qd, cidx, T, n_sub, mode, sgn, reset, Fk, veps, yaw, fidx,
    E, Xf,
):  # fmt: skip  # pragma: no cover - compiled
    """Run the filter over a log.

    Parameters (arrays are float64 unless said)
    ----------
    rhs, p : the model's right-hand side and parameter vector.
    x0 : (n,) initial state. P0 : (nc,) initial variances of the states ``cidx``.
    U : (N, m) inputs held over each period (Gamma_w, Gamma_t, F).
    Y : (N, ny) sensor readings; ``hidx`` (int, ny) the state each reads.
    R : (ny,) measurement noise variances. Qd : (nc,) process noise variance per period.
    cidx : (int, nc) states carrying covariance (the others are integrated only).
    T, n_sub : sample period and Runge-Kutta substeps per period.
    mode : (int, N) friction mode over period k (FREE, STUCK, SLIP); ``sgn`` (N,) the
    slip direction; ``reset`` (int, N) nonzero at friction events, where the measured
    states' covariance restarts from ``P0``; ``Fk`` kinematic friction; ``veps`` the yaw rate, rad/s, below which
    the friction level ramps through zero; ``yaw``, ``fidx`` the yaw-rate state and the
    contact-torque input.
    E : (N, ny) out: innovations y_k - y_hat_k|k-1 over sqrt(R).
    Xf : (N, n) out: filtered states x_k|k.
    """
    N = U.shape[0]
    n = x0.size
    m = U.shape[1]
    nc = cidx.size
    ny = hidx.size
    x = x0.copy()
    P = np.zeros((nc, nc))
    for i in range(nc):
        P[i, i] = P0[i]
    ub = np.empty(m)
    f0 = np.empty(n)
    f1 = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    d0 = np.empty(n)
    dj = np.empty(n)
    A = np.empty((nc, nc))
    Ph = np.empty((nc, nc))
    M = np.empty((nc, nc))
    Kg = np.empty(nc)
    pr = np.empty(nc)
    e = np.empty(ny)
    ycov = np.empty(ny, dtype=np.int64)  # position of each measured state in cidx
    for i in range(ny):
        ycov[i] = -1
        for j in range(nc):
            if cidx[j] == hidx[i]:
                ycov[i] = j
    ycy = -1
    for j in range(nc):
        if cidx[j] == yaw:
            ycy = j
    for k in range(N):
        if k > 0:
            u = U[k - 1]
            md = mode[k - 1]
            s = sgn[k - 1]
            # ---- linearised transition over the period: Phi = exp(A T), series to 3rd order
            _deriv(rhs, p, x, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, d0)
            for jj in range(nc):
                j = cidx[jj]
                dxj = 1e-6 * (1.0 + abs(x[j]))
                for i in range(n):
                    xt[i] = x[i]
                xt[j] += dxj
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, dj)
                for ii in range(nc):
                    A[ii, jj] = (dj[cidx[ii]] - d0[cidx[ii]]) / dxj * T
            # Ph = I + A + A^2/2 + A^3/6  (A already times T)
            for i in range(nc):
                for j in range(nc):
                    acc = 0.0
                    for q in range(nc):
                        acc += A[i, q] * A[q, j]
                    M[i, j] = acc  # A^2
            for i in range(nc):
                for j in range(nc):
                    acc = 0.0
                    for q in range(nc):
                        acc += M[i, q] * A[q, j]
                    Ph[i, j] = A[i, j] + 0.5 * M[i, j] + acc / 6.0
                Ph[i, i] += 1.0
            # ---- state: Runge-Kutta substeps in the period's friction mode
            ns = substeps(rhs, p, x, u, md, Fk, veps, yaw, fidx, T, n_sub, d0[yaw], ub, f0, f1)
            h = T / ns
            for _q in range(ns):
                _deriv(rhs, p, x, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k1)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k1[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k2)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k2[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k3)
                for i in range(n):
                    xt[i] = x[i] + h * k3[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k4)
                for i in range(n):
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            # ---- covariance: P = Ph P Ph' + Qd
            for i in range(nc):
                for j in range(nc):
                    acc = 0.0
                    for q in range(nc):
                        acc += Ph[i, q] * P[q, j]
                    M[i, j] = acc
            for i in range(nc):
                for j in range(nc):
                    acc = 0.0
                    for q in range(nc):
                        acc += M[i, q] * Ph[j, q]
                    A[i, j] = acc
            for i in range(nc):
                for j in range(nc):
                    P[i, j] = 0.5 * (A[i, j] + A[j, i])
                P[i, i] += Qd[i]
        if reset[k]:
            # a friction event (or a rate so near zero that a short stick may hide there): its instant is known to a sample only, so the model's
            # state is wrong by whatever the contact torque did meanwhile. The measured
            # states start afresh (P0, no correlation) and take the next readings as
            # they come, instead of carrying the error on (their innovations here are
            # left out of the fit)
            for ii in range(ny):
                c = ycov[ii]
                if c < 0:
                    continue
                for j in range(nc):
                    P[c, j] = 0.0
                    P[j, c] = 0.0
                P[c, c] = P0[c]
        if mode[k] == STUCK and yaw >= 0:
            # the log says the wheel does not yaw over this period: the rate is zero
            x[yaw] = 0.0
            if ycy >= 0:
                for j in range(nc):
                    P[ycy, j] = 0.0
                    P[j, ycy] = 0.0
        # ---- innovations of the prediction, then sequential scalar updates
        for i in range(ny):
            e[i] = Y[k, i] - x[hidx[i]]
            E[k, i] = e[i] / np.sqrt(R[i])
        for i in range(ny):
            c = ycov[i]
            if c < 0:
                continue
            ei = Y[k, i] - x[hidx[i]]
            S = P[c, c] + R[i]
            for j in range(nc):
                Kg[j] = P[j, c] / S
                pr[j] = P[c, j]
            for j in range(nc):
                x[cidx[j]] += Kg[j] * ei
            for a in range(nc):
                for b in range(nc):
                    P[a, b] -= Kg[a] * pr[b]
        for i in range(n):
            Xf[k, i] = x[i]


@_jit
def ahead(
    rhs, p, Xf, U, Y, hidx, R, T, n_sub, mode, sgn, Fk, veps, yaw, fidx, horizon, stride, start, P,
):  # fmt: skip  # pragma: no cover - compiled
    """Predictions ``horizon`` samples ahead from the filtered states.

    From ``Xf[j]`` at every ``stride``-th sample from ``start`` on, the model is run open
    loop over the logged torques and friction modes; ``P`` (N, ny) receives the predicted
    readings at the end of each run (NaN elsewhere). Returns the mean squared prediction
    error scaled by the sensor noise ``R``.
    """
    N = U.shape[0]
    n = Xf.shape[1]
    ny = hidx.size
    m = U.shape[1]
    ub = np.empty(m)
    f0 = np.empty(n)
    f1 = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    x = np.empty(n)
    acc = 0.0
    cnt = 0
    for i in range(N):
        for q in range(ny):
            P[i, q] = np.nan
    j = start
    while j + horizon < N:
        for i in range(n):
            x[i] = Xf[j, i]
        for kk in range(j, j + horizon):
            u = U[kk]
            md = mode[kk]
            s = sgn[kk]
            if md == STUCK and yaw >= 0:
                x[yaw] = 0.0
            _deriv(rhs, p, x, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k1)
            ns = substeps(rhs, p, x, u, md, Fk, veps, yaw, fidx, T, n_sub, k1[yaw], ub, f0, f1)
            h = T / ns
            for _q in range(ns):
                _deriv(rhs, p, x, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k1)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k1[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k2)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k2[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k3)
                for i in range(n):
                    xt[i] = x[i] + h * k3[i]
                _deriv(rhs, p, xt, u, md, s, Fk, veps, yaw, fidx, ub, f0, f1, k4)
                for i in range(n):
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        ke = j + horizon
        if mode[ke] == STUCK and yaw >= 0:
            x[yaw] = 0.0
        for q in range(ny):
            P[ke, q] = x[hidx[q]]
            e = (Y[ke, q] - x[hidx[q]]) / np.sqrt(R[q])
            acc += e * e
            cnt += 1
        j += stride
    return acc / max(cnt, 1)
