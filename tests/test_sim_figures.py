"""Figures of runs: ground paths drawn to scale, no empty or blank panels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from unicyclist.report.scenario_figures import plot_scenario
from unicyclist.sim import scenarios


@pytest.fixture(scope="module")
def ride(thesis, spec):
    return scenarios.run("ride-turn", thesis, spec, plant="full", duration=12.0)


def test_ground_path_is_drawn_to_scale(ride):
    fig = plot_scenario(scenarios.get("ride-turn"), {"full": ride})
    fig.canvas.draw()
    ax = next(a for a in fig.axes if a.get_xlabel().startswith("ground position"))
    box = ax.get_window_extent()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    # one metre is as long across as up
    assert (box.width / (x1 - x0)) == pytest.approx(box.height / (y1 - y0), rel=1e-6)
    # the path itself lies inside the limits
    assert x0 <= ride.state("x").min() and ride.state("x").max() <= x1
    plt.close(fig)


def test_no_empty_or_blank_panels(ride, thesis, spec):
    # ride-turn: four panels and the path; the turn makes the path taller than wide, so it
    # stands beside the panels over their whole height
    fig = plot_scenario(scenarios.get("ride-turn"), {"full": ride})
    assert len(fig.axes) == 5 and all(a.get_visible() and a.lines for a in fig.axes)
    path = fig.axes[-1].get_subplotspec()
    assert path.rowspan.stop - path.rowspan.start == 2 and path.colspan.start == 2
    plt.close(fig)
    # the same run turned a quarter turn: a wide path takes the whole last row
    wide = scenarios.run(
        "ride-turn", thesis, spec, plant="full", duration=6.0, options={"turn": 0.3}
    )
    fig = plot_scenario(scenarios.get("ride-turn"), {"full": wide})
    last = fig.axes[-1].get_subplotspec()
    assert last.colspan.stop - last.colspan.start == 2 and fig.axes[-1].lines
    plt.close(fig)
    # a lateral linear run has no ground position: no path panel, and a panel whose
    # quantities the run lacks is left out
    sc = scenarios.get("ride-turn")
    lin = scenarios.run("fig-4.8.2.5", thesis, spec, plant="linear", duration=1.0)
    fig = plot_scenario(sc, {"linear": lin})
    assert fig.axes and all(a.lines for a in fig.axes)
    assert not any(a.get_xlabel().startswith("ground position") for a in fig.axes)
    plt.close(fig)
    assert np.all(np.isfinite(ride.state("x")))
