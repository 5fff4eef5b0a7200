"""Byte links to the firmware: a QEMU process, or a serial port; framed messages over them.

:class:`QemuLink` starts ``qemu-system-arm -machine mps2-an386`` on a built firmware,
with its first UART on a Unix socket (the link) and its second into a log file, and
stops it when closed. :class:`SerialLink` opens a serial port with pyserial (imported
only then). Both read with a timeout, always: nothing here waits without a bound.
:class:`Channel` puts frames of :mod:`unicyclist.hil.protocol` on a link and collects
what comes back, counting every anomaly.
"""

from __future__ import annotations

import os
import select
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unicyclist.errors import ExportError
from unicyclist.hil import protocol as P

__all__ = ["Channel", "QemuLink", "SerialLink", "qemu_available"]

QEMU = "qemu-system-arm"


def qemu_available() -> str | None:
    """Why QEMU cannot run here (None: ``qemu-system-arm`` is installed)."""
    if shutil.which(QEMU) is None:
        return f"{QEMU} is not installed (apt-get install qemu-system-arm)"
    return None


class QemuLink:
    """The firmware ``elf`` running under QEMU's mps2-an386; bytes over its UART0.

    Parameters
    ----------
    elf : path
        The program (``build/firmware-mps2_an386.elf``).
    icount : int, optional
        Run with ``-icount shift=icount`` (instruction counting: one instruction is
        2**icount ns of virtual time), for instruction counts. The virtual clock
        still follows real time while the core sleeps (``sleep=on``), so the
        firmware's deadline keeps its meaning.
    start_timeout : float
        Seconds to wait for QEMU to open its link.
    """

    def __init__(
        self, elf: str | Path, *, icount: int | None = None, start_timeout: float = 20.0
    ) -> None:
        why = qemu_available()
        if why is not None:
            raise ExportError(f"cannot run the firmware under QEMU: {why}")
        elf = Path(elf)
        if not elf.is_file():
            raise ExportError(f"no firmware program {str(elf)!r} (build it with make)")
        self._tmp = tempfile.TemporaryDirectory(prefix="unicyclist-qemu-")
        sock_path = os.path.join(self._tmp.name, "link.sock")
        self.log_path = Path(self._tmp.name) / "uart1.log"
        cmd = [
            QEMU,
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-display",
            "none",
            "-monitor",
            "none",
            "-nodefaults",
            "-kernel",
            str(elf),
            "-chardev",
            f"socket,id=link,path={sock_path},server=on,wait=on",
            "-serial",
            "chardev:link",
            "-serial",
            f"file:{self.log_path}",
        ]
        if icount is not None:
            cmd += ["-icount", f"shift={int(icount)},align=off,sleep=on"]
        self.command = cmd
        self._proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        deadline = time.monotonic() + start_timeout
        while True:
            if self._proc.poll() is not None:
                err = self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
                self.close()
                raise ExportError(f"QEMU exited at start ({self._proc.returncode}): {err.strip()}")
            try:
                self._sock.connect(sock_path)
                break
            except (FileNotFoundError, ConnectionRefusedError):
                if time.monotonic() > deadline:
                    self.close()
                    raise ExportError(f"QEMU opened no link within {start_timeout:g} s") from None
                time.sleep(0.02)
        self._sock.setblocking(False)

    def write(self, data: bytes) -> None:
        self._sock.setblocking(True)
        self._sock.settimeout(5.0)
        try:
            self._sock.sendall(data)
        except OSError as exc:
            raise ExportError(f"writing to the firmware under QEMU failed: {exc}") from None
        finally:
            self._sock.setblocking(False)

    def read(self, timeout: float) -> bytes:
        """What has arrived, waiting at most ``timeout`` seconds for the first byte
        (b"" when nothing came)."""
        r, _, _ = select.select([self._sock], [], [], max(timeout, 0.0))
        if not r:
            return b""
        try:
            data = self._sock.recv(4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise ExportError(f"reading from the firmware under QEMU failed: {exc}") from None
        if not data:
            raise ExportError("the firmware's link closed (QEMU stopped)")
        return data

    def log(self) -> str:
        """What the firmware wrote to its log UART."""
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def close(self) -> None:
        try:
            self._sock.close()
        finally:
            if self._proc.poll() is None:
                self._proc.terminate()
                try:
                    self._proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self._proc.kill()
                    self._proc.wait(timeout=5)
            if self._proc.stderr:
                self._proc.stderr.close()
            self._tmp.cleanup()

    def __enter__(self) -> QemuLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialLink:
    """A serial port (pyserial), for a real board."""

    def __init__(self, device: str, baudrate: int = 921600) -> None:
        try:
            import serial
        except ImportError:
            raise ExportError(
                "--port needs pyserial, which is not installed (pip install pyserial)"
            ) from None
        try:
            self._port = serial.Serial(device, baudrate=baudrate, timeout=0)
        except (OSError, ValueError, serial.SerialException) as exc:
            raise ExportError(f"cannot open the serial port {device!r}: {exc}") from None

    def write(self, data: bytes) -> None:
        self._port.write(data)

    def read(self, timeout: float) -> bytes:
        self._port.timeout = max(timeout, 0.0)
        first = self._port.read(1)
        if not first:
            return b""
        self._port.timeout = 0
        return bytes(first) + bytes(self._port.read(4096))

    def log(self) -> str:
        return ""

    def close(self) -> None:
        self._port.close()

    def __enter__(self) -> SerialLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Channel:
    """Frames over a link, with every anomaly the host sees counted."""

    link: Any
    reader: P.FrameReader = field(default_factory=P.FrameReader)
    logs: list[str] = field(default_factory=list)
    pending: list[P.Frame] = field(default_factory=list)
    nacks: list[P.Frame] = field(default_factory=list)
    timeouts: int = 0
    unexpected: int = 0
    sent: int = 0

    def send(self, kind: str, seq: int, **values: Any) -> None:
        self.link.write(P.encode(kind, seq, **values))
        self.sent += 1

    def send_raw(self, data: bytes) -> None:
        self.link.write(data)

    def _fill(self, timeout: float) -> bool:
        data = self.link.read(timeout)
        if not data:
            return False
        for f in self.reader.feed(data):
            if f.type == "log":
                self.logs.append(f["text"])
            self.pending.append(f)
        return True

    def expect(self, kind: str, seq: int | None = None, *, timeout: float = 2.0) -> P.Frame | None:
        """The next frame of ``kind`` (and ``seq``, if given); frames before it of other
        kinds are kept in :attr:`pending` (logs) or counted as unexpected. None, counted
        as a timeout, when none came within ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while True:
            while self.pending:
                f = self.pending.pop(0)
                if f.type == kind and (seq is None or f.seq == seq):
                    return f
                if f.type == "nack":
                    self.nacks.append(f)
                elif f.type != "log":
                    self.unexpected += 1
            left = end - time.monotonic()
            if left <= 0:
                self.timeouts += 1
                return None
            self._fill(left)

    def request(
        self, kind: str, seq: int, answer: str, *, timeout: float = 2.0, **values: Any
    ) -> P.Frame:
        """Send a request and wait for its answer (a nack is an error)."""
        n = len(self.nacks)
        self.send(kind, seq, **values)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            f = self.expect(answer, timeout=min(0.05, max(end - time.monotonic(), 0.0)))
            if f is not None:
                return f
            self.timeouts -= 1  # polling, not a missed answer
            if len(self.nacks) > n:
                reason = self.nacks[-1]["reason"]
                raise ExportError(f"the firmware refused {kind} (reason code {reason})")
        self.timeouts += 1
        raise ExportError(f"the firmware did not answer {kind} within {timeout:g} s")
