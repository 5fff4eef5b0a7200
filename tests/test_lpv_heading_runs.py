"""Heading runs on the linear-parameter-varying plant (unicyclist.sim.lpv) as a user
reads them: one row per sample over the whole duration, the references and estimates
recorded, the stop at the roll limit (and only past it), a controller reused from a clean
start, and bad periods or durations refused in one line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist import states
from unicyclist.controllers.reference import ScheduledController
from unicyclist.design import schedule as S
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim.lpv import simulate_heading

P = preset("thesis")
K_PSI = thesis_spec().lateral.heading_gain
PHI = states.LATERAL_HEADING_STATES.index("phi")


@pytest.fixture(scope="module")
def gains():
    return ScheduledController.fixed(S.design_point(P, 2.0))


def _run(gains, **kw):
    c = ScheduledController(gains, K_PSI)
    args = {"wheel_speed": 2.0, "heading_command": 0.3, "duration": 0.3, "T": 0.1} | kw
    return simulate_heading(P, c, **args), c


def test_one_row_per_sample_over_the_whole_duration(gains):
    run, _ = _run(gains)  # 0.3 / 0.1 is 2.999...: still three samples after the first
    assert run.time.tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert run.states.shape == (4, len(states.LATERAL_HEADING_STATES))
    assert len(run.torque) == len(run.estimates) == len(run.wheel_speed) == 4
    assert not run.diverged
    run, _ = _run(gains, duration=0.05, T=0.01)
    assert len(run.time) == 6 and run.time[-1] == pytest.approx(0.05)


def test_references_and_estimates_are_recorded(gains):
    run, c = _run(gains, wheel_speed=lambda t: 2.0 + t, heading_command=lambda t: 10 * t)
    assert run.wheel_speed.tolist() == pytest.approx([2.0, 2.1, 2.2, 2.3])
    assert run.heading_command.tolist() == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert run.estimates.shape == (4, 3)
    np.testing.assert_array_equal(run.estimates[-1], c.x_hat)
    assert run.torque[1] != 0.0  # the heading error drives the motor


def test_a_controller_reused_starts_clean(gains):
    c = ScheduledController(gains, K_PSI)
    args = {"wheel_speed": 2.0, "heading_command": 0.3, "duration": 0.3, "T": 0.1}
    first = simulate_heading(P, c, **args)
    second = simulate_heading(P, c, **args)
    np.testing.assert_array_equal(first.states, second.states)
    np.testing.assert_array_equal(first.torque, second.torque)


def test_run_stops_past_the_roll_limit_and_only_past_it(gains):
    x0 = np.zeros(len(states.LATERAL_HEADING_STATES))
    x0[PHI] = 0.05
    at, _ = _run(gains, initial_state=x0, roll_limit=0.05, heading_command=0.0)
    assert len(at.time) > 1  # exactly at the limit: still riding
    past, _ = _run(gains, initial_state=x0, roll_limit=0.049, heading_command=0.0)
    assert past.diverged and len(past.time) == 1
    assert past.states[0, PHI] == 0.05  # the sample that crossed is recorded


def test_default_roll_limit_is_half_a_radian(gains):
    x0 = np.zeros(len(states.LATERAL_HEADING_STATES))
    x0[PHI] = 0.51
    run, _ = _run(gains, initial_state=x0)
    assert run.diverged and len(run.time) == 1
    x0[PHI] = 0.2
    run, _ = _run(gains, initial_state=x0, duration=0.02, T=0.01)
    assert not run.diverged


def test_non_finite_state_stops_the_run(gains):
    x0 = np.zeros(len(states.LATERAL_HEADING_STATES))
    x0[0] = math.nan
    run, _ = _run(gains, initial_state=x0)
    assert run.diverged and len(run.time) == 1


@pytest.mark.parametrize("T", [True, 0, -0.01, math.nan, math.inf, "0.01"])
def test_bad_sample_period_is_refused(gains, T):
    with pytest.raises(SimulationError, match="sample period T"):
        _run(gains, T=T)


@pytest.mark.parametrize("duration", [0, -1.0, math.nan, math.inf, "1"])
def test_bad_duration_is_refused(gains, duration):
    with pytest.raises(SimulationError, match="duration"):
        _run(gains, duration=duration)


def test_integer_period_and_duration_are_taken(gains):
    run, _ = _run(gains, T=1, duration=2, wheel_speed=2, heading_command=0)
    assert run.time.tolist() == [0.0, 1.0, 2.0]
