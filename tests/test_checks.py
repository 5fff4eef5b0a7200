"""The shared numeric argument checks: plain numbers in one-line messages, the caller's
error class, NaN, infinities, bools and strings refused (unicyclist.checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist import checks
from unicyclist.errors import DesignError, DesignTypeError, SimulationError


def test_positive_returns_a_plain_float():
    v = checks.positive("T", np.float64(0.01), error=DesignError, unit="s")
    assert v == 0.01 and type(v) is float


@pytest.mark.parametrize("bad", [0.0, -1.0, -0.0])
def test_positive_refuses_zero_and_below(bad):
    with pytest.raises(DesignError, match=r"^T = -?[01]\.0 s must be positive$"):
        checks.positive("T", bad, error=DesignError, unit="s")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_positive_refuses_what_is_not_finite(bad):
    with pytest.raises(DesignError, match=r"^T = -?(nan|inf) s must be a finite number$"):
        checks.positive("T", bad, error=DesignError, unit="s")


def test_messages_print_plain_numbers_never_numpy_reprs():
    with pytest.raises(SimulationError) as info:
        checks.positive("duration", np.float64(-7.0), error=SimulationError, unit="s")
    assert str(info.value) == "duration = -7.0 s must be positive"
    with pytest.raises(SimulationError) as info:
        checks.integer_at_least("runs", np.int64(0), 1, error=SimulationError)
    assert str(info.value) == "runs = 0 must be at least 1"
    assert "np." not in checks.plain(np.float32(2.5)) and checks.plain(np.float32(2.5)) == "2.5"


def test_positive_with_infinity_allowed():
    assert checks.positive("top speed", math.inf, error=DesignError, allow_inf=True) == math.inf
    with pytest.raises(DesignError, match="must be positive"):
        checks.positive("top speed", math.nan, error=DesignError, allow_inf=True)


def test_nonnegative_and_finite_and_at_least():
    assert checks.nonnegative("lag", 0, error=DesignError) == 0.0
    with pytest.raises(DesignError, match=r"^lag = -0.5 s must be zero or positive$"):
        checks.nonnegative("lag", -0.5, error=DesignError, unit="s")
    assert checks.finite("x", -3, error=DesignError) == -3.0
    with pytest.raises(DesignError, match=r"^x = nan must be a finite number$"):
        checks.finite("x", float("nan"), error=DesignError)
    assert checks.at_least("margin", 1.0, 1.0, error=DesignError) == 1.0
    with pytest.raises(DesignError, match=r"^margin = 0.99 must be at least 1.0$"):
        checks.at_least("margin", 0.99, 1.0, error=DesignError)


@pytest.mark.parametrize("bad", ["1", None, True, [1.0], np.ones(2)])
def test_what_is_no_number_is_refused_by_the_type_error_class(bad):
    with pytest.raises(DesignTypeError, match="must be a finite number$"):
        checks.positive("T", bad, error=DesignError, type_error=DesignTypeError)
    with pytest.raises(DesignError, match="must be a finite number$"):
        checks.finite("T", bad, error=DesignError)


def test_integer_at_least():
    assert checks.integer_at_least("n", 3.0, 1, error=DesignError) == 3
    assert type(checks.integer_at_least("n", np.int64(3), 1, error=DesignError)) is int
    for bad in (3.5, math.inf, "3", True):
        with pytest.raises(DesignError, match=r"^n = .* must be an integer$"):
            checks.integer_at_least("n", bad, 1, error=DesignError)
    with pytest.raises(DesignError, match=r"^n = 0 must be at least 1$"):
        checks.integer_at_least("n", 0, 1, error=DesignError)


def test_the_bounds_themselves():
    """Each check's edge: the minimum itself is allowed; zero is not positive, with an
    infinity allowed or not; a value below one is positive."""
    assert checks.integer_at_least("n", 1, 1, error=DesignError) == 1
    assert checks.integer_at_least("n", 1.0, 1, error=DesignError) == 1
    for allow in (False, True):
        assert checks.positive("T", 0.5, error=DesignError, allow_inf=allow) == 0.5
        with pytest.raises(DesignError, match="^T = 0.0 must be positive$"):
            checks.positive("T", 0.0, error=DesignError, allow_inf=allow)
