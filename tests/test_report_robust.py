"""The report's robust-controller sections, built alone in quick mode: side-by-side
success maps of the thesis controllers and the robust one on E1 and E2 with the failure
causes, and "Designing for your robot" on the hobby preset with its margins and a small
E1 campaign whose spec reruns as an ordinary campaign."""

from __future__ import annotations

import json

import pytest

from unicyclist.design.spec import load_spec, thesis_spec
from unicyclist.params import preset
from unicyclist.report.build import build_report
from unicyclist.studies.campaign_spec import load_campaign

pytestmark = pytest.mark.slow  # eight small campaigns, each with its own report page


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust-report")
    r = build_report(
        out, preset("thesis"), thesis_spec(), sections=["robust_riding", "your_robot"], quick=True
    )
    return out, r


def test_side_by_side_maps_and_causes(report):
    out, r = report
    s = {x.id: x for x in r.sections}["robust_riding"]
    assert [f.path for f in s.figures] == ["figures/robust_map_e1.png", "figures/robust_map_e2.png"]
    for f in s.figures:
        assert (out / f.path).stat().st_size > 5000
    table = s.blocks[0]
    for env in ("E1", "E2"):
        for c in ("robust", "scheduled", "bangbang"):
            summary = json.loads(
                (out / "robust_riding" / f"{env}-{c}" / "summary.json").read_text()
            )
            assert summary["controller"] == c and summary["complete"]
            assert f"robust_riding/{env}-{c}/index.html" in table
    assert "fell in roll" in table
    for env in ("E1", "E2"):
        for delay in ("1ms", "10ms"):
            folder = out / "robust_riding" / f"{env}-robust-delay-{delay}"
            summary = json.loads((folder / "summary.json").read_text())
            late = load_campaign(out / "robust_riding" / f"{env}-robust-delay-{delay}.toml")
            assert summary["complete"] and summary["computation_delay_s"] == late.computation_delay
            assert late.computation_delay == pytest.approx(float(delay[:-2]) * 1e-3)
            assert f"robust_riding/{env}-robust-delay-{delay}/index.html" in table


def test_designing_for_your_robot(report):
    out, r = report
    s = {x.id: x for x in r.sections}["your_robot"]
    assert s.title == "Designing for your robot"
    design = load_spec(out / "your_robot" / "design.toml")
    assert design.robust is not None and design.robust.params == preset("hobby")
    text = s.intro + "".join(s.blocks)
    assert "disk margin" in text and "design --auto --params hobby.toml" in text
    spec = load_campaign(out / "your_robot" / "E1-robust.toml")
    assert spec.params == preset("hobby") and spec.design.robust is not None
    lo, hi = spec.vary["wheel_speed"].args
    assert lo == pytest.approx(0.2 / 0.03) and hi == pytest.approx(2.0 / 0.03)
    index = (out / "index.html").read_text()
    assert "Designing for your robot" in index and "figures/your_robot_e1.png" in index
