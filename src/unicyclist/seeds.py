"""Seeds of random runs: integers in [0, 2**63), drawn when none is given.

A run with random parts (sensor noise) is repeatable only when its seed is known, so a
missing seed is drawn (:func:`draw_seed`) and recorded with the result like a given one.
"""

from __future__ import annotations

import secrets
from typing import Any

from unicyclist.errors import SeedError

__all__ = ["SEED_BOUND", "check_seed", "draw_seed", "engine_seed", "parse_seed", "resolve_seed"]

SEED_BOUND = 2**63
"""Seeds are integers ``0 <= seed < SEED_BOUND`` (they fit a signed 64-bit integer)."""


def check_seed(seed: Any, what: str = "seed") -> int:
    """Return ``seed`` as an int after checking it lies in [0, 2**63).

    Raises
    ------
    SeedError
        Naming the value and the range expected (booleans and floats are refused).
    """
    import numbers

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise SeedError(f"{what} = {seed!r} must be an integer from 0 to 2**63 - 1")
    s = int(seed)
    if not 0 <= s < SEED_BOUND:
        raise SeedError(f"{what} = {s} must be an integer from 0 to 2**63 - 1")
    return s


def parse_seed(text: str) -> int:
    """A seed from its decimal text (the command line's ``--seed``)."""
    t = text.strip()
    if not (t.isdigit() or (t[:1] in "+-" and t[1:].isdigit())):
        raise SeedError(f"seed {text!r} must be an integer from 0 to 2**63 - 1")
    if len(t) > 25:
        raise SeedError(f"seed {t[:20]}... must be an integer from 0 to 2**63 - 1")
    return check_seed(int(t))


def draw_seed() -> int:
    """A fresh seed from the operating system's random source."""
    return secrets.randbelow(SEED_BOUND)


def resolve_seed(seed: int | None) -> int:
    """``seed`` checked, or a drawn one when it is None."""
    return draw_seed() if seed is None else check_seed(seed)


def engine_seed(seed: int | None) -> int:
    """The 32-bit seed the compiled engine's generator takes (-1: unseeded).

    numba seeds its Mersenne Twister with 32 bits; the upper half of a 63-bit seed is
    folded into the lower half so that seeds differing only there give other streams
    (seeds below 2**32 are used as they are).
    """
    if seed is None:
        return -1
    s = check_seed(seed)
    return (s ^ (s >> 32)) & 0xFFFFFFFF
