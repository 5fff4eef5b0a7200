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

Settle mode (``mode = "settle"``). With the thesis's fixed amplitude the smallest pulse
is one sample at ``Gamma_f``: on the thesis robot 36 N m at the frame for 0.01 s, a jump
of about 1 rad/s in yaw rate, so the heading keeps a limit cycle of several hundredths
of a radian whatever the friction (6.4 notes that only amplitude modulation together
with the width could avoid it). The settle mode modulates both: each interval's impulse
(compensation and carried residual included) goes out in the fewest whole samples at no
more than ``Gamma_f``, at the amplitude that delivers it exactly, but never below
``breakaway_margin`` times the friction estimate (so that a pulse breaks the stiction);
an impulse too small for one such sample is carried. Without friction this delivers the
linear controller's impulse exactly; with friction the smallest pulse shrinks with the
friction. A pulse after which the robot is still stuck shows that the stiction is
above its amplitude: the smallest pulse is then made half as strong again (so that an
estimate that starts at zero, or a motor lag that blunts one-sample pulses, cannot
leave the robot stuck for good). This mode also allows for the turntable motor's lag (``motor_lag``): the
torque acting after a pulse is modelled and taken off the yaw rate before the friction
fit, and the observer is given the lagged torque. Without that correction a lag of one
sample makes the measurement unusable (the fixed-amplitude pulses are strong enough to
ride through it; the settle mode's are not), so ``motor_lag`` must be the robot's.
Segment times are counted in samples from the segment's start, so that no rounding of a
large absolute time enters the fit.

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

This module holds the settings and the design-time predictions. The compiled step that
runs each sample is :mod:`unicyclist.controllers.bangbang`, its plain-Python reference
:class:`unicyclist.controllers.reference.BangBangReference`. The limit cycle of 6.6.1 is
predicted by :func:`predict_limit_cycle` and measured on a simulated run by
:func:`unicyclist.studies.bangbang.measure_limit_cycle`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

from unicyclist import checks
from unicyclist.errors import DesignError, DesignTypeError
from unicyclist.params import Parameters

__all__ = [
    "MODES",
    "QUANTISATIONS",
    "STICTION_RATIO",
    "BangBangSettings",
    "LimitCyclePrediction",
    "predict_limit_cycle",
    "yaw_inertia",
]

Quantisation = Literal["nearest", "carry", "ceil"]
QUANTISATIONS: tuple[str, ...] = ("nearest", "carry", "ceil")
Mode = Literal["thesis", "settle"]
MODES: tuple[str, ...] = ("thesis", "settle")

_TOL = 1e-9  # relative tolerance for "a whole number of samples"

STICTION_RATIO = 1.5
"""Breakaway (stiction) over kinematic yaw friction wherever no ratio is given: the
value chapter 6 assumes (6.6). The one owner of that number outside the controllers;
:mod:`unicyclist.sim.friction` re-exports it."""


def yaw_inertia(p: Parameters) -> float:
    """``I3 = I3_W + I3_F``: yaw inertia of wheel and frame about the vertical (6.5),
    kg m^2 (the turntable, on its bearing, does not take part when its torque is zero).

    Parameters
    ----------
    p : Parameters
        The robot.

    Returns
    -------
    float
        kg m^2.
    """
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
    mode: Mode = "thesis"
    """``"thesis"``: pulses of the fixed amplitude ``amplitude`` whose width is put on
    the sample grid by ``quantisation`` (6.4). ``"settle"``: amplitude modulated
    together with the width, as 6.4 remarks would avoid the limit cycle: each interval's
    impulse goes out in the fewest whole samples at no more than ``amplitude``, at the
    amplitude that delivers it exactly, but never below ``breakaway_margin`` times the
    estimated kinematic friction (so that each pulse breaks the stiction); what is too
    small for one such sample is carried to the next interval. Without friction this is
    the linear controller's impulse exactly; with friction the smallest pulse, and so
    the heading swing, shrinks with the friction instead of being set by
    ``amplitude``."""
    breakaway_margin: float = 2.0
    """``"settle"`` mode: the smallest pulse amplitude, as a multiple of the estimated
    kinematic friction (at the frame). Stiction is about :data:`STICTION_RATIO` times the
    kinematic level (6.6), so it must exceed that; 2 leaves a third to accelerate with."""
    motor_lag: float = 0.0
    """``"settle"`` mode: time constant of the turntable motor's torque lag, s. The
    torque goes on acting after a pulse ends; the friction measurement takes off what
    this lagged torque adds to the yaw rate over the zero-torque part (without it,
    a lag of one sample makes the estimate fall to a fraction of the friction)."""

    def __post_init__(self) -> None:
        for name in ("amplitude", "hold_interval", "sample_period"):
            checks.positive(f"bang-bang {name}", getattr(self, name), error=DesignError)
        if isinstance(self.saturation, bool) or not isinstance(self.saturation, int | float):
            raise DesignTypeError(f"bang-bang saturation = {self.saturation!r} must be a number")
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
        if self.mode not in MODES:
            raise DesignError(f"bang-bang mode = {self.mode!r} must be one of {MODES}")
        b = self.breakaway_margin
        if (
            isinstance(b, bool)
            or not isinstance(b, int | float)
            or not (math.isfinite(b) and b >= 1.0)
        ):
            raise DesignError(
                f"bang-bang breakaway_margin = {b!r} must be a finite number >= 1 (the "
                "smallest pulse as a multiple of the kinematic friction)"
            )
        lag = self.motor_lag
        if (
            isinstance(lag, bool)
            or not isinstance(lag, int | float)
            or not (math.isfinite(lag) and lag >= 0.0)
        ):
            raise DesignError(f"bang-bang motor_lag = {lag!r} s must be finite and >= 0")
        g = self.estimator_gain
        if isinstance(g, bool) or not isinstance(g, int | float) or not (0.0 < g <= 1.0):
            raise DesignError(f"bang-bang estimator_gain = {g!r} must be in (0, 1]")
        for name in ("rate_threshold", "initial_estimate"):
            checks.nonnegative(f"bang-bang {name}", getattr(self, name), error=DesignError)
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
        """Upper bound of the friction estimate for robot ``p``, N m at the contact.

        Parameters
        ----------
        p : Parameters
            The robot (its turntable gearing n_t).

        Returns
        -------
        float
            N m at the contact.
        """
        return float(self.max_estimate) if self.max_estimate is not None else p.n_t * self.amplitude

    def check_limit(self, limit: float) -> None:
        """A :class:`DesignError` unless the amplitude is below a motor torque ``limit``.

        Parameters
        ----------
        limit : float
            The turntable motor's torque limit, N m.
        """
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
    at the contact) with pulses of ``width`` s (default: one sample).

    Parameters
    ----------
    p : Parameters
        The robot.
    settings : BangBangSettings
        Pulse amplitude, hold interval, sample period.
    friction : float
        Kinematic friction at the contact, N m (>= 0).
    width : float, optional
        Pulse width, s (default one sample).

    Returns
    -------
    LimitCyclePrediction
    """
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
