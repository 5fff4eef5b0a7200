"""Hybrid yaw dynamics: the friction modes, the stuck constraint torque, the RK4 step.

The one compiled kernel of the yaw contact (thesis 6.2, figure 6.2.1), shared by the
closed-loop simulator (:mod:`unicyclist.sim.engine`) and the identification's predictor
(:mod:`unicyclist.studies.identify.predictor`). The plant ``x' = f(x, u)`` is affine in
its contact-torque input ``F = u[fidx]``; the yaw rate is the state ``x[yaw]``.

- **free** (:data:`FREE`): no Coulomb friction, ``x' = f(x, u)``;
- **stuck** (:data:`STUCK`): the contact supplies the torque that holds the yaw rate's
  derivative at zero (:func:`required_torque`: two evaluations of ``f`` give it, since
  ``f`` is affine in ``F``), and the yaw rate itself stays zero;
- **slipping** (:data:`SLIP`) in direction ``s`` (+1 or -1): the kinematic level
  ``Fk`` opposes the motion, ``F = u[fidx] - Fk d`` with ``d`` from
  :func:`slip_direction`. Without a ramp (``ramp <= 0``, the simulator, which locates
  the mode changes as events) ``d = s`` throughout; with a ramp of half-width
  ``ramp`` (the predictor, whose predictions must depend smoothly on the parameters)
  ``d`` follows the predicted rate and passes linearly through zero within ``ramp``.

:func:`rk4_step` is one classical fourth-order Runge-Kutta step in a fixed mode, with
optional first-order motor lags on the inputs.

All functions are numba ``inline="always"``: each caller compiles them into its own
code under its own floating-point flags (the engine's fast-math set, the predictor's
strict arithmetic). Numba's cache does not see a change to this file from the callers'
caches: after editing it, clear the ``__pycache__`` entries of ``engine`` and
``predictor`` (``*.nbi``, ``*.nbc``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FREE",
    "MODE_NAMES",
    "SLIP",
    "STUCK",
    "Contact",
    "Drive",
    "Work",
    "derivative",
    "friction_torque",
    "new_mode_at_rest",
    "required_torque",
    "rk4_step",
    "slip_direction",
    "work",
]

FREE = 0
"""No Coulomb friction acts."""
STUCK = 1
"""The yaw rate is held at zero by the contact's constraint torque."""
SLIP = 2
"""The wheel slips in yaw against the kinematic level."""
MODE_NAMES = {FREE: "free", STUCK: "stuck", SLIP: "slipping"}

_F64 = NDArray[np.float64]


class Contact(NamedTuple):
    """The yaw contact as a kernel sees it."""

    yaw: int
    """Index of the yaw rate in the state."""
    fidx: int
    """Index of the contact torque F in the input."""
    kinematic: float
    """Kinematic (Coulomb) level while slipping, N m."""
    stiction: float
    """Breakaway level while stuck, N m."""
    ramp: float
    """Half-width of the linear ramp of the slip direction through zero, rad/s (<= 0:
    none, the mode's direction throughout)."""


class Drive(NamedTuple):
    """The held inputs of a step: motor commands and first-order lags."""

    cmd: _F64
    """Commanded input, held over the step."""
    tau: _F64
    """Lag time constant per input, s (<= 0: the input is the command)."""


class Work(NamedTuple):
    """Work arrays of :func:`rk4_step` and :func:`required_torque` (see :func:`work`)."""

    K: NDArray[np.float64]
    """(4, n) stage slopes of the state."""
    KA: NDArray[np.float64]
    """(4, m) stage slopes of the lagged inputs."""
    xt: _F64
    at: _F64
    u: _F64
    f0: _F64
    f1: _F64
    dx: _F64
    """A derivative's result (free for the caller: :func:`rk4_step` writes its stages
    into ``K``)."""


_inline = nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")


@_inline
def work(n, m):  # pragma: no cover - compiled
    """Fresh :class:`Work` for ``n`` states and ``m`` inputs."""
    return Work(
        np.zeros((4, n)),
        np.zeros((4, m)),
        np.zeros(n),
        np.zeros(m),
        np.zeros(m),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
    )


@_inline
def required_torque(rhs, p, ct, x, u, ub, f0, f1):  # pragma: no cover - compiled
    """Contact torque that would hold the yaw rate's derivative at zero.

    Leaves ``f0 = f(x, u)`` and ``f1 = f(x, u + e_F)`` (so ``f1 - f0`` is the state
    derivative per unit contact torque) and ``ub = u`` (work arrays, e.g. a
    :class:`Work`'s ``u``, ``f0``, ``f1``)."""
    for j in range(u.size):
        ub[j] = u[j]
    rhs(x, ub, p, f0)
    ub[ct.fidx] = u[ct.fidx] + 1.0
    rhs(x, ub, p, f1)
    ub[ct.fidx] = u[ct.fidx]
    return -f0[ct.yaw] / (f1[ct.yaw] - f0[ct.yaw])


@_inline
def slip_direction(w, s, ramp):  # pragma: no cover - compiled
    """Direction factor of the kinematic friction at yaw rate ``w`` while slipping in
    direction ``s``: ``s`` without a ramp (``ramp <= 0``) or at ``w = 0``; otherwise the
    sign of ``w``, passing linearly through zero within ``ramp`` of it."""
    if ramp <= 0.0 or w == 0.0:
        return s
    if w >= ramp:
        return 1.0
    if w <= -ramp:
        return -1.0
    return w / ramp


@_inline
def derivative(rhs, p, ct, mode, s, x, u, ub, f0, f1, dx):  # pragma: no cover - compiled
    """``dx = x'`` in friction mode ``mode`` (slip direction ``s``); ``ub``, ``f0``,
    ``f1`` are work arrays (``dx`` must be none of them)."""
    if mode == STUCK:
        Ff = required_torque(rhs, p, ct, x, u, ub, f0, f1)
        for i in range(x.size):
            dx[i] = f0[i] + Ff * (f1[i] - f0[i])
        dx[ct.yaw] = 0.0
        return
    for j in range(u.size):
        ub[j] = u[j]
    if mode == SLIP:
        # 6.2: kinematic friction opposes the motion
        ub[ct.fidx] = u[ct.fidx] - ct.kinematic * slip_direction(x[ct.yaw], s, ct.ramp)
    rhs(x, ub, p, dx)


@_inline
def friction_torque(rhs, p, ct, mode, s, x, u, ub, f0, f1):  # pragma: no cover - compiled
    """The Coulomb torque acting at the contact in mode ``mode`` (0 when free): the
    constraint torque while stuck, else the kinematic level against the motion."""
    if mode == STUCK:
        return required_torque(rhs, p, ct, x, u, ub, f0, f1)
    if mode == SLIP:
        return -ct.kinematic * slip_direction(x[ct.yaw], s, ct.ramp)
    return 0.0


@_inline
def new_mode_at_rest(F_req, Fs):  # pragma: no cover - compiled
    """Mode and slip direction of a body at rest whose constraint torque would be
    ``F_req``: stuck up to the breakaway level ``Fs``, else slipping towards the driving
    torque ``-F_req``."""
    if abs(F_req) <= Fs:
        return STUCK, 0.0
    return SLIP, (1.0 if F_req < 0.0 else -1.0)


@_inline
def rk4_step(rhs, p, ct, mode, s, h, x, a, drive, W, xo, ao):  # pragma: no cover - compiled
    """One classical Runge-Kutta step of length ``h`` in a fixed friction mode.

    ``x`` is the state and ``a`` the inputs at the start (lagged towards
    ``drive.cmd`` with ``drive.tau``); the results go to ``xo`` and ``ao`` (neither may
    be ``x`` or ``a``). While stuck the yaw rate ends at exactly zero."""
    K, KA, xt, at, ub, f0, f1, _ = W
    cmd, tau = drive.cmd, drive.tau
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
        derivative(rhs, p, ct, mode, s, xt, at, ub, f0, f1, K[st])
        for j in range(m):
            KA[st, j] = (cmd[j] - at[j]) / tau[j] if tau[j] > 0.0 else 0.0  # motor lag
    c6 = h / 6.0
    for i in range(n):
        xo[i] = x[i] + c6 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
    for j in range(m):
        ao[j] = a[j] + c6 * (KA[0, j] + 2.0 * KA[1, j] + 2.0 * KA[2, j] + KA[3, j])
    if mode == STUCK:
        xo[ct.yaw] = 0.0
