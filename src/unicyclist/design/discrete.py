"""Discrete-time controllers (thesis 3.12, 4.10): zero-order hold and discrete LQG.

The controllers run on a computer that samples every ``T`` seconds and holds its
output constant in between. The thesis gives two ways to get a digital controller:

1. discretise the continuous compensator exactly for a zero-order hold
   (:func:`zoh`, :func:`discretise`, eq. 3.12.1);
2. design the LQ regulator and the Kalman filter again on the zero-order-hold plant,
   with the continuous weights carried over as in eq. 3.12.2 (:func:`discrete_lqr`,
   :func:`discrete_kalman`).

Discrete Kalman gains: two forms
--------------------------------
Libraries disagree on what "the" discrete Kalman gain is. With ``P`` the stationary
a-priori error covariance (the solution of the filter DARE),

* the **filter** (current-estimate) gain ``M = P C' (C P C' + V)^-1`` corrects the
  prediction with the newest measurement, ``x[k|k] = x[k|k-1] + M (y[k] - C x[k|k-1])``,
  then predicts ``x[k+1|k] = Phi x[k|k] + Gamma u[k]`` (MATLAB's ``dlqe`` returns ``M``);
* the **predictor** gain ``L = Phi M`` updates the prediction directly,
  ``x[k+1|k] = Phi x[k|k-1] + Gamma u[k] + L (y[k] - C x[k|k-1])``
  (python-control's :func:`control.dlqe` returns ``L``).

Both have the same error poles, ``eig(Phi - L C) = eig(Phi (I - M C))``.
:class:`DiscreteKalman` carries both and says which one ``gain`` is.

Noise weights (3.12.2 and its dual)
-----------------------------------
The thesis carries the LQR weights over as ``Q_dt = Q T`` and
``R_dt = (R + B' Q B T^2 / 3) T`` and the filter weights "by duality" as
``Xi_dt = Xi T`` (process noise entering through ``Gamma``) and
``V_dt = (V + B' Xi B T^2 / 3) T``. The printed ``B' Xi B`` does not conform (``B`` is
n x m and ``Xi`` is m x m); the dual of the LQR term ``B' Q B`` (LQR ``B`` -> filter
``C'``, LQR ``Q`` -> filter ``B Xi B'``) is ``C B Xi B' C'``, a p x p matrix like ``V``,
and that is what :func:`discrete_noise` uses by default (``noise="dual"``). Why the
weights work: the stationary
filter gain depends only on the ratio of process to sensor covariance, and
``Gamma Xi T Gamma' / (V T) ~ B Xi B' T^2 / V`` is, to leading order in ``T``, the ratio of
the exact sampled covariances ``B Xi B' T`` and ``V / T``; so the discrete filter's
poles map to the continuous ones as ``T -> 0``.

The thesis's own reading (``noise="thesis-literal"``)
----------------------------------------------------
For a single input, ``B' Xi B`` *can* be evaluated: ``Xi`` times the scalar ``B' B``.
Added to the matrix ``V`` the way an array language adds a scalar to a matrix, it lands
on **every** element: ``V_dt = (V + Xi (B' B) T^2 / 3 * ones) T``. This literal reading
reproduces the chapter 5 Kalman polynomials h1-h5 and h7-h9 to their last printed digit
(fitted on Omega = 1, 2, ..., 20 rad/s, filter form), where the dual reading misses most
of them; the clue is that at Omega -> 0 roll and yaw decouple, so with independent sensor
noises the cross gains (h3, h7, h8) would vanish there, and the printed ones do not. It
is offered to reproduce the print, not as a design choice: the broadcast scalar makes
independent sensors correlated (off-diagonal ``Xi B' B T^3 / 3``), which no physical
noise model gives, and it is not defined for several inputs.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from unicyclist import checks, linear
from unicyclist.design.longitudinal import lag_network
from unicyclist.design.spec import LongitudinalSpec
from unicyclist.errors import DesignError, DesignTypeError
from unicyclist.params import Parameters

__all__ = [
    "ZOH",
    "DiscreteKalman",
    "DiscreteLQR",
    "DiscreteLongitudinal",
    "DiscreteNoise",
    "DiscreteWeights",
    "KalmanForm",
    "NoiseReading",
    "check_sample_period",
    "discrete_kalman",
    "discrete_longitudinal",
    "discrete_lqr",
    "discrete_noise",
    "discrete_weights",
    "discretise",
    "equivalent_continuous",
    "observer_compensator",
    "spectral_radius",
    "zoh",
]

Matrix = NDArray[np.float64]
KalmanForm = Literal["filter", "predictor"]
KALMAN_FORMS: tuple[str, ...] = ("filter", "predictor")
NoiseReading = Literal["dual", "thesis-literal"]
NOISE_READINGS: tuple[str, ...] = ("dual", "thesis-literal")


def check_sample_period(T: float) -> float:
    """``T`` as a float; a clear :class:`DesignError` unless it is finite and positive."""
    if isinstance(T, bool) or not isinstance(T, int | float | np.floating):
        raise DesignTypeError(f"sample period T = {T!r} must be a number of seconds")
    return checks.positive("sample period T", T, error=DesignError, unit="s")


def _as_matrix(value: ArrayLike, name: str) -> Matrix:
    a = np.array(value, dtype=float)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or not np.all(np.isfinite(a)):
        raise DesignError(f"{name} must be a finite 2-D matrix, got {np.shape(value)}")
    return a


def _check_square(a: Matrix, n: int, name: str) -> None:
    if a.shape != (n, n):
        raise DesignError(f"{name} has shape {a.shape}, expected {(n, n)}")


@dataclass(frozen=True)
class ZOH:
    """Zero-order-hold equivalent ``x[k+1] = Phi x[k] + Gamma u[k]`` of ``x' = A x + B u``."""

    Phi: Matrix
    Gamma: Matrix
    T: float

    def __iter__(self) -> Iterator[Matrix]:
        """``Phi, Gamma = zoh(A, B, T)`` unpacks the two matrices."""
        return iter((self.Phi, self.Gamma))


def zoh(A: ArrayLike, B: ArrayLike, T: float) -> ZOH:
    """Exact zero-order-hold discretisation (3.12.1).

    ``Phi = expm(A T)`` and ``Gamma = int_0^T expm(A s) ds B``, both read off one
    exponential of the augmented matrix ``[[A, B], [0, 0]] T`` (Van Loan), which also
    works when ``A`` is singular. The one zero-order hold of the project's matrix pairs
    (:mod:`unicyclist.design.sampled` and :mod:`unicyclist.design.auto` use it); it
    equals python-control's ``c2d(..., method="zoh")`` to 1e-12 (tested), which
    :func:`discretise` uses for named systems.
    """
    t = check_sample_period(T)
    a = _as_matrix(A, "A")
    n = a.shape[0]
    _check_square(a, n, "A")
    b = _as_matrix(B, "B")
    if b.shape[0] != n:
        raise DesignError(f"B has shape {b.shape}, expected ({n}, m) to match A")
    m = b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    E = scipy.linalg.expm(aug * t)  # 3.12.1
    return ZOH(Phi=E[:n, :n], Gamma=E[:n, n:], T=t)


def discretise(sys: control.StateSpace, T: float) -> control.StateSpace:
    """The zero-order-hold equivalent of a continuous system, keeping its signal names.

    Method (1) of 3.12: a continuous compensator (or plant) becomes
    ``x[k+1] = Phi x[k] + Gamma u[k]``, ``y[k] = C x[k] + D u[k]`` with sample time ``T``.
    """
    if not isinstance(sys, control.StateSpace):
        raise DesignTypeError(f"discretise needs a control.StateSpace, got {type(sys).__name__}")
    if sys.dt not in (0, None):
        raise DesignError(f"{sys.name} is already discrete (dt = {sys.dt})")
    t = check_sample_period(T)
    # python-control's zero-order hold is the exponential of the augmented matrix, as
    # :func:`zoh`, and keeps the signal names
    return sys.sample(t, method="zoh", name=f"{sys.name}_zoh")


@dataclass(frozen=True)
class DiscreteWeights:
    """LQR weights carried over to discrete time (3.12.2)."""

    Q: Matrix
    R: Matrix
    T: float


def discrete_weights(B: ArrayLike, Q: ArrayLike, R: ArrayLike, T: float) -> DiscreteWeights:
    """``Q_dt = Q T`` and ``R_dt = (R + B' Q B T^2 / 3) T`` (3.12.2), with the
    continuous ``B`` (n x m), ``Q`` (n x n) and ``R`` (m x m)."""
    t = check_sample_period(T)
    b = _as_matrix(B, "B")
    n, m = b.shape
    q = _as_matrix(Q, "Q")
    _check_square(q, n, "Q")
    r = _as_matrix(R, "R")
    _check_square(r, m, "R")
    return DiscreteWeights(Q=q * t, R=(r + b.T @ q @ b * t**2 / 3.0) * t, T=t)  # 3.12.2


@dataclass(frozen=True)
class DiscreteNoise:
    """Filter weights carried over to discrete time (dual of 3.12.2).

    ``process`` is the covariance of the discrete process noise ``w[k]`` entering as
    ``Gamma w[k]`` (``Xi T``); ``sensor`` the measurement-noise covariance
    (``(V + C B Xi B' C' T^2 / 3) T`` in the dual reading); ``reading`` says which
    reading of 3.12.2 made ``sensor``.
    """

    process: Matrix
    sensor: Matrix
    T: float
    reading: NoiseReading = "dual"


def discrete_noise(
    B: ArrayLike,
    C: ArrayLike,
    Xi: ArrayLike,
    V: ArrayLike,
    T: float,
    *,
    noise: NoiseReading = "dual",
) -> DiscreteNoise:
    """Discrete filter weights ``Xi_dt = Xi T`` and ``V_dt`` (3.12, dual of 3.12.2).

    Parameters
    ----------
    B : array_like
        n x m input matrix of the continuous plant (process noise enters with the input).
    C : array_like
        p x n measurement matrix.
    Xi : array_like
        m x m process-noise intensity.
    V : array_like
        p x p sensor-noise intensity.
    T : float
        Sample period, s.
    noise : {"dual", "thesis-literal"}
        ``"dual"`` (default): ``V_dt = (V + C B Xi B' C' T^2 / 3) T``, the conformable dual
        of the LQR term. ``"thesis-literal"``: ``V_dt = (V + Xi (B' B) T^2 / 3) T`` with the
        scalar added to every element of ``V`` (single input only), the reading that
        reproduces the printed h1-h9 of 5.3 (see the module notes).

    Returns
    -------
    DiscreteNoise

    Raises
    ------
    DesignError
        Non-conforming shapes, an unknown ``noise``, or ``"thesis-literal"`` with more than
        one input.

    References
    ----------
    Thesis 3.12 (eq. 3.12.2 and its dual), 5.3 (the printed h1-h9).
    """
    if noise not in NOISE_READINGS:
        raise DesignError(f"noise reading {noise!r} must be one of {NOISE_READINGS}")
    t = check_sample_period(T)
    b = _as_matrix(B, "B")
    n, m = b.shape
    c = _as_matrix(C, "C")
    if c.shape[1] != n:
        raise DesignError(f"C has shape {c.shape}, expected (p, {n}) to match B")
    p = c.shape[0]
    xi = _as_matrix(Xi, "Xi (process noise intensity)")
    _check_square(xi, m, "Xi (process noise intensity)")
    v = _as_matrix(V, "V (sensor noise intensity)")
    _check_square(v, p, "V (sensor noise intensity)")
    if noise == "thesis-literal":
        if m != 1:
            raise DesignError(
                f"the thesis-literal noise reading needs a single input (B' Xi B a scalar); "
                f"B has {m} columns"
            )
        scalar = float(xi[0, 0] * (b.T @ b)[0, 0])  # B' Xi B, a scalar for one input
        sensor = (v + scalar * t**2 / 3.0) * t  # broadcast onto every element of V
    else:
        cb = c @ b
        sensor = (v + cb @ xi @ cb.T * t**2 / 3.0) * t
    return DiscreteNoise(process=xi * t, sensor=sensor, T=t, reading=noise)


@dataclass(frozen=True)
class DiscreteLQR:
    """A discrete LQ regulator ``u[k] = -gain x[k]`` on a zero-order-hold plant."""

    gain: Matrix
    """m x n state-feedback gain."""
    poles: NDArray[np.complex128]
    """Closed-loop eigenvalues ``eig(Phi - Gamma gain)`` (z-plane)."""
    T: float
    weights: DiscreteWeights
    cost: Matrix
    """Stationary solution of the DARE."""

    @property
    def continuous_poles(self) -> NDArray[np.complex128]:
        """The poles mapped to the s-plane, ``log(z) / T``."""
        return equivalent_continuous(self.poles, self.T)


@dataclass(frozen=True)
class DiscreteKalman:
    """A stationary discrete Kalman filter; ``gain`` is in the form named by ``form``."""

    gain: Matrix
    """n x p gain in the form ``form``."""
    form: KalmanForm
    """``"filter"`` (current estimate, ``M``) or ``"predictor"`` (``L = Phi M``)."""
    filter_gain: Matrix
    """``M = P C' (C P C' + V)^-1``: ``x[k|k] = x[k|k-1] + M (y[k] - C x[k|k-1])``."""
    predictor_gain: Matrix
    """``L = Phi M``: ``x[k+1|k] = Phi x[k|k-1] + Gamma u[k] + L (y[k] - C x[k|k-1])``."""
    poles: NDArray[np.complex128]
    """Error-dynamics eigenvalues ``eig(Phi - L C)`` (z-plane), the same for both forms."""
    T: float
    noise: DiscreteNoise
    covariance: Matrix
    """Stationary a-priori error covariance ``P`` (filter DARE)."""

    @property
    def continuous_poles(self) -> NDArray[np.complex128]:
        """The poles mapped to the s-plane, ``log(z) / T``."""
        return equivalent_continuous(self.poles, self.T)


def _dare(A: Matrix, B: Matrix, Q: Matrix, R: Matrix, what: str) -> Matrix:
    try:
        X = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"no stabilising solution of the discrete Riccati equation for the {what} "
            f"(is the plant stabilisable / detectable with these weights?): {exc}"
        ) from None
    if not np.all(np.isfinite(X)):
        raise DesignError(f"the discrete Riccati equation for the {what} has no finite solution")
    return np.asarray(X)


def dlqr_gain(
    Phi: ArrayLike, Gamma: ArrayLike, Q: ArrayLike, R: ArrayLike, *, what: str = "plant"
) -> tuple[Matrix, Matrix]:
    """Gain ``G`` and Riccati solution ``X`` of the discrete LQ regulator.

    Minimises ``sum x' Q x + u' R u`` for ``x[k+1] = Phi x[k] + Gamma u[k]`` (the weights
    already discrete) with ``u = -G x``, ``G = (R + Gamma' X Gamma)^-1 Gamma' X Phi``.
    The one discrete LQR of the project: :func:`discrete_lqr` and
    :mod:`unicyclist.design.auto` use it. It equals python-control's ``dlqr`` to 1e-12
    (tested); this one says in one :class:`DesignError` line what failed.
    """
    phi, gam = np.asarray(Phi, dtype=float), np.asarray(Gamma, dtype=float)
    q, r = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    X = _dare(phi, gam, q, r, what)
    G = np.asarray(np.linalg.solve(r + gam.T @ X @ gam, gam.T @ X @ phi), dtype=float)
    if not np.all(np.isfinite(G)):
        raise DesignError(f"the discrete LQ gain of the {what} is not finite")
    return G, X


def _check_stabilising(poles: NDArray[np.complex128], what: str) -> None:
    rho = float(np.max(np.abs(poles)))
    if not rho < 1.0 - 1e-12:
        raise DesignError(
            f"the discrete Riccati equation for the {what} has no stabilising solution "
            f"(closed-loop spectral radius {rho:.6g} >= 1): a mode that the input cannot "
            "reach, or the sensors cannot see, is not stable"
        )


def discrete_lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, T: float, *, what: str = "plant"
) -> DiscreteLQR:
    """Discrete LQ regulator on the zero-order-hold plant with the weights of 3.12.2.

    ``A``, ``B``, ``Q``, ``R`` are the continuous plant and weights; the plant is
    discretised with :func:`zoh` and the weights with :func:`discrete_weights`, and
    ``J = sum x' Q_dt x + u' R_dt u`` is minimised.
    """
    d = zoh(A, B, T)
    w = discrete_weights(B, Q, R, d.T)
    G, X = dlqr_gain(d.Phi, d.Gamma, w.Q, w.R, what=f"LQ regulator of the {what}")
    poles = np.linalg.eigvals(d.Phi - d.Gamma @ G).astype(complex)
    _check_stabilising(poles, f"LQ regulator of the {what}")
    return DiscreteLQR(gain=G, poles=poles, T=d.T, weights=w, cost=X)


def discrete_kalman(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    Xi: ArrayLike,
    V: ArrayLike,
    T: float,
    *,
    form: KalmanForm = "filter",
    noise: NoiseReading = "dual",
    what: str = "plant",
) -> DiscreteKalman:
    """Discrete stationary Kalman filter on the zero-order-hold plant (3.12).

    Process noise of intensity ``Xi`` enters with the input (through ``B``, so through
    ``Gamma`` in discrete time); ``V`` is the sensor-noise intensity. The weights are
    those of :func:`discrete_noise` in the reading ``noise`` (``"dual"`` by default;
    ``"thesis-literal"`` reproduces the printed gains of 5.3). ``form`` picks which gain
    ``gain`` holds; both are returned.
    """
    if form not in KALMAN_FORMS:
        raise DesignError(f"Kalman form {form!r} must be one of {KALMAN_FORMS}")
    d = zoh(A, B, T)
    c = _as_matrix(C, "C")
    nz = discrete_noise(B, c, Xi, V, d.T, noise=noise)
    Qw = d.Gamma @ nz.process @ d.Gamma.T
    # filter DARE: the dual of the regulator one (Phi -> Phi', Gamma -> C')
    P = _dare(d.Phi.T, c.T, Qw, nz.sensor, f"Kalman filter of the {what}")
    S = c @ P @ c.T + nz.sensor
    M = np.asarray(np.linalg.solve(S, c @ P).T, dtype=float)  # M = P C' S^-1 (S, P symmetric)
    L = np.asarray(d.Phi @ M, dtype=float)
    poles = np.linalg.eigvals(d.Phi - L @ c).astype(complex)
    _check_stabilising(poles, f"Kalman filter of the {what}")
    return DiscreteKalman(
        gain=M if form == "filter" else L,
        form=form,
        filter_gain=M,
        predictor_gain=L,
        poles=poles,
        T=d.T,
        noise=nz,
        covariance=P,
    )


def equivalent_continuous(z: ArrayLike, T: float) -> NDArray[np.complex128]:
    """Map z-plane eigenvalues to the s-plane, ``s = log(z) / T`` (principal branch); a
    pole at z = 0 (deadbeat) maps to ``-inf + 0j``."""
    t = check_sample_period(T)
    zz = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore"):
        s = np.log(zz)
    # real and imaginary parts apart: complex division of -inf by T gives -inf + nan j
    return np.asarray(s.real / t + 1j * (s.imag / t), dtype=complex)


def spectral_radius(A: ArrayLike) -> float:
    """Largest eigenvalue modulus of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(A, dtype=float)))))


# ----------------------------------------------------------------------- method (2) compensators


def observer_compensator(
    model: ZOH,
    lqr: DiscreteLQR,
    kalman: DiscreteKalman,
    *,
    measured: Sequence[str],
    output: str,
    name: str = "discrete_lqg",
) -> control.StateSpace:
    """The discrete LQG inner loop as a compensator (3.12 method (2), 3.11).

    Inputs ``["v", *measured]`` (``v`` an additive command torque from an outer loop,
    ``measured`` all the plant's states, C = I), output ``output``; states the a-priori
    estimates ``x_hat[k|k-1]`` named ``<measured>_hat``. With the filter gain M
    (``kalman.form == "filter"``) the control uses the current estimate::

        x_hat[k|k] = (I - M) x_hat[k|k-1] + M y[k],   u[k] = v[k] - G x_hat[k|k]
        x_hat[k+1|k] = Phi x_hat[k|k] + Gamma u[k]

    and with the predictor gain L it uses the prediction, ``u[k] = v[k] - G x_hat[k|k-1]``,
    ``x_hat[k+1|k] = Phi x_hat[k|k-1] + Gamma u[k] + L (y[k] - x_hat[k|k-1])``.
    """
    Phi, Gam = model.Phi, model.Gamma
    n = Phi.shape[0]
    if len(measured) != n:
        raise DesignError(f"measured = {list(measured)} must name all {n} states (C = I)")
    G = lqr.gain
    I = np.eye(n)
    if kalman.form == "filter":
        M = kalman.gain
        F = Phi - Gam @ G
        A = F @ (I - M)
        B = np.hstack([Gam, F @ M])
        C = -G @ (I - M)
        D = np.hstack([np.ones((1, 1)), -G @ M])
    else:
        L = kalman.gain
        A = Phi - Gam @ G - L
        B = np.hstack([Gam, L])
        C = -G
        D = np.hstack([np.ones((1, 1)), np.zeros((1, n))])
    return control.ss(
        A,
        B,
        C,
        D,
        model.T,
        states=[f"{s}_hat" for s in measured],
        inputs=["v", *measured],
        outputs=[output],
        name=name,
    )


@dataclass(frozen=True)
class DiscreteLongitudinal:
    """The chapter 3 controller in discrete time by method (2) of 3.12."""

    lqr: DiscreteLQR
    """On the reduced plant [theta_dot, theta] (3.5.2 weights through 3.12.2)."""
    kalman: DiscreteKalman
    """On the reduced plant (3.7 intensities through the dual of 3.12.2)."""
    lag: control.StateSpace
    """The lag network K1, zero-order-hold discretised (3.12.1)."""
    compensator: control.StateSpace
    """Inputs Omega_c, Omega, theta_dot, theta; output Gamma_w; sample time T."""
    T: float


def discrete_longitudinal(
    p: Parameters,
    spec: LongitudinalSpec | None = None,
    T: float = 0.01,
    *,
    form: KalmanForm = "filter",
) -> DiscreteLongitudinal:
    """3.12 method (2) for the chapter 3 controller: discrete LQ and Kalman gains on the
    zero-order-hold reduced plant, the lag network discretised with 3.12.1, and the
    compensator of 3.11 assembled around them (K0 on Omega_c - Omega)."""
    spec = spec or LongitudinalSpec()
    t = check_sample_period(T)
    red = linear.longitudinal_reduced(p)
    A, B = np.asarray(red.A), np.asarray(red.B)
    what = "reduced longitudinal plant"
    reg = discrete_lqr(A, B, spec.Q, spec.R, t, what=what)
    filt = discrete_kalman(
        A,
        B,
        np.eye(2),
        spec.process_intensity,
        spec.sensor_covariance,
        t,
        form=form,
        what=what,
    )
    inner = observer_compensator(
        zoh(A, B, t),
        reg,
        filt,
        measured=list(red.state_labels),
        output="Gamma_w",
    )
    lag = discretise(lag_network(spec), t)
    k0 = spec.outer_gain
    Pc, Gc, Cc, Dc = (np.asarray(m, float) for m in (lag.A, lag.B, lag.C, lag.D))
    Ai, Bi, Ci, Di = (np.asarray(m, float) for m in (inner.A, inner.B, inner.C, inner.D))
    Bv, By, Dv, Dy = Bi[:, :1], Bi[:, 1:], Di[:, :1], Di[:, 1:]
    nc, ni = Pc.shape[0], Ai.shape[0]
    # e = Omega_c - Omega drives the lag: x_c+ = Phi_c x_c + Gamma_c K0 e, v = C_c x_c + D_c K0 e
    Ak = np.block([[Pc, np.zeros((nc, ni))], [Bv @ Cc, Ai]])
    Bk = np.block(
        [[Gc * k0, -Gc * k0, np.zeros((nc, By.shape[1]))], [Bv @ Dc * k0, -Bv @ Dc * k0, By]]
    )
    Ck = np.hstack([Dv @ Cc, Ci])
    Dk = np.hstack([Dv @ Dc * k0, -Dv @ Dc * k0, Dy])
    comp = control.ss(
        Ak,
        Bk,
        Ck,
        Dk,
        t,
        states=list(lag.state_labels) + list(inner.state_labels),
        inputs=["Omega_c", "Omega", *red.state_labels],
        outputs=["Gamma_w"],
        name="longitudinal_compensator_dt",
    )
    return DiscreteLongitudinal(lqr=reg, kalman=filt, lag=lag, compensator=comp, T=t)
