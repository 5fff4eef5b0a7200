"""The framed serial protocol between a host and the firmware (version 1).

Every message is one *frame*::

    version (u8) | type (u8) | seq (u32 LE) | payload | crc (u16 LE)

``crc`` is CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection,
no final XOR; check value 0x29B1 for ``b"123456789"``) over everything before it. The
frame is COBS-encoded (consistent overhead byte stuffing: no zero byte inside) and
followed by one 0x00 delimiter, so a receiver that starts in the middle of a stream, or
after garbage, resynchronises at the next zero byte. All numbers are little-endian;
reals are IEEE 754 binary32 (the Cortex-M4F's FPU type).

``seq`` numbers the samples: the host sends the sensor frame of sample ``k`` with
``seq = k`` and the firmware answers with the command frame of the same ``seq``. A gap
in the sequence is a dropped frame; a ``seq`` more than the hold limit ahead of the
last accepted one is a frame *from the future* and is refused; an older one is stale.

The message types (:data:`TYPES`, payloads in :data:`LAYOUTS`) are listed in
``docs/firmware.md``; the C side is ``uc_protocol.h``/``uc_protocol.c`` of the
Cortex-M4F export (:mod:`unicyclist.export.cortex_m4`), which implements exactly this.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any

from unicyclist.errors import ExportError

__all__ = [
    "CUT_REASONS",
    "LAYOUTS",
    "MAX_FRAME",
    "PARAMETERS",
    "SAFETY",
    "TYPES",
    "VERSION",
    "Frame",
    "FrameReader",
    "ProtocolError",
    "cobs_decode",
    "cobs_encode",
    "crc16",
    "decode",
    "encode",
    "pack",
    "unpack",
]

VERSION = 1
"""Protocol version: the first byte of every frame."""

MAX_FRAME = 96
"""Longest frame before COBS, bytes (header, payload and CRC); longer input is garbage."""

HEADER = struct.Struct("<BBI")
CRC = struct.Struct("<H")

TYPES: dict[str, int] = {
    "sensor": 0x01,  # host -> firmware: the measurements and commands of sample seq
    "command": 0x02,  # firmware -> host: the motor torques for sample seq
    "telemetry": 0x03,  # firmware -> host: counters (answer to telemetry_request)
    "param_read": 0x04,  # host -> firmware: read parameter index
    "param_value": 0x05,  # firmware -> host: a parameter's value (read or write answer)
    "param_write": 0x06,  # host -> firmware: write parameter index
    "mode": 0x07,  # host -> firmware: 0 idle (motors off), 1 run from sample seq
    "stop": 0x08,  # host -> firmware: cut the motors now
    "log": 0x09,  # firmware -> host: a line of text (why the motors were cut, ...)
    "telemetry_request": 0x0A,  # host -> firmware: send telemetry
    "nack": 0x0B,  # firmware -> host: a request refused (type, reason code)
}
"""Message type codes."""
NAMES = {v: k for k, v in TYPES.items()}

LAYOUTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "sensor": (
        "<10f",
        (
            "Omega",
            "theta_dot",
            "theta",
            "phi_dot",
            "phi",
            "psi_dot",
            "psi",
            "eta_dot",
            "Omega_c",
            "psi_c",
        ),
    ),
    "command": ("<2fIIBB", ("Gamma_w", "Gamma_t", "status", "ticks", "safety", "reason")),
    "telemetry": (
        "<11I",
        (
            "received",
            "accepted",
            "crc_errors",
            "malformed",
            "dropped",
            "future",
            "stale",
            "missed",
            "held",
            "cuts",
            "last_status",
        ),
    ),
    "param_read": ("<H", ("index",)),
    "param_value": ("<Hf", ("index", "value")),
    "param_write": ("<Hf", ("index", "value")),
    "mode": ("<B", ("mode",)),
    "stop": ("<", ()),
    "log": ("", ("text",)),
    "telemetry_request": ("<", ()),
    "nack": ("<BB", ("type", "reason")),
}
"""struct format and field names of each payload (``log``: UTF-8 text, up to 80 bytes)."""

SAFETY: dict[int, str] = {0: "ok", 1: "holding", 2: "cut"}
"""The command frame's ``safety`` byte: the torques are fresh, the last safe ones held,
or zero because the motors are cut."""

CUT_REASONS: dict[int, str] = {
    0: "none",
    1: "no sensor frame by the deadline (host silent or frame dropped)",
    2: "corrupted frame (CRC or framing error)",
    3: "frame from the future (sequence jump beyond the hold limit)",
    4: "stop commanded",
    5: "idle (mode 0)",
    6: "stale frame (sequence number not newer)",
}
"""The command frame's ``reason`` byte: why the command is held or the motors are cut."""

PARAMETERS: dict[int, tuple[str, bool]] = {
    0: ("protocol_version", False),
    1: ("sample_period_s", False),
    2: ("hold_samples", True),
    3: ("deadline_ms", True),
    4: ("torque_scale", True),
    5: ("wheel_torque_limit_Nm", False),
    6: ("turntable_torque_limit_Nm", False),
}
"""The firmware's parameters: index -> (name, writable). The controller's gains are
``const`` tables in flash: retune by exporting again, not over the link."""


class ProtocolError(ExportError):
    """A frame that is not one: bad COBS, bad CRC, wrong version, unknown type, bad size."""


# ------------------------------------------------------------------ CRC and COBS


def _crc_table() -> tuple[int, ...]:
    table = []
    for b in range(256):
        c = b << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) if c & 0x8000 else (c << 1)
        table.append(c & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``crc16(b"123456789") == 0x29B1``)."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _TABLE[((crc >> 8) ^ b) & 0xFF]
    return crc


def cobs_encode(data: bytes) -> bytes:
    """COBS encoding of ``data``: the same bytes with no zero among them (one more byte
    per 254 and one at the start)."""
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of :func:`cobs_encode` (without the delimiter).

    Raises
    ------
    ProtocolError
        A zero byte inside, or a code byte pointing past the end.
    """
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError("COBS: a zero byte inside a frame")
        end = i + code
        if end > n:
            raise ProtocolError("COBS: a code byte points past the end (truncated frame)")
        block = data[i + 1 : end]
        if 0 in block:
            raise ProtocolError("COBS: a zero byte inside a frame")
        out += block
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


# ------------------------------------------------------------------ frames


@dataclass(frozen=True)
class Frame:
    """One decoded message."""

    type: str
    seq: int
    fields: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        return self.fields[name]


def pack(kind: str, seq: int, /, **values: Any) -> bytes:
    """The frame of one message, before COBS: header, payload and CRC.

    Raises
    ------
    ProtocolError
        An unknown type, a missing or extra field, a sequence number out of range.
    """
    if kind not in TYPES:
        raise ProtocolError(f"message type {kind!r}: expected one of {', '.join(TYPES)}")
    if not 0 <= int(seq) <= 0xFFFFFFFF:
        raise ProtocolError(f"seq = {seq!r} must be an unsigned 32-bit integer")
    fmt, names = LAYOUTS[kind]
    if set(values) != set(names):
        raise ProtocolError(f"{kind} frame: fields {sorted(values)} given, expected {list(names)}")
    if kind == "log":
        payload = str(values["text"]).encode("utf-8")[:80]
    else:
        try:
            payload = struct.pack(fmt, *(values[n] for n in names))
        except struct.error as exc:
            raise ProtocolError(f"{kind} frame: {exc}") from None
    body = HEADER.pack(VERSION, TYPES[kind], int(seq)) + payload
    return body + CRC.pack(crc16(body))


def unpack(raw: bytes) -> Frame:
    """Inverse of :func:`pack`.

    Raises
    ------
    ProtocolError
        Too short or long, CRC mismatch, another version, an unknown type, a payload of
        the wrong size.
    """
    if len(raw) < HEADER.size + CRC.size:
        raise ProtocolError(f"frame of {len(raw)} bytes is shorter than the 8-byte minimum")
    if len(raw) > MAX_FRAME:
        raise ProtocolError(f"frame of {len(raw)} bytes is longer than {MAX_FRAME}")
    body, (crc,) = raw[:-2], CRC.unpack(raw[-2:])
    if crc16(body) != crc:
        raise ProtocolError(f"CRC mismatch: frame says {crc:#06x}, data gives {crc16(body):#06x}")
    version, code, seq = HEADER.unpack(body[: HEADER.size])
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, expected {VERSION}")
    if code not in NAMES:
        raise ProtocolError(f"unknown message type {code:#04x}")
    name = NAMES[code]
    fmt, names = LAYOUTS[name]
    payload = body[HEADER.size :]
    if name == "log":
        return Frame(name, seq, {"text": payload.decode("utf-8", errors="replace")})
    if len(payload) != struct.calcsize(fmt):
        raise ProtocolError(
            f"{name} frame: payload of {len(payload)} bytes, expected {struct.calcsize(fmt)}"
        )
    return Frame(name, seq, dict(zip(names, struct.unpack(fmt, payload), strict=True)))


def encode(kind: str, seq: int, /, **values: Any) -> bytes:
    """One message as it goes on the wire: COBS of :func:`pack`, then 0x00."""
    return cobs_encode(pack(kind, seq, **values)) + b"\x00"


def decode(wire: bytes) -> Frame:
    """One message from the wire (with or without its trailing 0x00)."""
    if wire.endswith(b"\x00"):
        wire = wire[:-1]
    return unpack(cobs_decode(wire))


@dataclass
class FrameReader:
    """Splits a byte stream into frames at 0x00 and decodes them, counting what fails.

    Feed it bytes as they arrive (:meth:`feed`); it returns the frames completed. Bytes
    before the first delimiter it has seen are skipped unless ``synced`` (a receiver that
    started mid-frame cannot trust them); a run of bytes longer than any frame is
    dropped, and the reader waits for the next delimiter.
    """

    synced: bool = True
    crc_errors: int = 0
    malformed: int = 0
    frames: int = 0
    _buf: bytearray = field(default_factory=bytearray, repr=False)
    _overflow: bool = field(default=False, repr=False)
    errors: list[str] = field(default_factory=list, repr=False)

    def feed(self, data: bytes) -> list[Frame]:
        out: list[Frame] = []
        limit = MAX_FRAME + MAX_FRAME // 254 + 2
        for b in data:
            if b != 0:
                if len(self._buf) >= limit:
                    self._overflow = True
                else:
                    self._buf.append(b)
                continue
            raw, over = bytes(self._buf), self._overflow
            self._buf.clear()
            self._overflow = False
            if not self.synced:
                self.synced = True
                continue
            if not raw and not over:
                continue  # an empty frame: a delimiter sent to resynchronise
            if over:
                self._fail("malformed", "a run of bytes longer than any frame")
                continue
            try:
                frame = decode(raw)
            except ProtocolError as exc:
                self._fail("crc_errors" if "CRC" in str(exc) else "malformed", str(exc))
                continue
            self.frames += 1
            out.append(frame)
        return out

    def _fail(self, counter: str, why: str) -> None:
        setattr(self, counter, getattr(self, counter) + 1)
        if len(self.errors) < 100:
            self.errors.append(why)
