"""Motor top speeds in the actuator configuration, worked by hand (thesis 2.2, motor data).

The shaft speed of each motor is a gear ratio times a fixed combination of the plant's
total rates: the wheel motor turns with the wheel relative to the frame,
``n_w (Omega - theta_dot)``, the turntable motor with the turntable relative to the frame,
``n_t (-eta_dot)`` in the full model's sign convention.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.errors import SimulationError
from unicyclist.sim.actuators import MOTOR_SPEEDS, ActuatorConfig

STATES = ("x", "eta_dot", "theta_dot", "y", "Omega")  # any order, extra states
INPUTS = ("F", "Gamma_t", "Gamma_w")  # an input without a motor first
RATIOS = {"n_w": 11, "n_t": 4}


def test_shaft_speed_rows_of_both_motors():
    assert MOTOR_SPEEDS == {
        "Gamma_w": ({"Omega": 1.0, "theta_dot": -1.0}, "n_w"),
        "Gamma_t": ({"eta_dot": -1.0}, "n_t"),
    }
    a = ActuatorConfig(
        limits={"Gamma_w": 2.0, "Gamma_t": 3.0}, speed_limits={"Gamma_w": 50.0, "Gamma_t": 70.0}
    )
    w, g, r = a.speed_arrays(INPUTS, STATES, RATIOS)
    assert w.tolist() == [math.inf, 70.0, 50.0]
    assert r.dtype == np.int64 and r.tolist() == [-1, 4, 11]
    want = np.zeros((3, 5))
    want[1, STATES.index("eta_dot")] = -1.0
    want[2, STATES.index("Omega")] = 1.0
    want[2, STATES.index("theta_dot")] = -1.0
    np.testing.assert_array_equal(g, want)
    # shaft speed = p[ratio] * gain @ x, here with n_w = 3, n_t = 5 at p[11], p[4]
    p = np.zeros(12)
    p[11], p[4] = 3.0, 5.0
    x = np.array([9.0, 0.5, 0.25, 9.0, 2.0])
    assert p[r[2]] * g[2] @ x == pytest.approx(3.0 * (2.0 - 0.25))
    assert p[r[1]] * g[1] @ x == pytest.approx(5.0 * -0.5)


@pytest.mark.parametrize("top", [{"Gamma_w": 50.0}, {"Gamma_t": 70.0}, {}])
def test_one_motor_with_a_top_speed_leaves_the_other_free(top):
    a = ActuatorConfig(limits={"Gamma_w": 2.0, "Gamma_t": 3.0}, speed_limits=top)
    w, g, r = a.speed_arrays(INPUTS, STATES, RATIOS)
    for j, name in enumerate(INPUTS):
        if name in top:
            assert w[j] == top[name] and r[j] == RATIOS[MOTOR_SPEEDS[name][1]]
            assert np.count_nonzero(g[j]) == len(MOTOR_SPEEDS[name][0])
        else:
            assert math.isinf(w[j]) and r[j] == -1 and not g[j].any()


def test_an_infinite_top_speed_needs_nothing_of_the_plant():
    a = ActuatorConfig(speed_limits={"Gamma_w": math.inf})
    w, g, r = a.speed_arrays(("Gamma_w",), ("theta",), {})
    assert math.isinf(w[0]) and r.tolist() == [-1] and not g.any()


@pytest.mark.parametrize(
    ("states", "ratios", "lacks"),
    [
        (("theta_dot", "eta_dot"), RATIOS, "Omega"),  # a state missing, the ratio there
        (STATES, {"n_t": 4}, "the gear ratio n_w"),  # the states there, the ratio missing
        (("eta_dot",), {}, "Omega, theta_dot"),
    ],
)
def test_a_plant_lacking_a_shaft_speed_is_refused(states, ratios, lacks):
    a = ActuatorConfig(limits={"Gamma_w": 2.0}, speed_limits={"Gamma_w": 50.0})
    with pytest.raises(SimulationError, match=f"lacks {lacks} "):
        a.speed_arrays(("Gamma_w",), states, ratios)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, True, "fast", None])
def test_a_top_speed_must_be_a_positive_number(bad):
    with pytest.raises(SimulationError, match="must be positive"):
        ActuatorConfig(limits={"Gamma_w": 2.0}, speed_limits={"Gamma_w": bad})


def test_top_speed_rules_each_alone():
    # a tiny positive top speed with a torque limit, an infinite one without: accepted
    ActuatorConfig(limits={"Gamma_w": 2.0}, speed_limits={"Gamma_w": 1e-300})
    ActuatorConfig(speed_limits={"Gamma_t": math.inf})
    ActuatorConfig(limits={"Gamma_t": 2.0}, speed_limits={"Gamma_t": 5})
    with pytest.raises(SimulationError, match="only the motors Gamma_w, Gamma_t have one"):
        ActuatorConfig(limits={"F": 1.0}, speed_limits={"F": 1.0})
    with pytest.raises(SimulationError, match="needs a finite torque limit for 'Gamma_t'"):
        ActuatorConfig(limits={"Gamma_w": 2.0}, speed_limits={"Gamma_t": 5.0})
    with pytest.raises(SimulationError, match="needs a finite torque limit"):
        ActuatorConfig(limits={"Gamma_t": math.inf}, speed_limits={"Gamma_t": 5.0})


def test_recorded_dictionary_keeps_finite_top_speeds_only():
    a = ActuatorConfig(
        limits={"Gamma_w": 2.0},
        time_constants={"Gamma_w": 0.02},
        speed_limits={"Gamma_w": 50.0, "Gamma_t": math.inf},
    )
    d = a.to_dict()
    assert d == {
        "limits": {"Gamma_w": 2.0},
        "time_constants": {"Gamma_w": 0.02},
        "speed_limits": {"Gamma_w": 50.0},
    }
    b = ActuatorConfig.from_dict(d)
    assert b.speed_limits == {"Gamma_w": 50.0}
    assert b.speed_arrays(INPUTS, STATES, RATIOS)[0].tolist() == [math.inf, math.inf, 50.0]
    assert "speed_limits" not in ActuatorConfig(speed_limits={"Gamma_w": math.inf}).to_dict()
