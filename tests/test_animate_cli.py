"""``unicyclist animate``: files it writes (HTML, mp4, gif) and its one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from unicyclist.sim import scenarios


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, thesis, spec):
    """A 'simulate --out' folder: the heading step of 4.8.2.5 on the linear plant, 2 s."""
    d = tmp_path_factory.mktemp("run")
    r = scenarios.run("fig-4.8.2.5", thesis, spec, plant="linear", duration=2.0)
    r.to_netcdf(d / "data.nc")
    return d


class _Res:
    def __init__(self, rc: int, out: str, err: str):
        self.returncode, self.stdout, self.stderr = rc, out, err


def _animate(*args: str) -> _Res:
    """The command in this process (the module's imports are paid once)."""
    import contextlib
    import io

    from unicyclist.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(["animate", *args])
        except SystemExit as exc:  # argparse errors
            rc = int(exc.code or 0)
    return _Res(rc, out.getvalue(), err.getvalue())


def test_html_by_default(run_dir):
    res = _animate(str(run_dir))
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    page = run_dir / "animation.html"
    assert info["out"] == str(page) and info["frames"] == 51 and page.stat().st_size > 1e6
    text = page.read_text()
    assert "<script src=" not in text and "animation-data" in text  # self-contained
    assert set(info["rebuilt"]) == {"theta", "chi", "eta", "x", "y"}


def test_mp4_real_time(run_dir, tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "ride.mp4"
    res = _animate(str(run_dir), "--out", str(out), "--fps", "30")
    assert res.returncode == 0, res.stderr
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == 61 and secs == pytest.approx(61 / 30, abs=0.05)  # 2 s at 30 frames/s
    raw = subprocess.run(  # the first and the last frame, decoded
        [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-loglevel",
            "error",
            "-i",
            str(out),
            "-vf",
            r"select=eq(n\,0)+eq(n\,60)",
            "-fps_mode",
            "passthrough",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-",
        ],
        capture_output=True,
        check=True,
        timeout=60,
    ).stdout
    frames = np.frombuffer(raw, np.uint8).reshape(-1, 720, 1280, 3)
    assert len(frames) == 2 and np.mean(np.any(frames[0] != frames[1], axis=2)) > 0.002


def test_gif_frame_delays(run_dir, tmp_path):
    from PIL import Image

    out = tmp_path / "ride.gif"
    res = _animate(str(run_dir), "--out", str(out), "--speed", "4")
    assert res.returncode == 0, res.stderr
    with Image.open(out) as im:
        assert im.n_frames == 13  # 2 s at 4x real time and 25 frames/s
        assert im.info["duration"] == 40


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "x.avi"], "expected a file name ending in .html, .mp4 or .gif"),
        (["--out", "x.gif", "--fps", "30"], "gif frame rate fps = 30"),
        (["--fps", "0"], "frame rate fps = 0"),
        (["--speed", "-2"], "playback speed = -2"),
    ],
)
def test_bad_options(run_dir, tmp_path, args, message):
    args = [a if not a.startswith("x.") else str(tmp_path / a) for a in args]
    res = _animate(str(run_dir), *args)
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr


def test_missing_run(tmp_path):
    res = _animate(str(tmp_path))
    assert res.returncode == 2 and "has no data.nc" in res.stderr


def test_error_exit_from_the_command_line(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "unicyclist", "animate", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 2 and "does not exist" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
