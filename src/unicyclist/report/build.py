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
from importlib import resources
from pathlib import Path
from typing import Any

from unicyclist.atomic import replacing, write_text
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.verify.values import Comparison

__all__ = [
    "SECTIONS",
    "Figure",
    "Report",
    "ReportContext",
    "Section",
    "build_report",
]

# Section modules in report order; a new part of the report adds its module here.
SECTIONS: list[str] = [
    "chapter3",
    "chapter4",
    "appendix1",
    "time_responses",
    "chapter5",
    "chapter6",
    "animations",
    "robustness",
    "robust_riding",
    "your_robot",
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
    """A published or computed value as text (the template escapes it)."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, dict) and set(v) == {"re", "im"}:
        re, im = v["re"], v["im"]
        return f"{re:.4g}{'+' if im >= 0 else '-'}{abs(im):.4g}j"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _html(report: Report, params: Parameters) -> str:
    """The report page from the package's template (autoescaped; the sections' intros
    and blocks are HTML fragments they built with their own escaping)."""
    import jinja2
    import markupsafe

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("unicyclist.report", "templates"),
        autoescape=jinja2.select_autoescape(["html", "html.j2"], default_for_string=True),
        keep_trailing_newline=True,
    )
    env.filters["value"] = _fmt
    # the standard library's escaping (``&#x27;`` for an apostrophe), as the sections use
    env.filters["text"] = lambda v: markupsafe.Markup(html.escape(str(v), quote=True))
    css = (resources.files("unicyclist.report") / "templates" / "report.css").read_text(
        encoding="utf-8"
    )
    return env.get_template("report.html.j2").render(
        css=css,
        counts=report.counts(),
        sections=report.sections,
        parameters=params.to_dict(),
    )
