"""Every validation rule of the parameters, in every ordering and on every body, and the
derived values (total mass, motor limits) against hand-computed numbers."""

from __future__ import annotations

import math

import pytest

from unicyclist import ParameterError, Parameters, preset
from unicyclist.errors import ParameterTypeError
from unicyclist.params import (
    FIELD_NAMES,
    MotorLimits,
    default_motor_limits,
    dumps,
    friction_table,
    load_friction,
    loads,
    loads_motor_limits,
    motor_limits,
    motor_preset,
)

BODIES = {"wheel": "W", "frame": "F", "turntable": "T"}
POSITIVE = [k for k in FIELD_NAMES if k != "f_psi"]


def _inertias(p: Parameters, s: str, i1: float, i2: float, i3: float) -> Parameters:
    return p.replace(**{f"I1_{s}": i1, f"I2_{s}": i2, f"I3_{s}": i3})


# ------------------------------------------------------------- the triangle inequality


@pytest.mark.parametrize("body", sorted(BODIES))
@pytest.mark.parametrize("big", [0, 1, 2])
def test_triangle_inequality_every_ordering_every_body(thesis, body, big):
    """A principal moment larger than the sum of the other two is no rigid body (the
    perpendicular-axis theorem bounds each moment by the sum of the others)."""
    s = BODIES[body]
    moments = [1.0, 1.0, 1.0]
    moments[big] = 2.5  # 2.5 > 1 + 1
    with pytest.raises(ParameterError, match=rf"{body} inertias violate the triangle") as e:
        _inertias(thesis, s, *moments)
    assert f"I{big + 1}_{s} = 2.5" in str(e.value)
    assert "= 2 <" in str(e.value)  # the sum of the other two, 1 + 1


@pytest.mark.parametrize("body", sorted(BODIES))
@pytest.mark.parametrize("big", [0, 1, 2])
def test_triangle_inequality_just_violated_and_just_met(thesis, body, big):
    s = BODIES[body]
    # violated by one part in a billion: rejected
    moments = [0.5, 0.5, 0.5]
    moments[big] = 1.0 * (1.0 + 1e-9)
    with pytest.raises(ParameterError, match="triangle"):
        _inertias(thesis, s, *moments)
    # a flat lamina, the largest moment just one rounding above the sum: accepted
    moments = [0.1, 0.2, 0.3]
    rest = [moments[i] for i in range(3) if i != big]
    moments[big] = math.nextafter(rest[0] + rest[1], math.inf)
    q = _inertias(thesis, s, *moments)
    assert getattr(q, f"I{big + 1}_{s}") == moments[big]
    # the sum exactly at the rounding allowance (c (1 - 1e-12)): accepted
    c = 0.7
    t = c * (1.0 - 1e-12)
    moments = [t / 2, t / 2, t / 2]
    moments[big] = c
    _inertias(thesis, s, *moments)


def test_triangle_equal_moments_and_disc(thesis):
    for s in BODIES.values():
        _inertias(thesis, s, 1.0, 1.0, 1.0)  # a sphere
        _inertias(thesis, s, 1.0, 2.0, 1.0)  # a thin disc spinning about axis 2
        _inertias(thesis, s, 1.0, 1.0, 2.0)  # a thin disc spinning about axis 3


# ------------------------------------------------------------- positivity and finiteness


@pytest.mark.parametrize("key", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0, -1e-300])
def test_every_positive_quantity_rejects_zero_and_negative(thesis, key, value):
    with pytest.raises(ParameterError, match=rf"'{key}' = .* must be positive"):
        thesis.replace(**{key: value})


@pytest.mark.parametrize("key", POSITIVE)
def test_every_positive_quantity_accepts_a_small_positive_value(thesis, key):
    scale = 1e-3 if key.startswith("I") else 1e-6
    if key.startswith("I"):
        s = key[-1]
        q = _inertias(thesis, s, scale, scale, scale)
    else:
        q = thesis.replace(**{key: scale})
    assert getattr(q, key) == scale


def test_viscous_friction_zero_allowed_negative_rejected(thesis):
    assert thesis.replace(f_psi=0.0).f_psi == 0.0
    with pytest.raises(ParameterError, match=r"'f_psi' = -1e-09 must be zero or positive"):
        thesis.replace(f_psi=-1e-9)


@pytest.mark.parametrize("key", FIELD_NAMES)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_every_quantity_must_be_finite(thesis, key, value):
    with pytest.raises(ParameterError, match=rf"'{key}' = .* must be a finite number"):
        thesis.replace(**{key: value})


@pytest.mark.parametrize("key", FIELD_NAMES)
@pytest.mark.parametrize("value", [True, "1.0", None])
def test_every_quantity_must_be_a_number(thesis, key, value):
    with pytest.raises(ParameterTypeError, match=rf"'{key}' = .* is not a number"):
        thesis.replace(**{key: value})


def test_integers_are_accepted_and_stored_as_floats(thesis):
    d = thesis.to_dict()
    d.update(n_w=12, n_t=36, m_t=24)
    p = Parameters(**d)
    assert type(p.n_w) is float and type(p.m_t) is float and p == thesis


def test_aggregates(thesis):
    assert thesis.total_mass == pytest.approx(2.1 + 23.2 + 24.0, rel=1e-15)
    assert thesis.yaw_inertia_wheel_frame == pytest.approx(0.02 + 0.36, rel=1e-15)
    q = thesis.replace(m_w=1.0, m_f=2.0, m_t=4.0, I3_W=0.05, I3_F=0.5)
    assert q.total_mass == 7.0 and q.yaw_inertia_wheel_frame == pytest.approx(0.55)


def test_hobby_preset_values():
    h = preset("hobby")
    assert (h.m_w, h.r_w, h.I1_W, h.I2_W, h.I3_W) == (0.15, 0.03, 3.4e-5, 6.75e-5, 3.4e-5)
    assert (h.m_f, h.r_f, h.I1_F, h.I2_F, h.I3_F) == (1.35, 0.08, 4.8e-3, 5.6e-3, 1.4e-3)
    assert (h.m_t, h.l_t, h.I1_T, h.I2_T, h.I3_T) == (1.0, 0.15, 1.7e-3, 1.7e-3, 3.2e-3)
    assert (h.f_psi, h.n_w, h.n_t, h.g) == (1.9e-4, 30.0, 20.0, 9.81)


def test_thesis_preset_every_field(thesis):
    # thesis appendix 3, every quantity
    assert thesis.to_dict() == {
        "m_w": 2.1,
        "r_w": 0.2,
        "I1_W": 0.02,
        "I2_W": 0.04,
        "I3_W": 0.02,
        "m_f": 23.2,
        "r_f": 0.45,
        "I1_F": 1.35,
        "I2_F": 1.51,
        "I3_F": 0.36,
        "m_t": 24.0,
        "l_t": 0.8,
        "I1_T": 0.3,
        "I2_T": 0.3,
        "I3_T": 0.6,
        "f_psi": 0.0245,
        "n_w": 12.0,
        "n_t": 36.0,
        "g": 9.81,
    }


# ------------------------------------------------------------- mappings and names


def test_replace_unknown_name_suggests(thesis):
    with pytest.raises(ParameterError, match=r"unknown parameter 'I2_w' \(did you mean 'I2_W'\?\)"):
        thesis.replace(I2_w=1.0)
    with pytest.raises(ParameterError, match=r"unknown parameter 'mass_wheel_x'$"):
        thesis.replace(mass_wheel_x=1.0)
    with pytest.raises(ParameterError, match=r"'gg' \(did you mean 'g'\?\)"):
        thesis.replace(gg=1.0)


def test_from_dict_errors(thesis):
    d = thesis.to_dict()
    with pytest.raises(ParameterError, match=r"^src: expected a table of parameters, got list"):
        Parameters.from_dict([1.0], source="src")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"^src: unknown parameter 'r_ww'"):
        Parameters.from_dict({**d, "r_ww": 1.0}, source="src")
    one = dict(d)
    del one["g"]
    with pytest.raises(ParameterError, match=r"^src: missing parameter 'g'$"):
        Parameters.from_dict(one, source="src")
    del one["m_w"]
    with pytest.raises(ParameterError, match=r"^src: missing parameters 'm_w', 'g'$"):
        Parameters.from_dict(one, source="src")
    with pytest.raises(ParameterError, match=r"^src: parameter 'g' = True is not a number"):
        Parameters.from_dict({**d, "g": True}, source="src")
    with pytest.raises(ParameterError, match=r"^src: parameter 'g' = '9.81' is not a number"):
        Parameters.from_dict({**d, "g": "9.81"}, source="src")
    with pytest.raises(ParameterError, match=r"^src: parameter 'g' = 1000.* digits.*too large"):
        Parameters.from_dict({**d, "g": 10**400}, source="src")
    with pytest.raises(ParameterError, match=r"^src: parameter 'g' = 0.0 must be positive"):
        Parameters.from_dict({**d, "g": 0.0}, source="src")
    p = Parameters.from_dict({**d, "n_w": 7}, source="src")
    assert p.n_w == 7.0 and type(p.n_w) is float


# ------------------------------------------------------------- TOML tables


def test_loads_forms_and_tables(thesis):
    body = dumps(thesis)
    assert body.startswith("[parameters]\n") and body.endswith("\n") and not body.endswith("\n\n")
    assert body.count("\n") == len(FIELD_NAMES) + 1
    top = body.replace("[parameters]\n", "")
    assert loads(top) == thesis  # keys at the top level
    motors = "\n[motors]\nwheel_continuous = 1.0\nwheel_peak = 2.0\n"
    with pytest.raises(ParameterError, match=r"\[motors\] lacks 'turntable_continuous'"):
        loads(body + motors)  # read by loads_motor_limits, but checked here as well
    motors += "turntable_continuous = 1.0\nturntable_peak = 2.0\n"
    assert loads(body + motors) == thesis
    assert loads(top + motors) == thesis
    with pytest.raises(ParameterError, match=r"did you mean 'wheel_peak'\?"):
        loads(body + motors.replace("wheel_peak", "wheel_peek"))
    fr = "\n[friction]\nkinematic = 0.5\nstiction = 0.75\n"
    assert loads(body + fr) == thesis
    with pytest.raises(ParameterError, match=r"unexpected top-level key 'extra' beside"):
        loads(body + "\n[extra]\na = 1\n")
    with pytest.raises(ParameterError, match=r"\[friction\] stiction = 0.25 N m is below"):
        loads(body + "\n[friction]\nkinematic = 0.5\nstiction = 0.25\n")
    with pytest.raises(ParameterError, match="not a valid TOML"):
        loads("m_w = ")


def test_friction_table_rules():
    assert friction_table({}) is None
    assert friction_table({"friction": {"kinematic": 0.5, "stiction": 0.5}}) == {
        "kinematic": 0.5,
        "stiction": 0.5,
    }
    out = friction_table({"friction": {"kinematic": 0, "stiction": 1}})
    assert out == {"kinematic": 0.0, "stiction": 1.0} and type(out["stiction"]) is float
    with pytest.raises(ParameterError, match=r"^s: \[friction\] must be a table, got float"):
        friction_table({"friction": 1.0}, source="s")
    with pytest.raises(ParameterError, match=r"unknown \[friction\] key 'viscous'"):
        friction_table({"friction": {"kinematic": 0.5, "stiction": 1.0, "viscous": 1.0}})
    for k in ("kinematic", "stiction"):
        other = "stiction" if k == "kinematic" else "kinematic"
        with pytest.raises(ParameterError, match=rf"\[friction\] lacks '{k}'"):
            friction_table({"friction": {other: 1.0}})
        for bad in (-1e-9, math.nan, math.inf, True, "1"):
            with pytest.raises(ParameterError, match=rf"\[friction\] {k} = .* must be a number"):
                friction_table({"friction": {other: 1.0, k: bad}})
    with pytest.raises(ParameterError, match=r"stiction = 0.4 N m is below kinematic = 0.5"):
        friction_table({"friction": {"kinematic": 0.5, "stiction": 0.4}})


# ------------------------------------------------------------- motor limits


def _lim(**kw: float) -> MotorLimits:
    d = {
        "wheel_continuous": 1.0,
        "wheel_peak": 3.0,
        "turntable_continuous": 0.5,
        "turntable_peak": 1.5,
    }
    d.update(kw)
    return MotorLimits(**d)


def test_motor_limit_rules():
    fields = ("wheel_continuous", "wheel_peak", "turntable_continuous", "turntable_peak")
    for k in (*fields, "wheel_speed_max", "turntable_speed_max"):
        for bad in (math.nan, True, "1"):
            with pytest.raises(ParameterError, match=rf"motor limit '{k}' = .* is not a number"):
                _lim(**{k: bad})
        for bad in (0.0, -1.0, -math.inf):
            with pytest.raises(ParameterError, match=rf"motor limit '{k}' = .* must be positive"):
                _lim(**{k: bad})
    for k in fields:
        with pytest.raises(ParameterError, match=rf"motor limit '{k}' = inf must be finite"):
            _lim(**{k: math.inf, f"{k.split('_')[0]}_peak": math.inf})
    lim = _lim(wheel_speed_max=math.inf, turntable_speed_max=300)
    assert lim.turntable_speed_max == 300.0 and type(lim.turntable_speed_max) is float
    for m in ("wheel", "turntable"):
        with pytest.raises(ParameterError, match=rf"'{m}_peak' = 0.9 N m is below '{m}_cont"):
            _lim(**{f"{m}_continuous": 1.0, f"{m}_peak": 0.9})
        equal = _lim(**{f"{m}_continuous": 2.0, f"{m}_peak": 2.0})
        assert getattr(equal, f"{m}_peak") == 2.0


def test_motor_limits_table_round_trip():
    lim = _lim(turntable_speed_max=300.0)
    d = lim.to_dict()
    assert "wheel_speed_max" not in d and d["turntable_speed_max"] == 300.0
    assert d["basis"] == "given"
    text = lim.dumps()
    assert text.startswith("[motors]\n") and "basis" not in text and text.endswith("\n")
    back = loads_motor_limits(text, source="f")
    assert back is not None and back.to_dict() == {**d, "basis": "file f"}


def test_motor_preset_hand_computed():
    # chapter 2.2.1 ratings; K_t = rated voltage / (3000 rpm = 100 pi rad/s)
    lim = motor_preset("thesis")
    w = 100.0 * math.pi
    assert lim.wheel_continuous == pytest.approx(24.0 / w * 16.5, rel=1e-12)
    assert lim.wheel_continuous == pytest.approx(1.2605071, rel=1e-6)
    assert lim.wheel_peak == pytest.approx(3.0 * 24.0 / w * 16.5, rel=1e-12)
    assert lim.turntable_continuous == pytest.approx(40.3 / w * 5.0, rel=1e-12)
    assert lim.turntable_peak == pytest.approx(3.0 * 40.3 / w * 5.0, rel=1e-12)
    assert lim.wheel_speed_max == pytest.approx(w) and lim.turntable_speed_max == pytest.approx(w)
    with pytest.raises(ParameterError, match="unknown motor preset 'x'"):
        motor_preset("x")


def test_default_motor_limits_hand_computed(thesis):
    ref = motor_preset("thesis")
    same = default_motor_limits(thesis)  # the thesis robot keeps its own torques
    for k in ("wheel_continuous", "wheel_peak", "turntable_continuous", "turntable_peak"):
        assert getattr(same, k) == pytest.approx(getattr(ref, k), rel=1e-12)
    assert math.isinf(same.wheel_speed_max)
    # twice the mass everywhere, g and r_w alike: both scales 2; gears 24 and 18
    big = thesis.replace(m_w=4.2, m_f=46.4, m_t=48.0, n_w=24.0, n_t=18.0)
    lim = default_motor_limits(big)
    assert lim.wheel_continuous == pytest.approx(ref.wheel_continuous * 12 * 2 / 24, rel=1e-12)
    assert lim.wheel_peak == pytest.approx(ref.wheel_peak * 12 * 2 / 24, rel=1e-12)
    assert lim.turntable_continuous == pytest.approx(ref.turntable_continuous * 36 * 2 / 18)
    assert lim.turntable_peak == pytest.approx(ref.turntable_peak * 36 * 2 / 18, rel=1e-12)
    # a taller robot: the wheel follows the gravity moment (m_f r_f + m_t l_t) g
    tall = thesis.replace(r_f=0.9, l_t=1.6, g=4.905, r_w=0.4)
    lim = default_motor_limits(tall)
    # M g r_w unchanged (g halved, r_w doubled): turntable scale 1; lean moment ratio 1
    assert lim.turntable_peak == pytest.approx(ref.turntable_peak, rel=1e-12)
    assert lim.wheel_peak == pytest.approx(ref.wheel_peak, rel=1e-12)
    taller = thesis.replace(r_f=0.9, l_t=1.6)  # lean moment x2, M g r_w x1
    lim = default_motor_limits(taller)
    assert lim.wheel_peak == pytest.approx(2.0 * ref.wheel_peak, rel=1e-12)
    assert lim.turntable_peak == pytest.approx(ref.turntable_peak, rel=1e-12)
    turntable_high = thesis.replace(l_t=1.6)  # lean moment (10.44 + 38.4) / (10.44 + 19.2)
    lim = default_motor_limits(turntable_high)
    assert lim.wheel_peak == pytest.approx(ref.wheel_peak * 48.84 / 29.64, rel=1e-12)
    light = thesis.replace(m_f=11.6, m_t=12.0, m_w=1.05, g=4.905)  # M g x 1/4
    lim = default_motor_limits(light)
    assert lim.turntable_continuous == pytest.approx(ref.turntable_continuous / 4, rel=1e-12)
    assert lim.wheel_continuous == pytest.approx(ref.wheel_continuous / 4, rel=1e-12)


def test_loads_motor_limits_rules():
    assert loads_motor_limits("a = 1") is None
    with pytest.raises(ParameterError, match="not a valid TOML"):
        loads_motor_limits("[motors")
    with pytest.raises(ParameterError, match=r"^f: \[motors\] must be a table"):
        loads_motor_limits("motors = 1", source="f")
    full = "wheel_continuous = 1\nwheel_peak = 2\nturntable_continuous = 1\nturntable_peak = 2\n"
    lim = loads_motor_limits("[motors]\n" + full)
    assert lim is not None and lim.wheel_peak == 2.0 and lim.basis == "file <string>"
    with pytest.raises(ParameterError, match=r"unknown motor limit 'wheel_pek' \(did you mean"):
        loads_motor_limits("[motors]\n" + full + "wheel_pek = 3\n")
    with pytest.raises(ParameterError, match=r"unknown motor limit 'zzz'$"):
        loads_motor_limits("[motors]\n" + full + "zzz = 3\n")
    with pytest.raises(ParameterError, match=r"lacks 'wheel_peak' \(continuous"):
        loads_motor_limits("[motors]\n" + full.replace("wheel_peak = 2\n", ""))
    with pytest.raises(ParameterError, match=r"motor limit 'wheel_peak' = True is not a number"):
        loads_motor_limits("[motors]\n" + full.replace("wheel_peak = 2", "wheel_peak = true"))


def test_load_friction_checks_the_parameters_too(thesis, tmp_path):
    good = tmp_path / "good.toml"
    good.write_text(dumps(thesis) + "\n[friction]\nkinematic = 0.5\nstiction = 0.75\n")
    assert load_friction(good) == {"kinematic": 0.5, "stiction": 0.75}
    bare = tmp_path / "bare.toml"
    bare.write_text(dumps(thesis))
    assert load_friction(bare) is None
    bad = tmp_path / "bad.toml"
    bad.write_text(
        dumps(thesis.replace(g=1.0)).replace("g = 1.0", "g = -1.0") + "\n[friction]\n"
        "kinematic = 0.5\nstiction = 0.75\n"
    )
    with pytest.raises(ParameterError, match=r"'g' = -1.0 must be positive"):
        load_friction(bad)


def test_motor_limits_given_or_default(thesis):
    given = _lim()
    assert motor_limits(thesis, given) is given
    assert motor_limits(thesis).basis.startswith("default:")


def test_friction_scale_is_weight_times_wheel_radius_over_the_thesis_robots():
    # appendix 3: M g r_w over the thesis robot's, each factor moved on its own and together
    from unicyclist.params import friction_scale

    thesis = preset("thesis")
    assert friction_scale(thesis) == pytest.approx(1.0, rel=1e-15)
    M0, g0, r0 = thesis.total_mass, thesis.g, thesis.r_w
    heavy = thesis.replace(m_w=2 * thesis.m_w, m_f=2 * thesis.m_f, m_t=2 * thesis.m_t)
    assert friction_scale(heavy) == pytest.approx(2.0, rel=1e-12)
    assert friction_scale(thesis.replace(g=4.0)) == pytest.approx(4.0 / g0, rel=1e-12)
    assert friction_scale(thesis.replace(r_w=0.3)) == pytest.approx(0.3 / r0, rel=1e-12)
    both = heavy.replace(g=4.0, r_w=0.3)
    assert friction_scale(both) == pytest.approx(2 * M0 * 4.0 * 0.3 / (M0 * g0 * r0), rel=1e-12)
