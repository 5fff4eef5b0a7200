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
runs = 5
chunk = 3
seed = 7
duration = 2.0
computation_delay = 0.001
[vary]
friction = { uniform = [0.3, 1.0] }
wheel_speed = { uniform = [3.0, 4.0] }
heading_step = { values = [0.3] }
roll0_deg = { uniform = [-1.0, 1.0] }
"params.I2_W" = { uniform = [0.038, 0.041] }
[success]
heading_error = 0.08
drift = 0.2
"""


def test_a_mission_takes_its_own_defaults_and_keys():
    s = loads_campaign('[campaign]\nscenario = "mission"\nruns = 2\n')
    assert (s.controller, s.plant, s.duration) == ("policy", "full", 10.0)
    spec = loads_campaign(MISSION)
    plan = mission_plan(spec, spec.run(0))
    assert plan.hold == 2.0 and plan.leg == LEG == 10.0  # legs of 10 s, as documented
    assert plan.heading_tolerance == 0.08 and plan.hold_radius == 0.2
    assert plan.heading_step == 0.3  # the drawn change, not the default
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
    assert len(df) == 5 and set(df["outcome"]) <= set(OUTCOMES)
    assert list(df["run_id"]) == [0, 1, 2, 3, 4]  # 5 runs in chunks of 3
    # a wheel heavier about its axis than the other two moments allow is no body: such a
    # draw is not ridden, and the runs after it in its chunk are
    invalid = df["outcome"] == "invalid"
    assert list(invalid) == [True, False, False, True, False]  # seed 7: one in each chunk
    assert (df["params.I2_W"][invalid] > 0.04).all()
    assert df.loc[invalid, "max_drift"].isna().all()
    for _, r in df[~invalid].iterrows():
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
    assert sum(s["failure_causes"].values()) == 5
    page = (out / "index.html").read_text()
    assert "riding the whole mission" in page and "within 0.2 m of where each hold began" in page


def test_every_column_of_a_mission_s_row_is_what_its_rerun_shows(missions):
    spec, out, _ = missions
    df = CampaignStore(out).read()
    for i in np.flatnonzero(df["outcome"] != "invalid"):
        row = df.iloc[i]
        r = rerun(spec, int(i))
        cr = r.metadata["campaign_run"]
        assert cr["outcome"] == row["outcome"]
        assert r.metadata["mission"]["wheel_speed"] == pytest.approx(cr["values"]["wheel_speed"])
        assert r.metadata["mission"]["heading_step"] == 0.3
        o = r.metadata["outcome"]
        assert o["max_hold_drift"] == pytest.approx(row["max_drift"], rel=1e-12)
        assert o["max_heading_error"] == pytest.approx(row["heading_error"], rel=1e-12)
        fell = bool(r.summary["status"] != 0)
        assert math.isnan(row["t_fall"]) != fell
        assert row["final_wheel_speed"] == pytest.approx(r.state("Omega")[-1], rel=1e-12)
        assert row["max_abs_roll"] == pytest.approx(np.abs(r.state("phi")).max(), rel=1e-12)
        assert row["max_abs_pitch"] == pytest.approx(np.abs(r.state("theta")).max(), rel=1e-12)
        for col, j in (("max_torque_wheel", 0), ("max_torque_turntable", 1)):
            assert row[col] == pytest.approx(np.abs(r.commands[:, j]).max(), rel=1e-12)
        assert row["saturated_fraction"] == pytest.approx(r.summary["saturated_fraction"])
        assert row["stuck_fraction"] == pytest.approx(np.mean(r.friction_mode == 1))
        assert row["stick_slip_events"] == r.summary["stick_slip_events"]
        # the drawn friction is ridden: the wheel sticks and slips
        assert r.summary["stick_slip_events"] > 0 and np.any(r.friction_torque != 0)
        # the last second of the last leg, at its commanded speed
        t = r.time
        m = (t >= 2.0 + 3 * LEG - 1.0) & (t < 2.0 + 3 * LEG)
        err = np.mean(np.abs(cr["values"]["wheel_speed"] - r.state("Omega")[m]))
        assert row["speed_error"] == pytest.approx(err, rel=1e-12)
        assert np.isfinite(r.states).all()


def test_a_second_campaign_in_a_process_rides_its_own_supervisor(tmp_path):
    """The supervisor is built once per campaign, not once per process: another design
    in the same process is ridden, not the first one's."""
    from dataclasses import replace

    from unicyclist.design.auto import dumps_design
    from unicyclist.params import preset
    from unicyclist.sim.riders import robust_design

    first = supervisor(loads_campaign(MISSION))
    d = robust_design(preset("thesis"))
    other = replace(d, choices=replace(d.choices, heading_hop=0.5 * d.choices.heading_hop))
    (tmp_path / "design.toml").write_text(dumps_design(other), encoding="utf-8")
    spec = loads_campaign(
        MISSION.replace("[campaign]\n", '[campaign]\ndesign = "design.toml"\n'), base=tmp_path
    )
    second = supervisor(spec)
    assert second is not first
    assert second.riding.design.choices.heading_hop == pytest.approx(0.5 * d.choices.heading_hop)
    assert first.riding.design.choices.heading_hop == pytest.approx(d.choices.heading_hop)
