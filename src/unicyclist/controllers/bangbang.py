"""The pulse-width-modulated bang-bang lateral controller with online friction
estimation (thesis chapter 6): the compiled step and its binding to a plant.

The actuator block and the estimator are described with their settings in
:mod:`unicyclist.design.bangbang`. Each sample the step

1. reads the measurements and looks the reduced gains up
   (:func:`unicyclist.controllers.lateral.read_lateral`, :func:`~.lateral.gains_at`);
2. corrects the Kalman estimate (:func:`~.lateral.kalman_correct`);
3. adds the sample to the current zero-torque segment, and at the start of a hold
   interval finishes the segment's friction measurement (6.3, 6.5), computes the linear
   command (:func:`~.lateral.lqg_command`), the friction compensation and the pulse
   width on the sample grid (6.4, 6.5): fixed amplitude (thesis mode) or amplitude and
   width together (settle mode, :mod:`unicyclist.design.bangbang`);
4. applies the pulse level or zero and predicts the estimate with the torque applied,
   plus the estimated friction as motor torque (:func:`~.lateral.kalman_predict`);
5. runs the longitudinal compensator packed behind, if any.

Constant vector: :data:`CONSTANTS`, the shared lateral header
(:data:`unicyclist.controllers.header.LATERAL_CONSTANTS`) extended with the bang-bang
settings (offsets ``C_*``: samples per hold interval, sample period, pulse amplitude,
quantisation, compensation, estimator gain and bound, rate threshold, yaw inertia, gear
ratio, friction fed to the observer, model drift, mode, breakaway margin, motor lag);
then the gains and the packed longitudinal constants as in
:mod:`unicyclist.controllers.lateral`. State: :data:`STATE` (offsets ``Z_*``, names
:data:`STATE_NAMES`), then the longitudinal compensator's. The tables are in
``docs/layouts.md``.

:class:`unicyclist.controllers.reference.BangBangReference` is the plain-Python version
of the same logic against which this step is tested.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.header import (
    C_IGT,
    C_IPSI,
    G_PHI,
    LATERAL_CONSTANTS,
    LATERAL_STATE,
    NG,
    Z_GC,
    Z_PSIC,
    Z_XP,
)
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.controllers.lateral import (
    LateralBinding,
    fixed_point,
    gains_at,
    kalman_correct,
    kalman_predict,
    longitudinal_behind,
    lqg_command,
    measured_wheel_speed,
    read_lateral,
)
from unicyclist.controllers.lti import LinearController
from unicyclist.design.bangbang import BangBangSettings, yaw_inertia
from unicyclist.design.schedule import (
    GainSchedule,
    ScheduledGains,
)
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import ControllerError
from unicyclist.layout import Field
from unicyclist.params import Parameters

__all__ = [
    "BREAKAWAY_RISE",
    "CONSTANTS",
    "STATE",
    "STATE_NAMES",
    "BangBangController",
    "bang_bang_kernel",
    "bang_bang_step",
]

Matrix = NDArray[np.float64]


CONSTANTS = LATERAL_CONSTANTS.extend(
    "bang_bang_constants",
    [
        Field("N", unit="-", doc="samples per hold interval N"),
        Field("T", unit="s", doc="sample period T"),
        Field("GF", unit="N m", doc="pulse amplitude Gamma_f (motor)"),
        Field("QUANT", unit="-", doc="pulse width quantisation: 0 nearest, 1 carry, 2 ceil"),
        Field("COMP", unit="-", doc="1: friction compensation on"),
        Field("ALPHA", doc="friction estimator gain per segment"),
        Field("THR", unit="rad/s", doc="yaw rate threshold of 'at rest'"),
        Field("FMAX", unit="N m", doc="bound of the friction estimate (at the contact)"),
        Field("I3", unit="kg m^2", doc="yaw inertia"),
        Field("NT", doc="turntable gear ratio n_t"),
        Field("OBSF", unit="-", doc="1: the estimated friction is fed to the observer"),
        Field("DRIFT", unit="-", doc="1: the model's unforced yaw deceleration is subtracted"),
        Field("MODE", unit="-", doc="0: thesis mode (fixed amplitude); 1: settle mode"),
        Field("AMIN", doc="breakaway margin: smallest amplitude / estimated friction"),
        Field("LAG", unit="s", doc="turntable motor time constant"),
        Field("LAGA", doc="its decay per sample, exp(-T / lag)"),
    ],
)
"""The bang-bang controller's constant header: the shared lateral header, then its own
settings; the gains follow at ``GAINS``."""
C_N = CONSTANTS.at("N")
C_T = CONSTANTS.at("T")
C_GF = CONSTANTS.at("GF")
C_QUANT = CONSTANTS.at("QUANT")
C_COMP = CONSTANTS.at("COMP")
C_ALPHA = CONSTANTS.at("ALPHA")
C_THR = CONSTANTS.at("THR")
C_FMAX = CONSTANTS.at("FMAX")
C_I3 = CONSTANTS.at("I3")
C_NT = CONSTANTS.at("NT")
C_OBSF = CONSTANTS.at("OBSF")
C_DRIFT = CONSTANTS.at("DRIFT")
C_MODE = CONSTANTS.at("MODE")
C_AMIN = CONSTANTS.at("AMIN")
C_LAG = CONSTANTS.at("LAG")
C_LAGA = CONSTANTS.at("LAGA")

STATE = LATERAL_STATE.extend(
    "bang_bang_state",
    [
        Field("friction_estimate", unit="N m", doc="kinematic friction at the contact (>= 0)"),
        Field("pulse_level", unit="N m", doc="signed pulse amplitude of this interval (motor)"),
        Field("pulse_samples", unit="-", doc="pulse width of this interval, samples"),
        Field("phase", unit="-", doc="sample index within the hold interval, 0 .. N-1"),
        Field("impulse_residual", unit="N m s", doc="carried impulse (motor)"),
        Field("seg_n", unit="-", doc="zero-torque segment: points seen"),
        Field("seg_m", unit="-", doc="moving points used in the fit"),
        Field("seg_st", unit="s", doc="sum over the moving points of t"),
        Field("seg_sw", unit="rad/s", doc="... of the yaw rate w"),
        Field("seg_stt", unit="s^2", doc="... of t^2"),
        Field("seg_stw", unit="rad", doc="... of t w"),
        Field("seg_t0", unit="s", doc="time of the segment's first point"),
        Field("seg_w0", unit="rad/s", doc="yaw rate of its first point"),
        Field("seg_t_stop", unit="s", doc="time of the first stuck point after motion (-1: none)"),
        Field("seg_state", unit="-", doc="0 open, 1 stuck from the start, 2 stopped after motion"),
        Field(
            "seg_sa",
            unit="rad/s^2",
            doc="sum over the moving points of the model's unforced yaw acceleration",
        ),
        Field("lag_torque", unit="N m", doc="settle mode: turntable torque after the motor lag"),
        Field(
            "lag_impulse",
            unit="N m s",
            doc="settle mode: its integral since the segment's first point",
        ),
        Field(
            "breakaway_level",
            unit="N m",
            doc="settle mode: amplitude floor learnt from pulses that left the wheel stuck",
        ),
        Field("from_rest", unit="-", doc="1 when this interval's pulse started at rest"),
    ],
)
"""The bang-bang controller's own states (a longitudinal compensator's, if one is
included, follow)."""
STATE_NAMES: tuple[str, ...] = STATE.names
NS = STATE.size
Z_F = STATE.at("friction_estimate")
Z_LEVEL = STATE.at("pulse_level")
Z_NP = STATE.at("pulse_samples")
Z_PH = STATE.at("phase")
Z_RES = STATE.at("impulse_residual")
Z_SN = STATE.at("seg_n")
Z_SM = STATE.at("seg_m")
Z_ST = STATE.at("seg_st")
Z_SW = STATE.at("seg_sw")
Z_STT = STATE.at("seg_stt")
Z_STW = STATE.at("seg_stw")
Z_T0 = STATE.at("seg_t0")
Z_W0 = STATE.at("seg_w0")
Z_TSTOP = STATE.at("seg_t_stop")
Z_SSTATE = STATE.at("seg_state")
Z_SA = STATE.at("seg_sa")
Z_UL = STATE.at("lag_torque")
Z_UIMP = STATE.at("lag_impulse")
Z_BRK = STATE.at("breakaway_level")
Z_REST = STATE.at("from_rest")

BREAKAWAY_RISE = 1.5
"""Settle mode: a pulse from rest that left the wheel stuck shows that the stiction
exceeds its amplitude; the smallest amplitude tried from then on is this many times that
pulse's (half as strong again: breakaway friction is about 1.5 times the kinematic level,
thesis 6.6). A pulse that broke the wheel away halves the floor."""
_QCODE = {"nearest": 0.0, "carry": 1.0, "ceil": 2.0}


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
def _segment_point(z, t, w, thr, a_model, c):  # pragma: no cover - compiled
    """Add one zero-torque sample (time t, measured yaw rate w, model's unforced yaw
    acceleration a_model) to the segment. With a motor lag (settle mode) the yaw rate
    fitted is w less what the lagged torque added since the segment's first point."""
    if z[Z_SN] == 0.0:
        z[Z_T0] = t
        z[Z_W0] = w
        z[Z_SSTATE] = 1.0 if abs(w) <= thr else 0.0
        z[Z_UIMP] = 0.0
    z[Z_SN] += 1.0
    wf = w
    if c[C_MODE] != 0.0:
        wf = w - c[C_NT] / c[C_I3] * z[Z_UIMP]
    if z[Z_SSTATE] != 0.0:
        return
    if abs(w) <= thr or _sgn(w) != _sgn(z[Z_W0]):
        z[Z_SSTATE] = 2.0
        z[Z_TSTOP] = t
        return
    tt = t - z[Z_T0]
    z[Z_SM] += 1.0
    z[Z_ST] += tt
    z[Z_SW] += wf
    z[Z_STT] += tt * tt
    z[Z_STW] += tt * wf
    z[Z_SA] += a_model


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _segment_reset(z):  # pragma: no cover - compiled
    for i in range(Z_SN, Z_SA + 1):
        z[i] = 0.0
    z[Z_TSTOP] = -1.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _store_pulse(z, lev, n, res, lim):  # pragma: no cover - compiled
    """Pulse level and width into ``z``, with the impulse residual carried to the next
    interval clipped to half a sample at the pulse level (``lim``)."""
    if res > lim:
        res = lim
    elif res < -lim:
        res = -lim
    z[Z_LEVEL] = lev
    z[Z_NP] = n
    z[Z_RES] = res


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _thesis_pulse(z, imp, N, T, Gf, q):  # pragma: no cover - compiled
    """Fixed amplitude ``Gf``, width on the sample grid (6.4): pulse level, width and
    carried impulse residual into ``z``."""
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
    res = imp - lev * n * T if q == 1.0 else 0.0
    _store_pulse(z, lev, n, res, 0.5 * Gf * T)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _settle_pulse(z, imp, N, T, Gf, amin):  # pragma: no cover - compiled
    """Amplitude and width modulated together: the impulse ``imp`` (residual included)
    in the fewest whole samples at an amplitude of at most ``Gf``, the amplitude set so
    that the impulse is delivered exactly, but never below ``amin`` (the smallest
    amplitude that breaks the estimated stiction). An impulse too small for one sample
    at ``amin`` is rounded on the grid of ``amin`` pulses and the rest carried."""
    if amin > Gf:
        amin = Gf
    mag = abs(imp)
    n = math.ceil(mag / (Gf * T))  # whole samples at most Gf
    if n > N:
        n = N
    amp = Gf
    if n > 0:
        amp = mag / (n * T)
        if amp > Gf:
            amp = Gf  # saturated over the whole interval
    if amp < amin:
        amp = amin
        n = math.floor(mag / (amin * T) + 0.5)
    lev = _sgn(imp) * amp
    _store_pulse(z, lev, n, imp - lev * n * T, 0.5 * amp * T)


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
    yr = np.empty(3)
    w_speed = measured_wheel_speed(c, y)
    read_lateral(c, y, yr)
    psi = y[int(c[C_IPSI])]
    psi_c = r[0] if r.size > 0 else 0.0
    gains_at(c, w_speed, g)
    yr2 = yr[2]
    # ---- Kalman filter measurement update (filter form) or prediction (predictor form)
    xh = np.empty(3)
    inn = np.empty(3)
    xp = z[Z_XP : Z_XP + 3]
    kalman_correct(c, g, xp, yr, inn, xh)
    # ---- friction measurement over the zero-torque part of the interval
    # the yaw acceleration the discrete model predicts without torque (row psi_dot)
    am = (g[G_PHI + 6] * xh[0] + g[G_PHI + 7] * xh[1] + g[G_PHI + 8] * xh[2] - xh[2]) / T
    ph = int(z[Z_PH])
    npulse = int(z[Z_NP])
    # the time of a segment point: absolute (thesis), or counted in samples from the
    # segment's first point (settle mode), so that no rounding of a large t enters the fit
    ts = z[Z_SN] * T if c[C_MODE] != 0.0 else t
    if ph == 0:
        if z[Z_SN] > 0.0:
            _segment_point(z, ts, yr2, thr, am, c)  # the end point of the last interval's segment
            _finish_segment(z, c)
            if c[C_MODE] != 0.0 and npulse > 0 and z[Z_REST] != 0.0:
                # settle mode, a pulse from rest: if it left the robot stuck, the stiction
                # exceeds its amplitude and the smallest pulse becomes half as strong
                # again; if it broke away, that floor relaxes
                if z[Z_SSTATE] == 1.0:
                    z[Z_BRK] = min(max(z[Z_BRK], BREAKAWAY_RISE * abs(z[Z_LEVEL])), Gf)
                else:
                    z[Z_BRK] *= 0.5
        _segment_reset(z)
    elif ph >= npulse:
        _segment_point(z, ts, yr2, thr, am, c)
    # ---- a new hold interval: linear command, compensation, pulse width (6.4, 6.5)
    if ph == 0:
        gc = lqg_command(c, g, xh, psi_c, psi)
        Dtc = N * T
        comp = 0.0
        if c[C_COMP] != 0.0:
            pred = xh[2] + nt / I3 * gc * Dtc  # frictionless yaw rate expected
            s = _sgn(pred) if abs(pred) > thr else _sgn(gc)
            comp = s * z[Z_F] / nt  # contact friction as motor torque
        imp = (gc + comp) * Dtc  # 6.4: I_m = Gamma_c Delta t_c; 6.5: (Gamma_c + F) Delta t_c
        if c[C_MODE] != 0.0:
            amin = max(c[C_AMIN] * z[Z_F] / nt, z[Z_BRK])
            _settle_pulse(z, imp + z[Z_RES], N, T, Gf, amin)
        else:
            _thesis_pulse(z, imp, N, T, Gf, c[C_QUANT])
        z[Z_GC] = gc
        z[Z_REST] = 1.0 if abs(yr2) <= thr else 0.0  # this interval's pulse starts at rest
        n = int(z[Z_NP])
        npulse = n
        if n == 0:  # the whole interval is unforced: this is the new segment's first point
            ts = 0.0 if c[C_MODE] != 0.0 else t
            _segment_point(z, ts, yr2, thr, am, c)
    z[Z_PSIC] = psi_c
    ut = z[Z_LEVEL] if ph < npulse else 0.0
    u[int(c[C_IGT])] = ut
    # ---- Kalman filter time update with the torque actually applied
    um = ut
    if c[C_MODE] != 0.0:
        # the motor's first-order lag over the coming sample (exact for a held input):
        # the mean torque the frame feels goes to the observer
        a = c[C_LAGA]
        lagged = ut * T + (z[Z_UL] - ut) * c[C_LAG] * (1.0 - a)
        z[Z_UIMP] += lagged
        z[Z_UL] = a * z[Z_UL] + (1.0 - a) * ut
        um = lagged / T
    if c[C_OBSF] != 0.0 and abs(xh[2]) > thr:
        um -= _sgn(xh[2]) * z[Z_F] / nt  # friction -F sign(psi_dot), as motor torque
    kalman_predict(c, g, xh, inn, um, xp)
    z[Z_PH] = (ph + 1) % N
    # ---- the longitudinal compensator packed behind, if any
    longitudinal_behind(z, NS, y, r, c, u)


@nb.cfunc(CONTROLLER_SIG, cache=True)
def bang_bang_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The controller step for the sampled-data engine (signature ``CONTROLLER_SIG``)."""
    bang_bang_kernel(t, z, y, r, c, u)


# ----------------------------------------------------------------------- controller


@dataclass(frozen=True)
class BangBangController(LateralBinding):
    """The bang-bang actuator block wrapped around a discrete lateral LQG controller.

    Use :meth:`fixed` (gains frozen at one wheel speed) or :meth:`scheduled` (gains from
    a :class:`unicyclist.design.schedule.GainSchedule` at the measured wheel speed).
    ``longitudinal`` optionally packs a wheel controller
    (:class:`unicyclist.controllers.lti.LinearController`) into the same step function,
    for plants that need one.
    """

    params: Parameters
    settings: BangBangSettings
    heading_gain: float
    """K_psi, N m per rad on psi_c - psi (4.8.2)."""
    gains: ScheduledGains | None = None
    """Fixed gains, or None with ``schedule``."""
    schedule: GainSchedule | None = None
    longitudinal: LinearController | None = None
    name: str = "bang_bang"
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_gains("bang-bang controller", self.settings.sample_period)
        if self.kalman_form not in ("filter", "predictor"):
            raise ControllerError(f"unknown Kalman form {self.kalman_form!r}")

    # ---------------------------------------------------------------- constructors
    @classmethod
    def fixed(
        cls,
        params: Parameters,
        spec: DesignSpec,
        settings: BangBangSettings | None = None,
        *,
        wheel_speed: float | None = None,
        longitudinal: LinearController | None = None,
    ) -> BangBangController:
        """Discrete LQG gains frozen at ``wheel_speed`` (4.7).

        Parameters
        ----------
        params : Parameters
            The robot.
        spec : DesignSpec
            Lateral weights, heading gain, sample period.
        settings : BangBangSettings, optional
            The actuator block (default the thesis's, at the spec's sample period).
        wheel_speed : float, optional
            Design wheel speed, rad/s (default the spec's lateral design speed).
        longitudinal : LinearController, optional
            A wheel controller packed into the same step.

        Returns
        -------
        BangBangController
        """
        settings = settings or BangBangSettings(sample_period=spec.sample_period)
        gains, W = fixed_point(params, spec, wheel_speed, settings.sample_period)
        return cls(
            params=params,
            settings=settings,
            heading_gain=spec.lateral.heading_gain,
            gains=gains,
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
        longitudinal: LinearController | None = None,
    ) -> BangBangController:
        """Gains and model scheduled on the measured wheel speed (chapter 5); outside the
        schedule's domain the compiled step holds the end values.

        Parameters
        ----------
        params : Parameters
            The robot.
        spec : DesignSpec
            Gives the heading gain.
        schedule : GainSchedule
            The gain schedule (its sample period must be the settings').
        settings : BangBangSettings, optional
            The actuator block (default the thesis's, at the schedule's sample period).
        longitudinal : LinearController, optional
            A wheel controller packed into the same step.

        Returns
        -------
        BangBangController
        """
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
    def constants(self, plant: Any) -> Matrix:
        """The constant vector of the compiled step for ``plant`` (module docstring).

        Parameters
        ----------
        plant : Plant
            The plant to bind to.

        Returns
        -------
        ndarray

        Raises
        ------
        ControllerError
            When the plant lacks a state or input the controller needs.
        """
        s = self.settings
        h, parts = self._header_parts(plant, "bang-bang controller", CONSTANTS)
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
        h[C_OBSF] = 1.0 if s.observer_friction else 0.0
        h[C_DRIFT] = 1.0 if s.subtract_model else 0.0
        h[C_MODE] = 1.0 if s.mode == "settle" else 0.0
        h[C_AMIN] = s.breakaway_margin
        h[C_LAG] = s.motor_lag
        h[C_LAGA] = math.exp(-s.sample_period / s.motor_lag) if s.motor_lag > 0 else 0.0
        return np.ascontiguousarray(np.concatenate(parts), dtype=float)

    def initial_state(self) -> Matrix:
        """The controller's own initial state (:data:`STATE`)."""
        z = STATE.zeros()
        z[Z_F] = self.settings.initial_estimate
        z[Z_TSTOP] = -1.0
        return z

    def bind(self, plant: Any) -> BoundController:
        """A :class:`unicyclist.controllers.interface.BoundController` for ``plant``.

        Parameters
        ----------
        plant : Plant
            The plant to bind to.

        Returns
        -------
        BoundController
        """
        return self._bound(plant, bang_bang_step, self.initial_state(), STATE)

    def to_dict(self) -> dict[str, Any]:
        """What result files record of this controller (plain data)."""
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
        return {**d, **self._gain_record(knots=False)}
