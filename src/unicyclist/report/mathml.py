"""Equations for the report page as MathML, which browsers render natively and offline."""

from __future__ import annotations

import html

__all__ = ["equation", "equations"]


def equation(tex: str) -> str:
    """One display equation: ``tex`` (LaTeX, as sympy prints it) as a MathML block.

    Parameters
    ----------
    tex : str
        The equation in LaTeX.

    Returns
    -------
    str
        A ``<math display="block">`` element, or the escaped TeX in ``<pre>`` when the
        converter cannot read it.
    """
    from latex2mathml.converter import convert

    try:
        return convert(tex, display="block")
    except Exception:
        return f"<pre style='white-space:pre-wrap'>{html.escape(tex)}</pre>"


def equations(items: list[tuple[str, str]]) -> str:
    """Labelled display equations, then their TeX source in a closed ``<details>``.

    Parameters
    ----------
    items : list of (str, str)
        ``(label, tex)`` pairs; the label is plain text shown above its equation.

    Returns
    -------
    str
        An HTML fragment.
    """
    body = "".join(
        (f"<p>{html.escape(label)}</p>" if label else "") + equation(tex) for label, tex in items
    )
    source = "\n\n".join((f"% {label}\n" if label else "") + tex for label, tex in items)
    return (
        body
        + "<details><summary>TeX source</summary><pre style='white-space:pre-wrap'>"
        + html.escape(source)
        + "</pre></details>"
    )
