"""``unicyclist campaign``: a Monte Carlo campaign of rides on Dask, resumable.

``unicyclist campaign SPEC.toml --out DIR`` runs (or resumes) the campaign into DIR;
``--example`` prints a commented spec; ``--rerun RUN_ID`` runs one campaign run again with
full histories into ``DIR/rerun-RUN_ID/``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "campaign",
        help="Monte Carlo campaign of rides on Dask: success rates and maps",
        description="Run the rides of a campaign spec (see --example) on a local Dask "
        "cluster or an existing one, committing each chunk of runs to DIR/runs.parquet; "
        "rerunning the same command resumes. Writes DIR/summary.json and DIR/index.html.",
    )
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="campaign spec")
    p.add_argument("--out", metavar="DIR", help="campaign folder")
    p.add_argument("--example", action="store_true", help="print a commented example spec")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler (default: a local cluster on loopback)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: the number of cores)",
    )
    p.add_argument(
        "--insecure",
        action="store_true",
        help="allow a scheduler off this machine without Dask TLS security",
    )
    p.add_argument(
        "--rerun",
        type=int,
        metavar="RUN_ID",
        help="run one campaign run again with full histories into DIR/rerun-RUN_ID/",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from unicyclist.studies.campaign_spec import EXAMPLE, CampaignError, load_campaign

    if args.example:
        sys.stdout.write(EXAMPLE)
        return 0
    if not args.spec:
        raise CampaignError("name a campaign spec (unicyclist campaign --example prints one)")
    if not args.out:
        raise CampaignError("--out DIR is required: the campaign folder")
    if args.workers is not None and args.workers < 1:
        raise CampaignError(f"--workers {args.workers}: expected a positive integer")
    spec = load_campaign(args.spec)
    if args.rerun is not None:
        return _rerun(spec, Path(args.out), args.rerun)
    from unicyclist.studies.campaign import run_campaign

    res = run_campaign(
        spec,
        args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        insecure=args.insecure,
        progress=False if args.no_progress else None,
    )
    s = res.summary["success"]
    print(
        json.dumps(
            {
                "out": str(res.out),
                "controller": spec.controller,
                "runs": res.summary["runs_committed"],
                "chunks_run": res.ran_chunks,
                "chunks_skipped": res.skipped_chunks,
                "success_rate": s["rate"],
                "wilson95": s["wilson95"],
                "failure_causes": res.summary["failure_causes"],
                "seconds": round(res.seconds, 2),
                "files": [str(res.out / f) for f in
                          ("spec.toml", "runs.parquet", "summary.json", "index.html")],
            },
            indent=1,
        )
    )  # fmt: skip
    return 0


def _rerun(spec: object, out: Path, run_id: int) -> int:
    import matplotlib.pyplot as plt

    from unicyclist.sim import scenarios
    from unicyclist.sim.figures import plot_scenario
    from unicyclist.studies.campaign import CampaignStore, outcome_of, rerun
    from unicyclist.studies.campaign_spec import CampaignSpec

    assert isinstance(spec, CampaignSpec)
    store = CampaignStore(out)
    if (out / "campaign.json").exists():
        with store.writer():
            store.check_identity(spec)
    result = rerun(spec, run_id)
    dest = out / f"rerun-{run_id}"
    dest.mkdir(parents=True, exist_ok=True)
    fig = plot_scenario(scenarios.get("ride"), {spec.plant: result})
    png = dest / "ride.png"
    fig.savefig(png, dpi=110, bbox_inches="tight")
    plt.close(fig)
    result.to_csv(dest / "data.csv")
    result.to_netcdf(dest / "data.nc")
    result.write_events(dest / "events.json")
    ride = result.metadata["ride"]
    final = ride["wheel_speed"] + ride["speed_step"]
    print(
        json.dumps(
            {
                "run_id": run_id,
                "values": result.metadata["campaign_run"]["values"],
                "outcome": outcome_of(result.summary, spec.success, final),
                "files": [str(png), str(dest / "data.csv"), str(dest / "data.nc"),
                          str(dest / "events.json")],
            },
            indent=1,
        )
    )  # fmt: skip
    return 0
