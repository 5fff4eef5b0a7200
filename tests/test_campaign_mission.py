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
seed = 5
duration = 2.0
computation_delay = 0.001
[vary]
friction = { uniform = [0.3, 1.0] }
wheel_speed = { uniform = [3.0, 4.0] }
heading_step = { values = [0.3] }
roll0_deg = { values = [-1.0, 0.5, 1.0, 40.0] }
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
    # seed 5: the first run no body, two of the others start rolled 40 deg and fall
    assert list(invalid) == [True, False, False, False, False]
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
        assert fell == (r["roll0_deg"] == 40.0)
        if not fell:  # it rode its legs at the commanded speed
            assert r["speed_error"] < 0.5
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
        assert r.metadata["settings"]["computation_delay"] == 0.001
        assert r.metadata["sensors"] == spec.sensors.to_dict()
        o = r.metadata["outcome"]
        for key, col in (("max_hold_drift", "max_drift"), ("max_heading_error", "heading_error")):
            v = math.nan if o[key] is None else o[key]  # None: none measured (a fall)
            assert v == pytest.approx(row[col], rel=1e-12, nan_ok=True)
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
        if fell:
            assert row["t_fall"] == pytest.approx(r.time[-1]) and row["outcome"] == "fall_roll"
            continue
        # the drawn friction is ridden: the wheel sticks and slips
        assert r.summary["stick_slip_events"] > 0 and np.any(r.friction_torque != 0)
        # the last second of the last leg, at its commanded speed
        t = r.time
        m = (t >= 2.0 + 3 * LEG - 1.0) & (t < 2.0 + 3 * LEG)
        err = np.mean(np.abs(cr["values"]["wheel_speed"] - r.state("Omega")[m]))
        assert row["speed_error"] == pytest.approx(err, rel=1e-12)
        assert np.isfinite(r.states).all()


def test_a_policy_file_and_its_sample_period_are_the_campaign_s(tmp_path):
    """``controller = "policy:FILE"`` holds with that file's policy, and the riding design
    is made at the design's sample period."""
    from dataclasses import replace

    from unicyclist.controllers.policy import policy_for
    from unicyclist.params import preset

    pol = policy_for(preset("thesis"))
    other = replace(pol, every=pol.every + 1, sample_period=0.02)
    other.save(tmp_path / "p.json")
    (tmp_path / "d.toml").write_text("sample_period = 0.02\n", encoding="utf-8")
    spec = loads_campaign(
        MISSION.replace(
            "[campaign]\n", '[campaign]\ncontroller = "policy:p.json"\ndesign = "d.toml"\n'
        ),
        base=tmp_path,
    )
    sup = supervisor(spec)
    assert sup.station.every == pol.every + 1
    assert sup.sample_period == 0.02 and sup.riding.design.sample_period == 0.02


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


STOP = """
[campaign]
scenario = "stop-and-hold"
runs = 3
chunk = 2
seed = 3
duration = 4.0
[vary]
friction = { uniform = [0.3, 1.0] }
wheel_speed = { uniform = [3.0, 6.0] }
[success]
drift = 0.2
"""


def test_a_stop_and_hold_campaign_stops_from_riding_and_holds(tmp_path):
    """``scenario = "stop-and-hold"``: each run starts rolling at its drawn wheel speed,
    rides one leg, stops and holds; judged by the hold's drift alone."""
    spec = loads_campaign(STOP)
    assert (spec.controller, spec.duration) == ("policy", 4.0)
    plan = mission_plan(spec, spec.run(0))
    assert plan.rolling and plan.ride_start == 0.0 and plan.ride_end == LEG
    assert plan.changes() == []
    # the memory check's longest run is the fastest stop's, not a mission's
    assert run_length(spec) == pytest.approx(run_length_of(spec, 6.0))
    with pytest.raises(CampaignError, match="success.heading_error does not apply"):
        loads_campaign(STOP + "heading_error = 0.1\n")
    with pytest.raises(CampaignError, match="vary.heading_step does not apply"):
        loads_campaign(STOP.replace("[success]", "heading_step = { values = [0.2] }\n[success]"))
    res = run_campaign(spec, tmp_path / "camp", inline=True, progress=False)
    df = CampaignStore(tmp_path / "camp").read()
    assert len(df) == 3 and res.summary["criteria"] == {"drift": 0.2}
    for i, row in df.iterrows():
        r = rerun(spec, int(i))
        assert r.metadata["campaign_run"]["outcome"] == row["outcome"]
        W = row["wheel_speed"]
        assert r.state("Omega")[0] == pytest.approx(W)  # rolling from the start
        mode = r.estimate("mode")
        assert mode[0] == 1.0  # riding, not holding
        if row["outcome"] in ("ok", "drift"):
            assert mode[-1] == 0.0 and abs(r.state("Omega")[-100:]).mean() < 1.0
            assert r.time[-1] == pytest.approx(run_length_of(spec, W), abs=0.02)
    page = (tmp_path / "camp" / "index.html").read_text()
    assert "stopping from riding" in page and "where the hold after the stop began" in page


def run_length_of(spec, W):
    from unicyclist.sim.scenarios.mission import MissionPlan

    plan = MissionPlan(wheel_speed=W, hold=spec.duration, leg=LEG, rolling=True)
    return plan.duration(supervisor(spec))
