"""The interactive animation page: a 3-D scene, play/pause, time slider, speed, 2-D plots.

The page is one HTML file that a browser opens from disk, with no network: plotly's
JavaScript (from the ``plotly`` Python package, so its version is pinned by the
environment) is written into the page, or, for several animations side by side in the
report, loaded from one shared copy beside them (``script_src``). Plotly draws triangle
meshes and lines in WebGL 3-D scenes and the 2-D plots in the same library, so the time
cursor, zoom and hover come from one well-kept dependency; the poses of each frame come
from :mod:`unicyclist.animation.geometry` and the page's script
(``player.js``, beside this module) only applies them.

Two scenes: the ground view follows the contact point with the ground axes fixed (the
green line is the contact track), the heading view turns with the robot's heading so that
roll and pitch read as tilts, with a grid fixed to the ground passing underneath. Below,
roll and pitch, heading, wheel and turntable speeds and the motor torques against time,
with a red cursor at the frame shown; clicking a plot jumps there. ``#t=SECONDS`` or
``#frame=K`` at the end of the page's address opens it at that instant.
"""

from __future__ import annotations

import html
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist.animation.geometry import BODIES, body_lines, body_meshes, dimensions
from unicyclist.animation.timeline import SIGNATURE, Timeline, panels

__all__ = ["animation_data", "page", "plotly_js", "write_html"]


def plotly_js() -> str:
    """The minified plotly.js bundled with the installed ``plotly`` package."""
    from plotly.offline import get_plotlyjs

    return str(get_plotlyjs())


def _player_js() -> str:
    return resources.files("unicyclist.animation").joinpath("player.js").read_text("utf-8")


def _flat(a: Any, digits: int = 12) -> list[Any]:
    """Rounded numbers as a flat list; NaN becomes null (JSON has no NaN)."""
    arr = np.round(np.asarray(a, float).ravel(), digits)
    return [None if not math.isfinite(v) else v for v in arr.tolist()]


def animation_data(tl: Timeline) -> dict[str, Any]:
    """Everything the page's script needs, as plain JSON-ready data.

    ``poses[body]`` holds 12 numbers per frame: the rotation row by row and the origin
    (ground coordinates, m); ``contact`` the contact point (x, y) and ``psi`` the heading
    per frame; ``track`` the contact point at the run's samples and ``track_end`` how many
    of them precede each frame; ``meshes`` and ``lines`` the drawn shapes in their bodies' frames.
    """
    dims = dimensions(tl.params)
    P = tl.poses
    poses = {}
    for b, name in enumerate(BODIES):
        R = P.rotation[:, b].reshape(-1, 9)
        poses[name] = _flat(np.hstack([R, P.origin[:, b]]))
    meshes = {}
    body_of = {"wheel": "wheel", "frame_box": "frame", "turntable": "turntable"}
    for name, m in body_meshes(dims).items():
        meshes[name] = {
            "body": body_of[name],
            "v": _flat(m.vertices, 6),
            "i": m.faces[:, 0].tolist(),
            "j": m.faces[:, 1].tolist(),
            "k": m.faces[:, 2].tolist(),
            "c": list(m.colours),
            "opacity": m.opacity,
        }
    lines = {}
    for name, ln in body_lines(dims).items():
        lines[name] = {
            "body": "wheel" if name == "spokes" else "frame",
            "v": _flat(ln.points, 6),
            "colour": ln.colour,
            "width": ln.width,
        }
    H = dims.height
    view = {
        "height": H,
        "ground_half": max(1.6 * H, 1.0),
        "ground_z": 1.3 * H,
        "body_half": 0.75 * H,
        "body_z": 1.25 * H,
        "grid": _nice_step(0.75 * H / 3),
    }
    return {
        "frames": tl.frames,
        "fps": tl.fps,
        "speed": tl.speed,
        "duration": tl.duration,
        "time": _flat(tl.time),
        "poses": poses,
        "contact": _flat(P.contact[:, :2]),
        "track": _flat(tl.track, 6),
        "track_end": tl.track_end.tolist(),
        "psi": _flat(tl.coordinates["psi"]),
        "meshes": meshes,
        "lines": lines,
        "view": view,
        "panels": [
            {
                "title": p.title,
                "unit": p.unit,
                "t": _flat(p.time, 6),
                "curves": [{"label": lab, "v": _flat(v, 6)} for lab, v in p.curves],
            }
            for p in panels(tl)
        ],
    }


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, the nearest below ``x``."""
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**e <= x:
            return m * 10**e
    return 10.0**e


_CSS = """
body{font-family:system-ui,sans-serif;margin:0;padding:8px 14px;color:#222;background:#fff}
h1{font-size:17px;margin:4px 0}p.meta{font-size:13px;color:#444;margin:2px 0 6px}
#scene{width:100%;height:500px}#plots{width:100%;height:560px}
#controls{display:flex;gap:10px;align-items:center;margin:6px 0;font-size:14px}
#slider{flex:1}button{min-width:64px}
"""


def page(tl: Timeline, *, script_src: str | None = None, title: str | None = None) -> str:
    """The animation page as HTML text.

    Parameters
    ----------
    tl : Timeline
        The frames to show.
    script_src : str, optional
        Address of a shared plotly.js, relative to the page; by default the script is
        written into the page (self-contained).
    title : str, optional
        Heading of the page; by default the run's scenario and plant.

    Returns
    -------
    str
        A complete HTML document.
    """
    data = animation_data(tl)
    heading = title or f"Animation: {tl.title}"
    notes = [tl.status, f"{tl.frames} frames at {tl.fps:g} frames/s, speed {tl.speed:g}x"]
    if tl.rebuilt:
        notes.append(
            "the plant lacks " + ", ".join(tl.rebuilt) + ": rebuilt from the rates, or zero"
        )
    if script_src is None:
        plotly_tag = "<script>" + plotly_js() + "</script>"
    else:
        plotly_tag = f"<script src='{html.escape(script_src)}'></script>"
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    speeds = [0.1, 0.25, 0.5, 1, 2, 4]
    options = "".join(f"<option value='{s:g}'>{s:g}x</option>" for s in speeds)
    return "\n".join(
        [
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
            f"<meta name='generator' content='{SIGNATURE}'>",
            f"<title>{html.escape(heading)}</title>",
            f"<style>{_CSS}</style>",
            plotly_tag,
            "</head><body>",
            f"<h1>{html.escape(heading)}</h1>",
            f"<p class='meta'>{html.escape('; '.join(notes))}</p>",
            "<div id='scene'></div>",
            "<div id='controls'><button id='play' type='button'>Play</button>",
            "<input id='slider' type='range' min='0' max='0' step='1' value='0' aria-label='time'>",
            "<span id='tlabel'></span><label>speed <select id='speed'>"
            f"{options}</select></label></div>",
            "<div id='plots'></div>",
            f"<script type='application/json' id='animation-data'>{blob}</script>",
            "<script>" + _player_js() + "</script>",
            "</body></html>",
        ]
    )


def write_html(tl: Timeline, path: str | Path, **kwargs: Any) -> Path:
    """Write :func:`page` to ``path`` (written whole to a temporary name, then renamed)."""
    p = Path(path)
    text = page(tl, **kwargs)
    tmp = p.with_name(p.name + ".part")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(p)
    return p
