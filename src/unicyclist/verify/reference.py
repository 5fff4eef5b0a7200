"""The thesis's published numbers, as transcribed in the packaged ``published.toml``.

The table lives inside the package (``verify/data/published.toml``) so that the report
and the tests never read anything outside the installed project.
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources
from typing import Any

__all__ = ["lookup", "published"]


@cache
def published() -> dict[str, Any]:
    """The whole reference table, parsed once."""
    text = (
        resources.files("unicyclist.verify")
        .joinpath("data/published.toml")
        .read_text(encoding="utf-8")
    )
    return tomllib.loads(text)


def lookup(path: str) -> Any:
    """A value by dotted path, e.g. ``lookup("longitudinal.lqr.gain")``.

    Parameters
    ----------
    path : str
        Dotted path into ``published.toml``.

    Returns
    -------
    object
        The value (number, list or table).
    """
    node: Any = published()
    for part in path.split("."):
        node = node[part]
    return node
