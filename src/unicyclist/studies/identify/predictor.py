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
and the filtered states; :func:`ahead` the open-loop predictions some samples ahead.
They are compiled with numba and take the model's right-hand side as a first-class
function (:data:`unicyclist.sim.engine.RHS_SIG`), the log as a :class:`LogArrays`, the
filter's set-up as a :class:`FilterSetup` and the contact as a
:class:`unicyclist.sim.hybrid.Contact` (:func:`contact`). The friction modes, the stuck
constraint torque and the Runge-Kutta step are the simulator's own
(:mod:`unicyclist.sim.hybrid`), here with the ramp through zero.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.sim import hybrid

__all__ = [
    "FREE",
    "MAX_SUBSTEPS",
    "RAMP_STEP",
    "SLIP",
    "STUCK",
    "FilterSetup",
    "LogArrays",
    "ahead",
    "contact",
    "innovations",
    "required_torque",
    "substeps",
]

FREE = hybrid.FREE
STUCK = hybrid.STUCK
SLIP = hybrid.SLIP

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")

RAMP_STEP = 0.25
"""Largest product of a substep and the friction ramp's rate (``h Fk |b| / veps``): the
fourth-order Runge-Kutta step is accurate to a fraction of a percent of the step's
change there."""
MAX_SUBSTEPS = 64
"""Most substeps per sample period."""

_F64 = NDArray[np.float64]
_I64 = NDArray[np.int64]


class LogArrays(NamedTuple):
    """A log as the filter reads it (``N`` samples; float64 unless said)."""

    U: NDArray[np.float64]
    """(N, m) inputs held over each period (Gamma_w, Gamma_t, F)."""
    Y: NDArray[np.float64]
    """(N, ny) sensor readings."""
    hidx: _I64
    """(ny,) the state each sensor reads."""
    R: _F64
    """(ny,) measurement noise variances."""
    mode: _I64
    """(N,) friction mode over period k (FREE, STUCK, SLIP)."""
    sgn: _F64
    """(N,) slip direction."""
    reset: _I64
    """(N,) nonzero at friction events, where the measured states' covariance restarts."""


class FilterSetup(NamedTuple):
    """The filter's covariance set-up."""

    P0: _F64
    """(nc,) initial variances of the states ``cidx``."""
    Qd: _F64
    """(nc,) process noise variance per period."""
    cidx: _I64
    """(nc,) states carrying covariance (the others are integrated only)."""


def contact(yaw: int, fidx: int, kinematic: float, ramp: float) -> hybrid.Contact:
    """The contact of the predictor's model: yaw-rate state ``yaw``, contact-torque input
    ``fidx``, kinematic friction ``kinematic`` (N m) ramping through zero within ``ramp``
    rad/s of a zero rate (the stuck mode is read from the log: no breakaway level)."""
    return hybrid.Contact(int(yaw), int(fidx), float(kinematic), 0.0, float(ramp))


class _Work(NamedTuple):
    hw: hybrid.Work
    xo: _F64
    ao: _F64
    tau0: _F64
    d0: _F64
    dj: _F64
    xt: _F64
    A: NDArray[np.float64]
    Ph: NDArray[np.float64]
    M: NDArray[np.float64]
    Kg: _F64
    pr: _F64


@_jit
def _work(n, m, nc):  # pragma: no cover - compiled
    return _Work(
        hybrid.work(n, m),
        np.empty(n),
        np.empty(m),
        np.zeros(m),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty((nc, nc)),
        np.empty((nc, nc)),
        np.empty((nc, nc)),
        np.empty(nc),
        np.empty(nc),
    )


@_jit
def required_torque(rhs, p, x, u, yaw, fidx):  # pragma: no cover - compiled
    """Contact torque that holds the yaw rate's derivative at zero (the stuck mode's)."""
    n = x.size
    ct = hybrid.Contact(yaw, fidx, 0.0, 0.0, 0.0)
    return hybrid.required_torque(rhs, p, ct, x, u, np.empty(u.size), np.empty(n), np.empty(n))


@_jit
def substeps(rhs, p, ct, mode, x, u, T, n_sub, rate, W):  # pragma: no cover - compiled
    """Runge-Kutta substeps for one sample period from ``x``.

    ``n_sub`` unless the period slips and the yaw rate may come within ``ct.ramp`` of
    zero in it (``|psi_dot| < ramp + 2 T |rate|``, ``rate`` the yaw acceleration at
    ``x``): then enough substeps that each is at most :data:`RAMP_STEP` over the ramp's
    rate ``Fk |b| / ramp``, ``b`` the yaw acceleration per unit contact torque (at most
    :data:`MAX_SUBSTEPS`). Away from the ramp the model is smooth and the step length
    hardly matters; near it a single step of a 100 Hz period overshoots the zero.
    ``W`` is a :class:`unicyclist.sim.hybrid.Work`.
    """
    yaw, Fk, veps = ct.yaw, ct.kinematic, ct.ramp
    if mode != SLIP or yaw < 0 or veps <= 0.0 or Fk <= 0.0:
        return n_sub
    if abs(x[yaw]) > veps + 2.0 * T * abs(rate):
        return n_sub
    hybrid.required_torque(rhs, p, ct, x, u, W.u, W.f0, W.f1)
    lam = Fk * abs(W.f1[yaw] - W.f0[yaw]) / veps
    m = math.ceil(lam * T / RAMP_STEP)
    if m > MAX_SUBSTEPS:
        m = MAX_SUBSTEPS
    return max(n_sub, m)


@_jit
def _period(rhs, p, ct, mode, s, T, n_sub, rate, x, u, W):  # pragma: no cover - compiled
    """Integrate ``x`` over one sample period with ``u`` held, in friction mode ``mode``
    (:func:`substeps` Runge-Kutta steps; ``rate`` the yaw acceleration at ``x``)."""
    ns = substeps(rhs, p, ct, mode, x, u, T, n_sub, rate, W.hw)
    h = T / ns
    drive = hybrid.Drive(u, W.tau0)
    for _q in range(ns):
        hybrid.rk4_step(rhs, p, ct, mode, s, h, x, u, drive, W.hw, W.xo, W.ao)
        for i in range(x.size):
            x[i] = W.xo[i]


@_jit
def _transition(rhs, p, ct, mode, s, x, u, T, cidx, W):  # pragma: no cover - compiled
    """``W.Ph``: the linearised transition over the period, ``exp(A T)`` to third order
    (``A`` by forward differences over the states ``cidx``); ``W.d0``: x' at ``x``."""
    d0, dj, xt, A, M, Ph = W.d0, W.dj, W.xt, W.A, W.M, W.Ph
    n = x.size
    nc = cidx.size
    hw = W.hw
    hybrid.derivative(rhs, p, ct, mode, s, x, u, hw.u, hw.f0, hw.f1, d0)
    for jj in range(nc):
        j = cidx[jj]
        dxj = 1e-6 * (1.0 + abs(x[j]))
        for i in range(n):
            xt[i] = x[i]
        xt[j] += dxj
        hybrid.derivative(rhs, p, ct, mode, s, xt, u, hw.u, hw.f0, hw.f1, dj)
        for ii in range(nc):
            A[ii, jj] = (dj[cidx[ii]] - d0[cidx[ii]]) / dxj * T
    # Ph = I + A + A^2/2 + A^3/6  (A already times T)
    _product(A, A, M, False)  # A^2
    _product(M, A, Ph, False)  # A^3
    for i in range(nc):
        for j in range(nc):
            Ph[i, j] = A[i, j] + 0.5 * M[i, j] + Ph[i, j] / 6.0
        Ph[i, i] += 1.0


@_jit
def _product(X, Y, out, transpose):  # pragma: no cover - compiled
    """``out = X Y`` (``X Y'`` where ``transpose``), square matrices."""
    n = out.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for q in range(n):
                acc += X[i, q] * (Y[j, q] if transpose else Y[q, j])
            out[i, j] = acc


@_jit
def _covariance(P, Ph, Qd, M, A):  # pragma: no cover - compiled
    """``P = Ph P Ph' + Qd``, symmetrised (``M``, ``A`` work arrays)."""
    nc = P.shape[0]
    _product(Ph, P, M, False)
    _product(M, Ph, A, True)
    for i in range(nc):
        for j in range(nc):
            P[i, j] = 0.5 * (A[i, j] + A[j, i])
        P[i, i] += Qd[i]


@_jit
def _restart(P, P0, ycov):  # pragma: no cover - compiled
    """The measured states' covariance starts afresh from ``P0``, uncorrelated."""
    for ii in range(ycov.size):
        c = ycov[ii]
        if c < 0:
            continue
        for j in range(P.shape[0]):
            P[c, j] = 0.0
            P[j, c] = 0.0
        P[c, c] = P0[c]


@_jit
def _update(x, P, y, hidx, R, ycov, cidx, W, e_out):  # pragma: no cover - compiled
    """Innovations of the prediction ``x`` against readings ``y`` (scaled, to
    ``e_out``), then sequential scalar updates of ``x`` and ``P``."""
    nc = cidx.size
    Kg, pr = W.Kg, W.pr
    for i in range(hidx.size):
        e_out[i] = (y[i] - x[hidx[i]]) / np.sqrt(R[i])
    for i in range(hidx.size):
        c = ycov[i]
        if c < 0:
            continue
        ei = y[i] - x[hidx[i]]
        S = P[c, c] + R[i]
        for j in range(nc):
            Kg[j] = P[j, c] / S
            pr[j] = P[c, j]
        for j in range(nc):
            x[cidx[j]] += Kg[j] * ei
        for a in range(nc):
            for b in range(nc):
                P[a, b] -= Kg[a] * pr[b]


@_jit
def _positions(cidx, hidx, yaw):  # pragma: no cover - compiled
    """Position in ``cidx`` of each measured state (-1: none) and of the yaw rate."""
    ycov = np.empty(hidx.size, dtype=np.int64)
    for i in range(hidx.size):
        ycov[i] = -1
        for j in range(cidx.size):
            if cidx[j] == hidx[i]:
                ycov[i] = j
    ycy = -1
    for j in range(cidx.size):
        if cidx[j] == yaw:
            ycy = j
    return ycov, ycy


@_jit
def innovations(rhs, p, x0, log, filt, T, n_sub, ct, E, Xf):  # pragma: no cover - compiled
    """Run the filter over a log.

    Parameters (arrays are float64 unless said)
    ----------
    rhs, p : the model's right-hand side and parameter vector.
    x0 : (n,) initial state.
    log : :class:`LogArrays` (inputs, readings, friction modes and events).
    filt : :class:`FilterSetup` (initial and process covariances, the states carrying
    covariance).
    T, n_sub : sample period and Runge-Kutta substeps per period.
    ct : the contact (:func:`contact`: yaw-rate state, contact-torque input, kinematic
    friction, the yaw rate below which the friction level ramps through zero).
    E : (N, ny) out: innovations y_k - y_hat_k|k-1 over sqrt(R).
    Xf : (N, n) out: filtered states x_k|k.
    """
    U, mode, sgn, reset = log.U, log.mode, log.sgn, log.reset
    P0, cidx = filt.P0, filt.cidx
    yaw = ct.yaw
    nc = cidx.size
    x = x0.copy()
    P = np.zeros((nc, nc))
    for i in range(nc):
        P[i, i] = P0[i]
    W = _work(x.size, U.shape[1], nc)
    ycov, ycy = _positions(cidx, log.hidx, yaw)
    for k in range(U.shape[0]):
        if k > 0:
            u = U[k - 1]
            md = mode[k - 1]
            s = sgn[k - 1]
            _transition(rhs, p, ct, md, s, x, u, T, cidx, W)
            # ---- state: Runge-Kutta substeps in the period's friction mode
            _period(rhs, p, ct, md, s, T, n_sub, W.d0[yaw], x, u, W)
            _covariance(P, W.Ph, filt.Qd, W.M, W.A)
        if reset[k]:
            # a friction event (or a rate so near zero that a short stick may hide
            # there): its instant is known to a sample only, so the model's state is
            # wrong by whatever the contact torque did meanwhile. The measured states
            # start afresh (P0, no correlation) and take the next readings as they come,
            # instead of carrying the error on (their innovations here are left out of
            # the fit)
            _restart(P, P0, ycov)
        if mode[k] == STUCK and yaw >= 0:
            # the log says the wheel does not yaw over this period: the rate is zero
            x[yaw] = 0.0
            if ycy >= 0:
                for j in range(nc):
                    P[ycy, j] = 0.0
                    P[j, ycy] = 0.0
        _update(x, P, log.Y[k], log.hidx, log.R, ycov, cidx, W, E[k])
        for i in range(x.size):
            Xf[k, i] = x[i]


@_jit
def ahead(rhs, p, Xf, log, T, n_sub, ct, horizon, stride, start, P):  # pragma: no cover
    """Predictions ``horizon`` samples ahead from the filtered states.

    From ``Xf[j]`` at every ``stride``-th sample from ``start`` on, the model is run open
    loop over the logged torques and friction modes of ``log`` (:class:`LogArrays`;
    ``ct`` as for :func:`innovations`); ``P`` (N, ny) receives the predicted readings at
    the end of each run (NaN elsewhere). Returns the mean squared prediction error
    scaled by the sensor noise ``log.R``.
    """
    U, Y, hidx, R, mode, sgn = log.U, log.Y, log.hidx, log.R, log.mode, log.sgn
    N = U.shape[0]
    n = Xf.shape[1]
    ny = hidx.size
    yaw = ct.yaw
    W = _work(n, U.shape[1], 0)
    hw = W.hw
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
            hybrid.derivative(rhs, p, ct, md, s, x, u, hw.u, hw.f0, hw.f1, W.d0)
            _period(rhs, p, ct, md, s, T, n_sub, W.d0[yaw], x, u, W)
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
