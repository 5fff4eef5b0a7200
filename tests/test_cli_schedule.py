"""``unicyclist schedule`` given hostile input (issue 30): numbers of the wrong kind, an
--out file it did not write, folders and FIFOs as --out, missing folders, Ctrl-C.
"""

from __future__ import annotations

import json
import tomllib

import pytest

from tests.clihostile import bad_input, cli, fifo, interrupted

QUICK = ("--range", "1", "10", "--points", "6")


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--points", "1e3"], "'1e3' is not an integer"),
        (["--points", "abc"], "'abc' is not an integer"),
        (["--points", "9" * 40], "is not an integer"),
        (["--points", "3"], "integer >= 4"),
        (["--points", "2001"], "<= 2000"),
        (["--range", "nan", "10"], "'nan' must be a finite number"),
        (["--range", "1", "inf"], "'inf' must be a finite number"),
        (["--eval", "nan"], "'nan' must be a finite number"),
        (["--tolerance", "0"], "must be a positive number"),
        (["--tolerance", "nan"], "must be a finite number"),
        (["--eval", "2", "--force"], "--force applies to writing"),
        (["--out", "t.csv"], "must end in .toml or .json"),
        (["--out", ""], "--out is empty"),
    ],
)
def test_bad_numbers_and_names(args, fragment):
    bad_input(cli("schedule", *args), fragment)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_users_file_is_never_replaced_without_force(tmp_path, suffix):
    f = tmp_path / f"mine{suffix}"
    f.write_text("my own table\n")
    bad_input(cli("schedule", *QUICK, "--out", str(f)), "did not write", "--force")
    assert f.read_text() == "my own table\n"
    r = cli("schedule", *QUICK, "--out", str(f), "--force")
    assert r.rc == 0, r.err
    text = f.read_text()
    data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    assert data["schedule"]["domain"] == [1.0, 10.0]


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_its_own_file_is_replaced_and_missing_folders_made(tmp_path, suffix):
    f = tmp_path / "new" / "deep" / f"s{suffix}"
    for _ in range(2):  # the second run replaces the first one's file without --force
        r = cli("schedule", *QUICK, "--out", str(f))
        assert r.rc == 0, r.err
    assert "written by `unicyclist schedule`" in f.read_text()


@pytest.mark.parametrize(
    "kind, fragment", [("folder", "is a folder"), ("fifo", "not a regular file")]
)
def test_out_that_is_no_file(tmp_path, kind, fragment):
    target = tmp_path / "s.toml"
    target.mkdir() if kind == "folder" else fifo(target)
    bad_input(cli("schedule", *QUICK, "--out", str(target)), fragment)


def test_a_design_file_sample_period_below_the_floor(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text("sample_period = 1e-9\n")
    bad_input(cli("schedule", "--design", str(f), "--eval", "2"), "is below 1e-06 s")


def test_ctrl_c_exits_130_and_keeps_the_old_file(tmp_path, monkeypatch):
    import unicyclist.design.schedule as S

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    f = tmp_path / "s.toml"
    assert cli("schedule", *QUICK, "--out", str(f)).rc == 0
    before = f.read_bytes()
    monkeypatch.setattr(S, "build_schedule", interrupt)
    interrupted(cli("schedule", *QUICK, "--out", str(f)))
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith("-lock")) == ["s.toml"]


@pytest.fixture(scope="module")
def robust_file(tmp_path_factory):
    """A design file of ``design --auto`` (the thesis robot's)."""
    from unicyclist.design.auto import auto_design, dumps_design
    from unicyclist.params import motor_preset, preset

    f = tmp_path_factory.mktemp("robust") / "design.toml"
    f.write_text(dumps_design(auto_design(preset("thesis"), motor_preset("thesis"))))
    return f


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--range", "1", "10"], "--range"),
        (["--points", "10"], "--points"),
        (["--form", "predictor"], "--form"),
        (["--form", "filter"], "--form"),
        (["--clamp"], "--clamp"),
        (["--tolerance", "0.1"], "--tolerance"),
    ],
)
def test_options_a_robust_design_file_ignores_are_refused(robust_file, args, flag):
    """Before: the robust schedule was printed or written as if they had been honoured."""
    bad_input(
        cli("schedule", "--design", str(robust_file), *args, "--eval", "3"),
        flag,
        "robust design file",
    )
    r = cli("schedule", "--design", str(robust_file), "--eval", "3")
    assert r.rc == 0, r.err


@pytest.mark.parametrize("option", ["--params", "--design"])
def test_an_input_is_never_the_output_even_with_force(tmp_path, option):
    from unicyclist.params import dumps, preset

    f = tmp_path / "in.toml"
    f.write_text(dumps(preset("thesis")) if option == "--params" else "sample_period = 0.01\n")
    before = f.read_text()
    bad_input(
        cli("schedule", *QUICK, option, str(f), "--out", str(f), "--force"),
        f"would replace the {option} file",
    )
    assert f.read_text() == before
