"""Analysis of linear models: eigenstructure, controllability, observability, zeros,
transfer functions in factored form, frequency responses and root loci.

Functions take python-control ``StateSpace`` objects (or plain matrices where stated)
and return small named results.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from unicyclist.errors import ModelError
from unicyclist.params import Parameters

__all__ = [
    "Eigenstructure",
    "FactoredTF",
    "FrequencyResponse",
    "LoopMargins",
    "ModalTest",
    "bandwidth",
    "controllability_matrix",
    "controllability_rank",
    "crossover_frequency",
    "eigenstructure",
    "frequency_response",
    "loop_margins",
    "modal_controllability",
    "modal_controllability_naive",
    "observability_rank",
    "roll_critical_speed",
    "root_locus",
    "siso_system",
    "siso_tf",
    "transmission_zeros",
]

Matrix = NDArray[np.float64]
CVector = NDArray[np.complex128]


def _mats(sys: control.StateSpace) -> tuple[Matrix, Matrix, Matrix, Matrix]:
    return (
        np.asarray(sys.A, float),
        np.asarray(sys.B, float),
        np.asarray(sys.C, float),
        np.asarray(sys.D, float),
    )


# ----------------------------------------------------------------------------- modes


@dataclass(frozen=True)
class Eigenstructure:
    """Eigenvalues and unit-norm right eigenvectors (columns), sorted by real part."""

    values: CVector
    vectors: NDArray[np.complex128]

    def vector_for(self, value: complex) -> CVector:
        """The eigenvector of the eigenvalue nearest ``value``."""
        i = int(np.argmin(np.abs(self.values - value)))
        return self.vectors[:, i]


def eigenstructure(A: ArrayLike | control.StateSpace) -> Eigenstructure:
    """Eigenvalues and unit-norm eigenvectors, each scaled so that its largest-magnitude
    entry is real and positive (eigenvector signs are otherwise arbitrary)."""
    a = np.asarray(A.A if isinstance(A, control.StateSpace) else A, dtype=float)
    w, v = np.linalg.eig(a)
    order = np.lexsort((w.imag, w.real))
    w, v = w[order], v[:, order].astype(complex)
    for j in range(v.shape[1]):
        col = v[:, j] / np.linalg.norm(v[:, j])
        k = int(np.argmax(np.abs(col)))
        col = col * (abs(col[k]) / col[k])
        v[:, j] = col
    return Eigenstructure(values=w, vectors=v)


def controllability_matrix(A: ArrayLike, B: ArrayLike) -> Matrix:
    """[B, AB, ..., A^(n-1) B] (4.3.2)."""
    a = np.asarray(A, float)
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    blocks = [b]
    for _ in range(a.shape[0] - 1):
        blocks.append(a @ blocks[-1])
    return np.hstack(blocks)


def _rank(m: Matrix, rtol: float = 1e-9) -> int:
    s = np.linalg.svd(m, compute_uv=False)
    return int(np.sum(s > rtol * max(s[0], 1e-300))) if s.size else 0


def controllability_rank(A: ArrayLike, B: ArrayLike, rtol: float = 1e-9) -> int:
    """Rank of the controllability matrix, by singular values with relative tolerance.

    The columns A^k B are balanced to unit norm first, so that the differing scales of
    the powers of A do not hide or invent a rank.
    """
    cm = controllability_matrix(A, B)
    norms = np.linalg.norm(cm, axis=0)
    norms[norms == 0] = 1.0
    return _rank(cm / norms, rtol)


def observability_rank(A: ArrayLike, C: ArrayLike, rtol: float = 1e-9) -> int:
    """Rank of the observability matrix [C; CA; ...; CA^(n-1)] (4.3.1)."""
    a = np.asarray(A, float)
    return controllability_rank(a.T, np.asarray(C, float).reshape(-1, a.shape[0]).T, rtol)


@dataclass(frozen=True)
class ModalTest:
    """Controllability of one (possibly repeated) eigenvalue."""

    eigenvalue: complex
    multiplicity: int
    """Algebraic multiplicity (the eigenvalue's cluster size)."""
    geometric_multiplicity: int
    rank: int
    """rank [lambda I - A, B]; the mode is controllable when it equals n (PBH test)."""
    controllable: bool
    naive_input_coupling: float = 0.0
    """Smallest |w_i^H B| over the cluster's unit left eigenvectors from the
    eigen-solver (the naive modal test), for comparison."""


def modal_controllability_naive(A: ArrayLike, B: ArrayLike, tol: float = 1e-9) -> bool:
    """The naive modal test of 4.3.2: all |w_i^H B| > 0 over the unit left eigenvectors
    that an eigen-solver returns.

    This is *wrong* for repeated eigenvalues with more independent eigenvectors than
    inputs: any basis of the eigenspace gives non-zero couplings, yet a single input can
    steer only one direction of it. Kept to demonstrate the pitfall; use
    :func:`modal_controllability`.
    """
    a = np.asarray(A, float)
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    _, wl = sla.eig(a, left=True, right=False)  # columns: unit left eigenvectors
    coupling = np.linalg.norm(wl.conj().T @ b, axis=1)
    return bool(np.all(coupling > tol * max(1.0, float(np.abs(b).max()))))


def _clusters(values: CVector, tol: float, scale: float) -> list[list[int]]:
    """Indices of ``values`` grouped by distance: two eigenvalues are one cluster when they
    differ by at most ``tol`` times the larger of their moduli and ``scale`` (the matrix
    norm, so that the grouping does not change when the matrix is scaled, e.g. by a change
    of time unit, and the split of a defective eigenvalue stays one cluster)."""
    groups: list[list[int]] = []
    for i, lam in enumerate(values):
        for g in groups:
            mu = values[g[0]]
            if abs(mu - lam) <= tol * max(abs(mu), abs(lam), scale):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def modal_controllability(
    A: ArrayLike, B: ArrayLike, *, cluster_tol: float = 1e-6, rtol: float = 1e-9
) -> list[ModalTest]:
    """Popov-Belevitch-Hautus test per distinct eigenvalue: the mode lambda is
    controllable iff rank [lambda I - A, B] = n. Correct for repeated eigenvalues.

    Eigenvalues that differ by at most ``cluster_tol`` times the larger of their moduli
    and the spectral norm of ``A`` are tested as one repeated mode (at their mean), so the
    result does not change when ``A`` and ``B`` are scaled together (a change of time
    unit). ``rtol`` is the relative rank tolerance of the PBH matrices."""
    a = np.asarray(A, float)
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    n = a.shape[0]
    w, wl = sla.eig(a, left=True, right=False)  # columns of wl: unit left eigenvectors
    out = []
    for g in _clusters(w, cluster_tol, float(np.linalg.norm(a, 2)) if n else 0.0):
        lam = complex(np.mean(w[g]))
        pbh = np.hstack([lam * np.eye(n) - a, b])
        r = _rank(pbh, rtol)
        geo = n - _rank(lam * np.eye(n) - a, rtol)
        naive = float(np.min(np.linalg.norm(wl[:, g].conj().T @ b, axis=1)))
        out.append(
            ModalTest(
                eigenvalue=lam,
                multiplicity=len(g),
                geometric_multiplicity=geo,
                rank=r,
                controllable=r == n,
                naive_input_coupling=naive,
            )
        )
    return out


# ----------------------------------------------------------------------------- zeros


def siso_system(sys: control.StateSpace, input: str | int, output: str | int) -> control.StateSpace:
    """The single-input single-output channel ``input -> output`` of ``sys``."""
    i = input if isinstance(input, int) else sys.input_labels.index(input)
    o = output if isinstance(output, int) else sys.output_labels.index(output)
    A, B, C, D = _mats(sys)
    return control.ss(A, B[:, [i]], C[[o], :], D[[o]][:, [i]])


def _square_zeros(A: Matrix, B: Matrix, C: Matrix, D: Matrix) -> CVector:
    """Finite invariant zeros of a square system: generalized eigenvalues of the
    Rosenbrock pencil [[A, B], [C, D]] - s [[I, 0], [0, 0]]."""
    n = A.shape[0]
    big = np.block([[A, B], [C, D]])
    e = np.zeros_like(big)
    e[:n, :n] = np.eye(n)
    vals = sla.eigvals(big, e)
    finite = vals[np.isfinite(vals) & (np.abs(vals) < 1e8)]
    return np.asarray(finite, dtype=complex)


def transmission_zeros(
    sys: control.StateSpace,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    *,
    rtol: float = 1e-7,
) -> CVector:
    """Transmission (invariant) zeros of the channel ``inputs -> outputs``.

    For a square channel, the finite generalized eigenvalues of the Rosenbrock pencil.
    For a non-square one, a complex number z is a zero when the Rosenbrock matrix
    [[zI - A, -B], [C, D]] loses rank below its normal rank; the candidates are the
    zeros of every square sub-channel, each checked against the full matrix. Non-square
    systems have no zeros in general (3.1, 4.6).
    """
    A, B, C, D = _mats(sys)
    ii = list(range(B.shape[1])) if inputs is None else [sys.input_labels.index(u) for u in inputs]
    oo = (
        list(range(C.shape[0]))
        if outputs is None
        else [sys.output_labels.index(y) for y in outputs]
    )
    B, C, D = B[:, ii], C[oo, :], D[np.ix_(oo, ii)]
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if m == p:
        return np.sort_complex(_square_zeros(A, B, C, D))

    def rosen(z: complex) -> NDArray[np.complex128]:
        return np.block([[z * np.eye(n) - A, -B], [C, D]]).astype(complex)

    rng = np.random.default_rng(0)
    normal_rank = max(
        int(np.linalg.matrix_rank(rosen(complex(*rng.normal(size=2))))) for _ in range(3)
    )
    k = min(m, p)
    cands: list[complex] = []
    for isel in itertools.combinations(range(m), k):
        for osel in itertools.combinations(range(p), k):
            sub_zeros = _square_zeros(A, B[:, isel], C[osel, :], D[np.ix_(osel, isel)])
            cands.extend(complex(x) for x in sub_zeros)
    zeros: list[complex] = []
    for z in cands:
        s = np.linalg.svd(rosen(z), compute_uv=False)
        if s[normal_rank - 1] <= rtol * s[0] and not any(abs(z - q) < 1e-6 for q in zeros):
            zeros.append(z)
    return np.sort_complex(np.asarray(zeros, dtype=complex))


@dataclass(frozen=True)
class FactoredTF:
    """A SISO transfer function gain * prod(s - z) / prod(s - p)."""

    gain: float
    zeros: CVector
    poles: CVector
    cancelled: CVector = field(default_factory=lambda: np.zeros(0, complex))
    """Pole-zero pairs removed as exact cancellations (their common value)."""

    @property
    def dc_gain(self) -> float:
        """Value at s = 0 (infinite when a pole sits at the origin)."""
        if np.any(np.abs(self.poles) < 1e-12):
            return float("inf")
        return float(np.real(self.gain * np.prod(-self.zeros) / np.prod(-self.poles)))

    def to_tf(self) -> control.TransferFunction:
        num = self.gain * np.real(np.poly(self.zeros)) if self.zeros.size else [self.gain]
        den = np.real(np.poly(self.poles)) if self.poles.size else [1.0]
        return control.tf(num, den)

    def __str__(self) -> str:
        def fac(roots: CVector) -> str:
            if roots.size == 0:
                return "1"
            parts = []
            for r in roots:
                if abs(r.imag) < 1e-9:
                    parts.append(f"(s{'-' if r.real >= 0 else '+'}{abs(r.real):.4g})")
                elif r.imag > 0:
                    parts.append(f"(s^2{-2 * r.real:+.4g}s{abs(r) ** 2:+.4g})")
            return "".join(parts)

        return f"{self.gain:.4g} {fac(self.zeros)} / {fac(self.poles)}"


def siso_tf(
    sys: control.StateSpace,
    input: str | int | None = None,
    output: str | int | None = None,
    *,
    cancel: bool = True,
    cancel_tol: float = 1e-6,
) -> FactoredTF:
    """SISO transfer function in factored form from the state-space model.

    The poles are the eigenvalues of A, the zeros the invariant zeros of the channel,
    the gain its leading Markov parameter. With ``cancel=True`` pole-zero pairs closer
    than ``cancel_tol`` (relative) are removed as exact cancellations (unobservable or
    uncontrollable modes).
    """
    s = sys if input is None and output is None else siso_system(sys, input or 0, output or 0)
    A, B, C, D = _mats(s)
    poles = np.linalg.eigvals(A).astype(complex) if A.size else np.zeros(0, complex)
    zeros = _square_zeros(A, B, C, D) if A.size else np.zeros(0, complex)
    rel = len(poles) - len(zeros)
    if D[0, 0] != 0:
        gain = float(D[0, 0])
    else:
        gain = 0.0
        mk = B
        for _k in range(max(rel, 1)):
            gain = float((C @ mk)[0, 0])
            mk = A @ mk
        if gain == 0.0:
            # degenerate channel (identically zero)
            return FactoredTF(0.0, np.zeros(0, complex), np.zeros(0, complex))
    cancelled: list[complex] = []
    if cancel:
        pl, zl = list(poles), list(zeros)
        for z in list(zl):
            j = int(np.argmin([abs(z - p) for p in pl])) if pl else -1
            if j >= 0 and abs(z - pl[j]) <= cancel_tol * max(1.0, abs(z)):
                cancelled.append(pl.pop(j))
                zl.remove(z)
        poles, zeros = np.asarray(pl, complex), np.asarray(zl, complex)
    return FactoredTF(
        gain=gain,
        zeros=np.sort_complex(zeros),
        poles=np.sort_complex(poles),
        cancelled=np.sort_complex(np.asarray(cancelled, complex)),
    )


# ----------------------------------------------------------------------------- frequency


@dataclass(frozen=True)
class FrequencyResponse:
    """Bode data: magnitude (absolute and dB) and phase (degrees, unwrapped)."""

    omega: Matrix
    magnitude: Matrix
    phase_deg: Matrix

    @property
    def magnitude_db(self) -> Matrix:
        return 20 * np.log10(np.maximum(self.magnitude, 1e-300))


def frequency_response(sys: control.LTI, omega: ArrayLike) -> FrequencyResponse:
    """Frequency response of a SISO system at the frequencies ``omega`` (rad/s)."""
    w = np.asarray(omega, float)
    resp = np.asarray(np.squeeze(sys(1j * w)), dtype=complex).reshape(w.shape)
    return FrequencyResponse(w, np.abs(resp), np.degrees(np.unwrap(np.angle(resp))))


@dataclass(frozen=True)
class LoopMargins:
    """Classical margins of a loop L(s) closed with negative feedback u = -L y."""

    gain_margin: float
    phase_margin_deg: float
    gain_crossover: float
    """Frequency where |L| = 1 (rad/s); nan when there is none."""
    phase_crossover: float


def loop_margins(loop: control.LTI) -> LoopMargins:
    """Gain and phase margins (python-control ``stability_margins``)."""
    gm, pm, wpc, wgc = control.margin(loop)
    return LoopMargins(float(gm), float(pm), float(wgc), float(wpc))


def crossover_frequency(loop: control.LTI, lo: float = 1e-3, hi: float = 1e3) -> float:
    """The highest frequency at which |L(jw)| = 1, found on a log grid and refined."""
    w = np.logspace(np.log10(lo), np.log10(hi), 4000)
    mag = frequency_response(loop, w).magnitude
    idx = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    if idx.size == 0:
        return float("nan")
    i = int(idx[-1])

    def f(x: float) -> float:
        return abs(complex(np.squeeze(control.evalfr(loop, 1j * x)))) - 1.0

    from scipy.optimize import brentq

    return float(brentq(f, w[i], w[i + 1]))


def bandwidth(sys: control.LTI, drop_db: float = -3.0, lo: float = 1e-6, hi: float = 1e4) -> float:
    """First frequency where |T(jw)| falls ``drop_db`` below its low-frequency value.

    Evaluated on the frequency response, so modes at s = 0 that cancel (such as the
    turntable integrator) do not make the zero-frequency gain undefined.
    """
    w = np.logspace(np.log10(lo), np.log10(hi), 4000)
    mag_db = frequency_response(sys, w).magnitude_db
    target = mag_db[0] + drop_db
    below = np.nonzero(mag_db < target)[0]
    if below.size == 0:
        return float("inf")
    i = int(below[0])
    if i == 0:
        return float(w[0])
    from scipy.optimize import brentq

    def excess(x: float) -> float:
        return float(frequency_response(sys, [x]).magnitude_db[0] - target)

    return float(brentq(excess, w[i - 1], w[i], xtol=1e-14, rtol=1e-12))


# ----------------------------------------------------------------------------- root locus


def root_locus(sys: control.StateSpace, gains: ArrayLike) -> NDArray[np.complex128]:
    """Closed-loop poles of the SISO loop u = k (r - y) for each gain k.

    Row i holds the poles for ``gains[i]``, sorted to follow continuous branches.
    Negative gains give the "negative gain" loci of the thesis (positive feedback).
    """
    A, B, C, D = _mats(sys)
    if B.shape[1] != 1 or C.shape[0] != 1:
        raise ModelError("root_locus needs a single-input single-output system")
    ks = np.asarray(gains, float)
    rows = []
    prev: NDArray[np.complex128] | None = None
    for k in ks:
        den = 1.0 + k * D[0, 0]
        if den == 0:
            raise ModelError(f"loop gain k = {k} makes 1 + k D singular")
        acl = A - k * B @ C / den
        p = np.linalg.eigvals(acl).astype(complex)
        if prev is not None:
            p = _follow(prev, p)
        rows.append(p)
        prev = p
    return np.array(rows)


def _follow(prev: NDArray[np.complex128], new: NDArray[np.complex128]) -> NDArray[np.complex128]:
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(prev[:, None] - new[None, :])
    r, c = linear_sum_assignment(cost)
    out = np.empty_like(new)
    out[r] = new[c]
    return out


# ----------------------------------------------------------------------------- wheel speed


def roll_critical_speed(params: Parameters) -> float:
    """Wheel speed (rad/s) at which the open-loop roll instability vanishes (4.5).

    With the turntable free (Gamma_t = 0) and no yaw friction the lateral model
    phi_ddot = a12 phi + a13 psi_dot, psi_ddot = a31 phi_dot has the roll modes
    s^2 = a12 + a13 a31, where a13 and a31 are proportional to the wheel speed. They
    become neutrally stable where a12 + a13 a31 = 0:

        Omega_c^2 = -a12 Omega^2 / (a13 a31) = K_phi (I3_W + I3_F) / (I2_W K_psi),

    K_phi the roll stiffness (gravity) and K_psi Omega the yaw-rate coupling of A.14.
    The gyroscopic stabilisation of the rolling disc, for the whole robot.
    """
    from unicyclist import linear, states

    W = 1.0
    A = np.asarray(linear.lateral(params.replace(f_psi=0.0), W).A)
    i = states.LATERAL_STATES.index
    a12 = A[i("phi_dot"), i("phi")]
    a13 = A[i("phi_dot"), i("psi_dot")]
    a31 = A[i("psi_dot"), i("phi_dot")]
    ratio = -a12 / (a13 * a31)
    if not ratio > 0:
        raise ModelError(f"no roll critical speed: -a12 / (a13 a31) = {ratio:g} <= 0")
    return W * float(np.sqrt(ratio))
