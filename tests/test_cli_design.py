"""``unicyclist design`` given hostile input (issue 30): options of another mode, outputs
that are not its own, tiny sample periods, broken design and parameter files, Ctrl-C.

Every refusal is one line on standard error with exit status 2, before any work; the
files a user owns are never replaced without ``--force``.
"""

from __future__ import annotations

import pytest

from tests.clihostile import bad_input, cli, fifo, interrupted, subcli
from unicyclist.params import dumps, preset

AUTO_SIGNATURE = "# robust riding controller designed by `unicyclist design --auto`"


@pytest.fixture(scope="module")
def design_text():
    """The thesis robot's design file text (what ``design --auto`` writes)."""
    from unicyclist.design.auto import auto_design, dumps_design
    from unicyclist.params import motor_preset
    from unicyclist.sim.actuators import ACTUATOR_PRESETS

    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    d = auto_design(preset("thesis"), motor_preset("thesis"), time_constants=tc)
    return d, dumps_design(d)


@pytest.fixture
def quick_auto(monkeypatch, design_text):
    """``design --auto`` answering at once with the thesis robot's design."""
    import unicyclist.cli.design_auto as da

    monkeypatch.setattr(da, "auto_design", lambda *a, **k: design_text[0])
    return design_text[1]


# ------------------------------------------------------------- options of another mode


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--out", "{tmp}/x.toml"], "--out"),
        (["--sample-period", "0.02"], "--sample-period"),
        (["--sample-period", "auto"], "--sample-period"),
        (["--force"], "--force"),
        (["--json", "--out", "{tmp}/x.toml"], "--out"),
    ],
)
def test_auto_options_without_auto_are_refused(tmp_path, args, flag):
    """Before: the thesis design was printed and nothing was written (exit 0)."""
    argv = [a.format(tmp=tmp_path) for a in args]
    line = bad_input(cli("design", *argv), flag, "--auto")
    assert "add --auto" in line
    assert not (tmp_path / "x.toml").exists()


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--wheel-speed", "3"], "--wheel-speed"),
        (["--actuators", "thesis"], "--actuators"),
        (["--actuators", "ideal"], "--actuators"),
        (["--design", "d.toml"], "--design"),
    ],
)
def test_other_options_with_auto_are_refused(args, flag):
    bad_input(cli("design", "--auto", *args), flag, "does not apply to 'design --auto'")


@pytest.mark.parametrize("flag, value", [("--wheel-speed", "3"), ("--actuators", "thesis")])
def test_options_a_robust_design_file_ignores_are_refused(tmp_path, design_text, flag, value):
    f = tmp_path / "d.toml"
    f.write_text(design_text[1])
    bad_input(cli("design", "--design", str(f), flag, value), flag, "stored in it")


# ------------------------------------------------------------- sample period


@pytest.mark.parametrize(
    "value, fragment",
    [
        ("1e-4", "give at least 0.000615 s"),
        ("1e-9", "pitch instability is 8.13 rad/s"),
        ("nan", "expected a positive number"),
        ("inf", "expected a positive number"),
        ("-0.01", "expected a positive number"),
        ("0", "expected a positive number"),
        ("fast", "expected seconds or 'auto'"),
    ],
)
def test_sample_period_bounded(value, fragment):
    """A design at 1e-4 s ran for minutes with no word; now refused at once below
    0.005 / (pitch instability) (thesis robot: 8.13 rad/s, floor 0.615 ms)."""
    bad_input(cli("design", "--auto", "--sample-period", value), "--sample-period", fragment)


def test_sample_period_floor_follows_the_robot(capsys):
    """The floor is relative to the robot's own pitch instability: 0.4 ms is below the
    thesis robot's floor (8.13 rad/s: 0.615 ms) and above the hobby robot's (14.2 rad/s:
    0.353 ms); a period under 2 ms says on standard error what it will cost."""
    from unicyclist.cli.design_auto import MIN_PITCH_STEP, _sample_period, pitch_instability
    from unicyclist.design.auto import AutoChoices
    from unicyclist.errors import DesignError

    thesis, hobby = preset("thesis"), preset("hobby")
    assert pitch_instability(thesis) == pytest.approx(8.127, abs=1e-3)
    assert MIN_PITCH_STEP / pitch_instability(hobby) == pytest.approx(3.53e-4, rel=1e-2)
    with pytest.raises(DesignError, match="give at least 0.000615 s"):
        _sample_period("4e-4", AutoChoices(), thesis)
    assert _sample_period("4e-4", AutoChoices(), hobby).sample_period == 4e-4
    assert (
        "step through 25 times as many samples as at the default 0.01 s" in capsys.readouterr().err
    )
    _sample_period("0.002", AutoChoices(), thesis)
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------- outputs


def test_out_into_a_missing_folder_is_made(tmp_path, quick_auto):
    """Before: a FileNotFoundError traceback from mkstemp."""
    out = tmp_path / "new" / "deep" / "d.toml"
    r = cli("design", "--auto", "--out", str(out))
    assert r.rc == 0, r.err
    assert out.read_text() == quick_auto


@pytest.mark.parametrize("name", ["mine.toml", "notes.toml"])
def test_a_users_file_is_never_replaced_without_force(tmp_path, quick_auto, name):
    f = tmp_path / name
    f.write_text("my = 'own file'\n")
    bad_input(cli("design", "--auto", "--out", str(f)), name, "did not write", "--force")
    assert f.read_text() == "my = 'own file'\n"
    r = cli("design", "--auto", "--out", str(f), "--force")
    assert r.rc == 0, r.err
    assert f.read_text().startswith(AUTO_SIGNATURE)


def test_its_own_design_file_is_replaced(tmp_path, quick_auto):
    f = tmp_path / "d.toml"
    f.write_text(AUTO_SIGNATURE + "\n# an older design\n")
    r = cli("design", "--auto", "--out", str(f))
    assert r.rc == 0, r.err
    assert f.read_text() == quick_auto


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda p: p.mkdir(), "is a folder"),
        (lambda p: fifo(p), "not a regular file"),
    ],
)
def test_out_that_is_no_file_is_refused(tmp_path, quick_auto, make, fragment):
    target = tmp_path / "d.toml"
    make(target)
    bad_input(cli("design", "--auto", "--out", str(target)), fragment)


@pytest.mark.parametrize("name", ["d.txt", "d", ""])
def test_out_name_is_checked_first(tmp_path, name):
    bad_input(cli("design", "--auto", "--out", str(tmp_path / name) if name else ""), "--out")


def test_ctrl_c_exits_130_and_keeps_the_old_file(tmp_path, monkeypatch):
    import unicyclist.cli.design_auto as da

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(da, "auto_design", interrupt)
    f = tmp_path / "d.toml"
    f.write_text(AUTO_SIGNATURE + "\n# the old design\n")
    interrupted(cli("design", "--auto", "--out", str(f)))
    assert f.read_text() == AUTO_SIGNATURE + "\n# the old design\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]


# ------------------------------------------------------------- design and parameter files

DESIGN_FILES = [
    ('sample_period = "0.01"\n', "sample_period = '0.01' is not a number"),
    ("sample_period = nan\n", "sample_period = nan must be finite"),
    ("sample_period = inf\n", "sample_period = inf must be finite"),
    ("sample_period = 1e-9\n", "is below 1e-06 s"),
    ("sample_perod = 0.01\n", "did you mean 'sample_period'?"),
    ("longitudinal = 3\n", "[longitudinal] must be a table"),
    ("[longitudinal]\nRR = 1\n", "did you mean 'R'?"),
    ("[longitudinal]\nR = inf\n", "longitudinal.R = inf must be finite"),
    ("[longitudinal]\nQ = [[1, nan], [nan, 1]]\n", "must be finite"),
    ("[longitudinal]\nQ = 'a'\n", "is not a numeric matrix"),
    ("[longitudinal]\nlag_numerator = [1, 'a']\n", "lag_numerator = 'a' is not a number"),
    ("[lateral]\nwheel_speed = true\n", "wheel_speed = True is not a number"),
    ("[laterl]\nwheel_speed = 2\n", "did you mean 'lateral'?"),
    ("x = \n", "not a valid TOML file"),
]


@pytest.mark.parametrize("text, fragment", DESIGN_FILES)
def test_every_key_of_a_design_file_is_checked(tmp_path, text, fragment):
    f = tmp_path / "d.toml"
    f.write_text(text)
    bad_input(cli("design", "--design", str(f)), str(f), fragment)


_BASE = dumps(preset("thesis"))
_MOTORS = (
    "[motors]\nwheel_continuous = 1\nwheel_peak = {wp}\nturntable_continuous = 1\n"
    "turntable_peak = 2\n"
)

PARAMETER_FILES = [
    (_BASE.replace("m_w =", "m_ww ="), "did you mean 'm_w'?"),
    (_BASE.replace("m_w = 2.1", "m_w = '2.1'"), "parameter 'm_w' = '2.1' is not a number"),
    (_BASE.replace("m_w = 2.1", "m_w = nan"), "must be a finite number"),
    (_BASE.replace("m_w = 2.1", "m_w = inf"), "must be a finite number"),
    (_BASE.replace("[parameters]", "[paramters]"), "did you mean [parameters]?"),
    (_BASE + "[friction]\nkinematc = 1.0\nstiction = 2.0\n", "did you mean 'kinematic'?"),
    (_BASE + "[friction]\nkinematic = inf\nstiction = inf\n", "must be a number >= 0"),
    (_BASE + _MOTORS.format(wp="inf"), "'wheel_peak' = inf must be finite"),
    (_BASE + _MOTORS.format(wp="nan"), "'wheel_peak' = nan is not a number"),
    (_BASE + _MOTORS.format(wp="'2'"), "'wheel_peak' = '2' is not a number"),
    (
        _BASE + _MOTORS.format(wp="2").replace("wheel_continuous", "wheel_continous"),
        "did you mean 'wheel_continuous'?",
    ),
    ("parameters = 3\n", "expected a table of parameters, got int"),
]


@pytest.mark.parametrize("text, fragment", PARAMETER_FILES)
@pytest.mark.parametrize("mode", [(), ("--auto",)])
def test_every_key_of_a_parameter_file_is_checked(tmp_path, text, fragment, mode):
    f = tmp_path / "robot.toml"
    f.write_text(text)
    bad_input(cli("design", *mode, "--params", str(f)), fragment)


def test_inf_is_no_top_speed_where_documented():
    """``wheel_speed_max = inf`` is documented to mean no top speed (MotorLimits)."""
    from unicyclist.params import loads_motor_limits

    m = loads_motor_limits(_MOTORS.format(wp=2) + "wheel_speed_max = inf\n")
    assert m is not None and m.wheel_speed_max == float("inf")
    assert "wheel_speed_max" not in m.to_dict()


@pytest.mark.parametrize("option", ["--design", "--params"])
@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_a_path_that_never_ends_is_refused(tmp_path, option, kind):
    """Before: a FIFO nobody writes blocked forever; /dev/zero read until memory ran out."""
    path = {
        "fifo": lambda: str(fifo(tmp_path / "x.toml")),
        "device": lambda: "/dev/zero",
        "folder": lambda: str(tmp_path),
    }[kind]()
    r = subcli("design", option, path, timeout=60)
    bad_input(r, "not a regular file" if kind != "folder" else "is a folder")


def test_a_huge_file_is_refused_after_a_bounded_read(tmp_path):
    from unicyclist.errors import DesignError
    from unicyclist.params import read_input_text

    f = tmp_path / "big.toml"
    f.write_bytes(b"# " + b"x" * 2000 + b"\n")
    with pytest.raises(DesignError, match="longer than 1,000 bytes"):
        read_input_text(f, "design file", error=DesignError, limit=1000)
    assert read_input_text(f, limit=4000).startswith("# x")


def test_an_input_is_never_the_output_even_with_force(tmp_path, quick_auto):
    f = tmp_path / "robot.toml"
    f.write_text(_BASE)
    for extra in ((), ("--force",)):
        bad_input(
            cli("design", "--auto", "--params", str(f), "--out", str(f), *extra),
            "would replace the --params file",
        )
    assert f.read_text() == _BASE
