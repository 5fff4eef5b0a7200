"""The bang-bang controller's settle mode (amplitude modulated with the pulse width):
settings, the limit cycle it removes, and its friction measurement under a motor lag.

Rides are campaign rides (the ``ride`` scenario, full plant, the thesis's sensor noise
and motor lags, stick-slip yaw friction with stiction 1.5 times the kinematic level,
6.2 and 6.6), seeded, so every number here is reproducible.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from unicyclist.design.bangbang import BangBangSettings
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import DesignError
from unicyclist.params import preset
from unicyclist.sim.actuators import actuator_preset
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.scenarios import bangbang as SB

SPEC = """\
[campaign]
scenario = "ride"
controller = "{controller}"
plant = "full"
runs = 12
seed = 5
duration = 20.0
sensors = "thesis"
actuators = {{ preset = "thesis", limits = {{ Gamma_w = 3.78, Gamma_t = 1.92 }} }}
chunk = 12

[vary]
wheel_speed = {{ values = [5.0, 10.0] }}
friction = {{ values = [0.5, 2.0, 5.0] }}
roll0_deg = {{ uniform = [-2.0, 2.0] }}
pitch0_deg = {{ uniform = [-2.0, 2.0] }}
heading_step = {{ values = [0.5] }}

[success]
heading_error = 0.02
settle_time = 3.0
"""


def _rides(controller: str) -> dict[str, np.ndarray]:
    from unicyclist.studies import campaign as C
    from unicyclist.studies.campaign_spec import loads_campaign

    spec = loads_campaign(SPEC.format(controller=controller), base=Path.cwd())
    cols = C.run_chunk(spec.task_config(), 0, spec.runs)
    C._WORKER_SIMS.clear()
    return {k: np.asarray(v) for k, v in cols.items()}


@pytest.mark.parametrize(
    "kw",
    [
        {"mode": "fast"},
        {"breakaway_margin": 0.5},
        {"breakaway_margin": float("nan")},
        {"motor_lag": -0.01},
        {"motor_lag": True},
    ],
)
def test_bad_settings(kw):
    with pytest.raises(DesignError, match=next(iter(kw))):
        BangBangSettings(**kw)


def test_settle_mode_loses_the_heading_limit_cycle():
    """Wheel speeds 5-10 rad/s, friction 0.5-5 N m: every settle-mode ride ends within
    0.02 rad of the heading command (mean |error| over the last 3 s), where the thesis's
    fixed 1 N m pulses keep a limit cycle of several times that."""
    thesis = _rides("bangbang")
    settle = _rides("bangbang-settle")
    np.testing.assert_array_equal(thesis["seed"], settle["seed"])  # the same draws
    fell = np.char.startswith(settle["outcome"].astype(str), "fall")
    assert not fell.any()
    assert np.all(settle["heading_error"] <= 0.02), settle["heading_error"]
    ok = ~np.char.startswith(thesis["outcome"].astype(str), "fall")
    assert np.median(thesis["heading_error"][ok]) > 0.04
    # the settle mode's pulses are weaker: it uses less of the turntable motor
    assert np.median(settle["max_torque_turntable"]) < np.median(thesis["max_torque_turntable"])


def test_friction_estimate_allows_for_the_motor_lag():
    """With the turntable motor's lag (2.2.1) the torque goes on after a pulse; the
    thesis's measurement (6.5) then reads a fraction of the friction or wildly more,
    the settle mode's, told the lag, reads it within a few per cent."""
    p, spec = preset("thesis"), thesis_spec()
    act = actuator_preset("thesis", limits={"Gamma_w": 3.78, "Gamma_t": 1.92})
    lag = act.time_constants["Gamma_t"]
    fr = YawFriction.from_ratio(2.0, 1.5)
    est = {}
    for mode in ("thesis", "settle"):
        s = BangBangSettings(mode=mode, motor_lag=lag if mode == "settle" else 0.0)
        r = SB.run_bang_bang(
            p,
            spec,
            plant="full",
            friction=fr,
            settings=s,
            duration=6.0,
            actuators=act,
            heading_step=0.5,
        )
        assert not r.fell
        est[mode] = r.estimate("friction_estimate")[r.time > 3.0]
    assert np.quantile(est["settle"], [0.1, 0.9]) == pytest.approx([2.0, 2.0], rel=0.05)
    spread = np.quantile(est["thesis"], 0.9) - np.quantile(est["thesis"], 0.1)
    assert spread > 2.0


def test_settle_mode_breaks_away_from_a_zero_estimate():
    """Stiction 7.5 N m and no initial disturbance: the first amplitude-modulated pulses
    (the estimate starts at zero) are too weak to break away. Each pulse from rest that
    leaves the robot stuck raises the smallest pulse by half, so the robot turns and
    settles on the command instead of staying stuck for good."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.loop import simulate

    p, spec = preset("thesis"), thesis_spec()
    sim = scenarios.build(
        "ride",
        p,
        spec,
        plant="full",
        duration=20.0,
        friction=YawFriction.from_ratio(5.0, 1.5),
        options={"controller": "bangbang-settle", "heading_step": 1.0, "actuators": "thesis"},
    )
    r = simulate(sim)
    assert not r.fell
    assert any(e.kind == "breakaway" for e in r.events)
    psi = r.state("psi")[r.time >= 17.0]
    assert np.mean(np.abs(1.0 - psi)) <= 0.02
    assert r.estimate("breakaway_level").max() > 0.0  # the floor was raised on the way
