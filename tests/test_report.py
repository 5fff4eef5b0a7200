"""`unicyclist reproduce`: the files it writes, and the page in a real browser.

The page opens from disk in headless Chromium and every figure loads.

Needs Debian's ``chromium`` (``.ci/run`` installs it). Outside CI the test is skipped
when the browser is missing; in CI (``CI`` set) a missing browser is a failure.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import pytest

from unicyclist.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """One quick report for the whole module (it takes a while): (folder, printed text)."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("report")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    return out, buf.getvalue()


@pytest.fixture(scope="module")
def report_dir(reproduced):
    return reproduced[0]


def test_reproduce_writes_report(reproduced):
    out, text = reproduced
    assert "match" in text and "misprint" in text and str(out / "index.html") in text
    values = json.loads((out / "values.json").read_text())
    keys = {"id", "section", "quantity", "published", "computed", "tolerance", "verdict", "note"}
    assert values and all(set(v) == keys for v in values)
    assert {v["verdict"] for v in values} <= {"match", "misprint", "read-off-plot", "differs"}
    assert len({v["id"] for v in values}) == len(values), "ids are unique"
    html = (out / "index.html").read_text()
    for fig in ("fig-3.6.2.png", "fig-4.5.1.png", "fig-4.8.2.3.png"):
        assert f"figures/{fig}" in html and (out / "figures" / fig).stat().st_size > 5000


def _chromium(*args: str) -> subprocess.CompletedProcess[str]:
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; .ci/run installs Debian's chromium")
        pytest.skip("chromium not installed")
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--allow-file-access-from-files",
        "--virtual-time-budget=5000",
    ]
    return subprocess.run(
        [CHROMIUM, *flags, *args], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.mark.browser
def test_every_figure_loads(report_dir, tmp_path):
    index = report_dir / "index.html"
    res = _chromium(f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", index.as_uri())
    m_ok = re.search(r'data-images-loaded="(\d+)"', res.stdout)
    m_all = re.search(r'data-images-total="(\d+)"', res.stdout)
    assert m_ok and m_all, res.stderr[-2000:]
    n_files = len(list((report_dir / "figures").glob("*.png")))
    assert int(m_all.group(1)) == n_files > 10
    assert int(m_ok.group(1)) == int(m_all.group(1))


@pytest.mark.browser
def test_screenshot(report_dir, tmp_path):
    shot = tmp_path / "page.png"
    _chromium(
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={shot}",
        "--window-size=1200,2400",
        (report_dir / "index.html").as_uri(),
    )
    assert shot.exists() and shot.stat().st_size > 20000
