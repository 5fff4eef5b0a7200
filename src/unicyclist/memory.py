"""How much memory a result needs, checked before anything is allocated.

A simulation keeps its whole history (one row of floats per sample instant); a long
enough duration asks for more memory than the machine has, and numpy would fail deep in
the run with an allocation error. :func:`check_history_memory` refuses such a request
at once with the size it would need.
"""

from __future__ import annotations

import math
import os

from unicyclist.errors import SimulationError, UnicyclistError

__all__ = ["check_history_memory", "check_memory", "format_bytes", "memory_budget"]

_ENV = "UNICYCLIST_MEMORY_LIMIT"


def memory_budget() -> int:
    """Bytes a history may take: half the physical memory, or ``$UNICYCLIST_MEMORY_LIMIT``
    (a number of bytes) when set."""
    env = os.environ.get(_ENV)
    if env:
        try:
            value = int(float(env))
        except ValueError:
            raise SimulationError(f"{_ENV} = {env!r} must be a number of bytes") from None
        if value > 0:
            return value
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 * 2**30
    return int(total // 2)


def format_bytes(n: float) -> str:
    """``1.5 GiB``-style size (``nan B`` or ``inf B`` for a size that is no number)."""
    if not math.isfinite(n):
        return f"{float(n)} B"
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def check_memory(
    need: float, *, what: str, advice: str, error: type[UnicyclistError] = SimulationError
) -> int:
    """``need`` bytes, refused (before anything is allocated) above :func:`memory_budget`.

    The one memory rule of the package, for any size computed from the input: a
    history, a set of animation frames, a resampling grid.

    Raises
    ------
    UnicyclistError
        Of class ``error``: what asked for it, the size, the budget and ``advice``.
    """
    budget = memory_budget()
    if not need <= budget:  # also refuses a NaN size
        raise error(
            f"{what} needs {format_bytes(need)} of memory, more than the "
            f"{format_bytes(budget)} allowed (half the physical memory, or ${_ENV}); {advice}"
        )
    return int(need)


def check_history_memory(rows: int, columns: int, *, what: str, itemsize: int = 8) -> int:
    """Bytes of a ``rows`` x ``columns`` history; refuses one over :func:`memory_budget`.

    Raises
    ------
    SimulationError
        Saying what asked for it, the size needed and the budget.
    """
    need = int(rows) * int(columns) * int(itemsize)
    budget = memory_budget()
    if need > budget:
        raise SimulationError(
            f"{what} needs {format_bytes(need)} of memory for its history ({rows:.3g} "
            f"samples), more than the {format_bytes(budget)} allowed (half the physical "
            f"memory, or ${_ENV}); shorten the run"
        )
    return need
