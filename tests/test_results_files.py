"""A run's result as a user reads it: the table's columns and their order, the friction
mode's labels, the CSV and events files, and the NetCDF file read back field by field
(NetCDF-4, and NetCDF-3 where h5netcdf is missing). The result is built by hand, so
every number is known."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from unicyclist.errors import SimulationError
from unicyclist.sim.results import Event, SimulationResult, column_order, load_netcdf

N = 4


def _result(*, measured: bool = True, estimates: bool = True) -> SimulationResult:
    t = np.arange(N) * 0.01
    sn = ("phi", "Omega", "theta")  # not the thesis's order
    states = np.column_stack([1.0 / 3.0 + t, 2.0 + t, -t])
    inputs = ("Gamma_w", "Gamma_t", "F")
    applied = np.column_stack([0.1 + t, 0.2 + t, 0.3 + t])
    commands = np.column_stack([1.1 + t, 1.2 + t, 9.0 + t])
    return SimulationResult(
        time=t,
        states=states,
        state_names=sn,
        estimates=np.column_stack([5.0 + t, 6.0 + t]) if estimates else np.zeros((N, 0)),
        estimate_names=("phi_hat", "theta_hat") if estimates else (),
        commands=commands,
        applied=applied,
        input_names=inputs,
        friction_torque=applied[:, 2].copy(),
        friction_mode=np.array([0, 1, 2, 3], np.int8),
        events=[Event(0.01, "stick"), Event(0.02, "fall_roll"), Event(0.03, "fall_pitch")],
        summary={"max_abs_phi": 0.5, "settle": float("nan")},
        metadata={"controller": "fixed", "seed": np.int64(7), "grid": (1, 2)},
        events_dropped=3,
        measurements=np.column_stack([7.0 + t, 8.0 + t]) if measured else None,
        measurement_names=("theta", "Omega") if measured else (),
    )


def test_columns_in_file_order_with_labelled_friction_modes():
    cols = _result().columns()
    assert list(cols) == [
        "time", "Omega", "theta", "phi", "phi_hat", "theta_hat", "Gamma_w", "Gamma_t", "F",
        "Gamma_w_cmd", "Gamma_t_cmd", "Omega_meas", "theta_meas", "friction_mode",
    ]  # fmt: skip
    assert cols["friction_mode"].tolist() == ["free", "stuck", "slipping+", "slipping-"]
    assert cols["Omega_meas"].tolist() == pytest.approx([8.0, 8.01, 8.02, 8.03])
    assert cols["Gamma_t_cmd"][0] == 1.2 and cols["F"][0] == 0.3
    assert column_order(("y", "x", "psi", "new")) == ["psi", "x", "y", "new"]


def test_reading_states_estimates_and_torques_by_name():
    r = _result()
    assert r.state("Omega")[0] == 2.0
    assert r.estimate("theta")[0] == 6.0 and r.estimate("phi_hat")[0] == 5.0
    assert r.torque("Gamma_t")[0] == 0.2 and r.torque("Gamma_t", commanded=True)[0] == 1.2
    with pytest.raises(SimulationError, match="no state 'psi'; states: phi, Omega, theta"):
        r.state("psi")
    with pytest.raises(SimulationError, match="no estimate 'psi'"):
        r.estimate("psi")


def test_the_first_fall_stops_the_run():
    r = _result()
    assert r.fell and not r.completed
    assert r.stop_event == Event(0.02, "fall_roll")
    assert [Event(0.0, k).stops_run for k in ("stick", "breakaway", "reverse")] == [False] * 3
    assert all(Event(0.0, k).stops_run for k in ("fall_pitch", "fall_roll", "non_finite"))
    ok = _result()
    ok.events = [Event(0.01, "stick")]
    assert ok.completed and ok.stop_event is None


def test_csv_has_no_index_column_and_ten_significant_digits(tmp_path):
    p = _result().to_csv(tmp_path / "run.csv")
    text = p.read_text()
    header = text.splitlines()[0].split(",")
    assert header[0] == "time" and header[-1] == "friction_mode"
    assert "0.3333333333," in text and "0.33333333333" not in text
    back = pd.read_csv(p)
    assert back["friction_mode"].tolist() == ["free", "stuck", "slipping+", "slipping-"]
    assert back["theta"].tolist() == pytest.approx([0.0, -0.01, -0.02, -0.03])


def test_events_file(tmp_path):
    p = _result().write_events(tmp_path / "events.json")
    text = p.read_text()
    assert text.startswith('{\n "completed": false,\n "stopped_by": {\n  "time": 0.02')
    d = json.loads(text)
    assert d["stopped_by"] == {"time": 0.02, "kind": "fall_roll"}
    assert d["events"][0] == {"time": 0.01, "kind": "stick"}
    assert d["events_dropped"] == 3
    assert d["summary"] == {"max_abs_phi": 0.5, "settle": "nan"}


def _same(a: SimulationResult, b: SimulationResult) -> None:
    for name in ("time", "states", "estimates", "applied", "friction_torque", "friction_mode"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), err_msg=name)
    # the commands come back with the friction input's column zero (F has no command)
    np.testing.assert_allclose(a.commands[:, :2], b.commands[:, :2])
    assert not a.commands[:, 2].any()
    assert a.friction_mode.dtype == np.int8
    for name in ("state_names", "estimate_names", "input_names", "measurement_names"):
        assert getattr(a, name) == getattr(b, name), name
    assert a.events == b.events and a.events_dropped == b.events_dropped
    assert a.summary["max_abs_phi"] == 0.5 and a.summary["settle"] == "nan"
    assert a.metadata == {"controller": "fixed", "seed": 7, "grid": [1, 2]}
    if b.measurements is None:
        assert a.measurements is None
    else:
        assert a.measurements is not None
        # measured columns come back in the sensors' order
        assert a.measurement_names == b.measurement_names
        np.testing.assert_allclose(a.measurements, b.measurements)


def test_netcdf_read_back_whole(tmp_path):
    r = _result(measured=False)
    back = load_netcdf(r.to_netcdf(tmp_path / "run.nc"))
    _same(back, r)
    import xarray as xr

    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:
        assert ds["time"].attrs["units"] == "s"
        assert ds["Omega"].attrs["units"] and ds["phi_hat"].attrs["units"]
        assert ds["Gamma_t_cmd"].attrs["units"] == ds["Gamma_t"].attrs["units"]
        assert list(ds["friction_mode"].attrs["flag_values"]) == [0, 1, 2, 3]
        assert ds["time"].values.tolist() == pytest.approx([0.0, 0.01, 0.02, 0.03])


def test_netcdf_with_measurements_and_without_estimates(tmp_path):
    r = _result(estimates=False)
    r.measurement_names = ("Omega", "theta")
    r.measurements = np.column_stack([8.0 + r.time, 7.0 + r.time])
    back = load_netcdf(r.to_netcdf(tmp_path / "run.nc"))
    _same(back, r)
    assert back.estimates.shape == (N, 0)


def test_netcdf3_where_h5netcdf_is_missing(tmp_path, monkeypatch):
    import xarray as xr

    real = xr.Dataset.to_netcdf

    def no_h5(self, *args, **kw):
        if kw.get("engine") != "scipy":
            raise ImportError("h5netcdf missing")
        return real(self, *args, **kw)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", no_h5)
    r = _result(measured=False)
    p = r.to_netcdf(tmp_path / "run.nc")
    assert p.read_bytes()[:3] == b"CDF"  # NetCDF-3 classic
    _same(load_netcdf(p), r)


def test_non_finite_numbers_are_written_as_text():
    d = _result().events_dict()
    assert math.isnan(d["summary"]["settle"])  # the dict keeps the float; files get text


def test_defaults_of_a_result_made_without_the_optional_fields():
    r = _result()
    kw = {f: getattr(r, f) for f in ("time", "states", "state_names", "estimates",
                                     "estimate_names", "commands", "applied", "input_names",
                                     "friction_torque", "friction_mode", "events", "summary")}  # fmt: skip
    a, b = SimulationResult(**kw), SimulationResult(**kw)
    assert a.metadata == {} and a.events_dropped == 0 and a.measurements is None
    a.metadata["x"] = 1
    assert b.metadata == {}  # each result its own


def test_netcdf_flag_meanings_name_the_modes(tmp_path):
    import xarray as xr

    p = _result().to_netcdf(tmp_path / "run.nc")
    with xr.open_dataset(p, engine="h5netcdf") as ds:
        meanings = ds["friction_mode"].attrs["flag_meanings"].split()
    assert meanings == ["free", "stuck", "slipping_pos", "slipping_neg"]


def test_netcdf_written_before_dropped_events_were_counted(tmp_path):
    """A file whose events record has no ``events_dropped`` reads back with none dropped."""
    import xarray as xr

    p = _result().to_netcdf(tmp_path / "run.nc")
    with xr.open_dataset(p, engine="h5netcdf") as ds:
        ds.load()
        ev = json.loads(ds.attrs["events"])
        del ev["events_dropped"]
        ds.attrs["events"] = json.dumps(ev)
        ds.to_netcdf(tmp_path / "old.nc", engine="h5netcdf")
    assert load_netcdf(tmp_path / "old.nc").events_dropped == 0


def test_netcdf_of_a_run_without_inputs_reads_back(tmp_path):
    """An unforced plant (no motor inputs) writes and reads its result like any other."""
    import dataclasses

    r = _result()
    r = dataclasses.replace(
        r,
        commands=np.zeros((N, 0)),
        applied=np.zeros((N, 0)),
        input_names=(),
    )
    back = load_netcdf(r.to_netcdf(tmp_path / "free.nc"))
    assert back.applied.shape == (N, 0) and back.commands.shape == (N, 0)
    assert back.input_names == ()
    np.testing.assert_array_equal(back.states, r.states)
