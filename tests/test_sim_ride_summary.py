"""The ride loop's summary and fall events on a plant whose motion is known exactly: a
constant open-loop torque through x' = b u makes pitch, roll, heading and wheel speed
ramps, so every summary field and each fall time (linear interpolation inside the sample,
exact for a ramp) is worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.controllers import lti
from unicyclist.sim import loop, plants
from unicyclist.sim.friction import YawFriction

T = 0.01
RATES = {"theta": 0.2, "phi": -0.3, "psi": 0.4, "Omega": 1.5}


def _ramp(order: tuple[str, ...], duration: float, refs=("psi_c", "Omega_c"), **settings):
    """Ramps at RATES from zero driven by u = 1 (feed-forward; a second input w = -2 moves
    nothing), under a controller that reads psi_c and Omega_c and commands nothing."""
    b = np.array([[RATES[s], 0.0] for s in order])
    plant = plants.linear_plant(np.zeros((4, 4)), b, order, ("u", "w"))
    k = lti.LinearController(
        name="reader", Phi=np.zeros((0, 0)), Gamma=np.zeros((0, 2)), C=np.zeros((1, 0)),
        D=np.zeros((1, 2)), input_names=tuple(refs), output_names=("u",),
        state_names=(), sample_period=T,
    )  # fmt: skip
    sim = loop.prepare(plant, k, duration, references={"psi_c": 0.5, "Omega_c": 2.0},
                       feedforward={"u": 1.0, "w": -2.0}, settings=loop.LoopSettings(**settings))  # fmt: skip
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
    assert s["settled_heading_error"] == pytest.approx(np.mean(np.abs(0.5 - 0.4 * k * T)),
                                                       rel=1e-12)  # fmt: skip
    assert s["settled_speed_error"] == pytest.approx(np.mean(np.abs(2.0 - 1.5 * k * T)),
                                                     rel=1e-12)  # fmt: skip
    assert s["rms_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert s["rms_command_1"] == pytest.approx(2.0, rel=1e-12)
    assert s["max_abs_command_0"] == pytest.approx(1.0, rel=1e-12)
    assert s["max_abs_command_1"] == pytest.approx(2.0, rel=1e-12)
    assert s["max_abs_command"] == pytest.approx(2.0, rel=1e-12)
    assert s["saturated_fraction"] == 0.0 and s["stick_slip_events"] == 0


def test_no_settled_errors_without_the_states():
    """Without a heading or wheel-speed reference the settled errors are NaN."""
    plant = plants.linear_plant(np.zeros((2, 2)), [[0.2], [0.4]], ("theta", "psi"), ("u",))
    r = loop.simulate(loop.prepare(plant, lti.zero_controller(["u"], T), 0.2,
                                   feedforward={"u": 1.0}))  # fmt: skip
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
    held = loop.simulate(loop.prepare(body, ctrl, 1.0, feedforward={"Gamma": 0.3},
                                      friction=friction))  # fmt: skip
    assert held.summary["stuck_fraction"] == 1.0 and held.summary["stick_slip_events"] == 0
    stops = loop.simulate(loop.prepare(body, ctrl, 1.0, initial={"psi_dot": 0.3},
                                       friction=friction))  # fmt: skip
    assert stops.summary["stick_slip_events"] == 1
    # 0.5 N m from rest exceeds the stiction: one breakaway at the first sample instant
    moves = loop.simulate(loop.prepare(body, ctrl, 0.2, feedforward={"Gamma": 0.5},
                                       friction=friction))  # fmt: skip
    assert moves.summary["stick_slip_events"] == 1 and moves.summary["stuck_fraction"] == 0.0
    assert [e.kind for e in moves.events] == ["breakaway"] and moves.events[0].time == 0.0
    assert stops.summary["stuck_fraction"] == pytest.approx(0.6, abs=1e-12)


def test_a_plant_without_inputs_has_zero_commands():
    plant = plants.linear_plant([[0.0]], np.zeros((1, 0)), ("theta",), ())
    r = loop.simulate(loop.prepare(plant, lti.zero_controller([], T), 0.05,
                                   initial={"theta": 0.1}))  # fmt: skip
    for f in ("rms_command_0", "rms_command_1", "max_abs_command", "max_abs_command_0",
              "max_abs_command_1"):  # fmt: skip
        assert r.summary[f] == 0.0
    assert r.summary["max_abs_pitch"] == 0.1


def test_breakaway_at_a_later_sample_is_counted():
    """Stuck at rest until the held torque steps to 0.5 N m (above the stiction 0.45) at
    t = 0.1 s: one breakaway, at that sample instant; stuck for the 10 samples before."""
    body = plants.linear_plant([[0.0, 0.0], [1.0, 0.0]], [[1 / 0.4, 1 / 0.4], [0.0, 0.0]],
                               ("psi_dot", "psi"), ("Gamma", "F"))  # fmt: skip
    step = lambda t: np.where(t >= 0.1 - 1e-9, 0.5, 0.0)  # noqa: E731
    r = loop.simulate(loop.prepare(body, lti.zero_controller(["Gamma"], T), 0.3,
                                   feedforward={"Gamma": step},
                                   friction=YawFriction(0.3, 0.45)))  # fmt: skip
    assert [e.kind for e in r.events] == ["breakaway"]
    assert r.events[0].time == pytest.approx(0.1, abs=1e-12)
    assert r.summary["stick_slip_events"] == 1
    assert r.summary["stuck_fraction"] == pytest.approx(10 / 30, abs=1e-12)


def test_settled_errors_over_a_single_sample():
    r = _ramp(("theta", "phi", "psi", "Omega"), 1.0, settle_time=T)
    assert r.summary["settled_heading_error"] == pytest.approx(abs(0.5 - 0.4 * 0.99), rel=1e-12)
    assert r.summary["settled_speed_error"] == pytest.approx(abs(2.0 - 1.5 * 0.99), rel=1e-12)
