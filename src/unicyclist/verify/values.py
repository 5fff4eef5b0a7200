"""Side-by-side records of a published number and what the project computes."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

__all__ = ["Comparison", "Verdict", "as_complex_list", "compare", "compare_set"]

Verdict = Literal["match", "misprint", "read-off-plot", "differs"]


@dataclass(frozen=True)
class Comparison:
    """One published number (or list or matrix) beside the computed one.

    ``verdict``: ``match`` within ``tolerance``; ``misprint`` where the print contradicts
    the thesis's own model (the note says how; the computed value is the model's);
    ``read-off-plot`` for values the thesis read off a figure; ``differs`` otherwise,
    with an explanation in ``note``.
    """

    id: str
    section: str
    quantity: str
    published: Any
    computed: Any
    tolerance: float
    verdict: Verdict
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _plain(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, complex | np.complexfloating):
        return {"re": float(x.real), "im": float(x.imag)}
    if isinstance(x, np.floating | np.integer):
        return x.item()
    return x


def as_complex_list(values: Any) -> list[complex]:
    """Parse the reference table's pole lists: numbers or ``{re, im}`` tables.

    Parameters
    ----------
    values : iterable
        Numbers, or tables with ``re`` and ``im``.

    Returns
    -------
    list of complex
    """
    out = []
    for v in values:
        if isinstance(v, dict):
            out.append(complex(v.get("re", 0.0), v.get("im", 0.0)))
        else:
            out.append(complex(v))
    return out


def _max_abs_diff(a: Any, b: Any) -> float:
    aa = np.asarray(a, dtype=complex)
    bb = np.asarray(b, dtype=complex)
    if aa.shape != bb.shape:
        return math.inf
    return float(np.max(np.abs(aa - bb))) if aa.size else 0.0


def _verdict(ok: bool, misprint: bool, plot: bool) -> Verdict:
    if plot:
        return "read-off-plot"
    if ok:
        return "match"
    return "misprint" if misprint else "differs"


def compare(
    id: str,
    section: str,
    quantity: str,
    published: Any,
    computed: Any,
    tolerance: float,
    *,
    note: str = "",
    misprint: bool = False,
    read_off_plot: bool = False,
    plot_tolerance: float | None = None,
    corrected: Any = None,
) -> Comparison:
    """Compare element-wise within an absolute tolerance.

    ``misprint=True`` declares that a mismatch is explained by a known misprint (the
    note must say which). With ``corrected`` (the published value with the misprint
    undone) the verdict is ``misprint`` only if the corrected value matches, so that a
    misprint cannot hide a second discrepancy. ``read_off_plot=True`` marks values read off a figure, still
    checked against ``plot_tolerance`` when given (a wider band) so that a wildly wrong
    value reads ``differs``.

    Parameters
    ----------
    id : str
        Stable identifier of the row (``chapter.quantity``).
    section : str
        Thesis section of the published value.
    quantity : str
        What is compared, with its unit.
    published : object
        The printed number, list or matrix.
    computed : object
        The computed one, of the same shape.
    tolerance : float
        Largest absolute difference counted as a match.
    note : str
        Explanation shown beside the row.
    misprint : bool
        A mismatch is explained by a known misprint.
    read_off_plot : bool
        The published value was read off a figure.
    plot_tolerance : float, optional
        Wider band for values read off a plot.
    corrected : object, optional
        The published value with the misprint undone.

    Returns
    -------
    Comparison
    """
    diff = _max_abs_diff(published, computed)
    ok = diff <= tolerance * (1 + 1e-9)
    if read_off_plot:
        band = plot_tolerance if plot_tolerance is not None else tolerance
        verdict: Verdict = "read-off-plot" if diff <= band else "differs"
    else:
        if not ok and misprint and corrected is not None:
            misprint = _max_abs_diff(corrected, computed) <= tolerance * (1 + 1e-9)
        verdict = _verdict(ok, misprint, False)
    return Comparison(
        id, section, quantity, _plain(published), _plain(computed), tolerance, verdict, note
    )


def _match_sets(pub: Sequence[complex], com: Sequence[complex]) -> list[complex]:
    """Order ``com`` to pair each published value with its nearest unused computed one."""
    remaining = list(com)
    ordered = []
    for p in pub:
        if not remaining:
            break
        j = int(np.argmin([abs(p - c) for c in remaining]))
        ordered.append(remaining.pop(j))
    return ordered + remaining


def compare_set(
    id: str,
    section: str,
    quantity: str,
    published: Iterable[Any],
    computed: Iterable[complex],
    tolerance: float,
    **kw: Any,
) -> Comparison:
    """Compare unordered sets (eigenvalues, poles, zeros), pairing nearest neighbours.

    Parameters
    ----------
    id : str
        Stable identifier of the row.
    section : str
        Thesis section.
    quantity : str
        What is compared.
    published : iterable
        Printed values (numbers or ``{re, im}``).
    computed : iterable of complex
        Computed values, in any order.
    tolerance : float
        Largest absolute difference counted as a match.
    **kw : object
        Passed to :func:`compare`.

    Returns
    -------
    Comparison
    """
    pub = as_complex_list(list(published))
    com = [complex(c) for c in computed]
    com = _match_sets(pub, com)
    pub_out: Any = [p.real if p.imag == 0 else p for p in pub]
    com_out: Any = [c.real if abs(c.imag) < 1e-12 else c for c in com]
    return compare(id, section, quantity, pub_out, com_out, tolerance, **kw)
