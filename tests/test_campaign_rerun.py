"""A campaign binds each controller once, at the spec's nominal operating point, and runs
every draw with it; a rerun builds the ride alone. The two must agree for every riding
controller of the registry, else a campaign's rows are not what a user reproduces."""

from __future__ import annotations

import math

import pytest

from unicyclist.sim.riders import rider_names
from unicyclist.studies import campaign as cp
from unicyclist.studies.campaign_spec import loads_campaign

SPEC = """
[campaign]
controller = "{name}"
runs = 3
seed = 11
duration = 3.0
chunk = 3
actuators = {{ preset = "thesis", limits = {{ Gamma_w = 2.0, Gamma_t = 2.0 }} }}
[vary]
wheel_speed = {{ uniform = [1.0, 10.0] }}
friction = {{ uniform = [0.0, 1.0] }}
roll0_deg = {{ uniform = [-3.0, 3.0] }}
[success]
settle_time = 1.5
"""


@pytest.mark.slow
@pytest.mark.parametrize("name", rider_names())
def test_campaign_rows_equal_their_reruns(name, tmp_path):
    spec = loads_campaign(SPEC.format(name=name))
    cp.run_campaign(spec, tmp_path, inline=True, progress=False)
    df = cp.CampaignStore(tmp_path).read()
    assert len(df) == 3
    for i in range(3):
        res = cp.rerun(spec, i)
        pairs = (
            ("max_abs_roll", "max_abs_roll"),
            ("max_abs_pitch", "max_abs_pitch"),
            ("final_wheel_speed", "final_wheel_speed"),
            ("stuck_fraction", "stuck_fraction"),
            ("settled_heading_error", "heading_error"),
            ("settled_speed_error", "speed_error"),
        )
        for field, col in pairs:
            a, b = float(res.summary[field]), float(df.loc[i, col])
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9), (i, field)
        assert res.fell == str(df.loc[i, "outcome"]).startswith("fall"), i
