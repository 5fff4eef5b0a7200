"""Campaigns of the ``mission`` scenario: the whole ride, hold to hold (issue 25, item 5).

The spec's keys for a mission (its default controller and duration, the quantities and
success keys that apply), a small campaign's dataset against the definition of each
outcome, a run again against its row, and the page's words.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.studies.campaign import CampaignStore, run_campaign
from unicyclist.studies.campaign.missions import LEG, mission_plan, run_length, supervisor
from unicyclist.studies.campaign.runs import OUTCOMES, ROW_FIELDS, rerun
from unicyclist.studies.campaign.spec import CampaignError, loads_campaign

MISSION = """
[campaign]
scenario = "mission"
runs = 3
chunk = 2
seed = 4
duration = 2.0
computation_delay = 0.001
[vary]
friction = { uniform = [0.0, 1.0] }
wheel_speed = { uniform = [3.0, 4.0] }
roll0_deg = { uniform = [-1.0, 1.0] }
[success]
heading_error = 0.08
drift = 0.2
"""


def test_a_mission_takes_its_own_defaults_and_keys():
    s = loads_campaign('[campaign]\nscenario = "mission"\nruns = 2\n')
    assert (s.controller, s.plant, s.duration) == ("policy", "full", 10.0)
    spec = loads_campaign(MISSION)
    plan = mission_plan(spec, spec.run(0))
    assert plan.hold == 2.0 and plan.leg == LEG
    assert plan.heading_tolerance == 0.08 and plan.hold_radius == 0.2
    assert 3.0 <= plan.wheel_speed <= 4.0
    # the longest mission is the fastest one's
    sup = supervisor(spec)
    assert run_length(spec) == pytest.approx(
        2 * 2.0 + 3 * LEG + (4.0 - sup.hand_speed) / sup.decel + 3.0
    )
    again = loads_campaign(spec.to_toml())
    assert again.key == spec.key


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('[campaign]\ncontroller = "nmpc"\n', "scenario 'mission' rides policy or policy:FILE"),
        ('[campaign]\nplant = "thesis"\n', "runs the full plant"),
        ("[vary]\nspeed_step = { values = [1.0] }\n", "vary.speed_step does not apply"),
        ("[success]\nspeed_error = 0.1\n", "success.speed_error does not apply to scenario"),
        ("[success]\nsettle_time = 2.0\n", "the heading after each change and the drift"),
        ("[campaign]\nduration = 0.0\n", "campaign.duration = 0.0 s"),
        ("[campaign]\nduration = 1e9\n", "each hold keeps"),
    ],
)
def test_what_does_not_apply_to_a_mission_is_refused_by_name(text, words):
    head = '[campaign]\nscenario = "mission"\n'
    body = text.replace("[campaign]\n", "") if text.startswith("[campaign]") else "\n" + text
    with pytest.raises(CampaignError) as e:
        loads_campaign(head + body)
    assert words in str(e.value) and "\n" not in str(e.value)


@pytest.fixture(scope="module")
def missions(tmp_path_factory):
    out = tmp_path_factory.mktemp("missions") / "camp"
    spec = loads_campaign(MISSION)
    res = run_campaign(spec, out, inline=True, progress=False)
    return spec, out, res


def test_a_mission_campaign_s_rows_follow_the_outcome_definitions(missions):
    spec, out, res = missions
    df = CampaignStore(out).read()
    assert list(df.columns) == ["run_id", "seed", *spec.varied, *ROW_FIELDS]
    assert len(df) == 3 and set(df["outcome"]) <= set(OUTCOMES)
    assert list(df["run_id"]) == [0, 1, 2]  # 3 runs in chunks of 2
    for _, r in df.iterrows():
        fell = not math.isnan(r["t_fall"])
        if r["outcome"] == "ok":
            assert not fell and r["max_drift"] <= 0.2 and r["heading_error"] <= 0.08
        elif r["outcome"] == "drift":
            assert not fell and r["max_drift"] > 0.2
        elif r["outcome"] == "tracking":
            assert not fell
        else:
            assert fell
        assert 0 <= r["stuck_fraction"] <= 1 and r["max_abs_roll"] >= 0
    s = res.summary
    assert s["computation_delay_s"] == 0.001
    assert s["criteria"] == {"heading_error": 0.08, "drift": 0.2}
    assert sum(s["failure_causes"].values()) == 3
    page = (out / "index.html").read_text()
    assert "riding the whole mission" in page and "within 0.2 m of where each hold began" in page


def test_a_mission_reruns_as_its_row_says(missions):
    spec, out, _ = missions
    df = CampaignStore(out).read()
    i = int(df["max_drift"].to_numpy().argmax())
    r = rerun(spec, i)
    cr = r.metadata["campaign_run"]
    assert cr["outcome"] == df["outcome"][i]
    assert r.metadata["outcome"]["max_hold_drift"] == pytest.approx(df["max_drift"][i], rel=1e-12)
    assert r.metadata["mission"]["wheel_speed"] == pytest.approx(cr["values"]["wheel_speed"])
    assert np.isfinite(r.states).all()
