"""Sensor logs of a robot: reading, checking and describing them.

A log is a CSV file with a ``time`` column (s), the two applied motor torques
``Gamma_w`` and ``Gamma_t`` (N m, motor side, held over each sample period) and any
subset of the sensor columns ``<state>_meas`` of
:data:`unicyclist.states.MEASURED_STATES` (SI units: rad, rad/s). Other columns (the true
states of a simulated log, for instance) are ignored, but a header name that looks meant
for the reader and is not one of its columns (``theta_mes``, ``Gamma_W``, an unknown
``*_meas``) is refused with the nearest name, as are empty and duplicated names.
``unicyclist simulate --out`` writes such files. Only a regular file is read (a FIFO or
a device could block or never end), and only one of a size the memory allows; a value
that is not a number is refused naming its column and row; a resampling grid is sized
against the memory rule of :mod:`unicyclist.memory` before it is allocated.

Nothing is dropped or repaired silently: a missing column, time that does not increase
or is unevenly sampled, non-finite values, angles that look like degrees and torques
beyond the motors' limits are each reported in one line naming the column, the row and
the value. Uneven time is resampled and rows with missing values dropped only when asked.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from unicyclist import states as st
from unicyclist.errors import UnicyclistError
from unicyclist.memory import format_bytes, memory_budget

__all__ = ["TORQUES", "Log", "LogError", "read_log"]

TORQUES: tuple[str, ...] = ("Gamma_w", "Gamma_t")
"""The logged motor torques, in the plant's input order."""

_EVEN_RTOL = 1e-3  # relative spread of the time step still read as even sampling
_TILT_LIMIT = 0.8  # rad (46 deg): beyond the fall limit, so pitch or roll in degrees
_BYTES_PER_TEXT_BYTE = 16  # memory reading a CSV takes per byte of text (strings, frames)
_GRID_COPIES = 4  # arrays of a resampled grid's size alive at once (grid, output, checks)


class LogError(UnicyclistError):
    """A log that cannot be used as it stands."""


@dataclass(frozen=True)
class Log:
    """One checked, evenly sampled log."""

    path: str
    time: NDArray[np.float64]
    """Sample instants, s, evenly spaced."""
    torques: NDArray[np.float64]
    """(N, 2) applied motor torques Gamma_w, Gamma_t, N m, held over each period."""
    names: tuple[str, ...]
    """Measured states, in :data:`unicyclist.states.MEASURED_STATES` order."""
    measurements: NDArray[np.float64]
    """(N, len(names)) sensor readings."""
    notes: tuple[str, ...] = field(default=())
    """What was done to the file on request (resampling, dropped rows)."""

    @property
    def sample_period(self) -> float:
        return float(self.time[1] - self.time[0])

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0])

    def column(self, name: str) -> NDArray[np.float64]:
        """One sensor's readings (``"theta"`` or ``"theta_meas"``)."""
        key = name.removesuffix("_meas")
        if key not in self.names:
            raise LogError(f"{self.path}: no column {key + '_meas'!r}")
        return self.measurements[:, self.names.index(key)]

    def split(self, fraction: float) -> tuple[Log, Log]:
        """The first ``fraction`` of the samples and the rest (fit and validation)."""
        k = round(fraction * self.time.size)
        if k < 10 or self.time.size - k < 10:
            raise LogError(f"{self.path}: too short to split at {fraction:g}")
        mk = [
            Log(
                self.path + part,
                self.time[s],
                self.torques[s],
                self.names,
                self.measurements[s],
                self.notes,
            )
            for part, s in ((" (first part)", slice(0, k)), (" (last part)", slice(k, None)))
        ]
        return mk[0], mk[1]


def known_columns() -> frozenset[str]:
    """Every column a log may hold: ``time``, the torques, the ``*_meas`` sensor columns
    and the rest of what ``unicyclist simulate --out`` writes (true states, estimates
    ``*_hat``, commands ``*_cmd``, the contact force ``F`` and ``friction_mode``)."""
    states = set(st.UNITS).union(
        *(v for k, v in vars(st).items() if k.endswith("_STATES") and isinstance(v, tuple))
    )
    inputs = set(st.FULL_INPUTS)
    return frozenset(
        {"time", "friction_mode", *states, *inputs}
        | {f"{s}_hat" for s in states}
        | {f"{u}_cmd" for u in inputs}
        | {f"{s}_meas" for s in st.MEASURED_STATES}
    )


def _read_bounded(p: str) -> str:
    """The file's text, read only from a regular file of a size the memory allows (a
    FIFO or a device would block or never end)."""
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise LogError(f"log {p!r} does not exist") from None
    except OSError as exc:
        raise LogError(f"{p}: cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise LogError(f"{p}: {kind} (a FIFO, a device or a socket may never end); give a CSV file")
    limit = memory_budget() // _BYTES_PER_TEXT_BYTE
    if info.st_size > limit:
        raise LogError(
            f"{p}: {format_bytes(info.st_size)}, more than the {format_bytes(limit)} a log "
            "may take to read within the memory allowed (half the physical memory, or "
            "$UNICYCLIST_MEMORY_LIMIT); split the log"
        )
    try:
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise LogError(f"{p}: cannot be read ({exc.strerror})") from None
    if len(data) > limit:
        raise LogError(f"{p}: grew beyond {format_bytes(limit)} while being read; split the log")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise LogError(f"{p}: not a readable CSV log (not UTF-8 text)") from None


def _check_header(p: str, text: str) -> list[str]:
    """The header's column names, each checked: no empty or duplicate name, and none
    that looks meant for the reader but is not one of its columns (an unknown
    ``*_meas`` sensor, or a near miss of ``time``, a torque or a sensor column: a typo
    that would leave a sensor or a torque unread), with the nearest known name. Other
    columns (true states, estimates, controller states) are ignored."""
    first = text.split("\n", 1)[0].strip("\r")
    if not first.strip():
        raise LogError(f"{p}: no header line (a log needs time, Gamma_w, Gamma_t, *_meas)")
    names = next(csv.reader([first]))
    used = ["time", *TORQUES, *(f"{s}_meas" for s in st.MEASURED_STATES)]
    known = known_columns()
    seen: set[str] = set()
    for i, name in enumerate(names):
        key = name.strip()
        if not key:
            raise LogError(f"{p}: column {i + 1} of the header has no name")
        if key in seen:
            raise LogError(f"{p}: column {key!r} appears twice in the header")
        seen.add(key)
        if key in known:
            continue
        close = difflib.get_close_matches(key, used, n=1, cutoff=0.8)
        close += [u for u in used if u.lower() == key.lower()]
        if key.endswith("_meas") or close:
            hint = f" (did you mean {close[-1]!r}?)" if close else ""
            raise LogError(
                f"{p}: unknown column {key!r}{hint}; the reader takes time, Gamma_w, "
                "Gamma_t and " + ", ".join(f"{s}_meas" for s in st.MEASURED_STATES)
            )
    return names


_MISSING = frozenset({"", "nan", "-nan", "na", "n/a", "null", "none"})


def _numbers(p: str, df: object, cols: list[str]) -> NDArray[np.float64]:
    """The used columns as floats: a missing value becomes NaN, text that is no number
    is refused naming the column and the row."""
    import pandas as pd

    assert isinstance(df, pd.DataFrame)
    out = np.empty((len(df), len(cols)))
    for j, c in enumerate(cols):
        col = df[c].astype(str).str.strip()
        vals = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
        wrong = np.isnan(vals) & ~col.str.lower().isin(_MISSING).to_numpy()
        if wrong.any():
            k = int(np.argmax(wrong))
            raise LogError(f"{p}: column {c!r}, row {k + 2}: {col.iloc[k][:40]!r} is not a number")
        out[:, j] = vals
    return out


def _check_grid(p: str, n: int, columns: int, T: float, span: float) -> None:
    """Refuse a resampling grid larger than the memory allows, before allocating it."""
    need = float(n) * columns * 8 * _GRID_COPIES
    budget = memory_budget()
    if need > budget:
        raise LogError(
            f"{p}: resampling {span:g} s at the median step {T:g} s needs {n:.3g} samples "
            f"({format_bytes(need)}), more than the {format_bytes(budget)} allowed (half "
            "the physical memory, or $UNICYCLIST_MEMORY_LIMIT); the log has a gap: split it"
        )


def _noise_floor(v: NDArray[np.float64]) -> float:
    """Noise standard deviation of a smooth signal from its second differences."""
    d2 = np.diff(v, 2)
    return float(np.std(d2) / math.sqrt(6.0)) if d2.size > 2 else 0.0


def _check_units(path: str, names: tuple[str, ...], Y: NDArray[np.float64], T: float) -> None:
    for ang in ("theta", "phi"):
        if ang in names:
            v = Y[:, names.index(ang)]
            big = float(np.max(np.abs(v)))
            if big > _TILT_LIMIT:
                raise LogError(
                    f"{path}: {ang}_meas reaches {big:g}, beyond {_TILT_LIMIT} rad "
                    "(a fallen robot); the angle looks like degrees: logs use radians"
                )
    for ang in ("theta", "phi", "psi"):
        rate = f"{ang}_dot"
        if ang in names and rate in names:
            a = Y[:, names.index(ang)]
            w = Y[:, names.index(rate)]
            da = np.diff(a)
            dw = 0.5 * (w[1:] + w[:-1]) * T  # trapezoidal increment
            den = float(dw @ dw)
            if den <= 0 or float(np.std(dw)) < 3 * _noise_floor(w) * T:
                continue  # no motion to compare
            slope = float(da @ dw) / den
            if 30.0 < slope < 90.0:
                raise LogError(
                    f"{path}: {ang}_meas changes {slope:.1f} times faster than the integral "
                    f"of {rate}_meas; {ang}_meas looks like degrees (logs use radians)"
                )
            if 1 / 90.0 < slope < 1 / 30.0:
                raise LogError(
                    f"{path}: {ang}_meas changes {1 / slope:.1f} times slower than the "
                    f"integral of {rate}_meas; {rate}_meas looks like deg/s (logs use rad/s)"
                )


def read_log(
    path: str | Path,
    *,
    torque_limits: dict[str, float] | None = None,
    resample: bool = False,
    drop_nan: bool = False,
) -> Log:
    """Read and check one log.

    Parameters
    ----------
    path : str or Path
        CSV file with ``time``, ``Gamma_w``, ``Gamma_t`` and ``*_meas`` columns.
    torque_limits : dict, optional
        Largest |motor torque| per torque column, N m; a logged torque beyond it is an
        error (the log then cannot be from the robot described).
    resample : bool
        Interpolate unevenly sampled time onto an even grid (the median step) instead
        of refusing it. Time that does not increase is refused either way.
    drop_nan : bool
        Drop rows with a missing or non-finite value instead of refusing the file.

    Returns
    -------
    Log

    Raises
    ------
    LogError
        Unreadable, oversized or not a regular file, an empty, duplicated or unknown
        column name, missing column, a value that is not a number, time not increasing
        or uneven, a resampling grid beyond the memory allowed, non-finite values,
        angles that look like degrees, torques beyond the limits.
    """
    import pandas as pd

    p = str(path)
    text = _read_bounded(p)
    _check_header(p, text)
    try:
        df = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    except (ValueError, pd.errors.ParserError) as exc:
        raise LogError(f"{p}: not a readable CSV log ({str(exc).splitlines()[0]})") from None
    missing = [c for c in ("time", *TORQUES) if c not in df.columns]
    if missing:
        raise LogError(
            f"{p}: missing column{'s' if len(missing) > 1 else ''} "
            + ", ".join(repr(m) for m in missing)
            + " (a log needs time, Gamma_w, Gamma_t and *_meas sensor columns)"
        )
    names = tuple(s for s in st.MEASURED_STATES if f"{s}_meas" in df.columns)
    if not names:
        raise LogError(
            f"{p}: no sensor column; expected some of "
            + ", ".join(f"{s}_meas" for s in st.MEASURED_STATES)
        )
    cols = ["time", *TORQUES, *(f"{s}_meas" for s in names)]
    raw = _numbers(p, df, cols)
    bad = ~np.all(np.isfinite(raw), axis=1)
    notes: list[str] = []
    if bad.any():
        first = int(np.argmax(bad))
        col = cols[int(np.argmax(~np.isfinite(raw[first])))]
        if not drop_nan:
            raise LogError(
                f"{p}: {int(bad.sum())} row(s) with a missing or non-finite value (first: "
                f"row {first + 2}, column {col!r}); fix the log or drop them with --drop-nan"
            )
        raw = raw[~bad]
        notes.append(f"dropped {int(bad.sum())} row(s) with missing values")
    if raw.shape[0] < 20:
        raise LogError(f"{p}: {raw.shape[0]} usable rows; a log needs at least 20")
    t = raw[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise LogError(
            f"{p}: time does not increase at row {k + 3}: {float(t[k + 1])!r} s after "
            f"{float(t[k])!r} s"
        )
    T = float(np.median(dt))
    raw = _even_time(p, raw, T, resample, notes)
    _check_torques(p, raw, torque_limits or {})
    Y = np.ascontiguousarray(raw[:, 3:])
    _check_units(p, names, Y, T)
    return Log(
        path=p,
        time=np.ascontiguousarray(raw[:, 0]),
        torques=np.ascontiguousarray(raw[:, 1:3]),
        names=names,
        measurements=Y,
        notes=tuple(notes),
    )


def _even_time(
    p: str, raw: NDArray[np.float64], T: float, resample: bool, notes: list[str]
) -> NDArray[np.float64]:
    """``raw`` on an even grid of step ``T``: its own time made exact where the sampling
    is even, else (on request) interpolated onto one (torques held, readings linear)."""
    t = raw[:, 0]
    dt = np.diff(t)
    with np.errstate(over="ignore"):  # a span beyond the floats: infinite, refused below
        spread = float(np.max(np.abs(dt - T)) / T)
        span = float(t[-1] - t[0])
    steps = span / T
    if spread <= _EVEN_RTOL:
        raw[:, 0] = t[0] + T * np.arange(t.size)
        return raw
    if not resample:
        k = int(np.argmax(np.abs(dt - T)))
        raise LogError(
            f"{p}: uneven sampling: step {dt[k]:g} s at t = {t[k]:g} s against the median "
            f"{T:g} s; resample onto an even grid with --resample"
        )
    n = math.floor(steps + 1e-9) + 1 if math.isfinite(steps) else 2**63
    _check_grid(p, n, raw.shape[1], T, span)
    tn = t[0] + T * np.arange(n)
    out = np.empty((n, raw.shape[1]))
    out[:, 0] = tn
    for j in (1, 2):  # torques are held: previous value
        idx = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, t.size - 1)
        out[:, j] = raw[idx, j]
    for j in range(3, raw.shape[1]):
        out[:, j] = np.interp(tn, t, raw[:, j])
    notes.append(f"resampled onto an even {T:g} s grid ({n} samples)")
    return out


def _check_torques(p: str, raw: NDArray[np.float64], limits: dict[str, float]) -> None:
    """Refuse a logged torque beyond its motor's limit."""
    for j, name in enumerate(TORQUES):
        lim = limits.get(name)
        if lim is None:
            continue
        v = raw[:, 1 + j]
        k = int(np.argmax(np.abs(v)))
        if abs(v[k]) > lim * (1 + 1e-9):
            raise LogError(
                f"{p}: {name} = {v[k]:g} N m at t = {raw[k, 0]:g} s exceeds the motor limit "
                f"{lim:g} N m; the log is not from this robot's motors (or its units differ)"
            )
