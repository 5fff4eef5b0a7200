"""The firmware's step around a riding controller: sensor checks, torque limits, status.

:func:`firmware_step` is what a microcontroller runs once per sample. It takes the ten
input channels of :data:`CHANNELS` (eight measurements, two commands), replaces a
non-finite value by the channel's last good one and clamps a finite value outside the
channel's valid range, sets a status bit for each, places the measurements where the
controller's step reads them, calls that step (the compiled controller of
:mod:`unicyclist.sim` or :mod:`unicyclist.design`, unchanged), and limits the two motor
torques to the motors' ratings. A non-finite torque (which a sound controller never
gives) is replaced by zero and the controller restarts from its initial state. The
torques are therefore always finite and within the limits, and the state finite.

It is a numba function over flat arrays, like the controllers, so the same definition
runs in the simulator (:func:`python_firmware_step`) and is translated into the C
firmware (:mod:`unicyclist.export.generate`).

The time argument is checked too: a time that is not finite or lies outside its valid
range is replaced by the last time plus one sample period (status bit ``invalid_time``),
so that a controller never sees a bad clock. After the controller's step its torques and
its whole state are checked: anything not finite zeroes the torques and restarts it.

Layout of the constants ``c`` (see :func:`pack_constants`): the header :data:`CONSTANTS`,
the initial state, then the controller's own constants. The state ``z`` is :data:`STATE`
(the last good value of each channel, the last time) followed by the controller's state.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numba import types
from numpy.typing import NDArray

from unicyclist.layout import Field, Layout

__all__ = [
    "ADAPTER",
    "CHANNELS",
    "COMMANDS",
    "CONSTANTS",
    "MEASUREMENTS",
    "NCH",
    "RECORD_LAYOUT",
    "STATE",
    "STATUS_BITS",
    "firmware_step",
    "pack_constants",
    "python_firmware_step",
    "status_names",
]

MEASUREMENTS: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
)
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
ST_FAULT = 23  # the controller gave a non-finite torque or state: zero torque, restarted
ST_TIME = 24  # the time not finite or outside its range: the last one plus T was used
STATUS_BITS: dict[str, int] = {
    **{f"invalid_{n}": ST_INVALID + k for k, n in enumerate(CHANNELS)},
    **{f"range_{n}": ST_RANGE + k for k, n in enumerate(CHANNELS)},
    "outside_schedule": ST_SCHEDULE,
    "limit_Gamma_w": ST_LIMIT_W,
    "limit_Gamma_t": ST_LIMIT_T,
    "controller_fault": ST_FAULT,
    "invalid_time": ST_TIME,
}
"""Name of each status bit and its position."""

CONSTANTS = Layout(
    "firmware_constants",
    [
        Field("LO", NCH, doc="lower bound of each input channel (CHANNELS order)"),
        Field("HI", NCH, doc="upper bound of each input channel"),
        Field("LIM", 2, unit="N m", doc="torque limits of Gamma_w, Gamma_t (motor)"),
        Field("SCHED", unit="-", doc="1: the controller is scheduled on the wheel speed"),
        Field("SLO", unit="rad/s", doc="lower end of the schedule"),
        Field("SHI", unit="rad/s", doc="upper end of the schedule"),
        Field("NY", unit="-", doc="size of the controller's measurement vector y"),
        Field("NR", unit="-", doc="size of its reference vector r"),
        Field("NU", unit="-", doc="size of its command vector u"),
        Field("NZ", unit="-", doc="size of its state"),
        Field("YMAP", NMEAS, unit="-", doc="where each measurement goes in y (-1: not read)"),
        Field("RMAP", 2, unit="-", doc="where Omega_c and psi_c go in r (-1: not read)"),
        Field("UMAP", 2, unit="-", doc="where Gamma_w and Gamma_t are in u (-1: not driven)"),
        Field("T", unit="s", doc="sample period: a bad time is replaced by the last one plus T"),
        Field("TLO", unit="s", doc="smallest valid time"),
        Field("THI", unit="s", doc="largest valid time"),
        Field("Z0", unit="-", doc="offset of the initial state (STATE, then the controller's)"),
        Field("INNER", unit="-", doc="offset of the controller's constants"),
    ],
)
"""Header of the firmware step's constants; then the initial state, then the
controller's own constants."""
F_LO = CONSTANTS.at("LO")
F_HI = CONSTANTS.at("HI")
F_LIM = CONSTANTS.at("LIM")
F_SCHED = CONSTANTS.at("SCHED")
F_SLO = CONSTANTS.at("SLO")
F_SHI = CONSTANTS.at("SHI")
F_NY = CONSTANTS.at("NY")
F_NR = CONSTANTS.at("NR")
F_NU = CONSTANTS.at("NU")
F_NZ = CONSTANTS.at("NZ")
F_YMAP = CONSTANTS.at("YMAP")
F_RMAP = CONSTANTS.at("RMAP")
F_UMAP = CONSTANTS.at("UMAP")
F_T = CONSTANTS.at("T")
F_TLO = CONSTANTS.at("TLO")
F_THI = CONSTANTS.at("THI")
F_Z0 = CONSTANTS.at("Z0")
F_INNER = CONSTANTS.at("INNER")
HEADER = CONSTANTS.size

STATE = Layout(
    "firmware_state",
    [
        *(Field(f"{n}_last", doc=f"last good value of {n}") for n in CHANNELS),
        Field("time_last", unit="s", doc="the time the last sample was run at"),
    ],
)
"""Leading entries of the firmware's state; the controller's state follows."""
S_LAST = STATE.at(f"{CHANNELS[0]}_last")
S_TIME = STATE.at("time_last")
S_INNER = STATE.size
assert S_LAST == 0 and S_TIME == NCH

DEFAULT_TIME_RANGE = (0.0, 1.0e7)
"""Valid range of the time argument, s (0 to about 116 days since ``uc_init``)."""


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _read_inputs(inp, z, c, x):  # pragma: no cover - compiled
    """The channels into ``x``: a non-finite value replaced by the channel's last good
    one, a finite one outside its range clamped; returns their status bits."""
    status = 0
    for k in range(NCH):
        v = inp[k]
        if math.isnan(v) or math.isinf(v):
            v = z[S_LAST + k]  # hold the last good value
            status = status | (1 << (ST_INVALID + k))
        elif v < c[F_LO + k]:
            v = c[F_LO + k]
            status = status | (1 << (ST_RANGE + k))
        elif v > c[F_HI + k]:
            v = c[F_HI + k]
            status = status | (1 << (ST_RANGE + k))
        z[S_LAST + k] = v
        x[k] = v
    return status


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _read_time(t, z, c):  # pragma: no cover - compiled
    """The time this sample runs at into ``z[S_TIME]``: ``t``, or, when ``t`` is not
    finite or outside its valid range, the last one plus a sample period; returns the
    status bit."""
    if t >= c[F_TLO] and t <= c[F_THI]:  # false for NaN
        z[S_TIME] = t
        return 0
    z[S_TIME] = z[S_TIME] + c[F_T]
    return 1 << ST_TIME


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _faulted(z, nz, u, c, out):  # pragma: no cover - compiled
    """The torques from ``u`` into ``out``; True when one of them or the controller's
    state is not finite."""
    fault = False
    for k in range(2):
        j = int(c[F_UMAP + k])
        v = u[j] if j >= 0 else 0.0
        if math.isnan(v) or math.isinf(v):
            fault = True
        out[k] = v
    for i in range(nz):
        v = z[S_INNER + i]
        if math.isnan(v) or math.isinf(v):
            fault = True
    return fault


@nb.njit(cache=True, nogil=True, error_model="numpy")
def firmware_step(t, inp, out, z, c, kernel):  # pragma: no cover - compiled
    """One sample: inputs ``inp`` (CHANNELS order) at time ``t``, torques into ``out``
    (Gamma_w, Gamma_t); returns the status bits. ``kernel`` is the controller's step."""
    x = np.empty(NCH)
    status = _read_inputs(inp, z, c, x)
    status = status | _read_time(t, z, c)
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
    tk = z[S_TIME]
    kernel(tk, z[S_INNER : S_INNER + nz], y, r, c[int(c[F_INNER]) :], u)
    if _faulted(z, nz, u, c, out):
        status = status | (1 << ST_FAULT)
        o = int(c[F_Z0])
        for i in range(nz):
            z[S_INNER + i] = c[o + S_INNER + i]  # restart the controller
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


def _positions(wanted: tuple[str, ...], names: tuple[str, ...]) -> list[int]:
    """Where each of ``wanted`` is in ``names`` (-1: absent)."""
    return [names.index(n) if n in names else -1 for n in wanted]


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
    sample_period: float,
    time_range: tuple[float, float] = DEFAULT_TIME_RANGE,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The firmware step's constants and initial state (layouts :data:`CONSTANTS`,
    :data:`STATE`).

    ``state_names``/``input_names`` are the plant's the controller was bound to;
    ``hold`` the initial "last good" value of each channel; ``sample_period`` and
    ``time_range`` (s) what a bad time argument is replaced by and when it is bad."""
    h = CONSTANTS.pack(
        {
            "LO": lower,
            "HI": upper,
            "LIM": torque_limits,
            "SCHED": 0.0 if schedule is None else 1.0,
            "SLO": 0.0 if schedule is None else schedule[0],
            "SHI": 0.0 if schedule is None else schedule[1],
            "NY": len(state_names),
            "NR": len(reference_names),
            "NU": len(input_names),
            "NZ": controller_state.size,
            "YMAP": _positions(MEASUREMENTS, state_names),
            "RMAP": _positions(COMMANDS, reference_names),
            "UMAP": _positions(OUTPUTS, input_names),
            "T": sample_period,
            "TLO": time_range[0],
            "THI": time_range[1],
        }
    )
    # before the first sample the last time is one period before the earliest valid one
    head = STATE.pack(
        {
            **{f"{n}_last": v for n, v in zip(CHANNELS, hold, strict=True)},
            "time_last": time_range[0] - sample_period,
        }
    )
    z0 = np.concatenate([head, controller_state])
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
RECORD_LAYOUT = Layout(
    "firmware_record",
    [
        *(Field(f"{n}_in", doc=f"{n} as the firmware read it") for n in CHANNELS),
        Field("Gamma_w_out", unit="N m", doc="wheel motor torque it gave"),
        Field("Gamma_t_out", unit="N m", doc="turntable motor torque it gave"),
        Field("status", unit="-", doc="status bits it returned"),
    ],
)
"""The engine adapter's record of the last sample, ahead of the firmware's state."""
RECORD: tuple[str, ...] = RECORD_LAYOUT.names
NREC = RECORD_LAYOUT.size
R_IN = RECORD_LAYOUT.at(f"{CHANNELS[0]}_in")
R_OUT = RECORD_LAYOUT.at("Gamma_w_out")
R_STATUS = RECORD_LAYOUT.at("status")
assert R_IN == 0 and R_OUT == NCH
ADAPTER = Layout(
    "firmware_adapter",
    [
        Field("Y", NMEAS, unit="-", doc="index of each measurement in the engine's y (-1: none)"),
        Field("R", 2, unit="-", doc="index of Omega_c, psi_c in the engine's r (-1: none)"),
        Field("U", 2, unit="-", doc="index of Gamma_w, Gamma_t in the engine's u (-1: none)"),
        Field("NU", unit="-", doc="size of the engine's u"),
    ],
)
"""The engine adapter's header, ahead of the firmware's constants."""
A_Y = ADAPTER.at("Y")
A_R = ADAPTER.at("R")
A_U = ADAPTER.at("U")
A_NU = ADAPTER.at("NU")
A_HEADER = ADAPTER.size

LAYOUTS: tuple[Layout, ...] = (CONSTANTS, STATE, RECORD_LAYOUT, ADAPTER)
"""The firmware step's declared layouts."""


@nb.njit(cache=True, nogil=True, error_model="numpy")
def adapter_inputs(z, y, r, c):  # pragma: no cover - compiled
    """Gather the firmware's inputs from the engine's vectors into the record."""
    for k in range(NMEAS):
        j = int(c[A_Y + k])
        z[R_IN + k] = y[j] if j >= 0 else 0.0
    for k in range(2):
        j = int(c[A_R + k])
        z[R_IN + NMEAS + k] = r[j] if j >= 0 else 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def adapter_outputs(z, u, c):  # pragma: no cover - compiled
    for j in range(u.size):
        u[j] = 0.0
    for k in range(2):
        j = int(c[A_U + k])
        if j >= 0:
            u[j] = z[R_OUT + k]


def adapter_constants(
    state_names: tuple[str, ...], reference_names: tuple[str, ...], input_names: tuple[str, ...]
) -> NDArray[np.float64]:
    """The adapter's header for an engine plant and reference list."""
    return ADAPTER.pack(
        {
            "Y": _positions(MEASUREMENTS, state_names),
            "R": _positions(COMMANDS, reference_names),
            "U": _positions(OUTPUTS, input_names),
            "NU": len(input_names),
        }
    )


def python_firmware_step(kernel: Any) -> Any:
    """A controller step for the engine that runs :func:`firmware_step` around
    ``kernel`` (a step with the engine's signature), compiled by numba.

    Its state is ``[record (NREC), firmware state]``; its constants
    ``[adapter header, firmware constants]``."""

    @nb.cfunc(_SIG)
    def step(t, z, y, r, c, u):  # pragma: no cover - compiled
        adapter_inputs(z, y, r, c)
        st = firmware_step(
            t, z[R_IN : R_IN + NCH], z[R_OUT : R_OUT + 2], z[NREC:], c[A_HEADER:], kernel
        )
        z[R_STATUS] = st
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
