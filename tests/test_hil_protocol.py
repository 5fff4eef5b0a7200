"""The host side of the firmware's serial protocol (unicyclist.hil.protocol).

References: the CRC-16/CCITT-FALSE check value 0x29B1 for "123456789" is that of the
catalogue of parametrised CRC algorithms (reveng.sourceforge.io/crc-catalogue,
"CRC-16/IBM-3740", formerly CCITT-FALSE); the COBS examples are those of Cheshire and
Baker, "Consistent Overhead Byte Stuffing", IEEE/ACM Trans. Networking 7(2), 1999, and
the Wikipedia article's table of encodings.
"""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist.errors import ExportError
from unicyclist.hil import protocol as P


def test_crc_check_value():
    assert P.crc16(b"123456789") == 0x29B1
    assert P.crc16(b"") == 0xFFFF


@pytest.mark.parametrize(
    ("raw", "enc"),
    [
        (b"\x00", b"\x01\x01"),
        (b"\x00\x00", b"\x01\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
        (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
        (bytes(range(0, 255)), b"\x01\xff" + bytes(range(1, 255)) + b"\x01"),
    ],
)
def test_cobs_known_encodings(raw, enc):
    assert P.cobs_encode(raw) == enc
    assert P.cobs_decode(enc) == raw


@given(st.binary(max_size=600))
def test_cobs_round_trip_has_no_zero(data):
    enc = P.cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert P.cobs_decode(enc) == data


def test_cobs_rejects_truncation_and_zero():
    with pytest.raises(P.ProtocolError, match="past the end"):
        P.cobs_decode(b"\x05\x11\x22")
    with pytest.raises(P.ProtocolError, match="zero byte"):
        P.cobs_decode(b"\x03\x11\x00")


SENSOR = dict(zip(P.LAYOUTS["sensor"][1], [0.25 * k for k in range(10)], strict=True))


def test_sensor_frame_layout():
    raw = P.pack("sensor", 7, **SENSOR)
    assert raw[:6] == bytes([1, 1, 7, 0, 0, 0])
    assert len(raw) == 6 + 40 + 2
    assert struct.unpack("<H", raw[-2:])[0] == P.crc16(raw[:-2])
    f = P.decode(P.encode("sensor", 7, **SENSOR))
    assert f.type == "sensor" and f.seq == 7
    assert f.fields == pytest.approx(SENSOR)


finite32 = st.floats(width=32, allow_nan=False)


@settings(max_examples=60)
@given(
    seq=st.integers(0, 2**32 - 1),
    gw=finite32,
    gt=finite32,
    status=st.integers(0, 2**32 - 1),
    ticks=st.integers(0, 2**32 - 1),
    safety=st.integers(0, 2),
    reason=st.integers(0, 255),
)
def test_command_round_trip(seq, gw, gt, status, ticks, safety, reason):
    wire = P.encode(
        "command",
        seq,
        Gamma_w=gw,
        Gamma_t=gt,
        status=status,
        ticks=ticks,
        safety=safety,
        reason=reason,
    )
    assert wire.count(0) == 1 and wire.endswith(b"\x00")
    f = P.decode(wire)
    got = (f.seq, f["Gamma_w"], f["Gamma_t"], f["status"], f["ticks"], f["safety"], f["reason"])
    assert got == (seq, gw, gt, status, ticks, safety, reason)


@pytest.mark.parametrize("kind", sorted(P.TYPES))
def test_every_type_round_trips(kind):
    names = P.LAYOUTS[kind][1]
    values = {n: ("cut: host silent" if n == "text" else 1) for n in names}
    f = P.decode(P.encode(kind, 3, **values))
    assert f.type == kind and f.seq == 3 and f.fields == values


def test_crc_mismatch_and_bad_frames():
    raw = bytearray(P.pack("param_read", 1, index=2))
    raw[-3] ^= 0x40
    with pytest.raises(P.ProtocolError, match="CRC mismatch"):
        P.unpack(bytes(raw))
    with pytest.raises(P.ProtocolError, match="shorter"):
        P.unpack(b"\x01\x02\x03")
    body = bytes([2, 1, 0, 0, 0, 0])  # version 2
    with pytest.raises(P.ProtocolError, match="version 2"):
        P.unpack(body + struct.pack("<H", P.crc16(body)))
    body = bytes([1, 0x7F, 0, 0, 0, 0])
    with pytest.raises(P.ProtocolError, match="unknown message type"):
        P.unpack(body + struct.pack("<H", P.crc16(body)))
    body = bytes([1, 1, 0, 0, 0, 0, 1, 2, 3])  # a sensor frame with 3 payload bytes
    with pytest.raises(P.ProtocolError, match="payload of 3 bytes"):
        P.unpack(body + struct.pack("<H", P.crc16(body)))
    assert issubclass(P.ProtocolError, ExportError)


def test_pack_refuses_bad_messages():
    with pytest.raises(P.ProtocolError, match="expected one of"):
        P.pack("hello", 0)
    with pytest.raises(P.ProtocolError, match="fields"):
        P.pack("param_read", 0, index=1, value=2.0)
    with pytest.raises(P.ProtocolError, match="unsigned 32-bit"):
        P.pack("stop", -1)
    with pytest.raises(P.ProtocolError, match="param_read frame"):
        P.pack("param_read", 0, index=70000)


def test_reader_resynchronises_after_garbage():
    good = [P.encode("sensor", k, **SENSOR) for k in range(3)]
    r = P.FrameReader(synced=False)
    # a receiver switched on mid-frame: the partial frame is skipped, the rest decoded
    frames = r.feed(good[0][5:] + good[1] + b"\x13\x37garbage\x00" + good[2])
    assert [f.seq for f in frames] == [1, 2]
    assert r.malformed + r.crc_errors == 1


def test_reader_counts_crc_errors_and_truncation():
    r = P.FrameReader()
    bad = bytearray(
        P.encode("command", 5, Gamma_w=0.5, Gamma_t=-0.5, status=0, ticks=0, safety=0, reason=0)
    )
    bad[10] = bad[10] ^ 0x01 or 0x02  # flip a bit, never into a zero
    trunc = P.encode("sensor", 6, **SENSOR)[:20] + b"\x00"
    ok = P.encode("stop", 7)
    frames = r.feed(bytes(bad) + trunc + ok)
    assert [f.seq for f in frames] == [7]
    assert r.crc_errors + r.malformed == 2
    assert r.crc_errors >= 1


def test_reader_drops_overlong_runs():
    r = P.FrameReader()
    frames = r.feed(b"\x55" * 5000 + b"\x00" + P.encode("stop", 9))
    assert [f.seq for f in frames] == [9]
    assert r.malformed == 1


def test_reader_in_pieces():
    wire = b"".join(P.encode("param_value", k, index=k, value=k / 3) for k in range(5))
    r = P.FrameReader()
    got = []
    for i in range(0, len(wire), 3):
        got += r.feed(wire[i : i + 3])
    assert [f["index"] for f in got] == list(range(5))
    assert r.crc_errors == r.malformed == 0


@settings(max_examples=50)
@given(st.lists(st.integers(0, 255), min_size=1, max_size=8), st.integers(0, 47))
def test_single_byte_corruption_never_passes(flips, pos):
    """Any change of one byte of a sensor frame is caught (CRC-16 detects every burst
    of up to 16 bits)."""
    raw = bytearray(P.pack("sensor", 11, **SENSOR))
    pos = pos % len(raw)
    delta = flips[0] or 1
    raw[pos] ^= delta
    with pytest.raises(P.ProtocolError):
        P.unpack(bytes(raw))
