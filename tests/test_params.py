"""Parameters: the preset, TOML round trip and every kind of bad input."""

from __future__ import annotations

import math

import pytest
from hypothesis import given

from unicyclist import ParameterError, Parameters, load, preset, save
from unicyclist.cli import main
from unicyclist.params import FIELD_NAMES, dumps, loads

from .strategies import robots


def test_thesis_preset_is_appendix_3(thesis):
    # thesis appendix 3
    assert thesis.m_w == 2.1 and thesis.r_w == 0.2 and thesis.I2_W == 0.04
    assert thesis.m_f == 23.2 and thesis.r_f == 0.45 and thesis.I3_F == 0.36
    assert thesis.m_t == 24.0 and thesis.l_t == 0.8 and thesis.I3_T == 0.6
    assert thesis.f_psi == 0.0245 and thesis.n_w == 12 and thesis.n_t == 36
    assert thesis.g == 9.81


def test_unknown_preset():
    with pytest.raises(ParameterError, match="unknown preset 'stanford'.*thesis"):
        preset("stanford")


def test_round_trip(tmp_path, thesis):
    path = tmp_path / "robot.toml"
    save(thesis, path)
    assert load(path) == thesis


@given(robots())
def test_round_trip_random(p):
    assert loads(dumps(p)) == p


def test_top_level_keys_accepted(thesis):
    text = "\n".join(f"{k} = {getattr(thesis, k)!r}" for k in FIELD_NAMES)
    assert loads(text) == thesis


def _text(p: Parameters, **override: object) -> str:
    d: dict[str, object] = dict(p.to_dict())
    d.update(override)
    lines = ["[parameters]"]
    for k, v in d.items():
        if v is None:
            continue
        lines.append(f"{k} = {v!r}" if not isinstance(v, str) else f"{k} = {v}")
    return "\n".join(lines)


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ({"m_w": None}, "missing parameter 'm_w'"),
        ({"mw": 2.0}, "unknown parameter 'mw' \\(did you mean 'm_w'\\?\\)"),
        ({"I1_w": 0.02}, "unknown parameter 'I1_w' \\(did you mean 'I1_W'\\?\\)"),
        ({"m_f": '"heavy"'}, "'m_f' = 'heavy' is not a number"),
        ({"m_f": "true"}, "'m_f' = True is not a number"),
        ({"r_w": "nan"}, "'r_w' = nan must be a finite number"),
        ({"g": "inf"}, "'g' = inf must be a finite number"),
        ({"m_t": 0.0}, "'m_t' = 0.0 must be positive"),
        ({"m_w": -1.0}, "'m_w' = -1.0 must be positive"),
        ({"l_t": -0.8}, "'l_t' = -0.8 must be positive"),
        ({"I2_F": 0.0}, "'I2_F' = 0.0 must be positive"),
        ({"n_t": 0.0}, "'n_t' = 0.0 must be positive"),
        ({"f_psi": -0.01}, "'f_psi' = -0.01 must be zero or positive"),
        ({"I3_T": 0.7}, "turntable inertias violate the triangle inequality"),
        ({"I1_F": 0.1}, "frame inertias violate the triangle inequality"),
    ],
)
def test_bad_parameters(thesis, tmp_path, capsys, override, pattern):
    text = _text(thesis, **override)
    with pytest.raises(ParameterError, match=pattern):
        loads(text)
    # the same through the command line: one line, exit status 2, no traceback
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["design", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("unicyclist: error:")


def test_not_toml(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text("this is = = not toml [")
    with pytest.raises(ParameterError, match="not a valid TOML file"):
        load(path)
    assert main(["design", "--params", str(path)]) == 2
    assert "not a valid TOML file" in capsys.readouterr().err


def test_binary_file(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(ParameterError, match="not a valid TOML file"):
        load(path)


def test_missing_file(tmp_path, capsys):
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load(tmp_path / "nope.toml")
    assert main(["design", "--params", str(tmp_path / "nope.toml")]) == 2


def test_direct_construction_is_validated(thesis):
    with pytest.raises(ParameterError, match="'r_f' = -0.1 must be positive"):
        thesis.replace(r_f=-0.1)
    with pytest.raises(ParameterError, match="unknown parameter 'rf'"):
        thesis.replace(rf=0.1)
    with pytest.raises(ParameterError, match="finite"):
        thesis.replace(m_w=math.nan)


def test_triangle_equality_is_allowed(thesis):
    # a thin flat plate: I3 = I1 + I2 exactly is a real body
    p = thesis.replace(I1_T=0.3, I2_T=0.3, I3_T=0.6)
    assert p.I3_T == 0.6


def test_numpy_scalars_become_plain_floats(thesis, tmp_path):
    # a robot built from numpy arrays must still save as valid TOML
    import numpy as np

    p = Parameters(**{k: np.float64(v) for k, v in thesis.to_dict().items()})
    assert all(type(v) is float for v in p.to_dict().values())
    save(p, tmp_path / "robot.toml")
    assert "np." not in (tmp_path / "robot.toml").read_text()
    assert load(tmp_path / "robot.toml") == thesis
