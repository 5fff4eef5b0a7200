"""Stick-slip friction against closed-form solutions (thesis 6.2, figure 6.2.1).

A rigid body of yaw inertia I on a contact with viscous coefficient f, kinematic
friction Fk and stiction Fs, driven by a torque that is constant or ramps up linearly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist.controllers import lti as controllers
from unicyclist.errors import SimulationError
from unicyclist.sim import loop, plants
from unicyclist.sim.friction import YawFriction

I_YAW = 0.4  # kg m^2


def yaw_body(viscous: float = 0.0) -> plants.Plant:
    """psi_ddot = (tau + Gamma + F - f psi_dot) / I;  psi' = psi_dot;  tau' = ramp rate."""
    A = [[-viscous / I_YAW, 0.0, 1.0 / I_YAW], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    B = [[1.0 / I_YAW, 1.0 / I_YAW, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    return plants.linear_plant(
        A, B, ("psi_dot", "psi", "tau"), ("Gamma", "F", "ramp"), kind="yaw body"
    )


def run(plant, duration, friction, *, torque=0.0, ramp=0.0, psi_dot0=0.0, integrator="auto"):
    ctrl = controllers.zero_controller(["Gamma"], 0.01)
    sim = loop.prepare(
        plant,
        ctrl,
        duration,
        initial={"psi_dot": psi_dot0},
        feedforward={"Gamma": torque, "ramp": ramp},
        friction=friction,
        settings=loop.LoopSettings(integrator=integrator),
    )
    return loop.simulate(sim)


def test_constant_torque_below_breakaway_never_moves():
    r = run(yaw_body(0.02), 5.0, YawFriction(0.3, 0.45), torque=0.449)
    assert np.all(r.state("psi_dot") == 0.0)
    assert np.all(r.state("psi") == 0.0)
    assert np.allclose(r.friction_torque, -0.449, rtol=0, atol=1e-12)
    assert set(r.friction_mode.tolist()) == {1}
    assert not r.events


# "auto": exact zero-order-hold steps of the linear plant; "rk4": Runge-Kutta substeps
INTEGRATORS = pytest.mark.parametrize("integrator", ["auto", "rk4"])


@INTEGRATORS
@pytest.mark.parametrize("viscous", [0.0, 0.05])
def test_constant_torque_above_breakaway(viscous, integrator):
    G, Fk, Fs = 0.6, 0.3, 0.45
    r = run(yaw_body(viscous), 4.0, YawFriction(Fk, Fs), torque=G, integrator=integrator)
    t = r.time
    if viscous == 0:
        expected = (G - Fk) / I_YAW * t
    else:
        expected = (G - Fk) / viscous * (1.0 - np.exp(-viscous * t / I_YAW))
    assert np.max(np.abs(r.state("psi_dot") - expected)) < 1e-9
    assert r.events[0].kind == "breakaway" and r.events[0].time == 0.0
    assert len(r.events) == 1


@INTEGRATORS
@pytest.mark.parametrize("viscous", [0.0, 0.05])
def test_time_to_stop_under_kinematic_friction(viscous, integrator):
    w0, Fk = 1.3, 0.25
    r = run(yaw_body(viscous), 4.0, YawFriction(Fk, 1.5 * Fk), psi_dot0=w0, integrator=integrator)
    if viscous == 0:
        t_stop = I_YAW * w0 / Fk
    else:
        t_stop = I_YAW / viscous * math.log(1.0 + viscous * w0 / Fk)
    stops = [e for e in r.events if e.kind == "stick"]
    assert len(stops) == 1 and len(r.events) == 1
    assert abs(stops[0].time - t_stop) < 1e-10
    after = r.time > t_stop + 1e-9
    assert np.all(r.state("psi_dot")[after] == 0.0)  # stays stuck: no chattering
    assert np.all(r.state("psi_dot")[r.time < t_stop - 1e-9] > 0.0)
    # heading travelled, closed form for the Coulomb-only case
    if viscous == 0:
        assert abs(r.state("psi")[-1] - 0.5 * w0 * t_stop) < 1e-10


@INTEGRATORS
def test_stick_slip_under_ramped_torque(integrator):
    k, Fk, Fs = 0.5, 0.3, 0.45  # torque k t breaks free at t_b = Fs / k = 0.9 s
    r = run(yaw_body(0.0), 2.0, YawFriction(Fk, Fs), ramp=k, integrator=integrator)
    t_b = Fs / k
    assert [e.kind for e in r.events] == ["breakaway"]
    assert abs(r.events[0].time - t_b) < 1e-10
    t = r.time
    expected = np.where(t > t_b, (0.5 * k * (t**2 - t_b**2) - Fk * (t - t_b)) / I_YAW, 0.0)
    assert np.max(np.abs(r.state("psi_dot") - expected)) < 1e-9
    assert np.all(r.state("psi_dot")[t < t_b - 1e-9] == 0.0)


@INTEGRATORS
def test_reversing_torque_sticks_then_reverses(integrator):
    # a body spinning against a steady opposing torque larger than stiction: it stops and
    # slips backwards at once (a "reverse" event), with no chattering around zero
    Fk, Fs, G = 0.2, 0.3, -0.5
    r = run(yaw_body(0.0), 3.0, YawFriction(Fk, Fs), torque=G, psi_dot0=0.7, integrator=integrator)
    t_rev = 0.7 * I_YAW / (Fk - G)  # decelerates at (G - Fk) / I
    assert [e.kind for e in r.events] == ["reverse"]
    assert abs(r.events[0].time - t_rev) < 1e-10
    late = r.time > t_rev
    expected = (G + Fk) / I_YAW * (r.time[late] - t_rev)
    assert np.max(np.abs(r.state("psi_dot")[late] - expected)) < 1e-9


@INTEGRATORS
def test_no_nan_and_mode_bookkeeping_with_sinusoidal_torque(integrator):
    # many stick-slip cycles: the run stays finite and every transition alternates sensibly
    def torque(t):
        return 0.6 * np.sin(2 * np.pi * 0.7 * t)

    r = run(yaw_body(0.03), 10.0, YawFriction(0.3, 0.45), torque=torque, integrator=integrator)
    assert np.all(np.isfinite(r.states))
    kinds = [e.kind for e in r.events]
    assert kinds.count("breakaway") >= 5 and kinds.count("stick") >= 5
    stuck = r.friction_mode == 1
    assert np.all(r.state("psi_dot")[stuck] == 0.0)
    assert np.all(np.abs(r.friction_torque[stuck]) <= 0.45 + 1e-12)


def test_friction_validation():
    with pytest.raises(SimulationError, match="stiction"):
        YawFriction(kinematic=0.5, stiction=0.2)
    with pytest.raises(SimulationError, match="kinematic"):
        YawFriction(kinematic=-1.0)
    with pytest.raises(SimulationError, match="ratio"):
        YawFriction.from_ratio(0.3, 0.5)
    assert YawFriction.from_ratio(0.2, 1.5).stiction == pytest.approx(0.3)


@settings(max_examples=25, deadline=None)
@given(
    kinematic=st.floats(0.05, 1.0),
    ratio=st.floats(1.0, 2.5),
    amplitude=st.floats(0.0, 3.0),
    frequency=st.floats(0.1, 3.0),
    viscous=st.floats(0.0, 0.2),
    yaw_rate0=st.floats(-2.0, 2.0),
)
def test_stick_slip_invariants(kinematic, ratio, amplitude, frequency, viscous, yaw_rate0):
    """For any friction levels and sinusoidal torque: finite, stuck means psi_dot == 0 and
    |F| <= stiction, slipping means F = -kinematic sign(psi_dot); both integrators agree."""
    fr = YawFriction.from_ratio(kinematic, ratio)

    def torque(t):
        return amplitude * np.sin(2 * np.pi * frequency * t)

    runs = [
        run(yaw_body(viscous), 3.0, fr, torque=torque, psi_dot0=yaw_rate0, integrator=i)
        for i in ("auto", "rk4")
    ]
    for r in runs:
        assert np.all(np.isfinite(r.states))
        stuck = r.friction_mode == 1
        w = r.state("psi_dot")
        assert np.all(w[stuck] == 0.0)
        assert np.all(np.abs(r.friction_torque[stuck]) <= fr.stiction * (1 + 1e-12))
        slip = (r.friction_mode >= 2) & (w != 0.0)
        assert np.allclose(r.friction_torque[slip], -fr.kinematic * np.sign(w[slip]))
    assert np.max(np.abs(runs[0].state("psi") - runs[1].state("psi"))) < 1e-6


# ------------------------------------------------------------------ the hybrid kernel
# unicyclist.sim.hybrid is the one kernel of the friction modes that the engine and the
# identification predictor compile; checked here against the yaw body's closed forms.


def _kernel_case(psi_dot: float = 0.0):
    from unicyclist.sim import hybrid

    plant = yaw_body()
    x = np.array([psi_dot, 0.0, 0.2])  # psi_dot, psi, tau
    u = np.array([0.3, 0.0, 1.0])  # Gamma, F, ramp
    W = hybrid.Work(np.zeros((4, 3)), np.zeros((4, 3)), *(np.zeros(3) for _ in range(6)))
    return hybrid, plant, x, u, W


def test_kernel_stuck_torque_holds_the_yaw_rate():
    """Stuck, the contact supplies -(tau + Gamma) = -0.5 N m; a Runge-Kutta step keeps the
    yaw rate at zero while the drift tau grows by h times its rate."""
    hybrid, plant, x, u, W = _kernel_case()
    ct = hybrid.Contact(0, 1, 0.2, 0.6, 0.0)
    assert hybrid.required_torque(plant.rhs, plant.p, ct, x, u, W.u, W.f0, W.f1) == pytest.approx(
        -0.5, abs=1e-12
    )
    xo, ao = np.empty(3), np.empty(3)
    drive = hybrid.Drive(u.copy(), np.zeros(3))
    hybrid.rk4_step(plant.rhs, plant.p, ct, hybrid.STUCK, 0.0, 0.1, x, u, drive, W, xo, ao)
    assert xo[0] == 0.0 and xo[1] == pytest.approx(0.0, abs=1e-15)
    assert xo[2] == pytest.approx(0.2 + 0.1 * 1.0, abs=1e-12)
    np.testing.assert_array_equal(ao, u)  # no lag: the inputs stay the command


def test_kernel_slip_opposes_the_motion_and_the_lag_follows_the_command():
    """Slipping forwards, psi_ddot = (tau + Gamma - Fk) / I; a motor lag of 0.05 s moves
    the applied input towards the command as 1 - exp(-h / tau) (to RK4's order)."""
    hybrid, plant, x, u, W = _kernel_case(psi_dot=1.0)
    ct = hybrid.Contact(0, 1, 0.2, 0.6, 0.0)
    xo, ao = np.empty(3), np.empty(3)
    h = 0.01
    drive = hybrid.Drive(u.copy(), np.zeros(3))
    hybrid.rk4_step(plant.rhs, plant.p, ct, hybrid.SLIP, 1.0, h, x, u, drive, W, xo, ao)
    # tau grows linearly over the step: the yaw rate gains the mean of tau + Gamma - Fk
    want = 1.0 + h * (0.2 + 0.5 * h + 0.3 - 0.2) / I_YAW
    assert xo[0] == pytest.approx(want, rel=1e-12)
    a0 = np.zeros(3)
    lag = hybrid.Drive(np.array([1.0, 0.0, 0.0]), np.array([0.05, 0.0, 0.0]))
    hybrid.rk4_step(plant.rhs, plant.p, ct, hybrid.FREE, 0.0, h, x, a0, lag, W, xo, ao)
    z = h / 0.05  # RK4 on a' = (1 - a) / tau: exp(-z) by its Taylor polynomial of degree 4
    assert ao[0] == pytest.approx(1.0 - (1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24), rel=1e-12)
    assert ao[0] == pytest.approx(1.0 - math.exp(-z), rel=2e-5)


def test_kernel_slip_direction_and_the_mode_at_rest():
    from unicyclist.sim import hybrid

    assert hybrid.slip_direction(-0.3, 1.0, 0.0) == 1.0  # no ramp: the mode's direction
    assert hybrid.slip_direction(0.0, -1.0, 0.1) == -1.0
    assert hybrid.slip_direction(0.05, 1.0, 0.1) == pytest.approx(0.5)
    assert hybrid.slip_direction(-0.2, 1.0, 0.1) == -1.0
    assert hybrid.new_mode_at_rest(0.5, 0.6) == (hybrid.STUCK, 0.0)
    assert hybrid.new_mode_at_rest(0.7, 0.6) == (hybrid.SLIP, -1.0)  # driven backwards
    assert hybrid.new_mode_at_rest(-0.7, 0.6) == (hybrid.SLIP, 1.0)
