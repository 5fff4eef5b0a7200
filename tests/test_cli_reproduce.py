"""``unicyclist reproduce`` given hostile input (issue 30): an --out folder it did not write
or of another kind (refused unless --force), a file as --out, bad sections, Ctrl-C.

The report itself is not built here (its sections have their own tests): ``_build`` is
replaced by one that writes a single file, so that what is checked is the command's
handling of its output folder.
"""

from __future__ import annotations

import json

import pytest

from tests.clihostile import bad_input, cli, fifo, interrupted, subcli


class _Report:
    def counts(self):
        return {"match": 1, "misprint": 0, "read-off-plot": 0, "differs": 0}


@pytest.fixture
def quick_build(monkeypatch):
    import unicyclist.cli.reproduce as rp

    def build(stage, *a, **k):
        (stage / "index.html").write_text("<p>report</p>")
        return _Report()

    monkeypatch.setattr(rp, "_build", build)


def _marked(folder, kind):
    folder.mkdir()
    (folder / ".unicyclist-result").write_text(json.dumps({"kind": kind}))
    (folder / "index.html").write_text("<p>old</p>")
    return folder


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda d: (d.mkdir(), (d / "notes.txt").write_text("mine")), "notes.txt"),
        (lambda d: _marked(d, "simulation"), "a simulation result, not a report result"),
        (lambda d: _marked(d, "campaign"), "not a report result"),
    ],
)
def test_a_folder_it_did_not_write_needs_force(tmp_path, quick_build, make, fragment):
    d = tmp_path / "rep"
    make(d)
    before = sorted(p.name for p in d.iterdir())
    bad_input(cli("reproduce", "--out", str(d)), fragment, "--force")
    assert sorted(p.name for p in d.iterdir()) == before
    r = cli("reproduce", "--out", str(d), "--force")
    assert r.rc == 0, r.err
    assert (d / "index.html").read_text() == "<p>report</p>"


def test_its_own_report_is_replaced(tmp_path, quick_build):
    d = _marked(tmp_path / "rep", "report")
    r = cli("reproduce", "--out", str(d))
    assert r.rc == 0, r.err
    assert (d / "index.html").read_text() == "<p>report</p>"


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda p: p.write_text("x"), "exists and is not a folder"),
        (lambda p: fifo(p), "exists and is not a folder"),
    ],
)
def test_out_that_is_no_folder(tmp_path, quick_build, make, fragment):
    p = tmp_path / "rep"
    make(p)
    bad_input(cli("reproduce", "--out", str(p)), fragment)


@pytest.mark.parametrize(
    "value, fragment",
    [
        ("nope", "no report section 'nope'"),
        (",", "--sections is empty"),
        ("chapter3,x", "no report section 'x'"),
    ],
)
def test_bad_sections(tmp_path, value, fragment):
    bad_input(cli("reproduce", "--out", str(tmp_path / "r"), "--sections", value), fragment)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("option", ["--params", "--design"])
def test_input_paths_that_never_end(tmp_path, option):
    path = fifo(tmp_path / "x.toml")
    r = subcli("reproduce", "--out", str(tmp_path / "r"), option, str(path), timeout=60)
    bad_input(r, "not a regular file")


def test_ctrl_c_exits_130_and_keeps_the_old_report(tmp_path, monkeypatch):
    import unicyclist.cli.reproduce as rp

    def interrupt(stage, *a, **k):
        (stage / "index.html").write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(rp, "_build", interrupt)
    d = _marked(tmp_path / "rep", "report")
    interrupted(cli("reproduce", "--out", str(d)))
    assert (d / "index.html").read_text() == "<p>old</p>"
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith("-lock")) == ["rep"]


@pytest.mark.parametrize("option", ["--params", "--design"])
def test_a_folder_holding_an_input_is_never_replaced(tmp_path, quick_build, option):
    """``--out .`` beside the robot's file would swap the folder, the input with it."""
    d = tmp_path / "work"
    d.mkdir()
    from unicyclist.params import dumps, preset

    f = d / "in.toml"
    text = dumps(preset("thesis")) if option == "--params" else "sample_period = 0.01\n"
    f.write_text(text)
    bad_input(
        cli("reproduce", "--out", str(d), option, str(f), "--force"),
        f"would replace the {option} file",
    )
    assert f.read_text() == text
