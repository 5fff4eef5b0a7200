"""Numeric nonlinear models of the turntable unicycle, generated from the Kane derivation.

Two models share one interface, :class:`NonlinearModel`:

``full_model()``
    Nonlinear in every angle and rate (thesis appendix 1 without its approximations):
    exact rigid wheel, frame and turntable, the wheel rolling without slip. State
    (:data:`NONLINEAR_STATES`, 12 entries)::

        Omega, theta_dot, theta, phi_dot, phi, psi_dot, psi, eta_dot, eta, chi, x, y

    ``Omega`` is the TOTAL wheel spin rate about its axle relative to the axle frame
    (which yaws and rolls but does not pitch), ``chi`` its angle; ``theta`` the frame's
    pitch (positive leans forward), ``phi`` roll (positive leans to the right of the
    heading), ``psi`` yaw (heading, positive turns left), ``eta_dot`` the TOTAL turntable
    rate relative to the frame and ``eta`` its angle; ``(x, y)`` the contact point on the
    ground (m). The contact point moves at ``r_w Omega`` along the heading.

``thesis_model()``
    The thesis's A.12: first order in every perturbation except the yaw rate, derived
    from the same Kane equations with the wheel's and turntable's inertia written in their
    carriers' axes (A.8). State (:data:`A12_STATES`, 14 entries): the 12 above, with
    the same meanings (total rates), followed by the two reference rates ``Omega_o`` and
    ``eta_dot_o`` of the expansion, which stay constant. Like the thesis's, the
    expansion treats the pitch, roll, wheel and turntable accelerations as small: it is
    meant for a controlled robot near upright, not for free falls or steady turns at a
    large yaw rate without the matching lean.

Inputs (both models, :data:`INPUTS`): ``Gamma_w`` wheel motor torque (times ``n_w``,
between frame and wheel), ``Gamma_t`` turntable motor torque (times ``n_t``, between
frame and turntable; a positive value turns the frame positively and the turntable
negatively about the frame's vertical, as A.14's B has it), ``F`` yaw torque at the
contact on the wheel, about the vertical (N m). The viscous yaw friction
``-f_psi psi_dot`` is part of both models (set ``f_psi = 0`` for none).

API (for the simulator and the report)::

    m = full_model()                  # or thesis_model()
    m.state_names, m.input_names      # tuples of str
    p = m.param_vector(params)        # np.array([getattr(params, k) for k in FIELD_NAMES])
    m.jit_rhs(x, u, p, out)           # numba @njit, float64 arrays, writes dx/dt to out
    m.rhs(x, u, params)               # numpy wrapper -> dx/dt
    m.rhs_batch(X, U, params)         # rows of states and inputs -> rows of dx/dt
    m.energy(x, params)               # kinetic + gravitational energy, J
    m.upright(wheel_speed, turntable_speed=0.0)  # upright rolling, zero perturbations
    m.perturbation(x, wheel_speed, turntable_speed)  # the 7 A.14 states of x
    linearise(m, params, wheel_speed, turntable_speed) -> Linearisation(A, B)

:func:`linearise` differentiates the generated right-hand side by complex steps (exact
to rounding) about upright rolling and returns ``A`` (7x7) and ``B`` (7x3) in the A.14
states :data:`unicyclist.states.FULL_STATES` and inputs
:data:`unicyclist.states.FULL_INPUTS`. Nothing is derived at import time; the generated
code lives in :mod:`unicyclist.mechanics.generated.equations`.

Caveat: A.14 writes the rotor inertias in their carriers' axes, which is exact only for
an axisymmetric wheel (``I1_W = I3_W``) and turntable (``I1_T = I2_T``). For other rotors
the full model's linearisation is taken at ``chi = eta = 0`` and differs from A.14.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from unicyclist import states
from unicyclist.errors import ModelError, ModelTypeError
from unicyclist.mechanics.generated import equations as _gen
from unicyclist.params import FIELD_NAMES, Parameters

__all__ = [
    "A12_STATES",
    "INPUTS",
    "NONLINEAR_STATES",
    "Linearisation",
    "NonlinearModel",
    "check_operating_point",
    "full_model",
    "linearise",
    "param_vector",
    "thesis_model",
]

Array = NDArray[np.float64]

NONLINEAR_STATES: tuple[str, ...] = tuple(_gen.NONLINEAR_STATES)
A12_STATES: tuple[str, ...] = tuple(_gen.A12_STATES)
assert NONLINEAR_STATES == states.NONLINEAR_STATES and A12_STATES == states.A12_STATES
INPUTS: tuple[str, ...] = tuple(_gen.INPUTS)

if tuple(_gen.PARAM_NAMES) != tuple(FIELD_NAMES):  # pragma: no cover - guards a stale file
    raise ImportError(
        "unicyclist.mechanics.generated.equations is stale (parameter order differs); "
        "run python -m unicyclist.mechanics.codegen"
    )


def check_operating_point(wheel_speed: float, turntable_speed: float = 0.0) -> None:
    """Raise a clear error for a non-finite operating point."""
    for name, v in (("wheel speed Omega_o", wheel_speed), ("turntable speed", turntable_speed)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ModelError(f"{name} = {v!r} rad/s must be a finite number")


def param_vector(params: Parameters) -> Array:
    """The parameters as the ``p`` array of the generated functions (FIELD_NAMES order)."""
    if not isinstance(params, Parameters):
        raise ModelTypeError(f"params must be a Parameters value, got {type(params).__name__}")
    return np.array([float(getattr(params, k)) for k in FIELD_NAMES])


def _batch(fn: Callable[..., None]) -> Callable[..., None]:
    @njit(cache=False)
    def run(X: Array, U: Array, p: Array, OUT: Array) -> None:  # pragma: no cover - jitted
        for i in range(X.shape[0]):
            fn(X[i], U[i], p, OUT[i])

    return run


@dataclass(frozen=True)
class NonlinearModel:
    """A generated nonlinear model (see the module docstring for states and inputs)."""

    name: str
    """``"full"`` or ``"thesis"``."""
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    jit_rhs: Any
    """numba function ``rhs(x, u, p, out) -> None`` writing dx/dt into ``out``."""
    jit_energy: Any
    """numba function ``energy(x, p) -> float``."""
    description: str = ""

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def param_vector(self, params: Parameters) -> Array:
        """``p`` for :attr:`jit_rhs`."""
        return param_vector(params)

    def _check(self, x: ArrayLike, u: ArrayLike | None = None) -> tuple[Array, Array]:
        xa = np.asarray(x, dtype=float)
        if xa.shape != (self.n_states,):
            raise ModelError(
                f"state of the {self.name} model must have {self.n_states} entries "
                f"{self.state_names}, got shape {xa.shape}"
            )
        ua = np.zeros(3) if u is None else np.asarray(u, dtype=float)
        if ua.shape != (3,):
            raise ModelError(f"input must have 3 entries {self.input_names}, got shape {ua.shape}")
        return np.ascontiguousarray(xa), np.ascontiguousarray(ua)

    def rhs(self, x: ArrayLike, u: ArrayLike | None, params: Parameters) -> Array:
        """State derivative dx/dt at state ``x`` and inputs ``u`` (zeros if None)."""
        xa, ua = self._check(x, u)
        out = np.empty(self.n_states)
        self.jit_rhs(xa, ua, param_vector(params), out)
        return out

    def rhs_batch(self, X: ArrayLike, U: ArrayLike, params: Parameters) -> Array:
        """Derivatives for many states at once: ``X`` (k, n), ``U`` (k, 3) -> (k, n)."""
        Xa = np.ascontiguousarray(np.asarray(X, dtype=float))
        Ua = np.ascontiguousarray(np.asarray(U, dtype=float))
        if Xa.ndim != 2 or Xa.shape[1] != self.n_states or Ua.shape != (Xa.shape[0], 3):
            raise ModelError(
                f"rhs_batch needs X of shape (k, {self.n_states}) and U of shape (k, 3), "
                f"got {Xa.shape} and {Ua.shape}"
            )
        out = np.empty_like(Xa)
        _batch_runner(self.name)(Xa, Ua, param_vector(params), out)
        return out

    def energy(self, x: ArrayLike, params: Parameters) -> float:
        """Total mechanical energy (kinetic + gravitational, zero at ground level), J."""
        xa, _ = self._check(x)
        return float(self.jit_energy(xa, param_vector(params)))

    def upright(self, wheel_speed: float, turntable_speed: float = 0.0) -> Array:
        """Upright rolling at wheel rate ``wheel_speed`` (total Omega, rad/s) with the
        turntable at ``turntable_speed`` relative to the frame; angles, position zero."""
        check_operating_point(wheel_speed, turntable_speed)
        x = np.zeros(self.n_states)
        x[self.state_names.index("Omega")] = wheel_speed
        x[self.state_names.index("eta_dot")] = turntable_speed
        if self.name == "thesis":
            x[self.state_names.index("Omega_o")] = wheel_speed
            x[self.state_names.index("eta_dot_o")] = turntable_speed
        return x

    def perturbation(
        self,
        x: ArrayLike,
        wheel_speed: float | None = None,
        turntable_speed: float | None = None,
    ) -> Array:
        """The seven A.14 perturbation states of ``x`` (order
        :data:`unicyclist.states.FULL_STATES`): wheel and turntable rates less the
        reference rates. The thesis model defaults to its carried reference rates."""
        xa, _ = self._check(x)
        if self.name == "thesis":
            W = xa[self.state_names.index("Omega_o")] if wheel_speed is None else wheel_speed
            E = (
                xa[self.state_names.index("eta_dot_o")]
                if turntable_speed is None
                else turntable_speed
            )
        else:
            if wheel_speed is None:
                raise ModelError("perturbation of the full model needs the reference wheel speed")
            W, E = wheel_speed, 0.0 if turntable_speed is None else turntable_speed
        idx = [self.state_names.index(n) for n in states.FULL_STATES]
        d = xa[idx].copy()
        d[states.FULL_STATES.index("Omega")] -= W
        d[states.FULL_STATES.index("eta_dot")] -= E
        return d


_BATCH: dict[str, Callable[..., None]] = {}


def _batch_runner(name: str) -> Callable[..., None]:
    if name not in _BATCH:
        fn = _gen.full_rhs if name == "full" else _gen.thesis_rhs
        _BATCH[name] = _batch(fn)
    return _BATCH[name]


def full_model() -> NonlinearModel:
    """The fully nonlinear model (exact rigid bodies, rolling without slip)."""
    return NonlinearModel(
        name="full",
        state_names=NONLINEAR_STATES,
        input_names=INPUTS,
        jit_rhs=_gen.full_rhs,
        jit_energy=_gen.full_energy,
        description="nonlinear in every angle and rate (Kane, rolling constraints)",
    )


def thesis_model() -> NonlinearModel:
    """The thesis's A.12 model: linear in all perturbations except the yaw rate."""
    return NonlinearModel(
        name="thesis",
        state_names=A12_STATES,
        input_names=INPUTS,
        jit_rhs=_gen.thesis_rhs,
        jit_energy=_gen.thesis_energy,
        description="first order in every perturbation except yaw rate (A.12)",
    )


class Linearisation(NamedTuple):
    """A and B of x' = A x + B u in the A.14 states and inputs."""

    A: Array
    B: Array


def linearise(
    model: NonlinearModel,
    params: Parameters,
    wheel_speed: float = 0.0,
    turntable_speed: float = 0.0,
) -> Linearisation:
    """Jacobians of ``model`` about upright rolling, reduced to the seven A.14 states.

    Complex-step differentiation of the generated right-hand side (its Python form,
    ``jit_rhs.py_func``), exact to rounding error.
    """
    p = param_vector(params)
    x0 = model.upright(wheel_speed, turntable_speed).astype(complex)
    u0 = np.zeros(3, dtype=complex)
    fn = model.jit_rhs.py_func
    h = 1e-30
    idx = [model.state_names.index(n) for n in states.FULL_STATES]
    A = np.zeros((7, 7))
    B = np.zeros((7, 3))
    out = np.zeros(model.n_states, dtype=complex)
    for j, k in enumerate(idx):
        x = x0.copy()
        x[k] += 1j * h
        fn(x, u0, p, out)
        A[:, j] = out.imag[idx] / h
    for j in range(3):
        u = u0.copy()
        u[j] += 1j * h
        fn(x0, u, p, out)
        B[:, j] = out.imag[idx] / h
    return Linearisation(A=A + 0.0, B=B + 0.0)
