"""Results of a simulation: time histories, events and what is needed to reproduce them.

A :class:`SimulationResult` holds, at every sample instant, the plant's true states, the
controller's states (the estimates, named ``..._hat``), the commanded and the applied
input torques, what the sensors read (``..._meas``: the log a robot's own logger would
write), the friction torque and mode, plus the events of the run (friction
transitions, falls) and its metadata (parameters, design, scenario, settings, seed).
It converts to a pandas DataFrame and writes CSV (with ``events.json`` beside it when
asked) and NetCDF (xarray, h5netcdf engine) with the metadata as JSON attributes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist import states as st
from unicyclist.atomic import replacing, write_text
from unicyclist.errors import SimulationError

__all__ = ["Event", "SimulationResult", "column_order", "load_netcdf"]

_MODE_LABELS = {0: "free", 1: "stuck", 2: "slipping+", 3: "slipping-"}


@dataclass(frozen=True)
class Event:
    """Something that happened during a run, at ``time`` seconds."""

    time: float
    kind: str
    """``stick``, ``breakaway``, ``reverse`` (friction) or ``fall_pitch``, ``fall_roll``,
    ``non_finite`` (the run stopped)."""

    @property
    def stops_run(self) -> bool:
        return self.kind in ("fall_pitch", "fall_roll", "non_finite")

    def to_dict(self) -> dict[str, Any]:
        return {"time": self.time, "kind": self.kind}


def column_order(names: tuple[str, ...]) -> list[str]:
    """State names in the thesis's order, unknown ones after."""
    known = [s for s in st.SIMULATION_STATES if s in names]
    return known + [s for s in names if s not in known]


@dataclass
class SimulationResult:
    """Time histories of one run (rows are sample instants; a fall adds a last row)."""

    time: NDArray[np.float64]
    states: NDArray[np.float64]
    state_names: tuple[str, ...]
    estimates: NDArray[np.float64]
    estimate_names: tuple[str, ...]
    commands: NDArray[np.float64]
    """Motor torque commands after the limits, N m."""
    applied: NDArray[np.float64]
    """Torques acting on the plant inputs: motor torques after the lag; for F the
    friction torque (plus any feed-forward torque), N m."""
    input_names: tuple[str, ...]
    friction_torque: NDArray[np.float64]
    friction_mode: NDArray[np.int8]
    """0 no Coulomb friction, 1 stuck, 2 slipping with psi_dot > 0, 3 with psi_dot < 0."""
    events: list[Event]
    summary: dict[str, float]
    metadata: dict[str, Any] = field(default_factory=dict)
    events_dropped: int = 0
    measurements: NDArray[np.float64] | None = None
    """What the sensors read at each sample instant (noise and resolution applied), one
    column per ``measurement_names`` entry; None where the run did not record them."""
    measurement_names: tuple[str, ...] = ()

    # ------------------------------------------------------------------ access
    def state(self, name: str) -> NDArray[np.float64]:
        """One state's history."""
        if name not in self.state_names:
            raise SimulationError(f"no state {name!r}; states: {', '.join(self.state_names)}")
        return self.states[:, self.state_names.index(name)]

    def estimate(self, name: str) -> NDArray[np.float64]:
        """A controller state's history (``"phi_hat"`` or ``"phi"``)."""
        key = name if name in self.estimate_names else f"{name}_hat"
        if key not in self.estimate_names:
            raise SimulationError(
                f"no estimate {name!r}; controller states: {', '.join(self.estimate_names)}"
            )
        return self.estimates[:, self.estimate_names.index(key)]

    def torque(self, name: str, *, commanded: bool = False) -> NDArray[np.float64]:
        arr = self.commands if commanded else self.applied
        return arr[:, self.input_names.index(name)]

    @property
    def fell(self) -> bool:
        return any(e.stops_run for e in self.events)

    @property
    def stop_event(self) -> Event | None:
        for e in self.events:
            if e.stops_run:
                return e
        return None

    @property
    def completed(self) -> bool:
        return not self.fell

    # ------------------------------------------------------------------ tables
    def columns(self) -> dict[str, NDArray[Any]]:
        """Named columns in file order: time, states, estimates, torques, friction."""
        cols: dict[str, NDArray[Any]] = {"time": self.time}
        for s in column_order(self.state_names):
            cols[s] = self.state(s)
        for i, s in enumerate(self.estimate_names):
            cols[s] = self.estimates[:, i]
        for i, u in enumerate(self.input_names):
            cols[u] = self.applied[:, i]
        for i, u in enumerate(self.input_names):
            if u != "F":
                cols[f"{u}_cmd"] = self.commands[:, i]
        if self.measurements is not None:
            for s in st.MEASURED_STATES:
                if s in self.measurement_names:
                    cols[f"{s}_meas"] = self.measurements[:, self.measurement_names.index(s)]
        cols["friction_mode"] = np.array([_MODE_LABELS[int(v)] for v in self.friction_mode])
        return cols

    def to_dataframe(self) -> Any:
        """A pandas DataFrame, one row per sample instant."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def events_dict(self) -> dict[str, Any]:
        stop = self.stop_event
        return {
            "completed": self.completed,
            "stopped_by": None if stop is None else stop.to_dict(),
            "events": [e.to_dict() for e in self.events],
            "events_dropped": self.events_dropped,
            "summary": self.summary,
        }

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV, atomically (a temporary file renamed into place)."""
        p = Path(path)
        with replacing(p) as tmp:
            self.to_dataframe().to_csv(tmp, index=False, float_format="%.10g")
        return p

    def write_events(self, path: str | Path) -> Path:
        """Write the events and summary as JSON, atomically."""
        p = Path(path)
        write_text(p, json.dumps(_plain(self.events_dict()), indent=1))
        return p

    def to_xarray(self) -> Any:
        import xarray as xr

        cols = self.columns()
        t = cols.pop("time")
        modes = cols.pop("friction_mode")
        ds = xr.Dataset(
            {k: ("time", np.asarray(v, float)) for k, v in cols.items()},
            coords={"time": ("time", t)},
        )
        ds["friction_mode"] = ("time", np.asarray(self.friction_mode, np.int8))
        ds["friction_mode"].attrs["flag_values"] = [0, 1, 2, 3]
        ds["friction_mode"].attrs["flag_meanings"] = "free stuck slipping_pos slipping_neg"
        del modes
        for k in ds.data_vars:
            base = str(k).removesuffix("_hat").removesuffix("_cmd").removesuffix("_meas")
            if base in st.UNITS:
                ds[k].attrs["units"] = st.UNITS[base]
        ds["time"].attrs["units"] = "s"
        ds.attrs["metadata"] = json.dumps(_plain(self.metadata))
        ds.attrs["events"] = json.dumps(_plain(self.events_dict()))
        ds.attrs["state_names"] = " ".join(self.state_names)
        ds.attrs["estimate_names"] = " ".join(self.estimate_names)
        ds.attrs["input_names"] = " ".join(self.input_names)
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        """NetCDF-4 through h5netcdf; NetCDF-3 (scipy) where h5py is not installed."""
        p = Path(path)
        ds = self.to_xarray()
        with replacing(p) as tmp:
            try:
                ds.to_netcdf(tmp, engine="h5netcdf")
            except ImportError:
                ds.to_netcdf(tmp, engine="scipy")
        return p


def load_netcdf(path: str | Path) -> SimulationResult:
    """Read a result written by :meth:`SimulationResult.to_netcdf`."""
    import xarray as xr

    try:
        ds0 = xr.open_dataset(path, engine="h5netcdf")
    except (ImportError, OSError, ValueError):
        ds0 = xr.open_dataset(path, engine="scipy")
    with ds0 as ds:
        ds.load()
        sn = tuple(ds.attrs["state_names"].split())
        en = tuple(ds.attrs["estimate_names"].split())
        un = tuple(ds.attrs["input_names"].split())
        ev = json.loads(ds.attrs["events"])
        n = ds.sizes["time"]
        mn = tuple(s for s in st.MEASURED_STATES if f"{s}_meas" in ds)
        cmd = (
            np.column_stack([ds[f"{u}_cmd"].values if u != "F" else np.zeros(n) for u in un])
            if un
            else np.zeros((n, 0))
        )
        return SimulationResult(
            time=ds["time"].values,
            states=np.column_stack([ds[s].values for s in sn]),
            state_names=sn,
            estimates=np.column_stack([ds[s].values for s in en]) if en else np.zeros((n, 0)),
            estimate_names=en,
            commands=cmd,
            applied=np.column_stack([ds[u].values for u in un]) if un else np.zeros((n, 0)),
            input_names=un,
            friction_torque=ds["F"].values if "F" in un else np.zeros(n),
            friction_mode=ds["friction_mode"].values.astype(np.int8),
            events=[Event(time=e["time"], kind=e["kind"]) for e in ev["events"]],
            summary=ev["summary"],
            metadata=json.loads(ds.attrs["metadata"]),
            events_dropped=ev.get("events_dropped", 0),
            measurements=np.column_stack([ds[f"{s}_meas"].values for s in mn]) if mn else None,
            measurement_names=mn,
        )


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.floating | np.integer | np.bool_):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return str(obj)
    return obj
