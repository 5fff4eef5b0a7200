"""Report section: three runs as interactive 3-D animations.

Riding the full nonlinear model through a turn and a speed change (``ride-turn``), the
bang-bang heading controller of figure 6.6.1 against stick-slip friction, and a fall (the
10 degree roll error of figure 4.7.2.1.1 on the full model). Each is a page under
``animations/`` that loads one shared copy of plotly's JavaScript, shown in the report in
a frame; frames are taken at 20 per second of simulated time, which keeps each page's
data to a few hundred kilobytes.
"""

from __future__ import annotations

import html
import shutil
from pathlib import Path

from unicyclist.animation.html import plotly_js, write_html
from unicyclist.animation.timeline import timeline
from unicyclist.report.build import ReportContext, Section
from unicyclist.sim import scenarios

__all__ = ["ANIMATIONS", "FPS", "build"]

FPS = 20.0
"""Frames per second of simulated time in the report's animations."""

ANIMATIONS: tuple[tuple[str, str, str, str], ...] = (
    (
        "ride-turn",
        "ride-turn",
        "full",
        "Both LQG controllers riding the full nonlinear model: a heading command of 1.5 rad "
        "at 2 s, then a wheel-speed command at half time. The robot leans into the turn "
        "(roll) and pitches forward to speed up.",
    ),
    (
        "bang-bang",
        "fig-6.6.1",
        "full",
        "Figure 6.6.1's gain-scheduled bang-bang heading controller against stick-slip yaw "
        "friction: short turntable torque pulses (the turntable's red sector jumps) break "
        "the wheel free and walk the heading to the command.",
    ),
    (
        "fall",
        "fig-4.7.2.1.1",
        "full",
        "A fall: the linear roll/yaw LQR of figure 4.7.2.1.1 from a 10 degree roll error on "
        "the full nonlinear model. The turntable's reaction spins the robot up in yaw, the "
        "terms the linear design neglects take over, and the roll passes 45 degrees.",
    ),
)
"""(page name, scenario, plant, caption)."""


def _copy_plotly(folder: Path) -> str:
    """Write plotly.js once into ``folder``; return its name."""
    name = "plotly.min.js"
    path = folder / name
    tmp = folder / (name + ".part")
    tmp.write_text(plotly_js(), encoding="utf-8")
    shutil.move(tmp, path)
    return name


def build(ctx: ReportContext) -> Section:
    sec = Section(
        id="animations",
        title="Animations: riding, the bang-bang controller and a fall, in 3-D",
        intro=(
            "<p>Each run drawn from the robot's parameters: the wheel (radius r_w, a red "
            "mark on its rim and four spokes show it turning), the frame's mast up to the "
            "turntable (length l_t) inside a translucent box with the frame's mass and "
            "principal inertias, and the turntable as the uniform disc with its mass and "
            "spin inertia (a red sector shows it turning). The green line is the wheel's "
            "contact track. Left: the ground view, following the robot; right: the view "
            "turning with its heading, over a grid fixed to the ground. Play, drag the "
            "slider or click a plot to move in time; the speed menu slows the run down. "
            "The same pages come from <code>unicyclist animate RUN</code> for any run of "
            "<code>unicyclist simulate --out RUN</code>.</p>"
        ),
    )
    folder = ctx.out_dir / "animations"
    folder.mkdir(parents=True, exist_ok=True)
    js = _copy_plotly(folder)
    for page_name, scenario, plant, caption in ANIMATIONS:
        sc = scenarios.get(scenario)
        duration = min(sc.duration, 10.0) if ctx.quick else None
        result = scenarios.run(scenario, ctx.params, ctx.spec, plant=plant, duration=duration)
        tl = timeline(result, fps=FPS, params=ctx.params)
        title = f"{sc.title} ({plant} plant)"
        write_html(tl, folder / f"{page_name}.html", script_src=js, title=title)
        src = f"animations/{page_name}.html"
        sec.blocks.append(
            f"<h3>{html.escape(title)}</h3><p>{html.escape(caption)} Run: "
            f"{html.escape(tl.status)}; {tl.frames} frames. "
            f"<a href='{src}'>Open on its own page</a>.</p>"
            f"<iframe src='{src}' title='{html.escape(title)}' loading='lazy' "
            "style='width:100%;height:1160px;border:1px solid #ddd'></iframe>"
        )
    return sec
