"""Where a campaign's chunks run: a local Dask cluster or an existing scheduler.

The local cluster (:func:`dask_client` without a scheduler) is one single-threaded worker
process per core listening on 127.0.0.1 only, with no dashboard and no HTTP pages (its
HTTP server listens on a free loopback port, so that a taken port 8787 costs nothing),
speaking TLS with certificates made for it alone, so that no other local process can
reach its scheduler. An existing scheduler (``--scheduler``) is reached over ``tcp://`` or ``tls://`` only; off
this machine it needs Dask's TLS security unless ``insecure``; every wait for it (to
connect, for a first worker, for any worker while chunks wait) has a bound and says what
it waits for.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from unicyclist.studies.campaign.spec import CampaignError, CampaignSpec

__all__ = [
    "DEFAULT_WAIT",
    "check_scheduler",
    "check_workers",
    "dask_client",
    "execute",
    "max_workers",
]

DEFAULT_WAIT = 60.0
"""Seconds to wait for a scheduler to answer and for its first worker."""


def max_workers() -> int:
    """Most local worker processes: four per core."""
    return 4 * (os.cpu_count() or 1)


def check_workers(workers: Any) -> int | None:
    """``workers`` checked: None (one per core) or an integer from 1 to :func:`max_workers`."""
    if workers is None:
        return None
    top = max_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= top:
        raise CampaignError(
            f"--workers {workers!r}: expected an integer from 1 to {top} "
            f"(four per core on this machine)"
        )
    return workers


def check_scheduler(address: str, insecure: bool) -> Any:
    """The Dask security to connect to ``address`` with.

    A loopback address needs none. Any other needs TLS (a ``tls://`` address and Dask's
    ``distributed.comm.tls`` client certificate and CA configured), unless ``insecure``.

    Raises
    ------
    CampaignError
        For a protocol other than tcp:// and tls://, or an address off this machine
        without TLS security and without ``insecure``.
    """
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.security import Security

    try:
        scheme, loc = parse_address(address)
        host = parse_host_port(loc, default_port=8786)[0] if scheme in ("tcp", "tls") else ""
    except (ValueError, TypeError) as exc:
        raise CampaignError(f"--scheduler {address!r}: not a Dask address ({exc})") from None
    if scheme not in ("tcp", "tls"):
        raise CampaignError(
            f"--scheduler {address!r}: protocol {scheme!r} is not supported; "
            "give tcp://HOST:PORT or tls://HOST:PORT"
        )
    sec = Security()
    if _loopback(host):
        return sec
    tls_ready = scheme == "tls" and bool(
        getattr(sec, "tls_client_cert", None) and getattr(sec, "tls_ca_file", None)
    )
    if tls_ready or insecure:
        return sec
    raise CampaignError(
        f"--scheduler {address!r} is off this machine and Dask TLS security is not configured "
        "(a tls:// address with distributed.comm.tls.ca-file and client cert/key): any "
        "process that reaches it can run code on the workers; configure TLS (see the "
        "README) or pass --insecure on a trusted network"
    )


def _loopback(host: str) -> bool:
    if host in ("localhost", "localhost.localdomain", "ip6-localhost"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _say(message: str) -> None:
    print(f"unicyclist: {message}", file=sys.stderr, flush=True)


class _LostWorkerNoise(logging.Filter):
    """Drops asyncio's "Task exception was never retrieved" for Dask's internal
    ``AllExit``: when a worker dies while a result is gathered, the abandoned gather
    tasks are collected later (often after the campaign's own error, at exit), and their
    traceback would bury the one line that says what happened."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return type(exc).__name__ != "AllExit" or not type(exc).__module__.startswith("distributed")


_NOISE = _LostWorkerNoise()


def _quiet_lost_workers() -> None:
    log = logging.getLogger("asyncio")
    if _NOISE not in log.filters:
        log.addFilter(_NOISE)


@contextmanager
def _remote(scheduler: str, insecure: bool, wait: float) -> Iterator[Any]:
    from distributed import Client

    sec = check_scheduler(scheduler, insecure)
    _quiet_lost_workers()
    _say(f"connecting to the Dask scheduler at {scheduler} (waiting up to {wait:g} s)")
    try:
        client = Client(scheduler, security=sec, timeout=f"{wait}s")
    except (OSError, TimeoutError) as exc:
        raise CampaignError(
            f"--scheduler {scheduler!r}: no scheduler answered within "
            f"{wait:g} s ({type(exc).__name__}); is it running and "
            "reachable?"
        ) from None
    with client:
        if not client.scheduler_info().get("workers"):
            _say(f"waiting up to {wait:g} s for a worker to join {scheduler}")
            try:
                client.wait_for_workers(1, timeout=wait)
            except (OSError, TimeoutError):
                raise CampaignError(
                    f"--scheduler {scheduler!r} has no workers (none joined "
                    f"in {wait:g} s); start some with 'dask worker "
                    f"{scheduler}'"
                ) from None
        yield client


@contextmanager
def dask_client(
    scheduler: str | None = None,
    workers: int | None = None,
    insecure: bool = False,
    wait: float = DEFAULT_WAIT,
) -> Iterator[Any]:
    """A ``distributed.Client``: on the scheduler at ``scheduler`` (checked by
    :func:`check_scheduler`; connecting and waiting for a first worker bounded by
    ``wait`` seconds), or on a new local cluster of ``workers`` single-threaded worker
    processes (default: one per core) on 127.0.0.1 without dashboard, closed on exit. The
    local cluster speaks TLS with certificates made for it alone, so that only its own
    workers and client can reach its scheduler."""
    import dask
    from distributed import Client, LocalCluster

    _quiet_lost_workers()
    if scheduler:
        with _remote(scheduler, insecure, wait) as client:
            yield client
        return
    n = check_workers(workers) or os.cpu_count() or 1
    config = {
        "distributed.worker.daemon": False,
        "distributed.admin.tick.limit": "10s",
        "distributed.scheduler.http.routes": [],
        "distributed.worker.http.routes": [],
    }
    # TLS with certificates made for this cluster alone (in memory, handed to its own
    # workers and client): another process on this machine cannot talk to the scheduler
    from distributed.security import Security

    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            protocol="tls://",
            security=Security.temporary(),
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
            scheduler_port=0,
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        )
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _killed(spec: CampaignSpec, c: int, run: int | None) -> CampaignError:
    lo, hi = spec.chunk_range(c)
    what = (
        f"the C controller {spec.controller[2:]!r}"
        if spec.controller.startswith("c:")
        else (f"the controller {spec.controller!r}")
    )
    who = (
        f"run {run} (chunk {c}, runs {lo}..{hi - 1})"
        if run is not None
        else f"chunk {c} (runs {lo}..{hi - 1})"
    )
    see = f"--rerun {run} shows it" if run is not None else "--rerun one of those runs to see which"
    return CampaignError(
        f"{who} ended the Dask worker that ran it, every time it was tried: {what} crashed "
        f"the process; {see} (the committed chunks are kept)"
    )


def _culprit(client: Any, config: dict[str, Any], lo: int, hi: int, wait: float) -> int | None:
    """The run of ``lo..hi-1`` that ends its worker, found by bisection (each half ridden
    as its own task; about log2 of the chunk's size more crashes), or None when no part
    of the chunk crashes alone (then the crash needs the runs together)."""
    from distributed import KilledWorker

    from unicyclist.studies.campaign.runs import run_chunk

    def crashes(a: int, b: int) -> bool:
        fut = client.submit(run_chunk, config, a, b, pure=False)
        try:
            _result(client, fut, wait)
        except KilledWorker:
            return True
        finally:
            fut.release()
        return False

    while hi - lo > 1:
        mid = (lo + hi) // 2
        if crashes(lo, mid):
            hi = mid
        elif crashes(mid, hi):
            lo = mid
        else:
            return None
    return lo


_POLL = 5.0
"""Seconds between looks at the scheduler's workers while no chunk completes."""


def _still_served(client: Any, idle_since: float | None, wait: float) -> float | None:
    """None while the scheduler has workers; else since when it has none, or an error
    once that is longer than ``wait`` seconds."""
    if client.scheduler_info().get("workers"):
        return None
    now = time.monotonic()
    idle_since = now if idle_since is None else idle_since
    if now - idle_since > wait:
        raise CampaignError(
            f"the Dask scheduler has had no workers for {wait:g} s while chunks wait to run; "
            "the committed chunks are kept: start workers and rerun the command to resume"
        )
    return idle_since


def _result(client: Any, fut: Any, wait: float) -> Any:
    """A finished future's result; its data may sit on a worker that has just died, and
    is then computed again: bounded like any wait for workers."""
    idle: float | None = None
    while True:
        try:
            return fut.result(timeout=_POLL)
        except TimeoutError:
            idle = _still_served(client, idle, wait)


def execute(
    client: Any,
    spec: CampaignSpec,
    todo: list[int],
    commit: Callable[[int, dict[str, Any]], None],
    wait: float = DEFAULT_WAIT,
) -> None:
    """Submit chunks with a bounded window and ``commit`` each as it completes; a
    scheduler left without workers for ``wait`` seconds ends the campaign (resumable)."""
    from distributed import KilledWorker
    from distributed import wait as first_done

    from unicyclist.studies.campaign.runs import run_chunk

    config = spec.task_config()
    nw = max(1, len(client.scheduler_info().get("workers", {})))
    window = 2 * nw + 2
    pending = list(reversed(todo))
    chunk_of: dict[str, int] = {}

    def submit() -> Any:
        c = pending.pop()
        lo, hi = spec.chunk_range(c)
        fut = client.submit(run_chunk, config, lo, hi, key=f"ride-{spec.key}-{c}", pure=False)
        chunk_of[fut.key] = c
        return fut

    running = {submit() for _ in range(min(window, len(pending)))}
    idle: float | None = None
    while running:
        try:
            finished, _ = first_done(list(running), timeout=_POLL, return_when="FIRST_COMPLETED")
        except TimeoutError:
            idle = _still_served(client, idle, wait)
            continue
        idle = None
        for fut in sorted(finished, key=lambda f: chunk_of[f.key]):
            running.discard(fut)
            c = chunk_of.pop(fut.key)
            try:
                cols = _result(client, fut, wait)
            except KilledWorker:
                lo, hi = spec.chunk_range(c)
                raise _killed(spec, c, _culprit(client, config, lo, hi, wait)) from None
            fut.release()
            commit(c, cols)
            if pending:
                running.add(submit())
