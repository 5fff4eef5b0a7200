"""Assemble the reproduction report: one section per part of the thesis.

Each module named in :data:`SECTIONS` (in :mod:`unicyclist.report.sections`) has a
function ``build(ctx: ReportContext) -> Section``. The builder runs them in order, shows
progress, and writes ``index.html`` (a page that a browser opens from disk), the figures
under ``figures/`` and ``values.json`` (every published number beside the computed one).
"""

from __future__ import annotations

import html
import importlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unicyclist.atomic import replacing, write_text
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.report.values import Comparison

__all__ = [
    "SECTIONS",
    "Figure",
    "Report",
    "ReportContext",
    "Section",
    "build_report",
]

# Section modules in report order. Each later issue adds its chapter here.
SECTIONS: list[str] = [
    "chapter3",
    "chapter4",
    "appendix1",
    "time_responses",
    "chapter5",
    "chapter6",
    "animations",
    "robustness",
]


@dataclass(frozen=True)
class Figure:
    """A figure file (path relative to the report folder) with its title and caption."""

    path: str
    title: str
    caption: str = ""


@dataclass
class Section:
    """One part of the report."""

    id: str
    title: str
    intro: str = ""
    """HTML fragment shown under the title."""
    comparisons: list[Comparison] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    blocks: list[str] = field(default_factory=list)
    """Further HTML fragments (tables, equations), shown after the comparisons."""


@dataclass
class ReportContext:
    """What every section needs: the robot, the design choices and where to write."""

    params: Parameters
    spec: DesignSpec
    out_dir: Path
    quick: bool = False
    """Cheaper settings for tests (coarser grids, shorter simulations)."""

    @property
    def fig_dir(self) -> Path:
        d = self.out_dir / "figures"
        d.mkdir(parents=True, exist_ok=True)
        return d

    def savefig(self, fig: Any, name: str, title: str, caption: str = "") -> Figure:
        """Save a matplotlib figure as ``figures/NAME.png``, close it, return its record."""
        import matplotlib.pyplot as plt

        path = self.fig_dir / f"{name}.png"
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        plt.close(fig)
        return Figure(path=f"figures/{name}.png", title=title, caption=caption)


@dataclass
class Report:
    """The written report: its sections and where it lies."""

    sections: list[Section]
    out_dir: Path

    @property
    def comparisons(self) -> list[Comparison]:
        return [c for s in self.sections for c in s.comparisons]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {"match": 0, "misprint": 0, "read-off-plot": 0, "differs": 0}
        for c in self.comparisons:
            out[c.verdict] += 1
        return out

    @property
    def index(self) -> Path:
        return self.out_dir / "index.html"


def build_report(
    out_dir: str | Path,
    params: Parameters,
    spec: DesignSpec,
    *,
    sections: list[str] | None = None,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> Report:
    """Build every section, write ``index.html`` and ``values.json``, return the report."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = ReportContext(params=params, spec=spec, out_dir=out, quick=quick)
    built: list[Section] = []
    for name in sections if sections is not None else SECTIONS:
        if progress:
            progress(name)
        module = importlib.import_module(f"unicyclist.report.sections.{name}")
        built.append(module.build(ctx))
    report = Report(sections=built, out_dir=out)
    values = [c.to_dict() for c in report.comparisons]
    write_text(out / "values.json", json.dumps(_finite(values), indent=1, allow_nan=False))
    write_text(report.index, _html(report, params))
    return report


def _finite(obj: Any) -> Any:
    """JSON has no NaN or infinity: write them as strings so nothing is lost."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, dict) and set(v) == {"re", "im"}:
        re, im = v["re"], v["im"]
        return f"{re:.4g}{'+' if im >= 0 else '-'}{abs(im):.4g}j"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return html.escape(str(v))


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{border-bottom:2px solid #333}h2{margin-top:2em;border-bottom:1px solid #aaa}
table{border-collapse:collapse;margin:1em 0;font-size:90%;width:100%}
td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top;text-align:left}
th{background:#eee}
.match{background:#e6f4e6}.misprint{background:#fff4d6}.read-off-plot{background:#e8eefc}
.differs{background:#fde2e2}
figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:90%;color:#444}
.summary span{display:inline-block;margin-right:1.5em;padding:2px 8px;border-radius:4px}
code,pre{background:#f6f6f6}
"""


def _html(report: Report, params: Parameters) -> str:
    counts = report.counts()
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<title>unicyclist: reproduction of the thesis</title>",
        f"<style>{_CSS}</style>",
        # MathJax is optional: equations stay readable as TeX source when offline.
        "</head><body>",
        "<h1>Dynamics and control of an autonomous unicycle: reproduction report</h1>",
        "<p>Every number the thesis publishes beside what <code>unicyclist</code> computes "
        "for the same robot, and every figure regenerated. Verdicts: <b>match</b> (within "
        "the printed rounding), <b>misprint</b> (the print contradicts the thesis's own "
        "model; the note says how), <b>read-off-plot</b> (approximate by nature), "
        "<b>differs</b> (explained in the note).</p>",
        "<p class='summary'>",
    ]
    for k, v in counts.items():
        parts.append(f"<span class='{k}'>{k}: {v}</span>")
    parts.append("</p><h2>Contents</h2><ul>")
    for s in report.sections:
        parts.append(f"<li><a href='#{s.id}'>{html.escape(s.title)}</a></li>")
    parts.append("</ul>")
    parts.append("<details><summary>Robot parameters used</summary><table>")
    for name, value in params.to_dict().items():
        parts.append(f"<tr><td>{name}</td><td>{value:g}</td></tr>")
    parts.append("</table></details>")
    for s in report.sections:
        parts.append(f"<h2 id='{s.id}'>{html.escape(s.title)}</h2>")
        if s.intro:
            parts.append(s.intro)
        if s.comparisons:
            parts.append(
                "<table><tr><th>id</th><th>section</th><th>quantity</th><th>published</th>"
                "<th>computed</th><th>tol</th><th>verdict</th><th>note</th></tr>"
            )
            for c in s.comparisons:
                parts.append(
                    f"<tr class='{c.verdict}'><td>{html.escape(c.id)}</td>"
                    f"<td>{html.escape(c.section)}</td><td>{html.escape(c.quantity)}</td>"
                    f"<td>{_fmt(c.published)}</td><td>{_fmt(c.computed)}</td>"
                    f"<td>{c.tolerance:g}</td><td>{c.verdict}</td>"
                    f"<td>{html.escape(c.note)}</td></tr>"
                )
            parts.append("</table>")
        parts.extend(s.blocks)
        for f in s.figures:
            parts.append(
                f"<figure><img src='{html.escape(f.path)}' alt='{html.escape(f.title)}'>"
                f"<figcaption><b>{html.escape(f.title)}</b> {html.escape(f.caption)}"
                "</figcaption></figure>"
            )
    # Marks on <body> how many figures loaded, for a headless browser check.
    parts.append(
        "<script>window.addEventListener('load',function(){var im=document.images,ok=0;"
        "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}"
        "document.body.setAttribute('data-images-loaded',ok);"
        "document.body.setAttribute('data-images-total',im.length);});</script>"
    )
    parts.append("</body></html>")
    return "\n".join(parts)
