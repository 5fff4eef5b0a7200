"""A lock-step ride: the simulator is the plant, the firmware over a link the controller.

:func:`ride` runs a prepared :class:`unicyclist.sim.loop.Simulation` through the
simulator's own compiled loop (:func:`unicyclist.sim.loop.simulate`) with its
controller replaced by one whose step, at each sample ``k``, sends the sensor frame of
that sample (the eight measurements and two commands the firmware's ``uc_step`` reads,
as binary32) and waits for the firmware's command frame of the same ``seq``. The step
is a numba function calling back into Python through :mod:`ctypes`, exactly as the
in-process compiled firmware (``--controller c:DIR``) is called, so the two rides
differ only in where the C runs. Every wait has a timeout; a sample without an answer
gets zero torque and is counted, and after the first such sample the ride goes on
without the link (zero torque) so that it ends.

Faults can be injected per sample (``corrupt``: one byte of the frame changed;
``drop``: no frame sent; ``future``: a valid frame with a far-ahead ``seq`` sent
before the real one), to show that the firmware detects and counts them.
"""

from __future__ import annotations

import ctypes
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from numba import types

from unicyclist.errors import ExportError
from unicyclist.export import runtime
from unicyclist.hil import protocol as P

__all__ = ["FAULTS", "HilStats", "check_references", "ride"]

FAULTS = ("corrupt", "drop", "future")
FUTURE_JUMP = 100000
"""How far ahead the ``future`` fault's sequence number is."""

_PROTO = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p)
_SIG = types.void(
    types.float64,
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
)
EXTRA_STATES = ("safety", "reason")
"""Per-sample record beside the firmware's inputs and outputs: the command frame's
safety byte (0 ok, 1 holding, 2 cut, 3 no answer) and reason byte."""


@dataclass
class HilStats:
    """What the host saw over one ride."""

    samples: int = 0
    answered: int = 0
    safety: Counter[str] = field(default_factory=Counter)
    no_answer: int = 0
    injected: Counter[str] = field(default_factory=Counter)
    round_trip_s: list[float] = field(default_factory=list, repr=False)
    ticks: list[int] = field(default_factory=list, repr=False)
    first_no_answer: int | None = None
    error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        rt = np.asarray(self.round_trip_s) if self.round_trip_s else np.zeros(1)
        return {
            "samples": self.samples,
            "answered": self.answered,
            "commands": {k: int(v) for k, v in sorted(self.safety.items())},
            "no_answer": self.no_answer,
            "first_no_answer_sample": self.first_no_answer,
            "injected": {k: int(v) for k, v in sorted(self.injected.items())},
            "round_trip_ms": {"median": float(np.median(rt) * 1e3), "max": float(np.max(rt) * 1e3)},
        }


def _sensor_values(inp: np.ndarray) -> dict[str, float]:
    names = P.LAYOUTS["sensor"][1]
    return {n: float(np.float32(v)) for n, v in zip(names, inp, strict=True)}


class _Host:
    """The Python side of the HIL step (called from the compiled loop)."""

    def __init__(self, channel: Any, T: float, inject: dict[int, str], timeout: float) -> None:
        self.channel = channel
        self.T = T
        self.inject = inject
        self.timeout = timeout
        self.stats = HilStats()
        self.dead = False

    def __call__(self, zp: int, t: float, inp_p: int, out_p: int) -> None:
        out = np.ctypeslib.as_array((ctypes.c_double * 3).from_address(out_p))
        extra = np.ctypeslib.as_array((ctypes.c_double * 2).from_address(zp))
        out[:] = 0.0
        extra[:] = (3.0, 0.0)
        try:
            self._step(t, inp_p, out, extra)
        except BaseException as exc:  # no exception may cross into C
            self.dead = True
            if self.stats.error is None:
                self.stats.error = f"{type(exc).__name__}: {exc}"

    def _step(self, t: float, inp_p: int, out: np.ndarray, extra: np.ndarray) -> None:
        k = round(t / self.T)
        self.stats.samples += 1
        if self.dead:
            return
        inp = np.ctypeslib.as_array((ctypes.c_double * runtime.NCH).from_address(inp_p))
        values = _sensor_values(inp)
        fault = self.inject.get(k)
        t0 = time.perf_counter()
        if fault == "future":
            self.channel.send("sensor", (k + FUTURE_JUMP) & 0xFFFFFFFF, **values)
        if fault == "corrupt":
            wire = bytearray(P.encode("sensor", k, **values))
            i = len(wire) // 2
            wire[i] = (wire[i] ^ 0x5A) or 0x01  # never a zero: the frame stays one frame
            self.channel.send_raw(bytes(wire))
        elif fault != "drop":
            self.channel.send("sensor", k, **values)
        if fault:
            self.stats.injected[fault] += 1
        f = self.channel.expect("command", k, timeout=self.timeout)
        if f is None:
            self.stats.no_answer += 1
            if self.stats.first_no_answer is None:
                self.stats.first_no_answer = k
            self.dead = True  # the rest of the ride without the link: zero torque
            return
        self.stats.round_trip_s.append(time.perf_counter() - t0)
        self.stats.answered += 1
        self.stats.safety[P.SAFETY.get(f["safety"], str(f["safety"]))] += 1
        if f["safety"] == 0:
            self.stats.ticks.append(int(f["ticks"]))
        out[0], out[1], out[2] = f["Gamma_w"], f["Gamma_t"], float(f["status"])
        extra[:] = (float(f["safety"]), float(f["reason"]))


def _hil_step(fn: Any) -> Any:
    nch, nrec = runtime.NCH, runtime.NREC

    @nb.cfunc(_SIG)
    def step(t, z, y, r, c, u):  # pragma: no cover - compiled
        runtime.adapter_inputs(z, y, r, c)
        fn(z[nrec:].ctypes, t, z[:nch].ctypes, z[nch:nrec].ctypes)
        runtime.adapter_outputs(z, u, c)

    return step


def check_references(sim: Any) -> tuple[str, ...]:
    """The references of ``sim``, which must include the firmware's two commands."""
    refs = tuple(sim.controller.reference_names)
    missing = [n for n in runtime.COMMANDS if n not in refs]
    if missing:
        raise ExportError(
            f"the scenario gives no {', '.join(missing)} reference, which the firmware "
            "reads; pick a scenario that rides the nonlinear plant with both loops"
        )
    return refs


def _bound(sim: Any, host: _Host) -> tuple[Any, Any]:
    from unicyclist.controllers.interface import BoundController

    refs = check_references(sim)
    callback = _PROTO(host)
    address = ctypes.cast(callback, ctypes.c_void_p).value
    if address is None:  # pragma: no cover - ctypes always gives a callback an address
        raise ExportError("ctypes gave the HIL callback no address")
    fn = _PROTO(address)
    a = runtime.adapter_constants(sim.plant.state_names, refs, sim.plant.input_names)
    bound = BoundController(
        name="hil",
        step=_hil_step(fn),
        constants=a,
        initial_state=np.zeros(runtime.NREC + len(EXTRA_STATES)),
        state_names=runtime.RECORD + EXTRA_STATES,
        reference_names=refs,
        description={"name": "hil", "type": "firmware over a serial link (lock step)"},
    )
    return bound, callback  # the callback must outlive the ride


def ride(
    sim: Any,
    channel: Any,
    *,
    inject: dict[int, str] | None = None,
    deadline_ms: int | None = None,
    reply_timeout: float = 2.0,
) -> tuple[Any, dict[str, Any]]:
    """Ride ``sim`` with the firmware on ``channel`` as its controller, in lock step.

    Parameters
    ----------
    sim : unicyclist.sim.loop.Simulation
        A scenario on a nonlinear plant that gives the ``Omega_c`` and ``psi_c``
        references (its controller is replaced).
    channel : unicyclist.hil.link.Channel
        Frames to and from the firmware.
    inject : dict, optional
        Sample index -> fault (:data:`FAULTS`).
    deadline_ms : int, optional
        Set the firmware's deadline parameter first (ms without a frame before it holds).
    reply_timeout : float
        Seconds the host waits for each command frame (raised to cover the deadline).

    Returns
    -------
    (SimulationResult, dict)
        The run, and the frame statistics: the host's, the firmware's telemetry, its
        log lines.
    """
    from unicyclist.sim.loop import simulate

    inject = dict(inject or {})
    for k, f in inject.items():
        if f not in FAULTS:
            raise ExportError(f"fault {f!r} at sample {k}: expected one of {', '.join(FAULTS)}")
    fw_deadline = deadline_ms
    if deadline_ms is not None:
        channel.request("param_write", 0, "param_value", index=3, value=float(deadline_ms))
    else:
        fw_deadline = int(channel.request("param_read", 0, "param_value", index=3)["value"])
    timeout = max(reply_timeout, 3.0 * (fw_deadline or 0) / 1e3 + 0.5)
    T = float(sim.settings.sample_period)
    fw_T = channel.request("param_read", 0, "param_value", index=1)["value"]
    if not math.isclose(fw_T, T, rel_tol=1e-6):
        raise ExportError(
            f"the firmware's sample period {fw_T:g} s differs from the simulation's {T:g} s"
        )
    host = _Host(channel, T, inject, timeout)
    bound, _callback = _bound(sim, host)
    channel.request("mode", 0, "telemetry", mode=1)
    result = simulate(sim.with_(controller=bound))
    if host.stats.error is not None:
        raise ExportError(f"the HIL host step failed: {host.stats.error}")
    try:
        telemetry = channel.request("telemetry_request", 0, "telemetry").fields
    except ExportError as exc:
        telemetry = {"error": str(exc)}
    channel.send("mode", 0, mode=0)
    reader = channel.reader
    stats = {
        "host": host.stats.to_dict(),
        "host_link": {
            "crc_errors": reader.crc_errors,
            "malformed": reader.malformed,
            "timeouts": channel.timeouts,
            "unexpected": channel.unexpected,
            "frames_sent": channel.sent,
        },
        "firmware": telemetry,
        "firmware_log": list(channel.logs),
        "deadline_ms": fw_deadline,
        "reply_timeout_s": timeout,
    }
    if host.stats.ticks:
        tk = np.asarray(host.stats.ticks)
        stats["step_ticks"] = {"median": float(np.median(tk)), "max": int(tk.max())}
    return result, stats
