"""Continuous plants for the sampled-data loop: a compiled right-hand side plus names.

A :class:`Plant` is any right-hand side ``rhs(x, u, p, xdot)`` compiled as a numba
``cfunc`` with :data:`unicyclist.sim.engine.RHS_SIG`, its parameter vector ``p`` and the
names of its states and inputs (from :mod:`unicyclist.states`). The engine finds the
yaw rate, the friction input ``F``, pitch, roll and heading by name.

Linear plants are ``x' = A x + B u`` from :mod:`unicyclist.linear` (A.14). The nonlinear
plants of :mod:`unicyclist.mechanics.models` (the thesis's model, nonlinear in yaw rate,
and the full model) plug in through the same interface: their ``jit_rhs`` is wrapped in a
``cfunc`` on first use.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import control
import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist import linear
from unicyclist.errors import SimulationError
from unicyclist.params import FIELD_NAMES, Parameters
from unicyclist.sim import PLANT_KINDS
from unicyclist.sim.engine import RHS_SIG

__all__ = [
    "PLANT_KINDS",
    "Plant",
    "linear_full",
    "linear_lateral",
    "linear_longitudinal",
    "linear_plant",
    "make_plant",
    "nonlinear_plant",
    "params_vector",
]


@nb.cfunc(RHS_SIG, cache=True)
def linear_rhs(x, u, p, out):  # pragma: no cover - compiled
    """x' = A x + B u with p = [n, m, A (row major), B (row major)]."""
    n = int(p[0])
    m = int(p[1])
    ob = 2 + n * n
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[2 + i * n + j] * x[j]
        for j in range(m):
            s += p[ob + i * m + j] * u[j]
        out[i] = s


@dataclass(frozen=True)
class Plant:
    """A continuous plant the engine can integrate."""

    kind: str
    """``"linear"``, ``"thesis"``, ``"full"`` or a custom label."""
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    rhs: Any = field(repr=False)
    """numba cfunc with signature RHS_SIG."""
    p: NDArray[np.float64] = field(repr=False)
    wheel_speed: float = 0.0
    """Operating wheel speed, rad/s. In a linear plant Omega is the perturbation from it."""
    description: str = ""
    model: Any = field(default=None, repr=False, compare=False)
    """The NonlinearModel behind a nonlinear plant (None for linear ones)."""
    matrices: tuple[NDArray[np.float64], NDArray[np.float64]] | None = field(
        default=None, repr=False, compare=False
    )
    """(A, B) of a linear plant, for the exact zero-order-hold step."""

    @property
    def is_linear(self) -> bool:
        return self.matrices is not None

    def index(self, name: str) -> int:
        """Position of a state, -1 if the plant has none of that name."""
        return self.state_names.index(name) if name in self.state_names else -1

    def input_index(self, name: str) -> int:
        return self.input_names.index(name) if name in self.input_names else -1

    @property
    def n(self) -> int:
        return len(self.state_names)

    @property
    def m(self) -> int:
        return len(self.input_names)

    def derivative(self, x: Any, u: Any) -> NDArray[np.float64]:
        """x' at one point (plain Python call; for checks, not for loops)."""
        out = np.zeros(self.n)
        self.rhs(np.ascontiguousarray(x, float), np.ascontiguousarray(u, float), self.p, out)
        return out

    def initial_state(self, values: dict[str, float] | None = None) -> NDArray[np.float64]:
        """A state vector: the upright operating point with ``values`` set by name."""
        x = np.zeros(self.n)
        if self.model is not None and hasattr(self.model, "upright"):
            up = np.asarray(self.model.upright(self.wheel_speed, 0.0), float)
            if up.shape == x.shape:
                x = up.copy()
        elif "Omega" in self.state_names and self.kind != "linear":
            x[self.index("Omega")] = self.wheel_speed
        for k, v in (values or {}).items():
            i = self.index(k)
            if i < 0:
                raise SimulationError(
                    f"initial condition for {k!r}: the {self.kind} plant has states "
                    f"{', '.join(self.state_names)}"
                )
            x[i] = float(v)
        return x


def _linear_vector(A: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray[np.float64]:
    n, m = B.shape
    return np.concatenate([[float(n), float(m)], A.ravel(), B.ravel()]).astype(float)


def linear_plant(
    A: Any,
    B: Any,
    state_names: tuple[str, ...],
    input_names: tuple[str, ...],
    *,
    kind: str = "linear",
    wheel_speed: float = 0.0,
    description: str = "",
) -> Plant:
    """A plant ``x' = A x + B u`` with named states and inputs."""
    A = np.array(A, dtype=float, ndmin=2)
    B = np.array(B, dtype=float, ndmin=2)
    n = len(state_names)
    if A.shape != (n, n) or B.shape != (n, len(input_names)):
        raise SimulationError(
            f"linear plant: A is {A.shape} and B is {B.shape}, expected ({n}, {n}) and "
            f"({n}, {len(input_names)}) for states {state_names} and inputs {input_names}"
        )
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise SimulationError("linear plant: A and B must be finite")
    return Plant(
        kind=kind,
        state_names=tuple(state_names),
        input_names=tuple(input_names),
        rhs=linear_rhs,
        p=_linear_vector(A, B),
        wheel_speed=float(wheel_speed),
        description=description,
        matrices=(A, B),
    )


def _from_ss(sys: control.StateSpace, wheel_speed: float, description: str) -> Plant:
    return linear_plant(
        np.asarray(sys.A),
        np.asarray(sys.B),
        tuple(sys.state_labels),
        tuple(sys.input_labels),
        wheel_speed=wheel_speed,
        description=description,
    )


def linear_longitudinal(params: Parameters) -> Plant:
    """The decoupled longitudinal model of 3.2: [Omega, theta_dot, theta], Gamma_w."""
    return _from_ss(linear.longitudinal(params), 0.0, "linear longitudinal model (3.2)")


def linear_lateral(params: Parameters, wheel_speed: float) -> Plant:
    """The lateral model with heading (4.2, 4.8.2) at ``wheel_speed``; inputs Gamma_t, F."""
    return _from_ss(
        linear.lateral_heading(params, wheel_speed),
        wheel_speed,
        f"linear lateral model with heading at Omega_o = {wheel_speed:g} rad/s (4.2)",
    )


def linear_full(params: Parameters, wheel_speed: float, turntable_speed: float = 0.0) -> Plant:
    """The seven-state model of A.14 with the heading psi appended (psi' = psi_dot)."""
    sys = linear.full(params, wheel_speed, turntable_speed)
    A0, B0 = np.asarray(sys.A), np.asarray(sys.B)
    n = A0.shape[0]
    names = tuple(sys.state_labels)
    ipd = names.index("psi_dot")
    order = (*names[: ipd + 1], "psi", *names[ipd + 1 :])
    A = np.zeros((n + 1, n + 1))
    B = np.zeros((n + 1, B0.shape[1]))
    pos = [order.index(s) for s in names]
    A[np.ix_(pos, pos)] = A0
    B[pos, :] = B0
    A[order.index("psi"), order.index("psi_dot")] = 1.0
    return linear_plant(
        A,
        B,
        order,
        tuple(sys.input_labels),
        wheel_speed=wheel_speed,
        description=f"linear model A.14 with heading at Omega_o = {wheel_speed:g} rad/s",
    )


def params_vector(params: Parameters) -> NDArray[np.float64]:
    """The parameter vector of the nonlinear models' ``jit_rhs``, in FIELD_NAMES order."""
    return np.array([getattr(params, k) for k in FIELD_NAMES], dtype=float)


@cache
def _wrap(fn: Any) -> Any:
    """A cfunc calling a model's numba ``jit_rhs`` (compiled once per process)."""

    @nb.cfunc(RHS_SIG)
    def wrapped(x, u, p, out):  # pragma: no cover - compiled
        fn(x, u, p, out)

    return wrapped


def _models() -> Any:
    try:
        return importlib.import_module("unicyclist.mechanics.models")
    except ModuleNotFoundError as exc:
        raise SimulationError(
            "the nonlinear plants need unicyclist.mechanics.models, which this installation "
            "lacks; use --plant linear"
        ) from exc


def nonlinear_plant(kind: str, params: Parameters, wheel_speed: float = 0.0) -> Plant:
    """The thesis's model (``"thesis"``) or the full nonlinear model (``"full"``)."""
    mod = _models()
    if kind == "thesis":
        model = mod.thesis_model()
    elif kind == "full":
        model = mod.full_model()
    else:
        raise SimulationError(f"unknown nonlinear plant {kind!r}; expected 'thesis' or 'full'")
    return Plant(
        kind=kind,
        state_names=tuple(model.state_names),
        input_names=tuple(model.input_names),
        rhs=_wrap(model.jit_rhs),
        p=params_vector(params),
        wheel_speed=float(wheel_speed),
        description=getattr(model, "description", f"{kind} nonlinear model"),
        model=model,
    )


def make_plant(kind: str, params: Parameters, wheel_speed: float = 0.0) -> Plant:
    """A plant by kind: ``linear`` is the full linear model with heading (A.14)."""
    if kind == "linear":
        return linear_full(params, wheel_speed)
    if kind in ("thesis", "full"):
        return nonlinear_plant(kind, params, wheel_speed)
    raise SimulationError(f"unknown plant {kind!r}; expected one of {', '.join(PLANT_KINDS)}")
