"""The Python side of the engine (``unicyclist.sim.loop``): its settings, what it packs
for the engine and what it records.

The loop settings' documented defaults and refusals, the substep rule for fast motor
lags, the exact transition matrices of a yaw body that sticks (checked against the
closed form of a constant-rate body: a stuck yaw rate stays exactly zero whatever the
torque), the memory rule of a run's history at its boundary, the recorded metadata, and
the time of a fall (the instant inside the last substep, not a sample instant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.controllers.lti import zero_controller
from unicyclist.errors import SimulationError
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import LoopSettings, prepare, simulate
from unicyclist.sim.plants import linear_plant

INERTIA = 0.25  # kg m^2 of the yaw body (B = 1 / I)


def _yaw_body(torque_first: bool = False, inertia: float = INERTIA):
    """psi_dot' = (F + Gamma) / I, psi' = psi_dot; F (the contact friction) first or last."""
    b = 1.0 / inertia
    inputs = ("F", "Gamma") if not torque_first else ("Gamma", "F")
    return linear_plant([[0.0, 0.0], [1.0, 0.0]], [[b, b], [0.0, 0.0]], ("psi_dot", "psi"), inputs)


def test_the_documented_defaults():
    s = LoopSettings()
    assert s.sample_period == 0.01 and s.substeps == 2
    assert s.pitch_limit == pytest.approx(math.radians(45.0))
    assert s.roll_limit == pytest.approx(math.radians(45.0))
    assert s.event_capacity == 10000 and s.settle_time == 3.0
    assert s.integrator == "auto" and s.computation_delay == 0.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("sample_period", 0.0),
        ("sample_period", -0.01),
        ("sample_period", True),
        ("sample_period", "0.01"),
        ("pitch_limit", 0.0),
        ("roll_limit", True),
        ("substeps", 0),
        ("substeps", 1.5),
        ("substeps", True),
        ("event_capacity", -1),
        ("event_capacity", True),
        ("event_capacity", 2.0),
        ("settle_time", -1.0),
        ("settle_time", True),
        ("settle_time", "3"),
        ("integrator", "euler"),
    ],
)
def test_a_bad_setting_is_refused_by_name(field, value):
    with pytest.raises(SimulationError, match=field):
        LoopSettings(**{field: value})


def test_edges_that_are_allowed():
    assert LoopSettings(settle_time=0.0).settle_time == 0.0
    assert LoopSettings(event_capacity=0).event_capacity == 0
    assert LoopSettings(computation_delay=0.01).computation_delay == 0.01  # one whole sample
    assert LoopSettings(substeps=1).substeps == 1


def test_settings_round_trip_field_by_field():
    s = LoopSettings(
        sample_period=0.02,
        substeps=3,
        pitch_limit=0.5,
        roll_limit=0.6,
        event_capacity=7,
        integrator="rk4",
        settle_time=1.5,
        computation_delay=0.004,
    )
    d = s.to_dict()
    assert d["pitch_limit"] == 0.5 and d["roll_limit"] == 0.6
    assert LoopSettings.from_dict({**d, "substeps_used": 9}) == s


@pytest.mark.parametrize(
    ("tau", "given", "used"),
    [
        (None, 1, 1),  # no lag: as given
        (None, 4, 4),
        (0.01, 1, 2),  # 2 T / tau = 2
        (0.008, 1, 3),  # 2.5: rounded up
        (0.004, 2, 5),
        (0.001, 30, 30),  # as given when that is finer
    ],
)
def test_fast_motor_lags_raise_the_substeps_to_two_per_time_constant(tau, given, used):
    plant = _yaw_body()
    act = ActuatorConfig(time_constants={"Gamma": tau} if tau else {})
    sim = prepare(
        plant,
        zero_controller(plant.input_names, 0.01),
        1.0,
        actuators=act,
        settings=LoopSettings(substeps=given),
    )
    assert sim.substeps == used


@pytest.mark.parametrize(
    ("torque_first", "inertia"), [(False, INERTIA), (True, INERTIA), (False, 1.0)]
)
def test_a_stuck_yaw_body_steps_exactly_and_stays_stuck(torque_first, inertia):
    """Free mode: the exact ZOH of a double integrator (psi_dot += b u T, psi += psi_dot T
    + b u T^2 / 2); stuck mode: the friction torque cancels any torque, so the yaw rate
    stays exactly zero and the heading does not move."""
    plant = _yaw_body(torque_first, inertia)
    T = 0.01
    sim = prepare(plant, zero_controller(plant.input_names, T), 1.0)
    PH, GA = sim.transition_matrices()
    assert PH.shape == (2, 2, 2) and GA.shape == (2, 2, 2)
    rk4 = sim.with_(settings=LoopSettings(integrator="rk4")).transition_matrices()
    assert rk4[0].shape == (2, 2, 2) and rk4[1].shape == (2, 2, 2)  # unused dummies
    b = 1.0 / inertia
    np.testing.assert_allclose(PH[0], [[1.0, 0.0], [T, 1.0]], atol=1e-15)
    np.testing.assert_allclose(GA[0], [[b * T, b * T], [b * T**2 / 2, b * T**2 / 2]], rtol=1e-12)
    np.testing.assert_allclose(PH[1], PH[0], atol=1e-15)  # no yaw dynamics but the torques
    np.testing.assert_allclose(GA[1], np.zeros((2, 2)), atol=1e-15)
    # a sticking run: breakaway level above the torque, the body never moves
    plant_sim = prepare(
        plant,
        zero_controller(plant.input_names, T),
        0.5,
        friction=YawFriction(kinematic=1.0, stiction=1.5),
        feedforward={"Gamma": 1.2},
    )
    r = simulate(plant_sim)
    assert r.metadata["settings"]["exact_linear_steps"] is True
    assert np.all(r.states == 0.0)


def test_a_plant_without_a_friction_input_sticks_as_it_moves():
    plant = linear_plant([[0.0, 0.0], [1.0, 0.0]], [[4.0], [0.0]], ("psi_dot", "psi"), ("Gamma",))
    PH, GA = prepare(plant, zero_controller(plant.input_names, 0.01), 1.0).transition_matrices()
    np.testing.assert_array_equal(PH[1], PH[0])
    np.testing.assert_array_equal(GA[1], GA[0])


def test_a_changed_sample_period_is_not_stepped_with_old_matrices():
    plant = _yaw_body()
    sim = prepare(plant, zero_controller(plant.input_names, 0.01), 1.0)
    PH1, _ = sim.transition_matrices()
    other = sim.with_(settings=LoopSettings(sample_period=0.02))
    PH2, _ = other.transition_matrices()
    assert PH2[0][1, 0] == pytest.approx(0.02) and PH1[0][1, 0] == pytest.approx(0.01)


def test_the_initial_state_is_checked_and_taken_as_floats():
    plant = _yaw_body()
    ctrl = zero_controller(plant.input_names, 0.01)
    with pytest.raises(SimulationError, match=r"shape \(3,\), expected \(2,\)"):
        prepare(plant, ctrl, 1.0, initial=np.zeros(3))
    with pytest.raises(SimulationError, match="finite"):
        prepare(plant, ctrl, 1.0, initial=np.array([math.nan, 0.0]))
    sim = prepare(plant, ctrl, 1.0, initial=np.array([1, 0]))
    assert sim.x0.dtype == np.float64
    r = simulate(sim)
    assert r.states[-1, 1] == pytest.approx(1.0 * sim.duration)


def test_a_signal_of_the_wrong_shape_is_refused():
    plant = _yaw_body()
    for bad, got in (
        (lambda t: np.zeros(t.size + 1), r"\(101,\) values for 100 sample times"),
        (lambda t: "1 N m", "text values"),
        (lambda t: [[1.0, 2.0]], r"\(1, 2\) values"),
    ):
        with pytest.raises(SimulationError, match="feed-forward input 'Gamma' gives " + got):
            prepare(
                plant, zero_controller(plant.input_names, 0.01), 1.0, feedforward={"Gamma": bad}
            )
    ok = prepare(
        plant, zero_controller(plant.input_names, 0.01), 1.0, feedforward={"Gamma": lambda t: 2.0}
    )
    assert np.all(ok.feedforward[:, 1] == 2.0)


def _integrator():
    """A controller with a state (it integrates the heading, and commands nothing)."""
    from unicyclist.controllers.lti import LinearController

    return LinearController(
        name="integrator",
        Phi=np.array([[1.0]]),
        Gamma=np.array([[0.01]]),
        C=np.array([[0.0]]),
        D=np.array([[0.0]]),
        input_names=("psi",),
        output_names=("Gamma",),
        state_names=("z",),
        sample_period=0.01,
    )


def test_the_history_fits_the_memory_rule_exactly_at_its_boundary(monkeypatch):
    """A run keeps n + 2 m + 4 floats per sample instant when prepared (states,
    commands, torques, time, friction, mode, reference), then n + nz + 2 m + 2 per row of
    ``n_steps + 2`` rows when it runs."""
    plant = _yaw_body()
    ctrl = zero_controller(plant.input_names, 0.01)
    n, m = plant.n, plant.m
    steps = 100
    need = steps * (n + 2 * m + 4) * 8
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(need))
    prepare(plant, ctrl, 1.0)
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(need - 1))
    with pytest.raises(SimulationError, match="duration 1 s needs"):
        prepare(plant, ctrl, 1.0)
    monkeypatch.delenv("UNICYCLIST_MEMORY_LIMIT")
    sim = prepare(plant, _integrator(), 1.0)
    nz = sim.controller.initial_state.size
    assert nz > 0
    run_need = (steps + 2) * (n + nz + 2 * m + 2) * 8
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(run_need))
    simulate(sim)
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(run_need - 1))
    with pytest.raises(SimulationError, match="needs"):
        simulate(sim)


def test_the_metadata_records_the_plant_and_start_as_they_are():
    plant = linear_plant(
        [[0.0, 0.0], [1.0, 0.0]],
        [[4.0], [0.0]],
        ("psi_dot", "psi"),
        ("Gamma",),
        kind="linear",
        wheel_speed=3.0,
        description="a yaw body",
    )
    given = {"note": "kept"}
    sim = prepare(
        plant, zero_controller(plant.input_names, 0.01), 0.1, initial={"psi": 0.25}, metadata=given
    )
    r = simulate(sim)
    meta = r.metadata
    assert r.events == [] and r.events_dropped == 0
    assert meta["note"] == "kept"
    given["note"] = "changed later"
    assert sim.metadata["note"] == "kept"  # a copy of the caller's mapping
    assert meta["plant"] == {
        "kind": "linear",
        "description": "a yaw body",
        "wheel_speed": 3.0,
        "states": ["psi_dot", "psi"],
        "inputs": ["Gamma"],
    }
    assert meta["initial_state"] == {"psi_dot": 0.0, "psi": 0.25}
    assert meta["settings"]["substeps_used"] == 1


def test_a_fall_ends_inside_its_substep_not_at_a_sample():
    """An inverted pendulum theta'' = (g / l) theta from 0.1 rad falls past 45 degrees at
    t = acosh(limit / 0.1) / omega (closed form): the fall event is at that instant
    (linear interpolation within the substep) and the last row at the end of that
    substep, not at the next sample."""
    w2 = 9.81 / 0.5
    plant = linear_plant(
        [[0.0, w2], [1.0, 0.0]], [[0.0], [0.0]], ("theta_dot", "theta"), ("Gamma",)
    )
    sim = prepare(
        plant,
        zero_controller(plant.input_names, 0.01),
        5.0,
        initial={"theta": 0.1},
        settings=LoopSettings(substeps=8, integrator="rk4"),
    )
    r = simulate(sim)
    t_fall = math.acosh(math.radians(45.0) / 0.1) / math.sqrt(w2)
    assert r.summary["status"] != 0
    assert r.events[-1].kind.startswith("fall")
    assert r.events[-1].time == pytest.approx(t_fall, abs=1e-4)
    # the last row is the end of the substep it fell in: after the fall, before the sample
    assert t_fall <= r.time[-1] <= t_fall + 0.01 / 8 + 1e-12
    assert r.time[-1] < r.time[-2] + 0.01 - 1e-9


def test_the_motors_read_their_gear_ratios_from_a_nonlinear_robot_only():
    """A motor's top speed is at its shaft: the engine scales the plant's rates by the gear
    ratio read from the parameter vector of a nonlinear plant (FIELD_NAMES order), which
    a linear plant lacks (it takes no top speeds)."""
    from unicyclist.params import FIELD_NAMES, preset
    from unicyclist.sim.plants import nonlinear_plant

    act = ActuatorConfig(
        limits={"Gamma_w": 4.0, "Gamma_t": 1.0}, speed_limits={"Gamma_w": 300.0, "Gamma_t": 200.0}
    )
    full = nonlinear_plant("full", preset("thesis"))
    sim = prepare(full, zero_controller(full.input_names, 0.01), 0.1, actuators=act)
    motors = sim.engine_inputs()[4]
    names = full.input_names
    assert motors.speed_ratio[names.index("Gamma_w")] == FIELD_NAMES.index("n_w")
    assert motors.speed_ratio[names.index("Gamma_t")] == FIELD_NAMES.index("n_t")
    assert motors.speed_max[names.index("Gamma_w")] == 300.0
