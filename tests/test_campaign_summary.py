"""A campaign's numbers from a dataset built by hand (unicyclist.studies.campaign.summary):
the Wilson interval against its closed form, the bands of each kind of draw, the runs
that drew no physical robot counted apart."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from unicyclist.studies.campaign.runs import OUTCOMES
from unicyclist.studies.campaign.spec import loads_campaign
from unicyclist.studies.campaign.summary import summary_of, wilson

SPEC = """
[campaign]
controller = "scheduled"
runs = 10
duration = 4.0
[vary]
wheel_speed = { uniform = [1.0, 6.0] }
friction = { values = [0.5, 0.0] }
"params.m_t" = { relative = 0.05 }
[success]
settle_time = 1.5
"""


def test_wilson_against_its_closed_form():
    """Wilson (1927): (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    z = 1.959963984540054
    for k, n in ((3, 10), (1, 7), (50, 51)):
        p = k / n
        mid = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        assert wilson(k, n) == pytest.approx((mid - half, mid + half), rel=1e-14)
    assert wilson(0, 10) == (0.0, pytest.approx(z * z / (10 + z * z)))
    lo, hi = wilson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(10 / (10 + z * z))
    assert all(math.isnan(v) for v in wilson(0, 0))
    lo99, hi99 = wilson(3, 10, z=2.5758293035489)
    lo95, hi95 = wilson(3, 10)
    assert lo99 < lo95 and hi99 > hi95  # a wider confidence, a wider interval


def _df(outcomes, speeds, friction, m_t):
    return pd.DataFrame(
        {
            "run_id": np.arange(len(outcomes)),
            "outcome": outcomes,
            "wheel_speed": speeds,
            "friction": friction,
            "params.m_t": m_t,
        }
    )


def test_the_summary_of_a_dataset_by_hand():
    spec = loads_campaign(SPEC)
    out = ["ok", "ok", "fall_roll", "ok", "tracking", "ok", "invalid", "ok", "fall_pitch", "ok"]
    speeds = [1.0, 2.0, 2.5, 3.5, 4.0, 5.0, 5.5, 6.0, 1.5, 3.0]
    fr = [0.5, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5, 0.5]
    m_t = [22.0, 23.0, 24.0, 22.5, 23.5, 21.0, 25.0, 22.0, 23.0, 24.0]
    s = summary_of(_df(out, speeds, fr, m_t), spec)
    assert s["runs_committed"] == 10 and s["runs_planned"] == 10 and s["complete"]
    assert s["runs_invalid"] == 1
    assert s["success"] == {"runs": 9, "ok": 6, "rate": 6 / 9, "wilson95": list(wilson(6, 9))}
    assert s["failure_causes"] == {o: out.count(o) for o in OUTCOMES}
    assert list(s["failure_causes"]) == list(OUTCOMES)
    # uniform draw: five equal bands over its range, the last one closed
    w = s["bands"]["wheel_speed"]
    assert [(b["lo"], b["hi"]) for b in w] == [
        (1.0, 2.0),
        (2.0, 3.0),
        (3.0, 4.0),
        (4.0, 5.0),
        (5.0, 6.0),
    ]
    assert [b["runs"] for b in w] == [2, 2, 2, 1, 2]  # 5.5 was not ridden
    assert [b["ok"] for b in w] == [1, 1, 2, 0, 2]
    # listed values: one band per value, in order
    f = s["bands"]["friction"]
    assert [(b["lo"], b["hi"], b["runs"], b["ok"]) for b in f] == [
        (0.0, 0.0, 4, 4),
        (0.5, 0.5, 5, 2),
    ]
    # a normal draw: bands over the values drawn (ridden)
    m = s["bands"]["params.m_t"]
    assert m[0]["lo"] == 21.0 and m[-1]["hi"] == 24.0 and sum(b["runs"] for b in m) == 9
    # a ride is judged by its tracking, not by a hold's drift
    criteria = {k: v for k, v in spec.success.to_dict().items() if k != "drift"}
    assert s["criteria"] == criteria and s["controller"] == "scheduled"
    assert s["plant"] == "full" and s["computation_delay_s"] == 0.0 and s["campaign"] == spec.key


def test_a_band_with_no_runs_and_a_draw_of_one_value():
    spec = loads_campaign(SPEC)
    s = summary_of(_df(["ok", "ok"], [1.0, 1.2], [0.5, 0.5], [23.0, 23.0]), spec)
    w = s["bands"]["wheel_speed"]
    assert w[-1] == {"lo": 5.0, "hi": 6.0, "runs": 0, "ok": 0, "rate": None, "wilson95": None}
    assert s["bands"]["params.m_t"] == [
        {"lo": 23.0, "hi": 23.0, "runs": 2, "ok": 2, "rate": 1.0, "wilson95": list(wilson(2, 2))}
    ]
    assert not s["complete"]
