"""An independent, slow, tight-tolerance implementation of the same sampled-data loop.

For checking the compiled engine: the plant is integrated between sample instants by
``scipy.integrate.solve_ivp`` (DOP853, relative tolerance 1e-10 by default) with the
friction mode changes located as solver events, the controller is the same discrete
compensator stepped in numpy. Ideal sensors and actuators only (no noise, no lag, no
limits); plain Python, so a 20 s run takes seconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from unicyclist.errors import SimulationError
from unicyclist.sim.loop import Simulation

__all__ = ["reference_states"]


def _unpack(c: NDArray[np.float64]) -> tuple[Any, ...]:
    """The LTI controller constants (layout of controllers.lti_step)."""
    nz, nv, nw = (int(v) for v in c[:3])
    o = 3
    Phi = c[o : o + nz * nz].reshape(nz, nz)
    o += nz * nz
    Gam = c[o : o + nz * nv].reshape(nz, nv)
    o += nz * nv
    C = c[o : o + nw * nz].reshape(nw, nz)
    o += nw * nz
    D = c[o : o + nw * nv].reshape(nw, nv)
    o += nw * nv
    gather = c[o : o + nv].astype(int)
    scatter = c[o + nv : o + nv + nw].astype(int)
    return Phi, Gam, C, D, gather, scatter


def reference_states(
    sim: Simulation, *, rtol: float = 1e-10, atol: float = 1e-12
) -> tuple[NDArray[np.float64], list[tuple[float, str]]]:
    """States at every sample instant and the friction events, by a tight solver."""
    if not sim.sensors.ideal or np.isfinite(sim.actuators.arrays(sim.plant.input_names)[0]).any():
        raise SimulationError("the reference loop models ideal sensors and actuators only")
    if sim.controller.step.__name__ != "lti_step":
        raise SimulationError("the reference loop runs linear time-invariant controllers")
    plant = sim.plant
    Phi, Gam, C, D, gather, scatter = _unpack(sim.controller.constants)
    nz = Phi.shape[0]
    z = np.zeros(nz)
    x = sim.x0.copy()
    T = sim.settings.sample_period
    yaw, fidx = plant.index("psi_dot"), plant.input_index("F")
    Fk, Fs = sim.friction.kinematic, sim.friction.stiction
    friction = yaw >= 0 and fidx >= 0 and Fs > 0
    events: list[tuple[float, str]] = []

    def f(x_: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        return plant.derivative(x_, u)

    def required(x_: NDArray[np.float64], u: NDArray[np.float64]) -> float:
        e = np.zeros(plant.m)
        e[fidx] = 1.0
        f0 = f(x_, u)
        return float(-f0[yaw] / (f(x_, u + e)[yaw] - f0[yaw]))

    def at_rest(x_: NDArray[np.float64], u: NDArray[np.float64]) -> tuple[str, float]:
        F = required(x_, u)
        if abs(F) <= Fs:
            return "stuck", 0.0
        return "slip", (1.0 if F < 0 else -1.0)

    mode, s = "free", 0.0
    out = [x.copy()]
    for k in range(sim.n_steps):
        t0 = k * T
        v = np.concatenate([sim.references[k], x])[gather]
        w = C @ z + D @ v
        u = np.zeros(plant.m)
        u[scatter] += w
        u += sim.feedforward[k]
        z = Phi @ z + Gam @ v
        if friction and k == 0:
            if x[yaw] == 0.0:
                mode, s = at_rest(x, u)
                if mode == "slip":
                    events.append((0.0, "breakaway"))
            else:
                mode, s = "slip", float(np.sign(x[yaw]))
        elif friction and mode == "stuck":
            m2, s2 = at_rest(x, u)
            if m2 == "slip":
                mode, s = m2, s2
                events.append((t0, "breakaway"))
        t, t1 = t0, t0 + T
        while t1 - t > 1e-15:
            uu = u.copy()
            if mode == "slip":
                uu[fidx] -= Fk * s

            if mode == "stuck":

                def rhs(_t: float, xx: NDArray[np.float64], uu: Any = uu) -> Any:
                    d = f(xx, uu)
                    e = np.zeros(plant.m)
                    e[fidx] = 1.0
                    d1 = f(xx, uu + e)
                    F = -d[yaw] / (d1[yaw] - d[yaw])
                    out_ = d + F * (d1 - d)
                    out_[yaw] = 0.0
                    return out_

                def ev(_t: float, xx: NDArray[np.float64], uu: Any = uu) -> float:
                    return Fs - abs(required(xx, uu))

            else:

                def rhs(_t: float, xx: NDArray[np.float64], uu: Any = uu) -> Any:
                    return f(xx, uu)

                def ev(_t: float, xx: NDArray[np.float64], uu: Any = s) -> float:
                    return float(uu * xx[yaw])  # uu: the slip direction

            ev.terminal = True  # type: ignore[attr-defined]
            ev.direction = -1  # type: ignore[attr-defined]
            sol = solve_ivp(
                rhs,
                (t, t1),
                x,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                events=ev if friction and mode != "free" else None,
            )
            if sol.status == 1 and sol.t_events[0].size:
                t = float(sol.t_events[0][0])
                x = sol.y_events[0][0].copy()
                if mode == "slip":
                    x[yaw] = 0.0
                    old = s
                    mode, s = at_rest(x, u)
                    if mode == "stuck":
                        events.append((t, "stick"))
                    elif s != old:
                        events.append((t, "reverse"))
                else:
                    F = required(x, u)
                    mode, s = "slip", (1.0 if F < 0 else -1.0)
                    events.append((t, "breakaway"))
            else:
                x = sol.y[:, -1].copy()
                t = t1
            if mode == "stuck":
                x[yaw] = 0.0
        out.append(x.copy())
    return np.array(out), events
