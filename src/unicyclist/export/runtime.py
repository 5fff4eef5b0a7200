"""The firmware's step around a riding controller: sensor checks, torque limits, status.

:func:`firmware_step` is what a microcontroller runs once per sample. It takes the ten
input channels of :data:`CHANNELS` (eight measurements, two commands), replaces a
non-finite value by the channel's last good one and clamps a finite value outside the
channel's valid range, sets a status bit for each, places the measurements where the
controller's step reads them, calls that step (the compiled controller of
:mod:`unicyclist.sim` or :mod:`unicyclist.design`, unchanged), and limits the two motor
torques to the motors' ratings. A non-finite torque (which a sound controller never
gives) is replaced by zero and the controller restarts from its initial state. The
torques are therefore always finite and within the limits.

It is a numba function over flat arrays, like the controllers, so the same definition
runs in the simulator (:func:`python_firmware_step`) and is translated into the C
firmware (:mod:`unicyclist.export.generate`).

Layout of the constants ``c`` (see :func:`pack_constants`): the header below, the
initial state, then the controller's own constants. The state ``z`` is the last good
value of each channel followed by the controller's state.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numba import types
from numpy.typing import NDArray

__all__ = [
    "CHANNELS",
    "COMMANDS",
    "MEASUREMENTS",
    "NCH",
    "STATUS_BITS",
    "firmware_step",
    "pack_constants",
    "python_firmware_step",
    "status_names",
]

MEASUREMENTS: tuple[str, ...] = (
    "Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "psi", "eta_dot",
)  # fmt: skip
"""Measured channels, in the firmware's order (absolute wheel speed Omega, rad/s)."""
COMMANDS: tuple[str, ...] = ("Omega_c", "psi_c")
"""Commanded wheel speed (rad/s) and heading (rad)."""
CHANNELS: tuple[str, ...] = MEASUREMENTS + COMMANDS
NCH = len(CHANNELS)
NMEAS = len(MEASUREMENTS)
OUTPUTS: tuple[str, ...] = ("Gamma_w", "Gamma_t")
"""Motor torques, N m (motor side)."""

# status bits
ST_INVALID = 0  # bits 0..9: channel k not finite; its last good value was used
ST_RANGE = 10  # bits 10..19: channel k outside its valid range; clamped to it
ST_SCHEDULE = 20  # wheel speed outside the gain schedule; the gains of its end are used
ST_LIMIT_W = 21  # wheel motor torque limited
ST_LIMIT_T = 22  # turntable motor torque limited
ST_FAULT = 23  # the controller gave a non-finite torque: zero torque, controller restarted
STATUS_BITS: dict[str, int] = {
    **{f"invalid_{n}": ST_INVALID + k for k, n in enumerate(CHANNELS)},
    **{f"range_{n}": ST_RANGE + k for k, n in enumerate(CHANNELS)},
    "outside_schedule": ST_SCHEDULE,
    "limit_Gamma_w": ST_LIMIT_W,
    "limit_Gamma_t": ST_LIMIT_T,
    "controller_fault": ST_FAULT,
}
"""Name of each status bit and its position."""

# constants header
F_LO = 0  # NCH lower bounds of the channels
F_HI = F_LO + NCH  # NCH upper bounds
F_LIM = F_HI + NCH  # torque limits Gamma_w, Gamma_t (motor N m)
F_SCHED = F_LIM + 2  # 1: the controller is scheduled on the wheel speed
F_SLO = F_SCHED + 1  # schedule range, rad/s
F_SHI = F_SLO + 1
F_NY = F_SHI + 1  # sizes of the controller's measurement, reference, command vectors
F_NR = F_NY + 1
F_NU = F_NR + 1
F_NZ = F_NU + 1  # size of the controller's state
F_YMAP = F_NZ + 1  # NMEAS: where each measurement goes in y (-1: not read)
F_RMAP = F_YMAP + NMEAS  # 2: where Omega_c and psi_c go in r (-1: not read)
F_UMAP = F_RMAP + 2  # 2: where Gamma_w and Gamma_t are in u (-1: not driven)
F_Z0 = F_UMAP + 2  # offset of the initial state (NCH + nz values)
F_INNER = F_Z0 + 1  # offset of the controller's constants
HEADER = F_INNER + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def firmware_step(t, inp, out, z, c, kernel):  # pragma: no cover - compiled
    """One sample: inputs ``inp`` (CHANNELS order), torques into ``out`` (Gamma_w,
    Gamma_t); returns the status bits. ``kernel`` is the controller's step."""
    status = 0
    x = np.empty(NCH)
    for k in range(NCH):
        v = inp[k]
        if math.isnan(v) or math.isinf(v):
            v = z[k]  # hold the last good value
            status = status | (1 << (ST_INVALID + k))
        elif v < c[F_LO + k]:
            v = c[F_LO + k]
            status = status | (1 << (ST_RANGE + k))
        elif v > c[F_HI + k]:
            v = c[F_HI + k]
            status = status | (1 << (ST_RANGE + k))
        z[k] = v
        x[k] = v
    if c[F_SCHED] != 0.0 and (x[0] < c[F_SLO] or x[0] > c[F_SHI]):
        status = status | (1 << ST_SCHEDULE)
    y = np.zeros(int(c[F_NY]))
    r = np.zeros(int(c[F_NR]))
    u = np.zeros(int(c[F_NU]))
    for k in range(NMEAS):
        j = int(c[F_YMAP + k])
        if j >= 0:
            y[j] = x[k]
    for k in range(2):
        j = int(c[F_RMAP + k])
        if j >= 0:
            r[j] = x[NMEAS + k]
    nz = int(c[F_NZ])
    kernel(t, z[NCH : NCH + nz], y, r, c[int(c[F_INNER]) :], u)
    fault = False
    for k in range(2):
        j = int(c[F_UMAP + k])
        v = u[j] if j >= 0 else 0.0
        if math.isnan(v) or math.isinf(v):
            fault = True
        out[k] = v
    if fault:
        status = status | (1 << ST_FAULT)
        o = int(c[F_Z0])
        for i in range(nz):
            z[NCH + i] = c[o + NCH + i]  # restart the controller
        out[0] = 0.0
        out[1] = 0.0
    for k in range(2):
        lim = c[F_LIM + k]
        if out[k] > lim:
            out[k] = lim
            status = status | (1 << (ST_LIMIT_W + k))
        elif out[k] < -lim:
            out[k] = -lim
            status = status | (1 << (ST_LIMIT_W + k))
    return status


def pack_constants(
    *,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    torque_limits: tuple[float, float],
    schedule: tuple[float, float] | None,
    state_names: tuple[str, ...],
    reference_names: tuple[str, ...],
    input_names: tuple[str, ...],
    controller_constants: NDArray[np.float64],
    controller_state: NDArray[np.float64],
    hold: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The firmware step's constants and initial state (layout: module docstring).

    ``state_names``/``input_names`` are the plant's the controller was bound to;
    ``hold`` the initial "last good" value of each channel."""
    h = np.zeros(HEADER)
    h[F_LO : F_LO + NCH] = lower
    h[F_HI : F_HI + NCH] = upper
    h[F_LIM : F_LIM + 2] = torque_limits
    if schedule is not None:
        h[F_SCHED] = 1.0
        h[F_SLO], h[F_SHI] = schedule
    h[F_NY] = len(state_names)
    h[F_NR] = len(reference_names)
    h[F_NU] = len(input_names)
    h[F_NZ] = controller_state.size
    for k, n in enumerate(MEASUREMENTS):
        h[F_YMAP + k] = state_names.index(n) if n in state_names else -1
    for k, n in enumerate(COMMANDS):
        h[F_RMAP + k] = reference_names.index(n) if n in reference_names else -1
    for k, n in enumerate(OUTPUTS):
        h[F_UMAP + k] = input_names.index(n) if n in input_names else -1
    z0 = np.concatenate([np.asarray(hold, float), controller_state])
    h[F_Z0] = HEADER
    h[F_INNER] = HEADER + z0.size
    c = np.concatenate([h, z0, controller_constants]).astype(float)
    return np.ascontiguousarray(c), np.ascontiguousarray(z0.copy())


def status_names(status: int) -> list[str]:
    """The names of the bits set in ``status``."""
    return [n for n, b in STATUS_BITS.items() if int(status) >> b & 1]


# ------------------------------------------------------------------ in the simulator

_V = types.float64[::1]
_SIG = types.void(types.float64, _V, _V, _V, _V, _V)

# Engine adapter: the state of a firmware controller in the simulator starts with a record
# of the last sample (inputs, torques, status), so that result files show what the
# firmware saw and did; its constants start with where the channels are in the engine's
# measurement, reference and command vectors.
RECORD: tuple[str, ...] = (*(f"{n}_in" for n in CHANNELS), "Gamma_w_out", "Gamma_t_out", "status")
NREC = len(RECORD)
A_Y = 0  # NMEAS: index of each measurement in the engine's y (-1: none)
A_R = A_Y + NMEAS  # 2: index of Omega_c, psi_c in the engine's r (-1: none)
A_U = A_R + 2  # 2: index of Gamma_w, Gamma_t in the engine's u (-1: none)
A_NU = A_U + 2
A_HEADER = A_NU + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def adapter_inputs(z, y, r, c):  # pragma: no cover - compiled
    """Gather the firmware's inputs from the engine's vectors into the record."""
    for k in range(NMEAS):
        j = int(c[A_Y + k])
        z[k] = y[j] if j >= 0 else 0.0
    for k in range(2):
        j = int(c[A_R + k])
        z[NMEAS + k] = r[j] if j >= 0 else 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def adapter_outputs(z, u, c):  # pragma: no cover - compiled
    for j in range(u.size):
        u[j] = 0.0
    for k in range(2):
        j = int(c[A_U + k])
        if j >= 0:
            u[j] = z[NCH + k]


def adapter_constants(
    state_names: tuple[str, ...], reference_names: tuple[str, ...], input_names: tuple[str, ...]
) -> NDArray[np.float64]:
    """The adapter's header for an engine plant and reference list."""
    a = np.full(A_HEADER, -1.0)
    for k, n in enumerate(MEASUREMENTS):
        a[A_Y + k] = state_names.index(n) if n in state_names else -1
    for k, n in enumerate(COMMANDS):
        a[A_R + k] = reference_names.index(n) if n in reference_names else -1
    for k, n in enumerate(OUTPUTS):
        a[A_U + k] = input_names.index(n) if n in input_names else -1
    a[A_NU] = len(input_names)
    return a


def python_firmware_step(kernel: Any) -> Any:
    """A controller step for the engine that runs :func:`firmware_step` around
    ``kernel`` (a step with the engine's signature), compiled by numba.

    Its state is ``[record (NREC), firmware state]``; its constants
    ``[adapter header, firmware constants]``."""

    @nb.cfunc(_SIG)
    def step(t, z, y, r, c, u):  # pragma: no cover - compiled
        adapter_inputs(z, y, r, c)
        st = firmware_step(t, z[:NCH], z[NCH : NCH + 2], z[NREC:], c[A_HEADER:], kernel)
        z[NCH + 2] = st
        adapter_outputs(z, u, c)

    return step


@nb.njit(cache=False, nogil=True, error_model="numpy")
def replay(kernel, times, inputs, c, z, out):  # pragma: no cover - compiled
    """Run :func:`firmware_step` over a table of inputs (rows of CHANNELS at ``times``),
    from state ``z``; writes rows of Gamma_w, Gamma_t, status into ``out``."""
    tq = np.empty(2)
    for k in range(times.size):
        st = firmware_step(times[k], inputs[k], tq, z, c, kernel)
        out[k, 0] = tq[0]
        out[k, 1] = tq[1]
        out[k, 2] = st
