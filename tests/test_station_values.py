"""Values of the station-keeping filter and controller: the EKF's predict and update
against the textbook equations written out with numpy (the model's Jacobian by central
differences of its discrete step), the hold plans' numbers by hand, and the
:class:`StationKeeper`'s schedule of filter steps and plans against stand-in filter and
MPC that record what they are given."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from unicyclist.controllers import ekf as ekf_module
from unicyclist.controllers import station as station_module
from unicyclist.controllers.ekf import EKFSettings, StationEKF
from unicyclist.controllers.nmpc import MPCSettings, discrete_step
from unicyclist.controllers.station import (
    MEASURED_STATES,
    HoldPlan,
    StationKeeper,
    hold_here,
    stop_and_hold_plan,
)
from unicyclist.errors import ControllerError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.sim.sensors import SensorConfig

I = {n: i for i, n in enumerate(NONLINEAR_STATES)}
T = 0.02
# an ideal inclinometer (floored at 1e-6), a gyro and a noisy heading
MEAS = {"theta_dot": 0.002, "phi": 0.0, "psi": 0.03}


def _state(seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=12) * np.array([3, 1, 0.2, 1, 0.2, 1, 1, 5, 1, 1, 0.1, 0.1])
    x[I["psi_dot"]] = 0.3  # turning: the smoothed friction acts
    return x


def _step(params, h, substeps, kinematic):
    F = discrete_step(params, h, substeps, kinematic)
    return lambda x, u: np.asarray(F(x, u)).ravel()


def _jacobian(F, x, u, d=1e-6):
    """dF/dx by central differences."""
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = d
        cols.append((F(x + e, u) - F(x - e, u)) / (2 * d))
    return np.column_stack(cols)


# ---------------------------------------------------------------- EKF set-up


def test_ekf_default_settings_are_the_documented_ones():
    s = EKFSettings()
    assert s.process_std == {
        "Omega": 0.05,
        "theta_dot": 0.02,
        "theta": 1e-4,
        "phi_dot": 0.02,
        "phi": 1e-4,
        "psi_dot": 0.05,
        "psi": 1e-4,
        "eta_dot": 0.05,
        "eta": 1e-4,
        "chi": 1e-4,
        "x": 1e-5,
        "y": 1e-5,
    }
    assert s.initial_std == 0.01


def test_ekf_matrices_from_the_sensors_and_settings(thesis):
    """H picks the measured states in their order, R their variances (a zero deviation
    floored at 1e-6), Q the process variances (absent: 0), P0 the initial variance with
    the contact point known."""
    s = EKFSettings(process_std={"phi": 0.3, "x": 0.2}, initial_std=0.5)
    f = StationEKF(thesis, T, MEAS, settings=s)
    assert f.n == 12
    assert list(f.idx) == [I["theta_dot"], I["phi"], I["psi"]]
    assert np.array_equal(f.H, np.eye(12)[[I["theta_dot"], I["phi"], I["psi"]]])
    assert np.allclose(f.R, np.diag([0.002**2, 1e-12, 0.03**2]), rtol=1e-12, atol=0)
    q = np.zeros(12)
    q[I["phi"]], q[I["x"]] = 0.09, 0.04
    assert np.allclose(f.Q, np.diag(q), rtol=1e-12, atol=0)
    p0 = np.full(12, 0.25)
    p0[I["x"]] = p0[I["y"]] = 1e-12
    assert np.allclose(f.P0, np.diag(p0), rtol=1e-12, atol=0)
    assert np.array_equal(f.x, np.zeros(12))
    assert np.array_equal(f.P, f.P0)
    # the default settings give the default process noise
    d = StationEKF(thesis, T, MEAS)
    q = [EKFSettings().process_std[k] ** 2 for k in NONLINEAR_STATES]
    assert np.allclose(d.Q, np.diag(q), rtol=1e-12, atol=0)
    assert np.allclose(np.diag(d.P0)[: I["x"]], 1e-4, rtol=1e-12)


def test_ekf_settings_and_names_are_checked(thesis):
    for bad in (-1e-3, -math.inf, math.inf, math.nan):
        with pytest.raises(ControllerError, match="'phi'"):
            EKFSettings(process_std={"phi": bad})
    with pytest.raises(ControllerError, match="'zeta'"):
        EKFSettings(process_std={"zeta": 0.1})
    EKFSettings(process_std={"phi": 0.0, "x": 0.5})  # zero and any positive deviation
    for bad in (-1e-3, math.inf, math.nan, True, "0.1", None):
        with pytest.raises(ControllerError, match="EKF initial_std = "):
            EKFSettings(initial_std=bad)
    assert EKFSettings(initial_std=0).initial_std == 0  # a state known exactly at the start
    with pytest.raises(ControllerError, match="'zeta'"):
        StationEKF(thesis, T, {"phi": 0.1, "zeta": 0.1})


def test_ekf_compiles_only_when_asked(thesis, monkeypatch):
    """``compiled=True`` builds the C library, ``"cached"`` only uses one already built,
    the default interprets; the function returned is the one the filter steps with."""
    calls = []

    def fake(fn, build=True):
        def wrapped(*a):
            calls.append("step")
            return fn(*a)

        calls.append(build)
        return wrapped

    monkeypatch.setattr(ekf_module, "compiled_function", fake)
    StationEKF(thesis, T, MEAS).predict(np.zeros(2))
    assert calls == []
    StationEKF(thesis, T, MEAS, compiled=True).predict(np.zeros(2))
    assert calls == [True, "step"]
    calls.clear()
    StationEKF(thesis, T, MEAS, compiled="cached").predict(np.zeros(2))
    assert calls == [False, "step"]


# ---------------------------------------------------------------- EKF steps


def test_ekf_predict_is_the_textbook_step(thesis):
    """x- = F(x+, u) of the model's RK4 step with the smoothed friction, one step per
    sample by default; P- = A P A^T + Q with A the Jacobian (central differences)."""
    x0, u = _state(), np.array([0.5, -0.3])
    f = StationEKF(thesis, T, MEAS, kinematic_friction=1.5)
    f.reset(x0)
    F = _step(thesis, T, 1, 1.5)
    f.predict(u)
    x1 = F(x0, u)
    A = _jacobian(F, x0, u)
    assert np.allclose(f.x, x1, rtol=0, atol=1e-12)
    P1 = A @ f.P0 @ A.T + f.Q
    assert np.allclose(f.P, P1, rtol=1e-5, atol=1e-12)
    # a second step from a full covariance
    f.predict(u)
    A = _jacobian(F, x1, u)
    assert np.allclose(f.x, F(x1, u), rtol=0, atol=1e-12)
    assert np.allclose(f.P, A @ P1 @ A.T + f.Q, rtol=1e-5, atol=1e-12)
    # defaults: no Coulomb friction, one Runge-Kutta step (two differ by ~1e-6 here)
    d = StationEKF(thesis, T, MEAS)
    d.reset(x0)
    d.predict(u)
    assert np.allclose(d.x, _step(thesis, T, 1, 0.0)(x0, u), rtol=0, atol=1e-12)
    two = StationEKF(thesis, T, MEAS, substeps=2)
    two.reset(x0)
    two.predict(u)
    assert np.allclose(two.x, _step(thesis, T, 2, 0.0)(x0, u), rtol=0, atol=1e-12)
    assert np.max(np.abs(two.x - d.x)) > 1e-7


def test_ekf_update_is_the_textbook_correction(thesis):
    """K = P H^T (H P H^T + R)^-1, x+ = x- + K (y - H x-), and the Joseph form of P+,
    which for this optimal gain equals (I - K H) P."""
    f = StationEKF(thesis, T, MEAS, kinematic_friction=1.0)
    f.reset(_state())
    f.predict(np.array([0.2, 0.1]))
    xm, Pm = f.x.copy(), f.P.copy()
    H = f.H
    R = np.diag([0.002**2, 1e-12, 0.03**2])
    y = xm[[I["theta_dot"], I["phi"], I["psi"]]] + np.array([0.01, -0.004, 0.05])
    f.update(y)
    K = Pm @ H.T @ np.linalg.inv(H @ Pm @ H.T + R)
    assert np.allclose(f.x, xm + K @ (y - H @ xm), rtol=0, atol=1e-12)
    IKH = np.eye(12) - K @ H
    joseph = IKH @ Pm @ IKH.T + K @ R @ K.T
    assert np.allclose(f.P, joseph, rtol=1e-9, atol=1e-18)
    assert np.allclose(f.P, IKH @ Pm, rtol=1e-7, atol=1e-15)
    # the measured states are pulled to the readings by their variance ratios
    k_psi = Pm[I["psi"], I["psi"]]
    assert K[I["psi"], 2] == pytest.approx(k_psi / (k_psi + 0.03**2), rel=1e-6)
    assert f.x[I["phi"]] == pytest.approx(y[1], abs=1e-9)  # the ideal sensor's reading


def test_ekf_reset_restores_the_initial_covariance(thesis):
    f = StationEKF(thesis, T, MEAS)
    x0 = _state(2)
    f.reset(x0)
    f.predict(np.array([0.1, 0.1]))
    f.update(np.zeros(3))
    x1 = _state(3)
    f.reset(x1)
    assert np.array_equal(f.x, x1) and np.array_equal(f.P, f.P0)
    x1[0] = 99.0
    assert f.x[0] != 99.0  # a copy


# ---------------------------------------------------------------- hold plans


def test_hold_here_holds_still():
    p = hold_here()
    for t in (0.0, 0.37, 100.0):
        assert p.wheel_speed(t) == 0.0 and p.hold(t) is True


def test_stop_and_hold_plan_by_hand():
    """speed 2 rad/s: ride 1 s, decelerate 2 s, hold 3 s, accelerate 4 s (t1 = 1, t2 = 3,
    t3 = 6, back at speed at 10 s)."""
    p = stop_and_hold_plan(2.0, ride=1.0, decelerate=2.0, hold=3.0, accelerate=4.0)
    cases = [
        (0.0, 2.0, False),
        (0.999, 2.0, False),
        (1.0, 2.0, False),
        (1.5, 1.5, False),
        (2.0, 1.0, False),
        (2.5, 0.5, False),
        (3.0, 0.0, True),
        (4.5, 0.0, True),
        (5.999, 0.0, True),
        (6.0, 0.0, False),
        (7.0, 0.5, False),
        (8.0, 1.0, False),
        (9.0, 1.5, False),
        (10.0, 2.0, False),
        (30.0, 2.0, False),
    ]
    for t, w, held in cases:
        assert p.wheel_speed(t) == pytest.approx(w, rel=1e-12, abs=0), t
        assert p.hold(t) is held, t
    # exactly zero from the moment the hold begins (t2 = 0.1 + 0.2 in floating point)
    q = stop_and_hold_plan(-1.0, ride=0.1, decelerate=0.2, hold=0.3, accelerate=0.4)
    assert q.wheel_speed(0.1 + 0.2) == 0.0 and q.hold(0.1 + 0.2)
    assert q.wheel_speed(0.2) == pytest.approx(-0.5, rel=1e-12)


@pytest.mark.parametrize("which", ["ride", "decelerate", "hold", "accelerate"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_stop_and_hold_plan_checks_each_duration(which, bad):
    d = {"ride": 1.0, "decelerate": 0.5, "hold": 2.0, "accelerate": 0.25}
    d[which] = bad
    with pytest.raises(ControllerError, match=f"stop-and-hold {which} = "):
        stop_and_hold_plan(1.0, **d)
    d[which] = 0.5  # any positive duration
    stop_and_hold_plan(1.0, **d)


# ---------------------------------------------------------------- StationKeeper schedule


class _FakeEKF:
    def __init__(self, params, T, measured, kinematic, settings, compiled=False):
        self.args = (params, T, dict(measured), kinematic, settings, compiled)
        self.calls: list = []
        self.x = np.zeros(12)

    def reset(self, x0):
        self.calls.append(("reset", np.array(x0, float)))
        self.x = np.array(x0, float)

    def predict(self, u):
        self.calls.append(("predict", np.array(u, float)))
        self.x = self.x.copy()
        self.x[I["x"]] += 1.0
        self.x[I["y"]] -= 2.0

    def update(self, y):
        self.calls.append(("update", np.array(y, float)))
        self.x = self.x.copy()
        self.x[:8] = y


class _FakeMPC:
    def __init__(self, params, limits, kinematic, settings):
        self.args = (params, dict(limits), kinematic, settings)
        self.calls: list = []
        self.resets = 0

    def reset(self):
        self.resets += 1

    def solve(self, x_hat, x_ref, position_weight):
        j = len(self.calls) + 1
        self.calls.append((np.array(x_hat), np.array(x_ref), position_weight))
        return SimpleNamespace(command=[0.1 * j, -0.2 * j], seconds=0.01 * j, success=j % 2 == 0)


class _FakeIPOPT(_FakeMPC):
    pass


@pytest.fixture
def fakes(monkeypatch):
    monkeypatch.setattr(station_module, "StationEKF", _FakeEKF)
    monkeypatch.setattr(station_module, "RealTimeMPC", _FakeMPC)
    monkeypatch.setattr(station_module, "StationMPC", _FakeIPOPT)


LIM = {"Gamma_w": 4.0, "Gamma_t": 1.0}
NOISE = SensorConfig(noise_std={"phi": 0.01, "psi": 0.02, "x": 5.0})


def test_station_keeper_builds_its_filter_and_mpc(thesis, fakes):
    ms = MPCSettings(interval=0.03, compiled="cached")
    k = StationKeeper(thesis, LIM, NOISE, 0.01, kinematic_friction=1.5, mpc=ms)
    assert k.every == 3 and k.T == 0.01 and k.method == "rti"
    assert isinstance(k.mpc, _FakeMPC) and not isinstance(k.mpc, _FakeIPOPT)
    assert k.mpc.args == (thesis, LIM, 1.5, ms)
    meas = {n: 0.0 for n in MEASURED_STATES}
    meas.update(phi=0.01, psi=0.02)  # the contact point has no sensor
    params, period, measured, kinematic, settings, compiled = k.ekf.args
    assert (params, period, kinematic, settings, compiled) == (thesis, 0.01, 1.5, None, "cached")
    assert measured == meas and list(measured) == list(MEASURED_STATES)
    assert list(k.meas_idx) == [I[n] for n in MEASURED_STATES] == list(range(8))
    e = EKFSettings(initial_std=0.2)
    ip = StationKeeper(thesis, LIM, NOISE, 0.01, mpc=ms, method="ipopt", ekf=e)
    assert isinstance(ip.mpc, _FakeIPOPT) and ip.method == "ipopt"
    assert ip.mpc.args[2] == 0.0 and ip.ekf.args[3] == 0.0 and ip.ekf.args[4] is e
    # defaults: the MPC's default interval (0.05 s = 5 samples), hold here
    d = StationKeeper(thesis, LIM, SensorConfig(), 0.01)
    assert d.every == 5 and d.mpc.args[3] == MPCSettings() and d.ekf.args[5] is False
    assert d.plan.wheel_speed(1.0) == 0.0 and d.plan.hold(1.0)
    assert StationKeeper(thesis, LIM, SensorConfig(), 0.05).every == 1
    with pytest.raises(ControllerError, match="'pid'"):
        StationKeeper(thesis, LIM, NOISE, 0.01, method="pid")


@pytest.mark.parametrize("period", [0.0, -0.01, math.inf, math.nan, "0.01", None])
def test_station_keeper_needs_a_positive_sample_period(thesis, fakes, period):
    with pytest.raises(ControllerError, match="sample period = .* must be positive"):
        StationKeeper(thesis, LIM, NOISE, period)


@pytest.mark.parametrize("interval", [0.025, 0.0150001, 1e-14, 0.005])
def test_station_keeper_needs_whole_sample_periods(thesis, fakes, interval):
    with pytest.raises(ControllerError, match="whole number of sample periods"):
        StationKeeper(thesis, LIM, NOISE, 0.01, mpc=MPCSettings(interval=interval))


def test_station_keeper_schedule(thesis, fakes):
    """Each sample: predict with the torques last commanded (not before the first
    sample), correct with the measured states; every third sample a plan from the
    estimate towards the plan's wheel speed, the contact point held where the hold
    began (position weight 1) or free (weight 0); its first torque held until the next."""
    holding = {0.03, 0.06, 0.12}
    plan = HoldPlan(wheel_speed=lambda t: 10.0 * t, hold=lambda t: round(t, 6) in holding)
    k = StationKeeper(thesis, LIM, NOISE, 0.01, mpc=MPCSettings(interval=0.03), plan=plan)
    x0 = np.zeros(12)
    x0[I["x"]], x0[I["y"]] = 0.5, 0.25
    k.reset(x0)
    assert k.mpc.resets == 1
    assert k.ekf.calls[0][0] == "reset" and np.array_equal(k.ekf.calls[0][1], x0)
    out = []
    for j in range(13):
        y = np.arange(12.0) + 100 * j
        out.append(np.array(k.step(0.01 * j, y)))
    calls = k.ekf.calls[1:]
    assert [c[0] for c in calls] == ["update"] + ["predict", "update"] * 12
    for j in range(13):
        upd = calls[0 if j == 0 else 2 * j]
        assert np.array_equal(upd[1], np.arange(8.0) + 100 * j)
        if j:
            assert np.array_equal(calls[2 * j - 1][1], out[j - 1])  # the last command
    # plans at samples 0, 3, 6, 9, 12; commands held between them
    sols = k.mpc.calls
    assert len(sols) == 5
    for j in range(13):
        p = j // 3 + 1
        assert np.allclose(out[j], [0.1 * p, -0.2 * p], rtol=1e-12), j
    est = np.array(k.estimates)
    assert est.shape == (13, 12)
    assert np.allclose(est[:, I["x"]], 0.5 + np.arange(13)) and est[0, 0] == 0.0
    for p, (xh, ref, pw) in enumerate(sols):
        j = 3 * p
        assert np.array_equal(xh, est[j])
        assert ref[I["Omega"]] == pytest.approx(10.0 * 0.01 * j)
        others = [i for i in range(12) if i not in (I["Omega"], I["x"], I["y"])]
        assert np.all(ref[others] == 0.0)
        held = j in (3, 6, 12)
        assert pw == (1.0 if held else 0.0), j
        if held:
            first = 3 if j < 12 else 12  # the hold at 0.03-0.06 keeps its first point
            assert np.array_equal(ref[[I["x"], I["y"]]], est[first, [I["x"], I["y"]]])
        else:
            assert ref[I["x"]] == 0.0 and ref[I["y"]] == 0.0
    rep = k.report()
    assert np.allclose(rep["solve_seconds"], [0.01, 0.02, 0.03, 0.04, 0.05])
    assert rep["failures"] == 3  # the fake fails every other solve, the first included
    assert rep["cold_starts"] == 5 and rep["ipopt_solves"] == 5  # fakes count neither
    assert rep["iterations"].size == 0 and np.array_equal(rep["estimates"], est)
    # a reset starts over: no prediction before the first sample, a plan at once
    k.reset(x0)
    assert k.mpc.resets == 2 and k.k == 0 and k.hold_point is None
    assert k.failures == 0 and k.solve_seconds == [] and k.estimates == []
    assert np.array_equal(k.u, np.zeros(2))
    k.ekf.calls.clear()
    u = k.step(0.0, np.arange(12.0))
    assert [c[0] for c in k.ekf.calls] == ["update"] and len(k.mpc.calls) == 6
    assert np.allclose(u, [0.6, -1.2]) and k.failures == 0 and k.solve_seconds == [0.06]


def test_station_keeper_starts_with_zero_torque_and_no_plan(thesis, fakes):
    k = StationKeeper(thesis, LIM, NOISE, 0.01, mpc=MPCSettings(interval=0.03))
    assert np.array_equal(k.u, np.zeros(2)) and k.k == 0 and k.hold_point is None
    assert k.failures == 0 and k.solve_seconds == [] and k.estimates == []
    k.step(0.0, np.zeros(12))
    assert k.k == 1 and k.failures == 1 and len(k.estimates) == 1
