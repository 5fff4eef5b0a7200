"""``unicyclist reproduce``: the report that puts the thesis's numbers beside ours.

The report folder is built beside ``--out`` and swapped in whole when complete
(:mod:`unicyclist.atomic`), under a lock that keeps a second run out
(:mod:`unicyclist.outlock`): a kill leaves the previous report, complete.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from unicyclist.atomic import recover, staged_folder
from unicyclist.cli.checks import check_not_input, check_out_folder
from unicyclist.cli.common import add_params_option, announce_compilation, params_from, spec_from
from unicyclist.errors import CommandLineError
from unicyclist.outlock import output_lock

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce the thesis: every published number and figure beside ours",
        description="Write DIR/index.html, its figures and DIR/values.json, comparing "
        "every number the thesis publishes with what this project computes.",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default="report",
        help="output folder (default: report/); replaced whole when the report is complete",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an --out folder that holds files 'reproduce' did not write",
    )
    add_params_option(p)
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument("--quick", action="store_true", help="coarser grids and shorter runs")
    p.add_argument(
        "--sections",
        metavar="LIST",
        help="build only these report sections, comma-separated (default: all; "
        "'--sections list' names them)",
    )
    p.set_defaults(func=run)


def _sections(text: str | None) -> list[str] | None:
    from unicyclist.report.build import SECTIONS

    if text is None:
        return None
    if text.strip() == "list":
        print("\n".join(SECTIONS))
        return []
    chosen = [s.strip() for s in text.split(",") if s.strip()]
    for s in chosen:
        if s not in SECTIONS:
            raise CommandLineError(
                f"--sections: no report section {s!r}; sections: {', '.join(SECTIONS)}"
            )
    if not chosen:
        raise CommandLineError("--sections is empty; name at least one section")
    return [s for s in SECTIONS if s in chosen]


def run(args: argparse.Namespace) -> int:
    sections = _sections(args.sections)
    if sections == []:
        return 0
    params, spec = params_from(args), spec_from(args)
    check_not_input(args.out, {"--params": args.params, "--design": args.design})
    out = check_out_folder(args.out, kind="report", force=args.force)
    with output_lock(out):
        recover(out)
        check_out_folder(str(out), kind="report", force=args.force)
        with staged_folder(out, "report") as stage:
            report = _build(stage, params, spec, args.quick, sections)
    c = report.counts()
    total = sum(c.values())
    print(
        f"{total} published numbers: {c['match']} match, {c['misprint']} misprints, "
        f"{c['read-off-plot']} read off plots, {c['differs']} differ (explained in the notes)"
    )
    print(f"report: {out / 'index.html'}")
    print(f"values: {out / 'values.json'}")
    sys.stdout.flush()
    return 0


def _build(stage: Path, params: Any, spec: Any, quick: bool, sections: list[str] | None) -> Any:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from unicyclist.report.build import SECTIONS, build_report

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
        task = progress.add_task("", total=len(sections or SECTIONS))
        done = {"n": 0}

        def step(name: str) -> None:
            if done["n"]:
                progress.advance(task)
            done["n"] += 1
            progress.update(task, description=name)

        report = build_report(stage, params, spec, sections=sections, quick=quick, progress=step)
        progress.advance(task)
    return report
