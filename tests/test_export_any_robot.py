"""The firmware export for robots other than the thesis's.

A robot whose motors have no top speed (the ``hobby`` preset) folds the robust
controller's torque-speed line away at translation; the C must still compile under
``-Wall -Wextra -Werror`` (a parameter read only in a folded branch is marked unused).
"""

from __future__ import annotations

import shutil

import pytest

from unicyclist.cli import main
from unicyclist.design import auto
from unicyclist.params import preset

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")


def test_hobby_robot_design_exports_and_passes_its_check(tmp_path, capsys):
    d = auto.auto_design(preset("hobby"), margins=False)
    design = tmp_path / "design.toml"
    design.write_text(auto.dumps_design(d), encoding="utf-8")
    out = tmp_path / "fw"
    assert main(["export", "firmware", "--design", str(design), "--out", str(out)]) == 0
    source = (out / "unicyclist_controller.c").read_text(encoding="utf-8")
    assert "(void)w;" in source  # the folded speed line's shaft speed
    assert "compiling the firmware failed" not in capsys.readouterr().err
