"""A learned station-keeping policy: a small network of fixed cost per call.

The station keeper of :mod:`unicyclist.controllers.station` (an EKF and a nonlinear MPC)
holds the robot at rest, but its optimiser's time per call depends on the state and it
cannot run on the robot's computer. :class:`StationPolicy` is what can: a multilayer
perceptron with two tanh layers, trained to imitate the MPC over the hold envelope
(:mod:`unicyclist.design.station_policy`), called every ``every`` samples (the MPC's
interval) and holding its command in between.

Each call costs the same: ``n_in h1 + h1 h2 + h2 2`` multiply-adds and ``h1 + h2`` tanh,
no iteration. Its inputs are nine quantities the robot measures or dead-reckons, all
invariant to the heading:

    Omega, theta_dot, theta, phi_dot, phi, psi_dot, eta_dot (measured), and the contact
    point's offset from the hold point in the heading frame, dead-reckoned every sample
    from the measured wheel rate and heading (x' = r_w Omega cos psi, y' = r_w Omega sin
    psi; the hold point is where the run starts).

Guards: each input is clipped to the range seen in training (widened by a tenth of it at
each side), so that the network is never evaluated outside the data it was fitted on,
and each command is clipped to the motor's peak torque.

A policy is made for one robot and one set of conditions (sample period, call interval,
torque limits); its file records the robot's fingerprint (:func:`robot_fingerprint`) and
:meth:`StationPolicy.check_robot` refuses another robot with a one-line error.

Flat arrays (declared layouts): the constants are :data:`CONSTANTS` followed by the
network's numbers in :func:`network_layout`'s order; the state is :data:`STATE` followed by
scratch space for the two hidden layers.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist import checks
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.errors import ControllerError
from unicyclist.layout import Field, Layout

__all__ = [
    "CONSTANTS",
    "FEATURES",
    "FILE_FORMAT",
    "INPUT_STATES",
    "SHIPPED",
    "STATE",
    "StationPolicy",
    "features",
    "network_layout",
    "policy_for",
    "policy_kernel",
    "policy_step",
    "robot_fingerprint",
    "shipped_path",
]

Array = NDArray[np.float64]

FILE_FORMAT = "unicyclist station policy"
"""The ``format`` entry of a policy file."""

INPUT_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "eta_dot",
    "psi",
)
"""The measured states the policy reads (the heading only for the dead reckoning)."""

FEATURES: tuple[str, ...] = (*INPUT_STATES[:7], "offset_ahead", "offset_left")
"""The network's inputs, in order (the offsets in metres, in the heading frame)."""

N_IN = len(FEATURES)
N_OUT = 2

CONSTANTS = Layout(
    "station_policy",
    [
        Field("T", unit="s", doc="sample period of the loop"),
        Field("every", unit="-", doc="samples per call of the network (its call interval / T)"),
        Field("r_w", unit="m", doc="wheel radius, for the dead reckoning"),
        Field("n_h1", unit="-", doc="units of the first hidden layer"),
        Field("n_h2", unit="-", doc="units of the second hidden layer"),
        Field(
            "i_meas",
            len(INPUT_STATES),
            unit="-",
            doc="measurement index of " + ", ".join(INPUT_STATES),
        ),
        Field("o_w", unit="-", doc="plant input index of the wheel torque Gamma_w"),
        Field("o_t", unit="-", doc="plant input index of the turntable torque Gamma_t"),
        Field("limit", N_OUT, unit="N m", doc="peak torques of Gamma_w, Gamma_t"),
    ],
)
"""The policy's header constants; the network follows (:func:`network_layout`)."""

STATE = Layout(
    "station_policy_state",
    [
        Field("offset", 2, unit="m", doc="dead-reckoned contact point from the hold point"),
        Field("command", N_OUT, unit="N m", doc="torques held until the next call"),
        Field("k", unit="-", doc="samples since the start"),
    ],
)
"""The policy's state; scratch space for the hidden layers follows."""

_T = CONSTANTS.at("T")
_EVERY = CONSTANTS.at("every")
_RW = CONSTANTS.at("r_w")
_H1 = CONSTANTS.at("n_h1")
_H2 = CONSTANTS.at("n_h2")
_IM = CONSTANTS.at("i_meas")
_OW = CONSTANTS.at("o_w")
_OT = CONSTANTS.at("o_t")
_LIM = CONSTANTS.at("limit")
_HEAD = CONSTANTS.size
_ZP = STATE.at("offset")
_ZU = STATE.at("command")
_ZK = STATE.at("k")
_ZH = STATE.size


def network_layout(h1: int, h2: int) -> Layout:
    """The network's numbers after :data:`CONSTANTS`, for hidden layers of ``h1`` and ``h2``.

    Matrices are stored row-major with one row per input of the layer (``W1[i, j]`` at
    ``i h1 + j``), as scikit-learn's ``coefs_`` are shaped.
    """
    return Layout(
        "station_policy_network",
        [
            Field("x_mean", N_IN, doc="input centring"),
            Field("x_scale", N_IN, doc="input scaling"),
            Field("x_lo", N_IN, doc="lowest input allowed (training range widened)"),
            Field("x_hi", N_IN, doc="highest input allowed"),
            Field("W1", N_IN * h1, doc="first layer weights"),
            Field("b1", h1, doc="first layer biases"),
            Field("W2", h1 * h2, doc="second layer weights"),
            Field("b2", h2, doc="second layer biases"),
            Field("W3", h2 * N_OUT, doc="output layer weights"),
            Field("b3", N_OUT, doc="output layer biases"),
            Field("u_mean", N_OUT, unit="N m", doc="output centring"),
            Field("u_scale", N_OUT, unit="N m", doc="output scaling"),
        ],
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def policy_kernel(t, z, y, c, u):  # pragma: no cover - compiled
    """One sample of the policy (see the module docstring); writes ``u``, updates ``z``."""
    T = c[_T]
    every = int(c[_EVERY])
    h1 = int(c[_H1])
    h2 = int(c[_H2])
    k = int(z[_ZK])
    f = np.empty(N_IN)
    om = y[int(c[_IM])]
    psi = y[int(c[_IM + 7])]
    cs = math.cos(psi)
    sn = math.sin(psi)
    if k > 0:
        v = T * c[_RW] * om
        z[_ZP] += v * cs
        z[_ZP + 1] += v * sn
    if k % every == 0:
        # offsets of the network's blocks (network_layout's order)
        o_mean = _HEAD
        o_scale = o_mean + N_IN
        o_lo = o_scale + N_IN
        o_hi = o_lo + N_IN
        o_w1 = o_hi + N_IN
        o_b1 = o_w1 + N_IN * h1
        o_w2 = o_b1 + h1
        o_b2 = o_w2 + h1 * h2
        o_w3 = o_b2 + h2
        o_b3 = o_w3 + h2 * N_OUT
        o_um = o_b3 + N_OUT
        o_us = o_um + N_OUT
        for i in range(7):
            f[i] = y[int(c[_IM + i])]
        dx = z[_ZP]
        dy = z[_ZP + 1]
        f[7] = cs * dx + sn * dy
        f[8] = -sn * dx + cs * dy
        for i in range(N_IN):
            v = min(max(f[i], c[o_lo + i]), c[o_hi + i])
            f[i] = (v - c[o_mean + i]) / c[o_scale + i]
        for j in range(h1):
            acc = c[o_b1 + j]
            for i in range(N_IN):
                acc += f[i] * c[o_w1 + i * h1 + j]
            z[_ZH + j] = math.tanh(acc)
        for j in range(h2):
            acc = c[o_b2 + j]
            for i in range(h1):
                acc += z[_ZH + i] * c[o_w2 + i * h2 + j]
            z[_ZH + h1 + j] = math.tanh(acc)
        for j in range(N_OUT):
            acc = c[o_b3 + j]
            for i in range(h2):
                acc += z[_ZH + h1 + i] * c[o_w3 + i * N_OUT + j]
            v = acc * c[o_us + j] + c[o_um + j]
            lim = c[_LIM + j]
            z[_ZU + j] = min(max(v, -lim), lim)
    z[_ZK] = k + 1
    for j in range(u.size):
        u[j] = 0.0
    u[int(c[_OW])] = z[_ZU]
    u[int(c[_OT])] = z[_ZU + 1]


@nb.cfunc(CONTROLLER_SIG, cache=True)
def policy_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The policy's step for the sampled-data engine."""
    policy_kernel(t, z, y, c, u)


def robot_fingerprint(params: Any) -> str:
    """A short SHA-256 of a robot's parameters (canonical JSON of ``params.to_dict()``)."""
    blob = json.dumps(params.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def features(y: Array, offset: Array, index: dict[str, int] | None = None) -> Array:
    """The nine inputs of :data:`FEATURES` from measurements ``y`` (states in the order of
    ``index``, default the full model's) and the dead-reckoned ``offset``."""
    if index is None:
        from unicyclist.mechanics.models import NONLINEAR_STATES

        index = {n: i for i, n in enumerate(NONLINEAR_STATES)}
    c, s = math.cos(y[index["psi"]]), math.sin(y[index["psi"]])
    dx, dy = float(offset[0]), float(offset[1])
    return np.array(
        [*(y[index[n]] for n in INPUT_STATES[:7]), c * dx + s * dy, -s * dx + c * dy], float
    )


def _matrix(name: str, v: Any, shape: tuple[int, ...]) -> Array:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"station policy: {name} must be numbers") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ControllerError(
            f"station policy: {name} must be {' x '.join(map(str, shape))} finite numbers, "
            f"got shape {a.shape}"
        )
    return a


@dataclass(frozen=True, eq=False)
class StationPolicy:
    """A trained station-keeping network and the conditions it was made for.

    Parameters
    ----------
    weights : tuple of ndarray
        ``(W1, W2, W3)``, shapes ``(9, h1)``, ``(h1, h2)``, ``(h2, 2)``.
    biases : tuple of ndarray
        ``(b1, b2, b3)``.
    x_mean, x_scale : ndarray
        Input standardisation (9 each; the scale positive).
    x_lo, x_hi : ndarray
        The range each input is clipped to.
    u_mean, u_scale : ndarray
        Output de-standardisation (2 each), N m.
    limits : ndarray
        Peak torques of Gamma_w and Gamma_t, N m.
    sample_period : float
        The loop's sample period, s.
    every : int
        Samples per call of the network.
    wheel_radius : float
        r_w of the robot, m.
    robot : str
        :func:`robot_fingerprint` of the robot it was made for.
    info : dict
        How it was made (training, teacher, conditions, results), recorded in the file.
    """

    weights: tuple[Array, Array, Array]
    biases: tuple[Array, Array, Array]
    x_mean: Array
    x_scale: Array
    x_lo: Array
    x_hi: Array
    u_mean: Array
    u_scale: Array
    limits: Array
    sample_period: float
    every: int
    wheel_radius: float
    robot: str
    info: dict[str, Any] = field(default_factory=dict, compare=False)
    name: str = "station_policy"

    def __post_init__(self) -> None:
        if len(self.weights) != 3 or len(self.biases) != 3:
            raise ControllerError("station policy: the weights and biases must be three each")
        dims = [np.shape(w) for w in self.weights]
        if any(len(d) != 2 for d in dims):
            raise ControllerError("station policy: the weights must be three matrices")
        h1, h2 = dims[0][1], dims[1][1]
        shapes = {
            "W1": (N_IN, h1),
            "W2": (h1, h2),
            "W3": (h2, N_OUT),
        }
        w = tuple(_matrix(n, v, s) for (n, s), v in zip(shapes.items(), self.weights, strict=True))
        b = tuple(
            _matrix(n, v, (s,))
            for n, v, s in zip(("b1", "b2", "b3"), self.biases, (h1, h2, N_OUT), strict=True)
        )
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "biases", b)
        for name, size in (
            ("x_mean", N_IN),
            ("x_scale", N_IN),
            ("x_lo", N_IN),
            ("x_hi", N_IN),
            ("u_mean", N_OUT),
            ("u_scale", N_OUT),
            ("limits", N_OUT),
        ):
            object.__setattr__(self, name, _matrix(name, getattr(self, name), (size,)))
        if np.any(self.x_scale <= 0) or np.any(self.u_scale <= 0):
            raise ControllerError("station policy: the input and output scales must be positive")
        if np.any(self.x_lo > self.x_hi):
            raise ControllerError("station policy: an input's clip range is empty (x_lo > x_hi)")
        if np.any(self.limits <= 0):
            raise ControllerError("station policy: the torque limits must be positive")
        for name in ("sample_period", "wheel_radius"):
            v = checks.positive(
                f"station policy: {name}", getattr(self, name), error=ControllerError
            )
            object.__setattr__(self, name, v)
        every = checks.integer_at_least(
            "station policy: every", self.every, 1, error=ControllerError
        )
        object.__setattr__(self, "every", every)

    # ------------------------------------------------------------------ network
    @property
    def hidden(self) -> tuple[int, int]:
        return self.weights[0].shape[1], self.weights[1].shape[1]

    @property
    def interval(self) -> float:
        """Time between calls of the network, s."""
        return self.every * self.sample_period

    def command(self, f: Array) -> Array:
        """The torques (Gamma_w, Gamma_t) for the inputs ``f`` (:data:`FEATURES`), in numpy:
        the reference of the compiled step."""
        h = (np.clip(f, self.x_lo, self.x_hi) - self.x_mean) / self.x_scale
        for W, b in zip(self.weights[:2], self.biases[:2], strict=True):
            h = np.tanh(h @ W + b)
        u = (h @ self.weights[2] + self.biases[2]) * self.u_scale + self.u_mean
        return np.clip(u, -self.limits, self.limits)

    def cost(self) -> dict[str, int]:
        """Work per call of the network: multiply-adds, tanh, constants (floats)."""
        h1, h2 = self.hidden
        return {
            "multiply_adds": N_IN * h1 + h1 * h2 + h2 * N_OUT,
            "tanh": h1 + h2,
            "constants": CONSTANTS.size + network_layout(h1, h2).size,
        }

    # ------------------------------------------------------------------ binding
    def check_robot(self, params: Any, what: str = "this station policy") -> None:
        """Refuse (one line) a robot other than the one the policy was made for."""
        got = robot_fingerprint(params)
        if got != self.robot:
            raise ControllerError(
                f"{what} was made for robot {self.robot}, not this one ({got}): make one "
                "for it with `unicyclist design --auto --params ROBOT --out FILE`"
            )

    def constants(self, plant: Any) -> Array:
        """The constant vector of :func:`policy_step` for ``plant``."""
        names = tuple(plant.state_names)
        missing = [s for s in INPUT_STATES if s not in names]
        if missing:
            raise ControllerError(
                f"the station policy measures {', '.join(missing)}, which the {plant.kind} "
                f"plant does not have"
            )
        for s in ("Gamma_w", "Gamma_t"):
            if s not in plant.input_names:
                raise ControllerError(f"the {plant.kind} plant has no {s} input to drive")
        h1, h2 = self.hidden
        head = CONSTANTS.pack(
            {
                "T": self.sample_period,
                "every": self.every,
                "r_w": self.wheel_radius,
                "n_h1": h1,
                "n_h2": h2,
                "i_meas": [names.index(s) for s in INPUT_STATES],
                "o_w": plant.input_names.index("Gamma_w"),
                "o_t": plant.input_names.index("Gamma_t"),
                "limit": self.limits,
            }
        )
        body = network_layout(h1, h2).pack(
            {
                "x_mean": self.x_mean,
                "x_scale": self.x_scale,
                "x_lo": self.x_lo,
                "x_hi": self.x_hi,
                "W1": self.weights[0].ravel(),
                "b1": self.biases[0],
                "W2": self.weights[1].ravel(),
                "b2": self.biases[1],
                "W3": self.weights[2].ravel(),
                "b3": self.biases[2],
                "u_mean": self.u_mean,
                "u_scale": self.u_scale,
            }
        )
        return np.ascontiguousarray(np.concatenate([head, body]))

    def bind(self, plant: Any) -> BoundController:
        """A :class:`~unicyclist.controllers.interface.BoundController` for ``plant``."""
        c = self.constants(plant)
        z0 = np.zeros(STATE.size + sum(self.hidden))
        return BoundController(
            name=self.name,
            step=policy_step,
            constants=c,
            initial_state=z0,
            state_names=STATE.names,
            reference_names=(),
            description=self.summary(),
            state_layout=STATE,
        )

    def summary(self) -> dict[str, Any]:
        """What a result file records of the policy (not its weights)."""
        return {
            "name": self.name,
            "type": "learned station-keeping policy (tanh network imitating the MPC)",
            "hidden": list(self.hidden),
            "sample_period": self.sample_period,
            "interval": self.interval,
            "limits": self.limits.tolist(),
            "robot": self.robot,
            **self.cost(),
        }

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FILE_FORMAT,
            "version": 1,
            "robot": self.robot,
            "sample_period": self.sample_period,
            "every": self.every,
            "wheel_radius": self.wheel_radius,
            "limits": self.limits.tolist(),
            "features": list(FEATURES),
            "network": {
                "weights": [w.tolist() for w in self.weights],
                "biases": [b.tolist() for b in self.biases],
                "x_mean": self.x_mean.tolist(),
                "x_scale": self.x_scale.tolist(),
                "x_lo": self.x_lo.tolist(),
                "x_hi": self.x_hi.tolist(),
                "u_mean": self.u_mean.tolist(),
                "u_scale": self.u_scale.tolist(),
            },
            "info": self.info,
        }

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "station policy") -> StationPolicy:
        """Read :meth:`to_dict`'s form; a malformed one is a one-line ``ControllerError``."""
        if not isinstance(data, dict) or data.get("format") != FILE_FORMAT:
            raise ControllerError(f"{source}: not a {FILE_FORMAT} (no 'format' entry saying so)")
        if data.get("version") != 1:
            raise ControllerError(f"{source}: version {data.get('version')!r} is not 1")
        try:
            net = data["network"]
            return cls(
                weights=tuple(net["weights"]),
                biases=tuple(net["biases"]),
                x_mean=net["x_mean"],
                x_scale=net["x_scale"],
                x_lo=net["x_lo"],
                x_hi=net["x_hi"],
                u_mean=net["u_mean"],
                u_scale=net["u_scale"],
                limits=data["limits"],
                sample_period=data["sample_period"],
                every=data["every"],
                wheel_radius=data["wheel_radius"],
                robot=str(data["robot"]),
                info=dict(data.get("info") or {}),
            )
        except KeyError as exc:
            raise ControllerError(f"{source}: missing entry {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ControllerError):
                raise ControllerError(f"{source}: {exc}") from None
            raise ControllerError(f"{source}: malformed network ({exc})") from None

    def save(self, path: str | Path) -> Path:
        """Write the policy as JSON (atomically: a crash leaves the old file or the new)."""
        from unicyclist.atomic import write_text

        return write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> StationPolicy:
        """Read a policy file; a missing or malformed one is a one-line ``ControllerError``."""
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise ControllerError(f"cannot read station policy {p}: {exc.strerror}") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ControllerError(f"station policy {p} is not JSON ({exc})") from None
        return cls.from_dict(data, source=f"station policy {p}")


SHIPPED = Path(__file__).resolve().parent / "data"
"""Where the package's own policies live, one file per robot: ``station_policy_<robot
fingerprint>.json``."""


def shipped_path(params: Any) -> Path | None:
    """The package's policy file for ``params``' robot (the thesis preset's ships), if any."""
    p = SHIPPED / f"station_policy_{robot_fingerprint(params)}.json"
    return p if p.is_file() else None


def policy_for(params: Any, path: str | Path | None = None) -> StationPolicy:
    """The station policy of ``path`` (default: the package's own for this robot), checked
    to be made for ``params``' robot; a one-line ``ControllerError`` otherwise."""
    if path is None:
        found = shipped_path(params)
        if found is None:
            raise ControllerError(
                f"no station policy ships for this robot ({robot_fingerprint(params)}): make "
                "one with `unicyclist design --auto --params ROBOT --out FILE` and give its "
                "policy file"
            )
        path = found
    pol = StationPolicy.load(path)
    pol.check_robot(params, what=f"station policy {path}")
    return pol
