"""Motor top speeds: the DC torque-speed line at each motor shaft (thesis 2.2, motor data).

A DC motor at a fixed supply voltage delivers, in the direction of its motion, at most
``peak (1 - |omega| / omega_max)``; braking, up to its peak torque.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import FIELD_NAMES, preset
from unicyclist.sim import plants
from unicyclist.sim.actuators import MOTOR_SPEEDS, ActuatorConfig, actuator_preset
from unicyclist.sim.engine import speed_limited
from unicyclist.sim.loop import simulate
from unicyclist.sim.scenarios.ride import RideConditions, build_ride

P = preset("thesis")
SPEC = thesis_spec()


@pytest.mark.parametrize(
    ("command", "speed", "expected"),
    [
        (2.0, 0.0, 2.0),  # standstill: the full peak
        (2.0, 50.0, 1.0),  # half the top speed: half the peak (2 (1 - 50/100))
        (0.5, 50.0, 0.5),  # below the line: unchanged
        (2.0, 75.0, 0.5),  # three quarters: a quarter of the peak
        (2.0, 100.0, 0.0),  # top speed: nothing
        (2.0, 150.0, 0.0),  # above it: nothing in the direction of motion
        (-2.0, -50.0, -1.0),  # the same line turning backwards
        (-2.0, 50.0, -2.0),  # braking: the full peak
        (2.0, -150.0, 2.0),  # braking above the top speed: the full peak
        (0.0, 50.0, 0.0),
    ],
)
def test_torque_speed_line_by_hand(command, speed, expected):
    """peak = 2 N m, top speed 100 rad/s; the values follow from the line by hand."""
    assert speed_limited(command, 2.0, speed, 100.0) == pytest.approx(expected, abs=1e-15)


def test_shaft_speeds_do_work_on_the_loads():
    """``Gamma omega > 0`` is the motor driving its load: at rest, a positive torque
    accelerates the shaft speed of :data:`MOTOR_SPEEDS` positively (full nonlinear model)."""
    pl = plants.make_plant("full", P, 0.0)
    x = pl.initial_state()
    for j, name in enumerate(pl.input_names[:2]):
        u = np.zeros(pl.m)
        u[j] = 1.0
        dx = pl.derivative(x, u)
        coef, gear = MOTOR_SPEEDS[name]
        acc = getattr(P, gear) * sum(c * dx[pl.index(s)] for s, c in coef.items())
        assert acc > 0.0, name


def test_config_validation_and_round_trip():
    with pytest.raises(SimulationError, match="needs a finite torque limit"):
        ActuatorConfig(speed_limits={"Gamma_w": 100.0})
    with pytest.raises(SimulationError, match="must be positive"):
        ActuatorConfig(limits={"Gamma_w": 1.0}, speed_limits={"Gamma_w": -1.0})
    with pytest.raises(SimulationError, match="only the motors"):
        ActuatorConfig(limits={"F": 1.0}, speed_limits={"F": 1.0})
    a = ActuatorConfig(limits={"Gamma_w": 1.0}, speed_limits={"Gamma_w": 100.0})
    assert ActuatorConfig.from_dict(a.to_dict()) == a
    # no top speed: the recorded dictionary is the one without speed limits
    assert "speed_limits" not in actuator_preset("thesis").to_dict()
    pl = plants.make_plant("linear", P, 2.0)
    with pytest.raises(SimulationError, match="nonlinear plant"):
        a.speed_arrays(pl.input_names, pl.state_names, {})
    pl = plants.make_plant("full", P, 2.0)
    w, g, r = a.speed_arrays(pl.input_names, pl.state_names, {"n_w": 7, "n_t": 8})
    assert w[0] == 100.0 and math.isinf(w[1]) and r.tolist() == [7, -1, -1]
    assert g[0, pl.index("Omega")] == 1.0 and g[0, pl.index("theta_dot")] == -1.0
    assert np.count_nonzero(g) == 2


def _shaft_speed(r):
    return P.n_w * (r.state("Omega") - r.state("theta_dot"))


def _ride(top_speed: float | None):
    """Scheduled LQG commanded from 2 to 6 rad/s at 1 s; peak 4 N m at the wheel motor."""
    act = ActuatorConfig(
        limits={"Gamma_w": 4.0, "Gamma_t": 4.0},
        speed_limits={} if top_speed is None else {"Gamma_w": top_speed},
    )
    ride = RideConditions(wheel_speed=2.0, speed_step=4.0, speed_time=1.0)
    sim = build_ride(P, SPEC, ride, controller="scheduled", duration=6.0, actuators=act)
    return simulate(sim)


def test_a_ride_faster_than_the_wheel_motor_allows():
    """Commanded 6 rad/s (72 rad/s at the motor) with a 48 rad/s top speed: the wheel
    motor never drives past its line, and the shaft stays at or below its top speed
    (or the robot falls as an event); without the limit the same ride goes past it."""
    top = 4.0 * P.n_w
    free = _ride(None)
    assert free.stop_event is None
    assert np.max(_shaft_speed(free)) > 1.2 * top
    r = _ride(top)
    assert np.all(np.isfinite(r.states))
    if r.stop_event is not None:
        assert r.stop_event.kind in ("fall_pitch", "fall_roll")
    w = _shaft_speed(r)
    assert np.max(w) <= 1.02 * top
    # every recorded command obeys the line at the sample's shaft speed
    c = r.commands[:-1, 0]
    lim = 4.0 * np.clip(1.0 - np.abs(w[:-1]) / top, 0.0, None)
    driving = c * w[:-1] > 0
    assert np.all(np.abs(c[driving]) <= lim[driving] + 1e-12)
    assert r.metadata["actuators"]["speed_limits"] == {"Gamma_w": top}


def test_infinite_top_speed_is_bit_for_bit_no_limit():
    a = _ride(None)
    act = ActuatorConfig(
        limits={"Gamma_w": 4.0, "Gamma_t": 4.0}, speed_limits={"Gamma_w": math.inf}
    )
    ride = RideConditions(wheel_speed=2.0, speed_step=4.0, speed_time=1.0)
    b = simulate(build_ride(P, SPEC, ride, controller="scheduled", duration=6.0, actuators=act))
    assert np.array_equal(a.states, b.states) and np.array_equal(a.commands, b.commands)


def test_gear_ratio_index_is_the_parameter_vector_s():
    assert plants.make_plant("full", P, 1.0).p[FIELD_NAMES.index("n_w")] == P.n_w


def test_recorded_top_speed_is_rerun(tmp_path):
    """The top speed is in the run's metadata; a rerun from the saved file repeats it."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.results import load_netcdf

    act = ActuatorConfig(
        limits={"Gamma_w": 4.0, "Gamma_t": 4.0}, speed_limits={"Gamma_w": 3.0 * P.n_w}
    )
    opts = {"controller": "scheduled", "wheel_speed": 2.0, "speed_step": 2.0, "speed_time": 0.5}
    a = scenarios.run("ride", P, SPEC, duration=2.0, actuators=act, options=opts)
    assert a.summary["saturated_fraction"] > 0  # the line binds
    a.to_netcdf(tmp_path / "a.nc")
    meta = load_netcdf(tmp_path / "a.nc").metadata
    assert meta["actuators"]["speed_limits"] == {"Gamma_w": 3.0 * P.n_w}
    b = scenarios.rerun(meta)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.commands, b.commands)
    free = scenarios.run(
        "ride", P, SPEC, duration=2.0, actuators=ActuatorConfig(limits=act.limits), options=opts
    )
    assert not np.array_equal(a.commands, free.commands)


def test_campaign_specs_carry_top_speeds(tmp_path):
    from unicyclist.params import motor_preset
    from unicyclist.sim.rides import E1, ride_actuators
    from unicyclist.studies.campaign_spec import loads_campaign
    from unicyclist.studies.envelope_campaigns import envelope_spec

    m = motor_preset("thesis")
    want = {"Gamma_w": m.wheel_speed_max, "Gamma_t": m.turntable_speed_max}
    assert ride_actuators(m, top_speeds=True).speed_limits == want
    assert ride_actuators(m).speed_limits == {}  # opt-in: riding results stay as they were
    kw = {"controller": "scheduled", "params_source": "thesis", "runs": 4}
    text = envelope_spec(E1, P, m, top_speeds=True, **kw)
    assert loads_campaign(text, base=tmp_path).actuators.speed_limits == want
    assert "speed_limits" not in envelope_spec(E1, P, m, **kw)
    # a robot without top speeds: none in the spec
    m2 = type(m)(m.wheel_continuous, m.wheel_peak, m.turntable_continuous, m.turntable_peak)
    text = envelope_spec(E1, P, m2, top_speeds=True, **kw)
    assert "speed_limits" not in text
    assert loads_campaign(text, base=tmp_path).actuators.speed_limits == {}


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args], capture_output=True, text=True, timeout=600
    )


def test_cli_ride_top_speed_recorded_and_rerun(tmp_path):
    from unicyclist.sim.results import load_netcdf

    a, b = tmp_path / "a", tmp_path / "b"
    args = (
        "simulate",
        "ride",
        "--controller",
        "scheduled",
        "--plant",
        "full",
        "--actuators",
        "thesis",
        "--motor-limit",
        "4",
        "--top-speed",
        "36",
        "--wheel-speed",
        "2",
        "--speed-step",
        "2",
        "--speed-time",
        "0.5",
        "--duration",
        "2",
        "--seed",
        "1",
    )
    ra = _cli(*args, "--out", str(a))
    assert ra.returncode in (0, 1), ra.stderr  # 1: a fall, reported
    meta = load_netcdf(a / "data.nc").metadata
    assert meta["actuators"]["speed_limits"] == {"Gamma_w": 36.0, "Gamma_t": 36.0}
    rb = _cli("simulate", "--rerun", str(a), "--out", str(b))
    assert rb.returncode == ra.returncode, rb.stderr
    assert (a / "data.csv").read_bytes() == (b / "data.csv").read_bytes()
    bad = _cli("simulate", "ride", "--top-speed", "36", "--duration", "1")
    assert bad.returncode == 2 and "needs a motor_limit" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
