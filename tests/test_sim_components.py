"""Sensors, motors and yaw friction, one component at a time, against hand-computed
outputs: the quantiser rounds to the nearest step, the noise has its deviation, a motor
follows its command through the first-order lag of 2.2.1 and stops at its limit, and the
stiction level decides at each sample instant whether a stuck wheel breaks free (6.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.controllers import lti as controllers
from unicyclist.errors import SimulationError
from unicyclist.sim import engine, loop, plants
from unicyclist.sim.actuators import ACTUATOR_PRESETS, ActuatorConfig, actuator_preset
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.sensors import SENSOR_PRESETS, SensorConfig, sensor_preset

# ----------------------------------------------------------------- the quantiser itself


def _sample(x, quant, noise=None):
    x = np.asarray(x, float)
    y = np.empty(x.size)
    std = np.zeros(x.size) if noise is None else np.asarray(noise, float)
    sample = getattr(engine._sample, "py_func", engine._sample)  # also without the JIT
    sample(x, np.arange(x.size), std, np.asarray(quant, float), y)
    return y


@pytest.mark.parametrize(
    ("value", "step", "expected"),
    [
        (0.26, 0.1, 0.3),  # nearest, not down (0.2)
        (0.24, 0.1, 0.2),
        (-0.26, 0.1, -0.3),  # nearest, not towards zero (-0.2)
        (-0.24, 0.1, -0.2),
        (0.75, 0.5, 1.0),  # exactly half a step: up
        (-0.75, 0.5, -0.5),  # exactly half a step: up, towards +infinity
        (1.0, 0.5, 1.0),  # on the grid: unchanged
        (0.7, 0.25, 0.75),
        (0.6, 0.25, 0.5),
        (3.0, 2.0, 4.0),
        (2.9, 2.0, 2.0),
    ],
)
def test_quantiser_rounds_to_nearest(value, step, expected):
    assert _sample([value], [step])[0] == pytest.approx(expected, abs=1e-15)


def test_quantiser_step_zero_means_none_and_steps_are_per_state():
    y = _sample([0.26, 0.26, -0.123456789], [0.1, 0.0, 0.001])
    np.testing.assert_allclose(y, [0.3, 0.26, -0.123], atol=1e-15)


def test_quantised_measurements_in_a_run():
    """A still plant measured through the quantiser: every recorded reading is the
    hand-rounded value."""
    still = plants.linear_plant(np.zeros((3, 3)), np.zeros((3, 1)), ("a", "b", "c"), ("u",))
    sensors = SensorConfig(resolution={"a": 0.1, "b": 0.5, "c": 0.25})
    sim = loop.prepare(
        still,
        controllers.zero_controller(["u"], 0.01),
        0.05,
        initial={"a": 0.26, "b": -0.74, "c": 0.38},
        sensors=sensors,
    )
    r = loop.simulate(sim)
    assert r.measurements is not None and r.measurement_names == ("a", "b", "c")
    np.testing.assert_allclose(r.measurements, np.tile([0.3, -0.5, 0.5], (6, 1)), atol=1e-15)
    np.testing.assert_array_equal(r.states[:, 0], 0.26)  # the plant itself is untouched


def test_noise_has_its_deviation_and_is_seeded():
    still = plants.linear_plant(np.zeros((2, 2)), np.zeros((2, 1)), ("a", "b"), ("u",))
    sensors = SensorConfig(noise_std={"a": 0.02})
    kw = dict(initial={"a": 1.0, "b": 2.0}, sensors=sensors)
    ctrl = controllers.zero_controller(["u"], 0.01)
    r1 = loop.simulate(loop.prepare(still, ctrl, 40.0, seed=7, **kw))
    r2 = loop.simulate(loop.prepare(still, ctrl, 40.0, seed=7, **kw))
    r3 = loop.simulate(loop.prepare(still, ctrl, 40.0, seed=8, **kw))
    assert r1.measurements is not None and r2.measurements is not None
    assert r3.measurements is not None
    np.testing.assert_array_equal(r1.measurements, r2.measurements)
    assert not np.array_equal(r1.measurements[:, 0], r3.measurements[:, 0])
    e = r1.measurements[:, 0] - 1.0
    n = e.size  # 4001 samples: the deviation is within 5 %, the mean within 4 sigma
    assert np.std(e) == pytest.approx(0.02, rel=0.05)
    assert abs(np.mean(e)) < 4 * 0.02 / math.sqrt(n)
    np.testing.assert_array_equal(r1.measurements[:, 1], 2.0)  # no noise on "b"


# ----------------------------------------------------------------- sensor settings


def test_sensor_config_rules_and_arrays():
    s = SensorConfig(noise_std={"a": 0.1, "c": 0}, resolution={"b": 0.5})
    std, q = s.arrays(("a", "b", "c", "d"))
    np.testing.assert_array_equal(std, [0.1, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(q, [0.0, 0.5, 0.0, 0.0])
    assert not s.ideal
    assert SensorConfig().ideal and SensorConfig(noise_std={"a": 0.0}).ideal
    assert not SensorConfig(resolution={"a": 0.1}).ideal
    assert not SensorConfig(noise_std={"a": 0.1}).ideal
    assert SensorConfig.from_dict(s.to_dict()) == s
    assert s.to_dict() == {"noise_std": {"a": 0.1, "c": 0}, "resolution": {"b": 0.5}}
    for what in ("noise_std", "resolution"):
        SensorConfig(**{what: {"a": 0.0}})  # zero: allowed
        for bad in (-1e-12, math.nan, math.inf, True, "0.1"):
            with pytest.raises(SimulationError, match=rf"sensor {what}\['a'\] = "):
                SensorConfig(**{what: {"a": bad}})
        with pytest.raises(SimulationError, match=r"must be >= 0"):
            SensorConfig(**{what: {"a": -0.5}})


def test_sensor_preset_values_hand_computed(thesis):
    # chapter 2: 0.15 deg/s gyros, 0.15 deg inclinometers, 0.16 rad/s at the motor shaft
    deg = math.pi / 180
    s = sensor_preset("thesis", thesis)
    assert s.noise_std == pytest.approx(
        {
            "theta_dot": 0.15 * deg,
            "phi_dot": 0.15 * deg,
            "psi_dot": 0.15 * deg,
            "theta": 0.15 * deg,
            "phi": 0.15 * deg,
            "psi": 0.15 * deg,
            "Omega": 0.16 / 12.0,
            "eta_dot": 0.16 / 36.0,
        },
        rel=1e-15,
    )
    assert s.resolution == {}
    q = sensor_preset("thesis", thesis, quantise=True)
    assert q.resolution == q.noise_std and q.resolution is not q.noise_std
    other = sensor_preset("thesis", thesis.replace(n_w=24.0, n_t=9.0))
    assert other.noise_std["Omega"] == pytest.approx(0.16 / 24.0)
    assert other.noise_std["eta_dot"] == pytest.approx(0.16 / 9.0)
    assert sensor_preset("ideal", thesis) == SensorConfig()
    assert set(SENSOR_PRESETS) == {"thesis"}
    with pytest.raises(SimulationError, match=r"unknown sensor preset 'x'; available: ideal, "):
        sensor_preset("x", thesis)


# ----------------------------------------------------------------- actuator settings


def test_actuator_config_rules_and_arrays():
    a = ActuatorConfig(limits={"u1": 2.0}, time_constants={"u0": 0.02, "u1": 0.0})
    lim, tau = a.arrays(("u0", "u1", "u2"))
    np.testing.assert_array_equal(lim, [math.inf, 2.0, math.inf])
    np.testing.assert_array_equal(tau, [0.02, 0.0, 0.0])
    assert a.min_time_constant() == 0.02
    assert ActuatorConfig().min_time_constant() == math.inf
    assert ActuatorConfig(time_constants={"a": 0.0}).min_time_constant() == math.inf
    assert ActuatorConfig(time_constants={"a": 0.5, "b": 0.1}).min_time_constant() == 0.1
    assert ActuatorConfig.from_dict(a.to_dict()) == a
    assert a.to_dict() == {"limits": {"u1": 2.0}, "time_constants": {"u0": 0.02, "u1": 0.0}}
    ActuatorConfig(limits={"u": math.inf})  # infinite: no limit
    for bad in (0.0, -1.0, math.nan, True, "1"):
        with pytest.raises(SimulationError, match=r"torque limit for 'u' = .* must be positive"):
            ActuatorConfig(limits={"u": bad})
    for bad in (math.nan, math.inf, True, "1"):
        with pytest.raises(SimulationError, match=r"time constant for 'u' = .* must be finite"):
            ActuatorConfig(time_constants={"u": bad})
    with pytest.raises(SimulationError, match=r"time constant for 'u' = -0.01 s must be >= 0"):
        ActuatorConfig(time_constants={"u": -0.01})


def test_torque_from_ratings():
    assert ActuatorConfig.from_ratings(16.5, 0.0764) == pytest.approx(1.2606)
    assert type(ActuatorConfig.from_ratings(2, 3)) is float
    assert ActuatorConfig.from_ratings(0.5, 0.25) == 0.125  # values below 1 are fine
    for bad in ((0.0, 1.0), (1.0, 0.0), (-1.0, 1.0), (1.0, -1.0)):
        with pytest.raises(SimulationError, match="must be positive"):
            ActuatorConfig.from_ratings(*bad)


def test_actuator_presets():
    # 2.2.1: mechanical time constants 19 ms (wheel) and 9.24 ms (turntable)
    a = actuator_preset("thesis")
    assert a.time_constants == {"Gamma_w": 0.019, "Gamma_t": 0.00924} and a.limits == {}
    b = actuator_preset("thesis", limits={"Gamma_w": 3.0})
    assert b.limits == {"Gamma_w": 3.0} and b.time_constants == a.time_constants
    assert actuator_preset("ideal") == ActuatorConfig()
    assert actuator_preset("ideal", limits={"u": 1.0}).limits == {"u": 1.0}
    assert set(ACTUATOR_PRESETS) == {"thesis"}
    with pytest.raises(SimulationError, match=r"unknown actuator preset 'x'; available: ideal, "):
        actuator_preset("x")


# ----------------------------------------------------------------- motors in a run

INTEGRATOR = plants.linear_plant([[0.0]], [[1.0]], ("x",), ("u",))  # x' = u


def _drive(torque, actuators, duration=0.2, T=0.01):
    ctrl = controllers.zero_controller(["u"], T)
    sim = loop.prepare(
        INTEGRATOR,
        ctrl,
        duration,
        feedforward={"u": torque},
        actuators=actuators,
        settings=loop.LoopSettings(sample_period=T),
    )
    return loop.simulate(sim)


@pytest.mark.parametrize("tau", [0.019, 0.05])
def test_motor_lag_first_order_closed_form(tau):
    """A command step c through the lag: a(t) = c (1 - exp(-t/tau)) and, integrated,
    x(t) = c (t - tau (1 - exp(-t/tau)))."""
    c = 1.5
    r = _drive(c, ActuatorConfig(time_constants={"u": tau}))
    t = r.time
    np.testing.assert_allclose(r.torque("u"), c * (1 - np.exp(-t / tau)), rtol=0, atol=1e-4)
    np.testing.assert_allclose(r.torque("u", commanded=True), c)
    x = c * (t - tau * (1 - np.exp(-t / tau)))
    np.testing.assert_allclose(r.state("x"), x, rtol=0, atol=1e-6)


def test_no_lag_follows_at_once():
    r = _drive(1.5, ActuatorConfig())
    np.testing.assert_allclose(r.torque("u"), 1.5)
    np.testing.assert_allclose(r.state("x"), 1.5 * r.time, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("torque", "held"), [(5.0, 2.0), (-5.0, -2.0), (1.9, 1.9)])
def test_motor_limit_clips_the_command(torque, held):
    r = _drive(torque, ActuatorConfig(limits={"u": 2.0}))
    np.testing.assert_array_equal(r.torque("u", commanded=True), held)
    np.testing.assert_allclose(r.state("x"), held * r.time, rtol=1e-12, atol=1e-15)
    assert r.summary["saturated_fraction"] == (1.0 if abs(torque) > 2.0 else 0.0)
    assert r.summary["max_abs_command_0"] == abs(held)


def test_command_exactly_at_the_limit_is_not_saturated():
    r = _drive(2.0, ActuatorConfig(limits={"u": 2.0}))
    assert r.summary["saturated_fraction"] == 0.0
    r = _drive(-2.0, ActuatorConfig(limits={"u": 2.0}))
    assert r.summary["saturated_fraction"] == 0.0


def test_limit_and_lag_together():
    tau = 0.05
    r = _drive(5.0, ActuatorConfig(limits={"u": 2.0}, time_constants={"u": tau}))
    np.testing.assert_allclose(r.torque("u"), 2.0 * (1 - np.exp(-r.time / tau)), atol=1e-4)


# ----------------------------------------------------------------- friction settings


def test_yaw_friction_rules():
    f = YawFriction(0.3, 0.45)
    assert (f.kinematic, f.stiction, f.active) == (0.3, 0.45, True)
    assert not YawFriction().active
    assert YawFriction(0.0, 0.1).active  # stiction alone
    assert YawFriction(1, 2).stiction == 2.0 and type(YawFriction(1, 2).stiction) is float
    assert YawFriction(0.5, 0.5).stiction == 0.5  # equal levels allowed
    assert YawFriction.from_dict(f.to_dict()) == f
    assert f.to_dict() == {"kinematic": 0.3, "stiction": 0.45}
    for name in ("kinematic", "stiction"):
        for bad in (math.nan, math.inf, True, "1"):
            with pytest.raises(SimulationError, match=rf"friction {name} = .* finite number"):
                YawFriction(**{name: bad})
        with pytest.raises(SimulationError, match=rf"friction {name} = -0.1 N m must be zero"):
            YawFriction(**{name: -0.1})
    with pytest.raises(SimulationError, match=r"stiction = 0.2 N m is below the kinematic"):
        YawFriction(0.3, 0.2)


def test_yaw_friction_from_ratio():
    f = YawFriction.from_ratio(0.2, 1.5)
    assert f.kinematic == 0.2 and f.stiction == pytest.approx(0.3)
    assert YawFriction.from_ratio(0.2, 1).stiction == 0.2
    for bad in (0.99, math.nan, math.inf, True, "2"):
        with pytest.raises(SimulationError, match=r"stiction ratio = .* must be a finite number"):
            YawFriction.from_ratio(0.2, bad)


# ----------------------------------------------------------------- stiction in a run

I_YAW = 0.5  # kg m^2: binary-exact torques below
YAW = plants.linear_plant(
    [[0.0, 0.0], [1.0, 0.0]],
    [[1 / I_YAW, 1 / I_YAW], [0.0, 0.0]],
    ("psi_dot", "psi"),
    ("Gamma", "F"),
)


def _yaw_run(torque, friction, duration=1.0, integrator="auto"):
    ctrl = controllers.zero_controller(["Gamma"], 0.01)
    sim = loop.prepare(
        YAW,
        ctrl,
        duration,
        feedforward={"Gamma": torque},
        friction=friction,
        settings=loop.LoopSettings(integrator=integrator),
    )
    return loop.simulate(sim)


def _step(t0, level):
    return lambda t: np.where(t >= t0 - 1e-9, level, 0.0)


@pytest.mark.parametrize("integrator", ["auto", "rk4"])
def test_torque_step_between_the_levels_stays_stuck(integrator):
    # kinematic 0.25, stiction 0.375: a torque of 0.3125 at t = 0.5 s breaks nothing,
    # even though it exceeds the kinematic level; the contact holds it exactly
    r = _yaw_run(_step(0.5, 0.3125), YawFriction(0.25, 0.375), integrator=integrator)
    assert not r.events
    np.testing.assert_array_equal(r.state("psi_dot"), 0.0)
    late = r.time >= 0.5 - 1e-9
    np.testing.assert_allclose(r.friction_torque[late], -0.3125, atol=1e-12)
    np.testing.assert_allclose(r.friction_torque[~late], 0.0, atol=1e-12)
    assert set(r.friction_mode.tolist()) == {1}


@pytest.mark.parametrize("integrator", ["auto", "rk4"])
def test_torque_exactly_at_stiction_stays_stuck(integrator):
    # |F_required| = stiction holds (stuck while |F| <= F_s), at t = 0 and at a later step
    r = _yaw_run(0.375, YawFriction(0.25, 0.375), integrator=integrator)
    assert not r.events and np.all(r.state("psi_dot") == 0.0)
    r = _yaw_run(_step(0.5, -0.375), YawFriction(0.25, 0.375), integrator=integrator)
    assert not r.events and np.all(r.state("psi_dot") == 0.0)


@pytest.mark.parametrize("integrator", ["auto", "rk4"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_torque_step_above_stiction_breaks_away_at_that_sample(integrator, sign):
    # 0.5 N m at t = 0.5 s against stiction 0.375: breakaway exactly then, and the wheel
    # accelerates at (0.5 - 0.25) / I while it slips (kinematic 0.25)
    G, Fk = 0.5, 0.25
    r = _yaw_run(_step(0.5, sign * G), YawFriction(Fk, 0.375), integrator=integrator)
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(0.5, abs=1e-12)
    t = r.time
    expected = np.where(t > 0.5, sign * (G - Fk) / I_YAW * (t - 0.5), 0.0)
    np.testing.assert_allclose(r.state("psi_dot"), expected, atol=1e-9)
    slipping = t > 0.5 + 1e-9
    np.testing.assert_allclose(r.friction_torque[slipping], -sign * Fk, atol=1e-12)
    assert set(r.friction_mode[slipping].tolist()) == {2 if sign > 0 else 3}


def test_controller_state_and_commands_are_recorded_per_sample():
    """A summing controller z_{k+1} = z_k + y_k, u_k = 0.5 z_k + 2 y_k on a still plant
    x = 0.25: z_k = 0.25 k and u_k = 0.125 k + 0.5, recorded at every sample instant."""
    still = plants.linear_plant([[0.0]], [[0.0]], ("x",), ("u",))
    ctrl = controllers.LinearController(
        name="sum",
        Phi=np.array([[1.0]]),
        Gamma=np.array([[1.0]]),
        C=np.array([[0.5]]),
        D=np.array([[2.0]]),
        input_names=("x",),
        output_names=("u",),
        state_names=("z",),
        sample_period=0.01,
    )
    r = loop.simulate(loop.prepare(still, ctrl, 0.1, initial={"x": 0.25}))
    k = np.arange(11)
    np.testing.assert_allclose(r.estimate("z"), 0.25 * k, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.torque("u", commanded=True), 0.125 * k + 0.5, atol=1e-15)
    np.testing.assert_allclose(r.torque("u"), 0.125 * k + 0.5, atol=1e-15)
    np.testing.assert_array_equal(r.friction_torque, 0.0)
    np.testing.assert_array_equal(r.friction_mode, 0)


def test_breakaway_between_sample_instants_is_located():
    """A lagged motor torque 0.5 (1 - exp(-t / 0.05)) passes the stiction 0.375 at
    t = 0.05 ln 4 = 69.3 ms, inside the sample interval [60, 70] ms: the breakaway is
    found there, not at the next sample instant."""
    ctrl = controllers.zero_controller(["Gamma"], 0.01)
    sim = loop.prepare(
        YAW,
        ctrl,
        0.2,
        feedforward={"Gamma": 0.5},
        friction=YawFriction(0.25, 0.375),
        actuators=ActuatorConfig(time_constants={"Gamma": 0.05}),
    )
    r = loop.simulate(sim)
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(0.05 * math.log(4.0), abs=1e-6)
    stuck = r.time < 0.069
    np.testing.assert_array_equal(r.state("psi_dot")[stuck], 0.0)
    assert np.all(r.state("psi_dot")[r.time >= 0.07] > 0)


def test_noise_is_the_seeded_standard_normal_stream_times_its_deviation():
    """Reading k of a still state is x + sigma z_k with z the seeded standard-normal
    stream (numba's generator replays numpy's legacy one), one draw per noisy state and
    sample: a noise-free state beside it draws nothing."""
    for names in (("a",), ("a", "b")):
        n = len(names)
        still = plants.linear_plant(np.zeros((n, n)), np.zeros((n, 1)), names, ("u",))
        sim = loop.prepare(
            still,
            controllers.zero_controller(["u"], 0.01),
            0.1,
            initial={"a": 1.0},
            sensors=SensorConfig(noise_std={"a": 0.5}),
            seed=11,
        )
        r = loop.simulate(sim)
        assert r.measurements is not None
        z = np.random.RandomState(11).standard_normal(11)
        np.testing.assert_allclose(r.measurements[:, 0], 1.0 + 0.5 * z, rtol=1e-12)


COUPLED = plants.linear_plant(
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    [[1 / I_YAW, 1 / I_YAW], [0.0, 0.0], [0.0, 2.0]],
    ("psi_dot", "psi", "w"),
    ("Gamma", "F"),
)  # the contact torque also drives a third state: w' = 2 F


@pytest.mark.parametrize("lag", [0.0, 0.004])
def test_constraint_torque_while_stuck_drives_the_coupled_states(lag):
    """While stuck the contact supplies F = -Gamma, and every state it enters feels it:
    here w' = 2 F, so w = -2 Gamma t (Runge-Kutta steps: forced by the integrator setting
    or by a motor lag, whose torque 0.3125 (1 - exp(-t / lag)) integrates in closed form)."""
    G = 0.3125
    ctrl = controllers.zero_controller(["Gamma"], 0.01)
    sim = loop.prepare(
        COUPLED,
        ctrl,
        0.3,
        feedforward={"Gamma": G},
        friction=YawFriction(0.25, 0.375),
        actuators=ActuatorConfig(time_constants={"Gamma": lag} if lag else {}),
        settings=loop.LoopSettings(integrator="rk4"),
    )
    r = loop.simulate(sim)
    assert not r.events
    t = r.time
    applied = G * t if not lag else G * (t - lag * (1 - np.exp(-t / lag)))
    np.testing.assert_allclose(r.state("w"), -2.0 * applied, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(r.state("psi_dot"), 0.0)
