"""The mission supervisor: the whole ride, rest to riding and back, in one compiled step.

A robot that rides must also stand, start, stop and stand again. :class:`MissionSupervisor`
joins the two controllers the toolkit makes for a robot into one controller with the
references of the riding controller (``psi_c``, ``Omega_c``):

* **hold** (``Omega_c`` within ``rest`` of zero): the learned station policy
  (:mod:`unicyclist.controllers.policy`) holds the robot at rest where it stands;
* **ride** (``Omega_c`` beyond ``rest``): the robust riding controller
  (:mod:`unicyclist.controllers.robust`) rides at the commanded wheel speed and heading.
  Its speed reference does not jump: it moves towards the command at most ``accel`` per
  second away from standstill and ``decel`` towards it. A start (from a hold) first heads for at least ``start_speed`` in the commanded
  direction, since the riding controller has little roll authority at walking pace, and
  follows the command once the measured wheel speed has reached nine tenths of it: the
  robot is then **under way**, and the heading commands count from its heading at that
  moment;
* **stop** (``Omega_c`` back within ``rest``): the speed reference ramps to zero and the
  station policy takes over once the measured wheel speed is within ``hand_speed`` and the
  roll within ``hand_roll``; a command to ride again before then rides again.

At each switch the controller taking over starts from the measurements, not from where it
left off: a start resets the riding controller's state to its initial state with the
wheel-speed estimate, the roll and pitch estimates and the heading reference set to what
is measured and its motor models to the commands the policy last gave; a handover to the
policy starts a new hold (its dead-reckoned offset zero: the hold point is where the stop
ended). Every branch costs a fixed amount of work: one call of one of the two steps and a
few comparisons.

Flat arrays (declared layouts): the constants are :data:`CONSTANTS`, then the riding
controller's constants (at ``C_RIDE``), the policy's (at ``C_HOLD``) and the riding
controller's initial state (at ``C_RIDE_Z0``); the state is :data:`STATE`, then the
riding controller's state (at ``Z_RIDE``) and the policy's (at ``Z_HOLD``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist import checks
from unicyclist.controllers import policy as _policy
from unicyclist.controllers import robust as _robust
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.errors import ControllerError
from unicyclist.layout import Field, Layout

__all__ = [
    "CONSTANTS",
    "MODES",
    "STATE",
    "MissionSupervisor",
    "mission_kernel",
    "mission_step",
]

Array = NDArray[np.float64]

MODES: tuple[str, ...] = ("hold", "ride", "stop")
"""The supervisor's modes, by their code in the state's ``mode``."""
HOLD, RIDE, STOP = 0, 1, 2

CONSTANTS = Layout(
    "mission_constants",
    [
        Field("T", unit="s", doc="sample period"),
        Field("I_OM", unit="-", doc="position of Omega in y"),
        Field("I_TH", unit="-", doc="position of theta in y"),
        Field("I_PHI", unit="-", doc="position of phi in y"),
        Field("I_PSI", unit="-", doc="position of psi in y"),
        Field("REST", unit="rad/s", doc="|Omega_c| at or below which the mission asks for rest"),
        Field("START_SPEED", unit="rad/s", doc="least wheel speed a start heads for"),
        Field("ACCEL", unit="rad/s^2", doc="largest rate of the speed reference away from 0"),
        Field("DECEL", unit="rad/s^2", doc="largest rate of the speed reference towards 0"),
        Field("HAND_SPEED", unit="rad/s", doc="|Omega| within which a stop hands over"),
        Field("HAND_ROLL", unit="rad", doc="|phi| within which a stop hands over"),
        Field("C_RIDE", unit="-", doc="offset of the riding controller's constants"),
        Field("C_HOLD", unit="-", doc="offset of the station policy's constants"),
        Field("C_RIDE_Z0", unit="-", doc="offset of the riding controller's initial state"),
        Field("Z_RIDE", unit="-", doc="offset of the riding controller's state in z"),
        Field("N_RIDE", unit="-", doc="size of the riding controller's state"),
        Field("Z_HOLD", unit="-", doc="offset of the station policy's state in z"),
        Field("N_HOLD", unit="-", doc="size of the station policy's state"),
    ],
)
"""Header of the supervisor's constant vector (the packed controllers' blocks follow)."""
C_T = CONSTANTS.at("T")
C_I_OM = CONSTANTS.at("I_OM")
C_I_TH = CONSTANTS.at("I_TH")
C_I_PHI = CONSTANTS.at("I_PHI")
C_I_PSI = CONSTANTS.at("I_PSI")
C_REST = CONSTANTS.at("REST")
C_START = CONSTANTS.at("START_SPEED")
C_ACCEL = CONSTANTS.at("ACCEL")
C_DECEL = CONSTANTS.at("DECEL")
C_HAND_W = CONSTANTS.at("HAND_SPEED")
C_HAND_PHI = CONSTANTS.at("HAND_ROLL")
C_RIDE = CONSTANTS.at("C_RIDE")
C_HOLD = CONSTANTS.at("C_HOLD")
C_RIDE_Z0 = CONSTANTS.at("C_RIDE_Z0")
C_Z_RIDE = CONSTANTS.at("Z_RIDE")
C_N_RIDE = CONSTANTS.at("N_RIDE")
C_Z_HOLD = CONSTANTS.at("Z_HOLD")
C_N_HOLD = CONSTANTS.at("N_HOLD")

STATE = Layout(
    "mission_state",
    [
        Field("mode", unit="-", doc="0 hold, 1 ride, 2 stop (MODES)"),
        Field("speed_reference", unit="rad/s", doc="the riding controller's Omega_c"),
        Field("started", unit="-", doc="1 once a start is under way (reached its start speed)"),
        Field("switches", unit="-", doc="mode changes so far"),
        Field("primed", unit="-", doc="1 once the first sample has run"),
        Field(
            "heading_origin",
            unit="rad",
            doc="psi where the ride got under way (psi_c counts from it)",
        ),
    ],
)
"""The supervisor's own states (the packed controllers' follow)."""
Z_MODE = STATE.at("mode")
Z_REF = STATE.at("speed_reference")
Z_STARTED = STATE.at("started")
Z_SWITCHES = STATE.at("switches")
Z_ORIGIN = STATE.at("heading_origin")
Z_PRIMED = STATE.at("primed")
# the packed controllers' entries the switches set (frozen for numba)
_RZ_W = _robust.Z_W
_RZ_PHI = _robust.Z_PHI
_RZ_TH = _robust.Z_TH
_RZ_PSIR = _robust.Z_PSIR
_RZ_IPSI = _robust.Z_IPSI
_RZ_AW = _robust.Z_AW
_RZ_AT = _robust.Z_AT
_PZ_CMD = _policy.STATE.at("command")


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _start_ride(z, y, c, r1):  # pragma: no cover - compiled
    """Reset the riding controller's state for a start from the measurements (``r1``: the
    commanded wheel speed)."""
    zr = int(c[C_Z_RIDE])
    n = int(c[C_N_RIDE])
    c0 = int(c[C_RIDE_Z0])
    zh = int(c[C_Z_HOLD])
    for i in range(n):
        z[zr + i] = c[c0 + i]
    z[zr + _RZ_W] = y[int(c[C_I_OM])]
    z[zr + _RZ_PHI] = y[int(c[C_I_PHI])]
    z[zr + _RZ_TH] = y[int(c[C_I_TH])]
    z[zr + _RZ_PSIR] = y[int(c[C_I_PSI])]
    z[zr + _RZ_AW] = z[zh + _PZ_CMD]
    z[zr + _RZ_AT] = z[zh + _PZ_CMD + 1]
    om = y[int(c[C_I_OM])]
    # from the wheel's speed if it rolls the commanded way, else from standstill (the
    # wheel swings both ways in a hold)
    z[Z_REF] = om if om * r1 > 0.0 else 0.0
    z[Z_STARTED] = 0.0
    z[Z_ORIGIN] = y[int(c[C_I_PSI])]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _start_hold(z, c):  # pragma: no cover - compiled
    """A new hold: the policy's state zeroed (hold point here, first call now)."""
    zh = int(c[C_Z_HOLD])
    for i in range(int(c[C_N_HOLD])):
        z[zh + i] = 0.0
    z[Z_REF] = 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _speed_target(z, y, c, want):  # pragma: no cover - compiled
    """Where the speed reference heads this sample (ride: the command, a start first at
    least the start speed; stop: zero)."""
    if int(z[Z_MODE]) == STOP:
        return 0.0
    v0 = c[C_START]
    if z[Z_STARTED] == 0.0:
        om = y[int(c[C_I_OM])]
        if abs(om) >= 0.9 * v0 and want * om > 0:
            # under way: the heading commands count from here, where the start's yaw
            # (the riding controller catching the roll at low speed) has ended
            z[Z_STARTED] = 1.0
            zr = int(c[C_Z_RIDE])
            psi = y[int(c[C_I_PSI])]
            z[Z_ORIGIN] = psi
            z[zr + _RZ_PSIR] = psi
            z[zr + _RZ_IPSI] = 0.0
        elif abs(want) < v0:
            return v0 if want > 0.0 else -v0
    return want


@nb.njit(cache=True, nogil=True, error_model="numpy")
def mission_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the supervisor (see the module docstring); writes ``u``, updates
    ``z``. References ``r``: ``psi_c``, ``Omega_c``."""
    mode = int(z[Z_MODE])
    if z[Z_PRIMED] == 0.0:
        # a run bound rolling (a ride) starts its speed reference at the measured wheel
        # speed: a batch of rides shares one initial state, not one speed
        z[Z_PRIMED] = 1.0
        if mode == RIDE:
            z[Z_REF] = y[int(c[C_I_OM])]
    want = r[1]
    rest = abs(want) <= c[C_REST]
    new = mode
    if mode == HOLD and not rest:
        _start_ride(z, y, c, want)
        new = RIDE
    elif mode == RIDE and rest:
        new = STOP
    elif mode == STOP and not rest:
        new = RIDE
    elif (
        mode == STOP
        and abs(y[int(c[C_I_OM])]) <= c[C_HAND_W]
        and abs(y[int(c[C_I_PHI])]) <= c[C_HAND_PHI]
    ):
        _start_hold(z, c)
        new = HOLD
    if new != mode:
        z[Z_MODE] = new
        z[Z_SWITCHES] += 1.0
    zr = int(c[C_Z_RIDE])
    zh = int(c[C_Z_HOLD])
    if new == HOLD:
        _policy.policy_kernel(
            t, z[zh : zh + int(c[C_N_HOLD])], y, c[int(c[C_HOLD]) : int(c[C_RIDE_Z0])], u
        )
        return
    target = _speed_target(z, y, c, want)
    ref = z[Z_REF]
    up = abs(target) > abs(ref) and target * ref >= 0.0  # away from standstill
    step = (c[C_ACCEL] if up else c[C_DECEL]) * c[C_T]
    ref = min(ref + step, target) if target > ref else max(ref - step, target)
    z[Z_REF] = ref
    rr = np.empty(2)
    rr[0] = r[0] + z[Z_ORIGIN]
    rr[1] = ref
    _robust.robust_kernel(
        t, z[zr : zr + int(c[C_N_RIDE])], y, rr, c[int(c[C_RIDE]) : int(c[C_HOLD])], u
    )


@nb.cfunc(CONTROLLER_SIG, cache=True)
def mission_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The supervisor's step for the sampled-data engine."""
    mission_kernel(t, z, y, r, c, u)


@dataclass(frozen=True)
class MissionSupervisor:
    """The whole ride of one robot: its station policy and its robust riding controller.

    Parameters
    ----------
    riding : RobustController
        The riding controller (:class:`unicyclist.controllers.robust.RobustController`).
    station : StationPolicy
        The station policy (:class:`unicyclist.controllers.policy.StationPolicy`), made
        for the same robot at the same sample period.
    rest : float
        ``|Omega_c|`` at or below which the mission asks for rest, rad/s (default: a
        hundredth of the riding design's lowest knot).
    start_speed : float
        The least wheel speed a start heads for, rad/s (default: six times the lowest
        knot of the riding design, at most its highest).
    accel : float
        Largest rate of the speed reference away from standstill, rad/s^2 (default: the
        start speed per second).
    decel : float
        Largest rate towards standstill, rad/s^2 (default: half the riding design's lowest
        knot per second). Slowing down pitches the body back, and the riding controller,
        designed upright, loses its roll at decelerations several times this (the thesis
        robot from 10 rad/s: 0 of 6 rides fall at 0.3 rad/s^2, 2 of 6 at 1 rad/s^2).
    hand_speed : float
        ``|Omega|`` within which a stop hands over to the policy, rad/s (default: twice
        the riding design's lowest knot). The policy was trained at rest: handed a
        robot still rolling at four times the lowest knot it brakes hard and loses it.
    hand_roll : float
        ``|phi|`` within which a stop hands over, rad (default 0.02).
    """

    riding: Any
    station: Any
    rest: float | None = None
    start_speed: float | None = None
    accel: float | None = None
    decel: float | None = None
    hand_speed: float | None = None
    hand_roll: float = 0.02
    name: str = "mission"

    def __post_init__(self) -> None:
        T = float(self.riding.sample_period)
        if not math.isclose(T, float(self.station.sample_period), rel_tol=1e-9):
            raise ControllerError(
                f"the mission's station policy runs at {self.station.sample_period:g} s, "
                f"its riding controller at {T:g} s: make both for one sample period"
            )
        knots = np.asarray(self.riding.design.knots, dtype=float)
        lo, hi = float(knots.min()), float(knots.max())
        start = min(6.0 * lo, hi) if self.start_speed is None else self.start_speed
        values = {
            "rest": 0.01 * lo if self.rest is None else self.rest,
            "start_speed": start,
            "accel": start if self.accel is None else self.accel,
            "decel": 0.5 * lo if self.decel is None else self.decel,
            "hand_speed": 2.0 * lo if self.hand_speed is None else self.hand_speed,
            "hand_roll": self.hand_roll,
        }
        for key, v in values.items():
            if key == "rest":
                v = checks.nonnegative(f"mission {key}", v, error=ControllerError)
            else:
                v = checks.positive(f"mission {key}", v, error=ControllerError)
            object.__setattr__(self, key, float(v))
        if self.rest >= self.start_speed:  # type: ignore[operator]
            raise ControllerError(
                f"mission rest = {self.rest:g} rad/s must be below its start speed "
                f"{self.start_speed:g} rad/s"
            )

    @property
    def sample_period(self) -> float:
        return float(self.riding.sample_period)

    @property
    def params(self) -> Any:
        """The robot both controllers were made for."""
        return self.riding.design.params

    def constants(self, plant: Any) -> Array:
        """The constant vector of :func:`mission_step` for ``plant``."""
        ride = self.riding.bind(plant)
        hold = self.station.bind(plant)
        names = tuple(plant.state_names)
        head = CONSTANTS.zeros()
        n0 = CONSTANTS.size
        head[C_T] = self.sample_period
        for k, s in ((C_I_OM, "Omega"), (C_I_TH, "theta"), (C_I_PHI, "phi"), (C_I_PSI, "psi")):
            head[k] = names.index(s)
        head[C_REST] = self.rest
        head[C_START] = self.start_speed
        head[C_ACCEL] = self.accel
        head[C_DECEL] = self.decel
        head[C_HAND_W] = self.hand_speed
        head[C_HAND_PHI] = self.hand_roll
        head[C_RIDE] = n0
        head[C_HOLD] = n0 + ride.constants.size
        head[C_RIDE_Z0] = head[C_HOLD] + hold.constants.size
        head[C_Z_RIDE] = STATE.size
        head[C_N_RIDE] = ride.initial_state.size
        head[C_Z_HOLD] = STATE.size + ride.initial_state.size
        head[C_N_HOLD] = hold.initial_state.size
        return np.ascontiguousarray(
            np.concatenate([head, ride.constants, hold.constants, ride.initial_state])
        )

    def bind(self, plant: Any) -> BoundController:
        """A :class:`~unicyclist.controllers.interface.BoundController` for ``plant``.

        A run starts in a hold on a plant at rest; on a plant rolling at its operating
        point (``plant.wheel_speed``, a ride) it starts under way, riding: then, while the
        speed command holds, it commands what the riding controller alone would (its
        speed reference starts at the wheel speed measured at the first sample)."""
        self.station.check_robot(self.params, "the mission's station policy")
        c = self.constants(plant)
        ride = self.riding.bind(plant)
        hold = self.station.bind(plant)
        head = STATE.zeros()
        W = float(plant.wheel_speed)
        if abs(W) > float(self.rest):  # type: ignore[arg-type]
            head[Z_MODE] = RIDE
            head[Z_REF] = W
            head[Z_STARTED] = 1.0
        z0 = np.concatenate([head, ride.initial_state, hold.initial_state])
        return BoundController(
            name=self.name,
            step=mission_step,
            constants=c,
            initial_state=z0,
            state_names=STATE.names,
            reference_names=_robust.REFERENCE_NAMES,
            description=self.to_dict(),
            state_layout=STATE,
        )

    def exercise(self, wheel_speed: float) -> dict[str, Any]:
        """A short mission from rest through every mode (hold 2 s, ride 6 s at
        ``wheel_speed`` (at least the start speed) with a 0.3 rad heading change at 4 s,
        stop, hold 2 s): what the firmware export's test vectors ride, so that the C is
        checked in each mode and across each switch.

        Returns
        -------
        dict
            ``references`` (``Omega_c``, ``psi_c`` as functions of time), ``duration``
            (s) and ``initial`` (plant states by name).
        """
        assert self.start_speed is not None and self.decel is not None
        assert self.hand_speed is not None
        W = max(abs(float(wheel_speed)), self.start_speed)
        stop = 8.0
        duration = stop + max(W - self.hand_speed, 0.0) / self.decel + 4.0

        def omega(t: Any) -> Any:
            t = np.asarray(t, dtype=float)
            return np.where((t >= 2.0) & (t < stop), W, 0.0)

        def psi(t: Any) -> Any:
            return 0.3 * (np.asarray(t, dtype=float) >= 4.0)

        return {
            "references": {"Omega_c": omega, "psi_c": psi},
            "duration": float(duration),
            "initial": {"Omega": 0.0, "phi": 0.005},
        }

    def to_dict(self) -> dict[str, Any]:
        """What a result file records of the supervisor."""
        return {
            "name": self.name,
            "type": "mission supervisor: station policy at rest, robust controller riding",
            "sample_period": self.sample_period,
            "rest": self.rest,
            "start_speed": self.start_speed,
            "accel": self.accel,
            "decel": self.decel,
            "hand_speed": self.hand_speed,
            "hand_roll": self.hand_roll,
            "riding": self.riding.to_dict(),
            "station": self.station.summary(),
        }
