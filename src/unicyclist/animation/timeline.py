"""A simulation result resampled into animation frames, with the poses of every body.

:func:`timeline` takes a :class:`~unicyclist.sim.results.SimulationResult` (for example
one read back from a ``unicyclist simulate --out`` folder by :func:`load_run`) and gives
the frame instants, the state at each of them and the poses of the bodies
(:mod:`unicyclist.animation.geometry`).

Frames are ``speed / fps`` seconds of simulated time apart, so that showing ``fps`` frames
a second plays the run ``speed`` times as fast as it happened: a run of duration ``T``
has ``floor(T fps / speed) + 1`` frames (the first at the run's start). States between
samples are interpolated linearly.

Not every plant carries every coordinate the drawing needs. The full and thesis
nonlinear models do (``theta, phi, psi, chi, eta, x, y``); for the linear plants the
missing ones are rebuilt and listed in :attr:`Timeline.rebuilt`: the wheel's total rate
is the operating speed plus the perturbation ``Omega``; ``chi`` and ``eta`` integrate
the wheel and turntable rates; the contact point rolls at ``r_w Omega`` along the heading
``psi`` (the full model's kinematics); an angle a plant lacks (pitch on the lateral model,
roll on the longitudinal one) is drawn as zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from unicyclist.animation.geometry import Poses, poses
from unicyclist.errors import AnimationError
from unicyclist.params import Parameters
from unicyclist.sim.results import Event, SimulationResult

__all__ = [
    "FRAME_BYTES",
    "SIGNATURE",
    "Panel",
    "Timeline",
    "frame_count",
    "load_run",
    "panels",
    "run_parameters",
    "timeline",
]

Array = NDArray[np.float64]

COORDINATES: tuple[str, ...] = ("theta", "phi", "psi", "chi", "eta", "x", "y")
SIGNATURE = "made by unicyclist animate"
"""Text every file ``animate`` writes carries (the page's generator tag, the mp4's comment,
a gif comment block), by which ``animate`` knows a file it may replace."""
FRAME_BYTES = 8 * 57 * 4
"""Memory one frame takes, bytes: 57 floats (poses of the three bodies, the heading
frame, contact point, coordinates, instant), four times over for the intermediate
arrays and the page's text."""
MAX_FRAMES = 60_000
"""Most frames of one animation (40 min at 25 frames/s)."""


def frame_count(duration: float, fps: float, speed: float) -> int:
    """Number of frames of a run lasting ``duration`` s at ``fps`` and ``speed``."""
    return math.floor(duration * fps / speed + 1e-9) + 1


def _show(v: object) -> str:
    """A value for a message: a number as a plain number (never numpy's repr)."""
    return f"{float(v):g}" if isinstance(v, int | float) and not isinstance(v, bool) else repr(v)


def _check_rate(fps: float, speed: float) -> None:
    if not (isinstance(fps, int | float) and math.isfinite(fps) and 1 <= fps <= 120):
        raise AnimationError(f"frame rate fps = {_show(fps)}: expected a number from 1 to 120")
    if not (isinstance(speed, int | float) and math.isfinite(speed) and 0.01 <= speed <= 100):
        raise AnimationError(
            f"playback speed = {_show(speed)}: expected a factor from 0.01 to 100 (1 is real time)"
        )


@dataclass(frozen=True)
class Timeline:
    """The frames of an animation: instants, coordinates and poses."""

    time: Array
    """Simulated time of each frame, s."""
    fps: float
    speed: float
    coordinates: dict[str, Array]
    """theta, phi, psi, chi, eta, x, y at the frame instants (rad, m)."""
    poses: Poses
    params: Parameters
    result: SimulationResult
    rebuilt: tuple[str, ...]
    """Coordinates the run lacked, rebuilt or drawn as zero (see the module docstring)."""
    track: Array
    """(m, 2) the contact point at the run's samples (finer than the frames)."""
    track_end: NDArray[np.int64]
    """For each frame, how many of :attr:`track`'s points lie at or before it."""
    span: tuple[float, float]
    """First and last instant of the run that is drawn, s."""

    def track_until(self, k: int) -> Array:
        """The contact track up to frame k: samples so far, then the frame's own point."""
        return np.vstack([self.track[: self.track_end[k]], self.poses.contact[k, :2]])

    @property
    def frames(self) -> int:
        return int(self.time.size)

    @property
    def duration(self) -> float:
        return self.span[1] - self.span[0]

    @property
    def stop(self) -> Event | None:
        return self.result.stop_event

    @property
    def title(self) -> str:
        meta = self.result.metadata
        sc = meta.get("scenario", {}) if isinstance(meta.get("scenario"), dict) else {}
        plant = (
            meta.get("plant", {}).get("kind", "?") if isinstance(meta.get("plant"), dict) else "?"
        )
        return f"{sc.get('name') or 'run'} on the {plant} plant"

    @property
    def status(self) -> str:
        stop = self.stop
        if stop is None:
            return f"completed, {self.duration:g} s"
        return f"stopped: {stop.kind.replace('_', ' ')} at t = {stop.time:.3f} s"


def load_run(path: str | Path) -> SimulationResult:
    """Read a run: a ``unicyclist simulate --out`` folder (its ``data.nc``) or a ``.nc`` file.

    Raises
    ------
    UnicyclistError
        If the path does not exist or holds no readable simulation result.
    """
    from unicyclist.sim.results import load_netcdf

    p = Path(path)
    nc = p / "data.nc" if p.is_dir() else p
    if not p.exists():
        raise AnimationError(f"run {str(p)!r} does not exist (expected a 'simulate --out' folder)")
    if not nc.is_file():
        raise AnimationError(
            f"run {str(p)!r} has no data.nc: expected a folder written by "
            "'unicyclist simulate --out' or its data.nc file"
        )
    from unicyclist.memory import check_memory

    # the whole file is read into memory: sized first, by the same rule as a history
    check_memory(
        2 * nc.stat().st_size,
        what=f"reading the run {str(nc)!r}",
        advice="animate a shorter run",
        error=AnimationError,
    )
    try:
        result = load_netcdf(nc)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
        raise AnimationError(
            f"{nc}: not a simulation result written by 'unicyclist simulate' ({exc})"
        ) from None
    _check_recorded(result, nc)
    return result


def _check_recorded(result: SimulationResult, nc: Path) -> None:
    """Refuse a run whose recorded attributes have types no ``simulate`` writes."""
    where = f"{nc}: not a simulation result written by 'unicyclist simulate'"
    meta = result.metadata
    if not isinstance(meta, dict):
        raise AnimationError(f"{where} (its metadata is a {type(meta).__name__}, not a table)")
    for key in ("plant", "scenario", "parameters"):
        if key in meta and not isinstance(meta[key], dict | None):
            raise AnimationError(
                f"{where} (metadata {key!r} is a {type(meta[key]).__name__}, not a table)"
            )
    for key in ("name", "kind"):
        for table in ("scenario", "plant"):
            v = (meta.get(table) or {}).get(key)
            if v is not None and not isinstance(v, str):
                raise AnimationError(f"{where} (metadata {table}.{key} = {v!r} is not text)")
    for e in result.events:
        t = e.time
        if not isinstance(e.kind, str) or isinstance(t, bool) or not isinstance(t, int | float):
            raise AnimationError(f"{where} (an event ({e.kind!r} at {t!r}) is malformed)")
        if not math.isfinite(t):
            raise AnimationError(f"{where} (an event {e.kind!r} has time {t!r})")


def _cumtrapz(t: Array, v: Array) -> Array:
    out = np.zeros_like(v)
    out[1:] = np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))
    return out


def _coordinates(
    result: SimulationResult, params: Parameters
) -> tuple[dict[str, Array], list[str]]:
    """Every coordinate at the result's samples; the names that were rebuilt."""
    t = result.time
    names = result.state_names
    meta_plant = result.metadata.get("plant", {}) if isinstance(result.metadata, dict) else {}
    kind = meta_plant.get("kind", "") if isinstance(meta_plant, dict) else ""
    w0 = float(meta_plant.get("wheel_speed", 0.0)) if isinstance(meta_plant, dict) else 0.0
    zero = np.zeros_like(t)
    rebuilt: list[str] = []
    out: dict[str, Array] = {}
    for k in ("theta", "phi", "psi"):
        if k in names:
            out[k] = result.state(k).astype(float)
        else:
            out[k] = zero.copy()
            rebuilt.append(k)
    if "Omega" in names:
        omega = result.state("Omega") + (w0 if kind == "linear" else 0.0)
    else:
        omega = np.full_like(t, w0)
    if "chi" in names:
        out["chi"] = result.state("chi").astype(float)
    else:
        out["chi"] = _cumtrapz(t, omega)
        rebuilt.append("chi")
    if "eta" in names:
        out["eta"] = result.state("eta").astype(float)
    else:
        out["eta"] = _cumtrapz(t, result.state("eta_dot")) if "eta_dot" in names else zero.copy()
        rebuilt.append("eta")
    if "x" in names and "y" in names:
        out["x"], out["y"] = result.state("x").astype(float), result.state("y").astype(float)
    else:
        v = params.r_w * omega
        with np.errstate(invalid="ignore", over="ignore"):  # non-finite rows are cut later
            out["x"] = _cumtrapz(t, v * np.cos(out["psi"]))
            out["y"] = _cumtrapz(t, v * np.sin(out["psi"]))
        rebuilt += ["x", "y"]
    return out, rebuilt


def run_parameters(result: SimulationResult) -> Parameters:
    """The robot a result was simulated with (its metadata)."""
    data = result.metadata.get("parameters") if isinstance(result.metadata, dict) else None
    if not isinstance(data, dict):
        raise AnimationError(
            "the run records no robot parameters in its metadata; pass them with --params"
        )
    return Parameters.from_dict(dict(data), source="the run's parameters")


def _fewer_frames(fps: float, speed: float) -> str:
    """How to ask for fewer frames from here (never an option already at its bound)."""
    ways = [w for w, ok in (("lower --fps", fps > 1), ("raise --speed", speed < 100)) if ok]
    return " or ".join(ways) if ways else "animate a shorter part of the run"


def timeline(
    result: SimulationResult,
    *,
    fps: float = 25.0,
    speed: float = 1.0,
    params: Parameters | None = None,
) -> Timeline:
    """Resample a run into frames and place the bodies at each.

    Parameters
    ----------
    result : SimulationResult
        The run (:func:`load_run` reads one from disk).
    fps : float
        Frames per second of playback (1 to 120).
    speed : float
        Playback speed, 1 for real time (0.01 to 100).
    params : Parameters, optional
        The robot; by default the parameters recorded in the run's metadata.

    Returns
    -------
    Timeline
        ``floor(T fps / speed) + 1`` frames with their coordinates and poses.

    Raises
    ------
    UnicyclistError
        For a rate or speed out of range, a run with fewer than two samples (or two
        finite ones: a run whose state turns non-finite is shown up to its last finite
        sample), more than :data:`MAX_FRAMES` frames, or a run without recorded
        parameters when none are given.
    """
    _check_rate(fps, speed)
    p = params if params is not None else run_parameters(result)
    t = np.asarray(result.time, float)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise AnimationError(
            f"the run has {t.size} sample(s); an animation needs at least two, in increasing time"
        )
    coords_s, rebuilt = _coordinates(result, p)
    finite = np.all([np.isfinite(v) for v in coords_s.values()], axis=0)
    if not finite.all():  # a run that blew up: show it up to its last finite state
        last = int(np.argmin(finite))
        if last < 2:
            bad = next(k for k, v in coords_s.items() if not np.isfinite(v[last]))
            raise AnimationError(
                f"the run's {bad} is not finite from t = {t[last]:g} s; nothing to draw"
            )
        t = t[:last]
        coords_s = {k: v[:last] for k, v in coords_s.items()}
    n = frame_count(float(t[-1] - t[0]), fps, speed)
    advice = _fewer_frames(fps, speed)
    if n > MAX_FRAMES:
        raise AnimationError(
            f"{n} frames ({t[-1] - t[0]:g} s at {fps:g} frames/s, speed {speed:g}) exceed "
            f"{MAX_FRAMES}; {advice}"
        )
    from unicyclist.memory import check_memory

    check_memory(
        n * FRAME_BYTES,
        what=f"an animation of {n} frames",
        error=AnimationError,
        advice=advice,
    )
    tf = t[0] + np.arange(n) * (speed / fps)
    tf = np.minimum(tf, t[-1])
    coords = {k: np.interp(tf, t, v) for k, v in coords_s.items()}
    end = np.searchsorted(t, tf + 1e-12, side="right").astype(np.int64)
    return Timeline(
        time=tf,
        fps=float(fps),
        speed=float(speed),
        coordinates=coords,
        poses=poses(p, **coords),
        params=p,
        result=result,
        rebuilt=tuple(rebuilt),
        track=np.column_stack([coords_s["x"], coords_s["y"]]),
        track_end=end,
        span=(float(t[0]), float(t[-1])),
    )


# ----------------------------------------------------------------------------- 2-D panels


@dataclass(frozen=True)
class Panel:
    """One 2-D plot beside the scene: curves against time."""

    title: str
    unit: str
    curves: tuple[tuple[str, Array], ...]
    """(label, values at :attr:`Panel.time`)."""
    time: Array


def _stride(n: int, most: int) -> int:
    return max(1, math.ceil(n / most))


def panels(tl: Timeline, *, most_points: int = 1500) -> list[Panel]:
    """Roll and pitch, heading, wheel speed and torques of the run (degrees for angles)."""
    r = tl.result
    t_all = r.time
    s = _stride(t_all.size, most_points)
    idx = np.unique(np.r_[np.arange(0, t_all.size, s), t_all.size - 1])
    t = t_all[idx]
    coords, _ = _coordinates(r, tl.params)
    deg = 180.0 / math.pi
    out = [
        Panel(
            "roll and pitch",
            "deg",
            (("roll φ", coords["phi"][idx] * deg), ("pitch θ", coords["theta"][idx] * deg)),
            t,
        ),
    ]
    heading = [("heading ψ", coords["psi"][idx] * deg)]
    if "psi_c" in r.estimate_names:
        heading.append(("command ψ_c", r.estimates[idx, r.estimate_names.index("psi_c")] * deg))
    out.append(Panel("heading", "deg", tuple(heading), t))
    meta_plant = r.metadata.get("plant", {}) if isinstance(r.metadata, dict) else {}
    w0 = float(meta_plant.get("wheel_speed", 0.0)) if isinstance(meta_plant, dict) else 0.0
    lin = isinstance(meta_plant, dict) and meta_plant.get("kind") == "linear"
    if "Omega" in r.state_names:
        om = r.state("Omega")[idx] + (w0 if lin else 0.0)
    else:
        om = np.full(idx.size, w0)
    rates = [("wheel Ω", om)]
    if "eta_dot" in r.state_names:
        rates.append(("turntable η̇", r.state("eta_dot")[idx]))
    out.append(Panel("wheel and turntable speed", "rad/s", tuple(rates), t))
    torques = tuple(
        (f"{'Γ_w' if u == 'Gamma_w' else 'Γ_t'}", r.torque(u)[idx])
        for u in ("Gamma_w", "Gamma_t")
        if u in r.input_names
    )
    if torques:
        out.append(Panel("motor torques", "N m", torques, t))
    return out
