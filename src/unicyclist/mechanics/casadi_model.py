"""The fully nonlinear equations of motion as a CasADi function, for optimal control.

The symbolic Kane derivation of :mod:`unicyclist.mechanics.derive` is turned into CasADi
expressions (``sympy.lambdify`` with CasADi's functions), so that an optimiser sees
exactly the plant the simulator integrates: the same mass matrix, forcing and
kinematics, in the state order of :data:`unicyclist.mechanics.models.NONLINEAR_STATES`. The
accelerations come from a symbolic linear solve of ``M u_dot = f`` (appendix 1, A.12
before its expansion), and CasADi differentiates the result exactly by algorithmic
differentiation.

Building the function derives the equations (about a second) and is cached per process.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca
import sympy as sp

from unicyclist.mechanics.derive import derive
from unicyclist.mechanics.models import INPUTS, NONLINEAR_STATES
from unicyclist.params import FIELD_NAMES

__all__ = ["full_rhs_casadi"]

_CASADI_MODULE = {
    "sin": ca.sin,
    "cos": ca.cos,
    "tan": ca.tan,
    "sqrt": ca.sqrt,
    "Abs": ca.fabs,
}


@cache
def full_rhs_casadi() -> Any:
    """CasADi function ``f(x, u, p) -> dx/dt`` of the fully nonlinear model.

    Returns
    -------
    casadi.Function
        Inputs ``x`` (12, :data:`~unicyclist.mechanics.models.NONLINEAR_STATES`), ``u`` (3,
        :data:`~unicyclist.mechanics.models.INPUTS`: ``Gamma_w``, ``Gamma_t``, ``F``) and
        ``p`` (19, :data:`unicyclist.params.FIELD_NAMES`); output ``xdot`` (12). It equals
        :func:`unicyclist.mechanics.generated.equations.full_rhs` to rounding error.

    References
    ----------
    Thesis appendix 1 (A.3 kinematics, A.9-A.12 Kane's equations), without the
    small-angle expansion.
    """
    eq = derive(exact=True)
    names = list(NONLINEAR_STATES)
    xs = [sp.Symbol(n) for n in names]
    us = list(eq.inputs)
    ps = [eq.params[k] for k in FIELD_NAMES]
    args = [*xs, *us, *ps]
    n = len(eq.speeds)
    mass = [eq.mass[i, j] for i in range(n) for j in range(n)]
    forcing = [eq.forcing[i] for i in range(n)]
    kin = {s.name: e for s, e in eq.kinematics.items()}
    exprs = [*mass, *forcing, kin["x"], kin["y"]]
    fn = sp.lambdify(args, exprs, modules=[_CASADI_MODULE], cse=True)

    x = ca.SX.sym("x", len(names))
    u = ca.SX.sym("u", len(INPUTS))
    p = ca.SX.sym("p", len(FIELD_NAMES))
    vals = fn(
        *[x[i] for i in range(len(names))],
        *[u[i] for i in range(3)],
        *[p[i] for i in range(len(FIELD_NAMES))],
    )
    M = ca.reshape(ca.vertcat(*vals[: n * n]), n, n).T  # row-major list -> matrix
    f = ca.vertcat(*vals[n * n : n * n + n])
    acc = ca.solve(M, f)  # M u_dot = f (symmetric positive definite)
    speed_names = [s.name for s in eq.speeds]
    rates: dict[str, Any] = {sp_name: acc[i] for i, sp_name in enumerate(speed_names)}
    # coordinate rates: theta' = theta_dot, ..., chi' = Omega; x', y' by rolling
    for s, e in eq.kinematics.items():
        if s.name in ("x", "y"):
            continue
        rates[s.name] = x[names.index(str(e))]
    rates["x"] = vals[n * n + n]
    rates["y"] = vals[n * n + n + 1]
    xdot = ca.vertcat(*[rates[k] for k in names])
    return ca.Function("full_rhs", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
