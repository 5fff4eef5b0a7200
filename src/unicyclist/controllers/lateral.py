"""The discrete lateral LQG controller with heading loop, fixed or gain-scheduled, and the
compiled pieces every lateral controller shares (chapters 4.8, 5 and 6).

Each sample the controller looks the reduced discrete model (Phi, Gamma on
[phi_dot, phi, psi_dot]), the LQ gain g and the Kalman gain up at the *measured* wheel
speed (figure 5.3.2), corrects the estimate with the measurements, applies the turntable
motor torque

    Gamma_t[k] = -g x_hat[k] + K_psi (psi_c[k] - psi[k])            (4.8.2, 5.3)

and predicts the next estimate with it. With :meth:`ScheduledLQG.fixed` the gains are
frozen at one design wheel speed instead. A longitudinal compensator
(:class:`unicyclist.controllers.lti.LinearController` driving Gamma_w) may be packed
behind it in the same step, so that a nonlinear plant is balanced in pitch as well.

The shared compiled pieces, used by :func:`scheduled_lqg_kernel` and by the bang-bang
controller (:mod:`unicyclist.controllers.bangbang`), each written once:

* :func:`gains_at`: the 24 reduced gains at a wheel speed (fixed, or the cubic spline
  in log(Omega) of :class:`unicyclist.design.schedule.GainSchedule`);
* :func:`measured_wheel_speed` and :func:`read_lateral`: the measurements;
* :func:`kalman_correct` and :func:`kalman_predict`: the Kalman filter's measurement and
  time updates, in filter or predictor form;
* :func:`lqg_command`: the control law above;
* :func:`longitudinal_behind`: the packed longitudinal compensator.

Their plain-Python counterparts, against which they are tested, are in
:mod:`unicyclist.controllers.reference`.

Constant vector ``c`` (float64): the header :data:`CONSTANTS` (the shared lateral header
:data:`unicyclist.controllers.header.LATERAL_CONSTANTS`, offsets ``C_*``; nothing of this
controller's own), then at ``C_GAINS`` the gains: fixed, the :data:`NG` numbers of
:func:`gain_vector` (layout :data:`GAIN_LAYOUT`, offsets ``G_*``: Phi_r 3x3 row by row,
Gamma_r 3, g 3, H 3x3 row by row); scheduled, ``ln(knots)`` (K) followed by the spline
coefficients, shape (4, K-1, NG) in C order. Then, at ``C_LONG``, the constants of
:func:`unicyclist.controllers.lti.lti_step`. The tables of every layout are in
``docs/layouts.md`` (:func:`unicyclist.controllers.layouts`).

State ``z``: :data:`STATE` (names :data:`STATE_NAMES`), then the packed longitudinal
compensator's state.
References ``r``: ``psi_c``, then the longitudinal compensator's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist import states
from unicyclist.controllers.header import (
    C_FORM,
    C_GAINS,
    C_IGT,
    C_IOM,
    C_IPD,
    C_IPHI,
    C_IPSI,
    C_IYAW,
    C_KPSI,
    C_LONG,
    C_LONG_NR,
    C_LONG_NZ,
    C_NK,
    C_NU,
    C_OMOFF,
    C_SCHED,
    G_GAMMA,
    G_H,
    G_LQR,
    G_PHI,
    GAIN_LAYOUT,
    LATERAL_CONSTANTS,
    LATERAL_STATE,
    NG,
    Z_GC,
    Z_PSIC,
    Z_XP,
)
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.controllers.lti import C_NV as LTI_NV
from unicyclist.controllers.lti import LinearController, lti_accumulate, pack_behind
from unicyclist.design.schedule import GainSchedule, ScheduledGains, design_point
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import ControllerError
from unicyclist.layout import Field, Layout
from unicyclist.params import Parameters

__all__ = [
    "CONSTANTS",
    "GAIN_LAYOUT",
    "HEADER",
    "NG",
    "STATE",
    "STATE_NAMES",
    "LateralBinding",
    "ScheduledLQG",
    "fixed_point",
    "gain_vector",
    "gains_at",
    "kalman_correct",
    "kalman_predict",
    "lateral_header",
    "lqg_command",
    "measured_wheel_speed",
    "read_lateral",
    "reduced_model",
    "scheduled_lqg_kernel",
    "scheduled_lqg_step",
]

Matrix = NDArray[np.float64]

# ----------------------------------------------------------------------- layouts

CONSTANTS = LATERAL_CONSTANTS.extend("scheduled_lqg_constants", [])
"""Header of the scheduled LQG's constant vector: the shared lateral header, nothing of
its own; the gains follow at ``GAINS``."""
HEADER = CONSTANTS.size

_N5 = len(states.LATERAL_HEADING_STATES)
_RED = states.index(states.LATERAL_HEADING_STATES, *states.LATERAL_REDUCED_STATES)
SEL = np.array(
    [i * _N5 + j for i in _RED for j in _RED]
    + [_N5 * _N5 + i for i in _RED]
    + [_N5 * _N5 + _N5 + j for j in range(3)]
    + [_N5 * _N5 + _N5 + 3 + k for k in range(9)],
    dtype=np.int64,
)
"""Positions of the reduced Phi (3x3), Gamma (3), g (3), H (3x3) in
:data:`unicyclist.design.schedule.ELEMENT_NAMES` (the order of :data:`GAIN_LAYOUT`)."""
assert SEL.size == NG

STATE = LATERAL_STATE.extend(
    "scheduled_lqg_state",
    [
        Field(
            "schedule_speed",
            unit="rad/s",
            doc="measured wheel speed the gains were looked up at (then clamped)",
        )
    ],
)
"""The scheduled LQG controller's own states (a packed longitudinal compensator's follow)."""
STATE_NAMES: tuple[str, ...] = STATE.names
NS = STATE.size
Z_WS = STATE.at("schedule_speed")

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")

# ----------------------------------------------------------------------- compiled pieces


@_jit
def gains_at(c, w, out):  # pragma: no cover - compiled
    """The :data:`NG` reduced gains at wheel speed ``w`` (fixed, or the spline schedule),
    written into ``out``; outside the schedule's domain the end values are held."""
    o_k = int(c[C_GAINS])
    if c[C_SCHED] == 0.0:
        for i in range(NG):
            out[i] = c[o_k + i]
        return
    K = int(c[C_NK])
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


@_jit
def measured_wheel_speed(c, y):  # pragma: no cover - compiled
    """The wheel speed the gains are looked up at: the measured Omega (plus the
    operating speed on a linear plant, whose Omega is a perturbation)."""
    w = c[C_OMOFF]
    if c[C_IOM] >= 0.0:
        w += y[int(c[C_IOM])]
    return w


@_jit
def read_lateral(c, y, yr):  # pragma: no cover - compiled
    """Measured [phi_dot, phi, psi_dot] into ``yr``."""
    yr[0] = y[int(c[C_IPD])]
    yr[1] = y[int(c[C_IPHI])]
    yr[2] = y[int(c[C_IYAW])]


@_jit
def kalman_correct(c, g, xp, yr, inn, xh):  # pragma: no cover - compiled
    """Measurement update: innovation ``inn = y - x_hat[k|k-1]`` and the estimate the
    control law uses, ``xh = x_hat[k|k] = xp + M inn`` (filter form) or ``xp``
    (predictor form)."""
    for i in range(3):
        inn[i] = yr[i] - xp[i]
    for i in range(3):
        s = xp[i]
        if c[C_FORM] == 0.0:
            for j in range(3):
                s += g[G_H + 3 * i + j] * inn[j]  # x_hat[k|k] = x_hat[k|k-1] + M (y - x_hat)
        xh[i] = s


@_jit
def lqg_command(c, g, xh, psi_c, psi):  # pragma: no cover - compiled
    """4.8.2: Gamma_t = -g x_hat + K_psi (psi_c - psi)."""
    return -(g[G_LQR] * xh[0] + g[G_LQR + 1] * xh[1] + g[G_LQR + 2] * xh[2]) + c[C_KPSI] * (
        psi_c - psi
    )


@_jit
def kalman_predict(c, g, xh, inn, u, xp):  # pragma: no cover - compiled
    """Time update ``xp = x_hat[k+1|k] = Phi_r xh + Gamma_r u`` (predictor form:
    ``+ L inn``)."""
    for i in range(3):
        s = g[G_GAMMA + i] * u
        for j in range(3):
            s += g[G_PHI + 3 * i + j] * xh[j]
        if c[C_FORM] != 0.0:
            for j in range(3):
                s += g[G_H + 3 * i + j] * inn[j]  # predictor form: + L (y - x_hat[k|k-1])
        xp[i] = s


@_jit
def longitudinal_behind(z, ns, y, r, c, u):  # pragma: no cover - compiled
    """Run the longitudinal compensator packed at ``c[C_LONG]`` (state at ``z[ns:]``,
    references after psi_c), adding its commands to ``u``."""
    ol = int(c[C_LONG])
    if ol >= 0:
        nz = int(c[C_LONG_NZ])
        nr = int(c[C_LONG_NR])
        nv = int(c[ol + LTI_NV])
        lti_accumulate(z[ns : ns + nz], np.empty(nv), np.empty(nz), y, r[1 : 1 + nr], c[ol:], u)


@_jit
def scheduled_lqg_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the scheduled discrete lateral LQG (layout: module docstring)."""
    for j in range(u.size):
        u[j] = 0.0
    g = np.empty(NG)
    yr = np.empty(3)
    w = measured_wheel_speed(c, y)
    read_lateral(c, y, yr)
    psi = y[int(c[C_IPSI])]
    psi_c = r[0] if r.size > 0 else 0.0
    gains_at(c, w, g)  # Pr(9), Gr(3), g(3), H(9) at the measured wheel speed (5.3)
    xh = np.empty(3)
    inn = np.empty(3)
    xp = z[Z_XP : Z_XP + 3]
    kalman_correct(c, g, xp, yr, inn, xh)
    ut = lqg_command(c, g, xh, psi_c, psi)
    u[int(c[C_IGT])] = ut
    kalman_predict(c, g, xh, inn, ut, xp)
    z[Z_PSIC] = psi_c
    z[Z_GC] = ut
    z[Z_WS] = w
    longitudinal_behind(z, NS, y, r, c, u)


@nb.cfunc(CONTROLLER_SIG, cache=True)
def scheduled_lqg_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The controller step for the sampled-data engine."""
    scheduled_lqg_kernel(t, z, y, r, c, u)


# ----------------------------------------------------------------------- packing


def reduced_model(g: ScheduledGains) -> tuple[Matrix, Matrix]:
    """``(Phi_r, Gamma_r)``: the discrete model on [phi_dot, phi, psi_dot] (3x3, 3).

    Parameters
    ----------
    g : ScheduledGains
        Gains and five-state model at one wheel speed.

    Returns
    -------
    tuple of ndarray
    """
    return g.Phi[np.ix_(_RED, _RED)], g.Gamma[_RED, 0]


def gain_vector(g: ScheduledGains) -> Matrix:
    """The :data:`NG` reduced gains of ``g`` in the layout :data:`GAIN_LAYOUT`.

    Parameters
    ----------
    g : ScheduledGains
        Gains and five-state model at one wheel speed.

    Returns
    -------
    ndarray
    """
    Pr, Gr = reduced_model(g)
    return GAIN_LAYOUT.pack({"PHI": Pr, "GAMMA": Gr, "LQR": g.lqr_gain, "H": g.kalman_gain})


def lateral_header(
    plant: Any,
    who: str,
    *,
    heading_gain: float,
    kalman_form: str,
    gains: ScheduledGains | None,
    schedule: GainSchedule | None,
    longitudinal: LinearController | None,
    layout: Layout = CONSTANTS,
) -> tuple[Matrix, list[Matrix]]:
    """The header (lateral entries filled) and the gain block of the constant vector.

    Parameters
    ----------
    plant : Plant
        The plant bound to (its ``state_names``, ``input_names``, ``kind``,
        ``wheel_speed``).
    who : str
        The controller's description in error messages.
    heading_gain : float
        K_psi, N m / rad.
    kalman_form : str
        ``"filter"`` or ``"predictor"``.
    gains, schedule
        Fixed gains, or the schedule (exactly one of them).
    longitudinal : LinearController or None
        A compensator driving Gamma_w packed behind (its constants appended).
    layout : Layout
        The controller's header: :data:`LATERAL_CONSTANTS` or an extension of it (the
        gain block starts at its end).

    Returns
    -------
    tuple
        ``(header, parts)``: the header (``layout.size`` long, ``C_LONG`` set) and the
        list ``[header, gains, longitudinal constants]`` whose concatenation is ``c``.

    Raises
    ------
    ControllerError
        When the plant lacks a state or input the controller needs.
    """
    names = tuple(plant.state_names)
    for need in ("phi_dot", "phi", "psi_dot", "psi"):
        if need not in names:
            raise ControllerError(
                f"{who} measures {need!r}, which the {plant.kind} plant "
                f"does not have (states: {', '.join(names)})"
            )
    if "Gamma_t" not in plant.input_names:
        raise ControllerError(f"the {plant.kind} plant has no Gamma_t input to drive")
    h = layout.zeros()
    h[C_GAINS] = layout.size
    h[C_KPSI] = heading_gain
    h[C_IPD] = names.index("phi_dot")
    h[C_IPHI] = names.index("phi")
    h[C_IYAW] = names.index("psi_dot")
    h[C_IPSI] = names.index("psi")
    h[C_IOM] = names.index("Omega") if "Omega" in names else -1
    # linear plants carry Omega as a perturbation from their operating wheel speed
    lin = plant.kind == "linear" or "Omega" not in names
    h[C_OMOFF] = plant.wheel_speed if lin else 0.0
    h[C_IGT] = plant.input_names.index("Gamma_t")
    h[C_FORM] = 0.0 if kalman_form == "filter" else 1.0
    h[C_NU] = len(plant.input_names)
    if schedule is not None:
        h[C_SCHED] = 1.0
        h[C_NK] = schedule.knots.size
        coef = np.ascontiguousarray(schedule.coefficients[:, :, SEL])
        body = np.concatenate([np.log(schedule.knots), coef.ravel()])
    else:
        assert gains is not None
        body = gain_vector(gains)
    parts = [h, body]
    h[C_LONG] = -1.0
    if longitudinal is not None:
        if any(o != "Gamma_w" for o in longitudinal.output_names):
            raise ControllerError("the packed longitudinal controller may drive Gamma_w only")
        bl = longitudinal.bind(plant)
        h[C_LONG] = layout.size + body.size
        h[C_LONG_NZ] = bl.initial_state.size
        h[C_LONG_NR] = len(bl.reference_names)
        parts.append(bl.constants)
    return h, parts


# ----------------------------------------------------------------------- controller


def fixed_point(
    params: Parameters, spec: DesignSpec, wheel_speed: float | None, T: float
) -> tuple[ScheduledGains, float]:
    """Gains frozen at ``wheel_speed`` (default the spec's lateral design speed).

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        Lateral weights.
    wheel_speed : float or None
        Design wheel speed, rad/s.
    T : float
        Sample period, s.

    Returns
    -------
    tuple
        ``(ScheduledGains, wheel_speed)``.
    """
    W = spec.lateral.wheel_speed if wheel_speed is None else float(wheel_speed)
    return ScheduledGains.from_design(design_point(params, W, spec, T=T)), W


class LateralBinding:
    """Fixed gains or a schedule: the part of a lateral controller's binding both
    controllers share (``gains``, ``schedule`` and ``longitudinal`` are its fields)."""

    name: str
    heading_gain: float
    gains: ScheduledGains | None
    schedule: GainSchedule | None
    longitudinal: LinearController | None

    def constants(self, plant: Any) -> Matrix:
        """The constant vector of the compiled step for ``plant``.

        Parameters
        ----------
        plant : Plant
            The plant to bind to.

        Returns
        -------
        ndarray
        """
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """What result files record of this controller (plain data)."""
        raise NotImplementedError

    def _check_gains(self, who: str, sample_period: float) -> None:
        """Exactly one of gains and schedule, and the schedule at ``sample_period``."""
        if (self.gains is None) == (self.schedule is None):
            raise ControllerError(f"{who} needs exactly one of gains or schedule")
        if self.schedule is not None and abs(self.schedule.T - sample_period) > 1e-12:
            raise ControllerError(
                f"gain schedule sample period {self.schedule.T:g} s differs from the "
                f"{who}'s {sample_period:g} s"
            )

    @property
    def kalman_form(self) -> str:
        """``"filter"`` or ``"predictor"``: the form of the Kalman gain used."""
        if self.schedule is not None:
            return str(self.schedule.kalman_form)
        assert self.gains is not None
        return str(self.gains.kalman_form)

    def _header_parts(
        self, plant: Any, who: str, layout: Layout = CONSTANTS
    ) -> tuple[Matrix, list[Matrix]]:
        """:func:`lateral_header` for this controller's gains, heading gain and
        compensator."""
        return lateral_header(
            plant,
            who,
            heading_gain=self.heading_gain,
            kalman_form=self.kalman_form,
            gains=self.gains,
            schedule=self.schedule,
            longitudinal=self.longitudinal,
            layout=layout,
        )

    def _bound(self, plant: Any, step: Any, z0: Matrix, layout: Layout) -> BoundController:
        """The binding: this controller's constants, ``z0`` with the packed
        compensator's state behind, references ``psi_c`` then the compensator's."""
        c = self.constants(plant)
        z, names, refs = pack_behind(self.longitudinal, plant, z0, layout.names, ("psi_c",))
        return BoundController(
            name=self.name,
            step=step,
            constants=c,
            initial_state=z,
            state_names=names,
            reference_names=refs,
            description=self.to_dict(),
            state_layout=layout,
        )

    def _gain_record(self, knots: bool = True) -> dict[str, Any]:
        """What result files record of the gains (the schedule's knots with ``knots``)
        and of the packed compensator."""
        d: dict[str, Any] = {}
        if self.gains is not None:
            d["lqr_gain"] = self.gains.lqr_gain.tolist()
            d["kalman_gain"] = self.gains.kalman_gain.tolist()
        if knots and self.schedule is not None:
            d["knots"] = self.schedule.knots.tolist()
        if self.longitudinal is not None:
            d["longitudinal"] = self.longitudinal.to_dict()
        return d


@dataclass(frozen=True)
class ScheduledLQG(LateralBinding):
    """Discrete lateral LQG with heading loop, gains scheduled on the measured wheel
    speed (:meth:`scheduled`) or frozen at one speed (:meth:`fixed`); optionally a
    longitudinal compensator (:class:`unicyclist.controllers.lti.LinearController`
    driving Gamma_w) packed into the same step.

    Attributes
    ----------
    heading_gain : float
        K_psi, N m per rad on psi_c - psi (4.8.2).
    sample_period : float
        T, s (the schedule's or the fixed design's).
    gains : ScheduledGains or None
        Fixed gains (with ``schedule`` None).
    schedule : GainSchedule or None
        The schedule (with ``gains`` None).
    longitudinal : LinearController or None
        The wheel controller packed behind.
    name : str
        Recorded in results.
    metadata : dict
        Recorded in results.
    """

    heading_gain: float
    sample_period: float
    gains: ScheduledGains | None = None
    schedule: GainSchedule | None = None
    longitudinal: LinearController | None = None
    name: str = "scheduled_lqg"
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_gains("scheduled LQG controller", self.sample_period)
        if (
            self.longitudinal is not None
            and abs(self.longitudinal.sample_period - self.sample_period) > 1e-12
        ):
            raise ControllerError(
                f"longitudinal sample period {self.longitudinal.sample_period:g} s differs "
                f"from the lateral one {self.sample_period:g} s"
            )

    @classmethod
    def scheduled(
        cls,
        spec: DesignSpec,
        schedule: GainSchedule,
        *,
        longitudinal: LinearController | None = None,
    ) -> ScheduledLQG:
        """Gains and model from ``schedule`` at the measured wheel speed (held at the end
        values outside its domain: the compiled step cannot raise).

        Parameters
        ----------
        spec : DesignSpec
            Gives the heading gain.
        schedule : GainSchedule
            The gain schedule (its sample period is the controller's).
        longitudinal : LinearController, optional
            A wheel controller packed behind.

        Returns
        -------
        ScheduledLQG
        """
        return cls(
            heading_gain=spec.lateral.heading_gain,
            sample_period=float(schedule.T),
            schedule=schedule,
            longitudinal=longitudinal,
            name="scheduled_lqg",
            metadata={"gains": "scheduled", "domain": list(schedule.domain)},
        )

    @classmethod
    def fixed(
        cls,
        params: Parameters,
        spec: DesignSpec,
        *,
        wheel_speed: float | None = None,
        T: float | None = None,
        longitudinal: LinearController | None = None,
    ) -> ScheduledLQG:
        """The same controller with gains and model frozen at ``wheel_speed``.

        Parameters
        ----------
        params : Parameters
            The robot.
        spec : DesignSpec
            Lateral weights, heading gain, sample period.
        wheel_speed : float, optional
            Design wheel speed, rad/s (default the spec's lateral design speed).
        T : float, optional
            Sample period, s (default the spec's).
        longitudinal : LinearController, optional
            A wheel controller packed behind.

        Returns
        -------
        ScheduledLQG
        """
        Ts = spec.sample_period if T is None else float(T)
        gains, W = fixed_point(params, spec, wheel_speed, Ts)
        return cls(
            heading_gain=spec.lateral.heading_gain,
            sample_period=Ts,
            gains=gains,
            longitudinal=longitudinal,
            name="fixed_lqg",
            metadata={"gains": "fixed", "design_wheel_speed": W},
        )

    def gains_at(self, wheel_speed: float) -> ScheduledGains:
        """What the compiled step uses at ``wheel_speed`` (clamped to the domain).

        Parameters
        ----------
        wheel_speed : float
            Measured wheel speed, rad/s.

        Returns
        -------
        ScheduledGains
        """
        if self.gains is not None:
            return self.gains
        assert self.schedule is not None
        lo, hi = self.schedule.domain
        return self.schedule(min(max(float(wheel_speed), lo), hi))

    def constants(self, plant: Any) -> Matrix:
        """The constant vector of the compiled step for ``plant`` (module docstring).

        Parameters
        ----------
        plant : Plant
            The plant to bind to.

        Returns
        -------
        ndarray
        """
        _, parts = self._header_parts(plant, "scheduled LQG controller")
        return np.ascontiguousarray(np.concatenate(parts), dtype=float)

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
        z0 = STATE.zeros()
        z0[Z_WS] = plant.wheel_speed  # before the first sample: the operating point
        return self._bound(plant, scheduled_lqg_step, z0, STATE)

    def to_dict(self) -> dict[str, Any]:
        """What result files record of this controller (plain data)."""
        d: dict[str, Any] = {
            "name": self.name,
            "type": "discrete lateral LQG with heading loop, gains looked up at the measured "
            "wheel speed each sample (chapter 5)",
            "heading_gain": self.heading_gain,
            "kalman_form": self.kalman_form,
            **self.metadata,
        }
        return {**d, **self._gain_record()}
