"""Steady-state Kalman filter with process noise entering through the input (3.7, 4.7.2.2).

In the thesis's use the noise intensities are tuning knobs that place the filter poles,
in the LQG manner, rather than measured statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from unicyclist.analysis import modal_controllability
from unicyclist.errors import DesignError

__all__ = ["KalmanResult", "kalman"]

Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class KalmanResult:
    """Estimator x_hat' = A x_hat + B u + H (y - C x_hat)."""

    gain: Matrix
    """H = Sigma C' V^-1, shape (states, outputs)."""
    poles: NDArray[np.complex128]
    """Eigenvalues of A - H C (the filter error dynamics), sorted by real part."""
    covariance: Matrix
    """Sigma, the steady-state error covariance (filter Riccati equation)."""

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 0))


def kalman(
    A: ArrayLike,
    G: ArrayLike,
    C: ArrayLike,
    process_intensity: ArrayLike,
    sensor_covariance: ArrayLike,
    *,
    what: str = "plant",
) -> KalmanResult:
    """Solve  0 = A S + S A' + G Xi G' - S C' V^-1 C S  and return H = S C' V^-1 (3.7).

    ``G`` is the process-noise input matrix (the plant's B in the thesis), ``Xi`` its
    intensity and ``V`` the sensor-noise intensity. Raises :class:`DesignError` when an
    unstable mode is unobservable.
    """
    a = np.asarray(A, float)
    n = a.shape[0]
    g = np.asarray(G, float).reshape(n, -1)
    c = np.asarray(C, float).reshape(-1, n)
    xi = np.atleast_2d(np.asarray(process_intensity, float))
    v = np.atleast_2d(np.asarray(sensor_covariance, float))
    for m in modal_controllability(a.T, c.T):
        if not m.controllable and m.eigenvalue.real >= -1e-12:
            raise DesignError(
                f"Kalman filter for the {what}: the mode at s = {m.eigenvalue:.4g} is not "
                "observable from the sensors and not stable, so no estimator converges"
            )
    try:
        s = sla.solve_continuous_are(a.T, c.T, g @ xi @ g.T, v)  # dual of the LQR equation
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"Kalman filter for the {what}: the Riccati equation has no solution ({exc})"
        ) from None
    h = s @ c.T @ np.linalg.inv(v)  # H = Sigma C' V^-1
    poles = np.linalg.eigvals(a - h @ c)
    poles = poles[np.lexsort((poles.imag, poles.real))]
    if not np.all(np.isfinite(h)) or np.any(poles.real >= 0):
        raise DesignError(
            f"Kalman filter for the {what}: no stable filter (is a marginal mode not "
            "excited by the process noise?); filter poles would be "
            + ", ".join(f"{z:.4g}" for z in poles)
        )
    return KalmanResult(gain=h, poles=poles.astype(complex), covariance=s)
