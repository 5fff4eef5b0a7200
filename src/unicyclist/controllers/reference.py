"""Plain-Python references of the runtime controllers, written for reading and for
checking the compiled steps of :mod:`unicyclist.controllers.lateral` and
:mod:`unicyclist.controllers.bangbang` against them.

The shared pieces are written once, with the textbook symbols (chapter 4.8, 5.3):

* :func:`kalman_correct`: measurement update ``x_hat[k|k] = x_hat[k|k-1] + M (y -
  x_hat[k|k-1])`` (filter form; the predictor form uses ``x_hat[k|k-1]`` itself);
* :func:`lqg_command`: ``Gamma_t = -g x_hat + K_psi (psi_c - psi)`` (4.8.2);
* :func:`kalman_predict`: time update ``x_hat[k+1|k] = Phi_r x_hat + Gamma_r u``
  (predictor form: ``+ L (y - x_hat[k|k-1])``);
* the spline lookup is the schedule's own evaluation,
  :meth:`unicyclist.design.schedule.GainSchedule.__call__` (:func:`clamped_lookup`
  holds the end values outside its domain, as the compiled step does).

:class:`ScheduledController` is the discrete lateral LQG controller of figure 5.3.2 built
from them, :class:`BangBangReference` the bang-bang controller of chapter 6.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unicyclist import states
from unicyclist.controllers.bangbang import BREAKAWAY_RISE, BangBangController
from unicyclist.controllers.lateral import reduced_model
from unicyclist.design.bangbang import yaw_inertia
from unicyclist.design.schedule import GainSchedule, LateralDesignPoint, ScheduledGains

__all__ = [
    "BangBangReference",
    "ScheduledController",
    "clamped_lookup",
    "kalman_correct",
    "kalman_predict",
    "lqg_command",
    "reduced_model",
]

Matrix = NDArray[np.float64]

_RED = states.index(states.LATERAL_HEADING_STATES, *states.LATERAL_REDUCED_STATES)
_NR = len(_RED)


def clamped_lookup(schedule: GainSchedule, wheel_speed: float) -> ScheduledGains:
    """The schedule at ``wheel_speed`` held to its domain (what the compiled step does).

    Parameters
    ----------
    schedule : GainSchedule
        The spline schedule.
    wheel_speed : float
        Measured wheel speed, rad/s.

    Returns
    -------
    ScheduledGains
    """
    lo, hi = schedule.domain
    return schedule(min(max(wheel_speed, lo), hi))


def kalman_correct(x_pred: Matrix, y: Matrix, g: ScheduledGains) -> tuple[Matrix, Matrix]:
    """Measurement update of the reduced lateral Kalman filter.

    Parameters
    ----------
    x_pred : ndarray
        ``x_hat[k|k-1]``, the prediction (3).
    y : ndarray
        Measured [phi_dot, phi, psi_dot] (3).
    g : ScheduledGains
        Gains at this sample (``kalman_gain``: M in filter form, L in predictor form).

    Returns
    -------
    tuple of ndarray
        ``(x_hat, innovation)``: the estimate the control law uses (``x_hat[k|k]`` in
        filter form, ``x_pred`` in predictor form) and ``y - x_pred``.
    """
    innov = y - x_pred
    if g.kalman_form == "filter":
        return x_pred + g.kalman_gain @ innov, innov
    return x_pred, innov


def lqg_command(
    g: ScheduledGains, x_hat: Matrix, heading_gain: float, psi_c: float, psi: float
) -> float:
    """The turntable motor torque ``-g x_hat + K_psi (psi_c - psi)`` (4.8.2).

    Parameters
    ----------
    g : ScheduledGains
        Gains at this sample (``lqr_gain``).
    x_hat : ndarray
        The estimate (3).
    heading_gain : float
        K_psi, N m / rad.
    psi_c, psi : float
        Heading command and measured heading, rad.

    Returns
    -------
    float
        Gamma_t, N m.
    """
    return float(-(g.lqr_gain @ x_hat)[0] + heading_gain * (psi_c - psi))


def kalman_predict(g: ScheduledGains, x_hat: Matrix, u: float, innov: Matrix) -> Matrix:
    """Time update ``x_hat[k+1|k] = Phi_r x_hat + Gamma_r u`` (predictor form: ``+ L
    innov``).

    Parameters
    ----------
    g : ScheduledGains
        Gains and model at this sample.
    x_hat : ndarray
        The estimate the control law used (3).
    u : float
        The torque the observer assumes applied, N m (motor).
    innov : ndarray
        The innovation of :func:`kalman_correct`.

    Returns
    -------
    ndarray
        ``x_hat[k+1|k]``.
    """
    Pr, Gr = reduced_model(g)
    xp = Pr @ x_hat + Gr * u
    if g.kalman_form != "filter":
        xp = xp + g.kalman_gain @ innov
    return xp


class ScheduledController:
    """The discrete lateral controller of figure 5.3.2 with scheduled gains and model.

    Each sample: :meth:`step` takes the measured wheel speed, [phi_dot, phi, psi_dot],
    the heading psi and the command psi_c, looks the gains and model up (``gains``),
    updates the estimate and returns the turntable motor torque.

    Parameters
    ----------
    gains : callable
        ``wheel_speed -> ScheduledGains``: a :class:`GainSchedule`, or a constant one
        (:meth:`fixed`) for a frozen-gain comparison.
    heading_gain : float
        K_psi, N m / rad.
    """

    def __init__(self, gains: Callable[[float], ScheduledGains], heading_gain: float) -> None:
        self.gains = gains
        self.heading_gain = float(heading_gain)
        self.x_pred = np.zeros(_NR)  # x_hat[k|k-1]
        self.x_hat = np.zeros(_NR)  # the estimate the control law used last

    @staticmethod
    def fixed(point: LateralDesignPoint) -> Callable[[float], ScheduledGains]:
        """A gains function that ignores the wheel speed: frozen at ``point``.

        Parameters
        ----------
        point : LateralDesignPoint
            The frozen design.

        Returns
        -------
        callable
        """
        g = ScheduledGains.from_design(point)
        return lambda _w: g

    def reset(self, estimate: ArrayLike | None = None) -> None:
        """Start again from ``estimate`` (default zero).

        Parameters
        ----------
        estimate : array_like, optional
            ``x_hat[0|-1]``.
        """
        self.x_pred = np.zeros(_NR) if estimate is None else np.asarray(estimate, float).copy()
        self.x_hat = self.x_pred.copy()

    def step(self, wheel_speed: float, y: ArrayLike, psi: float, psi_c: float) -> float:
        """One sample: the turntable motor torque Gamma_t to hold until the next one.

        Parameters
        ----------
        wheel_speed : float
            Measured wheel speed, rad/s.
        y : array_like
            Measured [phi_dot, phi, psi_dot].
        psi, psi_c : float
            Measured heading and heading command, rad.

        Returns
        -------
        float
            Gamma_t, N m.
        """
        s = self.gains(wheel_speed)
        xh, innov = kalman_correct(self.x_pred, np.asarray(y, dtype=float), s)
        u = lqg_command(s, xh, self.heading_gain, psi_c, psi)
        self.x_pred = kalman_predict(s, xh, u, innov)
        self.x_hat = xh
        return u


class BangBangReference:
    """Plain-Python implementation of the bang-bang logic (fixed or scheduled gains),
    written for reading and for checking the compiled step; no longitudinal part.

    :meth:`step` takes one sample's measurements and returns the turntable motor torque.

    Parameters
    ----------
    controller : BangBangController
        Settings, robot and gains of the compiled controller to mirror.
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
        self.segment: list[tuple[float, float, float, float]] = []
        self.lag_torque = 0.0  # settle mode: the turntable torque after the motor lag
        self.lag_impulse = 0.0  # ... and its integral since the segment's first point
        self.breakaway = 0.0  # ... and the amplitude floor learnt from pulses left stuck
        self.from_rest = False  # this interval's pulse started with the robot at rest

    def _gains(self, wheel_speed: float) -> ScheduledGains:
        if self.ctrl.gains is not None:
            return self.ctrl.gains
        sch = self.ctrl.schedule
        assert sch is not None
        return clamped_lookup(sch, wheel_speed)

    def _measure(self) -> None:
        """Friction from the finished zero-torque segment (6.5)."""
        s = self.ctrl.settings
        pts = self.segment
        if not pts:
            return
        t0, w0, _, _ = pts[0]
        if abs(w0) <= s.rate_threshold:
            return  # stuck from the start: nothing learnt
        moving = []
        t_stop = None
        for t, w, a, wf in pts:
            if abs(w) <= s.rate_threshold or np.sign(w) != np.sign(w0):
                t_stop = t
                break
            moving.append((t - t0, wf, a))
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
        """One sample: the turntable motor torque to apply.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : dict
            Measured phi_dot, phi, psi_dot, psi and (optional) Omega, the total wheel
            speed, by name.
        psi_c : float
            Heading command, rad.

        Returns
        -------
        float
            Gamma_t, N m (motor).
        """
        s = self.ctrl.settings
        g = self._gains(y.get("Omega", self.ctrl.metadata.get("design_wheel_speed", 0.0)))
        Pr, _ = reduced_model(g)
        yr = np.array([y["phi_dot"], y["phi"], y["psi_dot"]])
        xh, innov = kalman_correct(self.x_pred, yr, g)
        w = y["psi_dot"]
        am = float((Pr[2] @ xh - xh[2]) / self.T)  # model's unforced yaw acceleration
        if self.phase == 0:
            if self.segment:
                self._add_point(t, w, am)
                self._measure()
                stuck = abs(self.segment[0][1]) <= s.rate_threshold
                if s.mode == "settle" and self.width > 0 and self.from_rest:
                    # a pulse from rest: stuck after it, the stiction exceeds its amplitude
                    if stuck:
                        rise = BREAKAWAY_RISE * abs(self.level)
                        self.breakaway = min(max(self.breakaway, rise), s.amplitude)
                    else:
                        self.breakaway *= 0.5
            self.segment = []
        elif self.phase >= self.width:
            self._add_point(t, w, am)
        if self.phase == 0:
            gc = lqg_command(g, xh, self.ctrl.heading_gain, psi_c, y["psi"])
            dtc = self.N * self.T
            comp = 0.0
            if s.compensate:
                pred = xh[2] + self.nt / self.I3 * gc * dtc
                sg = np.sign(pred) if abs(pred) > s.rate_threshold else np.sign(gc)
                comp = float(sg) * self.friction / self.nt
            imp = (gc + comp) * dtc
            self.from_rest = abs(w) <= s.rate_threshold
            if s.mode == "settle":
                lev, n, self.residual = self._settle_pulse(imp + self.residual)
                self.gamma_c, self.level, self.width = gc, lev, n
                if n == 0:
                    self._add_point(t, w, am)
                return self._apply(xh, g, innov)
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
                self._add_point(t, w, am)
        return self._apply(xh, g, innov)

    def _add_point(self, t: float, w: float, am: float) -> None:
        """A zero-torque sample; in settle mode the yaw rate fitted is less what the
        lagged motor torque added since the segment's first point."""
        if not self.segment:
            self.lag_impulse = 0.0
        wf = w
        if self.ctrl.settings.mode == "settle":
            wf = w - self.nt / self.I3 * self.lag_impulse
            t = len(self.segment) * self.T  # counted from the segment's first point
        self.segment.append((t, w, am, wf))

    def _settle_pulse(self, imp: float) -> tuple[float, int, float]:
        """Settle mode: (level, width, residual) delivering ``imp`` in the fewest whole
        samples at no more than the amplitude, at least the breakaway amplitude."""
        s = self.ctrl.settings
        gf, T = s.amplitude, self.T
        amin = min(max(s.breakaway_margin * self.friction / self.nt, self.breakaway), gf)
        mag = abs(imp)
        n = min(math.ceil(mag / (gf * T)), self.N)
        amp = min(mag / (n * T), gf) if n > 0 else gf
        if amp < amin:
            amp = amin
            n = math.floor(mag / (amin * T) + 0.5)
        lev = float(np.sign(imp)) * amp
        lim = 0.5 * amp * T
        return lev, n, min(max(imp - lev * n * T, -lim), lim)

    def _apply(self, xh: Matrix, g: ScheduledGains, innov: Matrix) -> float:
        s = self.ctrl.settings
        u = self.level if self.phase < self.width else 0.0
        um = u
        if s.mode == "settle":
            tau = s.motor_lag
            a = math.exp(-self.T / tau) if tau > 0 else 0.0
            lagged = u * self.T + (self.lag_torque - u) * tau * (1.0 - a)
            self.lag_impulse += lagged
            self.lag_torque = a * self.lag_torque + (1.0 - a) * u
            um = lagged / self.T
        if s.observer_friction and abs(xh[2]) > s.rate_threshold:
            um -= float(np.sign(xh[2])) * self.friction / self.nt
        self.x_pred = kalman_predict(g, xh, um, innov)
        self.phase = (self.phase + 1) % self.N
        return u
