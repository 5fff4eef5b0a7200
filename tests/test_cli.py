"""The command line: design output shape, errors, reproduce."""

from __future__ import annotations

import json

import pytest

from unicyclist.cli import main


def _is_pairs(x):
    return isinstance(x, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(v, float) for v in p) for p in x
    )


def test_design_json_shape(capsys):
    assert main(["design", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lon, lat = out["longitudinal"], out["lateral"]
    assert len(lon["A"]) == 3 and len(lon["A"][0]) == 3 and len(lon["B"]) == 3
    for k in ("open_loop_eigenvalues",):
        assert _is_pairs(lon[k]) and _is_pairs(lat[k])
    for d in (lon, lat):
        assert _is_pairs(d["lqr"]["poles"]) and _is_pairs(d["kalman"]["poles"])
        assert isinstance(d["lqr"]["gain"], list) and isinstance(d["kalman"]["gain"][0], list)
    assert _is_pairs(lon["outer_loop"]["closed_loop_poles"]) and lon["outer_loop"]["gain"] == -0.17
    assert lat["wheel_speed"] == 2.0 and len(lat["A"]) == 4
    assert _is_pairs(lat["heading_loop"]["closed_loop_poles"])
    assert lat["heading_loop"]["gain"] == -0.06


def test_design_wheel_speed_and_table(capsys):
    assert main(["design", "--wheel-speed", "4"]) == 0
    out = capsys.readouterr().out
    assert "Omega_o = 4 rad/s" in out and "STABLE" in out


def test_design_unstable_is_said_prominently(tmp_path, capsys):
    f = tmp_path / "d.toml"
    f.write_text("[lateral]\nheading_gain = 0.06\n")
    assert main(["design", "--design", str(f)]) == 1
    cap = capsys.readouterr()
    assert "UNSTABLE" in cap.out and "UNSTABLE" in cap.err


@pytest.mark.parametrize(
    "argv",
    [
        ["design", "--wheel-speed", "abc"],
        ["design", "--wheel-speed", "nan"],
        ["design", "--design", "/nonexistent.toml"],
        ["nosuchcommand"],
    ],
)
def test_errors_are_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "Traceback" not in err
