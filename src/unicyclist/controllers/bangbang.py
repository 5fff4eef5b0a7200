"""Pulse-width-modulated bang-bang lateral controller with online friction estimation
(thesis chapter 6).

The lateral LQG controller of chapters 4 and 5 asks for small turntable torques that
Coulomb yaw friction at the contact swallows (figure 4.8.2.5c). Chapter 6 puts an
*actuator block* between that controller and the turntable motor:

* the linear controller's motor-torque command ``Gamma_c`` is computed once per *hold
  interval* ``Delta t_c`` (``N`` samples of period ``T``) and held;
* the motor delivers the same impulse ``Gamma_c Delta t_c`` (6.4) as a pulse of fixed
  amplitude ``Gamma_f`` (well above the friction) and width
  ``Delta t_t = |Gamma_c| Delta t_c / Gamma_f``, signed by ``Gamma_c`` and quantised to the
  sample grid; the rest of the interval carries zero torque;
* while the torque is zero the yaw motion is unforced, so the yaw-rate change over that
  part measures the friction (6.3, 6.5),
  ``F = I3 (psi_dot_i - psi_dot_f) / (Delta t_c - Delta t_t)``, ``I3 = I3_W + I3_F``;
* the pulse is stretched to make up for the friction (6.5),
  ``Delta t_f = (Gamma_c + F) Delta t_c / Gamma_f``, at most the whole interval.

Units and signs (the thesis writes 6.5 loosely). ``Gamma_c``, ``Gamma_f`` are *motor*
torques; the frame feels ``n_t`` times them. The friction estimate ``F`` is a torque *at
the contact* and is kept as a non-negative *level*: the kinematic friction opposes the
yaw rate, so the plant's friction input is ``-F sign(psi_dot)`` (see
:mod:`unicyclist.sim.friction`). The compensation in motor torque is therefore
``s F / n_t`` with ``s`` the sign of the yaw rate expected over the interval, and the
estimate is ``F = -I3 (d psi_dot / dt - a_model) sign(psi_dot)`` over the zero-torque
samples, where ``a_model`` is the yaw acceleration the discrete linear model itself
predicts without torque (its viscous friction and roll coupling), so that the estimate
holds only what the model lacks (``subtract_model``; the thesis lumps it in, ``a_model =
0``). The Kalman filter's time update gets the applied torque plus the estimated friction
as ``-F sign(psi_dot) / n_t`` of motor torque (``observer_friction``): in A.14 a yaw torque
at the contact acts on the lateral states as the turntable torque does, divided by n_t.

Quantisation. A pulse can only last whole samples. With ``"nearest"`` rounding, commands
below ``Gamma_f T / (2 Delta t_c)`` give no pulse at all (a dead band in which friction
holds the robot); ``"carry"`` (the default) carries the undelivered impulse to the next
interval (error feedback), so that the delivered impulse follows the commanded one on
average and small commands come out as occasional one-sample pulses; ``"ceil"`` gives at
least one sample for any non-zero command (the largest limit cycle).

Robustness of the estimator (settings of :class:`BangBangSettings`):

* *sensor noise*: the slope is a least-squares fit over all zero-torque samples, not two
  end points, and successive estimates are smoothed (``estimator_gain``);
* *no zero-torque part* (a pulse over the whole interval, or one sample left): nothing is
  measured and the previous estimate is kept;
* *stuck intervals* (the yaw rate at or near zero, ``rate_threshold``): no slope exists.
  If the yaw rate fell below the threshold within the zero-torque part, the friction was
  at least the torque that takes the measured yaw rate down to the threshold in that
  time, and the estimate is raised to that lower bound; an interval stuck from the
  start tells nothing and keeps the estimate. No division by a zero time or rate occurs;
* *bounded*: the estimate stays in ``[0, max_estimate]`` (by default the torque the pulse
  exerts at the frame, ``n_t Gamma_f``: beyond it the pulses cannot move the robot).

The controller runs in the compiled loop of :mod:`unicyclist.sim.engine`
(:meth:`BangBangController.bind` gives a :class:`unicyclist.sim.controllers.BoundController`
whose ``step`` is a numba cfunc); :class:`BangBangReference` is a plain-Python
implementation of the same logic against which the compiled one is tested.

The limit cycle of 6.6.1 is predicted by :func:`predict_limit_cycle` and measured on a
simulated run by :func:`measure_limit_cycle`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numba as nb
import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

from unicyclist import states
from unicyclist.design.schedule import (
    ELEMENT_NAMES,
    GainSchedule,
    LateralDesignPoint,
    ScheduledGains,
    design_point,
)
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import DesignError, SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.controllers import lti_accumulate

__all__ = [
    "QUANTISATIONS",
    "STATE_NAMES",
    "BangBangController",
    "BangBangReference",
    "BangBangSettings",
    "LimitCycleMeasurement",
    "LimitCyclePrediction",
    "bang_bang_kernel",
    "bang_bang_step",
    "measure_limit_cycle",
    "predict_limit_cycle",
    "yaw_inertia",
]

Matrix = NDArray[np.float64]
Quantisation = Literal["nearest", "carry", "ceil"]
QUANTISATIONS: tuple[str, ...] = ("nearest", "carry", "ceil")

_TOL = 1e-9  # relative tolerance for "a whole number of samples"


def yaw_inertia(p: Parameters) -> float:
    """``I3 = I3_W + I3_F``: yaw inertia of wheel and frame about the vertical (6.5),
    kg m^2 (the turntable, on its bearing, does not take part when its torque is zero)."""
    return float(p.I3_W + p.I3_F)


# ----------------------------------------------------------------------- settings


@dataclass(frozen=True)
class BangBangSettings:
    """Settings of the actuator block (6.4, 6.5). Defaults are the thesis's (6.6).

    Raises :class:`unicyclist.errors.DesignError` for an invalid combination.
    """

    amplitude: float = 1.0
    """Gamma_f: fixed pulse amplitude, N m at the turntable MOTOR (x n_t at the frame).
    Must be well above the friction and below the motor's saturation torque."""
    hold_interval: float = 0.05
    """Delta t_c: interval over which the linear command is held, s; a whole multiple of
    the sample period (at least two samples, so that a zero-torque part can exist)."""
    sample_period: float = 0.01
    """T: controller sample period, s."""
    saturation: float = math.inf
    """Turntable motor saturation torque, N m; ``amplitude`` must stay below it."""
    quantisation: Quantisation = "carry"
    """How the pulse width is put on the sample grid: ``"nearest"`` rounding,
    ``"carry"`` (round and carry the impulse residual to the next interval) or
    ``"ceil"`` (at least one sample for any non-zero command)."""
    compensate: bool = True
    """Stretch the pulse by the friction estimate (6.5)."""
    estimator_gain: float = 0.5
    """Weight of each new interval's friction measurement in the running estimate,
    in (0, 1]: 1 uses the newest measurement alone (the thesis), smaller values average
    sensor noise over about 1 / gain intervals."""
    rate_threshold: float = 0.01
    """|yaw rate| below which a sample counts as stuck (no slope measured), rad/s. Set it
    well above the gyro noise: the default is about four times the rate-gyro resolution
    of chapter 2 (0.15 deg/s), so that a stuck wheel is rarely read as moving."""
    initial_estimate: float = 0.0
    """Friction estimate before the first measurement, N m at the contact."""
    max_estimate: float | None = None
    """Upper bound of the friction estimate, N m at the contact; ``None``: the torque one
    pulse exerts at the frame, n_t Gamma_f."""
    observer_friction: bool = True
    """Feed the friction estimate to the Kalman filter's time update as a known yaw
    torque (so that the estimator and the plant see the same net torque)."""
    subtract_model: bool = True
    """Measure only the friction the linear model does not already contain: subtract
    the yaw deceleration the discrete model predicts without torque (viscous friction
    f_psi and the roll coupling) from the measured slope. ``False`` lumps everything into
    the estimate, as the thesis does (figure 6.6.1j)."""

    def __post_init__(self) -> None:
        for name in ("amplitude", "hold_interval", "sample_period"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise DesignError(f"bang-bang {name} = {v!r} must be a finite number")
            if v <= 0:
                raise DesignError(f"bang-bang {name} = {v!r} must be positive")
        if isinstance(self.saturation, bool) or not isinstance(self.saturation, int | float):
            raise DesignError(f"bang-bang saturation = {self.saturation!r} must be a number")
        if not self.saturation > 0:
            raise DesignError(f"bang-bang saturation = {self.saturation!r} N m must be positive")
        if self.amplitude >= self.saturation:
            raise DesignError(
                f"bang-bang amplitude Gamma_f = {self.amplitude:g} N m is at or above the "
                f"motor saturation torque {self.saturation:g} N m; it must be below it"
            )
        ratio = self.hold_interval / self.sample_period
        n = round(ratio)
        if abs(ratio - n) > _TOL * max(1.0, ratio):
            raise DesignError(
                f"hold interval Delta t_c = {self.hold_interval:g} s is not a whole multiple "
                f"of the sample period T = {self.sample_period:g} s (ratio {ratio:.6g})"
            )
        if n < 2:
            raise DesignError(
                f"hold interval Delta t_c = {self.hold_interval:g} s must span at least two "
                f"samples of T = {self.sample_period:g} s (a pulse and a zero-torque part)"
            )
        if self.quantisation not in QUANTISATIONS:
            raise DesignError(
                f"bang-bang quantisation = {self.quantisation!r} must be one of {QUANTISATIONS}"
            )
        g = self.estimator_gain
        if isinstance(g, bool) or not isinstance(g, int | float) or not (0.0 < g <= 1.0):
            raise DesignError(f"bang-bang estimator_gain = {g!r} must be in (0, 1]")
        for name in ("rate_threshold", "initial_estimate"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise DesignError(f"bang-bang {name} = {v!r} must be a finite number")
            if v < 0:
                raise DesignError(f"bang-bang {name} = {v!r} must be zero or positive")
        m = self.max_estimate
        if m is not None and (
            isinstance(m, bool)
            or not isinstance(m, int | float)
            or not (math.isfinite(m) and m > 0)
        ):
            raise DesignError(f"bang-bang max_estimate = {m!r} N m must be positive (or None)")
        if m is not None and self.initial_estimate > m:
            raise DesignError(
                f"bang-bang initial_estimate = {self.initial_estimate:g} N m exceeds "
                f"max_estimate = {m:g} N m"
            )

    @property
    def samples_per_interval(self) -> int:
        """N = Delta t_c / T."""
        return round(self.hold_interval / self.sample_period)

    def estimate_bound(self, p: Parameters) -> float:
        """Upper bound of the friction estimate for robot ``p``, N m at the contact."""
        return float(self.max_estimate) if self.max_estimate is not None else p.n_t * self.amplitude

    def check_limit(self, limit: float) -> None:
        """A :class:`DesignError` unless the amplitude is below a motor torque ``limit``."""
        if self.amplitude >= limit:
            raise DesignError(
                f"bang-bang amplitude Gamma_f = {self.amplitude:g} N m is at or above the "
                f"turntable motor limit {limit:g} N m; it must be below it"
            )

    def with_(self, **changes: Any) -> BangBangSettings:
        d = asdict(self)
        d.update(changes)
        return BangBangSettings(**d)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# ----------------------------------------------------------------------- compiled kernel

STATE_NAMES: tuple[str, ...] = (
    "phi_dot_hat",  # a-priori estimates x_hat[k|k-1] of the reduced lateral states
    "phi_hat",
    "psi_dot_hat",
    "psi_c",  # heading command last read, rad
    "Gamma_c",  # linear controller's held motor torque command, N m
    "friction_estimate",  # kinematic friction level at the contact, N m (>= 0)
    "pulse_level",  # signed pulse amplitude of this interval, N m (motor)
    "pulse_samples",  # pulse width of this interval, samples
    "phase",  # sample index within the hold interval, 0 .. N-1
    "impulse_residual",  # carried impulse, N m s (motor)
    "seg_n",  # zero-torque segment: points seen
    "seg_m",  # moving points used in the fit
    "seg_st",  # sums over the moving points: t, w, t^2, t w
    "seg_sw",
    "seg_stt",
    "seg_stw",
    "seg_t0",  # time and yaw rate of the first point
    "seg_w0",
    "seg_t_stop",  # time of the first stuck point after motion (-1: none)
    "seg_state",  # 0 open, 1 stuck from the start, 2 stopped after motion
    "seg_sa",  # sum over the moving points of the model's unforced yaw acceleration
)
"""Names of the bang-bang controller's own states (a longitudinal compensator's, if one
is included, follow)."""
NS = len(STATE_NAMES)
_Z = {n: i for i, n in enumerate(STATE_NAMES)}
Z_XP, Z_PSIC, Z_GC, Z_F, Z_LEVEL, Z_NP, Z_PH, Z_RES = 0, 3, 4, 5, 6, 7, 8, 9
Z_SN, Z_SM, Z_ST, Z_SW, Z_STT, Z_STW, Z_T0, Z_W0, Z_TSTOP, Z_SSTATE, Z_SA = range(10, 21)

# constants layout
C_N, C_T, C_GF, C_QUANT, C_COMP, C_ALPHA, C_THR, C_FMAX, C_I3, C_NT, C_KPSI = range(11)
C_IPD, C_IPHI, C_IYAW, C_IPSI, C_IOM, C_OMOFF, C_IGT, C_SCHED, C_OBSF, C_FORM = range(11, 21)
C_NK, C_LONG, C_NU, C_LONG_NZ, C_LONG_NR, C_DRIFT = range(21, 27)
HEADER = 32
_QCODE = {"nearest": 0.0, "carry": 1.0, "ceil": 2.0}
_NE = len(ELEMENT_NAMES)
_N5 = len(states.LATERAL_HEADING_STATES)
_RED = states.index(states.LATERAL_HEADING_STATES, *states.LATERAL_REDUCED_STATES)
# positions of the reduced Phi (3x3), Gamma (3), g (3), H (3x3) in ELEMENT_NAMES
_SEL = np.array(
    [i * _N5 + j for i in _RED for j in _RED]
    + [_N5 * _N5 + i for i in _RED]
    + [_N5 * _N5 + _N5 + j for j in range(3)]
    + [_N5 * _N5 + _N5 + 3 + k for k in range(9)],
    dtype=np.int64,
)
NG = _SEL.size  # 24 numbers: Pr(9), Gr(3), g(3), H(9)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _gains(c, w, out):  # pragma: no cover - compiled
    """The 24 reduced gains at wheel speed ``w`` (fixed, or the spline schedule)."""
    if c[C_SCHED] == 0.0:
        for i in range(NG):
            out[i] = c[HEADER + i]
        return
    K = int(c[C_NK])
    o_k = HEADER
    o_c = o_k + K
    x = math.log(max(w, 1e-12))
    # clamp to the schedule's domain (the compiled loop cannot raise)
    if x < c[o_k]:
        x = c[o_k]
    if x > c[o_k + K - 1]:
        x = c[o_k + K - 1]
    i = 0
    while i < K - 2 and x >= c[o_k + i + 1]:
        i += 1
    d = x - c[o_k + i]
    nint = K - 1
    for e in range(NG):
        b = o_c + e  # coefficients stored as (4, K-1, NG)
        c0 = c[b + (0 * nint + i) * NG]
        c1 = c[b + (1 * nint + i) * NG]
        c2 = c[b + (2 * nint + i) * NG]
        c3 = c[b + (3 * nint + i) * NG]
        out[e] = ((c0 * d + c1) * d + c2) * d + c3


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sgn(v):  # pragma: no cover - compiled
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _finish_segment(z, c):  # pragma: no cover - compiled
    """Friction measurement of the zero-torque segment just ended (6.3, 6.5)."""
    I3 = c[C_I3]
    F = z[Z_F]
    m = z[Z_SM]
    bound = 0.0
    have_bound = False
    if z[Z_SSTATE] == 2.0 and z[Z_TSTOP] > z[Z_T0]:
        # the yaw rate fell from |w0| to below the threshold within the segment: at
        # least the friction that takes off |w0| - threshold in that time
        bound = I3 * max(abs(z[Z_W0]) - c[C_THR], 0.0) / (z[Z_TSTOP] - z[Z_T0])
        have_bound = True
    if m >= 2.0:
        den = m * z[Z_STT] - z[Z_ST] * z[Z_ST]
        if den > 0.0:
            slope = (m * z[Z_STW] - z[Z_ST] * z[Z_SW]) / den  # least squares d psi_dot / dt
            if c[C_DRIFT] != 0.0:
                slope -= z[Z_SA] / m  # less what the linear model expects unforced
            Fs = -I3 * slope * _sgn(z[Z_W0])  # 6.5: F = I3 (psi_dot_i - psi_dot_f) / dt
            if have_bound and Fs < bound:
                Fs = bound
            F = F + c[C_ALPHA] * (Fs - F)
    elif have_bound and F < bound:
        F = bound
    if F < 0.0:
        F = 0.0
    if F > c[C_FMAX]:
        F = c[C_FMAX]
    z[Z_F] = F


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _segment_point(z, t, w, thr, a_model):  # pragma: no cover - compiled
    """Add one zero-torque sample (time t, measured yaw rate w, model's unforced yaw
    acceleration a_model) to the segment."""
    if z[Z_SN] == 0.0:
        z[Z_T0] = t
        z[Z_W0] = w
        z[Z_SSTATE] = 1.0 if abs(w) <= thr else 0.0
    z[Z_SN] += 1.0
    if z[Z_SSTATE] != 0.0:
        return
    if abs(w) <= thr or _sgn(w) != _sgn(z[Z_W0]):
        z[Z_SSTATE] = 2.0
        z[Z_TSTOP] = t
        return
    tt = t - z[Z_T0]
    z[Z_SM] += 1.0
    z[Z_ST] += tt
    z[Z_SW] += w
    z[Z_STT] += tt * tt
    z[Z_STW] += tt * w
    z[Z_SA] += a_model


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _segment_reset(z):  # pragma: no cover - compiled
    for i in range(Z_SN, Z_SA + 1):
        z[i] = 0.0
    z[Z_TSTOP] = -1.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def bang_bang_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the bang-bang controller (layout: :meth:`BangBangController.bind`).

    Writes the turntable motor torque into ``u[c[C_IGT]]`` (and the longitudinal
    compensator's outputs, if one is packed) and advances ``z``.
    """
    N = int(c[C_N])
    T = c[C_T]
    Gf = c[C_GF]
    thr = c[C_THR]
    nt = c[C_NT]
    I3 = c[C_I3]
    for j in range(u.size):
        u[j] = 0.0
    g = np.empty(NG)
    w_speed = c[C_OMOFF]
    if c[C_IOM] >= 0.0:
        w_speed += y[int(c[C_IOM])]
    _gains(c, w_speed, g)
    yr0 = y[int(c[C_IPD])]
    yr1 = y[int(c[C_IPHI])]
    yr2 = y[int(c[C_IYAW])]
    psi = y[int(c[C_IPSI])]
    psi_c = r[0] if r.size > 0 else 0.0
    # ---- Kalman filter measurement update (filter form) or prediction (predictor form)
    xp = np.empty(3)
    xh = np.empty(3)
    inn = np.empty(3)
    for i in range(3):
        xp[i] = z[Z_XP + i]
    inn[0] = yr0 - xp[0]
    inn[1] = yr1 - xp[1]
    inn[2] = yr2 - xp[2]
    for i in range(3):
        s = xp[i]
        if c[C_FORM] == 0.0:
            for j in range(3):
                s += g[15 + 3 * i + j] * inn[j]  # x_hat[k|k] = x_hat[k|k-1] + M (y - x_hat)
        xh[i] = s
    # ---- friction measurement over the zero-torque part of the interval
    # the yaw acceleration the discrete model predicts without torque (row psi_dot)
    am = (g[6] * xh[0] + g[7] * xh[1] + g[8] * xh[2] - xh[2]) / T
    ph = int(z[Z_PH])
    npulse = int(z[Z_NP])
    if ph == 0:
        if z[Z_SN] > 0.0:
            _segment_point(z, t, yr2, thr, am)  # the end point of the last interval's segment
            _finish_segment(z, c)
        _segment_reset(z)
    elif ph >= npulse:
        _segment_point(z, t, yr2, thr, am)
    # ---- a new hold interval: linear command, compensation, pulse width (6.4, 6.5)
    if ph == 0:
        gc = -(g[12] * xh[0] + g[13] * xh[1] + g[14] * xh[2]) + c[C_KPSI] * (psi_c - psi)
        Dtc = N * T
        comp = 0.0
        if c[C_COMP] != 0.0:
            pred = xh[2] + nt / I3 * gc * Dtc  # frictionless yaw rate expected
            s = _sgn(pred) if abs(pred) > thr else _sgn(gc)
            comp = s * z[Z_F] / nt  # contact friction as motor torque
        imp = (gc + comp) * Dtc  # 6.4: I_m = Gamma_c Delta t_c; 6.5: (Gamma_c + F) Delta t_c
        q = c[C_QUANT]
        if q == 1.0:
            imp += z[Z_RES]
        width = abs(imp) / (Gf * T)  # Delta t_t / T
        if q == 2.0:
            n = math.ceil(width - 1e-9) if width > 1e-9 else 0
        else:
            n = math.floor(width + 0.5)
        if n > N:
            n = N  # saturates at the full interval
        lev = _sgn(imp) * Gf
        res = 0.0
        if q == 1.0:
            res = imp - lev * n * T
            lim = 0.5 * Gf * T
            if res > lim:
                res = lim
            elif res < -lim:
                res = -lim
        z[Z_GC] = gc
        z[Z_LEVEL] = lev
        z[Z_NP] = n
        z[Z_RES] = res
        npulse = n
        if n == 0:
            _segment_point(z, t, yr2, thr, am)  # the whole interval is unforced
    z[Z_PSIC] = psi_c
    ut = z[Z_LEVEL] if ph < npulse else 0.0
    u[int(c[C_IGT])] = ut
    # ---- Kalman filter time update with the torque actually applied
    um = ut
    if c[C_OBSF] != 0.0 and abs(xh[2]) > thr:
        um -= _sgn(xh[2]) * z[Z_F] / nt  # friction -F sign(psi_dot), as motor torque
    for i in range(3):
        s = g[9 + i] * um
        for j in range(3):
            s += g[3 * i + j] * xh[j]
        if c[C_FORM] != 0.0:
            for j in range(3):
                s += g[15 + 3 * i + j] * inn[j]  # predictor form: + L (y - x_hat[k|k-1])
        z[Z_XP + i] = s
    z[Z_PH] = (ph + 1) % N
    # ---- the longitudinal compensator packed behind, if any
    ol = int(c[C_LONG])
    if ol >= 0:
        nz = int(c[C_LONG_NZ])
        nr = int(c[C_LONG_NR])
        nv = int(c[ol + 1])
        lti_accumulate(z[NS : NS + nz], np.empty(nv), np.empty(nz), y, r[1 : 1 + nr], c[ol:], u)


_V = types.float64[::1]
CONTROLLER_SIG = types.void(types.float64, _V, _V, _V, _V, _V)
"""``step(t, z, y, r, c, u)``: the controller signature of :mod:`unicyclist.sim.engine`
(spelt out here so that the design layer does not import the simulator)."""


@nb.cfunc(CONTROLLER_SIG, cache=True)
def bang_bang_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The controller step for the sampled-data engine (signature ``CONTROLLER_SIG``)."""
    bang_bang_kernel(t, z, y, r, c, u)


# ----------------------------------------------------------------------- controller


def _gain_vector(g: ScheduledGains) -> Matrix:
    Pr = g.Phi[np.ix_(_RED, _RED)]
    Gr = g.Gamma[_RED, 0]
    return np.concatenate([Pr.ravel(), Gr, g.lqr_gain.ravel(), g.kalman_gain.ravel()])


@dataclass(frozen=True)
class BangBangController:
    """The bang-bang actuator block wrapped around a discrete lateral LQG controller.

    Use :meth:`fixed` (gains frozen at one wheel speed) or :meth:`scheduled` (gains from
    a :class:`unicyclist.design.schedule.GainSchedule` at the measured wheel speed).
    ``longitudinal`` optionally packs a wheel controller
    (:class:`unicyclist.sim.controllers.LinearController`) into the same step function,
    for plants that need one.
    """

    params: Parameters
    settings: BangBangSettings
    heading_gain: float
    """K_psi, N m per rad on psi_c - psi (4.8.2)."""
    gains: ScheduledGains | None = None
    """Fixed gains, or None with ``schedule``."""
    schedule: GainSchedule | None = None
    longitudinal: Any = None
    name: str = "bang_bang"
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.gains is None) == (self.schedule is None):
            raise DesignError("bang-bang controller needs exactly one of gains or schedule")
        T = self.schedule.T if self.schedule is not None else None
        if T is not None and abs(T - self.settings.sample_period) > 1e-12:
            raise DesignError(
                f"gain schedule sample period {T:g} s differs from the bang-bang sample "
                f"period {self.settings.sample_period:g} s"
            )
        if self.kalman_form not in ("filter", "predictor"):
            raise DesignError(f"unknown Kalman form {self.kalman_form!r}")

    # ---------------------------------------------------------------- constructors
    @classmethod
    def fixed(
        cls,
        params: Parameters,
        spec: DesignSpec,
        settings: BangBangSettings | None = None,
        *,
        wheel_speed: float | None = None,
        longitudinal: Any = None,
    ) -> BangBangController:
        """Discrete LQG gains frozen at ``wheel_speed`` (default the spec's, 4.7)."""
        settings = settings or BangBangSettings(sample_period=spec.sample_period)
        W = spec.lateral.wheel_speed if wheel_speed is None else float(wheel_speed)
        point: LateralDesignPoint = design_point(params, W, spec, T=settings.sample_period)
        return cls(
            params=params,
            settings=settings,
            heading_gain=spec.lateral.heading_gain,
            gains=ScheduledGains.from_design(point),
            longitudinal=longitudinal,
            metadata={"gains": "fixed", "design_wheel_speed": W},
        )

    @classmethod
    def scheduled(
        cls,
        params: Parameters,
        spec: DesignSpec,
        schedule: GainSchedule,
        settings: BangBangSettings | None = None,
        *,
        longitudinal: Any = None,
    ) -> BangBangController:
        """Gains and model scheduled on the measured wheel speed (chapter 5); outside the
        schedule's domain the compiled step holds the end values."""
        settings = settings or BangBangSettings(sample_period=schedule.T)
        return cls(
            params=params,
            settings=settings,
            heading_gain=spec.lateral.heading_gain,
            schedule=schedule,
            longitudinal=longitudinal,
            metadata={"gains": "scheduled", "domain": list(schedule.domain)},
        )

    # ---------------------------------------------------------------- binding
    @property
    def kalman_form(self) -> str:
        if self.schedule is not None:
            return self.schedule.kalman_form
        assert self.gains is not None
        return self.gains.kalman_form

    def constants(self, plant: Any) -> Matrix:
        """The constant vector of the compiled step for ``plant`` (a sim Plant)."""
        s = self.settings
        names = tuple(plant.state_names)
        for need in ("phi_dot", "phi", "psi_dot", "psi"):
            if need not in names:
                raise SimulationError(
                    f"bang-bang controller measures {need!r}, which the {plant.kind} plant "
                    f"does not have (states: {', '.join(names)})"
                )
        if "Gamma_t" not in plant.input_names:
            raise SimulationError(f"the {plant.kind} plant has no Gamma_t input to drive")
        h = np.zeros(HEADER)
        h[C_N] = s.samples_per_interval
        h[C_T] = s.sample_period
        h[C_GF] = s.amplitude
        h[C_QUANT] = _QCODE[s.quantisation]
        h[C_COMP] = 1.0 if s.compensate else 0.0
        h[C_ALPHA] = s.estimator_gain
        h[C_THR] = s.rate_threshold
        h[C_FMAX] = s.estimate_bound(self.params)
        h[C_I3] = yaw_inertia(self.params)
        h[C_NT] = self.params.n_t
        h[C_KPSI] = self.heading_gain
        h[C_IPD] = names.index("phi_dot")
        h[C_IPHI] = names.index("phi")
        h[C_IYAW] = names.index("psi_dot")
        h[C_IPSI] = names.index("psi")
        h[C_IOM] = names.index("Omega") if "Omega" in names else -1
        # linear plants carry Omega as a perturbation from their operating wheel speed
        h[C_OMOFF] = plant.wheel_speed if (plant.kind == "linear" or "Omega" not in names) else 0.0
        h[C_IGT] = plant.input_names.index("Gamma_t")
        h[C_OBSF] = 1.0 if s.observer_friction else 0.0
        h[C_DRIFT] = 1.0 if s.subtract_model else 0.0
        h[C_FORM] = 0.0 if self.kalman_form == "filter" else 1.0
        h[C_NU] = len(plant.input_names)
        if self.schedule is not None:
            h[C_SCHED] = 1.0
            h[C_NK] = self.schedule.knots.size
            coef = np.ascontiguousarray(self.schedule.coefficients[:, :, _SEL])
            body = np.concatenate([np.log(self.schedule.knots), coef.ravel()])
        else:
            assert self.gains is not None
            body = _gain_vector(self.gains)
        parts = [h, body]
        h[C_LONG] = -1.0
        if self.longitudinal is not None:
            bl = self.longitudinal.bind(plant)
            if any(o != "Gamma_w" for o in self.longitudinal.output_names):
                raise SimulationError("the packed longitudinal controller may drive Gamma_w only")
            h[C_LONG] = HEADER + body.size
            h[C_LONG_NZ] = bl.initial_state.size
            h[C_LONG_NR] = len(bl.reference_names)
            parts.append(bl.constants)
        return np.ascontiguousarray(np.concatenate(parts), dtype=float)

    def initial_state(self) -> Matrix:
        z = np.zeros(NS)
        z[Z_F] = self.settings.initial_estimate
        z[Z_TSTOP] = -1.0
        return z

    def bind(self, plant: Any) -> Any:
        """A :class:`unicyclist.sim.controllers.BoundController` for ``plant``."""
        from unicyclist.sim.controllers import BoundController, pack_behind

        c = self.constants(plant)
        z0, snames, refs = pack_behind(
            self.longitudinal, plant, self.initial_state(), STATE_NAMES, ("psi_c",)
        )
        return BoundController(
            name=self.name,
            step=bang_bang_step,
            constants=c,
            initial_state=z0,
            state_names=snames,
            reference_names=refs,
            description=self.to_dict(),
        )

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "name": self.name,
            "type": "pulse-width-modulated bang-bang with friction estimation (chapter 6)",
            "settings": self.settings.to_dict(),
            "heading_gain": self.heading_gain,
            "yaw_inertia": yaw_inertia(self.params),
            "estimate_bound": self.settings.estimate_bound(self.params),
            "kalman_form": self.kalman_form,
            **self.metadata,
        }
        if self.gains is not None:
            d["lqr_gain"] = self.gains.lqr_gain.tolist()
            d["kalman_gain"] = self.gains.kalman_gain.tolist()
        if self.longitudinal is not None:
            d["longitudinal"] = self.longitudinal.to_dict()
        return d


# ----------------------------------------------------------------------- reference


class BangBangReference:
    """Plain-Python implementation of the bang-bang logic (fixed or scheduled gains),
    written for reading and for checking the compiled step; no longitudinal part.

    :meth:`step` takes one sample's measurements and returns the turntable motor torque.
    """

    def __init__(self, controller: BangBangController) -> None:
        self.ctrl = controller
        s = controller.settings
        self.N = s.samples_per_interval
        self.T = s.sample_period
        self.I3 = yaw_inertia(controller.params)
        self.nt = controller.params.n_t
        self.Fmax = s.estimate_bound(controller.params)
        self.x_pred = np.zeros(3)
        self.friction = s.initial_estimate
        self.gamma_c = 0.0
        self.level = 0.0
        self.width = 0
        self.phase = 0
        self.residual = 0.0
        self.segment: list[tuple[float, float, float]] = []

    def _gains(self, wheel_speed: float) -> ScheduledGains:
        if self.ctrl.gains is not None:
            return self.ctrl.gains
        sch = self.ctrl.schedule
        assert sch is not None
        lo, hi = sch.domain
        return sch(min(max(wheel_speed, lo), hi))

    def _measure(self) -> None:
        """Friction from the finished zero-torque segment (6.5)."""
        s = self.ctrl.settings
        pts = self.segment
        if not pts:
            return
        t0, w0, _ = pts[0]
        if abs(w0) <= s.rate_threshold:
            return  # stuck from the start: nothing learnt
        moving = []
        t_stop = None
        for t, w, a in pts:
            if abs(w) <= s.rate_threshold or np.sign(w) != np.sign(w0):
                t_stop = t
                break
            moving.append((t - t0, w, a))
        bound = None
        if t_stop is not None and t_stop > t0:
            bound = self.I3 * max(abs(w0) - s.rate_threshold, 0.0) / (t_stop - t0)
        F = self.friction
        if len(moving) >= 2:
            tt = np.array([m[0] for m in moving])
            ww = np.array([m[1] for m in moving])
            slope = float(np.polyfit(tt, ww, 1)[0])
            if s.subtract_model:
                slope -= float(np.mean([m[2] for m in moving]))
            Fs = -self.I3 * slope * float(np.sign(w0))
            if bound is not None:
                Fs = max(Fs, bound)
            F = F + s.estimator_gain * (Fs - F)
        elif bound is not None:
            F = max(F, bound)
        self.friction = min(max(F, 0.0), self.Fmax)

    def step(self, t: float, y: dict[str, float], psi_c: float) -> float:
        """One sample; ``y`` maps phi_dot, phi, psi_dot, psi and Omega (total wheel
        speed, optional) to their measured values."""
        s = self.ctrl.settings
        g = self._gains(y.get("Omega", self.ctrl.metadata.get("design_wheel_speed", 0.0)))
        Pr = g.Phi[np.ix_(_RED, _RED)]
        Gr = g.Gamma[_RED, 0]
        yr = np.array([y["phi_dot"], y["phi"], y["psi_dot"]])
        innov = yr - self.x_pred
        xh = self.x_pred + g.kalman_gain @ innov if g.kalman_form == "filter" else self.x_pred
        w = y["psi_dot"]
        am = float((Pr[2] @ xh - xh[2]) / self.T)  # model's unforced yaw acceleration
        if self.phase == 0:
            if self.segment:
                self.segment.append((t, w, am))
                self._measure()
            self.segment = []
        elif self.phase >= self.width:
            self.segment.append((t, w, am))
        if self.phase == 0:
            gc = float(-(g.lqr_gain @ xh)[0] + self.ctrl.heading_gain * (psi_c - y["psi"]))
            dtc = self.N * self.T
            comp = 0.0
            if s.compensate:
                pred = xh[2] + self.nt / self.I3 * gc * dtc
                sg = np.sign(pred) if abs(pred) > s.rate_threshold else np.sign(gc)
                comp = float(sg) * self.friction / self.nt
            imp = (gc + comp) * dtc
            if s.quantisation == "carry":
                imp += self.residual
            width = abs(imp) / (s.amplitude * self.T)
            if s.quantisation == "ceil":
                n = math.ceil(width - 1e-9) if width > 1e-9 else 0
            else:
                n = math.floor(width + 0.5)
            n = min(n, self.N)
            lev = float(np.sign(imp)) * s.amplitude
            self.residual = 0.0
            if s.quantisation == "carry":
                lim = 0.5 * s.amplitude * self.T
                self.residual = min(max(imp - lev * n * self.T, -lim), lim)
            self.gamma_c, self.level, self.width = gc, lev, n
            if n == 0:
                self.segment.append((t, w, am))
        u = self.level if self.phase < self.width else 0.0
        um = u
        if s.observer_friction and abs(xh[2]) > s.rate_threshold:
            um -= float(np.sign(xh[2])) * self.friction / self.nt
        xp = Pr @ xh + Gr * um
        if g.kalman_form != "filter":
            xp = xp + g.kalman_gain @ innov
        self.x_pred = xp
        self.phase = (self.phase + 1) % self.N
        return u


# ----------------------------------------------------------------------- limit cycle


@dataclass(frozen=True)
class LimitCyclePrediction:
    """The limit cycle of 6.6.1 from the impulse balance of one hold interval.

    A pulse of ``width`` s and amplitude n_t Gamma_f at the frame reverses the yaw rate
    each interval; friction F (contact) decelerates it in between. With the yaw rate
    alternating between +-a just after a pulse and +-b just before the next one,
    6.6.1.1 with psi_dot_2 = -psi_dot_1 gives ``a + b = n_t Gamma_f width / I3`` and
    ``a - b = F (Delta t_c - width) / I3``.
    """

    frequency_thesis: float
    """1 / Delta t_c, Hz (6.6.1; the pattern of pulses repeats each interval)."""
    frequency_alternating: float
    """1 / (2 Delta t_c), Hz: the period of a cycle whose pulses alternate in sign."""
    width: float
    """Pulse width assumed, s (one sample: the smallest pulse there is)."""
    rate_before_pulse: float
    """|psi_dot_1| = b of 6.6.1.1, rad/s (the thesis's psi_dot_1c)."""
    rate_after_pulse: float
    """a, rad/s."""
    heading_amplitude: float
    """Half the peak-to-peak heading swing, rad: (a + b) Delta t_c / 4 less the part of
    the interval under the pulse."""
    slides: bool
    """False when friction stops the yaw motion before the next pulse (b <= 0): the
    alternating cycle does not exist and the robot sticks between pulses."""


def predict_limit_cycle(
    p: Parameters, settings: BangBangSettings, friction: float, *, width: float | None = None
) -> LimitCyclePrediction:
    """Predicted limit cycle for robot ``p`` under kinematic friction ``friction`` (N m
    at the contact) with pulses of ``width`` s (default: one sample)."""
    if not (math.isfinite(friction) and friction >= 0):
        raise DesignError(f"friction = {friction!r} N m must be finite and >= 0")
    I3 = yaw_inertia(p)
    dtc = settings.hold_interval
    tau = settings.sample_period if width is None else float(width)
    if not 0 < tau <= dtc:
        raise DesignError(f"pulse width = {tau!r} s must be in (0, Delta t_c = {dtc:g}] s")
    A = p.n_t * settings.amplitude  # torque at the frame
    jump = A * tau / I3  # 6.6.1.1: Gamma_t Delta t_t = I3 (a + b) ...
    drop = friction * (dtc - tau) / I3  # ... and F (Delta t_c - Delta t_t) = I3 (a - b)
    a = 0.5 * (jump + drop)
    b = 0.5 * (jump - drop)
    # heading over one interval: linear decay from a to b after the pulse
    swing = 0.5 * (a + b) * (dtc - tau)
    return LimitCyclePrediction(
        frequency_thesis=1.0 / dtc,
        frequency_alternating=0.5 / dtc,
        width=tau,
        rate_before_pulse=b,
        rate_after_pulse=a,
        heading_amplitude=0.5 * swing,
        slides=b > 0,
    )


@dataclass(frozen=True)
class LimitCycleMeasurement:
    """A limit cycle measured on the tail of a simulated run."""

    frequency: float
    """Dominant frequency of the yaw rate, Hz (largest FFT peak)."""
    heading_amplitude: float
    """Half the peak-to-peak heading swing about its mean, rad."""
    rate_amplitude: float
    """Largest |yaw rate|, rad/s."""
    rate_before_pulse: float
    """Median |yaw rate| at the sample instants where a pulse starts, rad/s."""
    pulse_fraction: float
    """Fraction of hold intervals with a pulse."""
    typical_width: float
    """Median width of the pulses, s."""
    heading_mean: float
    """Mean heading over the window, rad."""


def measure_limit_cycle(
    time: ArrayLike,
    psi: ArrayLike,
    psi_dot: ArrayLike,
    torque: ArrayLike,
    settings: BangBangSettings,
    *,
    window: float,
) -> LimitCycleMeasurement:
    """Measure the limit cycle over the last ``window`` seconds of a run."""
    t = np.asarray(time, float)
    x = np.asarray(psi, float)
    w = np.asarray(psi_dot, float)
    u = np.asarray(torque, float)
    sel = t >= t[-1] - window
    if sel.sum() < 4:
        raise SimulationError(f"limit-cycle window {window:g} s holds fewer than 4 samples")
    T = settings.sample_period
    ts, xs, ws, us = t[sel], x[sel], w[sel], u[sel]
    ww = ws - ws.mean()
    spec = np.abs(np.fft.rfft(ww * np.hanning(ww.size)))
    freqs = np.fft.rfftfreq(ww.size, T)
    spec[0] = 0.0
    f = 0.0
    if spec.max() > 0:
        i = int(np.argmax(spec))
        f = float(freqs[i])
        if 0 < i < spec.size - 1 and spec[i - 1] > 0 and spec[i + 1] > 0:
            # parabolic interpolation of the log spectrum around its peak
            a, b, c = np.log(spec[i - 1 : i + 2])
            den = a - 2 * b + c
            if den < 0:
                f += 0.5 * (a - c) / den * float(freqs[1] - freqs[0])
    N = settings.samples_per_interval
    k = np.rint(ts / T).astype(int)
    starts = k % N == 0
    starts[-1] = False  # the last row ends the run: no interval starts there
    on = np.abs(us) > 1e-12
    n_int = max(int(starts.sum()), 1)
    pulse_starts = starts & on
    widths = []
    for i0 in np.flatnonzero(pulse_starts):
        j = int(i0)
        while j < on.size and on[j] and (j == i0 or k[j] % N != 0):
            j += 1
        widths.append((j - int(i0)) * T)
    return LimitCycleMeasurement(
        frequency=f,
        heading_amplitude=0.5 * float(xs.max() - xs.min()),
        rate_amplitude=float(np.max(np.abs(ws))),
        rate_before_pulse=float(np.median(np.abs(ws[pulse_starts]))) if widths else 0.0,
        pulse_fraction=float(pulse_starts.sum()) / n_int,
        typical_width=float(np.median(widths)) if widths else 0.0,
        heading_mean=float(xs.mean()),
    )
