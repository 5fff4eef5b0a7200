"""Animations as video: mp4 (H.264) or gif, one frame per :class:`Timeline` frame.

Each frame is drawn with matplotlib (Agg, no display): the ground view following the
contact point with its track, the heading view turning with the robot over a grid fixed to
the ground (both as in the HTML page, from the same poses), and below them roll, pitch and
heading against time with a cursor. Faces are shaded by the angle of their normal to a
fixed light, so that the bodies read as solids.

Frames go to the ffmpeg binary that ``imageio-ffmpeg`` ships, through a pipe, as raw RGB.
A timeline made at ``fps`` frames per second and speed ``s`` plays at ``fps`` frames per
second, ``s`` times real time. gif stores frame delays in hundredths of a second, so a gif
needs an ``fps`` that divides 100 (25 or 50 for smooth real time).
"""

from __future__ import annotations

import math
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.animation.geometry import BODIES, body_lines, body_meshes, dimensions
from unicyclist.animation.timeline import SIGNATURE, Timeline, panels
from unicyclist.errors import AnimationError

__all__ = ["SIGNATURE", "VIDEO_FORMATS", "check_video_rate", "frames", "write_video"]

VIDEO_FORMATS: tuple[str, ...] = (".mp4", ".gif")

_LIGHT = np.array([-0.35, -0.55, 0.76]) / np.linalg.norm([-0.35, -0.55, 0.76])


def check_video_rate(suffix: str, fps: float) -> None:
    """Raise if ``fps`` cannot be stored exactly in a ``suffix`` (``.mp4``/``.gif``) file."""
    if (
        isinstance(fps, bool)
        or not isinstance(fps, int | float)
        or not (math.isfinite(fps) and fps > 0)
    ):
        shown = f"{float(fps):g}" if isinstance(fps, int | float) else repr(fps)
        raise AnimationError(f"frame rate fps = {shown}: expected a positive number")
    if suffix == ".gif":
        delay = 100.0 / fps
        if fps > 50 or abs(delay - round(delay)) > 1e-9:
            raise AnimationError(
                f"gif frame rate fps = {fps:g}: gif delays are whole hundredths of a second "
                "and browsers slow delays under 2; use an fps that divides 100, at most 50 "
                "(25 or 50 for smooth real time)"
            )


def _rgb(colour: str) -> NDArray[np.float64]:
    from matplotlib.colors import to_rgb

    return np.array(to_rgb(colour))


class _Scene:
    """The drawn bodies, placed frame by frame."""

    def __init__(self, tl: Timeline):
        dims = dimensions(tl.params)
        self.tl = tl
        self.dims = dims
        meshes = body_meshes(dims, sides=20)
        body_of = {
            "wheel": BODIES.index("wheel"),
            "frame_box": BODIES.index("frame"),
            "turntable": BODIES.index("turntable"),
        }
        self.parts = []
        for name, m in meshes.items():
            tri = m.vertices[m.faces]  # (f, 3, 3)
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
            rgb = np.array([_rgb(c) for c in m.colours])
            self.parts.append((body_of[name], tri, n, rgb, m.opacity))
        self.lines = [(0 if k == "spokes" else 1, ln) for k, ln in body_lines(dims).items()]

    def faces(self, k: int, heading: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Triangles (f, 3, 3) and RGBA colours (f, 4) at frame k, ground or heading axes."""
        P = self.tl.poses
        tris, cols = [], []
        for b, tri, n, rgb, alpha in self.parts:
            R, o = P.rotation[k, b], P.origin[k, b]
            w = tri @ R.T + o
            nw = n @ R.T
            shade = 0.5 + 0.5 * np.abs(nw @ _LIGHT)
            c = np.clip(rgb * shade[:, None], 0, 1)
            tris.append(self._view(w, k, heading))
            cols.append(np.hstack([c, np.full((len(c), 1), alpha)]))
        return np.concatenate(tris), np.concatenate(cols)

    def segments(self, k: int, heading: bool) -> list[tuple[NDArray[np.float64], str, float]]:
        P = self.tl.poses
        out = []
        for b, ln in self.lines:
            R, o = P.rotation[k, b], P.origin[k, b]
            out.append((self._view(ln.points @ R.T + o, k, heading), ln.colour, ln.width))
        return out

    def _view(self, pts: NDArray[np.float64], k: int, heading: bool) -> NDArray[np.float64]:
        if not heading:
            return pts
        A = self.tl.poses.heading[k]
        return (pts - self.tl.poses.contact[k]) @ A


def frames(tl: Timeline, *, width: int = 1280, height: int = 720) -> Iterator[NDArray[np.uint8]]:
    """The video's frames as RGB arrays (height, width, 3), one per timeline frame.

    The figure's fixed parts (titles, the 2-D plots) are drawn once; each frame restores
    them and draws only what moves (bodies, track, ground grid, cursors, clock).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    sc = _Scene(tl)
    H = sc.dims.height
    half_g, half_b = max(1.4 * H, 1.0), 0.75 * H
    step_g, step_b = _step(half_g / 4), _step(half_b / 3)
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    axg: Any = fig.add_axes((0.0, 0.27, 0.5, 0.68), projection="3d")
    axb: Any = fig.add_axes((0.5, 0.27, 0.5, 0.68), projection="3d")
    fig.text(0.01, 0.985, f"{tl.title}: {tl.status}", ha="left", va="top", fontsize=11)
    clock = fig.text(
        0.99, 0.985, "", ha="right", va="top", fontsize=11, family="monospace", animated=True
    )
    views = (
        (axg, False, half_g, 1.3 * H, step_g, f"ground view (grid {step_g:g} m)", (24, -128)),
        (
            axb,
            True,
            half_b,
            1.25 * H,
            step_b,
            f"heading view, turning with the robot (grid {step_b:g} m)",
            (16, -145),
        ),
    )
    for ax, _, half, top, _, name, (elev, azim) in views:
        ax.set_axis_off()
        ax.set_proj_type("persp", focal_length=0.5)
        ax.set_box_aspect((1, 1, top / (2 * half)), zoom=1.45 if ax is axg else 1.25)
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_zlim(0, top)
        ax.view_init(elev=elev, azim=azim)
        fig.text(ax.get_position().x0 + 0.25, 0.93, name, ha="center", va="top", fontsize=9)

    def grid_art() -> Any:
        return Line3DCollection([np.zeros((2, 3))], colors="#b5b1a6", linewidths=0.6, animated=True)

    arts: dict[bool, dict[str, Any]] = {}
    for ax, hv, *_ in views:
        tri, col = sc.faces(0, hv)
        d = {
            "grid": grid_art(),
            "track": Line3DCollection(
                [np.zeros((2, 3))], colors="#2ca02c", linewidths=1.8, animated=True
            ),
            "polys": Poly3DCollection(
                tri, facecolors=col, edgecolors="none", linewidths=0, animated=True
            ),
            "lines": [
                Line3DCollection(_pieces(pts), colors=colour, linewidths=lw * 0.45, animated=True)
                for pts, colour, lw in sc.segments(0, hv)
            ],
        }
        for art in (d["grid"], d["track"], d["polys"], *d["lines"]):
            ax.add_collection3d(art, autolim=False)
        arts[hv] = d

    pans = [p for p in panels(tl) if p.title in ("roll and pitch", "heading", "motor torques")]
    cursors = []
    for i, p in enumerate(pans):
        ax = fig.add_axes((0.055 + i * 0.33, 0.07, 0.27, 0.17))
        for label, v in p.curves:
            ax.plot(p.time, v, lw=1.1, label=label)
        ax.set_xlim(tl.time[0], max(tl.time[-1], tl.time[0] + 1e-9))
        ax.set_title(f"{p.title} ({p.unit})", fontsize=8, pad=2)
        ax.set_xlabel("time t (s)", fontsize=7, labelpad=1)
        ax.tick_params(labelsize=6)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper right")
        cursors.append((ax, ax.axvline(tl.time[0], color="#d62728", lw=1.2, animated=True)))

    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    C = tl.poses.contact
    try:
        for k in range(tl.frames):
            canvas.restore_region(background)  # type: ignore[attr-defined]
            cx, cy = C[k, 0], C[k, 1]
            axg.set_xlim(cx - half_g, cx + half_g)
            axg.set_ylim(cy - half_g, cy + half_g)
            for ax, hv, half, _, step, _, _ in views:
                ax.M = ax.get_proj()
                ax.invM = np.linalg.inv(ax.M)
                d = arts[hv]
                A = tl.poses.heading[k] if hv else np.eye(3)
                origin = C[k] if hv else np.zeros(3)
                d["grid"].set_segments(_grid(cx, cy, A, origin, half, step))
                tr2 = tl.track_until(k)
                tr = (np.column_stack([tr2, np.zeros(len(tr2))]) - origin) @ A
                d["track"].set_segments(_clipped(tr, cx, cy, hv, half))
                tri, col = sc.faces(k, hv)
                d["polys"].set_verts(tri)
                d["polys"].set_facecolor(col)
                for c, (pts, _, _) in zip(d["lines"], sc.segments(k, hv), strict=True):
                    c.set_segments(_pieces(pts))
                for art in (d["grid"], d["track"], d["polys"], *d["lines"]):
                    art.do_3d_projection()
                    ax.draw_artist(art)
            for ax, cur in cursors:
                cur.set_xdata([tl.time[k], tl.time[k]])
                ax.draw_artist(cur)
            clock.set_text(f"t = {tl.time[k]:7.3f} s")
            fig.draw_artist(clock)
            buf = np.asarray(canvas.buffer_rgba())  # type: ignore[attr-defined]
            yield np.ascontiguousarray(buf[:, :, :3])
    finally:
        plt.close(fig)


def _step(x: float) -> float:
    """1, 2 or 5 times a power of ten, the nearest at or below ``x``."""
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**e <= x * (1 + 1e-12):
            return m * 10**e
    return 10.0**e


def _clipped(
    tr: NDArray[np.float64], cx: float, cy: float, heading: bool, half: float
) -> list[NDArray[np.float64]]:
    """The track's points inside the view's square, as pieces."""
    centre = np.zeros(2) if heading else np.array([cx, cy])
    inside = np.all(np.abs(tr[:, :2] - centre) <= half, axis=1)
    pts = np.where(inside[:, None], tr, np.nan)
    pieces = _pieces(pts)
    return pieces if pieces else [np.zeros((2, 3))]


def _pieces(pts: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Split a NaN-separated polyline into pieces."""
    out: list[NDArray[np.float64]] = []
    cur: list[NDArray[np.float64]] = []
    for p in pts:
        if np.isnan(p[0]):
            if len(cur) > 1:
                out.append(np.array(cur))
            cur = []
        else:
            cur.append(p)
    if len(cur) > 1:
        out.append(np.array(cur))
    return out


def _grid(
    cx: float,
    cy: float,
    A: NDArray[np.float64],
    origin: NDArray[np.float64],
    half: float,
    step: float,
) -> list[NDArray[np.float64]]:
    """Ground grid lines (spacing ``step``) near (cx, cy), in the view's coordinates
    ``(p - origin) @ A``, clipped to the view's square of half-width ``half``."""
    R = 1.5 * half
    n = np.linspace(-1.0, 1.0, 31)
    segs = []
    for gx in np.arange(math.floor((cx - R) / step) * step, cx + R + step / 2, step):
        segs.append(np.stack([np.full_like(n, gx), cy + R * n, np.zeros_like(n)], 1))
    for gy in np.arange(math.floor((cy - R) / step) * step, cy + R + step / 2, step):
        segs.append(np.stack([cx + R * n, np.full_like(n, gy), np.zeros_like(n)], 1))
    centre = (np.array([cx, cy, 0.0]) - origin) @ A
    out = []
    for s in segs:
        a = (s - origin) @ A
        keep = np.all(np.abs(a[:, :2] - centre[:2]) <= half, axis=1)
        if keep.sum() > 1:
            out.append(a[keep])
    return out or [np.zeros((2, 3))]


def write_video(tl: Timeline, path: str | Path, *, width: int = 1280, height: int = 720) -> Path:
    """Render ``tl`` to an mp4 or gif file (by the suffix of ``path``).

    Parameters
    ----------
    tl : Timeline
        The frames; the file plays at ``tl.fps`` frames per second.
    path : str or Path
        Output file, ``.mp4`` or ``.gif``; written to a temporary name and renamed.
    width, height : int
        Frame size in pixels (even numbers for mp4).

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    UnicyclistError
        For another suffix, a gif rate that gif cannot store, or ffmpeg failing.
    """
    import imageio_ffmpeg

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise AnimationError(f"video file {str(p)!r}: expected a .mp4 or .gif name")
    check_video_rate(suffix, tl.fps)
    if width % 2 or height % 2:
        raise AnimationError(f"video size {width}x{height}: both must be even")
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    tmp = p.with_name(p.name + ".part" + suffix)
    fps = f"{tl.fps:g}"
    cmd = [
        exe,
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{width}x{height}",
        "-r",
        fps,
        "-i",
        "-",
    ]
    if suffix == ".mp4":
        cmd += [
            "-c:v",
            "libx264",
            "-preset",
            "veryfast",
            "-crf",
            "26",
            "-pix_fmt",
            "yuv420p",
            "-r",
            fps,
            "-metadata",
            f"comment={SIGNATURE}",
            "-movflags",
            "+faststart",
            str(tmp),
        ]
    else:
        gw = min(width, 800)
        cmd += [
            "-vf",
            f"scale={gw}:-2:flags=lanczos,split[a][b];[a]palettegen=max_colors=128"
            ":stats_mode=diff[pal];[b][pal]paletteuse=dither=bayer:bayer_scale=4",
            "-r",
            fps,
            "-loop",
            "0",
            str(tmp),
        ]
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=err)
        assert proc.stdin is not None
        try:
            for frame in frames(tl, width=width, height=height):
                proc.stdin.write(frame.tobytes())
        except BrokenPipeError:
            pass
        finally:
            proc.stdin.close()
            rc = proc.wait()
        if rc != 0:
            err.seek(0)
            msg = err.read().decode(errors="replace").strip().splitlines()
            tmp.unlink(missing_ok=True)
            raise AnimationError(f"ffmpeg could not write {p}: {msg[-1] if msg else rc}")
    if suffix == ".gif":
        _sign_gif(tmp)
    tmp.replace(p)
    return p


def _sign_gif(path: Path) -> None:
    """Put a comment extension holding :data:`SIGNATURE` before the gif's trailer."""
    data = path.read_bytes()
    if not data.endswith(b";"):
        raise AnimationError(f"ffmpeg wrote a gif without its trailer: {path}")
    text = SIGNATURE.encode("ascii")
    block = b"\x21\xfe" + bytes([len(text)]) + text + b"\x00"
    path.write_bytes(data[:-1] + block + b";")
