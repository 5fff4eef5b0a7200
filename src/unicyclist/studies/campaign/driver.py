"""Run or resume a campaign: check the folder, run the chunks not yet committed (on Dask
or in this process), commit each, then write the summary and the page."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unicyclist import atomic
from unicyclist.studies.campaign.cluster import (
    DEFAULT_WAIT,
    check_scheduler,
    check_workers,
    dask_client,
    execute,
)
from unicyclist.studies.campaign.report import write_report
from unicyclist.studies.campaign.runs import run_chunk
from unicyclist.studies.campaign.spec import CampaignSpec, check_sizes
from unicyclist.studies.campaign.store import CampaignStore, Scan
from unicyclist.studies.campaign.summary import summarise

__all__ = ["CampaignResult", "run_campaign"]


@dataclass
class CampaignResult:
    """What one invocation did."""

    out: Path
    runs: int
    ran_chunks: int
    skipped_chunks: int
    seconds: float
    """Wall time of the whole invocation, s."""
    compute_seconds: float
    """Wall time from the first task submitted to the last chunk committed, s."""
    summary: dict[str, Any]
    recomputed: dict[int, str] = field(default_factory=dict)
    """Chunks whose part was damaged or another campaign's -> why (recomputed)."""
    stray: list[str] = field(default_factory=list)
    """Files in ``runs.parquet/`` that are no part of this campaign (left out)."""


def _progress(enabled: bool | None) -> Any:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)
    show = console.is_terminal if enabled is None else enabled
    return Progress(
        TextColumn("campaign"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} runs"),
        TimeRemainingColumn(),
        console=console,
        disable=not show,
    )


def _warn(message: str) -> None:
    print(f"unicyclist: warning: {message}", file=sys.stderr, flush=True)


def _report_scan(store: CampaignStore, scan: Scan, warn: Callable[[str], None]) -> None:
    for c, why in sorted(scan.corrupt.items()):
        warn(f"{store.part(c)} {why}: recomputing chunk {c}")
    if scan.stray:
        shown = ", ".join(scan.stray[:5]) + (
            f" and {len(scan.stray) - 5} more" if len(scan.stray) > 5 else ""
        )
        warn(f"{store.parts} holds files that are no part of this campaign ({shown}): left out")


def run_campaign(
    spec: CampaignSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    insecure: bool = False,
    progress: bool | None = None,
    client: Any = None,
    inline: bool = False,
    restart: bool = False,
    wait: float = DEFAULT_WAIT,
) -> CampaignResult:
    """Run (or resume) a campaign into ``out``.

    Parameters
    ----------
    spec
        The checked spec (:func:`unicyclist.studies.campaign.spec.load_campaign`).
    out
        Campaign folder; committed chunks found there are skipped (after
        :meth:`CampaignStore.scan` has checked them).
    scheduler, workers, insecure, wait
        An existing Dask scheduler's address (default: a local cluster of ``workers``
        processes), whether one off this machine may be used without TLS, and the
        seconds to wait for it, for its first worker, and for any worker while chunks
        wait to run.
    progress
        Show a progress bar (default: when standard error is a terminal).
    client
        An existing ``distributed.Client`` to use instead (scheduler and workers ignored).
    inline
        Run the chunks in this process instead, one after the other, each on all of
        numba's threads (no Dask; the same rows, for small campaigns where starting
        worker processes would cost more than the runs).
    restart
        Discard the runs of another campaign found in ``out`` instead of refusing it.

    Returns
    -------
    CampaignResult

    Raises
    ------
    CampaignError
        For a folder holding another campaign or in use, an insecure or unreachable
        scheduler, sizes past the memory rule, or a chunk that kills its workers.
    """
    check_workers(workers)
    if scheduler:
        check_scheduler(scheduler, insecure)
    check_sizes(spec, workers=1 if inline or scheduler else (workers or os.cpu_count() or 1))
    store = CampaignStore(out)
    t0 = time.perf_counter()
    with store.writer():
        store.check_identity(spec, restart=restart)
        scan = store.scan(spec)
        _report_scan(store, scan, _warn)
        done = scan.done
        todo = (c for c in range(spec.chunks) if c not in done)
        t_compute = 0.0
        n_todo = spec.chunks - len(done)
        if n_todo:
            done_runs = sum(spec.chunk_range(c)[1] - spec.chunk_range(c)[0] for c in done)
            with _progress(progress) as bar:
                task = bar.add_task("runs", total=spec.runs, completed=done_runs)

                def commit(c: int, cols: dict[str, Any]) -> None:
                    store.commit(c, cols, spec.key)
                    lo, hi = spec.chunk_range(c)
                    bar.update(task, advance=hi - lo)

                t1 = time.perf_counter()
                if inline:
                    config = spec.task_config()
                    for c in todo:
                        commit(
                            c, run_chunk(config, *spec.chunk_range(c), threads=os.cpu_count() or 1)
                        )
                elif client is not None:
                    execute(client, spec, list(todo), commit, wait)
                else:
                    with dask_client(scheduler, workers, insecure, wait) as cl:
                        t1 = time.perf_counter()  # the cluster is up
                        execute(cl, spec, list(todo), commit, wait)
                t_compute = time.perf_counter() - t1
        summary = summarise(store, spec)
        atomic.write_text(store.out / "summary.json", json.dumps(summary, indent=1))
        write_report(store, spec, summary)
    return CampaignResult(
        out=store.out,
        runs=spec.runs,
        ran_chunks=n_todo,
        skipped_chunks=len(done),
        seconds=time.perf_counter() - t0,
        compute_seconds=t_compute,
        summary=summary,
        recomputed=dict(scan.corrupt),
        stray=list(scan.stray),
    )
