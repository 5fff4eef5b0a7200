"""Numeric argument checks that fail with one plain line.

Each check takes the argument's name, its value and the caller's error class (the
layer's class from :mod:`unicyclist.errors`), returns the value as a plain Python
``float`` or ``int``, and otherwise raises that class with one line naming the argument,
the value as a plain number (``7.0``, ``nan``, ``-inf``, never ``np.float64(7.0)``),
its unit and what was expected, in the project's words: ``must be a finite number``
(NaN, an infinity, or no real number at all: a string, ``None``, a bool, an array; the
last refused by ``type_error`` where given), ``must be positive``, ``must be zero or
positive``, ``must be at least ...``, ``must be an integer``.

Examples
--------
>>> positive("sample period T", 0.01, error=ValueError, unit="s")
0.01
>>> positive("sample period T", -1, error=ValueError, unit="s")
Traceback (most recent call last):
    ...
ValueError: sample period T = -1 s must be positive
"""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["at_least", "finite", "integer_at_least", "nonnegative", "plain", "positive"]


def plain(value: Any) -> str:
    """``value`` as it should read in a message: a real number as a plain Python number
    (``7.0``, ``3``, ``nan``), anything else as its ``repr``."""
    if isinstance(value, bool):
        return repr(value)
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return repr(value)


def _what(name: str, value: Any, unit: str) -> str:
    return f"{name} = {plain(value)}{' ' + unit if unit else ''}"


def _real(
    name: str, value: Any, unit: str, error: type[Exception], type_error: type[Exception] | None
) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise (type_error or error)(f"{_what(name, value, unit)} must be a finite number")
    return float(value)


def finite(
    name: str,
    value: Any,
    *,
    error: type[Exception],
    unit: str = "",
    type_error: type[Exception] | None = None,
) -> float:
    """``value`` as a float; ``error`` unless it is a finite real number."""
    v = _real(name, value, unit, error, type_error)
    if not math.isfinite(v):
        raise error(f"{_what(name, value, unit)} must be a finite number")
    return v


def positive(
    name: str,
    value: Any,
    *,
    error: type[Exception],
    unit: str = "",
    type_error: type[Exception] | None = None,
    allow_inf: bool = False,
) -> float:
    """``value`` as a float; ``error`` unless it is finite (or ``inf`` where
    ``allow_inf``) and above zero."""
    v = _real(name, value, unit, error, type_error)
    if allow_inf:
        if not (v > 0):
            raise error(f"{_what(name, value, unit)} must be positive")
    else:
        if not math.isfinite(v):
            raise error(f"{_what(name, value, unit)} must be a finite number")
        if not v > 0:
            raise error(f"{_what(name, value, unit)} must be positive")
    return v


def nonnegative(
    name: str,
    value: Any,
    *,
    error: type[Exception],
    unit: str = "",
    type_error: type[Exception] | None = None,
) -> float:
    """``value`` as a float; ``error`` unless it is finite and zero or above."""
    v = _real(name, value, unit, error, type_error)
    if not math.isfinite(v):
        raise error(f"{_what(name, value, unit)} must be a finite number")
    if not v >= 0:
        raise error(f"{_what(name, value, unit)} must be zero or positive")
    return v


def at_least(
    name: str,
    value: Any,
    minimum: float,
    *,
    error: type[Exception],
    unit: str = "",
    type_error: type[Exception] | None = None,
) -> float:
    """``value`` as a float; ``error`` unless it is finite and at least ``minimum``."""
    v = _real(name, value, unit, error, type_error)
    if not math.isfinite(v):
        raise error(f"{_what(name, value, unit)} must be a finite number")
    if not v >= minimum:
        raise error(f"{_what(name, value, unit)} must be at least {plain(minimum)}")
    return v


def integer_at_least(
    name: str,
    value: Any,
    minimum: int,
    *,
    error: type[Exception],
    type_error: type[Exception] | None = None,
) -> int:
    """``value`` as an int; ``error`` unless it is a whole number of at least
    ``minimum`` (an integral float such as ``3.0`` counts; ``3.5`` does not)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise (type_error or error)(f"{name} = {plain(value)} must be an integer")
    if isinstance(value, numbers.Integral):
        v = int(value)
    else:
        f = float(value)
        if not (math.isfinite(f) and f == int(f)):
            raise error(f"{name} = {plain(value)} must be an integer")
        v = int(f)
    if v < minimum:
        raise error(f"{name} = {v} must be at least {minimum}")
    return v
