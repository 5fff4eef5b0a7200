"""Automatic design of the robust riding controller for any robot.

:func:`auto_design` chooses every setting of :mod:`unicyclist.controllers.robust` from
the robot's own dynamics (appendix 1, A.14) and its motor limits
(:class:`unicyclist.params.MotorLimits`), over the wheel-speed range the robot will
ride, and states the margins of the *implemented* loop: the discrete loop at the sample
period, with the motors' first-order lags (2.2.1) inside the plant.

The controller it designs has, per plant input, one discrete linear-quadratic state
feedback on an augmented model:

* longitudinal (3.2), states ``[Omega - Omega_c, theta_dot, theta, int(Omega - Omega_c),
  a_w]``, ``a_w`` the wheel motor's lagged torque: one design (the longitudinal model does
  not depend on the wheel speed);
* lateral (4.2 with the heading of 4.8.2), states ``[phi_dot, phi, psi_dot, psi - psi_c,
  int(psi - psi_c), a_t]``: one design per knot of a geometric wheel-speed grid, looked
  up (linear in log wheel speed) at a filtered wheel-speed estimate.

The weights follow Bryson's rule from physical allowances that scale with the robot: the
torque allowance is the motor's continuous torque, the roll allowance sets the yaw-rate
allowance through the roll coupling at each wheel speed (A.14's ``A(phi_dot, psi_dot)``
is proportional to it), the speed allowance is a forward speed divided by the wheel
radius. Every choice is recorded in :class:`AutoDesign` with the reason for it.

:func:`check_rideable` refuses, with one :class:`unicyclist.errors.DesignError` line, a
robot that no controller of this structure can ride.

References
----------
Thesis appendix 1 (A.14), sections 3.2, 3.12 (zero-order-hold discretisation), 4.2,
4.8.2 (heading loop), 5 (gain scheduling), 6.2 (yaw friction).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist import checks, linear, states
from unicyclist.design.bangbang import STICTION_RATIO
from unicyclist.design.discrete import dlqr_gain, zoh
from unicyclist.errors import DesignError
from unicyclist.params import MotorLimits, Parameters, friction_scale, motor_limits

__all__ = [
    "AutoChoices",
    "AutoDesign",
    "LoopMargins",
    "UnrideableRobot",
    "auto_design",
    "check_rideable",
    "choose_sample_period",
    "design_from_tables",
    "design_tables",
    "dumps_design",
    "heading_momentum",
    "hop_momentum",
    "lateral_gain",
    "lateral_model",
    "load_design",
    "loads_design",
    "longitudinal_gain",
    "longitudinal_model",
    "loop_margins",
    "momentum_budget",
    "turntable_inertia",
    "with_margins",
]

Matrix = NDArray[np.float64]

LATERAL_STATES: tuple[str, ...] = ("phi_dot", "phi", "psi_dot", "e_psi", "int_e_psi", "a_t")
"""States of the lateral design model (``e_psi = psi - psi_c``, ``a_t`` the lagged
turntable motor torque)."""
LONGITUDINAL_STATES: tuple[str, ...] = ("e_Omega", "theta_dot", "theta", "int_e_Omega", "a_w")
"""States of the longitudinal design model (``e_Omega = Omega - Omega_c``)."""


class UnrideableRobot(DesignError):
    """A physically valid robot that no controller of this structure can ride."""


_I = {s: i for i, s in enumerate(states.FULL_STATES)}
_U = {s: i for i, s in enumerate(states.FULL_INPUTS)}
_MIN_LAG = 1e-4  # s: a motor without lag is modelled with this (negligible) one


@dataclass(frozen=True)
class AutoChoices:
    """The physical allowances behind the weights (Bryson's rule), and the schedule.

    Speeds are forward speeds at the contact (m/s), so that they scale with the wheel.
    """

    sample_period: float = 0.01
    """T, s."""
    speed_range: tuple[float, float] = (0.1, 4.0)
    """Forward speeds r_w Omega covered by the schedule, m/s."""
    knots: int = 16
    """Wheel-speed knots of the lateral schedule (geometric grid)."""
    roll: float = 0.04
    """Roll allowance, rad."""
    roll_time: float = 0.5
    """Roll rate allowance = roll / roll_time."""
    heading: float = 0.01
    """Heading error allowance, rad."""
    heading_integral_time: float = 1.0
    """Allowance of the heading error's integral = heading x this, rad s."""
    pitch: float = 0.02
    """Pitch allowance, rad."""
    pitch_time: float = 0.2
    """Pitch rate allowance = pitch / pitch_time."""
    speed: float = 0.05
    """Forward speed error allowance, m/s."""
    speed_integral_time: float = 2.0
    """Allowance of the speed error's integral = speed error allowance x this."""
    design_attitude: float = 0.01
    """Initial roll (lateral) and pitch (longitudinal) from which the linear riding loop
    must recover within the peak torque: the torque weight is raised until it does."""
    pitch_design_attitude: float = math.radians(5.0)
    """The same for the longitudinal gains (initial pitch), rad."""
    recovery_attitude: float = 0.035
    """The same for the recovery mode's lateral gains, rad."""
    recovery_release: float = 0.5
    """Time constant with which the recovery mode hands back to the riding gains, s."""
    torque_fraction: float = 1.0
    """Torque allowance as a fraction of each motor's continuous torque."""
    heading_error_clip: float = 0.15
    """|psi - psi_c| fed to the loop is clipped here, rad (a large heading step is then a
    ramp of the clipped error, not a torque spike)."""
    heading_torque_share: float = 1.0
    """The heading error and its integral are also clipped where either alone would ask
    for this share of the turntable motor's peak torque (a saturation-aware outer loop)."""
    speed_error_clip: float = 0.5
    """|Omega - Omega_c| fed to the loop is clipped at this forward speed, m/s."""
    attitude_filter: float = 0.2
    """Time constant with which the roll and pitch estimates (rate gyros integrated)
    are pulled towards the inclinometers, s."""
    wheel_speed_filter: float = 0.5
    """Time constant of the wheel-speed estimate the gains are scheduled on, s."""
    recovery_roll: tuple[float, float] = (0.06, 0.1)
    """|phi|, rad, over which the heading loop fades out (recovery mode beyond the
    second value: roll alone is controlled)."""
    friction_rate_threshold: float = 0.01
    """|yaw rate| below which the wheel counts as stuck, rad/s."""
    roll_rate_filter: float = 0.001
    """Time constant with which the roll-rate estimate (the A.14 roll row predicted) is
    pulled towards the rate gyro, s."""
    friction_gain: float = 0.05
    """Weight per sample of a new friction measurement in the kinematic estimate."""
    stiction_prior: float = STICTION_RATIO
    """Breakaway torque assumed as this multiple of the kinematic estimate."""
    breakaway_fraction: float = 0.3
    """The breakaway torque is added only when the linear loop asks for at least this
    fraction of it (a small request is left to the stuck contact)."""
    momentum_heading_step: float = 0.5
    """Heading change, rad, that must fit the turntable's momentum budget: while the wheel
    slips, the yaw friction takes angular momentum at its own rate, so a slow turn spins
    the turntable up (see :func:`heading_momentum`)."""
    turntable_speed: float = 0.5
    """Share of the turntable motor's top speed that such a turn may use (the motor then
    keeps at least this share of its peak torque, on its torque-speed line)."""
    design_friction: float = 2.0
    """Kinematic yaw friction, N m at the thesis robot's scale (scaled by ``M g r_w``),
    that the momentum budget and :func:`check_rideable` are designed for."""
    motor_speed_line: float = 1.0
    """1: the controller keeps its commands on the motors' torque-speed lines (where the
    motors have top speeds) at the measured shaft speeds; 0: peak torques only (what a
    design file written without this key means)."""
    momentum_dump: float = 0.1
    """While the yaw is stuck and the turntable spins faster than this share of its top
    speed, the turntable is braked (a momentum dump: the floor takes the reaction while it
    stays below the stiction); 0: never (what a design file written without this key
    means). Only where the turntable motor has a top speed."""
    dump_rise_time: float = 0.5
    """The dump's braking torque rises from zero to the peak torque in this time, s, while
    the wheel stays stuck (the stiction level is found by raising it until it slips)."""
    dump_cap_recovery: float = 1.0
    """After a dump broke the wheel loose, its cap (``dump_cap_fraction`` of the torque the
    contact held) climbs back to the peak torque over this time, s (measured on the thesis
    robot's E2 rides with its motors' top speeds: 1 s rides about one point more of them
    than 5 s)."""
    heading_rate: float = 1.0
    """Where the turntable motor has a top speed and the heading does not move in hops
    (``heading_hop = 0``, or no dumps), the heading reference moves towards a new heading
    at most this fast, rad/s (a step would first kick the body the wrong way at the peak
    torque, spinning the turntable up); 0: a step is followed as given (what a design file
    written without this key means)."""
    dump_slip_time: float = 0.03
    """The wheel counts as broken loose by a dump once it has yawed the way the dump
    pushes it for this long, s (shorter yaw-rate excursions are sensor noise)."""
    dump_cap_fraction: float = 0.7
    """After a dump broke the wheel loose, later dumps are capped at this fraction of the
    torque the contact held when it did (below the stiction it found), in (0, 1]."""
    dump_slip_rate: float = 3.0
    """A dump counts as slipping while the rate gyro reads more than this multiple of
    ``friction_rate_threshold`` the way it pushes; the turntable is braked only while the
    gyro reads less (yaw held)."""
    dump_held_torque: float = 1.0
    """The dump's slip test. 1: when the wheel slips the way a dump pushes, its cap is set
    from the whole motor torque the contact held (the dump's and the riding loop's, which
    adds to it), and the cap bounds that whole torque; so a slip the loop's own torque
    helped cause does not drop the cap far below the stiction. 0: from the dump's own
    torque only (what a design file written without this key means)."""
    heading_hop: float = 0.1
    """Where the turntable motor has a top speed and dumps are on, the heading reference
    moves towards a new heading in hops of at most this size, rad: the next hop once the
    last is reached (within half a hop) and the turntable is below ``hop_ready`` of its
    top speed, which a dump between hops brings it to (see :func:`hop_momentum`). 0: the
    reference slews at ``heading_rate`` (what a design file written without this key
    means)."""
    hop_ready: float = 0.15
    """Share of the turntable's top speed below which the next heading hop starts, in
    (0, 1)."""

    def __post_init__(self) -> None:
        for k, v in asdict(self).items():
            vals = v if isinstance(v, tuple) else (v,)
            for x in vals:
                if isinstance(x, bool) or not isinstance(x, int | float):
                    raise DesignError(f"auto design {k} = {v!r} must be a number")
                if k in ("motor_speed_line", "dump_held_torque"):
                    if x not in (0, 1):
                        raise DesignError(f"auto design {k} = {v!r} must be 0 or 1")
                elif k in ("heading_rate", "heading_hop"):
                    if not (math.isfinite(x) and x >= 0):
                        raise DesignError(f"auto design {k} = {v!r} must be >= 0 and finite")
                elif k == "momentum_dump":
                    if not (math.isfinite(x) and 0 <= x < 1):
                        raise DesignError(f"auto design {k} = {v!r} must be in [0, 1)")
                elif k == "hop_ready":
                    if not (math.isfinite(x) and 0 < x < 1):
                        raise DesignError(f"auto design {k} = {v!r} must be in (0, 1)")
                elif k == "dump_cap_fraction":
                    if not (math.isfinite(x) and 0 < x <= 1):
                        raise DesignError(f"auto design {k} = {v!r} must be in (0, 1]")
                else:
                    checks.positive(f"auto design {k}", x, error=DesignError)
        if self.speed_range[0] >= self.speed_range[1]:
            raise DesignError(f"auto design speed_range = {self.speed_range!r} must increase")
        if self.recovery_roll[0] >= self.recovery_roll[1]:
            raise DesignError(f"auto design recovery_roll = {self.recovery_roll!r} must increase")
        if not isinstance(self.knots, int) or self.knots < 2:
            raise DesignError(f"auto design knots = {self.knots!r} must be an integer >= 2")


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of one loop broken at one plant input (the others closed).

    Gain margins are the factors by which the loop gain may be multiplied (down, up)
    before the discrete closed loop becomes unstable; the phase margin is the largest
    phase rotation of the loop gain it tolerates (complex gain e^{j phi}); the disk
    margin ``alpha`` is ``1 / max |S - 1/2|`` over frequency (symmetric disk), with its
    gain and phase equivalents.
    """

    point: str
    wheel_speed: float
    gain_down: float
    gain_up: float
    phase_deg: float
    disk_alpha: float
    disk_gain: tuple[float, float]
    disk_phase_deg: float


@dataclass(frozen=True)
class AutoDesign:
    """A complete robust-controller design (what the compiled step needs), with margins."""

    params: Parameters
    motors: MotorLimits
    time_constants: tuple[float, float]
    """Motor lags (wheel, turntable), s, that the design model contains."""
    choices: AutoChoices
    knots: Matrix
    """Wheel speeds of the lateral schedule, rad/s."""
    lateral_gains: Matrix
    """(knots, 6): u_t = -K x over :data:`LATERAL_STATES` while riding."""
    recovery_gains: Matrix
    """(knots, 6): the recovery mode's gains (torque-limited from the recovery attitude;
    the heading columns are not used)."""
    yaw_model: Matrix
    """(knots, 7): yaw and roll rows of A.14 at each knot, ``psi_ddot = a_pd phi_dot +
    a_yy psi_dot + b_t Gamma_t + b_f F`` and ``phi_ddot = r_phi phi + r_yaw psi_dot +
    r_t Gamma_t``; columns a_pd, a_yy, b_t, b_f, r_phi, r_yaw, r_t."""
    longitudinal_gain: Matrix
    """(5,): u_w = -K x over :data:`LONGITUDINAL_STATES`."""
    margins: tuple[LoopMargins, ...] = ()
    notes: tuple[str, ...] = ()
    """What was chosen and why, one sentence each."""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def sample_period(self) -> float:
        return self.choices.sample_period

    def worst_margins(self) -> dict[str, LoopMargins]:
        """The knot with the smallest disk margin, per loop-breaking point."""
        out: dict[str, LoopMargins] = {}
        for m in self.margins:
            if m.point not in out or m.disk_alpha < out[m.point].disk_alpha:
                out[m.point] = m
        return out


# ------------------------------------------------------------------------ models


def _lag(tau: float) -> float:
    return max(float(tau), _MIN_LAG)


def lateral_model(p: Parameters, wheel_speed: float, tau_t: float) -> tuple[Matrix, Matrix]:
    """Continuous (A, B) over :data:`LATERAL_STATES`, input the turntable motor command.

    Rows phi_dot, phi, psi_dot are A.14's (eta_dot does not act on them); ``e_psi`` and
    its integral follow the yaw rate; ``a_t' = (u - a_t) / tau_t`` is the motor lag.
    """
    f = linear.full(p, wheel_speed)
    A0, B0 = np.asarray(f.A), np.asarray(f.B)
    lat = [_I["phi_dot"], _I["phi"], _I["psi_dot"]]
    tau = _lag(tau_t)
    A = np.zeros((6, 6))
    A[:3, :3] = A0[np.ix_(lat, lat)]
    A[:3, 5] = B0[lat, _U["Gamma_t"]]
    A[3, 2] = 1.0
    A[4, 3] = 1.0
    A[5, 5] = -1.0 / tau
    B = np.zeros((6, 1))
    B[5, 0] = 1.0 / tau
    return A, B


def longitudinal_model(p: Parameters, tau_w: float) -> tuple[Matrix, Matrix]:
    """Continuous (A, B) over :data:`LONGITUDINAL_STATES`, input the wheel motor command."""
    f = linear.full(p, 0.0)
    A0, B0 = np.asarray(f.A), np.asarray(f.B)
    lon = [_I["Omega"], _I["theta_dot"], _I["theta"]]
    tau = _lag(tau_w)
    A = np.zeros((5, 5))
    A[:3, :3] = A0[np.ix_(lon, lon)]
    A[:3, 4] = B0[lon, _U["Gamma_w"]]
    A[3, 0] = 1.0
    A[4, 4] = -1.0 / tau
    B = np.zeros((5, 1))
    B[4, 0] = 1.0 / tau
    return A, B


def _zoh(A: Matrix, B: Matrix, T: float) -> tuple[Matrix, Matrix]:
    """(Phi, Gamma): :func:`unicyclist.design.discrete.zoh`."""
    d = zoh(A, B, T)
    return d.Phi, d.Gamma


def _dlqr(Phi: Matrix, Gam: Matrix, Q: Matrix, R: Matrix) -> Matrix:
    """Discrete LQ gain: :func:`unicyclist.design.discrete.dlqr_gain`."""
    return dlqr_gain(Phi, Gam, Q, R, what="automatic design")[0]


def _yaw_row(p: Parameters, wheel_speed: float) -> Matrix:
    f = linear.full(p, wheel_speed)
    A0, B0 = np.asarray(f.A), np.asarray(f.B)
    k = _I["psi_dot"]
    j = _I["phi_dot"]
    return np.array(
        [
            A0[k, _I["phi_dot"]],
            A0[k, _I["psi_dot"]],
            B0[k, _U["Gamma_t"]],
            B0[k, _U["F"]],
            A0[j, _I["phi"]],
            A0[j, _I["psi_dot"]],
            B0[j, _U["Gamma_t"]],
        ]
    )


def turntable_inertia(p: Parameters) -> float:
    """The turntable's yaw inertia seen by its motor, kg m^2 (A.14: with the body held,
    ``eta_ddot = -n_t Gamma_t / J``, the sum of the yaw and turntable rows' input columns).
    """
    B0 = np.asarray(linear.full(p, 0.0).B)
    g = float(B0[_I["psi_dot"], _U["Gamma_t"]] + B0[_I["eta_dot"], _U["Gamma_t"]])
    return p.n_t / abs(g) if g != 0.0 else math.inf


def momentum_budget(p: Parameters, motors: MotorLimits, choices: AutoChoices) -> float:
    """Turntable angular momentum, N m s, that one turn may leave: its yaw inertia times
    ``turntable_speed`` of the top speed (at the turntable, ``omega_max / n_t``); infinite
    for a motor without a top speed."""
    if not math.isfinite(motors.turntable_speed_max):
        return math.inf
    return turntable_inertia(p) * choices.turntable_speed * motors.turntable_speed_max / p.n_t


def hop_momentum(
    p: Parameters,
    motors: MotorLimits,
    choices: AutoChoices,
    friction: float,
    stiction: float | None = None,
) -> tuple[float, float, float]:
    """What one heading hop may cost at a kinematic yaw friction, and what a dump returns.

    Bookkeeping of the yaw angular momentum (6.2; the turntable motor's torque acts
    between body and turntable, so only the contact changes the total): while the wheel
    slips for ``t`` seconds the friction ``F`` takes ``F t`` from the robot, and once the
    body is held again that momentum sits in the turntable. The turntable holds at most
    ``L = J_T omega_max / n_t`` (its spin inertia times the motor's top speed at the
    turntable); a hop starts with the turntable below ``hop_ready`` of that, so its slips
    may last at most ``(1 - hop_ready) L / F`` before the motor reaches its top speed
    (and, on its torque-speed line, has no torque left that way). While the yaw is held
    a dump brakes the turntable and the floor takes the reaction up to the stiction
    ``F_s``: it returns ``L`` in at least ``L / min(F_s, n_t Gamma_t,peak)``.

    Roll has no other handle: while the yaw is held there is no gyroscopic roll moment,
    so roll is caught by short slips whose roll moment grows with the wheel speed ``W``
    times the yaw rate; each costs ``F t_slip`` too. At low ``W`` a few degrees of roll
    need yaw rates of several rad/s (the thesis robot at 0.9 rad/s and 3 deg: about
    5 rad/s, which fills its turntable in 0.2 s), so the envelope's low wheel speeds fail
    with or without top speeds.

    Parameters
    ----------
    p : Parameters
        The robot.
    motors : MotorLimits
        Its motors (a turntable top speed is needed for a finite answer).
    choices : AutoChoices
        ``hop_ready`` is read.
    friction : float
        Kinematic yaw friction at the contact, N m (> 0).
    stiction : float, optional
        Breakaway friction, N m (default :data:`STICTION_RATIO` x ``friction``).

    Returns
    -------
    (capacity, slip_time, dump_time) : tuple of float
        ``L`` in N m s, the longest slip one hop may take in s, and the shortest dump
        that empties a full turntable in s (all infinite without a top speed).

    Raises
    ------
    DesignError
        For a friction that is not positive and finite.

    References
    ----------
    Thesis 6.2 (yaw friction at the contact), A.14 (the turntable's reaction).
    """
    friction = checks.positive("friction", friction, error=DesignError, unit="N m")
    fs = STICTION_RATIO * friction if stiction is None else stiction
    fs = checks.at_least("stiction", fs, friction, error=DesignError, unit="N m")
    if not math.isfinite(motors.turntable_speed_max):
        return math.inf, math.inf, math.inf
    L = turntable_inertia(p) * motors.turntable_speed_max / p.n_t
    return L, (1.0 - choices.hop_ready) * L / friction, L / min(fs, p.n_t * motors.turntable_peak)


def heading_momentum(
    p: Parameters,
    wheel_speed: float,
    K: Matrix,
    choices: AutoChoices,
    motors: MotorLimits,
    tau_t: float,
    friction: float,
    *,
    horizon: float = 8.0,
) -> float:
    """Turntable angular momentum, N m s, that a heading step of ``momentum_heading_step``
    leaves at one wheel speed.

    The discrete linear lateral loop ``u = -K x`` (with the heading error and its integral
    clipped as the controller clips them, and the command at the peak torque) answers the
    step; while its yaw rate exceeds the stuck threshold the wheel slips and the kinematic
    friction ``friction`` (N m) takes momentum from the robot against the yaw rate (6.2),
    and the motor gives its reaction to the turntable. Returns
    ``friction * |sum T sign(psi_dot)|`` over the slipping samples.
    """
    A, B = lateral_model(p, wheel_speed, tau_t)
    c = choices
    T = c.sample_period
    Phi, Gam = _zoh(A, B, T)
    k = np.asarray(K, float).reshape(-1)
    peak = motors.turntable_peak
    emax = c.heading_error_clip
    if k[3] != 0.0:
        emax = min(emax, c.heading_torque_share * peak / abs(k[3]))
    imax = c.heading * c.heading_integral_time
    if k[4] != 0.0:
        imax = min(imax, c.heading_torque_share * peak / abs(k[4]))
    x = np.zeros(6)
    e_true = -c.momentum_heading_step  # psi - psi_c just after the command steps
    integ = 0.0
    slip = 0.0
    for _ in range(round(horizon / T)):
        e = min(max(e_true, -emax), emax)
        integ = min(max(integ, -imax), imax)
        x[3], x[4] = e, integ
        want = -float(k @ x)
        u = min(max(want, -peak), peak)
        if abs(want) < peak and abs(e_true) <= emax:  # conditional integration
            integ += T * e
        x = Phi @ x + Gam[:, 0] * u
        e_true += x[3] - e  # the heading error follows the yaw rate
        if abs(x[2]) > c.friction_rate_threshold:
            slip += T * math.copysign(1.0, x[2])
    return friction * abs(slip)


def _pitch_pole(p: Parameters) -> float:
    A0 = np.asarray(linear.full(p, 0.0).A)
    lon = [_I["Omega"], _I["theta_dot"], _I["theta"]]
    return float(np.max(np.linalg.eigvals(A0[np.ix_(lon, lon)]).real))


def _roll_pole(p: Parameters) -> float:
    A0 = np.asarray(linear.full(p, 0.0).A)
    return math.sqrt(max(A0[_I["phi_dot"], _I["phi"]], 0.0))


def lateral_gain(
    p: Parameters, wheel_speed: float, choices: AutoChoices, motors: MotorLimits, tau_t: float
) -> Matrix:
    """Discrete LQ gain (1 x 6) of the lateral loop at one wheel speed (Bryson weights)."""
    A, B = lateral_model(p, wheel_speed, tau_t)
    Phi, Gam = _zoh(A, B, choices.sample_period)
    c = choices
    coupling = abs(A[0, 2])  # roll acceleration per yaw rate (A.14), grows with wheel speed
    grav = abs(A[0, 1])
    yaw_rate = grav * c.roll / max(coupling, 1e-9)  # yaw rate that holds the roll allowance
    u = c.torque_fraction * motors.turntable_continuous
    allow = [
        c.roll / c.roll_time,
        c.roll,
        yaw_rate,
        c.heading,
        c.heading * c.heading_integral_time,
        u,
    ]
    Q = np.diag([1.0 / a**2 for a in allow]) * c.sample_period
    R = np.array([[c.sample_period / u**2]])
    x0 = np.zeros(6)
    x0[1] = c.design_attitude
    return _saturation_aware(Phi, Gam, Q, R, x0, motors.turntable_peak)


def _peak_command(Phi: Matrix, Gam: Matrix, K: Matrix, x0: Matrix, steps: int = 400) -> float:
    """Largest |u| of the discrete closed loop u = -K x from x0 (linear model)."""
    Acl = Phi - Gam @ K
    x = x0.copy()
    peak = 0.0
    for _ in range(steps):
        peak = max(peak, abs(float((K @ x)[0])))
        x = Acl @ x
    return peak


def _saturation_aware(
    Phi: Matrix, Gam: Matrix, Q: Matrix, R: Matrix, x0: Matrix, peak: float
) -> Matrix:
    """The LQ gain, its torque weight raised (x 2 at a time) until the linear closed loop
    recovers from ``x0`` within the motor's peak torque."""
    K = _dlqr(Phi, Gam, Q, R)
    for _ in range(40):
        if _peak_command(Phi, Gam, K, x0) <= peak:
            break
        R = 2.0 * R
        K = _dlqr(Phi, Gam, Q, R)
    return K


def longitudinal_gain(
    p: Parameters, choices: AutoChoices, motors: MotorLimits, tau_w: float
) -> Matrix:
    """Discrete LQ gain (1 x 5) of the longitudinal loop (Bryson weights)."""
    A, B = longitudinal_model(p, tau_w)
    Phi, Gam = _zoh(A, B, choices.sample_period)
    c = choices
    om = c.speed / p.r_w
    u = c.torque_fraction * motors.wheel_continuous
    allow = [om, c.pitch / c.pitch_time, c.pitch, om * c.speed_integral_time, u]
    Q = np.diag([1.0 / a**2 for a in allow]) * c.sample_period
    R = np.array([[c.sample_period / u**2]])
    x0 = np.zeros(5)
    x0[2] = c.pitch_design_attitude
    return _saturation_aware(Phi, Gam, Q, R, x0, motors.wheel_peak)


# ----------------------------------------------------------------------- margins


def _spectral_radius(M: Any) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def loop_margins(
    Phi: Matrix, Gam: Matrix, K: Matrix, point: str, wheel_speed: float
) -> LoopMargins:
    """Margins of the discrete loop ``x+ = Phi x + Gam u``, ``u = -k K x`` broken at u.

    Gain margins by bisection on the real factor k, the phase margin on a complex factor
    e^{j phi}, the disk margin from the sensitivity on the unit circle.
    """
    K = np.asarray(K, float).reshape(1, -1)

    def stable(k: complex) -> bool:
        return _spectral_radius(Phi - Gam @ (k * K)) < 1.0

    if not stable(1.0):
        return LoopMargins(point, wheel_speed, 1.0, 1.0, 0.0, 0.0, (1.0, 1.0), 0.0)

    def edge(lo: float, hi: float, fn: Any) -> float:
        # lo stable, hi unstable (or the bound)
        if fn(hi):
            return hi
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if fn(mid):
                lo = mid
            else:
                hi = mid
        return lo

    up = edge(1.0, 1e3, lambda k: stable(k))
    down = 1.0 / max(edge(1.0, 1e3, lambda k: stable(1.0 / k)), 1e-12)
    ph = edge(0.0, math.pi, lambda a: stable(np.exp(1j * a)) and stable(np.exp(-1j * a)))
    # sensitivity S = 1 / (1 + L), L(z) = K (zI - Phi)^-1 Gam
    n = Phi.shape[0]
    w = np.linspace(1e-4, math.pi, 1500)
    worst = 0.0
    for th in w:
        z = np.exp(1j * th)
        L = (K @ np.linalg.solve(z * np.eye(n) - Phi, Gam))[0, 0]
        worst = max(worst, abs(1.0 / (1.0 + L) - 0.5))
    alpha = 1.0 / worst if worst > 0 else math.inf
    a2 = min(alpha / 2.0, 0.999999)
    return LoopMargins(
        point=point,
        wheel_speed=float(wheel_speed),
        gain_down=float(down),
        gain_up=float(up),
        phase_deg=math.degrees(ph),
        disk_alpha=float(alpha),
        disk_gain=((1 - a2) / (1 + a2), (1 + a2) / (1 - a2)),
        disk_phase_deg=math.degrees(2 * math.atan(a2)),
    )


# ------------------------------------------------------------------ rideability


def choose_sample_period(p: Parameters) -> float:
    """The longest of 10, 5, 2, 1 ms at which the pitch instability times T stays
    within 0.1 (the loop then samples its fastest unstable mode finely)."""
    pp = _pitch_pole(p)
    for T in (0.01, 0.005, 0.002, 0.001):
        if pp * T <= 0.1:
            return T
    return 0.001


def check_rideable(
    p: Parameters,
    motors: MotorLimits,
    choices: AutoChoices,
    *,
    max_lean: float = math.radians(5.0),
    friction: float = 2.0,
) -> list[str]:
    """Raise :class:`UnrideableRobot` (one line) for a robot this structure cannot ride;
    return the checks passed, one sentence each.

    ``friction`` is the kinematic yaw friction of the thesis robot's envelope (N m),
    scaled to this robot by ``M g r_w`` (stiction :data:`STICTION_RATIO` times it).
    """
    notes = []
    T = choices.sample_period
    pp = _pitch_pole(p)
    if pp * T > 0.35:
        raise UnrideableRobot(
            f"sample period T = {T:g} s is too long for the pitch instability of "
            f"{pp:.3g} rad/s (needs T <= {0.35 / pp:.3g} s)"
        )
    notes.append(f"pitch instability {pp:.3g} rad/s x T = {pp * T:.3g} (<= 0.35)")
    mfl = p.m_f * p.r_f + p.m_t * p.l_t
    need = mfl * p.g * math.sin(max_lean)
    have = p.n_w * motors.wheel_peak
    if have < 1.2 * need:
        raise UnrideableRobot(
            f"wheel motor peak torque {motors.wheel_peak:.3g} N m (x n_w = {have:.3g} N m at "
            f"the wheel) cannot recover a {math.degrees(max_lean):g} deg pitch, which needs "
            f"{1.2 * need:.3g} N m at the wheel"
        )
    notes.append(
        f"wheel torque {have:.3g} N m >= 1.2 x the {need:.3g} N m gravity moment "
        f"at {math.degrees(max_lean):g} deg pitch"
    )
    Fs = STICTION_RATIO * friction * friction_scale(p)
    yr = _yaw_row(p, choices.speed_range[0] / p.r_w)
    contact = abs(yr[2] / yr[3]) * motors.turntable_peak  # motor torque seen at the contact
    if contact < 2.0 * Fs:
        raise UnrideableRobot(
            f"turntable motor peak torque {motors.turntable_peak:.3g} N m ({contact:.3g} N m "
            f"at the wheel contact) cannot break yaw stiction of {Fs:.3g} N m with margin 2"
        )
    notes.append(f"turntable torque at the contact {contact:.3g} N m >= 2 x stiction {Fs:.3g} N m")
    return notes


# ------------------------------------------------------------------- the design


def _margins(
    p: Parameters, knots: Matrix, Kl: Matrix, Kw: Matrix, tc: tuple[float, float], T: float
) -> list[LoopMargins]:
    """Margins of the lateral loop at every knot and of the longitudinal loop; an
    unstable implemented loop is a :class:`DesignError`."""
    tau_w, tau_t = tc
    mg: list[LoopMargins] = []
    for W, K in zip(knots, Kl, strict=True):
        A, B = lateral_model(p, W, tau_t)
        Phi, Gam = _zoh(A, B, T)
        mg.append(loop_margins(Phi, Gam, K, "Gamma_t", W))
    A, B = longitudinal_model(p, tau_w)
    Phi, Gam = _zoh(A, B, T)
    mg.append(loop_margins(Phi, Gam, Kw, "Gamma_w", 0.0))
    bad = [m for m in mg if m.disk_alpha <= 0.0]
    if bad:
        raise DesignError(
            f"the implemented {bad[0].point} loop is unstable at {bad[0].wheel_speed:.3g} "
            "rad/s with these choices"
        )
    return mg


HEADING_SPEEDUPS = (1.0, 2.0, 4.0, 8.0)
"""Factors tried on the heading error clip and torque share (:func:`auto_design`)."""


def _heading_for_momentum(
    p: Parameters,
    knots: Matrix,
    Kl: Matrix,
    c: AutoChoices,
    motors: MotorLimits,
    tau_t: float,
) -> tuple[AutoChoices, str]:
    """``c`` with the heading error clip and torque share raised (by the first factor of
    :data:`HEADING_SPEEDUPS` that suffices) until a heading step of
    ``momentum_heading_step`` leaves at most :func:`momentum_budget` in the turntable at
    every knot, and the sentence that says what was chosen."""
    budget = momentum_budget(p, motors, c)
    if not math.isfinite(budget):
        return c, (
            "heading loop clips kept (the turntable motor has no top speed, so its "
            "momentum is not bounded)"
        )
    F = c.design_friction * friction_scale(p)
    cap = max(c.heading_error_clip, c.momentum_heading_step)
    for s in HEADING_SPEEDUPS:
        cs = replace(
            c,
            heading_error_clip=min(c.heading_error_clip * s, cap),
            heading_torque_share=c.heading_torque_share * s,
        )
        cost = max(
            heading_momentum(p, W, K, cs, motors, tau_t, F) for W, K in zip(knots, Kl, strict=True)
        )
        if cost <= budget:
            break
    fits = "fits" if cost <= budget else "does NOT fit"
    return cs, (
        f"heading error clip {cs.heading_error_clip:.3g} rad and torque share "
        f"{cs.heading_torque_share:g} (x{s:g}): a {c.momentum_heading_step:g} rad heading "
        f"step against {F:.3g} N m friction leaves at most {cost:.3g} N m s in the "
        f"turntable, which {fits} its budget of {budget:.3g} N m s "
        f"({c.turntable_speed:g} x the top speed)"
    )


def auto_design(
    p: Parameters,
    motors: MotorLimits | None = None,
    *,
    time_constants: tuple[float, float] = (0.0, 0.0),
    choices: AutoChoices | None = None,
    margins: bool = True,
) -> AutoDesign:
    """Design the robust riding controller for robot ``p``.

    Parameters
    ----------
    p
        The robot.
    motors
        Its motor limits; ``None``: :func:`unicyclist.params.default_motor_limits`.
    time_constants
        First-order lags of the wheel and turntable motors, s (2.2.1), in the design model.
    choices
        Allowances and schedule (:class:`AutoChoices`); the defaults scale with the robot.
        Where the turntable motor has a top speed, the design's choices hold the heading
        error clip and torque share raised for its momentum budget (the gains, recovery
        gains included, are designed with the clip as given).
    margins
        Compute the margins of the implemented loop at every knot.

    Returns
    -------
    AutoDesign

    Raises
    ------
    DesignError
        For a robot no controller of this structure can ride (one line naming why), or
        when a Riccati equation has no stabilising solution.
    """
    c = choices or AutoChoices()
    lim = motor_limits(p, motors)
    notes = check_rideable(p, lim, c, friction=c.design_friction)
    tau_w, tau_t = (float(t) for t in time_constants)
    lo, hi = (v / p.r_w for v in c.speed_range)
    knots = np.geomspace(lo, hi, c.knots)
    Kl = np.array([lateral_gain(p, W, c, lim, tau_t)[0] for W in knots])
    cr = replace(c, design_attitude=c.recovery_attitude, heading=10.0 * c.heading_error_clip)
    Kr = np.array([lateral_gain(p, W, cr, lim, tau_t)[0] for W in knots])
    c, note = _heading_for_momentum(p, knots, Kl, c, lim, tau_t)
    notes.append(note)
    tops = [
        f"{n} {v:.4g} rad/s"
        for n, v in (("wheel", lim.wheel_speed_max), ("turntable", lim.turntable_speed_max))
        if math.isfinite(v)
    ]
    if tops and c.motor_speed_line:
        notes.append(
            "commands kept on the motors' torque-speed lines at the measured shaft "
            f"speeds (top speeds {', '.join(tops)} at the shafts)"
        )
    if math.isfinite(lim.turntable_speed_max) and c.momentum_dump:
        notes.append(
            f"momentum dumps: the turntable is braked while the yaw is stuck and it "
            f"spins above {c.momentum_dump:g} x its top speed"
        )
    if math.isfinite(lim.turntable_speed_max) and c.momentum_dump and c.heading_hop:
        F = c.design_friction * friction_scale(p)
        L, ts, _ = hop_momentum(p, lim, c, F)
        _, ts5, td5 = hop_momentum(p, lim, c, 5.0 * F)
        notes.append(
            f"heading turns in hops of at most {c.heading_hop:g} rad, the next once "
            f"the turntable is below {c.hop_ready:g} x its top speed (it holds "
            f"{L:.3g} N m s: a hop may slip {ts:.3g} s at the design friction "
            f"{F:.3g} N m, {ts5:.3g} s at 5 x it, where a dump empties it in "
            f"{td5:.3g} s)"
        )
    elif math.isfinite(lim.turntable_speed_max) and c.heading_rate:
        notes.append(
            f"heading reference slewed at {c.heading_rate:g} rad/s (a turn without "
            "the wrong-way kick of a step)"
        )
    Ym = np.array([_yaw_row(p, W) for W in knots])
    Kw = longitudinal_gain(p, c, lim, tau_w)[0]
    notes += [
        f"schedule over {lo:.3g}-{hi:.3g} rad/s ({c.speed_range[0]:g}-{c.speed_range[1]:g} m/s "
        f"forward), {c.knots} geometric knots",
        f"torque allowance: the continuous torques {lim.wheel_continuous:.3g} N m (wheel), "
        f"{lim.turntable_continuous:.3g} N m (turntable); motor limits {lim.basis}",
        f"roll allowance {c.roll:g} rad sets the yaw-rate allowance through the roll "
        "coupling at each wheel speed",
    ]
    mg = _margins(p, knots, Kl, Kw, (tau_w, tau_t), c.sample_period) if margins else []
    return AutoDesign(
        params=p,
        motors=lim,
        time_constants=(tau_w, tau_t),
        choices=c,
        knots=knots,
        lateral_gains=Kl,
        recovery_gains=Kr,
        yaw_model=Ym,
        longitudinal_gain=Kw,
        margins=tuple(mg),
        notes=tuple(notes),
    )


# ---------------------------------------------------------------------- files


def dumps_design(d: AutoDesign) -> str:
    """The design as TOML: ``[robust]`` settings and tables, ``[parameters]``, ``[motors]``."""
    from unicyclist.params import dumps

    def arr(a: Any) -> str:
        a = np.asarray(a, float)
        if a.ndim == 1:
            return "[" + ", ".join(repr(float(v)) for v in a) + "]"
        return "[\n" + ",\n".join("  " + arr(r) for r in a) + ",\n]"

    c = d.choices
    lines = ["# robust riding controller designed by `unicyclist design --auto`"]
    for n in d.notes:
        lines.append(f"# - {n}")
    lines.append("[robust]")
    lines.append(f"sample_period = {c.sample_period!r}")
    lines.append(f"time_constants = {arr(d.time_constants)}  # wheel, turntable motor lag, s")
    lines.append(f"knots = {arr(d.knots)}  # wheel speeds, rad/s")
    lines.append(f"lateral_gains = {arr(d.lateral_gains)}  # {', '.join(LATERAL_STATES)}")
    lines.append(f"recovery_gains = {arr(d.recovery_gains)}")
    lines.append(f"yaw_model = {arr(d.yaw_model)}  # a_pd, a_yy, b_t, b_f, r_phi, r_yaw, r_t")
    lines.append(
        f"longitudinal_gain = {arr(d.longitudinal_gain)}  # {', '.join(LONGITUDINAL_STATES)}"
    )
    lines.append("[robust.choices]")
    for k, v in asdict(c).items():
        lines.append(f"{k} = {arr(v) if isinstance(v, tuple) else repr(v)}")
    for m in d.worst_margins().values():
        lines.append(
            f"# margins at {m.point} (worst knot, {m.wheel_speed:.3g} rad/s): gain "
            f"{m.gain_down:.3g}-{m.gain_up:.3g}, phase {m.phase_deg:.3g} deg, disk alpha "
            f"{m.disk_alpha:.3g}"
        )
    text = "\n".join(lines) + "\n"
    text += dumps(d.params)
    text += d.motors.dumps()
    return text


def design_tables(d: AutoDesign) -> dict[str, Any]:
    """The design as the TOML tables :func:`dumps_design` writes (``robust``,
    ``parameters``, ``motors``), plain data that :func:`design_from_tables` reads back
    exactly (every number is written with ``repr``)."""
    return tomllib.loads(dumps_design(d))


def _table_array(rb: dict[str, Any], key: str, shape: tuple[int, ...], source: str) -> Matrix:
    if key not in rb:
        raise DesignError(
            f"{source}: [robust] lacks {key!r} (write the file with "
            "`unicyclist design --auto --out`)"
        )
    try:
        a = np.asarray(rb[key], float)
    except (TypeError, ValueError):
        raise DesignError(f"{source}: [robust] {key} is not a table of numbers") from None
    if a.size != int(np.prod(shape)):
        raise DesignError(
            f"{source}: [robust] {key} has {a.size} numbers; expected "
            f"{' x '.join(str(n) for n in shape)}"
        )
    if not np.all(np.isfinite(a)):
        raise DesignError(f"{source}: [robust] {key} must hold finite numbers")
    return a.reshape(shape)


_ROBUST_KEYS = (
    "sample_period",
    "choices",
    "knots",
    "lateral_gains",
    "recovery_gains",
    "yaw_model",
    "longitudinal_gain",
    "time_constants",
)
"""The keys a design file's ``[robust]`` table may hold (what :func:`dumps_design` writes)."""


def _check_robust_keys(rb: dict[str, Any], source: str) -> None:
    import difflib

    for k in rb:
        if k not in _ROBUST_KEYS:
            close = difflib.get_close_matches(k, _ROBUST_KEYS, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DesignError(f"{source}: unknown key robust.{k}{hint}")


def design_from_tables(data: dict[str, Any], *, source: str = "<design>") -> AutoDesign:
    """The design held by the ``robust``, ``parameters`` and ``motors`` tables of a
    design file (margins are not stored: :func:`with_margins` computes them).

    Parameters
    ----------
    data
        The file's TOML tables.
    source
        Where they come from (named in every error).

    Returns
    -------
    AutoDesign

    Raises
    ------
    DesignError, ParameterError
        One line naming the file, the table or key and what was expected.
    """
    from unicyclist.params import loads_motor_limits

    rb = data.get("robust")
    if rb is None:
        raise DesignError(
            f"{source}: no [robust] table (write one with `unicyclist design --auto`)"
        )
    if not isinstance(rb, dict):
        raise DesignError(f"{source}: [robust] must be a table, not {type(rb).__name__}")
    _check_robust_keys(rb, source)
    if "parameters" not in data:
        raise DesignError(f"{source}: no [parameters] table (the robot the design is for)")
    params = Parameters.from_dict(data["parameters"], source=source)
    motors = None
    if "motors" in data:
        import tomli_w

        motors = loads_motor_limits(tomli_w.dumps({"motors": data["motors"]}), source=source)
    ch = rb.get("choices", {})
    if not isinstance(ch, dict):
        raise DesignError(f"{source}: [robust.choices] must be a table")
    ch = dict(ch)
    allowed = [f.name for f in fields(AutoChoices)]
    for k in ch:
        if k not in allowed:
            import difflib

            close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DesignError(f"{source}: unknown key robust.choices.{k}{hint}")
    ch.setdefault("motor_speed_line", 0.0)  # a file from before the controller kept it
    ch.setdefault("momentum_dump", 0.0)  # a file from before the controller dumped
    ch.setdefault("heading_rate", 0.0)  # a file from before the reference slewed
    ch.setdefault("dump_held_torque", 0.0)  # a file from before the dump's slip test
    ch.setdefault("heading_hop", 0.0)  # a file from before the turns in hops
    for k in ("speed_range", "recovery_roll"):
        if k in ch:
            if not isinstance(ch[k], list) or len(ch[k]) != 2:
                raise DesignError(f"{source}: robust.choices.{k} = {ch[k]!r}: expected [lo, hi]")
            ch[k] = tuple(ch[k])
    if "sample_period" in rb:
        sp = rb["sample_period"]
        if isinstance(sp, bool) or not isinstance(sp, int | float):
            raise DesignError(f"{source}: robust.sample_period = {sp!r} is not a number, s")
        ch.setdefault("sample_period", sp)
        if ch["sample_period"] != rb["sample_period"]:
            raise DesignError(
                f"{source}: robust.sample_period = {rb['sample_period']!r} differs from "
                f"robust.choices.sample_period = {ch['sample_period']!r}"
            )
    try:
        choices = AutoChoices(**ch)
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None
    raw_knots = rb.get("knots")
    n = len(raw_knots) if isinstance(raw_knots, list) else 0
    if n < 2:
        raise DesignError(
            f"{source}: [robust] knots = {raw_knots!r}: expected at least two wheel speeds, rad/s"
        )
    knots = _table_array(rb, "knots", (n,), source)
    if not (np.all(knots > 0) and np.all(np.diff(knots) > 0)):
        raise DesignError(f"{source}: [robust] knots must be positive and increasing, rad/s")
    Kl = _table_array(rb, "lateral_gains", (n, len(LATERAL_STATES)), source)
    Kr = _table_array(rb, "recovery_gains", (n, len(LATERAL_STATES)), source)
    Ym = _table_array(rb, "yaw_model", (n, 7), source)
    Kw = _table_array(rb, "longitudinal_gain", (len(LONGITUDINAL_STATES),), source)
    tc = _table_array(rb, "time_constants", (2,), source) if "time_constants" in rb else (0, 0)
    if any(t < 0 for t in tc):
        raise DesignError(
            f"{source}: [robust] time_constants = {[float(t) for t in tc]!r} s must be >= 0"
        )
    return AutoDesign(
        params=params,
        motors=motor_limits(params, motors),
        time_constants=(float(tc[0]), float(tc[1])),
        choices=choices,
        knots=knots,
        lateral_gains=Kl,
        recovery_gains=Kr,
        yaw_model=Ym,
        longitudinal_gain=Kw,
    )


def loads_design(text: str, *, source: str = "<design>") -> AutoDesign:
    """The design in the TOML text of a design file (see :func:`design_from_tables`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{source}: not a valid TOML file ({exc})") from None
    return design_from_tables(data, source=source)


def load_design(path: str | Path) -> AutoDesign:
    """Read a design file written by :func:`dumps_design` (margins are not stored).

    Raises
    ------
    DesignError, ParameterError
        An unreadable or malformed file (one line naming the file and what is wrong).
    """
    from unicyclist.params import read_input_text

    pth = Path(path)
    text = read_input_text(pth, "design file", error=DesignError)
    return loads_design(text, source=str(pth))


def with_margins(d: AutoDesign) -> AutoDesign:
    """``d`` with the margins of its implemented loops (sampled, with the motor lags of
    its design model) at every knot, computed from its stored gains.

    Parameters
    ----------
    d
        A design, e.g. read by :func:`load_design`.

    Returns
    -------
    AutoDesign

    Raises
    ------
    DesignError
        When a loop of the design is unstable on its own robot.
    """
    mg = _margins(
        d.params, d.knots, d.lateral_gains, d.longitudinal_gain, d.time_constants, d.sample_period
    )
    return replace(d, margins=tuple(mg))
