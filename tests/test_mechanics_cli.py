"""``unicyclist model``: the three models side by side at an operating point."""

from __future__ import annotations

import json

import numpy as np
import pytest

from unicyclist import linear
from unicyclist.cli import main
from unicyclist.params import preset, save


def _json(capsys, *argv):
    assert main(["model", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("model", ["full", "thesis", "linear"])
def test_json_keys_and_values(capsys, model):
    out = _json(capsys, "--model", model, "--wheel-speed", "2", "--turntable-speed", "3")
    assert list(out) == [
        "model",
        "wheel_speed",
        "turntable_speed",
        "states",
        "inputs",
        "A",
        "B",
        "eigenvalues",
    ]
    assert out["model"] == model
    assert out["wheel_speed"] == 2.0 and out["turntable_speed"] == 3.0
    assert out["states"] == ["Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "eta_dot"]
    assert out["inputs"] == ["Gamma_w", "Gamma_t", "F"]
    ref = linear.full(preset("thesis"), 2.0, 3.0)
    np.testing.assert_allclose(out["A"], np.asarray(ref.A), atol=1e-9)
    np.testing.assert_allclose(out["B"], np.asarray(ref.B), atol=1e-9)
    eig = np.array([complex(*z) for z in out["eigenvalues"]])
    assert len(eig) == 7
    expect = np.linalg.eigvals(np.asarray(ref.A))
    assert np.sort_complex(eig) == pytest.approx(np.sort_complex(expect), abs=1e-6)


def test_params_file(tmp_path, capsys):
    p = preset("thesis").replace(m_t=10.0, I2_W=0.03)
    path = tmp_path / "robot.toml"
    save(p, path)
    out = _json(capsys, "--params", str(path), "--wheel-speed", "4")
    np.testing.assert_allclose(out["A"], np.asarray(linear.full(p, 4.0).A), atol=1e-9)


def test_table(capsys):
    assert main(["model", "--wheel-speed", "2"]) == 0
    text = capsys.readouterr().out
    assert "fully nonlinear model" in text and "Omega_o = 2 rad/s" in text
    assert "-194.61" in text and "10.898" in text and "eigenvalues of A" in text
    assert "Gamma_w" in text


def test_bad_operating_point(capsys):
    assert main(["model", "--wheel-speed", "inf"]) == 2
    err = capsys.readouterr().err
    assert "wheel speed" in err and "finite" in err
