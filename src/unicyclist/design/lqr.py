"""Continuous-time linear quadratic regulator (3.5.2, 4.7.2.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from unicyclist.analysis import modal_controllability
from unicyclist.errors import DesignError

__all__ = ["LQRResult", "lqr"]

Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class LQRResult:
    """Optimal state feedback u = -gain x minimising the integral of x'Qx + u'Ru."""

    gain: Matrix
    """G = R^-1 B' P, shape (inputs, states)."""
    poles: NDArray[np.complex128]
    """Eigenvalues of A - B G, sorted by real part."""
    riccati: Matrix
    """P, the stabilising solution of the control algebraic Riccati equation."""

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 0))


def lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *, what: str = "plant"
) -> LQRResult:
    """Solve  -PA - A'P - Q + P B R^-1 B' P = 0  and return G = R^-1 B' P (4.7.2.1).

    Raises :class:`DesignError` naming the unstable mode when (A, B) is not
    stabilisable, instead of returning a gain that cannot work.
    """
    a = np.asarray(A, float)
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    q = np.asarray(Q, float).reshape(n, n)
    r = np.atleast_2d(np.asarray(R, float))
    for m in modal_controllability(a, b):
        if not m.controllable and m.eigenvalue.real >= -1e-12:
            raise DesignError(
                f"LQR for the {what}: the mode at s = {m.eigenvalue:.4g} is not controllable "
                "from the input and not stable, so no feedback can stabilise it"
            )
    try:
        p = sla.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"LQR for the {what}: the Riccati equation has no solution ({exc})"
        ) from None
    g = np.linalg.solve(r, b.T @ p)  # G = R^-1 B' P
    poles = np.linalg.eigvals(a - b @ g)
    poles = poles[np.lexsort((poles.imag, poles.real))]
    if not np.all(np.isfinite(g)) or np.any(poles.real >= 0):
        raise DesignError(
            f"LQR for the {what}: no stabilising gain (is a marginal mode unobservable "
            "through Q?); closed-loop poles would be " + ", ".join(f"{z:.4g}" for z in poles)
        )
    return LQRResult(gain=g, poles=poles.astype(complex), riccati=p)
