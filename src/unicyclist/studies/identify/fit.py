"""Grey-box identification: prediction-error fit, identifiability, uncertainty, friction.

Method.

1. **Friction modes from the log.** The yaw rate sensor shows when the wheel sticks
   (the rate stays within its noise for a while) and which way it slips otherwise; the
   predictor follows these modes (:mod:`.predictor`).
2. **Prediction-error fit.** The parameters minimise the sum of squared one-step
   prediction errors (innovations of an extended Kalman filter running the nonlinear
   model on the logged torques), each sensor scaled by its noise level, estimated from the
   log itself (second differences). A friction event's instant is known to a sample
   only, so the model's state is off by whatever the contact torque did in between:
   at each event read from the log (and around slipping samples whose rate is within
   the noise of zero, where a stick too short to see may hide) the filter's covariance
   of the measured states restarts, so that the error is not carried on, and the
   samples within a few periods are left out. The Coulomb level ramps through zero
   within half the yaw-rate noise, so that the predictions depend smoothly on the
   parameters; where the rate may reach the ramp within a period the predictor
   shortens its integration steps to resolve it (:func:`.predictor.substeps`: a single
   step overshot the zero at every stop and reversal, which left the yaw-rate
   prediction errors correlated and the wheel's spin inertia tens of percent off). ``scipy.optimize.least_squares``
   works on the logarithms of the parameters relative to their starting values; the
   Jacobian is by forward differences. Two stages: the first filter's process noise
   (:data:`_Q_STAGES`) lets it follow the log from a wrong start; the second, nearer the
   optimal predictor of a plant without process noise, refines the estimate and gives
   the covariance (a predictor gain far from the optimal one biases estimates from
   closed-loop data: Ljung 13.4). A stage that runs out of evaluations (a far start, a
   slow valley) goes on once more. A fit whose prediction errors stay above
   :data:`_FIT_RMS_LIMIT` times the sensors' noise (a fit that follows the logs reaches
   about 1) is reported failed (``Identification.failed``, a note; the command line
   exits 1 and writes nothing).
3. **Identifiability.** The Jacobian of the prediction errors with respect to the
   logarithms of all candidate parameters is the square root of the Fisher information
   (Gaussian errors). Its singular values and right singular vectors say which
   combinations the data pin down: a direction whose standard error is below
   ``tolerance`` (relative) is determined. ``fit="auto"`` fits every candidate with a
   weak Gaussian prior on ``ln p`` about the starting value (:data:`PRIOR_SPREAD`): the
   data set the determined combinations, the prior keeps the others at their starting
   values (the least-norm solution), and a change the data demand is shared among the
   parameters of its combination, which keeps the robot physical. Parameters whose
   standard error stays near the prior's are marked undetermined. With a list of names
   only those are fitted (no prior) and the rest are kept. Where the fit leaves a body's
   principal moments outside a rigid body's triangle inequality, it moves to the
   nearest rigid body in the metric of its information (:func:`_make_rigid`), which
   leaves what the logs determine as fitted.
4. **Uncertainty.** Parameter covariance from the cluster-robust sandwich with the
   leave-one-segment-out (jackknife) correction (:func:`segment_jackknife`) over
   segments of at most :data:`_SEGMENT_S`, shortened until the logs give
   :data:`_TARGET_SEGMENTS` of them (never below :data:`_MIN_SEGMENT_SAMPLES` samples):
   each segment's one-step change of the estimate when it is left out, ``(H -
   H_g)^-1 J_g' r_g``, ``H = J'J`` plus the prior's information. It holds whatever the
   prediction errors' correlation within a segment (a predictor gain that is not the
   optimal one, the transients after friction events, model error), and the intervals
   widen to Student's t with one degree of freedom fewer than segments, since the
   covariance is estimated from that few. Short logs were the weak point of what came
   before (a Newey-West covariance over 1 s of lags, +-1.96): at the fit's solution the
   scores sum to nearly zero, so a lag window as long as the log sums them to nearly
   nothing, and from a 1 s log the reported errors were 2-4 times too small
   (``benchmarks/identify_coverage.py`` measures the coverage per log length). A
   singular value below :data:`_SV_FLOOR` is a direction the data do not move: its
   standard error is infinite (not 0/0), and a parameter is determined only where the
   data's information alone gives it a finite error. Logs that determine no
   combination, or not every parameter of a ``fit`` list, are refused
   (``Identification.refusal``; the command line exits 1). The correlation matrix
   follows from the covariance.
   **Systematic part.** The model is never exactly the robot's (here: friction events
   known to a sample, the Coulomb level ramped through zero, short sticks unseen), and
   under an inexact model each predictor converges to its own pseudo-true value, so that
   the estimate moves with the predictor's assumed process noise, which nothing in the
   logs fixes. The estimate's shifts under predictors of process noise
   :data:`_Q_ALTERNATIVES` (a factor ~3 either side of the fit's; one Gauss-Newton step
   each, :func:`_predictor_shifts`) are that evidence: the sum of their outer products
   is added to the covariance (``Quantity.systematic`` is a derived quantity's share).
   Without it, quantities whose random error is a few hundredths of a percent were
   missed by 3-17 standard errors.
   Quantities derived from the parameters (the A.14 coefficients at the ridden wheel
   speed, the pitch unstable eigenvalue, the roll critical speed) get their standard
   errors by the delta method, and are marked determined where their gradient lies in
   the determined subspace and their relative standard error is below ``tolerance``.
5. **Friction.** Kinematic friction ``Fk`` is fitted with the rest (slipping samples);
   viscous friction is ``f_psi``; stiction from the breakaways: the contact torque the
   model needs to hold the wheel (the constraint torque of the stuck mode at the
   filtered state) reaches it about the last sample read as stuck (the reading of a
   breakaway lags, as the rate just after it is still within the noise). Each breakaway
   gives that sample's torque; the estimate is their median, its standard error from
   their spread and from half the typical rise over one sample (which no number of
   breakaways averages away). The data set its precision: the
   needed torque rises by a good share of the stiction level within one sample period
   at a breakaway, so at 100 Hz stiction is known to some percent, kinematic friction
   (fitted over every slipping sample) far better.

References: L. Ljung, *System Identification: Theory for the User*, 2nd ed., 1999
(7.3 prediction-error methods, 9 asymptotic covariance, 13 closed-loop data);
R. M. Bell and D. F. McCaffrey, Survey Methodology 28 (2002), and J. G. MacKinnon
and H. White, J. Econometrics 29 (1985) (the jackknife cluster covariance); thesis 6.2 (friction model),
A.12/A.14 (models).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.stats
from numpy.typing import NDArray

from unicyclist import states as st
from unicyclist.errors import UnicyclistError
from unicyclist.params import _DOC, FIELD_NAMES, Parameters
from unicyclist.studies.identify import predictor as pr
from unicyclist.studies.identify.logs import Log, LogError

__all__ = [
    "FITTABLE",
    "FIXED_BY_DEFAULT",
    "PRIOR_DEFAULT",
    "PRIOR_SPREAD",
    "Identification",
    "ParameterEstimate",
    "Prediction",
    "Prepared",
    "Quantity",
    "derived_quantities",
    "friction_modes",
    "identify",
    "predict",
    "prediction_errors",
    "prepare",
]

Array = NDArray[np.float64]

FIXED_BY_DEFAULT: tuple[str, ...] = ("n_w", "n_t", "g")
"""Never fitted by ``fit="auto"``: the gear ratios (from the drive's data sheet) and
gravity. Scaling every mass, inertia, gear ratio and friction level by one factor leaves
the motion unchanged, so one of them must be known; the gear ratios are."""
FITTABLE: tuple[str, ...] = (*FIELD_NAMES, "kinematic")
"""Names ``fit=`` accepts: the parameters and the kinematic yaw friction."""

_SKIP_S = 1.0  # s of filter transient left out of the fit at the start of each log
_SEGMENT_S = 10.0  # s per segment of the cluster-robust covariance, at most
_TARGET_SEGMENTS = 8  # segments shortened until the logs give this many
_MIN_SEGMENT_SAMPLES = 10  # samples per segment, at least
_SV_FLOOR = 1e-9  # singular value (noise units per unit ln p) below which the data do not move
_NOISE_FLOOR = 1e-5  # smallest sensor noise deviation assumed (ideal, rounded sensors)
_Q_STAGES = (0.1, 0.01)
"""Process noise per period as a share of each sensor's noise deviation, per fit stage."""
_FIT_RMS_LIMIT = 1.5
"""Scaled prediction errors' RMS above which a fit is reported as failed (a fit that
follows the logs reaches about 1: the sensors' noise)."""
_Q_ALTERNATIVES = (0.03, 0.003)
"""Process noise shares of the predictors whose estimates (one Gauss-Newton step from the
fit) measure the estimate's dependence on the predictor: the systematic uncertainty."""
_EVENT_GUARD = (3, 6)  # samples before and after a friction event left out of the fit
_STUCK_MIN_S = 0.04  # s within the noise band that make a stuck episode
_VEPS_SHARE = 0.5  # friction ramp half-width, share of the yaw-rate noise deviation


class IdentificationError(UnicyclistError):
    """Identification asked for something the logs or the model cannot give."""


# ----------------------------------------------------------------------------- preparation


@dataclass
class Prepared:
    """One log packed for the predictor."""

    log: Log
    U: Array
    Y: Array
    hidx: NDArray[np.int64]
    R: Array
    Qd: Array
    cidx: NDArray[np.int64]
    P0: Array
    x0: Array
    mode: NDArray[np.int64]
    sgn: Array
    reset: NDArray[np.int64]
    """1 at the samples where the predictor's covariance of the measured states restarts
    (friction events read from the log), else 0."""
    skip: int
    noise: dict[str, float]
    breakaways: list[tuple[int, int]]
    """First and last stuck sample of each stuck episode followed by slipping."""
    qscale: Array
    """Process noise deviation per period is a share of these (the sensor noise)."""
    veps: float
    """Yaw rate (rad/s) below which the slipping friction level ramps through zero: a
    share of the yaw-rate sensor's noise (:data:`_VEPS_SHARE`)."""
    weight: Array
    """Per sample: 0 around friction events read from the log (their timing is known to
    a sample or two only, and a short stick may hide there), else 1."""


def friction_modes(
    psi_dot: Array, sigma: float, sample_period: float
) -> tuple[NDArray[np.int64], Array, list[tuple[int, int]]]:
    """Stuck and slipping periods read from a yaw-rate log (thesis 6.2's modes).

    A sample is stuck where the rate, averaged over five samples, stays within four
    standard errors of zero for at least 0.1 s running (a reversal passes through zero
    faster); otherwise the wheel slips in the direction of the averaged rate.

    Parameters
    ----------
    psi_dot : array
        Measured yaw rate, rad/s.
    sigma : float
        Its noise standard deviation, rad/s.
    sample_period : float
        s.

    Returns
    -------
    mode : int array
        :data:`.predictor.STUCK` or :data:`.predictor.SLIP` per sample.
    sgn : array
        Slip direction (+1, -1; 0 while stuck).
    breakaways : list of (int, int)
        First and last stuck sample of each episode that ends in slipping.
    """
    w = np.convolve(psi_dot, np.ones(5) / 5.0, mode="same")
    small = _near_zero(psi_dot, sigma)
    mode = np.full(psi_dot.size, pr.SLIP, dtype=np.int64)
    breakaways: list[tuple[int, int]] = []
    n_min = max(5, round(_STUCK_MIN_S / sample_period))
    k = 0
    N = psi_dot.size
    while k < N:
        if small[k]:
            j = k
            while j < N and small[j]:
                j += 1
            if j - k >= n_min:
                mode[k:j] = pr.STUCK
                if j < N:
                    breakaways.append((k, j - 1))
            k = j
        else:
            k += 1
    sgn = np.where(w >= 0, 1.0, -1.0)
    sgn[mode == pr.STUCK] = 0.0
    return mode, sgn, breakaways


def _near_zero(psi_dot: Array, sigma: float) -> NDArray[np.bool_]:
    """Samples whose yaw rate, averaged over five samples, is within four standard errors
    of zero."""
    w = np.convolve(psi_dot, np.ones(5) / 5.0, mode="same")
    return np.asarray(np.abs(w) < 4.0 * max(sigma, _NOISE_FLOOR) / math.sqrt(5.0))


def _model(kind: str) -> Any:
    from unicyclist.sim import plants

    if kind not in ("thesis", "full"):
        raise IdentificationError(f"model {kind!r}: expected 'thesis' or 'full'")
    from unicyclist.mechanics import models

    m = models.thesis_model() if kind == "thesis" else models.full_model()
    return m, plants._wrap(m.jit_rhs)


def prepare(log: Log, model: Any) -> Prepared:
    """Pack a checked log for the predictor of ``model`` (a NonlinearModel)."""
    names = model.state_names
    T = log.sample_period
    N = log.time.size
    U = np.zeros((N, 3))
    U[:, 0:2] = log.torques
    hidx = np.array([names.index(s) for s in log.names], dtype=np.int64)
    noise = {
        s: max(_noise_floor(log.measurements[:, i]), _NOISE_FLOOR) for i, s in enumerate(log.names)
    }
    R = np.array([noise[s] ** 2 for s in log.names])
    cov_states = [s for s in st.MEASURED_STATES if s in names]
    cidx = np.array([names.index(s) for s in cov_states], dtype=np.int64)
    # process noise: a tenth of the sensor noise per period (unmeasured states: 1e-3)
    qscale = np.array([noise[s] if s in noise else 1e-3 for s in cov_states])
    Qd = (_Q_STAGES[0] * qscale) ** 2
    P0 = np.array([noise[s] ** 2 * 4 if s in noise else 0.1**2 for s in cov_states])
    wheel = float(np.median(log.column("Omega"))) if "Omega" in log.names else 0.0
    x0 = np.asarray(model.upright(wheel, 0.0), dtype=float).copy()
    for i, s in enumerate(log.names):
        x0[hidx[i]] = (
            float(np.mean(log.measurements[:3, i])) if s != "psi" else float(log.measurements[0, i])
        )
    if "psi_dot" in log.names:
        mode, sgn, brk = friction_modes(log.column("psi_dot"), noise["psi_dot"], T)
    else:
        mode, sgn, brk = np.zeros(N, dtype=np.int64), np.zeros(N), []
    skip = min(round(_SKIP_S / T), N // 4)
    weight = np.ones(N)
    change = (np.diff(mode) != 0) | (np.diff(sgn) != 0)
    if "psi_dot" in log.names:
        # slipping samples whose rate is within the noise of zero: a stick too short to
        # see may hide there, so their starts and ends count as events too
        near = _near_zero(log.column("psi_dot"), noise["psi_dot"]) & (mode == pr.SLIP)
        change |= np.diff(near.astype(np.int64)) != 0
    events = np.flatnonzero(change) + 1
    reset = np.zeros(N, dtype=np.int64)
    reset[events] = 1
    for k in events:
        weight[max(0, k - _EVENT_GUARD[0]) : k + _EVENT_GUARD[1]] = 0.0
    veps = _VEPS_SHARE * noise.get("psi_dot", _NOISE_FLOOR)
    return Prepared(
        log,
        U,
        np.ascontiguousarray(log.measurements),
        hidx,
        R,
        Qd,
        cidx,
        P0,
        x0,
        mode,
        sgn,
        reset,
        skip,
        noise,
        brk,
        qscale,
        veps,
        weight,
    )


def _noise_floor(v: Array) -> float:
    """Noise deviation of a sampled signal: the spread of its second differences (robust:
    the median absolute deviation, so that kinks at friction events do not count)."""
    d2 = np.diff(v, 2)
    if d2.size <= 2:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)


def run_filter(
    rhs: Any, p: Array, Fk: float, d: Prepared, model: Any, n_sub: int = 1
) -> tuple[Array, Array]:
    """Innovations (scaled by the sensor noise) and filtered states over one log."""
    N, ny = d.Y.shape
    E = np.empty((N, ny))
    Xf = np.empty((N, len(model.state_names)))
    yaw = model.state_names.index("psi_dot")
    pr.innovations(
        rhs,
        p,
        d.x0,
        pr.LogArrays(d.U, d.Y, d.hidx, d.R, d.mode, d.sgn, d.reset),
        pr.FilterSetup(d.P0, d.Qd, d.cidx),
        d.log.sample_period,
        n_sub,
        pr.contact(yaw, 2, Fk, d.veps),
        E,
        Xf,
    )
    return E, Xf


def prediction_errors(rhs: Any, p: Array, Fk: float, data: list[Prepared], model: Any) -> Array:
    """All logs' scaled innovations after the transient, one flat vector."""
    out = []
    for d in data:
        E, _ = run_filter(rhs, p, Fk, d, model)
        out.append((E * d.weight[:, None])[d.skip :].ravel())
    r = np.concatenate(out)
    if not np.all(np.isfinite(r)):
        return np.full(r.shape, 1e6)
    return r


# ----------------------------------------------------------------------------- derived quantities


class _Raw:
    """Parameter values without the physical checks (a trial point of the fit)."""

    def __init__(self, values: dict[str, float]) -> None:
        self.__dict__.update(values)

    @property
    def total_mass(self) -> float:
        d = self.__dict__
        return float(d["m_w"] + d["m_f"] + d["m_t"])


def derived_quantities(values: dict[str, float], wheel_speed: float) -> dict[str, float]:
    """What the models and designs use, from parameter values.

    The nonzero coefficients of A.14's A and B (motor columns) at ``wheel_speed``, the
    pitch unstable eigenvalue (3.2) and the roll critical speed (4.5).

    Parameters
    ----------
    values : dict
        Parameter values by name (need not pass the physical checks).
    wheel_speed : float
        Wheel speed of the linearisation, rad/s.

    Returns
    -------
    dict
        ``{"A[row,col]": ..., "B[row,input]": ..., "pitch_eigenvalue": ...,
        "roll_critical_speed": ...}``.
    """
    from unicyclist import linear

    raw: Any = _Raw(values)
    f = linear.full_matrices(raw, wheel_speed, 0.0)
    A, B = f.A, f.B
    out: dict[str, float] = {}
    S = st.FULL_STATES
    for i in range(7):
        for j in range(7):
            if A[i, j] != 0.0 and not (S[i] in ("theta", "phi") and S[j].startswith(S[i])):
                out[f"A[{S[i]},{S[j]}]"] = float(A[i, j])
        for j, u in enumerate(("Gamma_w", "Gamma_t")):
            if B[i, j] != 0.0:
                out[f"B[{S[i]},{u}]"] = float(B[i, j])
    f0 = linear.full_matrices(raw, 0.0, 0.0)
    lon = [S.index(s) for s in st.LONGITUDINAL_STATES]
    ev = np.linalg.eigvals(f0.A[np.ix_(lon, lon)])
    out["pitch_eigenvalue"] = float(np.max(ev.real))
    raw0: Any = _Raw({**values, "f_psi": 0.0})
    fz = linear.full_matrices(raw0, 1.0, 0.0).A
    ix = S.index
    ratio = -fz[ix("phi_dot"), ix("phi")] / (
        fz[ix("phi_dot"), ix("psi_dot")] * fz[ix("psi_dot"), ix("phi_dot")]
    )
    out["roll_critical_speed"] = float(math.sqrt(ratio)) if ratio > 0 else math.nan
    return out


def _rigid_triples(values: dict[str, float]) -> list[tuple[str, list[str]]]:
    """(moment, the other two) for every principal moment above the sum of its body's
    other two (a triangle inequality no rigid body breaks)."""
    out = []
    for body in ("W", "F", "T"):
        trip = [f"I{j}_{body}" for j in (1, 2, 3)]
        for k in trip:
            others = [o for o in trip if o != k]
            if values[k] > sum(values[o] for o in others) * (1.0 + 1e-12):
                out.append((k, others))
    return out


def _make_rigid(values: dict[str, float], names: list[str], H: Array, notes: list[str]) -> bool:
    """Move the fitted values onto the rigid bodies' moments where the fit broke a
    triangle inequality; returns whether anything changed.

    The fitted log-parameters ``z`` move to the nearest point, in the metric of the fit's
    information ``H`` (``J'J`` plus the prior's, over ``ln p`` of ``names``), at which
    every body's principal moments satisfy ``I_k <= I_i + I_j``: to second order the
    constrained fit. Directions the logs determine well are expensive and barely move;
    the change falls on the combinations they leave open, so the quantities the logs
    determine keep their fitted values.
    """
    bad = _rigid_triples(values)
    if not bad:
        return False
    z0 = np.log(np.array([values[k] for k in names]))
    Hs = 0.5 * (H + H.T)
    scale = float(np.max(np.abs(np.diag(Hs)))) or 1.0
    Hs = Hs / scale + 1e-9 * np.eye(len(names))
    inertia = [k for k in names if k.startswith("I")]
    triples = []
    for body in ("W", "F", "T"):
        trip = [f"I{j}_{body}" for j in (1, 2, 3)]
        if any(k in inertia for k in trip):
            for k in trip:
                triples.append((k, [o for o in trip if o != k]))

    def vals(z: Array) -> dict[str, float]:
        v = dict(values)
        for k, zi in zip(names, z, strict=True):
            v[k] = float(math.exp(zi))
        return v

    def cons(z: Array) -> Array:
        v = vals(z)
        return np.array([(v[o[0]] + v[o[1]]) / v[k] - 1.0 - 1e-9 for k, o in triples])

    res = scipy.optimize.minimize(
        lambda z: 0.5 * float((z - z0) @ Hs @ (z - z0)),
        z0,
        bounds=[(zi - 3.0, zi + 3.0) for zi in z0],
        jac=lambda z: Hs @ (z - z0),
        constraints=[{"type": "ineq", "fun": cons}],
        method="SLSQP",
        options={"maxiter": 200, "ftol": 1e-14},
    )
    moved = vals(res.x)
    if not res.success or _rigid_triples(moved):
        notes.append(
            "the fitted moments of inertia break a rigid body's triangle "
            f"inequality ({bad[0][0]}) and could not be moved back"
        )
        return False
    changes = [
        f"{k} {100 * (moved[k] / values[k] - 1):+.2g} %"
        for k in names
        if abs(moved[k] / values[k] - 1) > 1e-4
    ]
    values.update(moved)
    notes.append(
        f"{bad[0][0]} came out above the sum of its body's other two moments; the "
        "fit was moved to the nearest rigid body along what the logs leave least "
        "determined: " + ", ".join(changes)
    )
    return True


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ParameterEstimate:
    """One parameter's result."""

    name: str
    start: float
    value: float
    stderr: float
    """NaN where not fitted."""
    fitted: bool
    determined: bool
    """Whether the data pin the parameter down on its own (relative error < tolerance)."""
    quantile: float = 1.96
    """Half-width of the 95 % interval in standard errors (Student's t with one degree
    of freedom fewer than the segments of the covariance estimate)."""
    measured: bool = False
    """Whether a measurement apart from the logs entered (``identify(measured=...)``)."""

    @property
    def interval(self) -> tuple[float, float]:
        """95 % interval (NaN for a parameter kept at its starting value)."""
        return (self.value - self.quantile * self.stderr, self.value + self.quantile * self.stderr)


@dataclass(frozen=True)
class Quantity:
    """A derived quantity with its uncertainty."""

    name: str
    start: float
    value: float
    stderr: float
    determined: bool
    """Whether it depends only on the combinations the data determine, to a relative
    standard error below the tolerance."""
    quantile: float = 1.96
    """Half-width of the 95 % interval in standard errors."""
    systematic: float = 0.0
    """The part of ``stderr`` (in quadrature) from the estimate's dependence on the
    predictor (model error; see :func:`identify`)."""
    shifts: tuple[float, ...] = ()
    """The quantity's change under each alternative predictor."""

    @property
    def interval(self) -> tuple[float, float]:
        """95 % interval."""
        return (self.value - self.quantile * self.stderr, self.value + self.quantile * self.stderr)


@dataclass
class Identification:
    """Everything one identification produced."""

    start: Parameters
    params: Parameters | None
    """The fitted robot (None if the fitted values are not a physical robot)."""
    values: dict[str, float]
    """Fitted parameter values (undetermined ones at their starting values)."""
    estimates: dict[str, ParameterEstimate]
    fitted: tuple[str, ...]
    covariance: Array
    """Covariance of the fitted parameters (order of ``fitted``)."""
    correlation: Array
    singular_values: Array
    """Of the relative Jacobian over all candidates, largest first."""
    singular_stderr: Array
    """Relative standard error of the combination along each right singular vector."""
    combinations: list[dict[str, float]]
    """Right singular vectors (weights on log parameters), largest first."""
    candidates: tuple[str, ...]
    determined_rank: int
    quantities: dict[str, Quantity]
    kinematic: ParameterEstimate | None
    stiction: tuple[float, float, int] | None
    """(value, standard error, number of breakaways) or None without breakaways."""
    model: str
    wheel_speed: float
    residual_rms: float
    start_residual_rms: float
    innovation_rms: float = math.nan
    """RMS of the scaled prediction errors over the samples in the fit: about 1 where
    the model follows the logs to the sensors' noise; above :data:`_FIT_RMS_LIMIT`
    the fit is reported failed (:attr:`failed`)."""
    data: list[Prepared] = field(repr=False, default_factory=list)
    covariance_method: str = ""
    """How the covariance was estimated, in words (for the report)."""
    interval_quantile: float = 1.96
    """Half-width of the 95 % intervals in standard errors."""
    seconds: float = 0.0
    nfev: int = 0
    tolerance: float = 0.1
    notes: list[str] = field(default_factory=list)
    refusal: str | None = None
    """Why the logs cannot give what was asked (they determine no combination, or not
    every parameter of a ``fit`` list), or None. The command line exits 1 with it."""

    @property
    def undetermined(self) -> tuple[str, ...]:
        """Fitted parameters (and the kinematic friction) the data do not determine."""
        out = [k for k in self.fitted if k != "kinematic" and not self.estimates[k].determined]
        if self.kinematic is not None and not self.kinematic.determined:
            out.append("kinematic")
        return tuple(out)

    @property
    def failed(self) -> bool:
        """Whether the fit's prediction errors stayed well above the sensors' noise."""
        return bool(self.innovation_rms > _FIT_RMS_LIMIT)

    @property
    def friction(self) -> dict[str, float]:
        """Kinematic and stiction levels, N m at the contact (the [friction] table)."""
        k = self.kinematic.value if self.kinematic else 0.0
        s = self.stiction[0] if self.stiction else k
        return {"kinematic": float(k), "stiction": float(max(s, k))}

    def toml(self) -> str:
        """The fitted robot as a parameter file with a ``[friction]`` table."""
        lines = ["# Identified by unicyclist identify (" + self.model + " model) from:"]
        for d in self.data:
            lines.append(f"#   {d.log.path}")
        lines += ["", "[parameters]"]
        for k in FIELD_NAMES:
            e = self.estimates[k]
            if e.fitted:
                lo, hi = e.interval
                note = f"fitted, s.e. {e.stderr:.3g}, 95 % [{lo:.6g}, {hi:.6g}]"
                if e.measured:
                    note = f"measured {e.start:.6g} and {note}"
                if not e.determined:
                    note = (
                        f"UNDETERMINED by the logs alone (s.e. {e.stderr:.3g}): "
                        "changed only with the combinations they determine"
                    )
            else:
                note = "not determined by the logs: starting value kept"
                if e.measured:
                    note = "measured (not fitted)"
                elif k in FIXED_BY_DEFAULT:
                    note = "held fixed (known)"
            lines.append(f"{k} = {float(self.values[k])!r}  # {_DOC[k]}; {note}")
        fr = self.friction
        lines += ["", "[friction]"]
        if self.kinematic:
            kn = f"fitted, s.e. {self.kinematic.stderr:.3g}"
        else:
            kn = "not fitted"
        lines.append(f"kinematic = {fr['kinematic']!r}  # N m at the contact; {kn}")
        if self.stiction:
            sn = f"from {self.stiction[2]} breakaway(s), s.e. {self.stiction[1]:.3g}"
        else:
            sn = "no breakaway in the logs: set to the kinematic level"
        lines.append(f"stiction = {fr['stiction']!r}  # N m at the contact; {sn}")
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, Any]:
        """Plain data for JSON."""

        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        return {
            "model": self.model,
            "wheel_speed": self.wheel_speed,
            "fitted": list(self.fitted),
            "determined_rank": self.determined_rank,
            "candidates": list(self.candidates),
            "parameters": {
                k: {
                    "start": e.start,
                    "value": e.value,
                    "stderr": num(e.stderr),
                    "fitted": e.fitted,
                    "determined": e.determined,
                    "measured": e.measured,
                }
                for k, e in self.estimates.items()
            },
            "friction": self.friction,
            "kinematic_stderr": num(self.kinematic.stderr) if self.kinematic else None,
            "stiction_stderr": num(self.stiction[1]) if self.stiction else None,
            "interval_quantile": self.interval_quantile,
            "covariance": self.covariance_method,
            "quantities": {
                k: {
                    "start": num(q.start),
                    "value": num(q.value),
                    "stderr": num(q.stderr),
                    "interval": [num(q.interval[0]), num(q.interval[1])],
                    "determined": q.determined,
                }
                for k, q in self.quantities.items()
            },
            "singular_values": self.singular_values.tolist(),
            "residual_rms": self.residual_rms,
            "start_residual_rms": self.start_residual_rms,
            "innovation_rms": self.innovation_rms,
            "failed": self.failed,
            "undetermined": list(self.undetermined),
            "refusal": self.refusal,
            "seconds": self.seconds,
            "evaluations": self.nfev,
            "notes": self.notes,
        }


# ----------------------------------------------------------------------------- prediction


@dataclass(frozen=True)
class Prediction:
    """How well one parameter set predicts one log."""

    log: Log
    one_step_rms: float
    """RMS of the one-step prediction errors, in units of each sensor's noise."""
    ahead_rms: float
    """RMS of the predictions ``horizon`` s ahead from the filtered state, same units."""
    horizon: float
    predicted: Array = field(repr=False)
    """(N, ny) the readings predicted ``horizon`` ahead (NaN where none was made)."""


def predict(
    values: dict[str, float],
    kinematic: float,
    log: Log,
    *,
    model: str = "full",
    horizon: float = 0.25,
) -> Prediction:
    """Prediction errors of a parameter set on a log (typically one not used in the fit).

    Parameters
    ----------
    values : dict
        Parameter values by name (:data:`unicyclist.params.FIELD_NAMES`).
    kinematic : float
        Kinematic yaw friction, N m.
    log : Log
        The log to predict.
    model : {"full", "thesis"}
        The predictor's model.
    horizon : float
        Look-ahead of the open-loop predictions, s.

    Returns
    -------
    Prediction
    """
    mdl, rhs = _model(model)
    d = prepare(log, mdl)
    p = np.array([values[k] for k in FIELD_NAMES])
    E, Xf = run_filter(rhs, p, kinematic, d, mdl)
    one = float(np.sqrt(np.mean(E[d.skip :] ** 2)))
    T = log.sample_period
    hz = max(1, round(horizon / T))
    P = np.empty_like(d.Y)
    yaw = mdl.state_names.index("psi_dot")
    ms = pr.ahead(
        rhs,
        p,
        Xf,
        pr.LogArrays(d.U, d.Y, d.hidx, d.R, d.mode, d.sgn, d.reset),
        T,
        1,
        pr.contact(yaw, 2, kinematic, d.veps),
        hz,
        max(1, hz // 2),
        d.skip,
        P,
    )
    return Prediction(log, one, float(math.sqrt(ms)), hz * T, P)


# ----------------------------------------------------------------------------- the fit


def _jacobian(fun: Any, x: Array, r0: Array, step: float = 1e-5, workers: int = 2) -> Array:
    """Forward differences, the columns on ``workers`` threads (the predictor releases
    the interpreter lock)."""
    from concurrent.futures import ThreadPoolExecutor

    J = np.empty((r0.size, x.size))

    def column(j: int) -> None:
        h = step * max(1.0, abs(x[j]))
        xp = x.copy()
        xp[j] += h
        J[:, j] = (fun(xp) - r0) / h

    if workers > 1 and x.size > 1:
        with ThreadPoolExecutor(max_workers=workers) as ex:
            list(ex.map(column, range(x.size)))
    else:
        for j in range(x.size):
            column(j)
    return J


PRIOR_SPREAD: dict[str, float] = {"kinematic": 1.0, "f_psi": 1.0}
"""Standard deviation of the prior on ln p per parameter in ``fit="auto"`` (friction is
known least); others :data:`PRIOR_DEFAULT`."""
PRIOR_DEFAULT = 0.3
"""A builder's parameters are known to some tens of percent: 0.3 on ln p."""


def segment_length(blocks: list[tuple[int, tuple[int, int]]], sample_period: float) -> int:
    """Samples per segment of the covariance: :data:`_SEGMENT_S`, shortened so that the
    logs give :data:`_TARGET_SEGMENTS` segments, but never below
    :data:`_MIN_SEGMENT_SAMPLES`."""
    n = sum(nt for _, (nt, _) in blocks)
    longest = max(1, round(_SEGMENT_S / sample_period))
    return int(min(longest, max(_MIN_SEGMENT_SAMPLES, n // _TARGET_SEGMENTS)))


def segment_jackknife(
    J: Array, r: Array, rows_per_t: list[tuple[int, tuple[int, int]]], seg: int, prior: Array
) -> tuple[Array, int]:
    """Cluster-robust covariance of (regularised) least-squares estimates over segments
    of ``seg`` samples, with the leave-one-segment-out correction (the jackknife, CR3).

    With ``H = J'J + L`` (``L`` the prior's information), segment ``g``'s scores
    ``s_g = J_g' r_g`` and information ``H_g = J_g' J_g``, ``d_g = (H - H_g)^-1 s_g`` is
    the one-step change of the estimate when segment ``g`` is left out; the covariance
    is ``(G - 1) / G * sum d_g d_g' + H^-1 L H^-1``. Plain cluster sums
    (``H^-1 sum s_g s_g' H^-1``) use residuals the fit has already shrunk towards its
    own segments and are biased low when the segments are few or short; the
    leave-one-out step undoes that (Bell and McCaffrey 2002; MacKinnon and White 1985).
    It holds whatever the errors' correlation within a segment, provided segments are
    nearly independent. Returns the covariance and the number of segments ``G``.
    """
    H = J.T @ J + prior
    deltas = []
    for start, (nt, ny) in rows_per_t:
        Jl = J[start : start + nt * ny].reshape(nt, ny, -1)
        rl = r[start : start + nt * ny].reshape(nt, ny)
        n_seg = max(1, nt // seg)
        for i in range(n_seg):
            sl = slice(i * seg, nt if i == n_seg - 1 else (i + 1) * seg)
            Jg = Jl[sl].reshape(-1, J.shape[1])
            s = Jg.T @ rl[sl].ravel()
            deltas.append(np.linalg.lstsq(H - Jg.T @ Jg, s, rcond=None)[0])
    D = np.array(deltas).reshape(len(deltas), J.shape[1])
    G = D.shape[0]
    Hi = np.linalg.pinv(H)
    return (G - 1.0) / max(G, 1) * (D.T @ D) + Hi @ prior @ Hi, G


def _predictor_shifts(
    dfun: Any, z: Array, z0: Array, w_prior: Array, data: list[Prepared], workers: int
) -> Array:
    """How far the estimate moves with the predictor's process noise: one Gauss-Newton
    step from ``z`` for each share of :data:`_Q_ALTERNATIVES` (rows, log-parameters).

    A plant without model error gives the same estimate (within its noise) under any
    predictor gain; a model error gives each predictor its own pseudo-true value, and
    their spread is evidence of the error's size (Ljung ch. 8: the limit of a
    prediction-error estimate under an inexact model depends on the predictor). The
    filters are left at the last fit stage's process noise.
    """
    out = []
    for share in _Q_ALTERNATIVES:
        for d in data:
            d.Qd = (share * d.qscale) ** 2
        ra = dfun(z)
        Ja = _jacobian(dfun, z, ra, workers=workers)
        L = w_prior**2
        Ha = Ja.T @ Ja + np.diag(L)
        ga = Ja.T @ ra + L * (z - z0)
        out.append(-np.linalg.lstsq(Ha, ga, rcond=None)[0])
    for d in data:
        d.Qd = (_Q_STAGES[-1] * d.qscale) ** 2
    return np.array(out).reshape(len(_Q_ALTERNATIVES), z.size)


def _candidates(fit: str | list[str], has_yaw: bool, slips: int) -> tuple[list[str], bool]:
    """The candidate parameters of a ``fit`` argument and whether it is ``"auto"``."""
    if isinstance(fit, str) and fit != "auto":
        fit = [s.strip() for s in fit.split(",") if s.strip()]
    if fit == "auto":
        cands = [k for k in FIELD_NAMES if k not in FIXED_BY_DEFAULT]
        if has_yaw and slips > 0:
            cands.append("kinematic")
        return cands, True
    assert isinstance(fit, list)
    unknown = [k for k in fit if k not in FITTABLE]
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], FITTABLE, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise IdentificationError(
            f"--fit: unknown parameter {unknown[0]!r}{hint}; fittable: " + ", ".join(FITTABLE)
        )
    if not fit:
        raise IdentificationError("--fit: no parameter named")
    if "kinematic" in fit and not has_yaw:
        raise IdentificationError(
            "--fit kinematic needs the yaw rate: every log must have psi_dot_meas"
        )
    return list(dict.fromkeys(fit)), False


def _measurements(
    measured: dict[str, tuple[float, float]] | None, base: dict[str, float], notes: list[str]
) -> dict[str, tuple[float, float]]:
    """Checked measurements apart from the logs; each replaces its starting value in
    ``base``."""
    meas: dict[str, tuple[float, float]] = {}
    for k, (mv, ms) in (measured or {}).items():
        if k not in FIELD_NAMES:
            raise IdentificationError(f"measured parameter {k!r}: not a parameter name")
        if not (math.isfinite(mv) and mv > 0):
            raise IdentificationError(f"measured {k} = {float(mv)!r}: expected a positive value")
        if not (math.isfinite(ms) and 0 < ms < 1):
            raise IdentificationError(
                f"measured {k}: relative standard deviation {float(ms)!r}, expected 0 < s < 1"
            )
        meas[k] = (float(mv), float(ms))
        base[k] = float(mv)
        notes.append(
            f"{k} measured apart from the logs: {mv:.6g} +- {100 * ms:.3g} % "
            "(standard deviation), used as a measurement in the fit"
        )
    return meas


@dataclass
class _Solution:
    """What the least squares left: the log-parameters, the solver's result, the
    predictor shifts."""

    z: Array
    res: Any
    shifts: Array


@dataclass
class _Identifiability:
    """The Jacobian over every candidate at the solution and its SVD."""

    J_all: Array
    r: Array
    s_res: float
    innovation_rms: float
    sv: Array
    sv_se: Array
    rank: int
    Vt: Array


@dataclass
class _Covariance:
    cov_log: Array
    cov_model: Array
    quantile: float
    method: str
    segments: int


class _Fit:
    """One identification, stage by stage: each stage a method returning plain results
    (the shared state is the fit's configuration and the parameter values reached)."""

    def __init__(
        self,
        logs: list[Log],
        start: Parameters,
        fit: str | list[str],
        model: str,
        friction: dict[str, float] | None,
        options: dict[str, Any],
    ) -> None:
        if not logs:
            raise IdentificationError("no log given")
        self.T = logs[0].sample_period
        for lg in logs[1:]:
            if abs(lg.sample_period - self.T) > 1e-6 * self.T:
                raise LogError(
                    f"{lg.path}: sample period {lg.sample_period:g} s differs from "
                    f"{logs[0].path}'s {self.T:g} s"
                )
        self.logs, self.start, self.model = logs, start, model
        self.tolerance = float(options["tolerance"])
        self.max_evaluations = int(options["max_evaluations"])
        self.workers = int(options["workers"])
        self.mdl, self.rhs = _model(model)
        self.data = [prepare(lg, self.mdl) for lg in logs]
        self.has_yaw = all("psi_dot" in lg.names for lg in logs)
        self.notes: list[str] = []
        slips = sum(int(np.sum(d.mode == pr.SLIP)) for d in self.data)
        self.cands, self.auto = _candidates(fit, self.has_yaw, slips)
        if not self.has_yaw:
            self.notes.append("no psi_dot_meas: Coulomb yaw friction not modelled")
        self.base = start.to_dict()
        self.meas = _measurements(options["measured"], self.base, self.notes)
        self.k_start = self._kinematic_start(friction)
        self.wheel = self._wheel_speed()
        kin = self.k_start if "kinematic" in self.cands else 0.0
        self.current: dict[str, float] = {**self.base, "kinematic": kin}
        if not self.has_yaw or slips == 0:
            self.current["kinematic"] = 0.0
        self.nfev = 0
        self.prepare_seconds = 0.0
        self.fitted: list[str] = list(self.cands)
        # prior: in "auto" mode every candidate is fitted with a Gaussian prior on ln p
        # about its starting value (PRIOR_SPREAD), so that combinations the logs leave
        # open stay near the start and a determined combination's change is shared among
        # the parameters that enter it (the least-norm change), as a physical robot needs
        n = len(self.fitted)
        self.w_prior = (
            np.array([1.0 / PRIOR_SPREAD.get(k, PRIOR_DEFAULT) for k in self.fitted])
            if self.auto
            else np.zeros(n)
        )
        for i, k in enumerate(self.fitted):
            if k in self.meas:  # a measurement: its own deviation, about the measured value
                self.w_prior[i] = 1.0 / self.meas[k][1]

    def _kinematic_start(self, friction: dict[str, float] | None) -> float:
        k_start = float(dict(friction or {}).get("kinematic", 0.0))
        if k_start <= 0.0:
            # a tenth of the roll gravity moment at one degree: a start, not a guess
            p0 = self.start
            roll = (p0.total_mass * p0.r_w + p0.m_f * p0.r_f + p0.m_t * p0.l_t) * p0.g
            k_start = 0.1 * roll * math.sin(math.radians(1.0))
        return k_start

    def _wheel_speed(self) -> float:
        if "Omega" in self.logs[0].names:
            return float(np.median(np.concatenate([lg.column("Omega") for lg in self.logs])))
        i = self.mdl.state_names.index("Omega")
        return float(np.median(np.array([d.x0[i] for d in self.data])))

    # ---- the parameter vector

    def scales(self, names: list[str]) -> Array:
        """Each parameter's scale: its starting value (``z = ln(p / scale)``)."""
        out = []
        for k in names:
            if k == "kinematic":
                out.append(self.k_start)
            else:
                v = self.base[k]
                out.append(v if v > 0 else 1e-3)
        return np.array(out)

    def point(self, names: list[str], z: Array) -> tuple[Array, float]:
        """The parameter array and kinematic level at log-parameters ``z`` of ``names``
        (the rest at the current values)."""
        vals = dict(self.current)
        for k, xi, s in zip(names, np.exp(z), self.scales(names), strict=True):
            vals[k] = float(xi * s)
        p = np.array([vals[k] for k in FIELD_NAMES])
        default = self.k_start if "kinematic" in self.cands else 0.0
        return p, float(vals.get("kinematic", default))

    def errors(self, names: list[str], z: Array) -> Array:
        """Scaled innovations at log-parameters ``z`` of ``names``."""
        self.nfev += 1
        p, Fk = self.point(names, z)
        return prediction_errors(self.rhs, p, Fk, self.data, self.mdl)

    def log_values(self, names: list[str]) -> Array:
        return np.log(np.array([self.current[k] for k in names]) / self.scales(names))

    def residuals_at(self, values: dict[str, float]) -> Array:
        p = np.array([values[k] for k in FIELD_NAMES])
        return prediction_errors(self.rhs, p, self.current["kinematic"], self.data, self.mdl)

    # ---- stages

    def solve(self) -> _Solution:
        """The two-stage prediction-error fit (module notes, 2.) and the predictor
        shifts at its solution; the current values move to the solution."""
        fitted, w_prior = self.fitted, self.w_prior
        z0 = self.log_values(fitted)

        def dfun(z: Array) -> Array:
            return self.errors(fitted, z)

        def fun(z: Array) -> Array:
            return np.concatenate([dfun(z), w_prior * (z - z0)])

        def jac(z: Array) -> Array:
            Jd = _jacobian(dfun, z, dfun(z), workers=self.workers)
            return np.vstack([Jd, np.diag(w_prior)])

        z, res = z0, None
        for stage, share in enumerate(_Q_STAGES):
            # the first stage's filter trusts the sensors enough to follow a wrong start;
            # the second's, closer to the optimal predictor of a plant without process
            # noise, refines from there (a fixed, too large gain biases closed-loop
            # estimates)
            for d in self.data:
                d.Qd = (share * d.qscale) ** 2
            kw = {"jac": jac, "max_nfev": self.max_evaluations, "method": "trf", "x_scale": 1.0}
            res = scipy.optimize.least_squares(fun, z, **kw)
            if res.status == 0 and self.max_evaluations > 1:
                # out of evaluations on its way (a far start, a slow valley): the stage
                # goes on once more, so that the next stage or the covariance starts at a
                # minimum
                res = scipy.optimize.least_squares(fun, res.x, **kw)
            if res.status <= 0:
                self.notes.append(
                    f"least squares (stage {stage + 1}) stopped before converging: {res.message}"
                )
            z = res.x
        shifts = _predictor_shifts(dfun, z, z0, w_prior, self.data, self.workers)
        for k, zi, sc in zip(fitted, z, self.scales(fitted), strict=True):
            self.current[k] = float(math.exp(zi) * sc)
        return _Solution(z, res, shifts)

    def identifiability(self, sol: _Solution) -> _Identifiability:
        """The Jacobian over every candidate at the solution, its singular values and
        the combinations they determine (module notes, 3.)."""
        cands, res = self.cands, sol.res
        if self.fitted == list(cands) and res is not None and res.jac is not None:
            # the solver's last Jacobian is at its solution: the data rows, not the prior's
            n_data = res.fun.size - len(self.fitted)
            J_all, r = np.asarray(res.jac)[:n_data], np.asarray(res.fun)[:n_data]
        else:
            z = self.log_values(cands)
            r = self.errors(cands, z)
            J_all = _jacobian(lambda x: self.errors(cands, x), z, r, workers=self.workers)
        s_res = float(np.sqrt(np.mean(r**2))) if r.size else 0.0
        n_live = sum(int(np.sum(d.weight[d.skip :] > 0)) * d.Y.shape[1] for d in self.data)
        innovation_rms = float(np.sqrt(np.sum(r**2) / max(n_live, 1)))
        if innovation_rms > _FIT_RMS_LIMIT:
            self.notes.append(
                f"FIT FAILED to follow the logs: the prediction errors are "
                f"{innovation_rms:.3g} times the sensors' noise (a fit that follows them "
                "reaches about 1); the start may be too far, or the model not the "
                "robot's: the estimates and intervals are not to be trusted"
            )
        # measurements are data too: their rows join the logs' (in units of the
        # residuals' spread, as the logs' rows are scaled by it in the standard errors)
        m_rows = [
            np.eye(len(cands))[i] * s_res / self.meas[k][1]
            for i, k in enumerate(cands)
            if k in self.meas
        ]
        J_id = np.vstack([J_all, *m_rows]) if m_rows else J_all
        _u, sv, Vt = scipy.linalg.svd(J_id, full_matrices=False)
        # a direction the data do not move (a singular value of zero, or one too small
        # to tell from rounding) is not determined, whatever the residuals (0/0)
        with np.errstate(divide="ignore", invalid="ignore"):
            sv_se = np.where(sv > _SV_FLOOR, s_res / np.where(sv > 0, sv, 1.0), np.inf)
        rank = int(np.sum(sv_se < self.tolerance))
        return _Identifiability(J_all, r, s_res, innovation_rms, sv, sv_se, rank, Vt)

    def blocks(self) -> list[tuple[int, tuple[int, int]]]:
        """(first row, (samples, sensors)) of each log in the residual vector."""
        out: list[tuple[int, tuple[int, int]]] = []
        row = 0
        for d in self.data:
            nt = d.Y.shape[0] - d.skip
            out.append((row, (nt, d.Y.shape[1])))
            row += nt * d.Y.shape[1]
        return out

    def covariance(self, ident: _Identifiability, sol: _Solution) -> _Covariance:
        """Covariance of the fitted log-parameters (module notes, 4.)."""
        fi = [self.cands.index(k) for k in self.fitted]
        Jf = ident.J_all[:, fi]
        Lam = np.diag(self.w_prior**2)
        blocks = self.blocks()
        seg = segment_length(blocks, self.T)
        cov_log, G = segment_jackknife(Jf, ident.r, blocks, seg, Lam)
        cov_model = sol.shifts.T @ sol.shifts
        if G < 2:
            n = len(self.fitted)
            self.notes.append(
                f"the logs give {sum(nt for _, (nt, _) in blocks)} samples after the filter's "
                f"transient, too few for two segments of {_MIN_SEGMENT_SAMPLES}: no "
                "uncertainty can be estimated"
            )
            return _Covariance(
                np.full((n, n), np.nan), cov_model, math.inf, "none (too few samples)", G
            )
        quantile = float(scipy.stats.t.ppf(0.975, G - 1))
        method = (
            f"cluster-robust (jackknife) sandwich over {G} segments of {seg * self.T:.3g} s; "
            f"95 % intervals +-{quantile:.3g} s.e. (Student's t, {G - 1} degrees of freedom)"
            "; plus a systematic part: the sum of the squares of the estimate's shifts "
            "under predictors of process noise "
            + " and ".join(f"{q:g}" for q in _Q_ALTERNATIVES)
            + f" (the fit's: {_Q_STAGES[-1]:g}) of the sensor noise"
        )
        return _Covariance(cov_log + cov_model, cov_model, quantile, method, G)

    def make_rigid(self, ident: _Identifiability) -> None:
        """Move the current values onto rigid bodies where the fit left a body's
        moments outside the triangle inequality (:func:`_make_rigid`)."""
        fi = [self.cands.index(k) for k in self.fitted]
        Jf = ident.J_all[:, fi]
        phys = [k for k in self.fitted if k != "kinematic"]
        pi = [self.fitted.index(k) for k in phys]
        vals_p = {k: self.current[k] for k in FIELD_NAMES}
        H = (Jf.T @ Jf + np.diag(self.w_prior**2))[np.ix_(pi, pi)]
        if _make_rigid(vals_p, phys, H, self.notes):
            self.current.update(vals_p)

    def information_stderr(self, ident: _Identifiability) -> Array:
        """Relative standard error of each candidate from the data's information alone:
        with a prior (``fit="auto"``), which holds the combinations the data leave open,
        that of the candidate with the others held (infinite where the data do not move
        it at all); without, from the SVD (infinite where a parameter has a component
        along a direction the data do not move)."""
        if self.auto:
            norm = np.linalg.norm(ident.J_all, axis=0)
            with np.errstate(divide="ignore"):
                return np.where(
                    norm > _SV_FLOOR, ident.s_res / np.where(norm > 0, norm, 1.0), np.inf
                )
        V2 = ident.Vt**2
        with np.errstate(invalid="ignore", over="ignore"):
            w = np.where(V2 > 1e-12, V2 * ident.sv_se[:, None] ** 2, 0.0)
        out = np.sqrt(np.sum(w, axis=0))
        if V2.shape[0] < V2.shape[1]:  # fewer rows than candidates: a null space
            out[np.sum(V2, axis=0) < 1.0 - 1e-6] = np.inf
        return out

    def estimates(
        self, ident: _Identifiability, cv: _Covariance
    ) -> tuple[dict[str, ParameterEstimate], ParameterEstimate | None, Array]:
        """Each parameter's estimate and whether the data determine it, the kinematic
        friction's, and the covariance in absolute units."""
        fitted, tol = self.fitted, self.tolerance
        vals_f = np.array([self.current[k] for k in fitted])
        cov = cv.cov_log * np.outer(vals_f, vals_f)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        sd = np.where(np.isfinite(np.diag(cov)), sd, np.nan)
        info = self.information_stderr(ident)
        out: dict[str, ParameterEstimate] = {}
        for k in FIELD_NAMES:
            if k not in fitted:
                out[k] = ParameterEstimate(
                    k, self.base[k], self.base[k], math.nan, False, False, measured=k in self.meas
                )
                continue
            i = fitted.index(k)
            v = float(cv.cov_log[i, i])
            sd_log = math.sqrt(max(v, 0.0)) if math.isfinite(v) else math.nan
            det = (
                sd_log < tol
                and info[self.cands.index(k)] < 1.0
                and (self.w_prior[i] == 0 or k in self.meas or sd_log * self.w_prior[i] < 0.5)
            )
            out[k] = ParameterEstimate(
                k,
                self.base[k],
                self.current[k],
                float(sd[i]),
                True,
                bool(det),
                cv.quantile,
                k in self.meas,
            )
        kin = None
        if "kinematic" in fitted:
            i = fitted.index("kinematic")
            level = self.current["kinematic"]
            det = bool(
                sd[i] < tol * max(level, 1e-12) and info[self.cands.index("kinematic")] < 1.0
            )
            kin = ParameterEstimate(
                "kinematic", self.k_start, level, float(sd[i]), True, det, cv.quantile
            )
            if not kin.determined:
                self.notes.append("kinematic friction poorly determined by the logs")
        elif "kinematic" in self.cands:
            self.notes.append("kinematic friction not determined by the logs")
        return out, kin, cov

    def quantities(
        self, ident: _Identifiability, cv: _Covariance, sol: _Solution
    ) -> dict[str, Quantity]:
        """Derived quantities by the delta method, determined where their gradient lies
        in the determined subspace (module notes, 4.)."""
        values = {k: self.current[k] for k in FIELD_NAMES}
        q0 = derived_quantities(values, self.wheel)
        q_start = derived_quantities(self.base, self.wheel)
        Vd = ident.Vt[: ident.rank]
        grads = {name: np.zeros(len(self.cands)) for name in q0}
        h = 1e-6
        for j, k in enumerate(self.cands):
            if k == "kinematic":
                continue
            qv = derived_quantities({**values, k: values[k] * math.exp(h)}, self.wheel)
            for name in q0:
                grads[name][j] = (qv[name] - q0[name]) / h
        fi = [self.cands.index(k) for k in self.fitted]
        out: dict[str, Quantity] = {}
        for name, g in grads.items():
            gf = g[fi]
            var = float(gf @ cv.cov_log @ gf)
            sys_var = float(gf @ cv.cov_model @ gf)
            nrm = float(np.linalg.norm(g))
            resid = float(np.linalg.norm(g - Vd.T @ (Vd @ g))) if ident.rank else nrm
            se = math.sqrt(max(var, 0.0)) if math.isfinite(var) else math.nan
            det = (nrm == 0.0 or resid < 0.02 * nrm) and se < self.tolerance * abs(q0[name])
            det = det and ident.rank > 0
            out[name] = Quantity(
                name,
                q_start.get(name, math.nan),
                q0[name],
                se,
                bool(det),
                cv.quantile,
                math.sqrt(max(sys_var, 0.0)),
                tuple(float(gf @ sh) for sh in sol.shifts),
            )
        return out

    def stiction(self) -> tuple[float, float, int] | None:
        """Stiction from the breakaways (module notes, 5.)."""
        p_fit = np.array([self.current[k] for k in FIELD_NAMES])
        Fk_fit = self.current.get("kinematic", 0.0)
        yaw = self.mdl.state_names.index("psi_dot")
        crossings: list[float] = []
        widths: list[float] = []

        def hold(d: Prepared, Xf: Array, kk: int) -> float:
            x = Xf[kk].copy()
            x[yaw] = 0.0
            return abs(pr.required_torque(self.rhs, p_fit, x, d.U[kk], yaw, 2))

        for d in self.data:
            if not d.breakaways:
                continue
            _, Xf = run_filter(self.rhs, p_fit, Fk_fit, d, self.mdl)
            for k0, kb in d.breakaways:
                # the torque needed to hold the wheel reaches the stiction level about the
                # last sample read as stuck: a rate just after a breakaway is still within
                # the noise (the reading lags), and the first slipping sample's state has
                # already moved under the lower kinematic torque
                if kb > k0:
                    a, b = hold(d, Xf, kb - 1), hold(d, Xf, kb)
                    crossings.append(b)
                    widths.append(0.5 * abs(b - a))
        if not crossings:
            return None
        # the median resists breakaways misread by a sample (and slow slips read as
        # stuck); its standard error from the spread (1.2533 sd / sqrt n, normal errors),
        # and, added, that of a crossing anywhere within half the typical rise over the
        # last stuck sample (the reading of the breakaway may be late or early for all of
        # them alike)
        c = np.asarray(crossings)
        med = float(np.median(c))
        spread = 1.4826 * float(np.median(np.abs(c - med)))
        se_med = 1.2533 * spread / math.sqrt(c.size) if c.size > 1 else abs(med)
        se = math.hypot(se_med, float(np.median(widths)) / math.sqrt(3.0))
        return (med, se, int(c.size))

    def refusal(
        self,
        ident: _Identifiability,
        estimates: dict[str, ParameterEstimate],
        kin: ParameterEstimate | None,
    ) -> str | None:
        """Why the logs cannot give what was asked, or None: no combination determined
        (an uninformative log), or named parameters (``fit=[...]``) left undetermined."""
        if ident.rank == 0:
            return (
                "the logs determine none of the parameters (no combination has a relative "
                f"standard error below {self.tolerance:g}): they carry no information on "
                + ", ".join(self.cands)
            )
        if self.auto:
            return None
        open_ = [k for k in self.fitted if k != "kinematic" and not estimates[k].determined]
        if kin is not None and not kin.determined:
            open_.append("kinematic")
        if open_:
            return (
                "the logs cannot determine "
                + ", ".join(open_)
                + f" (relative standard error not below {self.tolerance:g}); fit fewer "
                "parameters, give longer or richer logs, or --measured values"
            )
        return None

    def run(self) -> Identification:
        t0 = _time.perf_counter()
        r_start = self.residuals_at(self.base)
        sigma0 = float(np.sqrt(np.mean(r_start**2)))
        sol = self.solve()
        ident = self.identifiability(sol)
        cv = self.covariance(ident, sol)
        self.make_rigid(ident)
        estimates, kin, cov = self.estimates(ident, cv)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(sd, sd)
        quantities = self.quantities(ident, cv, sol)
        stiction = self.stiction()
        refusal = self.refusal(ident, estimates, kin)
        if refusal:
            self.notes.append(refusal)
        values = {k: self.current[k] for k in FIELD_NAMES}
        try:
            fitted_params: Parameters | None = Parameters(**values)
        except UnicyclistError as exc:
            fitted_params = None
            self.notes.append(f"the fitted values are not a physical robot: {exc}")
        combos = [
            dict(zip(self.cands, ident.Vt[i].tolist(), strict=True))
            for i in range(ident.Vt.shape[0])
        ]
        return Identification(
            start=self.start,
            params=fitted_params,
            values=values,
            estimates=estimates,
            fitted=tuple(self.fitted),
            covariance=cov,
            correlation=corr,
            singular_values=ident.sv,
            singular_stderr=ident.sv_se,
            combinations=combos,
            candidates=tuple(self.cands),
            determined_rank=ident.rank,
            quantities=quantities,
            kinematic=kin,
            stiction=stiction,
            model=self.model,
            wheel_speed=self.wheel,
            residual_rms=ident.s_res,
            start_residual_rms=sigma0,
            innovation_rms=ident.innovation_rms,
            data=self.data,
            covariance_method=cv.method,
            interval_quantile=cv.quantile,
            seconds=_time.perf_counter() - t0 + self.prepare_seconds,
            nfev=self.nfev,
            tolerance=self.tolerance,
            notes=self.notes,
            refusal=refusal,
        )


def identify(
    logs: list[Log],
    start: Parameters,
    *,
    fit: str | list[str] = "auto",
    model: str = "full",
    friction: dict[str, float] | None = None,
    tolerance: float = 0.1,
    max_evaluations: int = 30,
    workers: int = 2,
    measured: dict[str, tuple[float, float]] | None = None,
) -> Identification:
    """Identify a robot's parameters and yaw friction from sensor logs.

    Parameters
    ----------
    logs : list of Log
        Checked logs (:func:`.logs.read_log`) of one robot, same sample period.
    start : Parameters
        Starting values; undetermined parameters keep them.
    fit : "auto" or list of str
        Parameters to fit (names of :data:`FITTABLE`), or ``"auto"``: every parameter but
        :data:`FIXED_BY_DEFAULT`, reduced to a determined subset (see the module notes).
    model : {"full", "thesis"}
        The nonlinear model of the predictor: the full model (default), or A.12, whose
        expansion about one reference wheel speed (here the logs' median) does not
        describe a ride at several speeds.
    friction : dict, optional
        Starting ``kinematic`` level, N m (default: a tenth of the roll gravity moment
        at one degree, enough to start from).
    tolerance : float
        Largest relative standard error of a determined combination.
    max_evaluations : int
        Largest number of residual evaluations of the least-squares solver (each
        iteration also takes one Jacobian).
    workers : int
        Threads for the Jacobian's columns.
    measured : dict, optional
        Parameters measured apart from the logs (the wheel's spin inertia ``I2_W`` from
        a pendulum or spin-down test on the bench, a part weighed on a scale): name ->
        ``(value, relative standard deviation)``. Each replaces the starting value and
        enters the fit as a Gaussian measurement of ``ln p`` with that deviation, in the
        least squares, the identifiability analysis and the covariance alike; a measured
        parameter not in a ``fit`` list is kept at its measured value.

    Returns
    -------
    Identification
        ``refusal`` says why, where the logs determine nothing or not every named
        parameter (the command line then exits 1 and writes nothing).

    Raises
    ------
    IdentificationError
        Unknown parameter names, logs that disagree, nothing left to fit.
    """
    t0 = _time.perf_counter()
    options = {
        "tolerance": tolerance,
        "max_evaluations": max_evaluations,
        "workers": workers,
        "measured": measured,
    }
    f = _Fit(logs, start, fit, model, friction, options)
    f.prepare_seconds = _time.perf_counter() - t0
    return f.run()
