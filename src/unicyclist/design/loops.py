"""Closing loops by signal name: a plant and a compensator joined into one system."""

from __future__ import annotations

import control
import numpy as np

from unicyclist.errors import DesignError

__all__ = ["close_loop", "is_stable", "poles"]


def close_loop(plant: control.StateSpace, compensator: control.StateSpace) -> control.StateSpace:
    """Connect a compensator to a plant by signal names.

    Compensator inputs that are plant outputs are fed from them; the other compensator
    inputs (references such as ``Omega_c`` or ``psi_c``) become inputs of the closed
    loop. Compensator outputs drive the plant inputs of the same name; the remaining
    plant inputs (e.g. the friction ``F``) stay external inputs. The closed loop's
    states are the plant's followed by the compensator's; its outputs are the plant
    outputs followed by the compensator outputs. The plant must have D = 0.
    """
    Ap, Bp, Cp, Dp = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C, plant.D))
    Ak, Bk, Ck, Dk = (
        np.asarray(m, float) for m in (compensator.A, compensator.B, compensator.C, compensator.D)
    )
    if np.any(Dp != 0):
        raise DesignError("close_loop needs a plant without direct feedthrough (D = 0)")
    p_out, p_in = list(plant.output_labels), list(plant.input_labels)
    k_in, k_out = list(compensator.input_labels), list(compensator.output_labels)
    for u in k_out:
        if u not in p_in:
            raise DesignError(f"compensator output {u!r} is not a plant input {p_in}")
    meas = [i for i, s in enumerate(k_in) if s in p_out]
    refs = [i for i, s in enumerate(k_in) if s not in p_out]
    ext = [i for i, s in enumerate(p_in) if s not in k_out]
    drive = [p_in.index(u) for u in k_out]
    # y = Cp x; compensator measurement inputs = S y with S selecting plant outputs
    S = np.zeros((len(meas), len(p_out)))
    for r, i in enumerate(meas):
        S[r, p_out.index(k_in[i])] = 1.0
    Bk_m, Bk_r = Bk[:, meas], Bk[:, refs]
    Dk_m, Dk_r = Dk[:, meas], Dk[:, refs]
    Bd = Bp[:, drive]
    # u = Ck xk + Dk_m S Cp x + Dk_r r
    A = np.block(
        [
            [Ap + Bd @ Dk_m @ S @ Cp, Bd @ Ck],
            [Bk_m @ S @ Cp, Ak],
        ]
    )
    B = np.block(
        [
            [Bd @ Dk_r, Bp[:, ext]],
            [Bk_r, np.zeros((Ak.shape[0], len(ext)))],
        ]
    )
    C = np.block([[Cp, np.zeros((Cp.shape[0], Ak.shape[0]))], [Dk_m @ S @ Cp, Ck]])
    D = np.block(
        [
            [np.zeros((Cp.shape[0], len(refs))), np.zeros((Cp.shape[0], len(ext)))],
            [Dk_r, np.zeros((len(k_out), len(ext)))],
        ]
    )
    return control.ss(
        A,
        B,
        C,
        D,
        states=list(plant.state_labels) + list(compensator.state_labels),
        inputs=[k_in[i] for i in refs] + [p_in[i] for i in ext],
        outputs=p_out + k_out,
        name=f"{plant.name}+{compensator.name}",
    )


def poles(sys: control.StateSpace) -> np.ndarray:
    """Eigenvalues of A, sorted by real part."""
    p = np.linalg.eigvals(np.asarray(sys.A, float))
    return p[np.lexsort((p.imag, p.real))]


def is_stable(sys: control.StateSpace, *, margin: float = 0.0) -> bool:
    """All poles strictly in the left half plane (real part below -margin)."""
    return bool(np.all(poles(sys).real < -margin))
