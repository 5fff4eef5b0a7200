"""Monte Carlo campaigns: thousands of rides on Dask, resumable, exact, with a success map.

A campaign (spec: :mod:`unicyclist.studies.campaign_spec`) runs the ``ride`` scenario
``runs`` times with the quantities of its ``[vary]`` table drawn per run. The work is
cut into chunks of ``chunk`` consecutive run ids; each chunk is one Dask task of plain
data (:func:`run_chunk`: the task config and a run-id range), in which the worker
rebuilds the simulation (robot, design, controller; cached per worker process) and runs
the compiled batch kernel over the chunk. The driver commits each chunk's rows as one
parquet file written atomically, so that

* rerunning the same command on the same folder skips the committed chunks (resume);
* the dataset sorted by ``run_id`` is the same bit for bit after a resume, with 1 or N
  workers, or on a cluster: a run's randomness comes from ``(seed, run_id)`` alone and
  runs do not interact;
* a worker lost mid-campaign costs only its tasks, which Dask runs again elsewhere.

By default the tasks run on a :class:`distributed.LocalCluster` of one single-threaded
worker process per core, listening on the loopback interface only. ``scheduler`` connects
to an existing cluster instead; an address off this machine is refused unless Dask's TLS
security is configured (or ``insecure`` is given), because a Dask worker runs whatever
its clients send.

Outputs in the campaign folder: ``spec.toml`` (the spec as run), ``campaign.json`` (what
determines the dataset, for resume checks), ``runs.parquet/`` (the dataset, one file per
chunk), ``summary.json`` (success rates with 95 % Wilson intervals overall and per band
of each varied quantity, failure causes) and ``index.html`` (success maps, failure
causes, worst cases with the command that reruns each with full histories).
"""

from __future__ import annotations

import base64
import html
import io
import ipaddress
import json
import math
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist.studies.campaign_spec import CampaignError, CampaignSpec, Success

__all__ = [
    "OUTCOMES",
    "ROW_FIELDS",
    "CampaignResult",
    "CampaignStore",
    "check_scheduler",
    "dask_client",
    "rerun",
    "run_campaign",
    "run_chunk",
    "summarise",
    "wilson",
    "write_report",
]

OUTCOMES = ("ok", "fall_roll", "fall_pitch", "nonfinite", "tracking", "invalid")
"""Outcome of a run: rode and tracked; fell in roll or pitch (|angle| past the loop's
limit); non-finite state; stayed up but missed a tracking tolerance; ``invalid``: the
drawn robot parameters describe no physical robot (not run)."""

ROW_FIELDS: tuple[str, ...] = (
    "outcome",
    "t_fall",  # s, NaN when it did not fall
    "max_abs_roll",  # rad
    "max_abs_pitch",  # rad
    "heading_error",  # rad, mean |psi_c - psi| over the last settle_time (a run that fell:
    #                   over the part of that window it reached; NaN if it fell before)
    "speed_error",  # rad/s, mean |Omega_c - Omega|, likewise
    "final_wheel_speed",  # rad/s
    "max_torque_wheel",  # N m, largest |Gamma_w command|
    "max_torque_turntable",  # N m, largest |Gamma_t command|
    "saturated_fraction",  # of samples with a command at its limit
    "stuck_fraction",  # of samples with the yaw friction stuck
    "stick_slip_events",  # friction mode changes
)
"""Columns of the dataset after ``run_id``, ``seed`` and the varied quantities."""

_STATUS = {0: "ok", 10: "fall_pitch", 11: "fall_roll", 12: "nonfinite"}


# ------------------------------------------------------------------ worker side

_WORKER_SIMS: dict[str, Any] = {}


def _nominal_simulation(config: dict[str, Any]) -> Any:
    """The campaign's simulation at nominal conditions, built once per worker process."""
    key = config["key"]
    cached = _WORKER_SIMS.get(key)
    if cached is None:
        import tomli_w

        from unicyclist.design.spec import loads_spec
        from unicyclist.params import Parameters
        from unicyclist.sim.actuators import ActuatorConfig
        from unicyclist.sim.loop import LoopSettings
        from unicyclist.sim.scenarios.ride import RideConditions, build_ride
        from unicyclist.sim.sensors import SensorConfig

        params = Parameters.from_dict(dict(config["params"]), source="campaign parameters")
        spec = loads_spec(tomli_w.dumps(config["design"]), source="campaign design")
        W = spec.lateral.wheel_speed
        sim = build_ride(
            params,
            spec,
            RideConditions(wheel_speed=W),
            controller=_base_rider(config["controller"]),
            plant=config["plant"],
            duration=config["duration"],
            sensors=SensorConfig(**config["sensors"]),
            actuators=ActuatorConfig(**config["actuators"]),
            settings=LoopSettings(sample_period=spec.sample_period,
                                  settle_time=config["success"]["settle_time"]),
            seed=0,
            speeds=tuple(config["speeds"]),
        )  # fmt: skip
        sim = _with_firmware(sim, config["controller"])
        _WORKER_SIMS.clear()
        cached = _WORKER_SIMS[key] = (sim, params)
    return cached


def _spec_of(config: dict[str, Any]) -> CampaignSpec:
    """A CampaignSpec view of a task config (for its draws and defaults)."""
    import tomli_w

    from unicyclist.design.spec import loads_spec
    from unicyclist.params import Parameters
    from unicyclist.studies.campaign_spec import Distribution

    vary = {}
    for k, t in config["vary"].items():
        kind, v = next(iter(t.items()))
        vary[k] = Distribution(kind, tuple(v) if isinstance(v, list) else (v,))
    return CampaignSpec(
        scenario=config["scenario"], controller=config["controller"], plant=config["plant"],
        params_source="", design_source="", runs=config["runs"], seed=config["seed"],
        duration=config["duration"], sensors_source=None, actuators_source=None,
        chunk=config["chunk"], vary=vary, success=Success(**config["success"]),
        params=Parameters.from_dict(dict(config["params"])),
        design=loads_spec(tomli_w.dumps(config["design"])), sensors=None,  # type: ignore[arg-type]
        actuators=None,  # type: ignore[arg-type]
    )  # fmt: skip


def _conditions(spec: CampaignSpec, values: dict[str, float]) -> Any:
    from unicyclist.sim.scenarios.ride import RideConditions

    def v(name: str) -> float:
        return values[name] if name in values else spec.nominal(name)

    return RideConditions(
        wheel_speed=v("wheel_speed"), roll0_deg=v("roll0_deg"), pitch0_deg=v("pitch0_deg"),
        heading_step=v("heading_step"), heading_time=v("heading_time"),
        speed_step=v("speed_step"), speed_time=v("speed_time"),
    )  # fmt: skip


def _robot(spec: CampaignSpec, values: dict[str, float]) -> Any:
    """The drawn robot, or None when the draw is not a physical robot."""
    from unicyclist.errors import UnicyclistError

    changes = {k[7:]: v for k, v in values.items() if k.startswith("params.")}
    if not changes:
        return spec.params
    try:
        return spec.params.replace(**changes)
    except UnicyclistError:
        return None


def run_chunk(config: dict[str, Any], lo: int, hi: int, threads: int = 1) -> dict[str, Any]:
    """Run campaign runs ``lo`` to ``hi - 1`` (a Dask task: plain data in and out).

    Parameters
    ----------
    config
        :meth:`CampaignSpec.task_config`.
    lo, hi
        Run-id range.
    threads
        numba threads of the batch kernel (1 in a Dask worker: the workers are the
        parallelism).

    Returns
    -------
    dict
        Column name to list or array, one entry per run, in run-id order.
    """
    import numba

    from unicyclist.sim import batch
    from unicyclist.sim.scenarios.ride import ride_initial_state, ride_references

    numba.set_num_threads(min(threads, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1))))
    sim, _nominal = _nominal_simulation(config)
    spec = _spec_of(config)
    ids = np.arange(lo, hi, dtype=np.int64)
    n = ids.size
    draws = [spec.draw(int(i)) for i in ids]
    seeds = np.array([s for _, s in draws], dtype=np.int64)
    cols: dict[str, Any] = {"run_id": ids, "seed": seeds}
    for k in spec.varied:
        cols[k] = np.array([d[k] for d, _ in draws], dtype=float)
    robots = [_robot(spec, d) for d, _ in draws]
    valid = np.array([r is not None for r in robots])
    conds = [_conditions(spec, d) for d, _ in draws]
    kin = np.array([d.get("friction", spec.nominal("friction")) for d, _ in draws])
    ratio = np.array([d.get("stiction_ratio", spec.nominal("stiction_ratio")) for d, _ in draws])
    kin = np.maximum(kin, 0.0)
    ratio = np.maximum(ratio, 1.0)
    out = np.full((n, len(sim_fields())), np.nan)
    idx = np.flatnonzero(valid)
    if idx.size:
        T = sim.settings.sample_period
        X0 = np.array([ride_initial_state(sim.plant, conds[i]) for i in idx])
        R = np.array([ride_references(sim.controller.reference_names, conds[i], sim.n_steps, T)
                      for i in idx])  # fmt: skip
        varies_robot = any(k.startswith("params.") for k in spec.varied)
        b = batch.run_batch(
            sim,
            kinematic=kin[idx],
            stiction=kin[idx] * ratio[idx],
            seeds=seeds[idx],
            params=[robots[i] for i in idx] if varies_robot else None,
            initial=X0,
            references=R,
            progress=False,
        )
        out[idx] = b.summary
    cols.update(_rows(out, valid, conds, spec.success, sim))
    return cols


def sim_fields() -> tuple[str, ...]:
    from unicyclist.sim.engine import SUMMARY_FIELDS

    return SUMMARY_FIELDS


def _rows(out: Any, valid: Any, conds: list[Any], success: Success, sim: Any) -> dict[str, Any]:
    f = {name: out[:, i] for i, name in enumerate(sim_fields())}
    status = np.nan_to_num(f["status"], nan=-1).astype(int)
    he = f["settled_heading_error"]
    se = f["settled_speed_error"]
    final = np.array([c.final_speed for c in conds])
    missed = ~(he <= success.heading_error) | ~(se <= success.speed_tolerance(final))
    outcome = []
    for i in range(status.size):
        if not valid[i]:
            outcome.append("invalid")
        elif status[i] != 0:
            outcome.append(_STATUS.get(int(status[i]), "nonfinite"))
        else:
            outcome.append("tracking" if missed[i] else "ok")
    fell = status > 0
    names = sim.plant.input_names

    def cmd(name: str) -> Any:
        j = names.index(name) if name in names else -1
        return f[f"max_abs_command_{j}"] if j in (0, 1) else np.full(status.size, np.nan)

    return {
        "outcome": outcome,
        "t_fall": np.where(fell, f["t_end"], np.nan),
        "max_abs_roll": f["max_abs_roll"],
        "max_abs_pitch": f["max_abs_pitch"],
        "heading_error": he,
        "speed_error": se,
        "final_wheel_speed": f["final_wheel_speed"],
        "max_torque_wheel": cmd("Gamma_w"),
        "max_torque_turntable": cmd("Gamma_t"),
        "saturated_fraction": f["saturated_fraction"],
        "stuck_fraction": f["stuck_fraction"],
        "stick_slip_events": f["stick_slip_events"],
    }


# ------------------------------------------------------------------ the store


class CampaignStore:
    """A campaign folder: one writer at a time, chunks committed atomically."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.parts = self.out / "runs.parquet"

    @contextmanager
    def writer(self) -> Iterator[CampaignStore]:
        """Hold the folder's lock (another campaign writing there is an error)."""
        from filelock import FileLock, Timeout

        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CampaignError(f"cannot create campaign folder {str(self.out)!r}: {exc}") from None
        lock = FileLock(str(self.out / ".lock"))
        try:
            lock.acquire(timeout=0)
        except Timeout:
            raise CampaignError(
                f"another campaign is writing to {str(self.out)!r}; wait for it or use "
                "another --out"
            ) from None
        try:
            for stale in self.parts.glob(".part-*.tmp-*"):  # left by a killed writer
                stale.unlink(missing_ok=True)
            yield self
        finally:
            lock.release()

    def part(self, c: int) -> Path:
        return self.parts / f"part-{c:06d}.parquet"

    def committed(self) -> set[int]:
        done = set()
        for p in self.parts.glob("part-*.parquet"):
            try:
                done.add(int(p.stem.split("-")[1]))
            except ValueError:
                continue
        return done

    def check_identity(self, spec: CampaignSpec) -> None:
        """Record the campaign in a new folder; refuse a folder holding another one."""
        path = self.out / "campaign.json"
        ident = spec.identity()
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise CampaignError(f"cannot read {str(path)!r}: {exc}") from None
            if old != json.loads(json.dumps(ident)):
                diff = _first_difference(old, json.loads(json.dumps(ident)))
                raise CampaignError(
                    f"{str(self.out)!r} holds a different campaign ({diff}); rerun its own "
                    "spec to resume it, or use another --out"
                )
            return
        _atomic_write(self.out / "spec.toml", spec.to_toml().encode())
        _atomic_write(path, json.dumps(ident, indent=1, sort_keys=True).encode())

    def commit(self, c: int, columns: dict[str, Any]) -> None:
        """Write one chunk's rows (temporary name, fsync, rename)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(columns)
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf, compression="zstd")
        _atomic_write(self.part(c), buf.getvalue().to_pybytes())

    def read(self, columns: list[str] | None = None) -> Any:
        """The dataset as a pandas DataFrame sorted by run_id."""
        import pyarrow.parquet as pq

        files = sorted(self.parts.glob("part-*.parquet"))
        if not files:
            raise CampaignError(f"{str(self.out)!r} holds no committed runs")
        import pyarrow as pa

        table = pa.concat_tables([pq.read_table(f, columns=columns) for f in files])
        return table.to_pandas().sort_values("run_id", kind="stable").reset_index(drop=True)


def _first_difference(a: Any, b: Any, path: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}{k} only in {'the new spec' if k in b else 'the folder'}"
            if a[k] != b[k]:
                return _first_difference(a[k], b[k], f"{path}{k}.")
    return f"{path.rstrip('.')}: {a!r} there, {b!r} now"


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# ------------------------------------------------------------------ the engine


def check_scheduler(address: str, insecure: bool) -> Any:
    """The Dask security to connect to ``address`` with.

    A loopback address needs none. Any other needs TLS (a ``tls://`` address and Dask's
    ``distributed.comm.tls`` client certificate and CA configured), unless ``insecure``.

    Raises
    ------
    CampaignError
        For an address off this machine without TLS security and without ``insecure``.
    """
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.security import Security

    try:
        scheme, loc = parse_address(address)
        host = parse_host_port(loc, default_port=8786)[0] if scheme in ("tcp", "tls") else ""
    except (ValueError, TypeError) as exc:
        raise CampaignError(f"--scheduler {address!r}: not a Dask address ({exc})") from None
    if scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss"):
        raise CampaignError(f"--scheduler {address!r}: unknown protocol {scheme!r}")
    sec = Security()
    if scheme == "inproc" or _loopback(host):
        return sec
    tls_ready = scheme in ("tls", "wss") and bool(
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


@contextmanager
def dask_client(
    scheduler: str | None = None, workers: int | None = None, insecure: bool = False
) -> Iterator[Any]:
    """A ``distributed.Client``: on the scheduler at ``scheduler`` (checked by
    :func:`check_scheduler`), or on a new local cluster of ``workers`` single-threaded
    worker processes (default: one per core) listening on 127.0.0.1 only, closed on exit."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        sec = check_scheduler(scheduler, insecure)
        with Client(scheduler, security=sec, timeout="30s") as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.worker.daemon": False, "distributed.admin.tick.limit": "10s"}):
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, silence_logs=logging.CRITICAL, scheduler_port=0,
        )  # fmt: skip
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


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


def _progress(total: int, done: int, enabled: bool | None) -> Any:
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
) -> CampaignResult:
    """Run (or resume) a campaign into ``out``.

    Parameters
    ----------
    spec
        The checked spec (:func:`unicyclist.studies.campaign_spec.load_campaign`).
    out
        Campaign folder; committed chunks found there are skipped.
    scheduler
        Address of an existing Dask scheduler (default: a local cluster).
    workers
        Local cluster size (default: this machine's cores).
    insecure
        Allow a scheduler off this machine without TLS.
    progress
        Show a progress bar (default: when standard error is a terminal).
    client
        An existing ``distributed.Client`` to use instead (scheduler and workers ignored).
    inline
        Run the chunks in this process instead, one after the other, each on all of
        numba's threads (no Dask; the same rows, for small campaigns where starting
        worker processes would cost more than the runs).

    Returns
    -------
    CampaignResult

    Raises
    ------
    CampaignError
        For a folder holding another campaign or in use, or an insecure scheduler.
    """
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise CampaignError(f"--workers {workers!r}: expected a positive integer")
    if scheduler:
        check_scheduler(scheduler, insecure)
    store = CampaignStore(out)
    t0 = time.perf_counter()
    with store.writer():
        store.check_identity(spec)
        done = store.committed()
        todo = [c for c in range(spec.chunks) if c not in done]
        t_compute = 0.0
        if todo:
            config = spec.task_config()
            done_runs = sum(spec.chunk_range(c)[1] - spec.chunk_range(c)[0] for c in done)
            with _progress(spec.runs, done_runs, progress) as bar:
                task = bar.add_task("runs", total=spec.runs, completed=done_runs)
                t1 = time.perf_counter()
                if inline:
                    for c in todo:
                        lo, hi = spec.chunk_range(c)
                        store.commit(c, run_chunk(config, lo, hi, threads=os.cpu_count() or 1))
                        bar.update(task, advance=hi - lo)
                elif client is not None:
                    _execute(client, spec, config, todo, store, bar, task)
                else:
                    with dask_client(scheduler, workers, insecure) as cl:
                        t1 = time.perf_counter()  # the cluster is up
                        _execute(cl, spec, config, todo, store, bar, task)
                t_compute = time.perf_counter() - t1
        summary = summarise(store, spec)
        _atomic_write(store.out / "summary.json", json.dumps(summary, indent=1).encode())
        write_report(store, spec, summary)
    return CampaignResult(
        out=store.out, runs=spec.runs, ran_chunks=len(todo), skipped_chunks=len(done),
        seconds=time.perf_counter() - t0, compute_seconds=t_compute, summary=summary,
    )  # fmt: skip


def _execute(
    client: Any, spec: CampaignSpec, config: dict[str, Any], todo: list[int],
    store: CampaignStore, bar: Any, task: Any,
) -> None:  # fmt: skip
    """Submit chunks with a bounded window and commit each as it completes."""
    from distributed import as_completed

    nw = max(1, len(client.scheduler_info().get("workers", {})))
    window = 2 * nw + 2
    pending = list(reversed(todo))

    def submit() -> Any:
        c = pending.pop()
        lo, hi = spec.chunk_range(c)
        fut = client.submit(run_chunk, config, lo, hi, key=f"ride-{spec.key}-{c}", pure=False)
        chunk_of[fut.key] = c
        return fut

    chunk_of: dict[str, int] = {}
    ac = as_completed([submit() for _ in range(min(window, len(pending)))])
    for fut in ac:
        c = chunk_of.pop(fut.key)
        cols = fut.result()
        fut.release()
        store.commit(c, cols)
        lo, hi = spec.chunk_range(c)
        bar.update(task, advance=hi - lo)
        if pending:
            ac.add(submit())


# ------------------------------------------------------------------ summary


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n ((nan, nan) for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, mid - half)
    hi = 1.0 if k == n else min(1.0, mid + half)
    return lo, hi


def _rate(ok: Any) -> dict[str, Any]:
    n = int(ok.size)
    k = int(ok.sum())
    lo, hi = wilson(k, n)
    return {
        "runs": n,
        "ok": k,
        "rate": k / n if n else None,
        "wilson95": [lo, hi] if n else None,
    }


def _bands(spec: CampaignSpec, name: str, values: Any, bins: int = 5) -> list[tuple[float, float]]:
    d = spec.vary[name]
    if d.kind == "values":
        return [(v, v) for v in sorted(set(d.args))]
    lo, hi = (d.args if d.kind == "uniform" else (float(np.min(values)), float(np.max(values))))
    if hi <= lo:
        return [(lo, hi)]
    edges = np.linspace(lo, hi, bins + 1)
    return [(float(edges[i]), float(edges[i + 1])) for i in range(bins)]


def _in_band(values: Any, band: tuple[float, float], last: bool) -> Any:
    lo, hi = band
    if lo == hi:
        return values == lo
    return (values >= lo) & ((values <= hi) if last else (values < hi))


def summarise(store: CampaignStore, spec: CampaignSpec) -> dict[str, Any]:
    """Success rates (95 % Wilson intervals) overall and per band, failure causes."""
    df = store.read(["run_id", "outcome", *spec.varied])
    ok = (df["outcome"] == "ok").to_numpy()
    causes = {o: int((df["outcome"] == o).sum()) for o in OUTCOMES}
    bands: dict[str, list[dict[str, Any]]] = {}
    for name in spec.varied:
        v = df[name].to_numpy()
        rows = []
        bs = _bands(spec, name, v)
        for i, b in enumerate(bs):
            m = _in_band(v, b, i == len(bs) - 1)
            rows.append({"lo": b[0], "hi": b[1], **_rate(ok[m])})
        bands[name] = rows
    return {
        "campaign": spec.key,
        "controller": spec.controller,
        "plant": spec.plant,
        "runs_planned": spec.runs,
        "runs_committed": len(df),
        "complete": len(df) == spec.runs,
        "success": _rate(ok),
        "failure_causes": causes,
        "bands": bands,
        "criteria": spec.success.to_dict(),
    }


# ------------------------------------------------------------------ report


def _png(fig: Any) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _label(spec: CampaignSpec, name: str) -> str:
    from unicyclist.studies.campaign_spec import QUANTITIES

    unit = QUANTITIES.get(name, ("",))[0] if not name.startswith("params.") else ""
    return f"{name} ({unit})" if unit else name


def success_map(df: Any, spec: CampaignSpec, x: str, y: str, bins: int | None = None) -> Any:
    """Figure: success rate over bins of two varied quantities (runs per cell written in)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = (df["outcome"] == "ok").to_numpy(float)
    if bins is None:  # about ten runs per cell, 3 to 12 bins per axis
        bins = int(min(12, max(3, math.sqrt(len(df) / 10))))
    xv, yv = df[x].to_numpy(), df[y].to_numpy()

    def edges(v: Any, name: str) -> Any:
        if spec.vary[name].kind == "values":
            u = np.unique(v)
            if u.size == 1:
                return np.array([u[0] - 0.5, u[0] + 0.5])
            mids = 0.5 * (u[1:] + u[:-1])
            return np.concatenate([[2 * u[0] - mids[0]], mids, [2 * u[-1] - mids[-1]]])
        return np.linspace(np.min(v), np.max(v), bins + 1)

    ex, ey = edges(xv, x), edges(yv, y)
    n, _, _ = np.histogram2d(xv, yv, bins=[ex, ey])
    k, _, _ = np.histogram2d(xv, yv, bins=[ex, ey], weights=ok)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / n, np.nan)
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    mesh = ax.pcolormesh(ex, ey, rate.T, vmin=0.0, vmax=1.0, cmap="RdYlGn", shading="flat")
    if n.size <= 100:
        for i in range(n.shape[0]):
            for j in range(n.shape[1]):
                if n[i, j] > 0:
                    ax.text(0.5 * (ex[i] + ex[i + 1]), 0.5 * (ey[j] + ey[j + 1]),
                            f"{int(n[i, j])}", ha="center", va="center", fontsize=6)  # fmt: skip
    fig.colorbar(mesh, ax=ax, label="success rate")
    ax.set_xlabel(_label(spec, x))
    ax.set_ylabel(_label(spec, y))
    ax.set_title(f"{spec.controller}: rides that succeed (runs per cell written in)", fontsize=9)
    return fig


def _band_row(b: dict[str, Any]) -> str:
    band = f"{b['lo']:.3g}" if b["lo"] == b["hi"] else f"{b['lo']:.3g} – {b['hi']:.3g}"
    rate = "" if b["rate"] is None else f"{b['rate']:.1%}"
    ci = "" if b["wilson95"] is None else f"{b['wilson95'][0]:.1%} – {b['wilson95'][1]:.1%}"
    return f"<tr><td>{band}</td><td>{b['runs']}</td><td>{rate}</td><td>{ci}</td></tr>"


def _worst_row(r: Any, varied: list[str], command: str) -> str:
    t = "" if math.isnan(r["t_fall"]) else f"{r['t_fall']:.2f}"
    vals = "".join(f"<td>{r[v]:.3g}</td>" for v in varied)
    return (
        f"<tr><td>{int(r['run_id'])}</td><td>{html.escape(str(r['outcome']))}</td><td>{t}</td>"
        f"{vals}<td><code>{html.escape(command)}</code></td></tr>"
    )


def _worst(df: Any, count: int = 10) -> Any:
    bad = df[df["outcome"] != "ok"].copy()
    fell = bad["t_fall"].notna()
    bad["_rank"] = np.where(fell, bad["t_fall"], 1e9 - bad["heading_error"].fillna(0))
    return bad.sort_values(["_rank", "run_id"]).head(count)


def rerun_command(store: CampaignStore, run_id: int) -> str:
    """The command that reruns one campaign run with full histories."""
    import shlex

    spec_path = store.out / "spec.toml"
    return (
        f"unicyclist campaign {shlex.quote(str(spec_path))} --out {shlex.quote(str(store.out))}"
        f" --rerun {int(run_id)}"
    )


def write_report(store: CampaignStore, spec: CampaignSpec, summary: dict[str, Any]) -> Path:
    """Write ``index.html``: overall rate, success maps, failure causes, worst cases."""
    df = store.read()
    first = ["wheel_speed", "friction"]
    order = [v for v in first if v in spec.varied] + [v for v in spec.varied if v not in first]
    cont = [v for v in order if len(np.unique(df[v].to_numpy())) > 1]
    pairs = [(a, b) for i, a in enumerate(cont) for b in cont[i + 1 :]][:6]
    imgs = [
        f'<figure><img alt="success map {html.escape(a)} by {html.escape(b)}" '
        f'src="data:image/png;base64,{_png(success_map(df, spec, a, b))}"></figure>'
        for a, b in pairs
    ]
    s = summary["success"]
    ci = s["wilson95"] or [math.nan, math.nan]
    rows = "".join(
        f"<tr><td>{html.escape(o)}</td><td>{c}</td><td>{c / max(len(df), 1):.1%}</td></tr>"
        for o, c in summary["failure_causes"].items()
        if c
    )
    band_html = []
    for name, bands in summary["bands"].items():
        cells = "".join(_band_row(b) for b in bands)
        band_html.append(
            f"<h3>{html.escape(_label(spec, name))}</h3><table><tr><th>band</th><th>runs</th>"
            f"<th>success</th><th>95 % Wilson</th></tr>{cells}</table>"
        )
    worst = _worst(df)
    wrows = "".join(
        _worst_row(r, spec.varied, rerun_command(store, int(r["run_id"])))
        for _, r in worst.iterrows()
    )
    vhead = "".join(f"<th>{html.escape(_label(spec, v))}</th>" for v in spec.varied)
    page = f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>Campaign {html.escape(spec.controller)} on the {html.escape(spec.plant)} plant</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:2px 8px;
font-size:90%}}figure{{display:inline-block;margin:.3em}}code{{font-size:85%}}</style></head><body>
<h1>Campaign: {html.escape(spec.controller)} riding the {html.escape(spec.plant)} plant</h1>
<p>{summary['runs_committed']} of {spec.runs} runs of {spec.duration:g} s (seed {spec.seed}).
Success (no fall, settled heading error ≤ {spec.success.heading_error:g} rad and wheel-speed
error ≤ max({spec.success.speed_error:g} rad/s, {spec.success.speed_error_relative:.0%} of the
commanded speed) over the last {spec.success.settle_time:g} s):
<b>{(s['rate'] or 0):.1%}</b> (95 % Wilson interval {ci[0]:.1%} – {ci[1]:.1%}).</p>
<h2>Success maps</h2>{''.join(imgs) or '<p>(fewer than two quantities vary)</p>'}
<h2>Failure causes</h2><table><tr><th>outcome</th><th>runs</th><th>share</th></tr>{rows}</table>
<h2>Success per band</h2>{''.join(band_html)}
<h2>Worst cases</h2><p>Falls first, earliest first; each command reruns the run with full
histories (figure, data.csv, data.nc).</p>
<table><tr><th>run</th><th>outcome</th><th>t_fall (s)</th>{vhead}<th>rerun</th></tr>{wrows}</table>
<p>Spec as run: <code>spec.toml</code>; dataset: <code>runs.parquet/</code>; numbers:
<code>summary.json</code>.</p></body></html>
"""
    path = store.out / "index.html"
    _atomic_write(path, page.encode())
    return path


# ------------------------------------------------------------------ one run again


def rerun(spec: CampaignSpec, run_id: int) -> Any:
    """Run one campaign run again with full histories.

    Returns
    -------
    SimulationResult
        With the run's conditions, robot, friction and noise seed; its summary is the
        one the campaign recorded for that run.

    Raises
    ------
    CampaignError
        For a run id outside the campaign, or a run whose drawn robot is not physical.
    """
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import simulate
    from unicyclist.sim.scenarios.ride import build_ride

    if isinstance(run_id, bool) or not 0 <= run_id < spec.runs:
        raise CampaignError(f"--rerun {run_id!r}: expected a run id in 0..{spec.runs - 1}")
    values, seed = spec.draw(run_id)
    robot = _robot(spec, values)
    if robot is None:
        raise CampaignError(f"run {run_id} drew a robot that is not physical: {values}")
    kin = max(values.get("friction", spec.nominal("friction")), 0.0)
    ratio = max(values.get("stiction_ratio", spec.nominal("stiction_ratio")), 1.0)
    sim = build_ride(
        robot, spec.design, _conditions(spec, values), controller=_base_rider(spec.controller),
        plant=spec.plant, duration=spec.duration,
        friction=YawFriction(kinematic=kin, stiction=kin * ratio), sensors=spec.sensors,
        actuators=spec.actuators, settings=spec.settings(), seed=seed,
        speeds=spec.speeds(), design_params=spec.params,
    )  # fmt: skip
    sim = _with_firmware(sim, spec.controller)
    sim.metadata["campaign_run"] = {"run_id": run_id, "values": values, "campaign": spec.key}
    return simulate(sim)


def _base_rider(controller: str) -> str:
    """The riding controller a ride is built with: compiled firmware (``c:DIR``) replaces
    a fixed-gain LQG's place in the loop, reading the same references."""
    return "fixed" if controller.startswith("c:") else controller


def _with_firmware(sim: Any, controller: str) -> Any:
    """``sim`` with the compiled C controller of ``c:DIR`` in the loop, if asked for."""
    if not controller.startswith("c:"):
        return sim
    from unicyclist.export.compiled import with_c_controller

    return with_c_controller(sim, controller)


def outcome_of(summary: dict[str, float], success: Success, final_speed: float) -> str:
    """The outcome of one run from its summary metrics (as the campaign classifies it)."""
    status = int(summary["status"])
    if status != 0:
        return _STATUS.get(status, "nonfinite")
    he, se = summary["settled_heading_error"], summary["settled_speed_error"]
    if he <= success.heading_error and se <= float(success.speed_tolerance(final_speed)):
        return "ok"
    return "tracking"


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr)
