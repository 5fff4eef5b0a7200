"""``unicyclist animate`` given hostile input (issue 30): frame rates gif cannot hold,
runs whose recorded attributes have unexpected types, frame counts sized against the
memory rule before anything is allocated, outputs that are not its own, Ctrl-C.
"""

from __future__ import annotations

import json

import pytest

from tests.clihostile import bad_input, cli, fifo, interrupted
from unicyclist.sim import scenarios


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, thesis, spec):
    """A 'simulate --out' folder: the heading step of 4.8.2.5 on the linear plant, 2 s."""
    d = tmp_path_factory.mktemp("run")
    r = scenarios.run("fig-4.8.2.5", thesis, spec, plant="linear", duration=2.0)
    r.to_netcdf(d / "data.nc")
    return d


# ------------------------------------------------------------- rates


@pytest.mark.parametrize("suffix", [".gif", ".mp4", ".html"])
@pytest.mark.parametrize(
    "option, value, fragment",
    [
        ("--fps", "0", "fps = 0"),
        ("--fps", "-25", "fps = -25"),
        ("--fps", "nan", "'nan' must be a finite number"),
        ("--fps", "inf", "'inf' must be a finite number"),
        ("--fps", "1e400", "must be a finite number"),
        ("--fps", "x", "is not a number"),
        ("--speed", "0", "playback speed"),
        ("--speed", "nan", "'nan' must be a finite number"),
    ],
)
def test_rates_are_refused_in_one_line(run_dir, tmp_path, suffix, option, value, fragment):
    """Before: a gif at --fps 0 was a ZeroDivisionError, at nan a ValueError traceback."""
    out = tmp_path / f"a{suffix}"
    bad_input(cli("animate", str(run_dir), "--out", str(out), option, value), fragment)
    assert not out.exists()


@pytest.mark.parametrize("fps", ["30", "60", "7"])
def test_gif_rates_it_cannot_store(run_dir, tmp_path, fps):
    bad_input(
        cli("animate", str(run_dir), "--out", str(tmp_path / "a.gif"), "--fps", fps), "divides 100"
    )


# ------------------------------------------------------------- recorded attributes

_META_CHANGES = {
    "metadata is a list": lambda m: [1, 2],
    "plant is text": lambda m: {**m, "plant": "full"},
    "plant kind is a list": lambda m: {**m, "plant": {"kind": [1]}},
    "scenario is a number": lambda m: {**m, "scenario": 3},
    "scenario name is a number": lambda m: {**m, "scenario": {"name": 5}},
    "parameters are text": lambda m: {**m, "parameters": "thesis"},
}
_ATTR_CHANGES = {
    "state names are a number": ("state_names", 5),
    "state names unknown": ("state_names", "foo bar"),
    "metadata is no JSON": ("metadata", "not json"),
    "events are a list": ("events", json.dumps([1])),
    "event time is text": (
        "events",
        json.dumps({"events": [{"time": "a", "kind": "fell"}], "summary": {}}),
    ),
    "event time is null": (
        "events",
        json.dumps({"events": [{"time": None, "kind": "fell"}], "summary": {}}),
    ),
    "event kind is a number": (
        "events",
        json.dumps({"events": [{"time": 1.0, "kind": 3}], "summary": {}}),
    ),
}


def _rewritten(run_dir, tmp_path, attrs):
    import xarray as xr

    with xr.open_dataset(run_dir / "data.nc", engine="h5netcdf") as ds:
        ds.load()
        ds.attrs.update(attrs(dict(ds.attrs)) if callable(attrs) else attrs)
        d = tmp_path / "bad"
        d.mkdir()
        ds.to_netcdf(d / "data.nc", engine="h5netcdf")
    return d


@pytest.mark.parametrize("change", sorted(_META_CHANGES))
def test_metadata_of_unexpected_types(run_dir, tmp_path, change):
    def attrs(a):
        return {"metadata": json.dumps(_META_CHANGES[change](json.loads(a["metadata"])))}

    d = _rewritten(run_dir, tmp_path, attrs)
    bad_input(cli("animate", str(d), "--out", str(tmp_path / "a.html")), "data.nc")
    assert not (tmp_path / "a.html").exists()


@pytest.mark.parametrize("change", sorted(_ATTR_CHANGES))
def test_attributes_of_unexpected_types(run_dir, tmp_path, change):
    """Before: a state_names of another type was an AttributeError traceback, and an event
    whose time was text was drawn as if the run had completed (exit 0)."""
    key, value = _ATTR_CHANGES[change]
    d = _rewritten(run_dir, tmp_path, {key: value})
    bad_input(cli("animate", str(d), "--out", str(tmp_path / "a.html")), "not a simulation result")


@pytest.mark.parametrize("make", ["empty", "text", "missing"])
def test_not_a_run(tmp_path, make):
    d = tmp_path / "r"
    if make != "missing":
        d.mkdir()
    if make == "text":
        (d / "data.nc").write_text("hello")
    bad_input(cli("animate", str(d), "--out", str(tmp_path / "a.html")), str(d))


# ------------------------------------------------------------- memory


def test_frames_are_sized_before_memory_is_touched(run_dir, tmp_path, monkeypatch):
    """24001 frames (2 s at 120 frames/s, 0.01 x real time) need 43.8 MB: refused under a
    1 MB budget by the memory rule of unicyclist.memory, before the poses are computed."""
    from unicyclist.animation import timeline as tlmod

    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(10**6))
    monkeypatch.setattr(tlmod, "poses", lambda *a, **k: pytest.fail("poses computed"))
    line = bad_input(
        cli(
            "animate",
            str(run_dir),
            "--out",
            str(tmp_path / "a.html"),
            "--fps",
            "120",
            "--speed",
            "0.01",
        ),
        "24001 frames",
        "more than the 977 KiB allowed",
        "lower --fps or raise --speed",
    )
    assert f"needs {tlmod.FRAME_BYTES * 24001 / 2**20:.3g} MiB" in line


def test_the_run_is_sized_before_it_is_read(run_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1000")
    bad_input(
        cli("animate", str(run_dir), "--out", str(tmp_path / "a.html")),
        "reading the run",
        "animate a shorter run",
    )


# ------------------------------------------------------------- outputs


@pytest.mark.parametrize("suffix", [".html", ".gif", ".mp4"])
def test_a_users_file_is_never_replaced_without_force(run_dir, tmp_path, suffix):
    f = tmp_path / f"mine{suffix}"
    f.write_bytes(b"my own file")
    bad_input(cli("animate", str(run_dir), "--out", str(f)), "did not write", "--force")
    assert f.read_bytes() == b"my own file"


def test_the_default_output_is_checked_too(run_dir, tmp_path):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    (d / "animation.html").write_text("<p>my page</p>")
    bad_input(cli("animate", str(d)), "the default output", "did not write")
    assert (d / "animation.html").read_text() == "<p>my page</p>"


@pytest.mark.parametrize("suffix", [".html", ".gif"])
def test_force_replaces_and_its_own_file_is_replaced(run_dir, tmp_path, suffix):
    f = tmp_path / f"a{suffix}"
    f.write_bytes(b"my own file")
    args = ("animate", str(run_dir), "--out", str(f), "--speed", "4")
    r = cli(*args, "--force")
    assert r.rc == 0, r.err
    first = f.read_bytes()
    assert b"made by unicyclist animate" in first
    r = cli(*args)  # its own file: no --force needed
    assert r.rc == 0, r.err
    if suffix == ".gif":
        from PIL import Image

        with Image.open(f) as im:
            assert im.n_frames == 13  # still a valid gif with the comment block
        assert f.read_bytes().endswith(b"made by unicyclist animate\x00;")


@pytest.mark.parametrize("kind", ["folder", "fifo"])
def test_out_that_is_no_file_is_refused(run_dir, tmp_path, kind):
    target = tmp_path / "a.html"
    target.mkdir() if kind == "folder" else fifo(target)
    bad_input(cli("animate", str(run_dir), "--out", str(target)))


def test_ctrl_c_exits_130_and_writes_nothing(run_dir, tmp_path, monkeypatch):
    from unicyclist.animation import timeline as tlmod

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(tlmod, "timeline", interrupt)
    interrupted(cli("animate", str(run_dir), "--out", str(tmp_path / "a.html")))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "fps, speed, advice, absent",
    [
        ("1", "0.01", "; raise --speed", "--fps"),
        ("120", "0.01", "lower --fps or raise --speed", ""),
    ],
)
def test_advice_never_names_an_option_at_its_bound(
    run_dir, tmp_path, monkeypatch, fps, speed, advice, absent
):
    """At --fps 1 (the least) the advice for fewer frames is --speed alone."""
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "200000")
    line = bad_input(
        cli(
            "animate",
            str(run_dir),
            "--out",
            str(tmp_path / "a.html"),
            "--fps",
            fps,
            "--speed",
            speed,
        ),
        advice,
    )
    if absent:
        assert absent not in line.split(";")[-1]


@pytest.mark.parametrize("what", ["params", "run"])
def test_a_fifo_for_an_input_is_refused(run_dir, tmp_path, what):
    from tests.clihostile import subcli

    p = fifo(tmp_path / ("p.toml" if what == "params" else "data.nc"))
    args = [str(run_dir), "--params", str(p)] if what == "params" else [str(p)]
    r = subcli("animate", *args, "--out", str(tmp_path / "a.html"), timeout=60)
    bad_input(r, "not a regular file" if what == "params" else "data.nc")
