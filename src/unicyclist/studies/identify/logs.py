"""Sensor logs of a robot: reading, checking and describing them.

A log is a CSV file with a ``time`` column (s), the two applied motor torques
``Gamma_w`` and ``Gamma_t`` (N m, motor side, held over each sample period) and any
subset of the sensor columns ``<state>_meas`` of
:data:`unicyclist.states.MEASURED_STATES` (SI units: rad, rad/s). Other columns (the true
states of a simulated log, for instance) are ignored. ``unicyclist simulate --out``
writes such files.

Nothing is dropped or repaired silently: a missing column, time that does not increase
or is unevenly sampled, non-finite values, angles that look like degrees and torques
beyond the motors' limits are each reported in one line naming the column, the row and
the value. Uneven time is resampled and rows with missing values dropped only when asked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from unicyclist import states as st
from unicyclist.errors import UnicyclistError

__all__ = ["TORQUES", "Log", "LogError", "read_log"]

TORQUES: tuple[str, ...] = ("Gamma_w", "Gamma_t")
"""The logged motor torques, in the plant's input order."""

_EVEN_RTOL = 1e-3  # relative spread of the time step still read as even sampling
_TILT_LIMIT = 0.8  # rad (46 deg): beyond the fall limit, so pitch or roll in degrees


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
            Log(self.path + part, self.time[s], self.torques[s], self.names,
                self.measurements[s], self.notes)
            for part, s in ((" (first part)", slice(0, k)), (" (last part)", slice(k, None)))
        ]  # fmt: skip
        return mk[0], mk[1]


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
        Unreadable file, missing column, time not increasing or uneven, non-finite
        values, angles that look like degrees, torques beyond the limits.
    """
    import pandas as pd

    p = str(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise LogError(f"log {p!r} does not exist") from None
    except (OSError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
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
    raw = np.array(df[cols].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float))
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
            f"{p}: time does not increase at row {k + 3}: {t[k + 1]!r} s after {t[k]!r} s"
        )
    T = float(np.median(dt))
    spread = float(np.max(np.abs(dt - T)) / T)
    if spread > _EVEN_RTOL:
        if not resample:
            k = int(np.argmax(np.abs(dt - T)))
            raise LogError(
                f"{p}: uneven sampling: step {dt[k]:g} s at t = {t[k]:g} s against the median "
                f"{T:g} s; resample onto an even grid with --resample"
            )
        n = math.floor((t[-1] - t[0]) / T + 1e-9) + 1
        tn = t[0] + T * np.arange(n)
        out = np.empty((n, raw.shape[1]))
        out[:, 0] = tn
        for j in (1, 2):  # torques are held: previous value
            idx = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, t.size - 1)
            out[:, j] = raw[idx, j]
        for j in range(3, raw.shape[1]):
            out[:, j] = np.interp(tn, t, raw[:, j])
        raw = out
        notes.append(f"resampled onto an even {T:g} s grid ({n} samples)")
    else:
        raw[:, 0] = t[0] + T * np.arange(t.size)
    for j, name in enumerate(TORQUES):
        lim = (torque_limits or {}).get(name)
        if lim is None:
            continue
        v = raw[:, 1 + j]
        k = int(np.argmax(np.abs(v)))
        if abs(v[k]) > lim * (1 + 1e-9):
            raise LogError(
                f"{p}: {name} = {v[k]:g} N m at t = {raw[k, 0]:g} s exceeds the motor limit "
                f"{lim:g} N m; the log is not from this robot's motors (or its units differ)"
            )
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
