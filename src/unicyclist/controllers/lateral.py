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

Constant vector ``c`` (float64). A header of :data:`HEADER` numbers, indices ``C_*``:

=============  =====================================================================
index          meaning
=============  =====================================================================
C_KPSI         heading gain K_psi, N m / rad
C_IPD, C_IPHI  positions of phi_dot, phi, psi_dot, psi and Omega in ``y``
C_IYAW, C_IPSI (C_IOM = -1: the plant has no wheel-speed state)
C_IOM
C_OMOFF        added to the measured Omega (a linear plant's operating wheel speed)
C_IGT          position of Gamma_t in ``u``
C_SCHED        0: fixed gains; 1: spline schedule
C_FORM         0: Kalman filter form (x_hat[k|k]); 1: predictor form
C_NK           number of spline knots K
C_NU           number of plant inputs
C_LONG         offset of the packed longitudinal compensator's constants (-1: none)
C_LONG_NZ      its state length (including scratch), C_LONG_NR its reference count
C_N .. C_DRIFT, bang-bang settings (unused here; see :mod:`~.bangbang`)
C_MODE, C_AMIN,
C_LAG, C_LAGA
=============  =====================================================================

then the gains: fixed, the :data:`NG` numbers of :func:`gain_vector` (layout ``G_*``:
Phi_r 3x3 row by row, Gamma_r 3, g 3, H 3x3 row by row); scheduled, ``ln(knots)`` (K)
followed by the spline coefficients, shape (4, K-1, NG) in C order. Then, at ``C_LONG``,
the constants of :func:`unicyclist.controllers.lti.lti_step`.

State ``z``: :data:`STATE_NAMES`, then the packed longitudinal compensator's state.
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
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.controllers.lti import LinearController, lti_accumulate, pack_behind
from unicyclist.design.schedule import (
    GainSchedule,
    ScheduledGains,
    design_point,
)
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import ControllerError
from unicyclist.params import Parameters

__all__ = [
    "HEADER",
    "NG",
    "STATE_NAMES",
    "ScheduledLQG",
    "gain_vector",
    "gains_at",
    "kalman_correct",
    "kalman_predict",
    "lateral_header",
    "lqg_command",
    "measured_wheel_speed",
    "read_lateral",
    "scheduled_lqg_kernel",
    "scheduled_lqg_step",
]

Matrix = NDArray[np.float64]

# ----------------------------------------------------------------------- layouts

# header of the constant vector
C_N, C_T, C_GF, C_QUANT, C_COMP, C_ALPHA, C_THR, C_FMAX, C_I3, C_NT, C_KPSI = range(11)
C_IPD, C_IPHI, C_IYAW, C_IPSI, C_IOM, C_OMOFF, C_IGT, C_SCHED, C_OBSF, C_FORM = range(11, 21)
C_NK, C_LONG, C_NU, C_LONG_NZ, C_LONG_NR, C_DRIFT, C_MODE, C_AMIN, C_LAG, C_LAGA = range(
    21, 31
)
HEADER = 32

# the reduced gains at one wheel speed
G_PHI, G_GAMMA, G_LQR, G_H = 0, 9, 12, 15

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
:data:`unicyclist.design.schedule.ELEMENT_NAMES`."""
NG = SEL.size  # 24 numbers: Pr(9), Gr(3), g(3), H(9)

STATE_NAMES: tuple[str, ...] = (
    "phi_dot_hat",  # a-priori estimates x_hat[k|k-1] of the reduced lateral states
    "phi_hat",
    "psi_dot_hat",
    "psi_c",  # heading command last read, rad
    "Gamma_c",  # turntable motor torque applied this sample, N m
    "schedule_speed",  # measured wheel speed the gains were looked up at (then clamped), rad/s
)
"""The scheduled LQG controller's own states (a packed longitudinal compensator's follow)."""
NS = len(STATE_NAMES)
Z_XP, Z_PSIC, Z_GC, Z_WS = 0, 3, 4, 5

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")

# ----------------------------------------------------------------------- compiled pieces


@_jit
def gains_at(c, w, out):  # pragma: no cover - compiled
    """The :data:`NG` reduced gains at wheel speed ``w`` (fixed, or the spline schedule),
    written into ``out``; outside the schedule's domain the end values are held."""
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
        nv = int(c[ol + 1])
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


def gain_vector(g: ScheduledGains) -> Matrix:
    """The :data:`NG` reduced gains of ``g`` in the layout ``G_*``.

    Parameters
    ----------
    g : ScheduledGains
        Gains and five-state model at one wheel speed.

    Returns
    -------
    ndarray
    """
    Pr = g.Phi[np.ix_(_RED, _RED)]
    Gr = g.Gamma[_RED, 0]
    return np.concatenate([Pr.ravel(), Gr, g.lqr_gain.ravel(), g.kalman_gain.ravel()])


def lateral_header(
    plant: Any,
    who: str,
    *,
    heading_gain: float,
    kalman_form: str,
    gains: ScheduledGains | None,
    schedule: GainSchedule | None,
    longitudinal: LinearController | None,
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

    Returns
    -------
    tuple
        ``(header, parts)``: the header (length :data:`HEADER`, ``C_LONG`` set) and the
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
    h = np.zeros(HEADER)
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
        h[C_LONG] = HEADER + body.size
        h[C_LONG_NZ] = bl.initial_state.size
        h[C_LONG_NR] = len(bl.reference_names)
        parts.append(bl.constants)
    return h, parts


# ----------------------------------------------------------------------- controller


@dataclass(frozen=True)
class ScheduledLQG:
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
        if (self.gains is None) == (self.schedule is None):
            raise ControllerError(
                "scheduled LQG controller needs exactly one of gains or schedule"
            )
        if self.schedule is not None and abs(self.schedule.T - self.sample_period) > 1e-12:
            raise ControllerError(
                f"gain schedule sample period {self.schedule.T:g} s differs from the "
                f"controller's {self.sample_period:g} s"
            )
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
        W = spec.lateral.wheel_speed if wheel_speed is None else float(wheel_speed)
        Ts = spec.sample_period if T is None else float(T)
        pt = design_point(params, W, spec, T=Ts)
        return cls(
            heading_gain=spec.lateral.heading_gain,
            sample_period=Ts,
            gains=ScheduledGains.from_design(pt),
            longitudinal=longitudinal,
            name="fixed_lqg",
            metadata={"gains": "fixed", "design_wheel_speed": W},
        )

    @property
    def kalman_form(self) -> str:
        """``"filter"`` or ``"predictor"``: the form of the Kalman gain used."""
        if self.schedule is not None:
            return self.schedule.kalman_form
        assert self.gains is not None
        return self.gains.kalman_form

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
        _, parts = lateral_header(
            plant,
            "scheduled LQG controller",
            heading_gain=self.heading_gain,
            kalman_form=self.kalman_form,
            gains=self.gains,
            schedule=self.schedule,
            longitudinal=self.longitudinal,
        )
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
        c = self.constants(plant)
        z0 = np.zeros(NS)
        z0[Z_WS] = plant.wheel_speed  # before the first sample: the operating point
        z0, snames, refs = pack_behind(self.longitudinal, plant, z0, STATE_NAMES, ("psi_c",))
        return BoundController(
            name=self.name,
            step=scheduled_lqg_step,
            constants=c,
            initial_state=z0,
            state_names=snames,
            reference_names=refs,
            description=self.to_dict(),
        )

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
        if self.gains is not None:
            d["lqr_gain"] = self.gains.lqr_gain.tolist()
            d["kalman_gain"] = self.gains.kalman_gain.tolist()
        if self.schedule is not None:
            d["knots"] = self.schedule.knots.tolist()
        if self.longitudinal is not None:
            d["longitudinal"] = self.longitudinal.to_dict()
        return d
