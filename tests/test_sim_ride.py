"""The ride scenario and the riding-controller registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim import riders, scenarios
from unicyclist.sim.loop import simulate
from unicyclist.sim.scenarios.ride import RideConditions, build_ride, ride_references, speed_span

P = preset("thesis")
SPEC = thesis_spec()


def test_ride_holds_speed_and_turns_without_friction():
    """Scheduled LQG at 3x the design speed, ideal sensors: upright, on speed, on heading."""
    ride = RideConditions(wheel_speed=6.0, roll0_deg=2.0, heading_step=0.5)
    r = simulate(build_ride(P, SPEC, ride, controller="scheduled", duration=12.0))
    assert r.stop_event is None
    assert r.state("Omega")[0] == 6.0 and r.state("phi")[0] == pytest.approx(math.radians(2.0))
    s = r.summary
    assert s["settled_heading_error"] < 0.05 and s["settled_speed_error"] < 0.1
    # the summary's settled errors are the means over the last settle_time (3 s)
    t = r.time
    last = (t >= t[-1] - 3.0 - 1e-9) & (t < t[-1] - 1e-9)
    psi_c = np.where(t >= 2.0, 0.5, 0.0)
    assert s["settled_heading_error"] == pytest.approx(
        np.mean(np.abs(psi_c[last] - r.state("psi")[last])), rel=1e-9
    )
    assert s["max_abs_command_0"] == pytest.approx(np.max(np.abs(r.commands[:-1, 0])))


def test_references_and_speed_span():
    ride = RideConditions(
        wheel_speed=4.0, heading_step=0.3, heading_time=1.0, speed_step=2.0, speed_time=0.5
    )
    R = ride_references(("psi_c", "Omega_c", "other"), ride, 200, 0.01)
    assert R[99, 0] == 0.0 and R[100, 0] == 0.3
    assert R[49, 1] == 4.0 and R[50, 1] == 6.0 and not R[:, 2].any()
    W = SPEC.lateral.wheel_speed
    assert speed_span(SPEC, (1.0, 30.0)) == (0.25 * W, 30.0)
    assert speed_span(SPEC, (0.1, 5.0)) == (0.1, 12 * W)
    assert speed_span(SPEC, (-1.0, 5.0)) == (0.25 * W, 12 * W)


def test_every_registered_rider_builds_and_rides_briefly():
    for name in riders.rider_names():
        sim = scenarios.build("ride", P, SPEC, duration=1.0, options={"controller": name})
        r = simulate(sim)
        assert r.stop_event is None, name


def test_registry_errors_and_string_targets():
    with pytest.raises(SimulationError, match="did you mean 'scheduled'"):
        riders.rider("schedule")
    with pytest.raises(SimulationError, match="already registered"):
        riders.register_rider("fixed", riders.fixed_lqg, "again")
    riders.register_rider("test-alias", "unicyclist.sim.riders:fixed_lqg", "lazy target")
    try:
        assert riders.rider("test-alias").builder() is riders.fixed_lqg
        riders.register_rider("test-broken", "unicyclist.sim.nope:build", "broken")
        with pytest.raises(SimulationError, match="cannot load"):
            riders.rider("test-broken").builder()
    finally:
        riders.RIDERS.pop("test-alias", None)
        riders.RIDERS.pop("test-broken", None)
    with pytest.raises(SimulationError, match="roll0_deg"):
        RideConditions(wheel_speed=2.0, roll0_deg=float("nan"))
    with pytest.raises(SimulationError, match="plants full, thesis"):
        build_ride(P, SPEC, RideConditions(wheel_speed=2.0), plant="linear")
