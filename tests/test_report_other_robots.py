"""The report and its closed-form checks for robots other than the thesis's."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from unicyclist.report.sections.time_responses import friction_closed_form
from unicyclist.sim import scenarios

from .strategies import robots


@pytest.mark.parametrize("kind", ["breakaway", "stop", "ramp"])
@pytest.mark.parametrize("f_psi", [0.0, 0.0245, 0.2])
def test_friction_cases_match_closed_form(thesis, spec, kind, f_psi):
    # without viscous yaw friction the closed forms take their f -> 0 limits
    p = thesis.replace(f_psi=f_psi)
    r = scenarios.run(f"friction-{kind}", p, spec)
    fr = r.metadata["friction"]
    exact = friction_closed_form(
        kind,
        r.time,
        p.I3_W + p.I3_F + p.I3_T,
        p.f_psi,
        fr["kinematic"],
        fr["stiction"],
        r.time[-1],
    )
    assert np.all(np.isfinite(exact))
    np.testing.assert_allclose(r.state("psi_dot"), exact, atol=1e-6)


@settings(max_examples=10)
@given(p=robots())
def test_chapter_3_and_4_comparisons_for_random_robots(p):
    # the report's comparisons run for any valid robot: no exception, no warning (the
    # suite turns warnings into errors), and a verdict for every published number
    from unicyclist.design.spec import thesis_spec
    from unicyclist.verify import chapter3, chapter4

    spec = thesis_spec()
    rows = chapter3.comparisons(p, spec) + chapter4.comparisons(p, spec)
    assert len(rows) == 53
    assert all(r.verdict in {"match", "misprint", "read-off-plot", "differs"} for r in rows)
    demo = chapter4.controllability_demo(p, spec)
    assert demo["rank_without_friction"] == 3  # reaction-wheel actuation, any robot
