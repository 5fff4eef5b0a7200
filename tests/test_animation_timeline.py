"""Frames of an animation: their number, instants and the coordinates a plant lacks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.animation.timeline import frame_count, load_run, panels, timeline
from unicyclist.errors import UnicyclistError
from unicyclist.sim import scenarios


@pytest.fixture(scope="module")
def lateral(thesis, spec):
    """Figure 4.8.2.5's heading step on the linear lateral plant (no x, y, chi, eta)."""
    return scenarios.run("fig-4.8.2.5", thesis, spec, plant="linear", duration=4.0)


@pytest.mark.parametrize(
    ("fps", "speed", "expected"),
    [(25, 1, 101), (30, 1, 121), (25, 2, 51), (10, 0.25, 161), (24, 1.5, 65)],
)
def test_frame_count_is_duration_times_rate(lateral, fps, speed, expected):
    tl = timeline(lateral, fps=fps, speed=speed)
    assert tl.frames == expected == frame_count(4.0, fps, speed)
    np.testing.assert_allclose(np.diff(tl.time), speed / fps, atol=1e-12)
    assert tl.time[0] == 0.0 and tl.time[-1] <= 4.0 + 1e-12


def test_linear_plant_coordinates_are_rebuilt(lateral, thesis):
    tl = timeline(lateral, fps=25)
    assert set(tl.rebuilt) == {"theta", "chi", "eta", "x", "y"}
    w0 = lateral.metadata["plant"]["wheel_speed"]
    # the wheel turns at the operating speed; the contact point rolls r_w w0 per second
    np.testing.assert_allclose(tl.coordinates["chi"], w0 * tl.time, atol=1e-12)
    path = np.hypot(np.diff(tl.track[:, 0]), np.diff(tl.track[:, 1])).sum()
    assert path == pytest.approx(thesis.r_w * w0 * 4.0, rel=1e-3)
    # eta integrates the turntable rate
    eta_dot = lateral.state("eta_dot")
    eta = np.concatenate([[0], np.cumsum(0.5 * (eta_dot[1:] + eta_dot[:-1]) * 0.01)])
    np.testing.assert_allclose(tl.coordinates["eta"], eta[::4], atol=1e-12)


def test_track_reaches_each_frame(lateral):
    tl = timeline(lateral, fps=30)
    for k in (0, 7, tl.frames - 1):
        tr = tl.track_until(k)
        np.testing.assert_array_equal(tr[-1], tl.poses.contact[k, :2])
        assert len(tr) == 1 + np.count_nonzero(lateral.time <= tl.time[k] + 1e-12)


def test_panels_show_the_run(lateral):
    ps = panels(timeline(lateral, fps=25))
    assert [p.title for p in ps] == [
        "roll and pitch",
        "heading",
        "wheel and turntable speed",
        "motor torques",
    ]
    roll = dict(ps[0].curves)["roll φ"]
    np.testing.assert_allclose(roll, np.degrees(lateral.state("phi")))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"fps": 0}, "frame rate fps = 0"),
        ({"fps": math.nan}, "frame rate"),
        ({"speed": -1}, "playback speed = -1"),
        ({"speed": 1e6}, "playback speed"),
    ],
)
def test_bad_rates_are_refused(lateral, kw, match):
    with pytest.raises(UnicyclistError, match=match):
        timeline(lateral, **kw)


def test_load_run_errors(tmp_path):
    with pytest.raises(UnicyclistError, match="does not exist"):
        load_run(tmp_path / "nothing")
    with pytest.raises(UnicyclistError, match="has no data.nc"):
        load_run(tmp_path)
    (tmp_path / "data.nc").write_text("not netcdf")
    with pytest.raises(UnicyclistError, match="not a simulation result"):
        load_run(tmp_path)


def test_run_turning_non_finite_is_shown_up_to_there(lateral):
    import dataclasses

    states = lateral.states.copy()
    states[300:, lateral.state_names.index("phi")] = np.nan
    broken = dataclasses.replace(lateral, states=states)
    tl = timeline(broken, fps=25)
    assert tl.duration == pytest.approx(2.99) and tl.frames == frame_count(2.99, 25, 1)
    assert np.all(np.isfinite(tl.poses.rotation))
    states[1:, lateral.state_names.index("psi")] = np.inf
    with pytest.raises(UnicyclistError, match="not finite from t = 0.01 s"):
        timeline(dataclasses.replace(lateral, states=states), fps=25)


def test_too_many_frames_are_refused(lateral):
    import dataclasses

    long = dataclasses.replace(lateral, time=lateral.time * 10)  # 40 s
    with pytest.raises(UnicyclistError, match="exceed 60000; lower --fps or raise --speed"):
        timeline(long, fps=120, speed=0.05)
