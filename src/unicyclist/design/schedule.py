"""Gain scheduling the discrete lateral controller over wheel speed (thesis chapter 5).

The lateral plant changes with the wheel speed Omega: in continuous time only A(1,3) and
A(3,1) move, linearly in Omega (5.2.1); after a zero-order hold nine elements of Phi and
two of Gamma move (5.2.2). The discrete LQ and Kalman gains follow from Riccati
equations and move nonlinearly, roughly like 1/Omega for the roll gains (5.3).

This module

* builds the five-state discrete lateral model (states
  :data:`unicyclist.states.LATERAL_HEADING_STATES`, input Gamma_t) and the frozen discrete
  designs (LQ on the reduced three-state plant, Kalman filter on the same) at any wheel
  speed (:func:`design_point`);
* fits each scheduled element with a least-squares polynomial in Omega, choosing the
  order per element (:func:`fit_polynomials`), as the thesis does;
* builds a schedule that stays accurate over a wide range (:func:`build_schedule`): a
  cubic spline in ``x = log(Omega)`` through exact designs on a geometric grid. The
  gains behave like ``c / Omega = c exp(-x)`` and the model elements like
  ``a + b Omega = a + b exp(x)``: both are smooth, slowly varying functions of ``x``,
  while a polynomial in Omega has to chase a pole at Omega = 0. A geometric grid puts
  the knots where the curvature is, at low speed. The schedule's error against exact
  designs between knots is measured (:class:`ScheduleAccuracy`), and outside its domain
  it refuses (default) or clamps;
* evaluates the schedule cheaply each sample (:class:`ScheduledController`, no Riccati
  solve), closes frozen-time loops and simulates the scheduled discrete controller on
  the exact zero-order-hold linear plant with a time-varying wheel speed
  (:func:`simulate_heading`).

Why the grid cannot reach Omega = 0: the turntable torque reaches roll only through the
gyroscopic coupling A(1,3), proportional to Omega; at Omega = 0 roll is uncontrollable and
the regulator's roll gains grow without bound as Omega -> 0. The model itself is fine
there; the design is not.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from unicyclist import linear, states
from unicyclist.design.discrete import (
    ZOH,
    DiscreteKalman,
    DiscreteLQR,
    KalmanForm,
    NoiseReading,
    check_sample_period,
    discrete_kalman,
    discrete_lqr,
    zoh,
)
from unicyclist.design.spec import DesignSpec, LateralSpec, thesis_spec
from unicyclist.errors import DesignError, ScheduleError
from unicyclist.params import Parameters

__all__ = [
    "ELEMENT_NAMES",
    "GainSchedule",
    "HeadingRun",
    "LateralDesignPoint",
    "PolynomialFit",
    "ScheduleAccuracy",
    "ScheduledController",
    "ScheduledGains",
    "build_schedule",
    "choose_order",
    "design_point",
    "fit_polynomial",
    "fit_polynomials",
    "frozen_closed_loop",
    "frozen_eigenvalues",
    "geometric_grid",
    "lateral_discrete_model",
    "simulate_heading",
    "varying_elements",
]

Matrix = NDArray[np.float64]
OutOfRange = Literal["refuse", "clamp"]

_N, _NR = len(states.LATERAL_HEADING_STATES), len(states.LATERAL_REDUCED_STATES)
_PSI = states.LATERAL_HEADING_STATES.index("psi")
_ETA_DOT = states.LATERAL_HEADING_STATES.index("eta_dot")
_PHI = states.LATERAL_HEADING_STATES.index("phi")
_REDUCED = states.index(states.LATERAL_HEADING_STATES, *states.LATERAL_REDUCED_STATES)


def _element_names() -> tuple[str, ...]:
    # 1-based indices, as in the thesis (Phi(3,1), Gamma(1,1), g1, h1 ...)
    names = [f"Phi_{i + 1}_{j + 1}" for i in range(_N) for j in range(_N)]
    names += [f"Gamma_{i + 1}_1" for i in range(_N)]
    names += [f"g{j + 1}" for j in range(_NR)]
    names += [f"h{k + 1}" for k in range(_NR * _NR)]  # row by row: h1 h2 h3 = row 1
    return tuple(names)


ELEMENT_NAMES: tuple[str, ...] = _element_names()
"""Names of the scheduled quantities, in the order of :meth:`LateralDesignPoint.vector`."""


# ----------------------------------------------------------------------- frozen designs


_LAT = states.index(states.FULL_STATES, *states.LATERAL_STATES)
_LAT_R = states.index(states.FULL_STATES, *states.LATERAL_REDUCED_STATES)
_GT = states.FULL_INPUTS.index("Gamma_t")
_PSI_DOT = states.LATERAL_HEADING_STATES.index("psi_dot")


def _lateral_matrices(p: Parameters, wheel_speed: float) -> tuple[Matrix, Matrix]:
    """A (5 x 5) and B (5 x 1, Gamma_t) of :func:`unicyclist.linear.lateral_heading`,
    straight from the A.14 matrices (no StateSpace objects: this runs per grid point)."""
    f = linear.full_matrices(p, wheel_speed, 0.0)
    A7, B7 = f.A, f.B
    A = np.zeros((_N, _N))
    A[:4, :4] = A7[np.ix_(_LAT, _LAT)]
    A[_PSI, _PSI_DOT] = 1.0  # psi' = psi_dot (4.8.2)
    B = np.zeros((_N, 1))
    B[:4, 0] = B7[_LAT, _GT]
    return A, B


def lateral_discrete_model(p: Parameters, wheel_speed: float, T: float) -> ZOH:
    """Five-state discrete lateral model of 5.2.2 at wheel speed Omega: states
    [phi_dot, phi, psi_dot, eta_dot, psi], input Gamma_t (3.12.1)."""
    A, B = _lateral_matrices(p, wheel_speed)
    return zoh(A, B, T)


@dataclass(frozen=True)
class LateralDesignPoint:
    """The frozen discrete lateral design at one wheel speed (5.2.2, 5.3)."""

    wheel_speed: float
    model: ZOH
    """Five-state discrete plant (Phi 5 x 5, Gamma 5 x 1)."""
    lqr: DiscreteLQR
    """LQ regulator on the reduced plant [phi_dot, phi, psi_dot]: gain [g1 g2 g3]."""
    kalman: DiscreteKalman
    """Kalman filter on the reduced plant: gain [[h1 h2 h3], [h4 h5 h6], [h7 h8 h9]]."""

    def vector(self) -> Matrix:
        """All scheduled quantities in the order of :data:`ELEMENT_NAMES`."""
        return np.concatenate(
            [
                self.model.Phi.ravel(),
                self.model.Gamma.ravel(),
                self.lqr.gain.ravel(),
                self.kalman.gain.ravel(),
            ]
        )


def _lateral_spec(spec: DesignSpec | LateralSpec | None) -> tuple[LateralSpec, float]:
    if spec is None:
        spec = thesis_spec()
    if isinstance(spec, DesignSpec):
        return spec.lateral, spec.sample_period
    if isinstance(spec, LateralSpec):
        return spec, thesis_spec().sample_period
    raise DesignError(f"spec must be a DesignSpec or LateralSpec, got {type(spec).__name__}")


def design_point(
    p: Parameters,
    wheel_speed: float,
    spec: DesignSpec | LateralSpec | None = None,
    *,
    T: float | None = None,
    form: KalmanForm = "filter",
    noise: NoiseReading = "dual",
) -> LateralDesignPoint:
    """Discrete LQ and Kalman design (3.12 method 2) frozen at one wheel speed.

    The weights are the lateral ones of ``spec`` (4.7.2.1, 4.7.2.2) carried to discrete
    time with 3.12.2; ``T`` defaults to ``spec.sample_period``. ``noise`` is the reading
    of the filter weights (:func:`unicyclist.design.discrete.discrete_noise`):
    ``"thesis-literal"`` reproduces the printed h1-h9 of 5.3.
    """
    lat, T0 = _lateral_spec(spec)
    t = check_sample_period(T0 if T is None else T)
    linear.check_operating_point(wheel_speed)
    W = float(wheel_speed)
    A5, B5 = _lateral_matrices(p, W)
    A, B = A5[np.ix_(_REDUCED, _REDUCED)], B5[_REDUCED, :]  # reduced plant of 4.7.2
    what = f"reduced lateral plant at Omega = {W:g} rad/s"
    g = discrete_lqr(A, B, lat.Q, lat.R, t, what=what)
    C = np.eye(A.shape[0])  # all three reduced states measured (4.7.2)
    h = discrete_kalman(
        A,
        B,
        C,
        lat.process_intensity,
        lat.sensor_covariance,
        t,
        form=form,
        noise=noise,
        what=what,
    )
    return LateralDesignPoint(wheel_speed=W, model=zoh(A5, B5, t), lqr=g, kalman=h)


# ----------------------------------------------------------------------- grids


def _check_grid(grid: ArrayLike, *, min_points: int = 4) -> Matrix:
    try:
        w = np.asarray(grid, dtype=float)
    except (TypeError, ValueError):
        raise ScheduleError(f"wheel-speed grid {grid!r} is not a list of numbers") from None
    if w.ndim != 1:
        raise ScheduleError(f"wheel-speed grid must be one-dimensional, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ScheduleError(f"wheel-speed grid {w.tolist()} has non-finite values")
    if w.size < min_points:
        raise ScheduleError(
            f"wheel-speed grid has {w.size} points, at least {min_points} are needed"
        )
    d = np.diff(w)
    if np.any(d == 0):
        dup = w[1:][d == 0][0]
        raise ScheduleError(f"wheel-speed grid has a duplicate point {dup:g} rad/s")
    if np.any(d < 0):
        raise ScheduleError("wheel-speed grid must be sorted in increasing order")
    if w[0] <= 0:
        raise ScheduleError(
            f"wheel-speed grid starts at {w[0]:g} rad/s; it must be > 0 (at Omega = 0 the "
            "turntable cannot act on roll and the regulator gains grow without bound)"
        )
    return w


def geometric_grid(lo: float, hi: float, points: int) -> Matrix:
    """``points`` wheel speeds from ``lo`` to ``hi`` (rad/s), equally spaced in log(Omega)."""
    for name, v in (("lower wheel speed", lo), ("upper wheel speed", hi)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ScheduleError(f"{name} = {v!r} rad/s must be a finite number")
    if lo <= 0:
        raise ScheduleError(
            f"lower wheel speed {lo:g} rad/s must be > 0 (at Omega = 0 the turntable "
            "cannot act on roll and the regulator gains grow without bound)"
        )
    if hi <= lo:
        raise ScheduleError(f"wheel-speed range [{lo:g}, {hi:g}] rad/s must have lo < hi")
    if isinstance(points, bool) or not isinstance(points, int) or points < 4:
        raise ScheduleError(f"grid points = {points!r} must be an integer >= 4")
    return np.geomspace(float(lo), float(hi), points)


def _designs(
    p: Parameters,
    grid: Matrix,
    spec: DesignSpec | LateralSpec | None,
    T: float | None,
    form: KalmanForm,
    noise: NoiseReading = "dual",
) -> Matrix:
    return np.array(
        [design_point(p, float(w), spec, T=T, form=form, noise=noise).vector() for w in grid]
    )


# ----------------------------------------------------------------------- polynomial fits


@dataclass(frozen=True)
class PolynomialFit:
    """A least-squares polynomial in Omega for one scheduled element (5.2.2, 5.3)."""

    name: str
    coefficients: Matrix
    """Highest power first (:func:`numpy.polyval` order), as the thesis prints them."""
    order: int
    residual_rms: float
    residual_max: float
    domain: tuple[float, float]
    """Wheel speeds of the fitted data, rad/s."""

    def __call__(self, wheel_speed: ArrayLike) -> Any:
        return _horner(self.coefficients, np.asarray(wheel_speed, dtype=float))


def _horner(coef: Matrix, w: Matrix) -> Matrix:
    out = np.zeros_like(w)
    for c in coef:  # highest power first
        out = out * w + c
    return out


def fit_polynomial(
    wheel_speeds: ArrayLike, values: ArrayLike, order: int, *, name: str = "element"
) -> PolynomialFit:
    """Least-squares polynomial of the given order through (Omega, value) data."""
    w = _check_grid(wheel_speeds, min_points=1)
    y = np.asarray(values, dtype=float)
    if y.shape != w.shape or not np.all(np.isfinite(y)):
        raise ScheduleError(f"{name}: values must be {w.size} finite numbers, got {y.shape}")
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise ScheduleError(f"{name}: polynomial order {order!r} must be an integer >= 0")
    if w.size < order + 1:
        raise ScheduleError(
            f"{name}: a polynomial of order {order} needs at least {order + 1} grid points, "
            f"the grid has {w.size}"
        )
    # scale Omega to [-1, 1] for a well-conditioned fit, then convert to raw powers
    poly = np.polynomial.Polynomial.fit(w, y, order)
    coef = np.asarray(poly.convert().coef[::-1], dtype=float)  # highest power first
    coef = np.concatenate([np.zeros(order + 1 - coef.size), coef])
    r = y - _horner(coef, w)
    return PolynomialFit(
        name=name,
        coefficients=coef,
        order=order,
        residual_rms=float(np.sqrt(np.mean(r**2))),
        residual_max=float(np.max(np.abs(r))),
        domain=(float(w[0]), float(w[-1])),
    )


def choose_order(
    wheel_speeds: ArrayLike,
    values: ArrayLike,
    *,
    max_order: int = 9,
    rtol: float = 1e-3,
    atol: float = 1e-12,
    name: str = "element",
) -> PolynomialFit:
    """The lowest-order fit whose largest residual is within ``rtol * max|value| + atol``;
    the ``max_order`` fit if none is."""
    y = np.asarray(values, dtype=float)
    scale = float(np.max(np.abs(y))) if y.size else 0.0
    best = None
    for k in range(0, max_order + 1):
        if np.size(y) < k + 1:
            break
        best = fit_polynomial(wheel_speeds, y, k, name=name)
        if best.residual_max <= rtol * scale + atol:
            return best
    if best is None:
        raise ScheduleError(f"{name}: no data to fit")
    return best


def varying_elements(values: Matrix, *, rtol: float = 1e-3) -> list[str]:
    """Names of the model elements (Phi, Gamma) that change over a grid (5.2.2).

    ``values`` has one row per wheel speed, columns :data:`ELEMENT_NAMES`. An element
    varies when its spread over the grid exceeds ``rtol`` times its own largest
    magnitude; the others change only in the second order of T (by less than 1e-4 of
    their value for the thesis's robot) and are held constant.
    """
    out = []
    for i, n in enumerate(ELEMENT_NAMES):
        if n[0] not in "PG":
            continue
        scale = float(np.max(np.abs(values[:, i])))
        if scale > 0 and np.ptp(values[:, i]) > rtol * scale:
            out.append(n)
    return out


def fit_polynomials(
    p: Parameters,
    grid: ArrayLike,
    spec: DesignSpec | LateralSpec | None = None,
    *,
    T: float | None = None,
    form: KalmanForm = "filter",
    noise: NoiseReading = "dual",
    max_order: int = 9,
    rtol: float = 1e-3,
    orders: dict[str, int] | None = None,
) -> dict[str, PolynomialFit]:
    """The thesis's schedule (5.2.2, 5.3): a polynomial in Omega per element.

    Exact designs at the ``grid`` wheel speeds are fitted; each element gets the
    lowest order (up to ``max_order``) that meets ``rtol`` (:func:`choose_order`), or
    the order given in ``orders`` by name (e.g. ``{"g1": 9}``). Model elements that do
    not vary get order 0. ``noise`` is the reading of the Kalman weights
    (:func:`design_point`).
    """
    w = _check_grid(grid, min_points=2)
    values = _designs(p, w, spec, T, form, noise)
    orders = dict(orders or {})
    for k in orders:
        if k not in ELEMENT_NAMES:
            raise ScheduleError(
                f"unknown scheduled element {k!r}; expected one of g1.. h9, Phi_i_j"
            )
    out = {}
    for i, name in enumerate(ELEMENT_NAMES):
        if name in orders:
            out[name] = fit_polynomial(w, values[:, i], orders[name], name=name)
        else:
            out[name] = choose_order(w, values[:, i], max_order=max_order, rtol=rtol, name=name)
    return out


# ----------------------------------------------------------------------- spline schedule


@dataclass(frozen=True)
class ScheduledGains:
    """What the schedule gives at one wheel speed."""

    wheel_speed: float
    lqr_gain: Matrix
    """1 x 3 [g1 g2 g3] on [phi_dot, phi, psi_dot] (u = -g x_hat)."""
    kalman_gain: Matrix
    """3 x 3 [[h1 h2 h3], ...] in the form ``kalman_form``."""
    kalman_form: KalmanForm
    Phi: Matrix
    """5 x 5 discrete lateral model (states :data:`states.LATERAL_HEADING_STATES`)."""
    Gamma: Matrix
    """5 x 1, input Gamma_t."""

    @classmethod
    def from_vector(cls, w: float, v: Matrix, form: KalmanForm) -> ScheduledGains:
        n2 = _N * _N
        return cls(
            wheel_speed=w,
            Phi=v[:n2].reshape(_N, _N),
            Gamma=v[n2 : n2 + _N].reshape(_N, 1),
            lqr_gain=v[n2 + _N : n2 + _N + _NR].reshape(1, _NR),
            kalman_gain=v[n2 + _N + _NR :].reshape(_NR, _NR),
            kalman_form=form,
        )

    @classmethod
    def from_design(cls, d: LateralDesignPoint) -> ScheduledGains:
        return cls.from_vector(d.wheel_speed, d.vector(), d.kalman.form)


@dataclass(frozen=True)
class ScheduleAccuracy:
    """Largest error of the schedule against exact designs at check points between knots."""

    check_points: Matrix
    """Wheel speeds checked: 1/4, 1/2 and 3/4 of each knot interval in log(Omega), rad/s."""
    max_abs_error: dict[str, float]
    """Per element: largest |scheduled - exact| over the check points."""
    max_rel_error: dict[str, float]
    """Per element: the same divided by the element's largest magnitude on the grid
    (0 for elements that are identically zero)."""

    @property
    def worst_gain_rel_error(self) -> float:
        """Largest relative error over the LQ and Kalman gains (g1.. g3, h1.. h9)."""
        return max(v for k, v in self.max_rel_error.items() if k[0] in "gh")

    @property
    def worst_model_rel_error(self) -> float:
        """Largest relative error over the Phi and Gamma elements (relative to the
        largest element of the matrix, since many elements are zero at some speed)."""
        return max(v for k, v in self.max_rel_error.items() if k[0] in "PG")


@dataclass(frozen=True)
class GainSchedule:
    """Cubic spline in log(Omega) through exact discrete designs on a grid.

    Evaluating costs one logarithm, a bisection over the knots and a cubic per element:
    no Riccati equation, no matrix exponential. Outside ``domain`` it raises
    :class:`ScheduleError` (``out_of_range="refuse"``) or holds the end value
    (``"clamp"``).
    """

    knots: Matrix
    """Grid wheel speeds, rad/s (increasing, > 0)."""
    values: Matrix
    """Exact designs at the knots, one row per knot, columns :data:`ELEMENT_NAMES`."""
    coefficients: Matrix
    """Spline coefficients, shape (4, knots - 1, elements): on interval i, with
    ``d = log(Omega) - log(knots[i])``, value = c[0] d^3 + c[1] d^2 + c[2] d + c[3]."""
    T: float
    kalman_form: KalmanForm
    out_of_range: OutOfRange
    accuracy: ScheduleAccuracy | None = None
    names: tuple[str, ...] = field(default=ELEMENT_NAMES)
    kalman_noise: NoiseReading = "dual"
    """Reading of the Kalman weights the knots were designed with (:func:`design_point`)."""

    def __post_init__(self) -> None:
        if self.out_of_range not in ("refuse", "clamp"):
            raise ScheduleError(f"out_of_range = {self.out_of_range!r} must be 'refuse' or 'clamp'")
        object.__setattr__(self, "_logk", [math.log(w) for w in self.knots])

    @property
    def domain(self) -> tuple[float, float]:
        return float(self.knots[0]), float(self.knots[-1])

    def _check(self, wheel_speed: float) -> float:
        try:
            w = float(wheel_speed)
        except (TypeError, ValueError):
            raise ScheduleError(f"wheel speed {wheel_speed!r} is not a number") from None
        lo, hi = self.domain
        if not math.isfinite(w):
            raise ScheduleError(f"wheel speed {w!r} rad/s is not finite")
        if w < lo or w > hi:
            if self.out_of_range == "clamp":
                return min(max(w, lo), hi)
            raise ScheduleError(
                f"wheel speed {w:g} rad/s is outside the schedule's domain [{lo:g}, {hi:g}] rad/s"
            )
        return w

    def vector(self, wheel_speed: float) -> Matrix:
        """All scheduled quantities at one wheel speed (order :data:`ELEMENT_NAMES`)."""
        w = self._check(wheel_speed)
        x = math.log(w)
        logk: list[float] = self._logk  # type: ignore[attr-defined]
        i = min(max(bisect.bisect_right(logk, x) - 1, 0), len(logk) - 2)
        d = x - logk[i]
        c = self.coefficients[:, i, :]
        return ((c[0] * d + c[1]) * d + c[2]) * d + c[3]

    def __call__(self, wheel_speed: float) -> ScheduledGains:
        """Gains and discrete model at the measured wheel speed."""
        w = self._check(wheel_speed)
        return ScheduledGains.from_vector(w, self.vector(w), self.kalman_form)

    def element(self, name: str, wheel_speeds: ArrayLike) -> Matrix:
        """One element at several wheel speeds (for plots)."""
        if name not in self.names:
            raise ScheduleError(f"unknown scheduled element {name!r}")
        j = self.names.index(name)
        return np.array([self.vector(float(w))[j] for w in np.atleast_1d(wheel_speeds)])

    def to_table(self) -> dict[str, Any]:
        """The coefficient tables firmware would load (TOML/JSON friendly)."""
        return {
            "format": "cubic spline in x = ln(Omega); on interval i (knots[i] <= Omega <= "
            "knots[i+1]) with d = x - ln(knots[i]): value = ((c3 d + c2) d + c1) d + c0",
            "sample_period": self.T,
            "kalman_form": self.kalman_form,
            "kalman_noise": self.kalman_noise,
            "out_of_range": self.out_of_range,
            "domain": list(self.domain),
            "knots": self.knots.tolist(),
            "elements": {
                name: {
                    "c3": self.coefficients[0, :, j].tolist(),
                    "c2": self.coefficients[1, :, j].tolist(),
                    "c1": self.coefficients[2, :, j].tolist(),
                    "c0": self.coefficients[3, :, j].tolist(),
                }
                for j, name in enumerate(self.names)
            },
        }


def _spline(knots: Matrix, values: Matrix) -> Matrix:
    cs = CubicSpline(np.log(knots), values, axis=0, bc_type="not-a-knot")
    return np.asarray(cs.c)


def _accuracy(
    sched: GainSchedule, p: Parameters, spec: DesignSpec | LateralSpec | None
) -> ScheduleAccuracy:
    lk = np.log(sched.knots)
    # three points per interval, at 1/4, 1/2 and 3/4 of it in log(Omega)
    mids = np.exp(np.concatenate([lk[:-1] + f * np.diff(lk) for f in (0.25, 0.5, 0.75)]))
    mids.sort()
    exact = _designs(p, mids, spec, sched.T, sched.kalman_form, sched.kalman_noise)
    approx = np.array([sched.vector(float(w)) for w in mids])
    err = np.max(np.abs(approx - exact), axis=0)
    allv = np.vstack([sched.values, exact])
    rel = {}
    for j, name in enumerate(ELEMENT_NAMES):
        if name[0] in "PG":  # relative to the largest element of that matrix
            cols = [i for i, n in enumerate(ELEMENT_NAMES) if n.split("_")[0] == name.split("_")[0]]
            scale = float(np.max(np.abs(allv[:, cols])))
        else:
            scale = float(np.max(np.abs(allv[:, j])))
        rel[name] = float(err[j] / scale) if scale > 0 else 0.0
    return ScheduleAccuracy(
        check_points=mids,
        max_abs_error={n: float(e) for n, e in zip(ELEMENT_NAMES, err, strict=True)},
        max_rel_error=rel,
    )


def build_schedule(
    p: Parameters,
    spec: DesignSpec | LateralSpec | None = None,
    *,
    lo: float = 0.5,
    hi: float = 20.0,
    points: int = 40,
    grid: ArrayLike | None = None,
    T: float | None = None,
    form: KalmanForm = "filter",
    noise: NoiseReading = "dual",
    out_of_range: OutOfRange = "refuse",
    check: bool = True,
) -> GainSchedule:
    """Exact discrete designs on a grid of wheel speeds and a spline schedule through them.

    Parameters
    ----------
    p, spec
        Robot and design choices (lateral weights, sample period); thesis's by default.
    lo, hi, points
        A geometric grid of ``points`` wheel speeds in [lo, hi] rad/s (lo > 0).
    grid
        Explicit knots instead (increasing, > 0, at least 4).
    T
        Sample period, s; ``spec.sample_period`` by default.
    form
        Kalman gain form scheduled: ``"filter"`` (current estimate) or ``"predictor"``.
    noise
        Reading of the Kalman weights (:func:`design_point`): ``"dual"`` (default) or
        ``"thesis-literal"`` (the one that reproduces the printed h1-h9).
    out_of_range
        ``"refuse"`` (raise :class:`ScheduleError`) or ``"clamp"`` outside [lo, hi].
    check
        Measure the error against exact designs at the interval midpoints.
    """
    if out_of_range not in ("refuse", "clamp"):
        raise ScheduleError(f"out_of_range = {out_of_range!r} must be 'refuse' or 'clamp'")
    knots = _check_grid(grid) if grid is not None else geometric_grid(lo, hi, points)
    _, T0 = _lateral_spec(spec)
    t = check_sample_period(T0 if T is None else T)
    values = _designs(p, knots, spec, t, form, noise)
    sched = GainSchedule(
        knots=knots,
        values=values,
        coefficients=_spline(knots, values),
        T=t,
        kalman_form=form,
        out_of_range=out_of_range,
        kalman_noise=noise,
    )
    if check:
        sched = replace(sched, accuracy=_accuracy(sched, p, spec))
    return sched


# ----------------------------------------------------------------------- closed loops


def frozen_closed_loop(plant: ZOH, gains: ScheduledGains, heading_gain: float) -> Matrix:
    """Closed-loop matrix of the five-state discrete plant with the discrete LQG
    controller and heading loop frozen at one wheel speed (figure 5.3.2).

    State order: the plant's five states, then the three a-priori estimates
    x_hat[k|k-1]. The controller measures [phi_dot, phi, psi_dot] and psi and applies
    ``u = -G x_hat + K_psi (psi_c - psi)`` with ``x_hat`` the current estimate (filter
    form) or the prediction (predictor form).
    """
    Phi, Gam = plant.Phi, plant.Gamma
    S = np.zeros((_NR, _N))
    S[np.arange(_NR), _REDUCED] = 1.0  # y = S x (C_lr = I on the reduced states)
    e_psi = np.zeros((1, _N))
    e_psi[0, _PSI] = 1.0
    Pr, Gr = gains.Phi[np.ix_(_REDUCED, _REDUCED)], gains.Gamma[_REDUCED, :]
    G, H, k = gains.lqr_gain, gains.kalman_gain, float(heading_gain)
    I = np.eye(_NR)
    if gains.kalman_form == "filter":
        # x_hat[k|k] = (I - M) x_hat[k|k-1] + M S x;  u = -G x_hat[k|k] - k psi
        ux = -G @ H @ S - k * e_psi
        uh = -G @ (I - H)
        A11 = Phi + Gam @ ux
        A12 = Gam @ uh
        A21 = Pr @ H @ S + Gr @ ux
        A22 = Pr @ (I - H) + Gr @ uh
    else:
        # u = -G x_hat[k|k-1] - k psi;  x_hat+ = Phi x_hat + Gamma u + L (S x - x_hat)
        ux = -k * e_psi
        uh = -G
        A11 = Phi + Gam @ ux
        A12 = Gam @ uh
        A21 = H @ S + Gr @ ux
        A22 = Pr - H + Gr @ uh
    return np.block([[A11, A12], [A21, A22]])


def frozen_eigenvalues(
    plant: ZOH, gains: ScheduledGains, heading_gain: float
) -> NDArray[np.complex128]:
    """Closed-loop eigenvalues of :func:`frozen_closed_loop` without the turntable-rate
    mode: eta_dot drives nothing and the controller does not use it, so it contributes
    an exact z = 1 that no controller of this structure can move (4.3.2, 4.8.2.5b)."""
    A = frozen_closed_loop(plant, gains, heading_gain)
    keep = [i for i in range(A.shape[0]) if i != _ETA_DOT]
    return np.linalg.eigvals(A[np.ix_(keep, keep)]).astype(complex)


# ----------------------------------------------------------------------- controller + simulation


class ScheduledController:
    """The discrete lateral controller of figure 5.3.2 with scheduled gains and model.

    Each sample: :meth:`step` takes the measured wheel speed, [phi_dot, phi, psi_dot],
    the heading psi and the command psi_c, looks the gains and model up (``gains``),
    updates the estimate and returns the turntable motor torque. ``gains`` is any
    callable ``wheel_speed -> ScheduledGains``: a :class:`GainSchedule`, or a constant
    one (:meth:`fixed`) for a frozen-gain comparison.
    """

    def __init__(self, gains: Callable[[float], ScheduledGains], heading_gain: float) -> None:
        self.gains = gains
        self.heading_gain = float(heading_gain)
        self.x_pred = np.zeros(_NR)  # x_hat[k|k-1]
        self.x_hat = np.zeros(_NR)  # the estimate the control law used last

    @staticmethod
    def fixed(point: LateralDesignPoint) -> Callable[[float], ScheduledGains]:
        """A gains function that ignores the wheel speed: frozen at ``point``."""
        g = ScheduledGains.from_design(point)
        return lambda _w: g

    def reset(self, estimate: ArrayLike | None = None) -> None:
        self.x_pred = np.zeros(_NR) if estimate is None else np.asarray(estimate, float).copy()
        self.x_hat = self.x_pred.copy()

    def step(self, wheel_speed: float, y: ArrayLike, psi: float, psi_c: float) -> float:
        """One sample: the turntable motor torque Gamma_t to hold until the next one."""
        s = self.gains(wheel_speed)
        yy = np.asarray(y, dtype=float)
        Pr = s.Phi[np.ix_(_REDUCED, _REDUCED)]
        Gr = s.Gamma[_REDUCED, 0]
        H = s.kalman_gain
        innov = yy - self.x_pred
        if s.kalman_form == "filter":
            xh = self.x_pred + H @ innov  # measurement update, x_hat[k|k]
            u = float(-(s.lqr_gain @ xh)[0] + self.heading_gain * (psi_c - psi))
            self.x_pred = Pr @ xh + Gr * u  # time update, x_hat[k+1|k]
        else:
            xh = self.x_pred
            u = float(-(s.lqr_gain @ xh)[0] + self.heading_gain * (psi_c - psi))
            self.x_pred = Pr @ xh + Gr * u + H @ innov
        self.x_hat = xh
        return u


@dataclass(frozen=True)
class HeadingRun:
    """A discrete closed-loop run on the exact zero-order-hold linear plant."""

    time: Matrix
    wheel_speed: Matrix
    states: Matrix
    """Plant states at the samples, columns :data:`states.LATERAL_HEADING_STATES`."""
    estimates: Matrix
    """Estimates x_hat used by the control law, columns [phi_dot, phi, psi_dot]."""
    torque: Matrix
    """Turntable motor torque Gamma_t held over each sample, N m."""
    heading_command: Matrix
    diverged: bool
    """True when |phi| exceeded the run's roll limit and the run stopped."""


def simulate_heading(
    p: Parameters,
    controller: ScheduledController,
    *,
    wheel_speed: float | Callable[[float], float],
    heading_command: float | Callable[[float], float],
    duration: float,
    T: float,
    initial_state: Sequence[float] | None = None,
    roll_limit: float = 0.5,
) -> HeadingRun:
    """Run the scheduled discrete controller against the linear lateral plant.

    Each sample the plant is the exact zero-order-hold discretisation of
    :func:`unicyclist.linear.lateral_heading` at the current wheel speed (a
    linear-parameter-varying plant), the controller measures [phi_dot, phi, psi_dot],
    psi and the wheel speed perfectly (as the thesis's simulations do, 5.3) and the
    torque is held over the sample. The run stops, marked ``diverged``, if |phi|
    exceeds ``roll_limit`` rad (where the linear model is no longer meaningful).
    """
    t = check_sample_period(T)
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ScheduleError(f"duration = {duration!r} s must be finite and positive")
    steps = round(duration / t)
    Wf = wheel_speed if callable(wheel_speed) else (lambda _t, v=float(wheel_speed): v)
    Cf = heading_command if callable(heading_command) else (lambda _t, v=float(heading_command): v)
    x = np.zeros(_N) if initial_state is None else np.asarray(initial_state, float).copy()
    if x.shape != (_N,):
        raise ScheduleError(f"initial_state must have {_N} entries {states.LATERAL_HEADING_STATES}")
    controller.reset()
    cache: dict[float, ZOH] = {}
    ts, ws, xs, xh, us, cs = [], [], [], [], [], []
    diverged = False
    for k in range(steps + 1):
        tk = k * t
        W = float(Wf(tk))
        c = float(Cf(tk))
        u = controller.step(W, x[_REDUCED], float(x[_PSI]), c)
        ts.append(tk)
        ws.append(W)
        xs.append(x.copy())
        xh.append(controller.x_hat.copy())
        us.append(u)
        cs.append(c)
        if abs(x[_PHI]) > roll_limit or not np.all(np.isfinite(x)):
            diverged = True
            break
        if W not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[W] = lateral_discrete_model(p, W, t)
        d = cache[W]
        x = d.Phi @ x + d.Gamma[:, 0] * u
    return HeadingRun(
        time=np.array(ts),
        wheel_speed=np.array(ws),
        states=np.array(xs),
        estimates=np.array(xh),
        torque=np.array(us),
        heading_command=np.array(cs),
        diverged=diverged,
    )
