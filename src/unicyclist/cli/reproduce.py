"""``unicyclist reproduce``: the report that puts the thesis's numbers beside ours."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from unicyclist.cli.common import add_params_option, announce_compilation, params_from, spec_from

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce the thesis: every published number and figure beside ours",
        description="Write DIR/index.html, its figures and DIR/values.json, comparing "
        "every number the thesis publishes with what this project computes.",
    )
    p.add_argument(
        "--out", metavar="DIR", default="report", help="output folder (default: report/)"
    )
    add_params_option(p)
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument("--quick", action="store_true", help="coarser grids and shorter runs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from unicyclist.report.build import SECTIONS, build_report

    params, spec = params_from(args), spec_from(args)
    out = Path(args.out)
    announce_compilation()
    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]reproduce[/bold] {task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
        disable=not console.is_terminal,
    ) as progress:
        task = progress.add_task("", total=len(SECTIONS))
        done = {"n": 0}

        def step(name: str) -> None:
            if done["n"]:
                progress.advance(task)
            done["n"] += 1
            progress.update(task, description=name)

        report = build_report(out, params, spec, quick=args.quick, progress=step)
        progress.advance(task)
    c = report.counts()
    total = sum(c.values())
    print(
        f"{total} published numbers: {c['match']} match, {c['misprint']} misprints, "
        f"{c['read-off-plot']} read off plots, {c['differs']} differ (explained in the notes)"
    )
    print(f"report: {report.index}")
    print(f"values: {out / 'values.json'}")
    sys.stdout.flush()
    return 0
