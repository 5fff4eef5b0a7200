"""``unicyclist campaign``: a Monte Carlo campaign of rides on Dask, resumable.

``unicyclist campaign SPEC.toml --out DIR`` runs (or resumes) the campaign into DIR;
``--example`` prints a commented spec; ``--rerun RUN_ID`` runs one campaign run again with
full histories into ``DIR/rerun-RUN_ID/``.

Before any work: the spec is checked whole, DIR must be new, empty or this command's own
campaign folder (``--force`` allows another folder; the input spec is never among the
files replaced), a folder holding another campaign is refused saying what changed
(``--restart`` discards its runs), and options that do not apply together are refused.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]

_WRITES = ("spec.toml", "campaign.json", "summary.json", "index.html", "runs.parquet", ".lock")


def _wait_arg(text: str) -> float:
    from unicyclist.cli.checks import positive_arg

    v = positive_arg(text)
    if v > 86400:
        raise argparse.ArgumentTypeError(f"{text!r} s: expected at most 86400 (a day)")
    return v


def _int_arg(text: str) -> int:
    t = text.strip()
    if not t.lstrip("+-").isdigit() or len(t) > 18:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(t)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "campaign",
        help="Monte Carlo campaign of rides, holds or missions on Dask: success rates and maps",
        description="Run the rides (scenario ride), holds at rest (scenario "
        "station-keeping) or missions (scenario mission) of a campaign spec (see "
        "--example) on a local Dask "
        "cluster or an existing one, committing each chunk of runs to DIR/runs.parquet; "
        "rerunning the same command resumes. Writes DIR/summary.json and DIR/index.html.",
    )
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="campaign spec")
    p.add_argument("--out", metavar="DIR", help="campaign folder")
    p.add_argument("--example", action="store_true", help="print a commented example spec")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler, tcp:// or tls:// (default: a local "
        "cluster on loopback)",
    )
    p.add_argument(
        "--workers",
        type=_int_arg,
        metavar="N",
        help="worker processes of the local cluster (default: the number of cores; at most "
        "four per core)",
    )
    p.add_argument(
        "--insecure",
        action="store_true",
        help="allow a --scheduler off this machine without Dask TLS security",
    )
    p.add_argument(
        "--wait",
        type=_wait_arg,
        metavar="SECONDS",
        help="how long to wait for the --scheduler to answer and for its first worker (default 60)",
    )
    p.add_argument(
        "--rerun",
        type=_int_arg,
        metavar="RUN_ID",
        help="run one campaign run again with full histories into DIR/rerun-RUN_ID/",
    )
    p.add_argument(
        "--restart",
        action="store_true",
        help="DIR holds another campaign (a changed spec, robot, design or firmware): "
        "discard its runs and start this one",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a folder this command did not write (its spec.toml, summary.json "
        "and index.html are replaced)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _check_options(args: argparse.Namespace) -> None:
    """Refuse options that would be ignored."""
    from unicyclist.studies.campaign.cluster import check_workers
    from unicyclist.studies.campaign.spec import CampaignError

    if not args.spec:
        raise CampaignError("name a campaign spec (unicyclist campaign --example prints one)")
    if not args.out:
        raise CampaignError("--out DIR is required: the campaign folder")
    if args.rerun is not None:
        for flag, given in (
            ("--workers", args.workers is not None),
            ("--scheduler", bool(args.scheduler)),
            ("--restart", args.restart),
            ("--wait", args.wait is not None),
        ):
            if given:
                raise CampaignError(
                    f"{flag} does not apply to --rerun, which runs one run in this process; drop it"
                )
    if args.scheduler is None:
        for flag, given in (("--insecure", args.insecure), ("--wait", args.wait is not None)):
            if given:
                raise CampaignError(
                    f"{flag} applies to --scheduler only (the local cluster "
                    "listens on this machine's loopback); drop it"
                )
    elif args.workers is not None:
        raise CampaignError(
            "--workers sizes the local cluster; with --scheduler the "
            "scheduler's own workers run the campaign; drop one of them"
        )
    check_workers(args.workers)


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _check_out(args: argparse.Namespace, spec_path: Path) -> Path:
    """The campaign folder, checked before any work (see the module)."""
    from unicyclist.atomic import check_target, result_kind
    from unicyclist.studies.campaign.spec import CampaignError
    from unicyclist.studies.campaign.store import KIND

    out = check_target(args.out, "--out", kind=KIND, force=args.force)
    own = result_kind(out) == KIND
    for name in _WRITES:
        target = out / name
        inside = _same(spec_path, target) or (
            target.is_dir() and spec_path.resolve().is_relative_to(target.resolve())
        )
        if inside and not (own and name == "spec.toml"):
            raise CampaignError(
                f"the spec {str(spec_path)!r} is the file {str(target)!r} that the campaign "
                f"writes into --out {args.out!r}; give another --out"
            )
    return out


def run(args: argparse.Namespace) -> int:
    from unicyclist.studies.campaign.spec import EXAMPLE, load_campaign

    if args.example:
        sys.stdout.write(EXAMPLE)
        return 0
    _check_options(args)
    spec_path = Path(args.spec)
    spec = load_campaign(spec_path)
    out = _check_out(args, spec_path)
    if args.rerun is not None:
        return _rerun(spec, out, args.rerun)
    from unicyclist.studies.campaign.cluster import DEFAULT_WAIT
    from unicyclist.studies.campaign.driver import run_campaign

    res = run_campaign(
        spec,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        insecure=args.insecure,
        progress=False if args.no_progress else None,
        restart=args.restart,
        wait=args.wait or DEFAULT_WAIT,
    )
    s = res.summary["success"]
    print(
        json.dumps(
            {
                "out": str(res.out),
                "controller": spec.controller,
                "runs": res.summary["runs_committed"],
                "runs_invalid": res.summary.get("runs_invalid", 0),
                "chunks_run": res.ran_chunks,
                "chunks_skipped": res.skipped_chunks,
                "chunks_recomputed": {str(c): why for c, why in res.recomputed.items()},
                "files_left_out": res.stray,
                "success_rate": s["rate"],
                "wilson95": s["wilson95"],
                "failure_causes": res.summary["failure_causes"],
                "seconds": round(res.seconds, 2),
                "files": [
                    str(res.out / f)
                    for f in ("spec.toml", "runs.parquet", "summary.json", "index.html")
                ],
            },
            indent=1,
        )
    )
    return 0


def _finite_or_none(v: Any) -> Any:
    return v if not isinstance(v, float) or math.isfinite(v) else None


def _rerun(spec: Any, out: Path, run_id: int) -> int:
    import matplotlib.pyplot as plt

    from unicyclist import atomic
    from unicyclist.report.scenario_figures import plot_scenario
    from unicyclist.sim import scenarios
    from unicyclist.studies.campaign.runs import outcome_of, rerun
    from unicyclist.studies.campaign.store import CampaignStore

    store = CampaignStore(out)
    if (out / "campaign.json").exists():
        with store.writer():
            store.check_identity(spec)
    result = rerun(spec, run_id)
    dest = out / f"rerun-{run_id}"
    dest.mkdir(parents=True, exist_ok=True)
    if spec.scenario == "ride":
        fig = plot_scenario(scenarios.get("ride"), {spec.plant: result})
    elif spec.scenario in ("mission", "stop-and-hold"):
        from unicyclist.sim.scenarios.mission import mission_figure

        fig = mission_figure(scenarios.get("mission"), {spec.plant: result})
    else:
        from unicyclist.sim.scenarios.station import result_figure

        fig = result_figure(scenarios.get(spec.scenario), {spec.plant: result})
    png = dest / f"{spec.scenario}.png"
    with atomic.replacing(png) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    with atomic.replacing(dest / "data.csv") as tmp:
        result.to_csv(tmp)
    with atomic.replacing(dest / "data.nc") as tmp:
        result.to_netcdf(tmp)
    with atomic.replacing(dest / "events.json") as tmp:
        result.write_events(tmp)
    if spec.scenario == "ride":
        ride = result.metadata["ride"]
        final = ride["wheel_speed"] + ride["speed_step"]
        outcome = outcome_of(result.summary, spec.success, final)
    else:
        outcome = result.metadata["campaign_run"]["outcome"]
    values = {
        k: _finite_or_none(float(v)) for k, v in result.metadata["campaign_run"]["values"].items()
    }
    print(
        json.dumps(
            {
                "run_id": run_id,
                "values": values,
                "outcome": outcome,
                "files": [
                    str(png),
                    str(dest / "data.csv"),
                    str(dest / "data.nc"),
                    str(dest / "events.json"),
                ],
            },
            indent=1,
        )
    )
    return 0
