"""The ride loop's summary and fall events on a plant whose motion is known exactly: a
constant open-loop torque through x' = b u makes pitch, roll, heading and wheel speed
ramps, so every summary field and each fall time (linear interpolation inside the sample,
exact for a ramp) is worked out by hand.

Then the loop's bookkeeping on other hand-checkable rides: states and inputs at index 0,
the row of a fall, the fall limits themselves, the torque-speed line at the shaft, the
event buffers, and friction events located inside a sample (thesis 6.2) on torques that
are lagged or quadratic in time, where the event time is a closed-form root. These tests
also run without the JIT (``NUMBA_DISABLE_JIT=1``), as the mutation selection of the ride
loop runs them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.controllers import lti
from unicyclist.sim import engine, loop, plants
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import YawFriction

T = 0.01
RATES = {"theta": 0.2, "phi": -0.3, "psi": 0.4, "Omega": 1.5}


def _ramp(order: tuple[str, ...], duration: float, refs=("psi_c", "Omega_c"), **settings):
    """Ramps at RATES from zero driven by u = 1 (feed-forward; a second input w = -2 moves
    nothing), under a controller that reads psi_c and Omega_c and commands nothing."""
    b = np.array([[RATES[s], 0.0] for s in order])
    plant = plants.linear_plant(np.zeros((4, 4)), b, order, ("u", "w"))
    k = lti.LinearController(
        name="reader",
        Phi=np.zeros((0, 0)),
        Gamma=np.zeros((0, 2)),
        C=np.zeros((1, 0)),
        D=np.zeros((1, 2)),
        input_names=tuple(refs),
        output_names=("u",),
        state_names=(),
        sample_period=T,
    )
    sim = loop.prepare(
        plant,
        k,
        duration,
        references={"psi_c": 0.5, "Omega_c": 2.0},
        feedforward={"u": 1.0, "w": -2.0},
        settings=loop.LoopSettings(**settings),
    )
    return loop.simulate(sim)


@pytest.mark.parametrize(
    "order",
    [
        ("theta", "phi", "psi", "Omega"),
        ("phi", "psi", "Omega", "theta"),
        ("psi", "Omega", "theta", "phi"),
        ("Omega", "theta", "phi", "psi"),
    ],  # each first once
)
@pytest.mark.parametrize("refs", [("psi_c", "Omega_c"), ("Omega_c", "psi_c")])
def test_summary_of_ramps(order, refs):
    r = _ramp(order, 1.0, refs, settle_time=0.5)
    s = r.summary
    assert s["status"] == 0 and s["t_end"] == pytest.approx(1.0, rel=1e-12)
    assert s["max_abs_pitch"] == pytest.approx(0.2, rel=1e-12)
    assert s["max_abs_roll"] == pytest.approx(0.3, rel=1e-12)
    assert s["final_heading"] == pytest.approx(0.4, rel=1e-12)
    assert s["final_wheel_speed"] == pytest.approx(1.5, rel=1e-12)
    # the settled errors: samples 50 .. 99 (the last 0.5 s of commands held)
    k = np.arange(50, 100)
    assert s["settled_heading_error"] == pytest.approx(
        np.mean(np.abs(0.5 - 0.4 * k * T)), rel=1e-12
    )
    assert s["settled_speed_error"] == pytest.approx(np.mean(np.abs(2.0 - 1.5 * k * T)), rel=1e-12)
    assert s["rms_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert s["rms_command_1"] == pytest.approx(2.0, rel=1e-12)
    assert s["max_abs_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert s["max_abs_command_1"] == pytest.approx(2.0, rel=1e-12)
    assert s["max_abs_command"] == pytest.approx(2.0, rel=1e-12)
    assert s["saturated_fraction"] == 0.0 and s["stick_slip_events"] == 0


def test_no_settled_errors_without_the_states():
    """Without a heading or wheel-speed reference the settled errors are NaN."""
    plant = plants.linear_plant(np.zeros((2, 2)), [[0.2], [0.4]], ("theta", "psi"), ("u",))
    r = loop.simulate(
        loop.prepare(plant, lti.zero_controller(["u"], T), 0.2, feedforward={"u": 1.0})
    )
    assert math.isnan(r.summary["settled_heading_error"])
    assert math.isnan(r.summary["settled_speed_error"])
    assert math.isnan(r.summary["final_wheel_speed"])
    assert r.summary["max_abs_roll"] == 0.0
    assert r.summary["max_abs_pitch"] == pytest.approx(0.04, rel=1e-12)


@pytest.mark.parametrize(
    ("limits", "kind", "t_fall"),
    [
        # pitch 0.2 t passes 0.101 at t = 0.505 s, inside the sample [0.50, 0.51]
        ({"pitch_limit": 0.101, "roll_limit": 1.0}, "fall_pitch", 0.505),
        # roll |-0.3 t| passes 0.1515 at t = 0.505 s
        ({"pitch_limit": 1.0, "roll_limit": 0.1515}, "fall_roll", 0.505),
    ],
)
@pytest.mark.parametrize(
    "order", [("theta", "phi", "psi", "Omega"), ("phi", "theta", "psi", "Omega")]
)
def test_fall_time_is_interpolated_inside_the_sample(limits, kind, t_fall, order):
    r = _ramp(order, 1.0, **limits)
    assert r.stop_event is not None and r.stop_event.kind == kind
    assert r.stop_event.time == pytest.approx(t_fall, rel=1e-9)
    assert r.summary["status"] == (10 if kind == "fall_pitch" else 11)
    assert r.summary["t_end"] == pytest.approx(0.51, rel=1e-12)
    # the last row is the state at the end of the sample that fell
    assert r.state("theta")[-1] == pytest.approx(0.2 * 0.51, rel=1e-12)
    assert r.summary["max_abs_pitch"] == pytest.approx(0.2 * 0.51, rel=1e-12)
    assert r.summary["max_abs_roll"] == pytest.approx(0.3 * 0.51, rel=1e-12)


def test_stuck_fraction_counts_the_samples_held_by_stiction():
    """A yaw body (I = 0.4 kg m^2) held by stiction 0.45 N m: under 0.3 N m it never
    moves (every sample stuck); from 0.3 rad/s under kinematic friction 0.3 N m and no
    torque it stops after 0.3 * 0.4 / 0.3 = 0.4 s and stays stuck: 60 of 100 samples."""
    A = [[0.0, 0.0], [1.0, 0.0]]
    B = [[1 / 0.4, 1 / 0.4], [0.0, 0.0]]
    body = plants.linear_plant(A, B, ("psi_dot", "psi"), ("Gamma", "F"))
    friction = YawFriction(0.3, 0.45)
    ctrl = lti.zero_controller(["Gamma"], T)
    held = loop.simulate(
        loop.prepare(body, ctrl, 1.0, feedforward={"Gamma": 0.3}, friction=friction)
    )
    assert held.summary["stuck_fraction"] == 1.0 and held.summary["stick_slip_events"] == 0
    stops = loop.simulate(
        loop.prepare(body, ctrl, 1.0, initial={"psi_dot": 0.3}, friction=friction)
    )
    assert stops.summary["stick_slip_events"] == 1
    # 0.5 N m from rest exceeds the stiction: one breakaway at the first sample instant
    moves = loop.simulate(
        loop.prepare(body, ctrl, 0.2, feedforward={"Gamma": 0.5}, friction=friction)
    )
    assert moves.summary["stick_slip_events"] == 1 and moves.summary["stuck_fraction"] == 0.0
    assert [e.kind for e in moves.events] == ["breakaway"] and moves.events[0].time == 0.0
    assert stops.summary["stuck_fraction"] == pytest.approx(0.6, abs=1e-12)


def test_a_plant_without_inputs_has_zero_commands():
    plant = plants.linear_plant([[0.0]], np.zeros((1, 0)), ("theta",), ())
    r = loop.simulate(loop.prepare(plant, lti.zero_controller([], T), 0.05, initial={"theta": 0.1}))
    for f in (
        "rms_command_0",
        "rms_command_1",
        "max_abs_command",
        "max_abs_command_0",
        "max_abs_command_1",
    ):
        assert r.summary[f] == 0.0
    assert r.summary["max_abs_pitch"] == 0.1


def test_breakaway_at_a_later_sample_is_counted():
    """Stuck at rest until the held torque steps to 0.5 N m (above the stiction 0.45) at
    t = 0.1 s: one breakaway, at that sample instant; stuck for the 10 samples before."""
    body = plants.linear_plant(
        [[0.0, 0.0], [1.0, 0.0]],
        [[1 / 0.4, 1 / 0.4], [0.0, 0.0]],
        ("psi_dot", "psi"),
        ("Gamma", "F"),
    )
    step = lambda t: np.where(t >= 0.1 - 1e-9, 0.5, 0.0)  # noqa: E731
    r = loop.simulate(
        loop.prepare(
            body,
            lti.zero_controller(["Gamma"], T),
            0.3,
            feedforward={"Gamma": step},
            friction=YawFriction(0.3, 0.45),
        )
    )
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(0.1, abs=1e-12)
    assert r.summary["stick_slip_events"] == 1
    assert r.summary["stuck_fraction"] == pytest.approx(10 / 30, abs=1e-12)


def test_settled_errors_over_a_single_sample():
    r = _ramp(("theta", "phi", "psi", "Omega"), 1.0, settle_time=T)
    assert r.summary["settled_heading_error"] == pytest.approx(abs(0.5 - 0.4 * 0.99), rel=1e-12)
    assert r.summary["settled_speed_error"] == pytest.approx(abs(2.0 - 1.5 * 0.99), rel=1e-12)


# ---------------------------------------------------------------- the loop's bookkeeping
# (these run without the JIT too: the mutation selection of run_one / run_batch runs them so)

I_YAW = 0.5  # kg m^2: binary-exact torques below
YAW_A = [[0.0, 0.0], [1.0, 0.0]]  # psi' = psi_dot


def _yaw_body(inputs=("Gamma", "F")):
    """A yaw body I psi_ddot = Gamma + F, its inputs in the order given."""
    return plants.linear_plant(
        YAW_A, [[1 / I_YAW] * len(inputs), [0.0] * len(inputs)], ("psi_dot", "psi"), inputs
    )


def _zero(names):
    return lti.zero_controller(list(names), T)


def _engine_run(sim, capacity=16, **parts):
    """``engine.run_one`` called directly, with parts of its typed inputs replaced and its
    output buffers filled with NaN first (what the loop writes is what the test sees)."""
    plant, ctrl, lp, sens, motors, fric = sim.engine_inputs()
    given = {"plant": plant, "loop": lp, "sensors": sens, "motors": motors, "friction": fric}
    given.update(parts)
    N = sim.n_steps + 2
    n, m, nz = sim.plant.n, sim.plant.m, sim.controller.initial_state.size
    out = engine.Recording(
        True,
        np.full((N, n), np.nan),
        np.full((N, nz), np.nan),
        np.full((N, m), np.nan),
        np.full((N, m), np.nan),
        np.full(N, np.nan),
        np.zeros(N, dtype=np.int8),
        np.full(capacity, np.nan),
        np.zeros(capacity, dtype=np.int16),
        np.full(engine.N_SUMMARY, np.nan),
        np.full((N, given["sensors"].meas.size), np.nan),
    )
    rows, n_ev = engine.run_one(
        sim.plant.rhs,
        sim.controller.step,
        given["plant"],
        ctrl,
        given["loop"],
        given["sensors"],
        given["motors"],
        given["friction"],
        out,
    )
    return rows, n_ev, out


@pytest.mark.parametrize("integrator", ["auto", "rk4"])
def test_final_yaw_rate_of_a_body_spun_up(integrator):
    """0.25 N m on 0.5 kg m^2 without friction: psi_dot = 0.5 t, psi = 0.25 t^2 (the yaw
    rate is state 0: a state at index 0 is a state); a plant without a yaw rate gives NaN."""
    sim = loop.prepare(
        _yaw_body(),
        _zero(["Gamma"]),
        0.5,
        feedforward={"Gamma": 0.25},
        settings=loop.LoopSettings(integrator=integrator),
    )
    s = loop.simulate(sim).summary
    assert s["final_yaw_rate"] == pytest.approx(0.25, rel=1e-12)
    assert s["final_heading"] == pytest.approx(0.0625, rel=1e-12)
    assert math.isnan(_ramp(("theta", "phi", "psi", "Omega"), 0.1).summary["final_yaw_rate"])


@pytest.mark.parametrize("inputs", [("Gamma", "F"), ("F", "Gamma")])
@pytest.mark.parametrize("integrator", ["auto", "rk4"])
def test_contact_torque_is_added_to_the_applied_friction_input(inputs, integrator):
    """Stuck under Gamma = 0.3125 N m plus an external 0.0625 N m on F (stiction 0.5): the
    contact supplies -(0.3125 + 0.0625) = -0.375 N m, so the F input applied is
    0.0625 - 0.375 = -0.3125 N m, and the body never turns (F first or second)."""
    sim = loop.prepare(
        _yaw_body(inputs),
        _zero(["Gamma"]),
        0.2,
        feedforward={"Gamma": 0.3125, "F": 0.0625},
        friction=YawFriction(0.25, 0.5),
        settings=loop.LoopSettings(integrator=integrator),
    )
    r = loop.simulate(sim)
    assert not r.events and r.summary["stuck_fraction"] == 1.0
    np.testing.assert_array_equal(r.state("psi_dot"), 0.0)
    np.testing.assert_allclose(r.friction_torque, -0.375, rtol=1e-12)
    np.testing.assert_allclose(r.torque("F"), -0.3125, rtol=1e-12)
    np.testing.assert_allclose(r.torque("F", commanded=True), 0.0625, rtol=1e-12)
    np.testing.assert_allclose(r.torque("Gamma"), 0.3125, rtol=1e-12)
    assert r.summary["max_abs_command"] == 0.3125  # the external torque on F is not a motor's


def test_a_one_sample_ride():
    """One sample of u = 1, w = -2: every mean is over that one sample (psi = 0 then,
    the references 0.5 and 2.0)."""
    s = _ramp(("theta", "phi", "psi", "Omega"), T).summary
    assert s["status"] == 0 and s["t_end"] == pytest.approx(T, rel=1e-12)
    assert s["rms_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert s["rms_command_1"] == pytest.approx(2.0, rel=1e-12)
    assert s["settled_heading_error"] == pytest.approx(0.5, rel=1e-12)
    assert s["settled_speed_error"] == pytest.approx(2.0, rel=1e-12)
    assert s["final_heading"] == pytest.approx(0.4 * T, rel=1e-12)


PITCH_YAW = plants.linear_plant(
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    [[0.2, 0.0, 0.0], [0.0, 1 / I_YAW, 1 / I_YAW], [0.0, 0.0, 0.0]],
    ("theta", "psi_dot", "psi"),
    ("u", "Gamma", "F"),
)  # theta' = 0.2 u and a yaw body beside it


@pytest.mark.parametrize(("limit", "t_fall"), [(0.0505, 0.505), (0.0005, 0.005)])
def test_fractions_and_rms_of_a_ride_that_falls_count_the_sample_that_fell(limit, t_fall):
    """u = 1 clipped to 0.5 at every sample (theta = 0.1 t) while the yaw body is held by
    stiction: falling at t_fall, inside sample 50 (or the first one), every sample held
    was saturated and stuck, so both fractions are 1 and the RMS command is 0.5."""
    sim = loop.prepare(
        PITCH_YAW,
        _zero(["u"]),
        1.0,
        feedforward={"u": 1.0, "F": 0.125},
        friction=YawFriction(0.3, 0.45),
        actuators=ActuatorConfig(limits={"u": 0.5}),
        settings=loop.LoopSettings(pitch_limit=limit),
    )
    r = loop.simulate(sim)
    s = r.summary
    assert r.stop_event is not None and r.stop_event.kind == "fall_pitch"
    assert r.stop_event.time == pytest.approx(t_fall, rel=1e-9)
    assert s["saturated_fraction"] == 1.0 and s["stuck_fraction"] == 1.0
    assert s["rms_command_0"] == pytest.approx(0.5, rel=1e-12)
    assert s["rms_command_1"] == 0.0 and s["max_abs_command"] == 0.5


def test_no_settled_errors_when_the_ride_falls_before_settling():
    """Settling is averaged over the last 0.2 s (from sample 80); a fall at 0.505 s
    leaves no settled sample, so both settled errors are NaN."""
    r = _ramp(("theta", "phi", "psi", "Omega"), 1.0, pitch_limit=0.101, settle_time=0.2)
    assert r.fell
    assert math.isnan(r.summary["settled_heading_error"])
    assert math.isnan(r.summary["settled_speed_error"])


@pytest.mark.parametrize("integrator", ["auto", "rk4"])
def test_resting_exactly_at_the_fall_limits_is_no_fall(integrator):
    """The robot falls once |theta| or |phi| exceeds its limit: resting exactly on both
    limits is not a fall; starting beyond one is a fall at t = 0."""
    still = plants.linear_plant(np.zeros((2, 2)), np.zeros((2, 1)), ("theta", "phi"), ("u",))
    limits = loop.LoopSettings(pitch_limit=0.25, roll_limit=0.5, integrator=integrator)
    r = loop.simulate(
        loop.prepare(
            still, _zero(["u"]), 0.05, initial={"theta": -0.25, "phi": 0.5}, settings=limits
        )
    )
    assert r.completed and not r.events
    assert r.summary["max_abs_pitch"] == 0.25 and r.summary["max_abs_roll"] == 0.5
    for state, value, kind in (("theta", 0.3, "fall_pitch"), ("phi", -0.6, "fall_roll")):
        r = loop.simulate(
            loop.prepare(still, _zero(["u"]), 0.05, initial={state: value}, settings=limits)
        )
        assert [(e.kind, e.time) for e in r.events] == [(kind, 0.0)]
        assert r.summary["t_end"] == pytest.approx(T if integrator == "auto" else T / 2)


def test_a_fall_inside_a_substep_ends_the_run_there():
    """Runge-Kutta substeps of 5 ms: theta = 0.2 t passes 0.1005 at 0.5025 s, inside the
    first substep of sample 50, where the run stops (one event, t_end = 0.505 s)."""
    r = _ramp(("theta", "phi", "psi", "Omega"), 1.0, pitch_limit=0.1005, integrator="rk4")
    assert [e.kind for e in r.events] == ["fall_pitch"]
    assert r.events[0].time == pytest.approx(0.5025, rel=1e-9)
    assert r.summary["t_end"] == pytest.approx(0.505, rel=1e-12)
    assert r.time[-1] == pytest.approx(0.505, rel=1e-12)
    assert r.state("theta")[-1] == pytest.approx(0.101, rel=1e-12)


def test_a_fall_leaves_the_angle_a_plant_lacks_at_zero():
    """A plant without theta that falls in roll has no pitch to report (0), and one
    without phi that falls in pitch no roll, whatever its last state holds."""
    roll = plants.linear_plant(np.zeros((2, 2)), [[-0.3], [0.4]], ("phi", "psi"), ("u",))
    pitch = plants.linear_plant(np.zeros((2, 2)), [[0.2], [1.5]], ("theta", "Omega"), ("u",))
    limits = loop.LoopSettings(pitch_limit=0.101, roll_limit=0.1515)
    r = loop.simulate(
        loop.prepare(roll, _zero(["u"]), 1.0, feedforward={"u": 1.0}, settings=limits)
    )
    assert r.stop_event is not None and r.stop_event.kind == "fall_roll"
    assert r.summary["max_abs_pitch"] == 0.0
    assert r.summary["max_abs_roll"] == pytest.approx(0.3 * 0.51, rel=1e-12)
    r = loop.simulate(
        loop.prepare(pitch, _zero(["u"]), 1.0, feedforward={"u": 1.0}, settings=limits)
    )
    assert r.stop_event is not None and r.stop_event.kind == "fall_pitch"
    assert r.summary["max_abs_roll"] == 0.0
    assert r.summary["max_abs_pitch"] == pytest.approx(0.2 * 0.51, rel=1e-12)
    assert r.summary["final_wheel_speed"] == pytest.approx(1.5 * 0.51, rel=1e-12)


def test_the_row_of_a_fall_holds_the_true_state_and_the_held_torques():
    """Noisy pitch readings until the fall; the fall's row, which no sensor sampled, holds
    the true state as its reading, the torques held over that sample and no friction."""
    from unicyclist.sim.sensors import SensorConfig

    order = ("theta", "phi", "psi", "Omega")
    b = np.array([[RATES[s], 0.0] for s in order])
    plant = plants.linear_plant(np.zeros((4, 4)), b, order, ("u", "w"))
    sim = loop.prepare(
        plant,
        _zero(["u"]),
        1.0,
        feedforward={"u": 1.0, "w": -2.0},
        sensors=SensorConfig(noise_std={"theta": 0.01}),
        seed=5,
        settings=loop.LoopSettings(pitch_limit=0.101),
    )
    r = loop.simulate(sim)
    assert r.fell and r.measurements is not None and r.measurements.shape[0] == 52
    np.testing.assert_array_equal(r.measurements[-1], r.states[-1])
    z = np.random.RandomState(5).standard_normal(51)
    np.testing.assert_allclose(
        r.measurements[:-1, 0], r.states[:-1, 0] + 0.01 * z, rtol=1e-12, atol=1e-15
    )
    np.testing.assert_array_equal(r.measurements[:-1, 1:], r.states[:-1, 1:])
    np.testing.assert_array_equal(r.applied[-1], [1.0, -2.0])
    np.testing.assert_array_equal(r.commands[-1], [1.0, -2.0])
    assert r.friction_torque[-1] == 0.0


def test_the_final_instant_repeats_the_last_samples_feedforward():
    """u = 1 + t per sample over five samples: the command at t_k is 1 + k T, and the
    final instant (t = 5 T, recorded only) repeats the last sample's 1 + 4 T."""
    still = plants.linear_plant([[0.0]], [[0.0]], ("x",), ("u",))
    r = loop.simulate(
        loop.prepare(still, _zero(["u"]), 5 * T, feedforward={"u": lambda t: 1.0 + t})
    )
    k = np.arange(6)
    np.testing.assert_allclose(
        r.torque("u", commanded=True), 1.0 + T * np.minimum(k, 4), rtol=1e-12
    )
    assert r.summary["rms_command_0"] == pytest.approx(
        math.sqrt(np.mean((1.0 + T * np.arange(5)) ** 2)), rel=1e-12
    )


def test_seed_zero_reseeds_the_sensor_noise():
    """Seed 0 is a seed like any other: after a run with seed 1, a run with seed 0 reads
    the seed-0 standard-normal stream from its start."""
    from unicyclist.sim.sensors import SensorConfig

    still = plants.linear_plant([[0.0]], [[0.0]], ("a",), ("u",))
    runs = {}
    for seed in (1, 0):
        sim = loop.prepare(
            still,
            _zero(["u"]),
            0.1,
            initial={"a": 1.0},
            sensors=SensorConfig(noise_std={"a": 0.5}),
            seed=seed,
        )
        runs[seed] = loop.simulate(sim).measurements[:, 0]
    z = np.random.RandomState(0).standard_normal(11)
    np.testing.assert_allclose(runs[0], 1.0 + 0.5 * z, rtol=1e-12)


@pytest.mark.parametrize(
    ("command", "ratio", "held", "saturated"),
    [
        (1.5, 0, 1.2, 1.0),  # shaft speed 2 x 2 = 4 of 10 rad/s: the line allows 2 (1 - 0.4)
        (1.5, -1, 1.5, 0.0),  # no ratio: speed 2, line at 1.6, above the command
        (-1.5, 0, -1.5, 0.0),  # braking against the motion: the full command
        (3.0, -1, 1.6, 1.0),  # clipped to the peak 2, then to the line 2 (1 - 0.2)
        (-3.0, 0, -2.0, 1.0),  # braking: the peak only
    ],
)
def test_torque_speed_line_in_the_loop(command, ratio, held, saturated):
    """Peak 2 N m, top speed 10 rad/s at the shaft, whose speed is
    p[ratio] (x_a + 3 x_b) with x = (0.5, 0.5) held still; the linear plant's parameter
    vector starts with its state count, p[0] = 2, used here as the gear ratio."""
    still = plants.linear_plant(np.zeros((2, 2)), np.zeros((2, 1)), ("a", "b"), ("u",))
    sim = loop.prepare(
        still, _zero(["u"]), 5 * T, initial={"a": 0.5, "b": 0.5}, feedforward={"u": command}
    )
    motors = engine.MotorData(
        limits=np.array([2.0]),
        tau=np.array([0.0]),
        speed_max=np.array([10.0]),
        speed_gain=np.array([[1.0, 3.0]]),
        speed_ratio=np.array([ratio], dtype=np.int64),
    )
    rows, _, out = _engine_run(sim, motors=motors)
    assert rows == 6
    np.testing.assert_allclose(out.C[:rows, 0], held, rtol=1e-12)
    np.testing.assert_allclose(out.A[:rows, 0], held, rtol=1e-12)
    s = dict(zip(engine.SUMMARY_FIELDS, out.summary, strict=True))
    assert s["saturated_fraction"] == saturated
    assert s["max_abs_command_0"] == pytest.approx(abs(held), rel=1e-12)


def test_exact_steps_follow_the_exponential():
    """x' = -10 x + 10 u under u = 1: the exact zero-order-hold steps give 1 - exp(-10 t)
    to rounding; Runge-Kutta steps of the same plant are 1e-9 off."""
    plant = plants.linear_plant([[-10.0]], [[10.0]], ("x",), ("u",))
    sim = loop.prepare(plant, _zero(["u"]), 0.5, feedforward={"u": 1.0})
    r = loop.simulate(sim)
    np.testing.assert_allclose(r.state("x"), -np.expm1(-10.0 * r.time), rtol=0, atol=1e-14)
    rk4 = loop.simulate(sim.with_(settings=loop.LoopSettings(integrator="rk4")))
    err = np.max(np.abs(rk4.state("x") + np.expm1(-10.0 * rk4.time)))
    assert 1e-11 < err < 1e-7


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lagged_breakaway_inside_a_sample_then_slip(sign):
    """A lagged torque a = 0.5 sign (1 - exp(-t / 0.05)) against stiction 0.375 breaks
    away at t* = 0.05 ln 4 (inside a sample); then the body slips in the torque's direction
    under the kinematic 0.25: psi_dot = sign (0.25 (t - t*) + 0.5 tau (exp(-t / tau) -
    exp(-t* / tau))) / I. The motor's lag carries on across the event."""
    tau = 0.05
    sim = loop.prepare(
        _yaw_body(),
        _zero(["Gamma"]),
        0.2,
        feedforward={"Gamma": 0.5 * sign},
        friction=YawFriction(0.25, 0.375),
        actuators=ActuatorConfig(time_constants={"Gamma": tau}),
    )
    r = loop.simulate(sim)
    ts = tau * math.log(4.0)
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(ts, abs=1e-6)  # Runge-Kutta steps of tau / 10
    t = r.time
    np.testing.assert_allclose(
        r.torque("Gamma"), 0.5 * sign * -np.expm1(-t / tau), rtol=0, atol=1e-6
    )
    slip = np.where(
        t > ts, 0.25 * (t - ts) + 0.5 * tau * (np.exp(-t / tau) - np.exp(-ts / tau)), 0.0
    )
    np.testing.assert_allclose(r.state("psi_dot"), sign * slip / I_YAW, rtol=0, atol=1e-6)
    moving = t > ts
    np.testing.assert_allclose(r.friction_torque[moving], -0.25 * sign, rtol=1e-12)
    assert set(r.friction_mode[moving].tolist()) == {2 if sign > 0 else 3}


YAW_PITCH_EVENTS = plants.linear_plant(
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    [[0.2, 0.0, 0.0], [0.0, 1 / I_YAW, 1 / I_YAW], [0.0, 0.0, 0.0]],
    ("theta", "psi_dot", "psi"),
    ("u", "Gamma", "F"),
)


def _three_events(capacity):
    """Stuck until Gamma = 0.5 N m (stiction 0.45) at 0.1 s: breakaway then; slipping
    against 0.3 N m, psi_dot = 0.4 (t - 0.1) until 0.2 s, when Gamma ends; then it slows at
    0.6 rad/s^2 and sticks at 0.2 + 0.04 / 0.6 s; theta = 0.2 t falls past 0.101 at 0.505 s."""
    gamma = lambda t: np.where((t >= 0.1 - 1e-9) & (t < 0.2 - 1e-9), 0.5, 0.0)  # noqa: E731
    sim = loop.prepare(
        YAW_PITCH_EVENTS,
        _zero(["u"]),
        1.0,
        feedforward={"u": 1.0, "Gamma": gamma},
        friction=YawFriction(0.3, 0.45),
        settings=loop.LoopSettings(pitch_limit=0.101, event_capacity=capacity),
    )
    return loop.simulate(sim)


def test_events_at_a_sample_inside_one_and_a_fall_are_timed_and_counted():
    r = _three_events(10)
    assert [e.kind for e in r.events] == ["breakaway", "stick", "fall_pitch"]
    np.testing.assert_allclose(
        [e.time for e in r.events], [0.1, 0.2 + 0.04 / 0.6, 0.505], rtol=1e-9
    )
    assert r.summary["stick_slip_events"] == 2
    for capacity, kept in ((0, 0), (1, 1), (2, 2)):
        c = _three_events(capacity)
        assert [e.kind for e in c.events] == [e.kind for e in r.events][:kept]
        assert c.events_dropped == 3 - kept and c.summary["stick_slip_events"] == 2


def test_a_breakaway_at_the_first_instant_is_written_at_t_zero():
    """0.5 N m from the start against stiction 0.45: the breakaway is recorded at t = 0 in
    the engine's event buffer (NaN before the run), the only event."""
    sim = loop.prepare(
        _yaw_body(),
        _zero(["Gamma"]),
        0.05,
        feedforward={"Gamma": 0.5},
        friction=YawFriction(0.3, 0.45),
    )
    _, n_ev, out = _engine_run(sim, capacity=4)
    assert n_ev == 1 and out.ev_t[0] == 0.0 and out.ev_code[0] == engine.EV_BREAKAWAY
    assert np.all(np.isnan(out.ev_t[1:]))


def test_no_settled_speed_error_without_references():
    """A wheel-speed state but a controller without references: no settled errors, the
    final wheel speed 1.5 t and the RMS of the one input's command."""
    plant = plants.linear_plant(np.zeros((2, 2)), [[0.2], [1.5]], ("theta", "Omega"), ("u",))
    r = loop.simulate(loop.prepare(plant, _zero(["u"]), 0.2, feedforward={"u": 1.0}))
    assert math.isnan(r.summary["settled_speed_error"])
    assert math.isnan(r.summary["settled_heading_error"])
    assert r.summary["final_wheel_speed"] == pytest.approx(0.3, rel=1e-12)
    assert r.summary["rms_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert r.summary["rms_command_1"] == 0.0


# a yaw body pushed by a fourth state w (I psi_ddot = Gamma + F + w, w' = v, v' = u): while
# stuck, the torque the contact must supply, -(Gamma + w), follows w, a parabola in time
YAW_PUSHED = plants.linear_plant(
    [[0.0, 0.0, 1 / I_YAW, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0] * 4],
    [[1 / I_YAW, 1 / I_YAW, 0.0], [0.0] * 3, [0.0] * 3, [0.0, 0.0, 1.0]],
    ("psi_dot", "psi", "w", "v"),
    ("Gamma", "F", "u"),
)


EXACT_10MS = loop.LoopSettings()
RK4_125MS = loop.LoopSettings(sample_period=0.125, substeps=1, integrator="rk4")


@pytest.mark.parametrize(
    ("gamma", "stiction", "v0", "u", "t_break", "settings"),
    [
        # w = 512 t^2 closes the margin 2^-13 N m at t = 2^-11 s, early in the first
        # sample: the margin falls off ever faster (concave), so the secant steps all
        # land short of the root and only the halving of the far end's value moves it
        (0.375 - 2.0**-13, 0.375, 0.0, 1024.0, 2.0**-11, EXACT_10MS),
        # w = 10.24 t - 512 t^2 closes the margin 0.05117952 N m at t = 9.8 ms, where w
        # is nearly at its peak (convex: every secant step overshoots the root)
        (
            0.3,
            0.3 + 0.05117952,
            10.24,
            -1024.0,
            (10.24 - math.sqrt(10.24**2 - 2048 * 0.05117952)) / 1024,
            EXACT_10MS,
        ),
        # w = 256 t^2 closes the margin 2 N m at t = sqrt(2 / 256) s within one 0.125 s
        # step; the first secant point, 0.0625 s, has a margin of exactly 1 N m
        (0.0, 2.0, 0.0, 512.0, math.sqrt(2.0 / 256.0), RK4_125MS),
    ],
)
def test_breakaway_on_a_curved_torque_is_located_to_rounding(
    gamma, stiction, v0, u, t_break, settings
):
    """The breakaway instant solves Gamma + w(t) = stiction, a quadratic: the located
    time agrees with its root to 1e-13 s (the Runge-Kutta steps are exact for these
    polynomials); then the body slips forwards."""
    sim = loop.prepare(
        YAW_PUSHED,
        _zero(["Gamma"]),
        2 * settings.sample_period,
        initial={"v": v0},
        feedforward={"Gamma": gamma, "u": u},
        friction=YawFriction(0.25, stiction),
        settings=settings,
    )
    r = loop.simulate(sim)
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(t_break, rel=0, abs=1e-13)
    assert r.state("psi_dot")[0] == 0.0 and np.all(r.state("psi_dot")[1:] > 0.0)


@pytest.mark.parametrize("integrator", ["rk4", "auto"])
def test_a_slip_ending_on_a_sample_instant_sticks_there_with_zero_yaw_rate(integrator):
    """psi_dot = 0.3 - t under the kinematic 0.5 N m on 0.5 kg m^2 reaches zero at the
    sample instant t = T = 0.3 s. Runge-Kutta substeps of 0.1 s end a hair below zero, so
    the stick is located at the very end of the last substep; the exact step ends on zero,
    so the next sample starts slipping at rest and the stick is located at its start.
    Either way it is at 0.3 s, and every row recorded stuck holds psi_dot = 0 exactly."""
    sim = loop.prepare(
        _yaw_body(),
        _zero(["Gamma"]),
        0.9,
        initial={"psi_dot": 0.3},
        friction=YawFriction(0.5, 0.75),
        settings=loop.LoopSettings(sample_period=0.3, substeps=3, integrator=integrator),
    )
    r = loop.simulate(sim)
    assert [e.kind for e in r.events] == ["stick"]
    assert r.events[0].time == pytest.approx(0.3, abs=1e-12)
    stuck = r.friction_mode == 1
    assert stuck[-1] and np.all(r.state("psi_dot")[stuck] == 0.0)
    assert r.state("psi")[-1] == pytest.approx(0.045, rel=1e-12)


def test_the_exact_stuck_step_holds_the_yaw_rate_at_zero_whatever_its_rounding():
    """The exact step while stuck resets psi_dot to zero: transition matrices whose
    yaw-rate row carries rounding (1 + 1e-15 and 1e-17 here, as an inexact matrix
    exponential could) leave it exactly zero, and the heading still."""
    sim = loop.prepare(
        _yaw_body(),
        _zero(["Gamma"]),
        0.1,
        feedforward={"Gamma": 0.3125},
        friction=YawFriction(0.25, 0.5),
    )
    plant = sim.engine_inputs()[0]
    assert plant.exact
    PH, GA = plant.PH.copy(), plant.GA.copy()
    PH[1, 0, 0] += 1e-15
    GA[1, 0, :] += 1e-17
    rows, n_ev, out = _engine_run(sim, plant=plant._replace(PH=PH, GA=GA))
    assert n_ev == 0 and rows == 11
    np.testing.assert_array_equal(out.X[:rows, 0], 0.0)
    np.testing.assert_array_equal(out.X[:rows, 1], 0.0)


def test_batch_rows_are_the_single_runs_field_by_field():
    """run_batch over friction levels, initial yaw rates and per-run references gives, row
    by row, every summary field of the single run with the same inputs (falls included:
    theta = theta_0 + 0.2 t passes 0.101 within the 0.6 s unless theta_0 = -0.05)."""
    from unicyclist.sim import batch

    sim = loop.prepare(
        YAW_PITCH_EVENTS,
        _zero(["u"]),
        0.6,
        feedforward={"u": 1.0, "Gamma": 0.375},
        friction=YawFriction(0.3, 0.45),
        settings=loop.LoopSettings(pitch_limit=0.101),
    )
    kin = np.array([0.0, 0.1, 0.3, 0.35])
    X0 = np.zeros((4, 3))
    X0[:, 0] = [0.0, 0.02, -0.05, 0.0]
    X0[:, 1] = [0.0, 0.2, -0.1, 0.0]
    b = batch.run_batch(sim, kinematic=kin, stiction=1.5 * kin, initial=X0, progress=False)
    fell = []
    for i in range(4):
        one = loop.simulate(sim.with_(friction=YawFriction(kin[i], 1.5 * kin[i]), x0=X0[i]))
        for j, f in enumerate(engine.SUMMARY_FIELDS):
            assert b.summary[i, j] == pytest.approx(
                one.summary[f], rel=1e-12, abs=1e-15, nan_ok=True
            ), (i, f)
        fell.append(one.fell)
    assert b.fell.tolist() == fell == [True, True, False, True]
