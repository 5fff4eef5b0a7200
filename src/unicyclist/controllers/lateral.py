"""The gain-scheduled discrete lateral LQG controller in the simulator (chapter 5 on the
nonlinear plants).

:class:`ScheduledLQG` is the controller of figure 5.3.2: each sample it looks the reduced
discrete model (Phi, Gamma on [phi_dot, phi, psi_dot]), the LQ gain g and the Kalman gain
up at the *measured* wheel speed, updates the estimate, applies the turntable motor torque

    Gamma_t[k] = -g x_hat[k] + K_psi (psi_c[k] - psi[k])            (4.8.2, 5.3)

every sample (no pulse modulation) and advances the estimate with it. The lookup is the
compiled spline evaluation of the chapter 6 controller
(:func:`unicyclist.design.bangbang._gains`, constants in the same header layout), and a
longitudinal compensator packed behind it runs through
:func:`unicyclist.sim.controllers.lti_accumulate`, so that a nonlinear plant is balanced in
pitch and driven along the commanded wheel speed by the same step function. With
:meth:`ScheduledLQG.fixed` the gains are frozen at one design wheel speed instead.

The scenario ``schedule-ramp`` (:mod:`unicyclist.sim.scenario_schedule`) rides a
nonlinear plant with it while the commanded wheel speed ramps through the schedule's range.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.design import bangbang as bb
from unicyclist.design.schedule import GainSchedule, ScheduledGains, design_point
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import DesignError, SimulationError
from unicyclist.params import Parameters
from unicyclist.sim import controllers as ctl
from unicyclist.sim import plants
from unicyclist.sim.controllers import BoundController, lti_accumulate, pack_behind
from unicyclist.sim.engine import CONTROLLER_SIG

__all__ = [
    "STATE_NAMES",
    "ScheduledLQG",
    "scheduled_lqg_kernel",
    "scheduled_lqg_step",
]

Matrix = NDArray[np.float64]

STATE_NAMES: tuple[str, ...] = (
    "phi_dot_hat",  # a-priori estimates x_hat[k|k-1] of the reduced lateral states
    "phi_hat",
    "psi_dot_hat",
    "psi_c",  # heading command last read, rad
    "Gamma_c",  # turntable motor torque applied this sample, N m
    "schedule_speed",  # measured wheel speed the gains were looked up at (then clamped), rad/s
)
"""The controller's own states (a packed longitudinal compensator's follow)."""
NS = len(STATE_NAMES)
_XP, _PSIC, _GC, _WS = 0, 3, 4, 5


@nb.njit(cache=True, nogil=True, error_model="numpy")
def scheduled_lqg_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the scheduled discrete lateral LQG (layout: :meth:`ScheduledLQG.bind`)."""
    for j in range(u.size):
        u[j] = 0.0
    g = np.empty(bb.NG)
    w = c[bb.C_OMOFF]
    if c[bb.C_IOM] >= 0.0:
        w += y[int(c[bb.C_IOM])]
    bb._gains(c, w, g)  # Pr(9), Gr(3), g(3), H(9) at the measured wheel speed (5.3)
    yr0 = y[int(c[bb.C_IPD])]
    yr1 = y[int(c[bb.C_IPHI])]
    yr2 = y[int(c[bb.C_IYAW])]
    psi = y[int(c[bb.C_IPSI])]
    psi_c = r[0] if r.size > 0 else 0.0
    xh = np.empty(3)
    inn = np.empty(3)
    inn[0] = yr0 - z[_XP]
    inn[1] = yr1 - z[_XP + 1]
    inn[2] = yr2 - z[_XP + 2]
    for i in range(3):
        s = z[_XP + i]
        if c[bb.C_FORM] == 0.0:
            for j in range(3):
                s += g[15 + 3 * i + j] * inn[j]  # x_hat[k|k] = x_hat[k|k-1] + M (y - x_hat)
        xh[i] = s
    # 4.8.2: u = -g x_hat + K_psi (psi_c - psi)
    ut = -(g[12] * xh[0] + g[13] * xh[1] + g[14] * xh[2]) + c[bb.C_KPSI] * (psi_c - psi)
    u[int(c[bb.C_IGT])] = ut
    for i in range(3):  # time update x_hat[k+1|k] = Phi x_hat + Gamma u (+ L innovation)
        s = g[9 + i] * ut
        for j in range(3):
            s += g[3 * i + j] * xh[j]
        if c[bb.C_FORM] != 0.0:
            for j in range(3):
                s += g[15 + 3 * i + j] * inn[j]
        z[_XP + i] = s
    z[_PSIC] = psi_c
    z[_GC] = ut
    z[_WS] = w
    ol = int(c[bb.C_LONG])
    if ol >= 0:
        nz = int(c[bb.C_LONG_NZ])
        nr = int(c[bb.C_LONG_NR])
        nv = int(c[ol + 1])
        lti_accumulate(z[NS : NS + nz], np.empty(nv), np.empty(nz), y, r[1 : 1 + nr], c[ol:], u)


@nb.cfunc(CONTROLLER_SIG, cache=True)
def scheduled_lqg_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The controller step for the sampled-data engine."""
    scheduled_lqg_kernel(t, z, y, r, c, u)


@dataclass(frozen=True)
class ScheduledLQG:
    """Discrete lateral LQG with heading loop, gains scheduled on the measured wheel
    speed (:meth:`scheduled`) or frozen at one speed (:meth:`fixed`); optionally a
    longitudinal compensator (:class:`unicyclist.sim.controllers.LinearController`
    driving Gamma_w) packed into the same step."""

    heading_gain: float
    """K_psi, N m per rad on psi_c - psi (4.8.2)."""
    sample_period: float
    """T, s (the schedule's or the fixed design's)."""
    gains: ScheduledGains | None = None
    schedule: GainSchedule | None = None
    longitudinal: ctl.LinearController | None = None
    name: str = "scheduled_lqg"
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.gains is None) == (self.schedule is None):
            raise DesignError("scheduled LQG controller needs exactly one of gains or schedule")
        if self.schedule is not None and abs(self.schedule.T - self.sample_period) > 1e-12:
            raise DesignError(
                f"gain schedule sample period {self.schedule.T:g} s differs from the "
                f"controller's {self.sample_period:g} s"
            )
        if (
            self.longitudinal is not None
            and abs(self.longitudinal.sample_period - self.sample_period) > 1e-12
        ):
            raise DesignError(
                f"longitudinal sample period {self.longitudinal.sample_period:g} s differs "
                f"from the lateral one {self.sample_period:g} s"
            )

    @classmethod
    def scheduled(
        cls,
        spec: DesignSpec,
        schedule: GainSchedule,
        *,
        longitudinal: ctl.LinearController | None = None,
    ) -> ScheduledLQG:
        """Gains and model from ``schedule`` at the measured wheel speed (held at the end
        values outside its domain: the compiled step cannot raise)."""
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
        longitudinal: ctl.LinearController | None = None,
    ) -> ScheduledLQG:
        """The same controller with gains and model frozen at ``wheel_speed`` (default
        the spec's lateral design speed)."""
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
        if self.schedule is not None:
            return self.schedule.kalman_form
        assert self.gains is not None
        return self.gains.kalman_form

    def gains_at(self, wheel_speed: float) -> ScheduledGains:
        """What the compiled step uses at ``wheel_speed`` (clamped to the domain)."""
        if self.gains is not None:
            return self.gains
        assert self.schedule is not None
        lo, hi = self.schedule.domain
        return self.schedule(min(max(float(wheel_speed), lo), hi))

    def constants(self, plant: plants.Plant) -> Matrix:
        """The constant vector of the compiled step for ``plant`` (header layout of
        :mod:`unicyclist.design.bangbang`, whose spline lookup it shares)."""
        names = tuple(plant.state_names)
        for need in ("phi_dot", "phi", "psi_dot", "psi"):
            if need not in names:
                raise SimulationError(
                    f"scheduled LQG controller measures {need!r}, which the {plant.kind} plant "
                    f"does not have (states: {', '.join(names)})"
                )
        if "Gamma_t" not in plant.input_names:
            raise SimulationError(f"the {plant.kind} plant has no Gamma_t input to drive")
        h = np.zeros(bb.HEADER)
        h[bb.C_KPSI] = self.heading_gain
        h[bb.C_IPD] = names.index("phi_dot")
        h[bb.C_IPHI] = names.index("phi")
        h[bb.C_IYAW] = names.index("psi_dot")
        h[bb.C_IPSI] = names.index("psi")
        h[bb.C_IOM] = names.index("Omega") if "Omega" in names else -1
        # linear plants carry Omega as a perturbation from their operating wheel speed
        lin = plant.kind == "linear" or "Omega" not in names
        h[bb.C_OMOFF] = plant.wheel_speed if lin else 0.0
        h[bb.C_IGT] = plant.input_names.index("Gamma_t")
        h[bb.C_FORM] = 0.0 if self.kalman_form == "filter" else 1.0
        h[bb.C_NU] = len(plant.input_names)
        if self.schedule is not None:
            h[bb.C_SCHED] = 1.0
            h[bb.C_NK] = self.schedule.knots.size
            coef = np.ascontiguousarray(self.schedule.coefficients[:, :, bb._SEL])
            body = np.concatenate([np.log(self.schedule.knots), coef.ravel()])
        else:
            assert self.gains is not None
            body = bb._gain_vector(self.gains)
        parts = [h, body]
        h[bb.C_LONG] = -1.0
        if self.longitudinal is not None:
            if any(o != "Gamma_w" for o in self.longitudinal.output_names):
                raise SimulationError("the packed longitudinal controller may drive Gamma_w only")
            bl = self.longitudinal.bind(plant)
            h[bb.C_LONG] = bb.HEADER + body.size
            h[bb.C_LONG_NZ] = bl.initial_state.size
            h[bb.C_LONG_NR] = len(bl.reference_names)
            parts.append(bl.constants)
        return np.ascontiguousarray(np.concatenate(parts), dtype=float)

    def bind(self, plant: plants.Plant) -> BoundController:
        """A :class:`unicyclist.sim.controllers.BoundController` for ``plant``."""
        c = self.constants(plant)
        z0 = np.zeros(NS)
        z0[_WS] = plant.wheel_speed  # before the first sample: the operating point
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
