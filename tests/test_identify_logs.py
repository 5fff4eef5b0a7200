"""Reading and checking sensor logs (unicyclist.studies.identify.logs): every bad log is
refused with a one-line error naming the column, the row or time, and the value."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from unicyclist.studies.identify.logs import LogError, read_log

T = 0.01


def _frame(n: int = 300, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    theta = 0.02 * np.sin(2 * np.pi * 0.7 * t)
    theta_dot = 0.02 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * t)
    psi_dot = 0.3 * np.sin(2 * np.pi * 0.2 * t)
    psi = -0.3 / (2 * np.pi * 0.2) * np.cos(2 * np.pi * 0.2 * t)
    return pd.DataFrame(
        {
            "time": t,
            "Gamma_w": rng.normal(0, 0.5, n),
            "Gamma_t": rng.normal(0, 0.2, n),
            "theta_meas": theta + rng.normal(0, 1e-4, n),
            "theta_dot_meas": theta_dot + rng.normal(0, 1e-4, n),
            "psi_meas": psi,
            "psi_dot_meas": psi_dot,
            "x": np.zeros(n),  # a column the reader ignores
        }
    )


def _write(tmp_path, df: pd.DataFrame) -> str:
    path = tmp_path / "log.csv"
    df.to_csv(path, index=False)
    return str(path)


def test_good_log_is_read_in_state_order(tmp_path):
    log = read_log(_write(tmp_path, _frame()))
    assert log.names == ("theta_dot", "theta", "psi_dot", "psi")
    assert log.torques.shape == (300, 2)
    assert log.sample_period == pytest.approx(T)
    assert np.allclose(np.diff(log.time), T)


@pytest.mark.parametrize("col", ["time", "Gamma_w", "Gamma_t"])
def test_missing_column(tmp_path, col):
    with pytest.raises(LogError, match=f"missing column '{col}'"):
        read_log(_write(tmp_path, _frame().drop(columns=[col])))


def test_no_sensor_column(tmp_path):
    df = _frame()[["time", "Gamma_w", "Gamma_t"]]
    with pytest.raises(LogError, match="no sensor column"):
        read_log(_write(tmp_path, df))


def test_time_not_increasing(tmp_path):
    df = _frame()
    df.loc[100, "time"] = df.loc[99, "time"]
    with pytest.raises(LogError, match="time does not increase at row 102"):
        read_log(_write(tmp_path, df))


def test_uneven_time_refused_then_resampled(tmp_path):
    df = _frame()
    df = df.drop(index=range(150, 153)).reset_index(drop=True)  # a gap of 4 steps
    path = _write(tmp_path, df)
    with pytest.raises(LogError, match="uneven sampling.*--resample"):
        read_log(path)
    log = read_log(path, resample=True)
    assert np.allclose(np.diff(log.time), T)
    assert log.time.size == 300
    assert any("resampled" in n for n in log.notes)


def test_nan_rows_counted_refused_or_dropped(tmp_path):
    df = _frame()
    df.loc[[10, 20, 30], "theta_meas"] = np.nan
    path = _write(tmp_path, df)
    with pytest.raises(LogError, match=r"3 row\(s\).*row 12, column 'theta_meas'.*--drop-nan"):
        read_log(path)
    # dropping three rows makes the time uneven: that needs its own permission
    with pytest.raises(LogError, match="uneven"):
        read_log(path, drop_nan=True)
    log = read_log(path, drop_nan=True, resample=True)
    assert np.all(np.isfinite(log.measurements))
    assert any("dropped 3 row" in n for n in log.notes)


def test_tilt_in_degrees(tmp_path):
    df = _frame()
    df["theta_meas"] = np.degrees(df["theta_meas"]) * 5  # up to 5.7 "rad"
    with pytest.raises(LogError, match="theta_meas reaches .* looks like degrees"):
        read_log(_write(tmp_path, df))


def test_heading_in_degrees_found_from_its_rate(tmp_path):
    df = _frame()
    df["psi_meas"] = np.degrees(df["psi_meas"])
    with pytest.raises(LogError, match="psi_meas changes 57.* looks like degrees"):
        read_log(_write(tmp_path, df))


def test_rate_in_degrees_per_second(tmp_path):
    df = _frame()
    df["psi_dot_meas"] = np.degrees(df["psi_dot_meas"])
    with pytest.raises(LogError, match="psi_dot_meas looks like deg/s"):
        read_log(_write(tmp_path, df))


def test_torque_beyond_limit(tmp_path):
    df = _frame()
    df.loc[50, "Gamma_w"] = 7.5
    path = _write(tmp_path, df)
    with pytest.raises(LogError, match=r"Gamma_w = 7.5 N m at t = 0.5 s exceeds the motor limit 5"):
        read_log(path, torque_limits={"Gamma_w": 5.0})
    assert read_log(path, torque_limits={"Gamma_w": 8.0}).torques[50, 0] == 7.5


def test_unreadable_and_absent(tmp_path):
    with pytest.raises(LogError, match="does not exist"):
        read_log(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(LogError):
        read_log(bad)


def test_split_keeps_order(tmp_path):
    log = read_log(_write(tmp_path, _frame()))
    a, b = log.split(0.75)
    assert a.time.size == 225 and b.time.size == 75
    assert math.isclose(b.time[0], a.time[-1] + T)
