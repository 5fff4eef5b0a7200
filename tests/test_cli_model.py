"""``unicyclist model`` given hostile input (issue 30): non-numbers and non-finite operating
points, broken parameter files, paths that never end, Ctrl-C. ``model`` writes no file.
"""

from __future__ import annotations

import json
import math

import pytest

from tests.clihostile import bad_input, cli, fifo, interrupted, subcli
from unicyclist.params import dumps, preset


@pytest.mark.parametrize(
    "option, name", [("--wheel-speed", "wheel speed"), ("--turntable-speed", "turntable speed")]
)
@pytest.mark.parametrize(
    "value, fragment",
    [
        ("nan", "= nan rad/s must be a finite number"),
        ("inf", "= inf rad/s must be a finite number"),
        ("-inf", "= -inf rad/s must be a finite number"),
        ("1e400", "= inf rad/s must be a finite number"),
        ("abc", "invalid float value: 'abc'"),
        ("", "invalid float value: ''"),
    ],
)
def test_operating_point_values(option, name, value, fragment):
    r = cli("model", f"{option}={value}")  # "=" keeps "-inf" a value
    bad_input(r, name if "invalid" not in fragment else option, fragment)


@pytest.mark.parametrize("model", ["Full", "A.14", ""])
def test_unknown_model(model):
    bad_input(cli("model", "--model", model), "--model", "invalid choice")


@pytest.mark.parametrize(
    "text, fragment",
    [
        (dumps(preset("thesis")).replace("g =", "gg ="), "did you mean 'g'?"),
        (dumps(preset("thesis")).replace("m_t = 24.0", "m_t = nan"), "must be a finite number"),
        (dumps(preset("thesis")).replace("m_t = 24.0", "m_t = [24]"), "is not a number"),
        (dumps(preset("thesis")) + "[motors]\nwheel_peak = 1\n", "[motors] lacks"),
        ("[parameters]\n", "missing parameters"),
    ],
)
def test_parameter_files(tmp_path, text, fragment):
    f = tmp_path / "robot.toml"
    f.write_text(text)
    bad_input(cli("model", "--params", str(f)), str(f), fragment)


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_parameter_path_that_never_ends(tmp_path, kind):
    path = str(fifo(tmp_path / "p.toml")) if kind == "fifo" else "/dev/zero"
    bad_input(subcli("model", "--params", path, timeout=60), "not a regular file")


def test_json_is_finite_and_plain():
    r = cli("model", "--json", "--wheel-speed", "3")
    assert r.rc == 0, r.err
    out = json.loads(r.out)
    assert out["wheel_speed"] == 3.0
    assert all(math.isfinite(v) for row in out["A"] for v in row)


def test_ctrl_c_exits_130(monkeypatch):
    import unicyclist.cli.model as m

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(m, "linear_matrices", interrupt)
    interrupted(cli("model"))


@pytest.mark.parametrize(
    "value, shown",
    [
        ("np.float64(7.0)", "7 s"),
        ("np.int64(3)", "3 s"),
        ("np.float32(0.25)", "0.25 s"),
        ("np.True_", "True s"),
    ],
)
def test_no_numpy_reprs_in_error_lines(capsys, value, shown):
    """Whatever layer raised it, the command line prints numbers plainly: a message built
    with ``{x!r}`` from a numpy scalar (``np.float64(7.0) s``) reads ``7 s``."""
    import numpy as np

    from unicyclist.cli.exits import guarded
    from unicyclist.errors import SimulationError

    v = eval(value, {"np": np})  # the scalar whose repr is `value`

    def fail():
        raise SimulationError(f"duration = {v!r} s must be shorter")

    assert repr(v) == value
    assert guarded(fail) == 2
    assert capsys.readouterr().err == f"unicyclist: error: duration = {shown} must be shorter\n"
