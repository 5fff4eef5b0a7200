"""Design specification rules: every field's check, each edge, the thesis's choices."""

from __future__ import annotations

import types

import numpy as np
import pytest

from unicyclist.design.spec import (
    DesignSpec,
    LateralSpec,
    LongitudinalSpec,
    loads_spec,
    thesis_spec,
)
from unicyclist.errors import DesignError, DesignTypeError
from unicyclist.verify.reference import lookup


def test_thesis_choices_are_the_published_ones():
    # 3.5.2 (Q, R), 3.6 (lag network, K0), 3.7 (filter), 4.2 (Omega_o), 4.7.2.1, 4.7.2.2,
    # 4.8.2 (K_psi), 3.12 (T)
    s = thesis_spec()
    lon, lat = s.longitudinal, s.lateral
    np.testing.assert_array_equal(lon.Q, lookup("longitudinal.lqr.Q"))
    assert lon.R == lookup("longitudinal.lqr.R")
    assert lon.process_intensity == lookup("longitudinal.kalman.process_intensity")
    np.testing.assert_array_equal(
        lon.sensor_covariance, lookup("longitudinal.kalman.sensor_covariance")
    )
    assert list(lon.lag_numerator) == lookup("longitudinal.lag.numerator")
    assert list(lon.lag_denominator) == lookup("longitudinal.lag.denominator")
    assert lon.outer_gain == lookup("longitudinal.outer_loop.gain")
    assert lat.wheel_speed == lookup("lateral.model.wheel_speed")
    np.testing.assert_array_equal(lat.Q, lookup("lateral.lqr.Q"))
    assert lat.R == lookup("lateral.lqr.R")
    assert lat.process_intensity == lookup("lateral.kalman.process_intensity")
    np.testing.assert_array_equal(lat.sensor_covariance, lookup("lateral.kalman.sensor_covariance"))
    assert lat.heading_gain == lookup("lateral.heading_loop.gain")
    assert s.sample_period == lookup("discrete.sample_period")
    assert loads_spec("").sample_period == lookup("discrete.sample_period")


# ------------------------------------------------------------------ matrices


@pytest.mark.parametrize(
    ("cls", "name", "n"),
    [
        (LongitudinalSpec, "Q", 2),
        (LongitudinalSpec, "sensor_covariance", 2),
        (LateralSpec, "Q", 3),
        (LateralSpec, "sensor_covariance", 3),
    ],
)
def test_matrix_forms(cls, name, n):
    # a number is that multiple of the identity, a vector of length n the diagonal, a full
    # matrix is kept as given (off-diagonal terms included); every form becomes float
    assert np.array_equal(getattr(cls(**{name: 2}), name), 2.0 * np.eye(n))
    v = np.arange(1.0, n + 1.0)
    assert np.array_equal(getattr(cls(**{name: v.tolist()}), name), np.diag(v))
    full = np.eye(n) * 3.0
    full[0, 1] = full[1, 0] = 0.5
    got = getattr(cls(**{name: full.tolist()}), name)
    assert isinstance(got, np.ndarray) and got.dtype == float
    np.testing.assert_array_equal(got, full)
    # wrong sizes: a vector of length n + 1, an n x (n + 1) matrix, a 1 x 1 matrix
    for bad in (np.ones(n + 1).tolist(), np.ones((n, n + 1)).tolist(), [[1.0]]):
        with pytest.raises(DesignError, match=rf"{name} has shape .*expected \({n}, {n}\)"):
            cls(**{name: bad})


@pytest.mark.parametrize(
    ("cls", "name", "n"),
    [
        (LongitudinalSpec, "Q", 2),
        (LongitudinalSpec, "sensor_covariance", 2),
        (LateralSpec, "Q", 3),
        (LateralSpec, "sensor_covariance", 3),
    ],
)
def test_matrix_bad_values(cls, name, n):
    with pytest.raises(DesignError, match=rf"{name} = 'abc' is not a numeric matrix"):
        cls(**{name: "abc"})
    with pytest.raises(DesignError, match=rf"{name} holds a number too large"):
        cls(**{name: [10**400] * n})
    for bad in (np.nan, np.inf, -np.inf):
        m = np.eye(n)
        m[1, 1] = bad
        with pytest.raises(DesignError, match=rf"{name} = .* must be finite"):
            cls(**{name: m.tolist()})
    # asymmetric: by 0.1 on unit entries, and either triangle
    for i, j in ((0, 1), (1, 0), (n - 1, 0)):
        m = np.eye(n)
        m[i, j] = 0.1
        with pytest.raises(DesignError, match=rf"{name} = .* must be symmetric"):
            cls(**{name: m.tolist()})


def test_symmetry_allowance_scales_with_the_largest_entry():
    # |a_ij - a_ji| up to 1e-12 max(1, max |a|) is rounding, not asymmetry
    small = np.eye(2) * 0.5
    small[0, 1] = 0.5e-12
    LongitudinalSpec(Q=small.tolist())
    small[0, 1] = 1.5e-12
    with pytest.raises(DesignError, match="must be symmetric"):
        LongitudinalSpec(Q=small.tolist())
    big = np.eye(2) * 1e6
    big[0, 1] = 0.5e-6
    LongitudinalSpec(Q=big.tolist())
    big[0, 1] = 1.5e-6
    with pytest.raises(DesignError, match="must be symmetric"):
        LongitudinalSpec(Q=big.tolist())


@pytest.mark.parametrize(("cls", "n"), [(LongitudinalSpec, 2), (LateralSpec, 3)])
def test_weights_semidefinite_and_noise_definite(cls, n):
    # Q may be singular (a state not weighted); V may not (every sensor is noisy)
    d = np.ones(n)
    d[-1] = 0.0
    np.testing.assert_array_equal(cls(Q=d.tolist()).Q, np.diag(d))
    with pytest.raises(DesignError, match=r"sensor_covariance = .* must be positive definite"):
        cls(sensor_covariance=d.tolist())
    d[-1] = -1.0
    with pytest.raises(DesignError, match=r"\.Q = .* must be positive semidefinite"):
        cls(Q=d.tolist())
    with pytest.raises(DesignError, match=r"sensor_covariance = .* must be positive definite"):
        cls(sensor_covariance=d.tolist())
    # small positive definite noise is fine, however small
    cls(sensor_covariance=(np.ones(n) * 0.5).tolist())
    cls(sensor_covariance=(np.ones(n) * 1e-9).tolist())
    # indefinite with positive diagonal: eigenvalues 3 and -1
    m = np.eye(n)
    m[0, 0] = m[1, 1] = 1.0
    m[0, 1] = m[1, 0] = 2.0
    with pytest.raises(DesignError, match="must be positive semidefinite"):
        cls(Q=m.tolist())
    with pytest.raises(DesignError, match="must be positive definite"):
        cls(sensor_covariance=m.tolist())


def test_semidefinite_allowance_scales_with_the_largest_eigenvalue():
    # an eigenvalue down to -1e-12 max(1, max |eig|) is rounding of a singular Q
    LongitudinalSpec(Q=[0.1, -0.7e-12])
    with pytest.raises(DesignError, match="must be positive semidefinite"):
        LongitudinalSpec(Q=[0.1, -1.3e-12])
    LongitudinalSpec(Q=[1e6, -0.7e-6])
    with pytest.raises(DesignError, match="must be positive semidefinite"):
        LongitudinalSpec(Q=[1e6, -1.3e-6])
    # the same judged on the symmetric part of a full matrix (eigenvalues 0.1 and -0.7e-12
    # of the rotated diagonal)
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s], [s, c]])
    LongitudinalSpec(Q=(R @ np.diag([0.1, -0.7e-12]) @ R.T).tolist())


# ------------------------------------------------------------------ scalars

SCALARS = [
    (LongitudinalSpec, "R", "positive"),
    (LongitudinalSpec, "process_intensity", "positive"),
    (LongitudinalSpec, "outer_gain", "nonzero"),
    (LateralSpec, "R", "positive"),
    (LateralSpec, "process_intensity", "positive"),
    (LateralSpec, "heading_gain", "nonzero"),
    (LateralSpec, "wheel_speed", "any"),
    (DesignSpec, "sample_period", "positive"),
]


def _section(cls):
    return {LongitudinalSpec: "longitudinal.", LateralSpec: "lateral.", DesignSpec: ""}[cls]


@pytest.mark.parametrize(("cls", "name", "rule"), SCALARS)
def test_scalar_rules(cls, name, rule):
    full = _section(cls) + name
    for bad in ("1.0", None, [1.0], True, False):
        with pytest.raises(DesignTypeError, match=rf"{full} = .* is not a number"):
            cls(**{name: bad})
    with pytest.raises(
        DesignError, match=rf"{full} = 100000000000\.\.\. \(401 digits\) is too large"
    ):
        cls(**{name: 10**400})
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(DesignError, match=rf"{full} = .* must be finite"):
            cls(**{name: float(bad)})
    # an int is taken as a float
    v = getattr(cls(**{name: 3}), name)
    assert v == 3.0 and type(v) is float
    for ok in (0.5, 1.0, 2.5):
        assert getattr(cls(**{name: ok}), name) == ok
    if rule == "positive":
        for bad in (0.0, -0.5, -1e-300):
            with pytest.raises(DesignError, match=rf"{full} = .* must be positive"):
                cls(**{name: bad})
        tiny = 1e-6 if cls is DesignSpec else 1e-300  # a sample period has a floor
        assert getattr(cls(**{name: tiny}), name) == tiny
    elif rule == "nonzero":
        with pytest.raises(DesignError, match=rf"{full} = 0.0 must be non-zero"):
            cls(**{name: 0.0})
        for ok in (-1e-300, -2.0, 1e-300):
            assert getattr(cls(**{name: ok}), name) == ok
    else:  # the lateral design wheel speed: standing still and riding backwards too
        for ok in (0.0, -2.0):
            assert getattr(cls(**{name: ok}), name) == ok


# ------------------------------------------------------------------ the lag network


@pytest.mark.parametrize("name", ["lag_numerator", "lag_denominator"])
def test_lag_coefficients_rules(name):
    for bad in (3.0, "3, 24", (3.0,), (3.0, 24.0, 1.0), []):
        with pytest.raises(DesignError, match=rf"longitudinal\.{name} = .* must be two"):
            LongitudinalSpec(**{name: bad})
    with pytest.raises(DesignTypeError, match=rf"longitudinal\.{name} = 'x' is not a number"):
        LongitudinalSpec(**{name: (1.0, "x")})
    with pytest.raises(DesignError, match=rf"longitudinal\.{name} = nan must be finite"):
        LongitudinalSpec(**{name: (float("nan"), 1.0)})
    got = getattr(LongitudinalSpec(**{name: [2, 5]}), name)
    assert got == (2.0, 5.0) and type(got) is tuple and all(type(c) is float for c in got)


def test_lag_numerator_is_free():
    # a pure gain, a pure derivative, a right-half-plane zero: all a designer's choice
    for num in ((0.0, 24.0), (3.0, 0.0), (-3.0, 24.0)):
        assert LongitudinalSpec(lag_numerator=num).lag_numerator == num


def test_lag_pole_must_be_stable():
    # pole at s = -a1/a0
    with pytest.raises(DesignError, match=r"must be first order \(a0 != 0\)"):
        LongitudinalSpec(lag_denominator=(0.0, 24.0))
    for den, pole in (((8.0, 0.0), "0"), ((8.0, -24.0), "3"), ((-8.0, 24.0), "3")):
        with pytest.raises(DesignError, match=rf"puts the lag pole at s = {pole}; it must be"):
            LongitudinalSpec(lag_denominator=den)
    for den in ((-8.0, -24.0), (8.0, 4.0), (1.0, 3.0), (1.0, 1e-9), (2.0, 1.0)):
        assert LongitudinalSpec(lag_denominator=den).lag_denominator == den


# ------------------------------------------------------------------ the whole spec


def _robust(T):
    return types.SimpleNamespace(sample_period=T)


def test_robust_design_and_its_sample_period():
    s = DesignSpec()
    assert s.robust is None
    held = s.with_robust(_robust(0.02))
    assert held.sample_period == 0.02 and held.robust.sample_period == 0.02
    assert held.with_robust(None).sample_period == 0.02  # dropping it keeps T
    assert held.with_robust(None).robust is None
    with pytest.raises(DesignError, match=r"sample_period = 0\.01 s differs .* 0\.02 s"):
        DesignSpec(robust=_robust(0.02))
    DesignSpec(sample_period=0.02, robust=_robust(0.02))
    # the robust design stays out of comparisons and of the repr (it is large)
    assert s.with_robust(_robust(0.01)) == s
    assert "namespace" not in repr(DesignSpec(robust=_robust(0.01)))


def test_with_wheel_speed_changes_that_only():
    s = DesignSpec(sample_period=0.02, lateral=LateralSpec(R=7.0))
    t = s.with_wheel_speed(3.5)
    assert t.lateral.wheel_speed == 3.5 and t.lateral.R == 7.0
    assert t.sample_period == 0.02 and t.longitudinal == s.longitudinal
    assert s.lateral.wheel_speed == 2.0


def test_to_dict_is_plain_data_and_from_dict_reads_it():
    s = DesignSpec(
        longitudinal=LongitudinalSpec(Q=[[2.0, 0.5], [0.5, 3.0]], lag_numerator=(1.0, 2.0)),
        lateral=LateralSpec(wheel_speed=4.0, sensor_covariance=[1.0, 2.0, 3.0]),
        sample_period=0.005,
    )
    d = s.to_dict()
    assert d["sample_period"] == 0.005
    assert d["longitudinal"]["Q"] == [[2.0, 0.5], [0.5, 3.0]]
    assert d["longitudinal"]["lag_numerator"] == [1.0, 2.0]
    assert d["lateral"]["sensor_covariance"] == [[1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0]]
    assert d["lateral"]["wheel_speed"] == 4.0
    assert "robust" not in d
    again = DesignSpec.from_dict(d)
    assert again.to_dict() == d and again.robust is None
    np.testing.assert_array_equal(again.longitudinal.Q, s.longitudinal.Q)


def test_tables_must_be_tables():
    for text in ("lateral = 3", "longitudinal = [1, 2]", "lateral = 'x'"):
        with pytest.raises(DesignError, match=r"<string>: \[(lateral|longitudinal)\] must be a"):
            loads_spec(text)
    with pytest.raises(DesignError, match=r"f\.toml: unknown design key 'foo'$"):
        loads_spec("foo = 1", source="f.toml")
    with pytest.raises(DesignError, match=r"unknown design key longitudinal\.zzz$"):
        loads_spec("[longitudinal]\nzzz = 1")
    with pytest.raises(
        DesignError,
        match=r"unknown design key 'sample_perod' \(did you mean "
        r"'sample_period'\?\)",
    ):
        loads_spec("sample_perod = 0.01")


def test_semidefinite_allowance_edge_is_accepted():
    # exactly -1e-12 max(1, max |eig|) is still rounding
    LongitudinalSpec(Q=[0.5, -1e-12])
    LateralSpec(Q=[0.5, 0.25, -1e-12])


def _robust_tables(knots):
    """The tables of a robust design file, by hand: zero gains at ``knots``."""
    from unicyclist import preset

    n = len(knots)
    return {
        "robust": {
            "sample_period": 0.01,
            "knots": list(knots),
            "lateral_gains": [[0.0] * 6] * n,
            "recovery_gains": [[0.0] * 6] * n,
            "yaw_model": [[0.0] * 7] * n,
            "longitudinal_gain": [0.0] * 5,
        },
        "parameters": preset("thesis").to_dict(),
    }


def test_spec_with_a_robust_design():
    import tomli_w

    text = tomli_w.dumps(_robust_tables([1.0, 2.0, 16.0]))
    s = loads_spec(text)
    assert s.robust is not None and s.robust.knots.tolist() == [1.0, 2.0, 16.0]
    # the lateral design speed defaults to the middle of the schedule (geometric): 4
    assert s.lateral.wheel_speed == pytest.approx(4.0, rel=1e-15)
    assert s.sample_period == 0.01
    # an explicit one is kept
    assert loads_spec(text + "[lateral]\nwheel_speed = 3.0\n").lateral.wheel_speed == 3.0
    # the design's sample period is the spec's
    t2 = _robust_tables([1.0, 16.0])
    t2["robust"]["sample_period"] = 0.02
    assert loads_spec(tomli_w.dumps(t2)).sample_period == 0.02
    # to_dict writes the design's tables, and from_dict reads them back
    d = s.to_dict()
    assert d["robust"]["knots"] == [1.0, 2.0, 16.0] and "parameters" in d
    again = DesignSpec.from_dict(d)
    assert again.robust is not None and again.robust.knots.tolist() == [1.0, 2.0, 16.0]


def test_specs_compare_by_value_arrays_included():
    # the weights are numpy arrays: equality compares their entries, one field at a time
    assert LongitudinalSpec() == LongitudinalSpec()
    assert LateralSpec() == LateralSpec()
    assert DesignSpec() == DesignSpec()
    assert LongitudinalSpec(Q=np.diag([1.0, 11.0])) != LongitudinalSpec()
    assert LateralSpec(sensor_covariance=np.diag([10.0, 1.0, 11.0])) != LateralSpec()
    assert LongitudinalSpec(outer_gain=-0.2) != LongitudinalSpec()
    assert DesignSpec().with_wheel_speed(4.0) != DesignSpec()
    assert DesignSpec(sample_period=0.02) != DesignSpec()
    assert LongitudinalSpec() != LateralSpec()
    assert LongitudinalSpec() != "LongitudinalSpec()"
    s = thesis_spec()
    assert DesignSpec.from_dict(s.to_dict()) == s
    with pytest.raises(TypeError, match="unhashable"):
        hash(LateralSpec())


@pytest.mark.parametrize("T", [9.99e-7, 1e-9, 1e-300])
def test_sample_period_floor(T):
    """Below 1 us the sampled loop's poles sit within rounding of z = 1: refused by name."""
    from unicyclist.design.spec import MIN_SAMPLE_PERIOD

    assert MIN_SAMPLE_PERIOD == 1e-6
    with pytest.raises(DesignError, match=r"sample_period = .* s is below 1e-06 s"):
        DesignSpec(sample_period=T)
