"""`unicyclist export firmware` under hostile input (issue 30): one line and exit 2 for an
option it cannot use, a folder it did not write refused, a harness that disagrees with
its test vectors named on standard error with exit 1."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from tests.clihostile import bad_input, cli


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--torque-limit", "inf", "5"], ["Gamma_w"]),
        (["--torque-limit", "nan", "5"], ["Gamma_w"]),
        (["--torque-limit", "10", "-1"], ["Gamma_t"]),
        (["--controller", "nope"], ["nope"]),
        (["--sample-period", "nan"], ["sample"]),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, fragments):
    bad_input(cli("export", "firmware", *args, "--out", str(tmp_path / "fw")), *fragments)


def test_a_folder_it_did_not_write_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine", encoding="utf-8")
    bad_input(cli("export", "firmware", "--out", str(tmp_path)), "notes.txt", "--force")
    assert (tmp_path / "notes.txt").read_text(encoding="utf-8") == "mine"


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_a_harness_that_disagrees_is_named(tmp_path, monkeypatch):
    import unicyclist.export.compiled as export_cli

    real = export_cli.run_harness

    def off_by_a_millinewton(exe, text):
        got = np.array(real(exe, text), dtype=float)
        got[:, 0] += 1e-3
        return got

    monkeypatch.setattr(export_cli, "run_harness", off_by_a_millinewton)
    res = cli("export", "firmware", "--controller", "fixed", "--out", str(tmp_path / "fw"))
    assert res.rc == 1, res.err
    (line,) = [x for x in res.err.splitlines() if x.startswith("MISMATCH")]
    assert "0.001 N m" in line and "do not flash" in line
