"""Physical checks of the derived models: energy, the rolling disc, the roll critical speed.

- :func:`energy_run`: a torque-free, friction-free simulation and its energy drift;
- :func:`thin_disc`: a robot that is a thin uniform disc (frame and turntable of
  negligible mass and inertia), the classic rolling disc (Routh; McDonald 2000);
- :func:`disc_critical_speed`, :func:`disc_fall_rate`: the disc's closed forms;
- :func:`roll_critical_speed` (from :mod:`unicyclist.analysis`): the wheel speed at which the open-loop roll instability
  of the lateral model (4.2, no yaw friction, free turntable) vanishes, in closed form
  from its coefficients;
- :func:`roll_growth`: the square of the roll mode's rate from a model's linearisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from unicyclist import states
from unicyclist.analysis import roll_critical_speed
from unicyclist.errors import ModelError
from unicyclist.mechanics.models import NonlinearModel, linearise, param_vector
from unicyclist.params import Parameters

__all__ = [
    "EnergyRun",
    "disc_critical_speed",
    "disc_fall_rate",
    "energy_run",
    "large_motion",
    "roll_critical_speed",
    "roll_growth",
    "thin_disc",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class EnergyRun:
    """A simulated motion and its total mechanical energy."""

    t: Array
    states: Array
    """(len(t), n_states)."""
    energy: Array
    relative_drift: float
    """max |E(t) - E(0)| / |E(0)|."""


def large_motion(model: NonlinearModel, wheel_speed: float = 8.0, turntable_speed: float = 5.0):
    """An initial state far from upright rolling: pitch, roll and their rates, a yaw rate."""
    x0 = model.upright(wheel_speed, turntable_speed)
    i = model.state_names.index
    x0[i("theta_dot")], x0[i("theta")] = 0.6, 0.4
    x0[i("phi_dot")], x0[i("phi")] = -0.5, 0.3
    x0[i("psi_dot")] = 1.5
    return x0


def energy_run(
    model: NonlinearModel,
    params: Parameters,
    x0: Array,
    duration: float = 10.0,
    n: int = 501,
    rtol: float = 1e-12,
) -> EnergyRun:
    """Integrate with no inputs (DOP853) and record the energy along the way."""
    if duration <= 0 or not math.isfinite(duration):
        raise ModelError(f"duration = {duration!r} s must be positive and finite")
    pv = param_vector(params)
    u = np.zeros(3)

    def f(t: float, x: Array) -> Array:
        out = np.empty(x.size)
        model.jit_rhs(x, u, pv, out)
        return out

    t = np.linspace(0.0, duration, n)
    sol = solve_ivp(
        f, (0.0, duration), np.asarray(x0, float), method="DOP853", rtol=rtol, atol=rtol, t_eval=t
    )
    if sol.status != 0:
        raise ModelError(f"energy run failed: {sol.message}")
    X = sol.y.T
    E = np.array([model.energy(x, params) for x in X])
    drift = float(np.max(np.abs(E - E[0])) / abs(E[0]))
    return EnergyRun(t=sol.t, states=X, energy=E, relative_drift=drift)


def thin_disc(
    mass: float = 2.0, radius: float = 0.3, g: float = 9.81, negligible: float = 1e-9
) -> Parameters:
    """A thin uniform disc: A = m r^2 / 4 about a diameter, C = m r^2 / 2 about its axle.

    Frame and turntable keep ``negligible`` times the wheel's mass and inertia (the
    parameters must be positive), no yaw friction.
    """
    A, C = mass * radius**2 / 4, mass * radius**2 / 2
    tiny_m, tiny_i = negligible * mass, negligible * A
    return Parameters(
        m_w=mass,
        r_w=radius,
        I1_W=A,
        I2_W=C,
        I3_W=A,
        m_f=tiny_m,
        r_f=radius,
        I1_F=tiny_i,
        I2_F=tiny_i,
        I3_F=tiny_i,
        m_t=tiny_m,
        l_t=radius,
        I1_T=tiny_i,
        I2_T=tiny_i,
        I3_T=tiny_i,
        f_psi=0.0,
        n_w=1.0,
        n_t=1.0,
        g=g,
    )


def disc_critical_speed(mass: float, radius: float, A: float, C: float, g: float) -> float:
    """Spin rate above which upright rolling of a disc is stable (neutrally):
    Omega^2 = A m g r / (C (C + m r^2)); g / (3 r) for a thin uniform disc."""
    return math.sqrt(A * mass * g * radius / (C * (C + mass * radius**2)))


def disc_fall_rate(mass: float, radius: float, A: float, g: float) -> float:
    """Rate of the static disc's fall, sqrt(m g r / (A + m r^2)); sqrt(4 g / (5 r)) thin."""
    return math.sqrt(mass * g * radius / (A + mass * radius**2))


def roll_growth(model: NonlinearModel, params: Parameters, wheel_speed: float) -> float:
    """s^2 of the roll modes from ``model``'s linearisation (lateral block, no friction).

    The lateral block's eigenvalues are two zeros and +-sqrt(s^2), so s^2 is half the
    sum of their squares: positive for an unstable roll, negative for an oscillation.
    """
    A, _ = linearise(model, params.replace(f_psi=0.0), wheel_speed, 0.0)
    idx = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    lam = np.linalg.eigvals(A[np.ix_(idx, idx)])
    return float(np.sum(lam**2).real / 2)
