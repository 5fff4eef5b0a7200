"""Campaigns of the ``station-keeping`` scenario: holds at rest judged by their drift.

The spec's keys for a hold (its default controller and duration, the quantities and
success keys that apply), a small campaign's dataset against the definition of each
outcome, its rerun against its row, and its page.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from unicyclist.params import motor_limits, preset
from unicyclist.studies.campaign import CampaignStore, run_campaign
from unicyclist.studies.campaign.holds import model_friction, station_limits
from unicyclist.studies.campaign.runs import OUTCOMES, ROW_FIELDS, rerun
from unicyclist.studies.campaign.spec import CampaignError, loads_campaign

HOLD = """
[campaign]
scenario = "station-keeping"
runs = 3
chunk = 2
seed = 5
duration = 0.4
computation_delay = 0.001
[vary]
friction = { uniform = [0.5, 1.5] }
roll0_deg = { uniform = [-1.5, 1.5] }
"params.m_t" = { relative = 0.05 }
[success]
drift = 0.04
"""


def test_a_hold_takes_its_own_defaults_and_keys():
    s = loads_campaign('[campaign]\nscenario = "station-keeping"\nruns = 2\n')
    assert (s.controller, s.plant, s.duration) == ("nmpc", "full", 60.0)
    assert s.success.drift == 0.1
    m = motor_limits(preset("thesis"))
    assert station_limits(s) == {"Gamma_w": m.wheel_peak, "Gamma_t": m.turntable_peak}
    given = loads_campaign(
        '[campaign]\nscenario = "station-keeping"\n'
        'actuators = { preset = "thesis", limits = { Gamma_w = 3.0, Gamma_t = 0.5 } }\n'
    )
    assert station_limits(given) == {"Gamma_w": 3.0, "Gamma_t": 0.5}
    spec = loads_campaign(HOLD)
    assert model_friction(spec) == pytest.approx(1.0)  # the middle of the drawn range
    again = loads_campaign(spec.to_toml())
    assert again.key == spec.key and again.success.drift == 0.04


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[vary]\nwheel_speed = { uniform = [1.0, 2.0] }\n", "vary.wheel_speed does not apply"),
        ("[vary]\nheading_step = { values = [0.5] }\n", "vary.heading_step does not apply"),
        ('[campaign]\ncontroller = "robust"\n', "rides nmpc"),
        ('[campaign]\nplant = "thesis"\n', "runs the full plant"),
        ("[success]\nheading_error = 0.1\n", "success.heading_error does not apply"),
        ("[success]\nsettle_time = 2.0\n", "success.settle_time does not apply"),
        ("[success]\ndrift = 0.0\n", "success.drift = 0.0 m: expected a distance > 0"),
        ("[success]\ndrift = -1.0\n", "success.drift"),
        ("[campaign]\nduration = -1.0\n", "campaign.duration = -1.0 s"),
        ("[campaign]\nduration = 1e12\n", "each hold keeps"),
    ],
)
def test_what_does_not_apply_to_a_hold_is_refused_by_name(text, words):
    head = '[campaign]\nscenario = "station-keeping"\n'
    body = text.replace("[campaign]\n", "") if text.startswith("[campaign]") else text
    spec = head + body if text.startswith("[campaign]") else head + "\n" + text
    with pytest.raises(CampaignError) as e:
        loads_campaign(spec)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_drift_is_refused_for_a_ride_and_other_scenarios_by_name():
    with pytest.raises(CampaignError, match="success.drift does not apply to scenario 'ride'"):
        loads_campaign("[success]\ndrift = 0.1\n")
    with pytest.raises(
        CampaignError,
        match="'excite': campaigns run 'ride', 'station-keeping', 'stop-and-hold' and 'mission'",
    ):
        loads_campaign('[campaign]\nscenario = "excite"\n')
    # a stop-and-hold campaign rides the mission supervisor, not the MPC of the scenario
    with pytest.raises(CampaignError, match="scenario 'stop-and-hold' rides policy or policy:FILE"):
        loads_campaign('[campaign]\nscenario = "stop-and-hold"\ncontroller = "nmpc"\n')


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    out = tmp_path_factory.mktemp("holds") / "camp"
    spec = loads_campaign(HOLD)
    res = run_campaign(spec, out, inline=True, progress=False)
    return spec, out, res


@pytest.mark.slow
def test_a_hold_campaign_s_rows_follow_the_outcome_definitions(held):
    spec, out, res = held
    df = CampaignStore(out).read()
    assert list(df.columns) == ["run_id", "seed", *spec.varied, *ROW_FIELDS]
    assert len(df) == 3 and set(df["outcome"]) <= set(OUTCOMES)
    for _, r in df.iterrows():
        fell = not math.isnan(r["t_fall"])
        if r["outcome"] == "ok":
            assert not fell and r["max_drift"] <= spec.success.drift
        elif r["outcome"] == "drift":
            assert not fell and r["max_drift"] > spec.success.drift
        else:
            assert fell
        assert math.isnan(r["heading_error"]) and math.isnan(r["speed_error"])
        assert 0 <= r["stuck_fraction"] <= 1 and r["max_abs_roll"] >= 0
    s = res.summary
    assert s["computation_delay_s"] == 0.001 and s["criteria"]["drift"] == 0.04
    assert sum(s["failure_causes"].values()) == 3
    page = (out / "index.html").read_text()
    assert "holding at rest" in page and "within 0.04 m of where the hold began" in page


@pytest.mark.slow
def test_a_hold_reruns_as_its_row_says(held):
    spec, out, _ = held
    df = CampaignStore(out).read()
    i = int(df["max_drift"].to_numpy().argmax())
    r = rerun(spec, i)
    cr = r.metadata["campaign_run"]
    assert cr["outcome"] == df["outcome"][i]
    assert r.metadata["outcome"]["max_drift"] == pytest.approx(df["max_drift"][i], rel=1e-12)
    assert r.metadata["settings"]["computation_delay"] == 0.001
    # the plant is the drawn robot, the controller the nominal one
    assert r.metadata["parameters"]["m_t"] == pytest.approx(cr["values"]["params.m_t"])
    assert np.isfinite(r.states).all()
    json.dumps(r.metadata["outcome"])


def test_keys_a_campaign_does_not_use_leave_its_identity_as_it_was():
    """A ride without a delay hashes as before these keys existed (its folder resumes);
    a hold hashes its drift, a delayed ride its delay."""
    ride = loads_campaign('[campaign]\ncontroller = "fixed"\nruns = 4\nduration = 5.0\n')
    ident = ride.identity()
    assert "computation_delay" not in ident and "drift" not in ident["success"]
    late = loads_campaign(
        '[campaign]\ncontroller = "fixed"\nruns = 4\nduration = 5.0\ncomputation_delay = 0.002\n'
    )
    assert late.identity()["computation_delay"] == 0.002
    hold = loads_campaign(HOLD)
    assert hold.identity()["success"] == {"drift": 0.04}
