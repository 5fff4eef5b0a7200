"""The animation pages in a real browser: opened from disk, offline, drawing, in time.

Each page (one written by ``unicyclist animate``, self-contained, and the report's three,
which share one plotly.js) opens in headless Chromium over the DevTools protocol
(tests/browser.py): no request leaves ``file://``, the console has no error, the scene's
pixels change between two slider positions, the frame count is the run's duration times
the frame rate, and the meshes the page draws are the Python geometry placed with the
frame's pose.

Needs Debian's ``chromium``; skipped where it is missing, except in CI.
"""

from __future__ import annotations

import io
import json
import math
import os

import numpy as np
import pytest

from tests.browser import CHROMIUM, Browser
from unicyclist.animation.geometry import body_meshes, dimensions
from unicyclist.animation.timeline import timeline
from unicyclist.cli import main
from unicyclist.report.build import build_report
from unicyclist.report.sections.animations import ANIMATIONS, FPS
from unicyclist.sim import scenarios

pytestmark = [pytest.mark.browser, pytest.mark.slow]


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; .ci/run installs Debian's chromium")
        pytest.skip("chromium not installed")
    with Browser(width=1300, height=1100) as b:
        yield b


@pytest.fixture(scope="module")
def pages(tmp_path_factory, thesis, spec):
    """(page, run, fps, speed) for the CLI's page and the report's three."""
    out = tmp_path_factory.mktemp("anim")
    ride = scenarios.run("ride-turn", thesis, spec, plant="full", duration=6.0)
    run_dir = out / "run"
    run_dir.mkdir()
    ride.to_netcdf(run_dir / "data.nc")
    page = out / "ride.html"
    import contextlib

    with contextlib.redirect_stdout(io.StringIO()):
        assert (
            main(["animate", str(run_dir), "--out", str(page), "--fps", "25", "--speed", "0.5"])
            == 0
        )
    found = [(page, ride, 25.0, 0.5)]
    report = out / "report"
    build_report(report, thesis, spec, sections=["animations"], quick=True)
    assert len(list((report / "animations").glob("*.js"))) == 1  # one shared copy
    for name, scenario, plant, _ in ANIMATIONS:
        sc = scenarios.get(scenario)
        r = scenarios.run(scenario, thesis, spec, plant=plant, duration=min(sc.duration, 10.0))
        found.append((report / "animations" / f"{name}.html", r, FPS, 1.0))
    return found


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


@pytest.mark.parametrize("which", [0, 1, 2, 3])
def test_page_offline_drawn_and_timed(browser, pages, which, thesis):
    path, run, fps, speed = pages[which]
    assert path.stat().st_size < 10 * 2**20
    browser.log.requests.clear()
    browser.log.console.clear()
    browser.log.exceptions.clear()
    browser.open(path.as_uri())
    assert browser.wait_for("document.body.getAttribute('data-ready')") == "1"

    # frames: the run's duration at the chosen rate (first frame at t = 0)
    duration = float(run.time[-1] - run.time[0])
    expected = math.floor(duration * fps / speed + 1e-9) + 1
    info = browser.evaluate(
        "(function(){var a=window.unicyclistAnimation;return {n:a.frames,"
        "attr:document.body.getAttribute('data-frames'),"
        "max:document.getElementById('slider').max}})()"
    )
    assert info == {"n": expected, "attr": str(expected), "max": str(expected - 1)}

    # the scene's pixels change between two instants on the slider
    rect = browser.evaluate(
        "(function(){var r=document.getElementById('scene').getBoundingClientRect();"
        "return {x:r.x,y:r.y,width:r.width,height:r.height}})()"
    )
    browser.evaluate("window.unicyclistAnimation.seek(0)")
    first = _pixels(browser.screenshot(rect))
    k = expected // 2 if expected > 2 else expected - 1
    browser.evaluate(f"window.unicyclistAnimation.seek({k})")
    assert browser.evaluate("document.body.getAttribute('data-frame')") == str(k)
    later = _pixels(browser.screenshot(rect))
    changed = np.mean(np.any(first != later, axis=2))
    assert changed > 0.003, f"only {changed:.2%} of the scene's pixels changed"

    # what the page draws is the Python geometry at that frame
    tl = timeline(run, fps=fps, speed=speed, params=thesis)
    drawn = browser.evaluate(
        "(function(){var d=document.getElementById('scene').data;"
        "return d.map(function(t){return {name:t.name,x:t.x,y:t.y,z:t.z}})})()"
    )
    wheel = next(t for t in drawn if t["name"] == "wheel")  # ground view's, the first
    mesh = body_meshes(dimensions(thesis))["wheel"]
    placed = tl.poses.place("wheel", np.round(mesh.vertices, 6))[k]
    got = np.array([wheel["x"], wheel["y"], wheel["z"]], float).T
    np.testing.assert_allclose(got, placed, atol=1e-9, rtol=0)
    track = next(t for t in drawn if t["name"] == "contact track")
    i = int(np.argmin(np.abs(run.time - tl.time[k])))
    np.testing.assert_allclose(run.time[i], tl.time[k], atol=1e-12)  # a sample instant
    np.testing.assert_allclose(
        [track["x"][-1], track["y"][-1]], [run.state("x")[i], run.state("y")[i]], atol=1e-9, rtol=0
    )

    # nothing left file://, and the console stayed clean
    assert browser.log.requests and all(u.startswith("file://") for u in browser.log.requests), (
        browser.log.requests
    )
    assert not browser.log.errors, json.dumps(browser.log.errors)[:2000]


def test_playing_advances_in_real_time(browser, pages):
    path, _, fps, speed = pages[1]
    browser.open(path.as_uri())
    browser.wait_for("document.body.getAttribute('data-ready')")
    t0 = browser.evaluate(
        "window.unicyclistAnimation.seek(0).then(function(){"
        "window.unicyclistAnimation.play(); return performance.now();})"
    )
    import time

    time.sleep(2.0)
    state = browser.evaluate(
        "(function(){var a=window.unicyclistAnimation; a.pause();"
        "return {k:a.frame(), t:performance.now()}})()"
    )
    elapsed = (state["t"] - t0) / 1000
    # slow software rendering drops frames but never runs ahead of the clock
    assert 0 < state["k"] <= elapsed * fps / speed + 1
