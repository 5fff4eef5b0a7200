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
4. **Uncertainty.** Parameter covariance from the sandwich estimate
   ``H^-1 S H^-1``, ``H = J'J`` (plus the prior's information) and ``S`` the
   cluster-robust covariance of the scores over segments of :data:`_SEGMENT_S` (shorter,
   down to 2 s, where the logs give fewer than :data:`_MIN_SEGMENTS`): the sum over
   segments of the outer products of each segment's summed scores. It holds
   whatever the prediction errors' correlation within a segment (a predictor gain that
   is not the optimal one, the transients after friction events, model error), and
   the intervals widen to Student's t with one degree of freedom fewer than segments,
   since ``S`` is estimated from that few. Logs too short for that fall back to the Bartlett-weighted (Newey-West) covariance over one second
   of lags and +-1.96 standard errors. The correlation matrix follows from the
   covariance.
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
W. K. Newey and K. D. West, Econometrica 55 (1987); thesis 6.2 (friction model),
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
_LAG_S = 1.0  # s of score autocorrelation in the Newey-West covariance (short logs)
_SEGMENT_S = 10.0  # s per segment of the cluster-robust covariance (shorter logs: down to 2)
_MIN_SEGMENTS = 4  # fewer segments: Newey-West instead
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
    noise = {s: max(_noise_floor(log.measurements[:, i]), _NOISE_FLOOR)
             for i, s in enumerate(log.names)}  # fmt: skip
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
        x0[hidx[i]] = float(np.mean(log.measurements[:3, i])) if s != "psi" else float(
            log.measurements[0, i]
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
    return Prepared(log, U, np.ascontiguousarray(log.measurements), hidx, R, Qd, cidx, P0, x0,
                    mode, sgn, reset, skip, noise, brk, qscale, veps, weight)  # fmt: skip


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
    pr.innovations(rhs, p, d.x0, pr.LogArrays(d.U, d.Y, d.hidx, d.R, d.mode, d.sgn, d.reset),
                   pr.FilterSetup(d.P0, d.Qd, d.cidx), d.log.sample_period, n_sub,
                   pr.contact(yaw, 2, Fk, d.veps), E, Xf)  # fmt: skip
    return E, Xf


def prediction_errors(
    rhs: Any, p: Array, Fk: float, data: list[Prepared], model: Any
) -> Array:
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


def _make_rigid(
    values: dict[str, float], names: list[str], H: Array, notes: list[str]
) -> bool:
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
        notes.append("the fitted moments of inertia break a rigid body's triangle "
                     f"inequality ({bad[0][0]}) and could not be moved back")  # fmt: skip
        return False
    changes = [f"{k} {100 * (moved[k] / values[k] - 1):+.2g} %" for k in names
               if abs(moved[k] / values[k] - 1) > 1e-4]  # fmt: skip
    values.update(moved)
    notes.append(f"{bad[0][0]} came out above the sum of its body's other two moments; the "
                 "fit was moved to the nearest rigid body along what the logs leave least "
                 "determined: " + ", ".join(changes))  # fmt: skip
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
    """Half-width of the 95 % interval in standard errors (Student's t over the
    segments of the covariance estimate)."""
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
                    note = (f"UNDETERMINED by the logs alone (s.e. {e.stderr:.3g}): "
                            "changed only with the combinations they determine")  # fmt: skip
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
                k: {"start": e.start, "value": e.value, "stderr": num(e.stderr),
                    "fitted": e.fitted, "determined": e.determined, "measured": e.measured}
                for k, e in self.estimates.items()
            },
            "friction": self.friction,
            "kinematic_stderr": num(self.kinematic.stderr) if self.kinematic else None,
            "stiction_stderr": num(self.stiction[1]) if self.stiction else None,
            "interval_quantile": self.interval_quantile,
            "covariance": self.covariance_method,
            "quantities": {
                k: {"start": num(q.start), "value": num(q.value), "stderr": num(q.stderr),
                    "interval": [num(q.interval[0]), num(q.interval[1])],
                    "determined": q.determined}
                for k, q in self.quantities.items()
            },
            "singular_values": self.singular_values.tolist(),
            "residual_rms": self.residual_rms,
            "start_residual_rms": self.start_residual_rms,
            "innovation_rms": self.innovation_rms,
            "failed": self.failed,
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
    values: dict[str, float], kinematic: float, log: Log, *, model: str = "full",
    horizon: float = 0.25,
) -> Prediction:  # fmt: skip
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
    ms = pr.ahead(rhs, p, Xf, pr.LogArrays(d.U, d.Y, d.hidx, d.R, d.mode, d.sgn, d.reset), T, 1,
                  pr.contact(yaw, 2, kinematic, d.veps), hz, max(1, hz // 2), d.skip, P)  # fmt: skip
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

def _sandwich(
    J: Array, r: Array, rows_per_t: list[tuple[int, tuple[int, int]]], lag: int, prior: Array
) -> Array:
    """Newey-West covariance of (regularised) least-squares estimates with
    time-correlated errors: ``H^-1 (S + L) H^-1``, ``H = J'J + L``, ``L`` the prior's
    information."""
    H = J.T @ J + prior
    Hi = np.linalg.pinv(H)
    S = prior.copy()
    for start, (nt, ny) in rows_per_t:
        Jl = J[start : start + nt * ny].reshape(nt, ny, -1)
        rl = r[start : start + nt * ny].reshape(nt, ny)
        g = np.einsum("tip,ti->tp", Jl, rl)
        S += g.T @ g
        for lg in range(1, min(lag, nt - 1) + 1):
            w = 1.0 - lg / (lag + 1.0)
            C = g[lg:].T @ g[:-lg]
            S += w * (C + C.T)
    return Hi @ S @ Hi


def _segment_sandwich(
    J: Array, r: Array, rows_per_t: list[tuple[int, tuple[int, int]]], seg: int, prior: Array
) -> tuple[Array, int]:
    """Cluster-robust covariance over segments of ``seg`` samples: ``H^-1 (S + L) H^-1``
    with ``S`` the sum over segments of the outer products of their scores (times
    ``G / (G - 1)``, ``G`` segments), which holds whatever the errors' correlation
    within a segment, provided segments far apart are nearly independent. Returns the
    covariance and ``G``."""
    H = J.T @ J + prior
    Hi = np.linalg.pinv(H)
    S = np.zeros_like(H)
    G = 0
    for start, (nt, ny) in rows_per_t:
        Jl = J[start : start + nt * ny].reshape(nt, ny, -1)
        rl = r[start : start + nt * ny].reshape(nt, ny)
        g = np.einsum("tip,ti->tp", Jl, rl)
        n_seg = max(1, nt // seg)
        for i in range(n_seg):
            hi = nt if i == n_seg - 1 else (i + 1) * seg
            gs = g[i * seg : hi].sum(axis=0)
            S += np.outer(gs, gs)
            G += 1
    if G > 1:
        S *= G / (G - 1.0)
    return Hi @ (S + prior) @ Hi, G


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

    Raises
    ------
    IdentificationError
        Unknown parameter names, logs that disagree, nothing left to fit.
    """
    t0 = _time.perf_counter()
    if not logs:
        raise IdentificationError("no log given")
    T = logs[0].sample_period
    for lg in logs[1:]:
        if abs(lg.sample_period - T) > 1e-6 * T:
            raise LogError(
                f"{lg.path}: sample period {lg.sample_period:g} s differs from "
                f"{logs[0].path}'s {T:g} s"
            )
    mdl, rhs = _model(model)
    data = [prepare(lg, mdl) for lg in logs]
    has_yaw = all("psi_dot" in lg.names for lg in logs)
    notes: list[str] = []
    slips = sum(int(np.sum(d.mode == pr.SLIP)) for d in data)
    if isinstance(fit, str):
        if fit != "auto":
            fit = [s.strip() for s in fit.split(",") if s.strip()]
    if fit == "auto":
        cands = [k for k in FIELD_NAMES if k not in FIXED_BY_DEFAULT]
        if has_yaw and slips > 0:
            cands.append("kinematic")
        auto = True
    else:
        assert isinstance(fit, list)
        unknown = [k for k in fit if k not in FITTABLE]
        if unknown:
            import difflib

            close = difflib.get_close_matches(unknown[0], FITTABLE, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise IdentificationError(
                f"--fit: unknown parameter {unknown[0]!r}{hint}; fittable: "
                + ", ".join(FITTABLE)
            )
        if not fit:
            raise IdentificationError("--fit: no parameter named")
        if "kinematic" in fit and not has_yaw:
            raise IdentificationError(
                "--fit kinematic needs the yaw rate: every log must have psi_dot_meas"
            )
        cands = list(dict.fromkeys(fit))
        auto = False
    if not has_yaw:
        notes.append("no psi_dot_meas: Coulomb yaw friction not modelled")

    base = start.to_dict()
    meas: dict[str, tuple[float, float]] = {}
    for k, (mv, ms) in (measured or {}).items():
        if k not in FIELD_NAMES:
            raise IdentificationError(f"measured parameter {k!r}: not a parameter name")
        if not (math.isfinite(mv) and mv > 0):
            raise IdentificationError(f"measured {k} = {mv!r}: expected a positive value")
        if not (math.isfinite(ms) and 0 < ms < 1):
            raise IdentificationError(
                f"measured {k}: relative standard deviation {ms!r}, expected 0 < s < 1"
            )
        meas[k] = (float(mv), float(ms))
        base[k] = float(mv)
        notes.append(f"{k} measured apart from the logs: {mv:.6g} +- {100 * ms:.3g} % "
                     "(standard deviation), used as a measurement in the fit")  # fmt: skip
    fr0 = dict(friction or {})
    p0 = start
    k_start = float(fr0.get("kinematic", 0.0))
    if k_start <= 0.0:
        # a tenth of the roll gravity moment at one degree: a start, not a guess
        roll = (p0.total_mass * p0.r_w + p0.m_f * p0.r_f + p0.m_t * p0.l_t) * p0.g
        k_start = 0.1 * roll * math.sin(math.radians(1.0))
    k_scale = k_start
    wheel = float(np.median(np.concatenate([d.x0[[mdl.state_names.index("Omega")]]
                                            for d in data])))  # fmt: skip
    if "Omega" in logs[0].names:
        wheel = float(np.median(np.concatenate([lg.column("Omega") for lg in logs])))

    def scales(names: list[str]) -> Array:
        out = []
        for k in names:
            if k == "kinematic":
                out.append(k_scale)
            else:
                v = base[k]
                out.append(v if v > 0 else 1e-3)
        return np.array(out)

    def point(names: list[str], x: Array, current: dict[str, float]) -> tuple[Array, float]:
        vals = dict(current)
        sc = scales(names)
        for k, xi, s in zip(names, x, sc, strict=True):
            vals[k] = float(xi * s)
        p = np.array([vals[k] for k in FIELD_NAMES])
        return p, float(vals.get("kinematic", k_start if "kinematic" in cands else 0.0))

    current: dict[str, float] = {**base, "kinematic": k_start if "kinematic" in cands else 0.0}
    if not has_yaw or slips == 0:
        current["kinematic"] = 0.0
    nfev = 0

    def data_fun(names: list[str]) -> Any:
        """Scaled innovations as a function of log-parameters z = ln(p / scale)."""

        def fun(z: Array) -> Array:
            nonlocal nfev
            nfev += 1
            p, Fk = point(names, np.exp(z), current)
            return prediction_errors(rhs, p, Fk, data, mdl)

        return fun

    def rel_jacobian(names: list[str]) -> tuple[Array, Array]:
        """Jacobian of the innovations with respect to ln p at ``current``."""
        z = np.log(np.array([current[k] for k in names]) / scales(names))
        fun = data_fun(names)
        r0 = fun(z)
        return _jacobian(fun, z, r0, workers=workers), r0

    r_start = prediction_errors(rhs, np.array([base[k] for k in FIELD_NAMES]),
                                current["kinematic"], data, mdl)  # fmt: skip
    sigma0 = float(np.sqrt(np.mean(r_start**2)))
    fitted: list[str] = list(cands)
    # prior: in "auto" mode every candidate is fitted with a Gaussian prior on ln p about
    # its starting value (PRIOR_SPREAD), so that combinations the logs leave open stay
    # near the start and a determined combination's change is shared among the
    # parameters that enter it (the least-norm change), as a physical robot needs
    w_prior = np.array([1.0 / PRIOR_SPREAD.get(k, PRIOR_DEFAULT) for k in fitted]) if auto \
        else np.zeros(len(fitted))  # fmt: skip
    for i, k in enumerate(fitted):
        if k in meas:  # a measurement: its own deviation, centred on the measured value
            w_prior[i] = 1.0 / meas[k][1]
    z0 = np.log(np.array([current[k] for k in fitted]) / scales(fitted))
    dfun = data_fun(fitted)

    def fun(z: Array) -> Array:
        return np.concatenate([dfun(z), w_prior * (z - z0)])

    def jac(z: Array) -> Array:
        Jd = _jacobian(dfun, z, dfun(z), workers=workers)
        return np.vstack([Jd, np.diag(w_prior)])

    z = z0
    for stage, share in enumerate(_Q_STAGES):
        # the first stage's filter trusts the sensors enough to follow a wrong start; the
        # second's, closer to the optimal predictor of a plant without process noise,
        # refines from there (a fixed, too large gain biases closed-loop estimates)
        for d in data:
            d.Qd = (share * d.qscale) ** 2
        res = scipy.optimize.least_squares(fun, z, jac=jac, max_nfev=max_evaluations,
                                           method="trf", x_scale=1.0)  # fmt: skip
        if res.status == 0 and max_evaluations > 1:
            # out of evaluations on its way (a far start, a slow valley): the stage goes
            # on once more, so that the next stage or the covariance starts at a minimum
            res = scipy.optimize.least_squares(fun, res.x, jac=jac, max_nfev=max_evaluations,
                                               method="trf", x_scale=1.0)  # fmt: skip
        if res.status <= 0:
            notes.append(f"least squares (stage {stage + 1}) stopped before converging: "
                         f"{res.message}")  # fmt: skip
        z = res.x
    shifts = _predictor_shifts(dfun, z, z0, w_prior, data, workers)
    for k, zi, sc in zip(fitted, z, scales(fitted), strict=True):
        current[k] = float(math.exp(zi) * sc)

    # ---- identifiability at the solution, over every candidate
    if fitted == list(cands) and res.jac is not None:
        # the solver's last Jacobian is at its solution: the data rows, without the prior's
        n_data = res.fun.size - len(fitted)
        J_all, r = np.asarray(res.jac)[:n_data], np.asarray(res.fun)[:n_data]
    else:
        J_all, r = rel_jacobian(cands)
    s_res = float(np.sqrt(np.mean(r**2)))
    n_live = sum(int(np.sum(d.weight[d.skip :] > 0)) * d.Y.shape[1] for d in data)
    innovation_rms = float(np.sqrt(np.sum(r**2) / max(n_live, 1)))
    if innovation_rms > _FIT_RMS_LIMIT:
        notes.append(f"FIT FAILED to follow the logs: the prediction errors are "
                     f"{innovation_rms:.3g} times the sensors' noise (a fit that follows "
                     "them reaches about 1); the start may be too far, or the model "
                     "not the robot's: the estimates and intervals are not to be "
                     "trusted")  # fmt: skip
    # measurements are data too: their rows join the logs' (in units of the residuals'
    # spread, as the logs' rows are scaled by it in the standard errors)
    m_rows = [np.eye(len(cands))[i] * s_res / meas[k][1] for i, k in enumerate(cands)
              if k in meas]  # fmt: skip
    J_id = np.vstack([J_all, *m_rows]) if m_rows else J_all
    _u, sv, Vt = scipy.linalg.svd(J_id, full_matrices=False)
    sv_se = s_res / np.maximum(sv, 1e-300)
    rank = int(np.sum(sv_se < tolerance))
    combos = [dict(zip(cands, Vt[i].tolist(), strict=True)) for i in range(len(cands))]

    # ---- covariance of the fitted parameters (log scale -> absolute)
    fi = [cands.index(k) for k in fitted]
    Jf = J_all[:, fi]
    blocks: list[tuple[int, tuple[int, int]]] = []
    start_row = 0
    for d in data:
        nt = d.Y.shape[0] - d.skip
        blocks.append((start_row, (nt, d.Y.shape[1])))
        start_row += nt * d.Y.shape[1]
    lag = max(1, round(_LAG_S / T))
    Lam = np.diag(w_prior[[fitted.index(k) for k in fitted]] ** 2)
    seg = max(1, round(_SEGMENT_S / T))
    while sum(nt // seg for _, (nt, _) in blocks) < _MIN_SEGMENTS and seg * T > 2.0:
        seg = seg * 3 // 4  # short logs: shorter segments, down to 2 s
    cov_log, G = _segment_sandwich(Jf, r, blocks, seg, Lam)
    if G >= _MIN_SEGMENTS:
        quantile = float(scipy.stats.t.ppf(0.975, G - 1))
        method = (f"cluster-robust sandwich over {G} segments of {seg * T:.3g} s; 95 % "
                  f"intervals +-{quantile:.3g} s.e. (Student's t, {G - 1} degrees of "
                  "freedom)")  # fmt: skip
    else:
        method = "Newey-West sandwich over 1 s of lags; 95 % intervals +-1.96 s.e."
        cov_log = _sandwich(Jf, r, blocks, lag, Lam)
        quantile = 1.96
        notes.append(f"logs too short for {_MIN_SEGMENTS} segments of 2 s: standard "
                     "errors from the Newey-West covariance over 1 s lags")  # fmt: skip
    cov_model = shifts.T @ shifts
    cov_log = cov_log + cov_model
    method += ("; plus a systematic part: the sum of the squares of the estimate's "
               "shifts under predictors of process noise "
               + " and ".join(f"{q:g}" for q in _Q_ALTERNATIVES)
               + f" (the fit's: {_Q_STAGES[-1]:g}) of the sensor noise")  # fmt: skip
    phys = [k for k in fitted if k != "kinematic"]
    pi = [fitted.index(k) for k in phys]
    vals_p = {k: current[k] for k in FIELD_NAMES}
    if _make_rigid(vals_p, phys, (Jf.T @ Jf + Lam)[np.ix_(pi, pi)], notes):
        current.update(vals_p)
    vals_f = np.array([current[k] for k in fitted])
    cov = cov_log * np.outer(vals_f, vals_f)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    estimates: dict[str, ParameterEstimate] = {}
    for k in FIELD_NAMES:
        if k in fitted:
            i = fitted.index(k)
            sd_log = math.sqrt(max(float(cov_log[i, i]), 0.0))
            det = sd_log < tolerance and (
                w_prior[i] == 0 or k in meas or sd_log * w_prior[i] < 0.5
            )
            estimates[k] = ParameterEstimate(k, base[k], current[k], float(sd[i]), True,
                                             bool(det), quantile, k in meas)  # fmt: skip
        else:
            estimates[k] = ParameterEstimate(k, base[k], base[k], math.nan, False, False,
                                             measured=k in meas)  # fmt: skip
    kin = None
    if "kinematic" in fitted:
        i = fitted.index("kinematic")
        kin = ParameterEstimate("kinematic", k_start, current["kinematic"], float(sd[i]), True,
                                bool(sd[i] < tolerance * max(current["kinematic"], 1e-12)),
                                quantile)  # fmt: skip
        if not kin.determined:
            notes.append("kinematic friction poorly determined by the logs")
    elif "kinematic" in cands:
        notes.append("kinematic friction not determined by the logs")

    # ---- derived quantities: delta method, determined if in the determined subspace
    values = {k: current[k] for k in FIELD_NAMES}
    q0 = derived_quantities(values, wheel)
    q_start = derived_quantities(base, wheel)
    Vd = Vt[:rank]  # determined directions (log-parameter space over candidates)
    grads = {}
    for name in q0:
        grads[name] = np.zeros(len(cands))
    for j, k in enumerate(cands):
        if k == "kinematic":
            continue
        h = 1e-6
        qv = derived_quantities({**values, k: values[k] * math.exp(h)}, wheel)
        for name in q0:
            grads[name][j] = (qv[name] - q0[name]) / h
    quantities: dict[str, Quantity] = {}
    for name, g in grads.items():
        gf = g[fi]
        var = float(gf @ cov_log @ gf)
        sys_var = float(gf @ cov_model @ gf)
        nrm = float(np.linalg.norm(g))
        resid = float(np.linalg.norm(g - Vd.T @ (Vd @ g))) if rank else nrm
        se = math.sqrt(max(var, 0.0))
        det = (nrm == 0.0 or resid < 0.02 * nrm) and se < tolerance * abs(q0[name])
        quantities[name] = Quantity(name, q_start.get(name, math.nan), q0[name], se,
                                    bool(det), quantile, math.sqrt(max(sys_var, 0.0)),
                                    tuple(float(gf @ sh) for sh in shifts))  # fmt: skip

    # ---- stiction from the breakaways
    stiction = None
    Fk_fit = current.get("kinematic", 0.0)
    p_fit = np.array([values[k] for k in FIELD_NAMES])
    crossings: list[float] = []
    widths: list[float] = []
    yaw = mdl.state_names.index("psi_dot")

    def hold(d: Prepared, Xf: Array, kk: int) -> float:
        x = Xf[kk].copy()
        x[yaw] = 0.0
        return abs(pr.required_torque(rhs, p_fit, x, d.U[kk], yaw, 2))

    for d in data:
        if not d.breakaways:
            continue
        _, Xf = run_filter(rhs, p_fit, Fk_fit, d, mdl)
        for k0, kb in d.breakaways:
            # the torque needed to hold the wheel reaches the stiction level about the
            # last sample read as stuck: a rate just after a breakaway is still within
            # the noise (the reading lags), and the first slipping sample's state has
            # already moved under the lower kinematic torque
            if kb > k0:
                a, b = hold(d, Xf, kb - 1), hold(d, Xf, kb)
                crossings.append(b)
                widths.append(0.5 * abs(b - a))
    if crossings:
        # the median resists breakaways misread by a sample (and slow slips read as
        # stuck); its standard error from the spread (1.2533 sd / sqrt n, normal errors),
        # and, added, that of a crossing anywhere within half the typical rise over the
        # last stuck sample (the reading of the breakaway may be late or early for all
        # of them alike)
        c = np.asarray(crossings)
        med = float(np.median(c))
        spread = 1.4826 * float(np.median(np.abs(c - med)))
        se_med = 1.2533 * spread / math.sqrt(c.size) if c.size > 1 else abs(med)
        se = math.hypot(se_med, float(np.median(widths)) / math.sqrt(3.0))
        stiction = (med, se, int(c.size))

    try:
        fitted_params: Parameters | None = Parameters(**values)
    except UnicyclistError as exc:
        fitted_params = None
        notes.append(f"the fitted values are not a physical robot: {exc}")
    return Identification(
        start=start, params=fitted_params, values=values, estimates=estimates,
        fitted=tuple(fitted), covariance=cov, correlation=corr, singular_values=sv,
        singular_stderr=sv_se, combinations=combos, candidates=tuple(cands),
        determined_rank=rank, quantities=quantities, kinematic=kin, stiction=stiction,
        model=model, wheel_speed=wheel, residual_rms=s_res, start_residual_rms=sigma0,
        innovation_rms=innovation_rms,
        data=data, covariance_method=method, interval_quantile=quantile,
        seconds=_time.perf_counter() - t0, nfev=nfev, tolerance=tolerance,
        notes=notes,
    )  # fmt: skip
