"""Linear time-invariant compensators: one compiled step for every LTI controller.

The interface every runtime controller follows is described in
:mod:`unicyclist.controllers.interface`. The continuous designs of chapters 3 and 4 are
discretised exactly for a zero-order hold at the sample period ``T`` (3.12.1, 4.10):
``Phi = expm(A T)``, ``Gamma = int_0^T expm(A s) ds B`` from one exponential of the
augmented matrix; with ``z`` the compensator state,

    u[k] = C z[k] + D v[k],      z[k+1] = Phi z[k] + Gamma v[k],

where ``v`` gathers the references and measurements the compensator reads, by name.

Layout of :func:`lti_step` (``nz`` states, ``nv`` inputs, ``nw`` outputs), built by
:meth:`LinearController.bind`:

* constants ``c``: the header :data:`CONSTANTS` (``nz, nv, nw``), then ``Phi`` (nz x nz), ``Gamma`` (nz x nv), ``C``
  (nw x nz), ``D`` (nw x nv), each row by row, then ``gather`` (nv: index into
  ``[r, y]`` of each input) and ``scatter`` (nw: index into ``u`` of each output);
* state ``z``: the compensator state (nz), then scratch space for ``v`` (nv) and for
  the next state (nz);
* references ``r``: the inputs that are not plant states (names ending in ``_c``).

:func:`lti_accumulate` is the same update adding into ``u``, for the compensators packed
behind the lateral controllers (:mod:`unicyclist.controllers.lateral`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numba as nb
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController, Controller
from unicyclist.errors import ControllerError
from unicyclist.layout import Field, Layout

__all__ = [
    "CONSTANTS",
    "BoundController",
    "Controller",
    "LinearController",
    "combine",
    "lateral_lqg",
    "lateral_lqg_inner",
    "lateral_lqr",
    "longitudinal_lqg",
    "longitudinal_lqg_inner",
    "longitudinal_lqr",
    "longitudinal_lqr_outer",
    "lti_accumulate",
    "pack_behind",
    "zero_controller",
]

Matrix = NDArray[np.float64]

CONSTANTS = Layout(
    "lti_constants",
    [
        Field("NZ", unit="-", doc="number of compensator states nz"),
        Field("NV", unit="-", doc="number of inputs nv (references and measurements)"),
        Field("NW", unit="-", doc="number of outputs nw (plant inputs driven)"),
    ],
)
"""Header of an LTI compensator's constants; then Phi (nz x nz), Gamma (nz x nv), C
(nw x nz), D (nw x nv), each row by row, gather (nv) and scatter (nw)."""
C_NZ = CONSTANTS.at("NZ")
C_NV = CONSTANTS.at("NV")
C_NW = CONSTANTS.at("NW")
HEADER = CONSTANTS.size


@nb.njit(cache=True, nogil=True, error_model="numpy")
def lti_accumulate(z, v, zn, y, r, c, u):  # pragma: no cover - compiled
    """u[sel] += C z + D v;  z <- Phi z + Gamma v,  v gathered from [r, y].

    ``c`` holds the packed compensator (layout: see :meth:`LinearController.bind`);
    ``v`` (length nv) and ``zn`` (length nz) are scratch space. Shared by every compiled
    controller that runs a linear compensator (this module's and chapter 6's).
    """
    nz = int(c[C_NZ])
    nv = int(c[C_NV])
    nw = int(c[C_NW])
    nr = r.size
    o_a = HEADER
    o_b = o_a + nz * nz
    o_c = o_b + nz * nv
    o_d = o_c + nw * nz
    o_g = o_d + nw * nv
    o_s = o_g + nv
    for i in range(nv):
        g = int(c[o_g + i])
        v[i] = r[g] if g < nr else y[g - nr]
    for j in range(nw):
        s = 0.0
        for i in range(nz):
            s += c[o_c + j * nz + i] * z[i]
        for i in range(nv):
            s += c[o_d + j * nv + i] * v[i]
        u[int(c[o_s + j])] += s
    for i in range(nz):
        s = 0.0
        for q in range(nz):
            s += c[o_a + i * nz + q] * z[q]
        for q in range(nv):
            s += c[o_b + i * nv + q] * v[q]
        zn[i] = s
    for i in range(nz):
        z[i] = zn[i]


@nb.cfunc(CONTROLLER_SIG, cache=True)
def lti_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """u = C z + D v; z <- Phi z + Gamma v; v gathered from [r, y] (layout: see pack)."""
    nz = int(c[C_NZ])
    nv = int(c[C_NV])
    for j in range(u.size):
        u[j] = 0.0
    # scratch space for v and the next state lies after the state (see bind)
    lti_accumulate(z[:nz], z[nz : nz + nv], z[nz + nv : nz + nv + nz], y, r, c, u)


def pack_behind(
    longitudinal: Controller | None,
    plant: Any,
    initial_state: NDArray[np.float64],
    state_names: tuple[str, ...],
    reference_names: tuple[str, ...],
) -> tuple[NDArray[np.float64], tuple[str, ...], tuple[str, ...]]:
    """Append a controller packed behind another one (its state and references), as the
    chapter 5 and 6 lateral controllers carry the longitudinal LQG.

    Parameters
    ----------
    longitudinal : Controller or None
        The controller packed behind (None: nothing to append).
    plant : Plant
        The plant both are bound to.
    initial_state : ndarray
        The front controller's initial state.
    state_names : tuple of str
        Its state names.
    reference_names : tuple of str
        Its reference names.

    Returns
    -------
    tuple
        ``(initial_state, state_names, reference_names)`` with the packed controller's
        appended.
    """
    if longitudinal is None:
        return initial_state, state_names, reference_names
    bl = longitudinal.bind(plant)
    return (
        np.concatenate([initial_state, bl.initial_state]),
        state_names + tuple(bl.state_names),
        reference_names + tuple(bl.reference_names),
    )


@dataclass(frozen=True)
class LinearController:
    """A discrete LTI compensator with named inputs (references or plant states),
    outputs (plant inputs) and states."""

    name: str
    Phi: Matrix
    Gamma: Matrix
    C: Matrix
    D: Matrix
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]
    sample_period: float

    @classmethod
    def from_continuous(
        cls, sys: control.StateSpace, T: float, *, name: str | None = None
    ) -> LinearController:
        """Discretise a continuous compensator for a zero-order hold at period ``T``.

        Parameters
        ----------
        sys : control.StateSpace
            The continuous compensator (named inputs, outputs and states).
        T : float
            Sample period, s.
        name : str, optional
            Name of the controller (default the system's).

        Returns
        -------
        LinearController
        """
        if not T > 0:
            raise ControllerError(f"sample period T = {T!r} s must be positive")
        B = np.asarray(sys.B, float)
        D = np.asarray(sys.D, float)
        nz = np.asarray(sys.A).shape[0]
        if nz:
            d = sys.sample(T, method="zoh")  # keeps the signal names
            Phi, Gam = np.asarray(d.A, float), np.asarray(d.B, float)
        else:
            Phi, Gam = np.zeros((0, 0)), np.zeros((0, B.shape[1]))
        return cls(
            name=name or str(sys.name),
            Phi=Phi,
            Gamma=Gam,
            C=np.asarray(sys.C, float).reshape(D.shape[0], nz),  # (nw, 0) when static
            D=D,
            input_names=tuple(sys.input_labels),
            output_names=tuple(sys.output_labels),
            state_names=tuple(sys.state_labels) if nz else (),
            sample_period=float(T),
        )

    def bind(self, plant: Any) -> BoundController:
        """Resolve inputs against the plant's states (the rest are references).

        Parameters
        ----------
        plant : Plant
            The plant to bind to: inputs that are its states are measured, the others
            (names ending in ``_c``) are references.

        Returns
        -------
        BoundController
        """
        refs = tuple(s for s in self.input_names if s not in plant.state_names)
        for s in refs:
            if not s.endswith("_c"):
                raise ControllerError(
                    f"controller {self.name!r} reads {s!r}, which the {plant.kind} plant "
                    f"does not have (states: {', '.join(plant.state_names)})"
                )
        for o in self.output_names:
            if o not in plant.input_names:
                raise ControllerError(
                    f"controller {self.name!r} drives {o!r}, not an input of the "
                    f"{plant.kind} plant ({', '.join(plant.input_names)})"
                )
        nr = len(refs)
        gather = [
            refs.index(s) if s in refs else nr + plant.state_names.index(s)
            for s in self.input_names
        ]
        scatter = [plant.input_names.index(o) for o in self.output_names]
        nz, nv, nw = len(self.state_names), len(self.input_names), len(self.output_names)
        c = np.concatenate(
            [
                CONSTANTS.pack({"NZ": nz, "NV": nv, "NW": nw}),
                self.Phi.ravel(),
                self.Gamma.ravel(),
                self.C.ravel(),
                self.D.ravel(),
                gather,
                scatter,
            ]
        ).astype(float)
        return BoundController(
            name=self.name,
            step=lti_step,
            constants=c,
            initial_state=np.zeros(nz + nv + nz),  # state, then scratch for the step
            state_names=self.state_names,
            reference_names=refs,
            description=self.to_dict(),
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "type": "linear time-invariant, zero-order-hold discretised",
            "sample_period": self.sample_period,
            "inputs": list(self.input_names),
            "outputs": list(self.output_names),
            "states": list(self.state_names),
            "Phi": self.Phi.tolist(),
            "Gamma": self.Gamma.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
        }


def combine(*controllers: LinearController, name: str | None = None) -> LinearController:
    """Run several compensators side by side (block-diagonal; inputs concatenated).

    Parameters
    ----------
    *controllers : LinearController
        Compensators sharing one sample period and driving different inputs.
    name : str, optional
        Name of the combination (default the names joined by ``+``).

    Returns
    -------
    LinearController
    """
    if not controllers:
        raise ControllerError("combine needs at least one controller")
    T = controllers[0].sample_period
    if any(abs(c.sample_period - T) > 1e-15 for c in controllers):
        raise ControllerError("combined controllers must share one sample period")
    outs = [o for c in controllers for o in c.output_names]
    if len(set(outs)) != len(outs):
        raise ControllerError(f"combined controllers drive the same input twice: {outs}")
    return LinearController(
        name=name or "+".join(c.name for c in controllers),
        Phi=scipy.linalg.block_diag(*[c.Phi for c in controllers]),
        Gamma=scipy.linalg.block_diag(*[c.Gamma for c in controllers]),
        C=scipy.linalg.block_diag(*[c.C for c in controllers]),
        D=scipy.linalg.block_diag(*[c.D for c in controllers]),
        input_names=tuple(s for c in controllers for s in c.input_names),
        output_names=tuple(outs),
        state_names=tuple(s for c in controllers for s in c.state_names),
        sample_period=T,
    )


def zero_controller(outputs: Sequence[str], T: float) -> LinearController:
    """Commands zero on ``outputs`` (open loop; feed-forward torques still apply).

    Parameters
    ----------
    outputs : sequence of str
        The plant inputs to command (zero).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    k = len(outputs)
    return LinearController(
        name="open_loop",
        Phi=np.zeros((0, 0)),
        Gamma=np.zeros((0, 0)),
        C=np.zeros((k, 0)),
        D=np.zeros((k, 0)),
        input_names=(),
        output_names=tuple(outputs),
        state_names=(),
        sample_period=float(T),
    )


# ------------------------------------------------------------------ the thesis's loops


def _ss(
    A: Any,
    B: Any,
    C: Any,
    D: Any,
    states: Sequence[str],
    inputs: Sequence[str],
    outputs: Sequence[str],
    name: str,
) -> control.StateSpace:
    A = np.asarray(A, float).reshape(len(states), len(states))
    return control.ss(
        A,
        np.asarray(B, float).reshape(len(states), len(inputs)),
        np.asarray(C, float).reshape(len(outputs), len(states)),
        np.asarray(D, float).reshape(len(outputs), len(inputs)),
        states=list(states) or None,
        inputs=list(inputs),
        outputs=list(outputs),
        name=name,
    )


def _feedback(gain: Any, measured: Sequence[str], output: str, name: str, T: float):
    g = np.asarray(gain, float).reshape(1, -1)
    return LinearController(
        name=name,
        Phi=np.zeros((0, 0)),
        Gamma=np.zeros((0, len(measured))),
        C=np.zeros((1, 0)),
        D=-g,
        input_names=tuple(measured),
        output_names=(output,),
        state_names=(),
        sample_period=float(T),
    )


def _lqg_inner(design: Any, T: float, output: str, name: str) -> LinearController:
    """Observer-based regulator u = -g x_hat, x_hat' = (A - B g - H) x_hat + H y (C = I)
    of a chapter 3 or 4 design (its reduced plant, LQR and Kalman gains), discretised."""
    reduced = design.reduced_plant
    A, B = np.asarray(reduced.A, float), np.asarray(reduced.B, float)
    g = np.asarray(design.lqr.gain, float).reshape(1, -1)
    H = np.asarray(design.kalman.gain, float)
    meas = list(reduced.state_labels)
    sys = _ss(
        A - B @ g - H,
        H,
        -g,
        np.zeros((1, len(meas))),
        [f"{s}_hat" for s in meas],
        meas,
        [output],
        name,
    )
    return LinearController.from_continuous(sys, T)


def longitudinal_lqr(design: Any, T: float) -> LinearController:
    """Gamma_w = -g [theta_dot, theta] (3.5.2; figure 3.5.2.2).

    Parameters
    ----------
    design : LongitudinalDesign
        The chapter 3 design.
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return _feedback(design.lqr.gain, ("theta_dot", "theta"), "Gamma_w", "longitudinal_lqr", T)


def longitudinal_lqr_outer(design: Any, T: float) -> LinearController:
    """LQR inner loop on the true states and the lag-compensated wheel-speed loop
    Gamma_w = K0 K1(s) (Omega_c - Omega) - g x_lr (3.6; figures 3.6.7, 3.6.8).

    Parameters
    ----------
    design : LongitudinalDesign
        The chapter 3 design (LQR gain, lag network, outer gain).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    lag = design.lag
    k0 = float(design.outer_gain)
    g = np.asarray(design.lqr.gain, float).reshape(1, 2)
    Ac, Bc, Cc, Dc = (np.asarray(m, float) for m in (lag.A, lag.B, lag.C, lag.D))
    sys = _ss(
        Ac,
        np.hstack([Bc * k0, -Bc * k0, np.zeros((1, 2))]),
        Cc,
        np.hstack([Dc * k0, -Dc * k0, -g]),
        ["x_c"],
        ["Omega_c", "Omega", "theta_dot", "theta"],
        ["Gamma_w"],
        "longitudinal_lqr_outer",
    )
    return LinearController.from_continuous(sys, T)


def longitudinal_lqg_inner(design: Any, T: float) -> LinearController:
    """LQG inner regulator only: Kalman filter and LQR on [theta_dot, theta] (3.7; 3.7.2).

    Parameters
    ----------
    design : LongitudinalDesign
        The chapter 3 design (reduced plant, LQR and Kalman gains).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return _lqg_inner(design, T, "Gamma_w", "longitudinal_lqg_inner")


def longitudinal_lqg(design: Any, T: float) -> LinearController:
    """The complete longitudinal compensator of 3.11 (figures 3.8.4, 3.9.2).

    Parameters
    ----------
    design : LongitudinalDesign
        The chapter 3 design (its complete compensator).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return LinearController.from_continuous(design.compensator, T, name="longitudinal_lqg")


def lateral_lqr(design: Any, T: float) -> LinearController:
    """Gamma_t = -G [phi_dot, phi, psi_dot] (4.7.2.1; figure 4.7.2.1.1).

    Parameters
    ----------
    design : LateralDesign
        The chapter 4 design.
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return _feedback(design.lqr.gain, ("phi_dot", "phi", "psi_dot"), "Gamma_t", "lateral_lqr", T)


def lateral_lqg_inner(design: Any, T: float) -> LinearController:
    """LQG inner regulator on [phi_dot, phi, psi_dot] (4.8.1; figure 4.8.1.3).

    Parameters
    ----------
    design : LateralDesign
        The chapter 4 design (reduced plant, LQR and Kalman gains).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return _lqg_inner(design, T, "Gamma_t", "lateral_lqg_inner")


def lateral_lqg(design: Any, T: float) -> LinearController:
    """The complete lateral compensator with the heading loop (4.9; figure 4.8.2.5).

    Parameters
    ----------
    design : LateralDesign
        The chapter 4 design (its complete compensator with the heading loop).
    T : float
        Sample period, s.

    Returns
    -------
    LinearController
    """
    return LinearController.from_continuous(design.compensator, T, name="lateral_lqg")
