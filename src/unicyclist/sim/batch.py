"""Many runs of one scenario at once: arrays of friction levels, parameters, seeds.

:func:`run_batch` takes a prepared :class:`unicyclist.sim.loop.Simulation` and runs it
for every row of the given arrays (scalars broadcast), in parallel over the machine's
cores (numba ``prange``), keeping only the summary metrics of each run
(:data:`unicyclist.sim.engine.SUMMARY_FIELDS`, 17 numbers), so that 100,000 runs need
about 14 MB. Long batches show a progress bar.

Parameter variations rebuild the plant only (the controller stays the one designed for
the nominal robot: a robustness study); ``plant_for`` says how to build the plant for a
robot when it is not one of the nonlinear models.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning
from numpy.typing import ArrayLike, NDArray

from unicyclist.errors import SimulationError
from unicyclist.layout import Field, Layout
from unicyclist.memory import check_history_memory
from unicyclist.params import Parameters
from unicyclist.seeds import check_seed, engine_seed
from unicyclist.sim import engine
from unicyclist.sim.loop import Simulation
from unicyclist.sim.plants import Plant, params_vector

__all__ = ["BATCH_INPUTS", "BatchResult", "run_batch"]

BATCH_INPUTS = Layout(
    "batch_inputs",
    [
        Field("kinematic", unit="N m", doc="kinematic yaw friction of the run"),
        Field("stiction", unit="N m", doc="breakaway yaw friction of the run"),
        Field("seed", unit="-", doc="sensor-noise seed of the run (-1: none)"),
    ],
)
"""What a batch keeps of each run's inputs beside its summary row
(:data:`unicyclist.sim.engine.SUMMARY`): :attr:`BatchResult.inputs`."""


@dataclass
class BatchResult:
    """Summary metrics of every run (rows) and the inputs that defined them."""

    summary: NDArray[np.float64]
    fields: tuple[str, ...]
    inputs: dict[str, NDArray[Any]] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def runs(self) -> int:
        return int(self.summary.shape[0])

    def column(self, name: str) -> NDArray[np.float64]:
        return self.summary[:, self.fields.index(name)]

    @property
    def fell(self) -> NDArray[np.bool_]:
        return self.column("status") != 0

    @property
    def nbytes(self) -> int:
        return int(self.summary.nbytes + sum(v.nbytes for v in self.inputs.values()))

    @property
    def bytes_per_run(self) -> float:
        return self.nbytes / max(self.runs, 1)

    def to_dataframe(self) -> Any:
        import pandas as pd

        df = pd.DataFrame({k: v for k, v in self.inputs.items() if v.ndim == 1})
        for i, f in enumerate(self.fields):
            df[f] = self.summary[:, i]
        return df


def _broadcast(values: dict[str, ArrayLike | None], default_len: int) -> tuple[int, dict]:
    arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in values.items() if v is not None}
    lengths = {len(a) for a in arrays.values() if len(a) != 1}
    if len(lengths) > 1:
        raise SimulationError(
            "batch arrays must have one common length (or length 1): got "
            + ", ".join(f"{k}: {len(a)}" for k, a in arrays.items())
        )
    R = lengths.pop() if lengths else default_len
    return R, arrays


def _count_runs(
    sim: Simulation,
    R: int,
    runs: int,
    params: Sequence[Parameters] | None,
    initial: ArrayLike | None,
) -> tuple[int, NDArray[np.float64]]:
    """The number of runs once parameter sets and initial states are counted, and the
    initial-state rows."""
    if params is not None:
        if len(params) not in (1, R) and R != runs:
            raise SimulationError(f"{len(params)} parameter sets for {R} runs")
        R = len(params) if R in (1, runs) and len(params) > 1 else R
    if initial is None:
        return R, sim.x0[None, :]
    X0 = np.atleast_2d(np.asarray(initial, float))
    if X0.shape[1] != sim.plant.n:
        raise SimulationError(
            f"initial states have {X0.shape[1]} columns, the plant has {sim.plant.n}"
        )
    if X0.shape[0] not in (1, R):
        if R in (1, runs):
            R = X0.shape[0]
        else:
            raise SimulationError(f"{X0.shape[0]} initial states for {R} runs")
    return R, X0


def _reference_tables(
    refs: NDArray[np.float64], references: ArrayLike | None, R: int
) -> NDArray[np.float64]:
    """(1 or R, n_steps, n_references) reference tables."""
    if references is None:
        return refs[None]
    REFS = np.ascontiguousarray(references, dtype=float)
    if REFS.ndim != 3 or REFS.shape[1:] != refs.shape or REFS.shape[0] not in (1, R):
        raise SimulationError(
            f"reference tables have shape {REFS.shape}, expected ({R}, "
            f"{refs.shape[0]}, {refs.shape[1]})"
        )
    return REFS


def _seeds(sim: Simulation, raw: Any, R: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The runs' seeds as given (-1: none) and as the engine's generator takes them."""
    if raw is None:
        seeds = np.full(R, -1 if sim.seed is None else sim.seed, np.int64)
        return seeds, np.full(R, engine_seed(sim.seed), np.int64)
    given = [check_seed(s.item() if hasattr(s, "item") else s) for s in np.ravel(raw)]
    seeds = np.broadcast_to(np.asarray(given, np.int64), (R,)).copy()
    return seeds, np.array([engine_seed(int(s)) for s in seeds], np.int64)


def _plant_rows(
    sim: Simulation,
    params: Sequence[Parameters] | None,
    plant_for: Callable[[Parameters], Plant] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Parameter vectors and transition matrices per run (one row when shared)."""
    PH0, GA0 = sim.transition_matrices()
    if params is None:
        return sim.plant.p[None, :], PH0[None], GA0[None]
    plants_list: list[Plant] | None = None
    if plant_for is not None:
        plants_list = [plant_for(p) for p in params]
        vecs = [pl.p for pl in plants_list]
    elif sim.plant.kind in ("thesis", "full"):
        vecs = [params_vector(p) for p in params]
    else:
        raise SimulationError(
            "parameter batches on a linear plant need plant_for (how to build it)"
        )
    if plants_list is not None and sim.exact:
        mats = [sim.transition_matrices(pl) for pl in plants_list]
        return np.array(vecs), np.array([m[0] for m in mats]), np.array([m[1] for m in mats])
    return np.array(vecs), PH0[None], GA0[None]


def _in_chunks(go: Callable[[int, int], None], R: int, chunk: int, progress: bool | None) -> None:
    """Run ``go(lo, hi)`` over all runs: the first to compile, a sample to time, then
    chunks (with a progress bar when asked, or by default when they take over 3 s)."""
    go(0, 1)  # compiles on first use
    first = min(R, 257)
    t1 = time.perf_counter()
    if first > 1:
        go(1, first)
    per_run = (time.perf_counter() - t1) / max(first - 1, 1)
    show = progress if progress is not None else per_run * (R - first) > 3.0
    if not (show and R > first):
        for lo in range(first, R, chunk):
            go(lo, min(R, lo + chunk))
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("simulating"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} runs"),
        TimeRemainingColumn(),
    ) as bar:
        task = bar.add_task("batch", total=R, completed=first)
        for lo in range(first, R, chunk):
            hi = min(R, lo + chunk)
            go(lo, hi)
            bar.update(task, completed=hi)


def _rows(arr_: NDArray[Any], lo: int, hi: int) -> NDArray[Any]:
    """Rows ``lo:hi`` of a per-run array (a shared single row repeated)."""
    if arr_.shape[0] == 1:
        return np.repeat(arr_, hi - lo, axis=0)
    return np.ascontiguousarray(arr_[lo:hi])


def run_batch(
    sim: Simulation,
    *,
    kinematic: ArrayLike | None = None,
    stiction: ArrayLike | None = None,
    seeds: ArrayLike | None = None,
    params: Sequence[Parameters] | None = None,
    plant_for: Callable[[Parameters], Plant] | None = None,
    initial: ArrayLike | None = None,
    references: ArrayLike | None = None,
    runs: int = 1,
    chunk: int = 8192,
    progress: bool | None = None,
) -> BatchResult:
    """Run ``sim`` once per row of the arrays given (summary metrics only).

    ``kinematic``/``stiction``: Coulomb friction levels, N m (default: the simulation's);
    ``seeds``: sensor-noise seeds; ``params``: robots (the plant rebuilt by ``plant_for``,
    or by the nonlinear model's parameter vector); ``initial``: rows of initial states.
    ``references``: per-run reference tables, shape (runs, n_steps, n_references) in the
    order of the controller's reference names (default: the simulation's, shared).
    ``progress``: show a progress bar (default: when the batch will take over 3 s).
    """
    R, arr = _broadcast(
        {"kinematic": kinematic, "stiction": stiction, "seeds": seeds, "initial_row": None},
        runs,
    )
    R, X0_all = _count_runs(sim, R, runs, params, initial)
    plant, controller, loop, sensors, motors, _ = sim.engine_inputs()
    REFS = _reference_tables(loop.refs, references, R)

    def col(name: str, default: float) -> NDArray[np.float64]:
        v = arr.get(name)
        return np.broadcast_to(np.asarray(default if v is None else v, float), (R,)).copy()

    FK = col("kinematic", sim.friction.kinematic)
    FS = col("stiction", sim.friction.stiction)
    if np.any(FS < FK) or np.any(FK < 0):
        raise SimulationError("batch friction levels need 0 <= kinematic <= stiction")
    check_history_memory(R, engine.N_SUMMARY + BATCH_INPUTS.size, what=f"a batch of {R} runs")
    SEEDS, ENGINE_SEEDS = _seeds(sim, arr.get("seeds"), R)
    P_all, PH_all, GA_all = _plant_rows(sim, params, plant_for)
    CP_all = controller.c[None, :]
    out = np.zeros((R, engine.N_SUMMARY))
    runner: Any = engine.run_batch

    def go(lo: int, hi: int) -> None:
        with warnings.catch_warnings():
            # numba flags first-class functions inside prange as experimental
            warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
            batch_rows = engine.BatchRows(
                P=_rows(P_all, lo, hi),
                CP=_rows(CP_all, lo, hi),
                X0=_rows(X0_all, lo, hi),
                FK=FK[lo:hi],
                FS=FS[lo:hi],
                seeds=ENGINE_SEEDS[lo:hi],
                PH=_rows(PH_all, lo, hi),
                GA=_rows(GA_all, lo, hi),
                refs=REFS if REFS.shape[0] == 1 else np.ascontiguousarray(REFS[lo:hi]),
            )
            runner(
                sim.plant.rhs,
                sim.controller.step,
                plant,
                controller.z0,
                loop,
                sensors,
                motors,
                batch_rows,
                out[lo:hi],
            )

    t0 = time.perf_counter()
    _in_chunks(go, R, chunk, progress)
    inputs: dict[str, NDArray[Any]] = dict(zip(BATCH_INPUTS.names, (FK, FS, SEEDS), strict=True))
    return BatchResult(
        summary=out,
        fields=engine.SUMMARY_FIELDS,
        inputs=inputs,
        seconds=time.perf_counter() - t0,
    )
