"""The riding controllers a user builds by name: each is made at the sample period the
ride asks for, carries its longitudinal loop, honours the ride's motors; the robust
design is made for the robot and period asked and cached per both within a process."""

from __future__ import annotations

import dataclasses

import pytest

from unicyclist.design.spec import thesis_spec
from unicyclist.errors import DesignError, SimulationError
from unicyclist.params import motor_limits, motor_preset, preset
from unicyclist.sim import plants, riders
from unicyclist.sim.actuators import ACTUATOR_PRESETS, ActuatorConfig, actuator_preset

P = preset("thesis")
T = 0.005  # not the default 0.01: a period not passed on would show


def _setup(actuators: ActuatorConfig | None = None, sample_period: float = T) -> riders.RideSetup:
    spec = dataclasses.replace(thesis_spec(), sample_period=sample_period)
    return riders.RideSetup(
        params=P,
        spec=spec,
        plant=plants.make_plant("full", P, 2.0),
        speed_span=(1.0, 6.0),
        actuators=actuators or ActuatorConfig(),
    )


def test_fixed_and_scheduled_riders_at_the_rides_period_with_a_longitudinal_loop():
    for name in ("fixed", "scheduled"):
        c = riders.build_rider(name, _setup())
        assert c.sample_period == pytest.approx(T), name
        assert c.longitudinal is not None, name
        assert c.longitudinal.sample_period == pytest.approx(T), name


def test_scheduled_rider_covers_the_rides_speed_span():
    c = riders.build_rider("scheduled", _setup())
    grid = c.schedule.knots
    assert grid[0] == pytest.approx(1.0) and grid[-1] == pytest.approx(6.0)
    assert len(grid) == riders.SCHEDULE_POINTS == 24  # SCHEDULE_POINTS: 24 knots, as documented
    assert c.schedule.T == pytest.approx(T)


def test_bang_bang_rider_at_the_rides_period():
    c = riders.build_rider("bangbang", _setup())
    assert c.settings.sample_period == pytest.approx(T)
    assert c.settings.mode == "thesis"
    assert c.longitudinal is not None and c.longitudinal.sample_period == pytest.approx(T)
    assert c.schedule is not None


def test_bang_bang_rider_refuses_a_turntable_motor_too_weak_for_its_pulses():
    weak = ActuatorConfig(limits={"Gamma_t": 1e-4})
    with pytest.raises((DesignError, SimulationError)):
        riders.build_rider("bangbang", _setup(weak))


def test_settle_rider_is_told_the_rides_turntable_lag():
    act = actuator_preset("thesis")
    c = riders.build_rider("bangbang-settle", _setup(act))
    assert c.settings.mode == "settle"
    assert c.settings.motor_lag == pytest.approx(act.time_constants["Gamma_t"])
    assert c.settings.motor_lag > 0
    assert c.settings.sample_period == pytest.approx(T)
    assert c.longitudinal is not None and c.schedule is not None
    # no lag given: the motor follows at once
    assert riders.build_rider("bangbang-settle", _setup()).settings.motor_lag == 0.0


def test_continuous_lqg_rider_at_the_rides_period():
    c = riders.build_rider("lqg", _setup())
    assert c.sample_period == pytest.approx(T)


# ---------------------------------------------------------------- the robust design


@pytest.fixture
def fake_auto_design(monkeypatch):
    """auto_design replaced by a recorder (a real design takes seconds): the design is
    the call's arguments, so a test reads what the robust rider asked for."""
    import unicyclist.design.auto as auto

    calls = []

    def fake(params, motors, **kw):
        calls.append((params, motors, kw))
        return ("design", len(calls), kw["choices"].sample_period)

    monkeypatch.setattr(auto, "auto_design", fake)
    monkeypatch.setattr(riders, "_ROBUST_DESIGNS", {})
    return calls


def test_robust_design_asks_for_the_period_lags_and_motors(fake_auto_design):
    d = riders.robust_design(P, 0.02)
    ((params, motors, kw),) = fake_auto_design
    assert d[2] == 0.02 and kw["choices"].sample_period == 0.02
    lags = ACTUATOR_PRESETS["thesis"]
    assert kw["time_constants"] == (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    assert kw["margins"] is False
    assert params == P and motors == motor_preset("thesis")


def test_robust_design_default_period_and_another_robots_motors(fake_auto_design):
    other = dataclasses.replace(P, m_f=P.m_f * 1.5)
    riders.robust_design(other)
    ((params, motors, kw),) = fake_auto_design
    assert kw["choices"].sample_period == 0.01
    assert params == other and motors == motor_limits(other)
    assert motors != motor_preset("thesis")


def test_second_design_in_a_process_is_its_own(fake_auto_design):
    """Another period or another robot gets its own design; the same one is reused."""
    a = riders.robust_design(P, 0.01)
    b = riders.robust_design(P, 0.02)
    c = riders.robust_design(dataclasses.replace(P, m_w=P.m_w * 2), 0.01)
    assert len({a, b, c}) == 3 and b[2] == 0.02
    assert riders.robust_design(P, 0.01) is a
    assert riders.robust_design(P, 0.02) is b
    assert len(fake_auto_design) == 3


def test_robust_design_cache_stays_bounded(fake_auto_design):
    sizes = []
    for k in range(40):
        riders.robust_design(P, 0.001 * (k + 1))
        sizes.append(len(riders._ROBUST_DESIGNS))
    assert max(sizes) == 16  # at most 16 designs held, and it does fill up
    assert len(fake_auto_design) == 40


def test_robust_rider_uses_the_setups_period(fake_auto_design, monkeypatch):
    import unicyclist.controllers.robust as robust

    monkeypatch.setattr(robust, "RobustController", lambda d: ("controller", d))
    c = riders.build_rider("robust", _setup())
    assert c[1][2] == pytest.approx(T)
