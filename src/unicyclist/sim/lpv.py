"""The plain-Python lateral controller on the linear-parameter-varying plant (chapter 5.3).

Each sample the plant is the exact zero-order-hold discretisation of
:func:`unicyclist.linear.lateral_heading` at the current wheel speed, and the controller
is :class:`unicyclist.controllers.reference.ScheduledController`: the setting of the
thesis's chapter 5 simulations (perfect measurements, a time-varying wheel speed). The
compiled controllers on the nonlinear plants run in :mod:`unicyclist.sim.loop`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from unicyclist import checks, states
from unicyclist.controllers.reference import ScheduledController
from unicyclist.design.discrete import ZOH
from unicyclist.design.schedule import lateral_discrete_model
from unicyclist.errors import SimulationError
from unicyclist.params import Parameters

__all__ = ["HeadingRun", "simulate_heading"]

Matrix = NDArray[np.float64]

_N = len(states.LATERAL_HEADING_STATES)
_PSI = states.LATERAL_HEADING_STATES.index("psi")
_PHI = states.LATERAL_HEADING_STATES.index("phi")
_REDUCED = states.index(states.LATERAL_HEADING_STATES, *states.LATERAL_REDUCED_STATES)


@dataclass(frozen=True)
class HeadingRun:
    """A discrete closed-loop run on the exact zero-order-hold linear plant."""

    time: Matrix
    wheel_speed: Matrix
    states: Matrix
    """Plant states at the samples, columns :data:`states.LATERAL_HEADING_STATES`."""
    estimates: Matrix
    """Estimates x_hat used by the control law, columns [phi_dot, phi, psi_dot]."""
    torque: Matrix
    """Turntable motor torque Gamma_t held over each sample, N m."""
    heading_command: Matrix
    diverged: bool
    """True when |phi| exceeded the run's roll limit and the run stopped."""


def simulate_heading(
    p: Parameters,
    controller: ScheduledController,
    *,
    wheel_speed: float | Callable[[float], float],
    heading_command: float | Callable[[float], float],
    duration: float,
    T: float,
    initial_state: Sequence[float] | None = None,
    roll_limit: float = 0.5,
) -> HeadingRun:
    """Run the scheduled discrete controller against the linear lateral plant.

    Each sample the plant is the exact zero-order-hold discretisation of
    :func:`unicyclist.linear.lateral_heading` at the current wheel speed (a
    linear-parameter-varying plant), the controller measures [phi_dot, phi, psi_dot],
    psi and the wheel speed perfectly (as the thesis's simulations do, 5.3) and the
    torque is held over the sample. The run stops, marked ``diverged``, if |phi|
    exceeds ``roll_limit`` rad (where the linear model is no longer meaningful).

    Parameters
    ----------
    p : Parameters
        The robot.
    controller : ScheduledController
        The plain-Python controller (reset at the start).
    wheel_speed : float or callable
        Wheel speed, rad/s: a constant or a function of time.
    heading_command : float or callable
        psi_c, rad: a constant or a function of time.
    duration : float
        Simulated time, s.
    T : float
        Sample period, s.
    initial_state : sequence of float, optional
        Initial plant state (:data:`unicyclist.states.LATERAL_HEADING_STATES`).
    roll_limit : float
        |phi| beyond which the run stops, rad.

    Returns
    -------
    HeadingRun

    Raises
    ------
    SimulationError
        For a bad duration, sample period or initial state.
    ScheduleError
        When the schedule is asked for outside its domain.
    """
    t = checks.positive("sample period T", T, error=SimulationError, unit="s")
    checks.positive("duration", duration, error=SimulationError, unit="s")
    steps = round(duration / t)
    Wf = wheel_speed if callable(wheel_speed) else (lambda _t, v=float(wheel_speed): v)
    Cf = heading_command if callable(heading_command) else (lambda _t, v=float(heading_command): v)
    x = np.zeros(_N) if initial_state is None else np.asarray(initial_state, float).copy()
    if x.shape != (_N,):
        raise SimulationError(
            f"initial_state must have {_N} entries {states.LATERAL_HEADING_STATES}"
        )
    controller.reset()
    cache: dict[float, ZOH] = {}
    ts, ws, xs, xh, us, cs = [], [], [], [], [], []
    diverged = False
    for k in range(steps + 1):
        tk = k * t
        W = float(Wf(tk))
        c = float(Cf(tk))
        u = controller.step(W, x[_REDUCED], float(x[_PSI]), c)
        ts.append(tk)
        ws.append(W)
        xs.append(x.copy())
        xh.append(controller.x_hat.copy())
        us.append(u)
        cs.append(c)
        if abs(x[_PHI]) > roll_limit or not np.all(np.isfinite(x)):
            diverged = True
            break
        if W not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[W] = lateral_discrete_model(p, W, t)
        d = cache[W]
        x = d.Phi @ x + d.Gamma[:, 0] * u
    return HeadingRun(
        time=np.array(ts),
        wheel_speed=np.array(ws),
        states=np.array(xs),
        estimates=np.array(xh),
        torque=np.array(us),
        heading_command=np.array(cs),
        diverged=diverged,
    )
