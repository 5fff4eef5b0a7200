"""Stability of the loop that runs: plant and digital controller at the sample period.

A continuous design is judged by its closed-loop poles; but the controller runs on a
computer that samples the plant every ``T`` seconds and holds its command in between
(zero-order hold), through motors that follow the command with a lag. A continuous
pole far to the left (say -230 rad/s with ``T`` = 0.01 s, ``|s T|`` = 2.3) cannot be
realised by such a loop, which may then be unstable although the continuous one is not.

:func:`sampled_closed_loop` builds the closed loop that the simulator runs:

- the plant ``x' = A x + B u`` (inputs named as the compensator's outputs), augmented
  with a first-order lag ``a' = (u_cmd - a) / tau`` per motor that has one, discretised
  exactly for a zero-order hold at ``T`` (3.12.1): ``x[k+1] = Phi x[k] + Gamma u[k]``;
- the compensator ``z' = Ac z + Bc v``, ``u = Cc z + Dc v`` discretised the same way (as
  :class:`unicyclist.sim.controllers.LinearController` runs it), reading the plant states
  it names (``v = S x``) with the references held at zero;

and returns the eigenvalues of

    [x; z][k+1] = [[Phi + Gamma Dc S, Gamma Cc], [Gamma_c S, Phi_c]] [x; z][k].

The loop is stable when every eigenvalue lies strictly inside the unit circle. Plant
states that drive nothing and that the compensator does not read (the turntable rate
``eta_dot``, a pure integrator) are left out, as in the continuous verdict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import NDArray

from unicyclist.design.discrete import zoh
from unicyclist.errors import DesignError

__all__ = ["SampledLoop", "sampled_closed_loop", "zoh_pair"]

Matrix = NDArray[np.float64]


def zoh_pair(A: Matrix, B: Matrix, T: float) -> tuple[Matrix, Matrix]:
    """Exact zero-order-hold equivalent (Phi, Gamma) of ``x' = A x + B u`` (3.12.1):
    :func:`unicyclist.design.discrete.zoh`."""
    d = zoh(A, B, T)
    return d.Phi, d.Gamma


@dataclass(frozen=True)
class SampledLoop:
    """The implemented closed loop: digital controller, zero-order hold, motor lags."""

    sample_period: float
    """Controller sample period T, s."""
    eigenvalues: NDArray[np.complex128]
    """Eigenvalues of the closed-loop transition matrix over one period."""
    state_names: tuple[str, ...]
    """Plant states, motor lag states (``lag_<input>``), compensator states."""
    time_constants: dict[str, float] = field(default_factory=dict)
    """Motor lags included, s per plant input."""

    @property
    def spectral_radius(self) -> float:
        """Largest |eigenvalue|; below 1 for a stable loop."""
        return float(np.max(np.abs(self.eigenvalues))) if self.eigenvalues.size else 0.0

    @property
    def stable(self) -> bool:
        """Every eigenvalue strictly inside the unit circle (and finite)."""
        r = self.spectral_radius
        return bool(math.isfinite(r) and r < 1.0)

    @property
    def equivalent_poles(self) -> NDArray[np.complex128]:
        """``ln(z) / T``: the continuous poles the discrete eigenvalues correspond to
        (comparable with the continuous loop's poles), sorted by real part."""
        z = self.eigenvalues.astype(np.complex128)
        z = np.where(z == 0, np.finfo(float).tiny, z)
        s = np.asarray(np.log(z) / self.sample_period, dtype=np.complex128)
        return s[np.lexsort((s.imag, s.real))]


def _unused_integrators(A: Matrix, names: list[str], read: set[str]) -> list[int]:
    """States whose column of A is zero (they drive nothing) and that nobody reads."""
    return [
        i
        for i, s in enumerate(names)
        if s not in read and not np.any(A[np.arange(A.shape[0]) != i, i]) and A[i, i] == 0
    ]


def sampled_closed_loop(
    plant: control.StateSpace,
    compensator: control.StateSpace,
    sample_period: float,
    *,
    time_constants: Mapping[str, float] | None = None,
) -> SampledLoop:
    """The closed loop of a continuous compensator run digitally at ``sample_period``.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous linear plant with named states and inputs (its outputs are ignored:
        the compensator reads plant states by name, as the simulator's sensors give
        every state).
    compensator : control.StateSpace
        Continuous compensator whose inputs are plant state names or references (any
        other name, held at zero) and whose outputs are plant input names.
    sample_period : float
        Controller sample period T, s (> 0).
    time_constants : mapping, optional
        First-order motor lag per plant input, s (absent or 0: none).

    Returns
    -------
    SampledLoop
        Eigenvalues of the closed-loop transition matrix and the stability verdict.

    Raises
    ------
    DesignError
        For a non-positive sample period, a negative lag, or a compensator output that
        is no plant input.

    References
    ----------
    Thesis 3.12 (zero-order-hold discretisation of the compensators) and 2.2.1 (motor
    time constants).
    """
    T = float(sample_period)
    if not (math.isfinite(T) and T > 0):
        raise DesignError(f"sample period T = {sample_period!r} s must be a positive number")
    taus = dict(time_constants or {})
    for k, v in taus.items():
        if not (math.isfinite(v) and v >= 0):
            raise DesignError(f"motor time constant for {k!r} = {v!r} s must be >= 0")
    A = np.asarray(plant.A, float)
    B = np.asarray(plant.B, float)
    xs = list(plant.state_labels)
    us = list(plant.input_labels)
    Ac, Bc, Cc, Dc = (
        np.asarray(m, float) for m in (compensator.A, compensator.B, compensator.C, compensator.D)
    )
    c_in, c_out = list(compensator.input_labels), list(compensator.output_labels)
    for o in c_out:
        if o not in us:
            raise DesignError(f"compensator output {o!r} is not a plant input {us}")
    drop = _unused_integrators(A, xs, set(c_in))
    keep = [i for i in range(len(xs)) if i not in drop]
    A, B, xs = A[np.ix_(keep, keep)], B[keep], [xs[i] for i in keep]
    n = len(xs)
    B = B[:, [us.index(o) for o in c_out]]  # only the driven inputs
    lagged = [j for j, o in enumerate(c_out) if taus.get(o, 0.0) > 0]
    nl, m = len(lagged), len(c_out)
    # x_a = [x; a]: a' = (u - a)/tau for lagged inputs; x' = A x + B_direct u + B_lag a
    Aa = np.zeros((n + nl, n + nl))
    Ba = np.zeros((n + nl, m))
    Aa[:n, :n] = A
    for j in range(m):
        if j not in lagged:
            Ba[:n, j] = B[:, j]
    for r, j in enumerate(lagged):
        tau = taus[c_out[j]]
        Aa[:n, n + r] = B[:, j]
        Aa[n + r, n + r] = -1.0 / tau
        Ba[n + r, j] = 1.0 / tau
    Phi, Gam = zoh_pair(Aa, Ba, T)
    S = np.zeros((len(c_in), n + nl))
    for r, s in enumerate(c_in):
        if s in xs:
            S[r, xs.index(s)] = 1.0
    nz = Ac.shape[0]
    if nz:
        Phic, Gamc = zoh_pair(Ac, Bc, T)
    else:
        Phic, Gamc = np.zeros((0, 0)), np.zeros((0, len(c_in)))
    Cc = Cc.reshape(m, nz)
    M = np.block(
        [
            [Phi + Gam @ Dc @ S, Gam @ Cc],
            [Gamc @ S, Phic],
        ]
    )
    if not np.all(np.isfinite(M)):
        eig = np.full(M.shape[0], complex(np.inf))
    else:
        eig = np.linalg.eigvals(M)
    names = (
        tuple(xs)
        + tuple(f"lag_{c_out[j]}" for j in lagged)
        + tuple(compensator.state_labels if nz else ())
    )
    return SampledLoop(
        sample_period=T,
        eigenvalues=eig[np.argsort(-np.abs(eig))],
        state_names=names,
        time_constants={c_out[j]: taus[c_out[j]] for j in lagged},
    )
