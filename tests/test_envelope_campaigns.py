"""The envelope campaigns' specs (:mod:`unicyclist.studies.envelope_campaigns`): what a
campaign of E1 or E2 rides, read back from the spec it is given.

Every number of ``benchmarks/robust.py``, ``benchmarks/delay.py`` and the E2 part of
``benchmarks/station.py`` comes through this text, so each quantity is checked against
the envelope's definition (:mod:`unicyclist.sim.rides`): wheel speeds ``speed / r_w``,
friction at ``M g r_w`` over the thesis robot's, the attitudes, the heading step, the
tolerances, the motors' limits and the parameter errors.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from unicyclist.params import FIELD_NAMES, friction_scale, motor_limits, motor_preset, preset
from unicyclist.sim.rides import E1, E2, Envelope
from unicyclist.sim.sensors import sensor_preset
from unicyclist.studies.campaign_spec import loads_campaign
from unicyclist.studies.envelope_campaigns import PARAMETER_ERROR_FIXED, envelope_spec


@pytest.mark.parametrize("robot, env", [("thesis", E2), ("hobby", E1)])
def test_the_spec_rides_the_envelope_scaled_to_the_robot(tmp_path, robot, env):
    p = preset(robot)
    m = motor_preset("thesis") if robot == "thesis" else motor_limits(p)
    text = envelope_spec(
        env, p, m, controller="robust", params_source=robot, runs=7, seed=3, chunk=5,
        computation_delay=0.002,
    )  # fmt: skip
    s = loads_campaign(text, base=tmp_path)
    assert (s.scenario, s.controller, s.plant) == ("ride", "robust", "full")
    assert (s.runs, s.seed, s.chunk, s.duration) == (7, 3, 5, env.duration)
    assert s.computation_delay == 0.002
    assert s.params == p
    v = s.vary
    lo, hi = (x / p.r_w for x in env.speed)
    assert v["wheel_speed"].kind == "uniform"
    assert v["wheel_speed"].span(0) == pytest.approx((lo, hi))
    k = friction_scale(p)
    assert v["friction"].span(0) == pytest.approx((env.friction[0] * k, env.friction[1] * k))
    assert v["stiction_ratio"].args == (env.stiction_ratio,)
    att = math.degrees(env.attitude)
    for name in ("roll0_deg", "pitch0_deg"):
        assert v[name].kind == "uniform" and v[name].span(0) == pytest.approx((-att, att))
    assert v["heading_step"].args == (env.heading_step,)
    assert not any(q.startswith("params.") for q in v)  # no parameter error asked
    su = s.success
    assert (su.heading_error, su.speed_error) == (env.heading_tolerance, env.speed_tolerance)
    assert (su.speed_error_relative, su.settle_time) == (env.speed_fraction, env.settle_window)
    assert s.actuators.limits == {"Gamma_w": m.wheel_peak, "Gamma_t": m.turntable_peak}
    assert s.sensors.to_dict() == sensor_preset("thesis", p).to_dict()  # chapter 2 noise
    assert s.settings().sample_period == s.design.sample_period


def test_a_parameter_error_draws_every_parameter_but_gravity_and_the_gears(tmp_path):
    p = preset("thesis")
    env = replace(E1, parameter_error=0.1)
    text = envelope_spec(env, p, motor_preset("thesis"), controller="scheduled",
                         params_source="thesis", design_source="thesis")  # fmt: skip
    s = loads_campaign(text, base=tmp_path)
    drawn = {q[7:] for q in s.vary if q.startswith("params.")}
    assert drawn == set(FIELD_NAMES) - set(PARAMETER_ERROR_FIXED)
    assert set(PARAMETER_ERROR_FIXED) == {"g", "n_w", "n_t"}
    for name in drawn:
        v = getattr(p, name)
        assert s.vary[f"params.{name}"].span(0) == pytest.approx((0.9 * v, 1.1 * v))


def test_the_duration_and_the_defaults_of_the_spec(tmp_path):
    p = preset("thesis")
    kw = {"controller": "fixed", "params_source": "thesis"}
    s = loads_campaign(envelope_spec(E1, p, motor_preset("thesis"), duration=12.0, **kw),
                       base=tmp_path)  # fmt: skip
    assert s.duration == 12.0
    d = loads_campaign(envelope_spec(E1, p, motor_preset("thesis"), **kw), base=tmp_path)
    assert (d.runs, d.seed, d.chunk, d.computation_delay) == (1000, 1, 100, 0.0)
    assert d.duration == E1.duration == 20.0
    with pytest.raises(ValueError, match="campaigns step at 2 s"):
        envelope_spec(Envelope("X", (0.2, 1.0), (0.0, 1.0), step_time=3.0), p,
                      motor_preset("thesis"), **kw)  # fmt: skip


def test_the_top_speeds_are_each_motor_s_own(tmp_path):
    p = preset("thesis")
    m = replace(motor_preset("thesis"), wheel_speed_max=300.0, turntable_speed_max=200.0)
    text = envelope_spec(E1, p, m, controller="robust", params_source="thesis", top_speeds=True)
    s = loads_campaign(text, base=tmp_path)
    assert s.actuators.speed_limits == {"Gamma_w": 300.0, "Gamma_t": 200.0}
    one = replace(m, turntable_speed_max=math.inf)  # a motor without one gets none
    s = loads_campaign(envelope_spec(E1, p, one, controller="robust", params_source="thesis",
                                     top_speeds=True), base=tmp_path)  # fmt: skip
    assert s.actuators.speed_limits == {"Gamma_w": 300.0}
