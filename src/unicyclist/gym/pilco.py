"""``PILCO-Unicycle-v0``: PILCO's unicycle task as published, on our full plant.

The task of Deisenroth & Rasmussen, "PILCO: A model-based and data-efficient approach
to policy search" (ICML 2011) and Deisenroth's thesis "Efficient reinforcement learning
using Gaussian processes" (KIT 2010), as the authors' MATLAB code sets it up
(``scenarios/unicycle`` of the PILCO release, Deisenroth, McHutchon, Hall & Rasmussen
2008-2013, github.com/UCL-SML/pilco-matlab:
``settings_unicycle.m``, ``loss_unicycle.m``, ``augment_unicycle.m``,
``dynamics_unicycle.m``):

- robot (``dynamics_unicycle.m``): wheel 1 kg, radius 0.225 m, inertia 0.0484 kg m^2
  about the axle and 0.0242 across it; frame 23.5 kg with its centre of mass 0.54 m
  above the axle, inertias ``Af = 0.4248``, ``Bf = 0.4608``, ``Cf = 0.8292`` kg m^2;
  turntable 10 kg, 0.27 m above the frame's centre of mass (0.81 m above the axle),
  inertia 0.2 kg m^2 about its spin axis and 1.3 across it; g = 9.82 m/s^2; no
  friction. The torques act on the bodies directly (gear ratio 1). How the frame's
  ``A, B, C`` map onto our axes is read from the equations: ``Cf`` multiplies the
  frame's rate about the wheel axle (our axis 2, pitch), ``Bf`` its rate about the
  forward axis (axis 1, roll) and ``Af`` about the frame's long axis (axis 3), so
  ``I1_F = Bf``, ``I2_F = Cf``, ``I3_F = Af`` (:func:`pilco_params`);
- control: zero-order hold every 0.15 s, horizon 10 s (67 steps), torques within
  10 N m (turntable) and 50 N m (wheel), ``policy.maxU = [10 50]``;
- start: every state Gaussian about zero (at rest, upright) with standard deviation
  0.02 (rad/s for the rates, rad for the angles) and 0.1 m for the contact position;
- measurement noise: standard deviation 0.01 on the five rates, 0.003 on the
  positions and angles (``plant.noise``);
- fall: |roll| or |pitch| beyond pi/2 ends the rollout (``plant.constraint``);
- cost (``loss_unicycle.m`` with ``cost.p = [0.22 0.81]``, width 1; written here in our
  variables): the saturating
  ``1 - exp(-d^2 / 2)`` with ``d^2 = 8 dz^2 + dx^2 / 2 + dy^2 / 2 + (psi / 4 pi)^2``,
  where ``dz = r_w (cos phi - 1) + r (cos phi cos theta - 1)`` is how far the top of the
  frame (``r = 0.81`` m above the axle) sits below its upright height, ``dx = x_c - r
  sin theta`` and ``dy = y_c + (r + r_w) sin phi`` its horizontal offset from the
  origin in the unicycle's heading frame (``x_c, y_c``: the origin seen from the
  contact point), and ``psi`` the heading.

Observation and action are in PILCO's own variables and signs, so that a PILCO policy
carries over: the observation is PILCO's policy input ``dtheta, dphi, dpsiw, dpsif,
dpsit, xc, yc, theta, phi, psif`` (:data:`OBSERVATION_NAMES`) and the action PILCO's
``[V, U]``, turntable then wheel torque. PILCO's roll ``theta`` is our ``phi``, its yaw
``phi`` our ``psi``, its turntable rate our ``eta_dot``; its pitch ``psif``, wheel rate
``dpsiw`` and both torques are ours negated, and its ground coordinates are ours turned
by half a revolution (its forward is our backward), so ``xc, yc`` are ours negated
(:data:`PILCO_SIGNS`). This mapping was found by comparing the two models'
accelerations; with it, PILCO's equations agree with our full model to 2e-13 rad/s^2
at random states (all angles and rates of 0.3 in size, torques of 2 N m) once the slips
below are mended. The reward is minus the cost of the state reached. PILCO stops a
rollout at a fall; here the falling step is charged the saturated cost 1 for itself and
every step left, so that an episode's return is minus the total cost over the 10 s
horizon that PILCO reports.

How this differs from PILCO's own simulator:

- dynamics: our full model (thesis appendix 1 without its approximations, checked
  against an independent derivation) instead of ``dynamics_unicycle.m``, whose
  equations write the wheel's axle inertia ``Cw`` where the frame's pitch inertia
  ``Cf`` belongs: in the two pitch entries ``-Cw-At-...`` of its mass matrix, in
  ``Cw*st`` (second row) and ``2*Cw*st`` (``Cw*st + Cf*st``, fifth row), and in the
  gyroscopic terms ``Cw*dphi*ct*dtheta`` of ``b(2)`` and ``2*Cw*dphi*ct*dtheta`` of
  ``b(5)``. PILCO's frame therefore pitches with 0.0484 instead of 0.8292 kg m^2 about
  the axle: its pitch acceleration at 0.1 rad of pitch is 29 % larger than the
  mechanics of its own parameters give. Roll, yaw and turntable accelerations agree;
- integration: fixed Runge-Kutta steps of 0.01 s (``substeps=15``) instead of MATLAB's
  ``ode45``, the fall checked after every substep rather than at the end of each
  0.15 s interval;
- nothing of PILCO's robot is missing from the sources above; PILCO's cost uses a wheel
  radius of 0.22 m where its dynamics use 0.225 m, and both are kept as published.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.gym.core import ACTION_NAMES, Stepper, check_actions, make_robot
from unicyclist.gym.errors import ResetNeeded
from unicyclist.gym.ride import event_name
from unicyclist.params import MotorLimits, Parameters

__all__ = [
    "OBSERVATION_NAMES",
    "PILCO_COST",
    "PILCO_MOTORS",
    "PILCO_SIGNS",
    "PilcoUnicycleEnv",
    "pilco_cost",
    "pilco_params",
]

_F64 = NDArray[np.float64]

OBSERVATION_NAMES: tuple[str, ...] = (
    "dtheta",
    "dphi",
    "dpsiw",
    "dpsif",
    "dpsit",
    "xc",
    "yc",
    "theta",
    "phi",
    "psif",
)
"""PILCO's policy input, in PILCO's names (``settings_unicycle.m``: ``poli``)."""

PILCO_SIGNS: dict[str, tuple[str, float]] = {
    "dtheta": ("phi_dot", 1.0),
    "dphi": ("psi_dot", 1.0),
    "dpsiw": ("Omega", -1.0),
    "dpsif": ("theta_dot", -1.0),
    "dpsit": ("eta_dot", 1.0),
    "xc": ("x_c", -1.0),
    "yc": ("y_c", -1.0),
    "theta": ("phi", 1.0),
    "phi": ("psi", 1.0),
    "psif": ("theta", -1.0),
    "V": ("Gamma_t", -1.0),
    "U": ("Gamma_w", -1.0),
}
"""Each PILCO variable as (our variable, sign); ``x_c, y_c``: the origin seen from the
contact point in our heading frame."""

PILCO_MOTORS = MotorLimits(
    wheel_continuous=50.0,
    wheel_peak=50.0,
    turntable_continuous=10.0,
    turntable_peak=10.0,
    basis="PILCO settings_unicycle.m: policy.maxU = [10 50] N m (turntable, wheel)",
)
"""PILCO's torque limits (no top speeds; the torques act directly, gear ratio 1)."""

PILCO_COST: dict[str, float] = {"r_w": 0.22, "r": 0.81, "width": 1.0}
"""``cost.p`` (wheel radius, height of the top above the axle) and ``cost.width``."""

DT = 0.15
"""PILCO's control interval, s."""
HORIZON = math.ceil(10.0 / DT)
"""Steps in PILCO's 10 s horizon (67)."""

# settings_unicycle.m: initial standard deviations (s) and measurement noise (plant.noise)
_START_STD = {"rate": 0.02, "angle": 0.02, "position": 0.1}
_NOISE_STD = {"rate": 0.01, "angle": 0.003, "position": 0.003}
_KIND = {
    "Omega": "rate",
    "theta_dot": "rate",
    "phi_dot": "rate",
    "psi_dot": "rate",
    "eta_dot": "rate",
    "theta": "angle",
    "phi": "angle",
    "psi": "angle",
    "eta": "angle",
    "chi": "angle",
    "x": "position",
    "y": "position",
}


def pilco_params() -> Parameters:
    """PILCO's unicycle (``dynamics_unicycle.m``) as our :class:`Parameters`."""
    return Parameters(
        m_w=1.0,
        r_w=0.225,
        I1_W=0.0242,
        I2_W=0.0484,
        I3_W=0.0242,
        m_f=23.5,
        r_f=0.54,
        I1_F=0.4608,
        I2_F=0.8292,
        I3_F=0.4248,
        m_t=10.0,
        l_t=0.54 + 0.27,
        I1_T=1.3,
        I2_T=1.3,
        I3_T=0.2,
        f_psi=0.0,
        n_w=1.0,
        n_t=1.0,
        g=9.82,
    )


def pilco_cost(X: _F64, names: tuple[str, ...]) -> _F64:
    """PILCO's saturating cost of states ``X`` (rows, in the plant order ``names``)."""
    g = {k: X[:, names.index(k)] for k in ("theta", "phi", "psi", "x", "y")}
    rw, r = PILCO_COST["r_w"], PILCO_COST["r"]
    c, s = np.cos(g["psi"]), np.sin(g["psi"])
    xc = -(c * g["x"] + s * g["y"])
    yc = s * g["x"] - c * g["y"]
    dz = rw * (np.cos(g["phi"]) - 1.0) + r * (np.cos(g["phi"]) * np.cos(g["theta"]) - 1.0)
    dx = xc - r * np.sin(g["theta"])
    dy = yc + (r + rw) * np.sin(g["phi"])
    d2 = 8.0 * dz**2 + 0.5 * dx**2 + 0.5 * dy**2 + (g["psi"] / (4.0 * math.pi)) ** 2
    return 1.0 - np.exp(-0.5 * d2 / PILCO_COST["width"] ** 2)


class PilcoUnicycleEnv(gymnasium.Env[_F64, _F64]):
    """PILCO's unicycle task (``PILCO-Unicycle-v0``); see the module docstring.

    Parameters
    ----------
    noise
        PILCO's measurement noise on the observation (default True, as published).
    substeps
        Runge-Kutta substeps per 0.15 s interval.
    clip_actions
        Clip out-of-range actions instead of refusing them.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        *,
        noise: bool = True,
        substeps: int = 15,
        clip_actions: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise SimulationTypeError(
                f"render_mode = {render_mode!r}: this environment does not render"
            )
        for name, v in (("noise", noise), ("clip_actions", clip_actions)):
            if not isinstance(v, bool):
                raise SimulationTypeError(f"{name} = {v!r} must be True or False")
        self.robot = make_robot(
            pilco_params(),
            PILCO_MOTORS,
            sample_period=DT,
            substeps=substeps,
            fall_angle=math.pi / 2,
            top_speeds=False,
        )
        self.noise = noise
        self.clip_actions = clip_actions
        lim = np.array([PILCO_MOTORS.turntable_peak, PILCO_MOTORS.wheel_peak])
        self._lim = lim
        self.action_space = spaces.Box(-lim, lim, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(OBSERVATION_NAMES),), np.float64)
        names = self.robot.plant.state_names
        self._start_std = np.array([_START_STD[_KIND[k]] for k in names])
        self._noise_std = np.array([_NOISE_STD[_KIND[k]] for k in names])
        self._step = Stepper(self.robot)
        self._P = self.robot.plant.p.reshape(1, -1).copy()
        self._X = np.zeros((1, self.robot.n))
        self._U = np.zeros((1, self.robot.plant.m))
        self._F = np.zeros((1, 2))
        self._out = np.zeros((1, 1 + len(ACTION_NAMES)))
        self._k = 0
        self._done = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_F64, dict[str, Any]]:
        """Draw the start from PILCO's initial distribution (``options={"state": x}``
        gives it instead, in :data:`unicyclist.states.NONLINEAR_STATES` order)."""
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = [k for k in opts if k != "state"]
        if unknown:
            raise SimulationError(f"unknown reset option {unknown[0]!r}; expected 'state'")
        x0 = self._start_std * self.np_random.standard_normal(self.robot.n)
        if "state" in opts:
            try:
                x0 = np.asarray(opts["state"], dtype=float)
            except (TypeError, ValueError):
                raise SimulationTypeError(
                    f"option state = {opts['state']!r} is not numeric"
                ) from None
            if x0.shape != (self.robot.n,) or not np.all(np.isfinite(x0)):
                raise SimulationError(
                    f"option state must be {self.robot.n} finite numbers "
                    f"({', '.join(self.robot.plant.state_names)})"
                )
        self._X[0] = x0
        self._k = 0
        self._done = False
        return self._observe(), {"state": self._X[0].copy(), "time": 0.0}

    def step(self, action: Any) -> tuple[_F64, float, bool, bool, dict[str, Any]]:
        """Hold PILCO's ``[V, U]`` (turntable, wheel torque, N m) for 0.15 s."""
        if self._done:
            raise ResetNeeded(
                "step() needs reset() first: the episode has not started or has ended"
            )
        a = check_actions(action, -self._lim, self._lim, clip=self.clip_actions)
        # PILCO's [V, U] -> our plant inputs [Gamma_w, Gamma_t]
        self._U[0, 0] = PILCO_SIGNS["U"][1] * a[1]
        self._U[0, 1] = PILCO_SIGNS["V"][1] * a[0]
        x_prev = self._X.copy()
        self._step(self._P, self._X, self._U, self._F, np.ones(1, dtype=bool), self._out)
        status = int(self._out[0, 0])
        self._k += 1
        if not np.all(np.isfinite(self._X)):
            self._X[:] = x_prev
        cost = float(pilco_cost(self._X, self.robot.plant.state_names)[0])
        terminated = status != 0
        truncated = not terminated and self._k >= HORIZON
        self._done = terminated or truncated
        reward = -float(HORIZON - self._k + 1) if terminated else -cost
        info = {
            "state": self._X[0].copy(),
            "time": self._k * DT,
            "cost": cost,
            "event": event_name(status),
        }
        return self._observe(), reward, terminated, truncated, info

    def _observe(self) -> _F64:
        x = self._X[0].copy()
        if self.noise:
            x = x + self._noise_std * self.np_random.standard_normal(x.size)
        names = self.robot.plant.state_names
        v = {k: x[names.index(k)] for k in names}
        c, s = math.cos(v["psi"]), math.sin(v["psi"])
        v["x_c"] = -(c * v["x"] + s * v["y"])
        v["y_c"] = s * v["x"] - c * v["y"]
        return np.array([PILCO_SIGNS[k][1] * v[PILCO_SIGNS[k][0]] for k in OBSERVATION_NAMES])
