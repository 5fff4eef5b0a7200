"""The robust riding controller, its automatic design and the robot's motor limits."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from unicyclist.controllers.robust import STATE_NAMES, RobustController
from unicyclist.design.auto import (
    AutoChoices,
    UnrideableRobot,
    auto_design,
    dumps_design,
    load_design,
)
from unicyclist.errors import ParameterError
from unicyclist.params import (
    MotorLimits,
    default_motor_limits,
    dumps,
    loads,
    loads_motor_limits,
    motor_preset,
    preset,
)
from unicyclist.sim import plants
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import simulate
from unicyclist.sim.rides import (
    E1,
    _prepare,
    friction_scale,
    random_robot,
    run_rides,
    sample_rides,
)

TC = (0.019, 0.00924)  # thesis 2.2.1 motor lags


@pytest.fixture(scope="module")
def thesis_design():
    return auto_design(preset("thesis"), motor_preset("thesis"), time_constants=TC)


# ------------------------------------------------------------------ motor limits


def test_thesis_motor_limits_follow_chapter_2_ratings():
    # 2.2.1: M080 40.3 V 5 A, M0301 24 V 16.5 A; K_t = V / (3000 rpm), peak = 3 x continuous
    m = motor_preset("thesis")
    w = 3000 * 2 * math.pi / 60
    assert m.turntable_continuous == pytest.approx(40.3 / w * 5.0, rel=1e-12)
    assert m.wheel_continuous == pytest.approx(24.0 / w * 16.5, rel=1e-12)
    assert m.turntable_peak == pytest.approx(3 * m.turntable_continuous)
    assert m.wheel_peak == pytest.approx(3 * m.wheel_continuous)
    assert "2.2.1" in m.basis


def test_parameter_file_with_and_without_motor_table():
    p = preset("hobby")
    text = dumps(p)
    assert loads_motor_limits(text) is None
    m = MotorLimits(0.01, 0.03, 0.02, 0.05)
    both = text + m.dumps()
    assert loads(both) == p  # the [motors] table does not disturb the parameters
    got = loads_motor_limits(both)
    assert got is not None and got.turntable_peak == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("wheel_continuous = 1\nwheel_peak = 2\nturntable_continuous = 1\n", "lacks"),
        (
            "wheel_continuous = 1\nwheel_peak = 0.5\nturntable_continuous = 1\n"
            "turntable_peak = 2\n",
            "below",
        ),
        (
            "wheel_continuous = -1\nwheel_peak = 2\nturntable_continuous = 1\nturntable_peak = 2\n",
            "positive",
        ),
        ("wheel_continous = 1\n", "did you mean"),
    ],
)
def test_bad_motor_tables_are_one_line_errors(table, message):
    with pytest.raises(ParameterError, match=message) as exc:
        loads_motor_limits("[motors]\n" + table)
    assert "\n" not in str(exc.value)


def test_default_limits_scale_with_weight_and_wheel():
    thesis, hobby = preset("thesis"), preset("hobby")
    ref, h = motor_preset("thesis"), default_motor_limits(hobby)
    s = friction_scale(hobby)
    # turntable: load-side torque scaled by M g r_w, divided by the gear ratio
    assert h.turntable_peak * hobby.n_t == pytest.approx(ref.turntable_peak * thesis.n_t * s)
    assert h.wheel_peak * hobby.n_w >= ref.wheel_peak * thesis.n_w * s * (1 - 1e-12)
    assert "default" in h.basis


# --------------------------------------------------------------------- design


def test_auto_design_thesis_margins(thesis_design):
    d = thesis_design
    worst = d.worst_margins()
    assert set(worst) == {"Gamma_t", "Gamma_w"}
    for m in worst.values():
        assert m.disk_alpha > 0.15  # the implemented discrete loop with motor lags
        assert m.gain_up > 1.1 and m.gain_down < 0.9
        assert m.phase_deg > 15.0
    assert np.all(np.isfinite(d.lateral_gains)) and np.all(np.isfinite(d.recovery_gains))


def test_design_file_round_trip(tmp_path, thesis_design):
    path = tmp_path / "design.toml"
    path.write_text(dumps_design(thesis_design), encoding="utf-8")
    back = load_design(path)
    np.testing.assert_allclose(back.lateral_gains, thesis_design.lateral_gains, rtol=1e-15)
    np.testing.assert_allclose(back.longitudinal_gain, thesis_design.longitudinal_gain)
    assert back.params == thesis_design.params
    assert back.motors.turntable_peak == pytest.approx(thesis_design.motors.turntable_peak)


def test_refuses_a_robot_whose_turntable_cannot_break_stiction():
    p = preset("thesis")
    weak = MotorLimits(1.26, 3.78, 0.001, 0.002)
    with pytest.raises(UnrideableRobot, match="turntable motor peak torque") as exc:
        auto_design(p, weak, time_constants=TC)
    assert "\n" not in str(exc.value)


def test_refuses_a_too_slow_sample_period():
    with pytest.raises(UnrideableRobot, match="sample period"):
        auto_design(preset("thesis"), None, choices=AutoChoices(sample_period=0.08))


# ----------------------------------------------------------------- controller


def _ride(p, d, W, fk, roll0, seed=5):
    pl = plants.make_plant("full", p, W)
    b = RobustController(d).bind(pl)
    sim = _prepare(p, b, E1, d.motors, W, d.sample_period)
    x0 = pl.initial_state({"phi": roll0})
    return simulate(sim.with_(x0=x0, friction=YawFriction(fk, 1.5 * fk), seed=seed))


def test_ride_with_unknown_friction_settles_and_estimates_it(thesis_design):
    r = _ride(preset("thesis"), thesis_design, 5.0, 1.5, math.radians(2.0))
    assert r.stop_event is None
    t = r.time
    late = t >= 17.0
    err = np.abs(r.state("psi")[late] - 0.5)
    assert err.mean() <= 0.02  # settled heading error of the riding envelope
    # estimated every sample, unknown a priori: over the turn and the second after it
    # (the wheel slipping most of the time) the level is found to within a factor of two
    # (high while the turn slips one way, low afterwards: the observer's residual lags
    # the friction's sign changes)
    fk = r.estimates[:, STATE_NAMES.index("kinematic_friction")]
    turn = (t >= 2.0) & (t < 4.0)
    assert 0.5 * 1.5 <= fk[turn].mean() <= 1.5 * 1.5
    # scheduled on the filtered wheel speed, not on the noisy tachometer
    # (the tachometer's noise, 0.16 rad/s / n_w at the wheel, changes a raw reading by
    # sqrt(2) of it from sample to sample; the estimate moves far less)
    w = r.estimates[:, STATE_NAMES.index("wheel_speed_estimate")][late]
    sigma = 0.16 / preset("thesis").n_w
    assert np.std(np.diff(w)) < 0.1 * math.sqrt(2.0) * sigma


def test_heading_integral_does_not_wind_up(thesis_design):
    d = thesis_design
    r = _ride(preset("thesis"), d, 3.0, 2.0, 0.0)
    integ = r.estimates[:, STATE_NAMES.index("int_e_psi")]
    clamp = d.choices.heading * d.choices.heading_integral_time
    assert np.max(np.abs(integ)) <= clamp * (1 + 1e-12)


def test_hobby_robot_rides_through_auto_design():
    p = preset("hobby")
    d = auto_design(p, None, time_constants=TC, margins=False)
    rides = sample_rides(p, E1, 6, seed=3)
    res = run_rides(p, lambda pl: RobustController(d).bind(pl), rides, E1, d.motors)
    assert res.rate() == 1.0


@pytest.mark.slow
def test_random_valid_robots_ride_through_auto_design():
    # E1 scaled to each robot succeeds in about 99.6 % of rides (benchmarks/robust.py,
    # 500 rides of a random robot); of these 12 seeded rides one falls: seed 0's slowest
    # ride, 0.23 m/s with a 2 deg initial roll, the low-speed corner of the envelope
    fails = 0
    for seed in range(3):
        p = random_robot(seed)
        d = auto_design(p, None, time_constants=TC, margins=False)
        rides = sample_rides(p, E1, 4, seed=seed)
        res = run_rides(p, lambda pl, d=d: RobustController(d).bind(pl), rides, E1, d.motors)
        assert res.success is not None
        fails += int((~res.success).sum())
    assert fails <= 1


# ------------------------------------------------------------------------ CLI


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_design_auto_writes_a_design(tmp_path):
    out = tmp_path / "d.toml"
    r = _cli("design", "--auto", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "disk" in r.stdout and out.exists()
    assert load_design(out).knots.size == AutoChoices().knots


def test_cli_design_auto_refuses_in_one_line(tmp_path):
    f = tmp_path / "weak.toml"
    f.write_text(dumps(preset("thesis")) + MotorLimits(1.0, 3.0, 0.001, 0.002).dumps())
    r = _cli("design", "--auto", "--params", str(f))
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and "cannot ride" in r.stderr


def test_cli_design_auto_bad_sample_period():
    r = _cli("design", "--auto", "--sample-period", "fast")
    assert r.returncode == 2 and "sample-period" in r.stderr


def test_robust_ride_scenario_from_a_design_file(tmp_path, thesis_design):
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios

    path = tmp_path / "design.toml"
    path.write_text(dumps_design(thesis_design), encoding="utf-8")
    r = scenarios.run(
        "robust-ride",
        preset("thesis"),
        thesis_spec(),
        duration=8.0,
        friction=YawFriction(1.0, 1.5),
        options={"design_file": str(path), "wheel_speed": 4.0},
    )
    assert r.stop_event is None
    assert abs(r.state("psi")[-1] - 0.5) < 0.05
    assert r.metadata["controller"]["name"] == "robust"
