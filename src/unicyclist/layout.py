"""Declared layouts of flat float64 arrays.

A compiled kernel reads its constants, its state and its summary row from flat float64
arrays: numba and C both want plain indices. A :class:`Layout` is the one owner of such
an array. It lists ordered, named fields, each with a size (1 for a scalar, more for a
block such as a gain matrix), a unit and a line of documentation, and from that one
declaration it gives

- the offsets a module freezes as constants for numba (``C_T = CONST.at("T")``);
- the element names (``"K[0]"``, ``"K[1]"``, ...) used in records and error messages;
- the C ``#define`` lines of the firmware export (:meth:`Layout.c_defines`);
- the documentation table (:meth:`Layout.markdown`);
- packing and unpacking between a dictionary of named values and the flat array.

A layout can extend another (:meth:`Layout.extend`): the shared header of several
controllers is declared once and each controller appends its own fields, instead of
importing another controller's names.

Examples
--------
>>> head = Layout("head", [Field("T", unit="s", doc="sample period"), Field("K", 3)])
>>> head.at("K"), head.size
(1, 4)
>>> full = head.extend("full", [Field("n")])
>>> full.at("n"), full.names[1:4]
(4, ('K[0]', 'K[1]', 'K[2]'))
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Field", "Layout", "LayoutError"]


class LayoutError(ValueError):
    """A layout was declared or used against its own rules."""


@dataclass(frozen=True)
class Field:
    """One named field of a :class:`Layout`.

    Parameters
    ----------
    name : str
        Identifier of the field (letters, digits and underscores; not starting with a digit).
    size : int, default 1
        Number of float64 slots the field takes (1 for a scalar).
    unit : str, default ""
        Physical unit of each slot ("" for dimensionless, "-" for flags and indices).
    doc : str, default ""
        One line saying what the field holds.
    """

    name: str
    size: int = 1
    unit: str = ""
    doc: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise LayoutError(f"field name {self.name!r} is not an identifier")
        if isinstance(self.size, bool) or not isinstance(self.size, int) or self.size < 1:
            raise LayoutError(
                f"field {self.name!r}: size must be an integer >= 1, got {self.size!r}"
            )


class Layout:
    """Ordered named fields of one flat float64 array.

    Parameters
    ----------
    name : str
        Name of the array (used in messages and as the C prefix's default).
    fields : iterable of Field
        The fields in array order.

    Attributes
    ----------
    fields : tuple of Field
    size : int
        Total number of float64 slots.
    names : tuple of str
        One name per slot: the field's name for a scalar, ``name[i]`` inside a block.
    """

    def __init__(self, name: str, fields: Iterable[Field]) -> None:
        self.name = name
        self.fields: tuple[Field, ...] = tuple(fields)
        offsets: dict[str, int] = {}
        at = 0
        for f in self.fields:
            if not isinstance(f, Field):
                raise LayoutError(f"layout {name!r}: {f!r} is not a Field")
            if f.name in offsets:
                raise LayoutError(f"layout {name!r}: field {f.name!r} declared twice")
            offsets[f.name] = at
            at += f.size
        self._offsets = offsets
        self._sizes = {f.name: f.size for f in self.fields}
        self.size = at
        names: list[str] = []
        for f in self.fields:
            names.extend([f.name] if f.size == 1 else [f"{f.name}[{i}]" for i in range(f.size)])
        self.names: tuple[str, ...] = tuple(names)

    # ----------------------------------------------------------------- offsets
    def _field(self, name: str) -> int:
        try:
            return self._offsets[name]
        except KeyError:
            raise LayoutError(f"layout {self.name!r} has no field {name!r}") from None

    def at(self, name: str) -> int:
        """Offset of the first slot of field ``name``."""
        return self._field(name)

    def size_of(self, name: str) -> int:
        """Number of slots of field ``name``."""
        self._field(name)
        return self._sizes[name]

    def slice(self, name: str) -> slice:
        """The slots of field ``name`` as a slice."""
        start = self._field(name)
        return slice(start, start + self._sizes[name])

    def __contains__(self, name: object) -> bool:
        return name in self._offsets

    def __len__(self) -> int:
        return self.size

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {len(self.fields)} fields, {self.size} slots)"

    def extend(self, name: str, fields: Iterable[Field]) -> Layout:
        """A new layout: these fields followed by ``fields``."""
        return Layout(name, (*self.fields, *fields))

    # ----------------------------------------------------------------- values
    def zeros(self) -> NDArray[np.float64]:
        """A zero array of this layout's size."""
        return np.zeros(self.size)

    def pack(self, values: Mapping[str, Any], fill: float = 0.0) -> NDArray[np.float64]:
        """A flat array holding ``values`` (field name -> scalar or array of its size).

        Fields not given are ``fill``; a name that is not a field is refused.
        """
        out = np.full(self.size, float(fill))
        for key, value in values.items():
            s = self.slice(key)
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            if v.size != s.stop - s.start:
                raise LayoutError(
                    f"layout {self.name!r}: field {key!r} takes {s.stop - s.start} "
                    f"numbers, got {v.size}"
                )
            out[s] = v
        return out

    def unpack(self, array: Any) -> dict[str, Any]:
        """Field name -> float (scalar fields) or array (blocks) read from ``array``."""
        a = np.asarray(array, dtype=np.float64).reshape(-1)
        if a.size < self.size:
            raise LayoutError(f"layout {self.name!r}: needs {self.size} numbers, got {a.size}")
        out: dict[str, Any] = {}
        for f in self.fields:
            s = self.slice(f.name)
            out[f.name] = float(a[s.start]) if f.size == 1 else a[s].copy()
        return out

    # ----------------------------------------------------------------- documents
    def c_defines(self, prefix: str) -> str:
        """``#define PREFIX_FIELD offset`` lines (and ``_N`` sizes of blocks, ``_SIZE``)."""
        p = prefix.upper()
        upper = [f.name.upper() for f in self.fields]
        clash = sorted({n for n in upper if upper.count(n) > 1})
        if clash:
            raise LayoutError(f"layout {self.name!r}: fields {clash} collide as C names")
        lines = [f"/* layout {self.name}: {self.size} doubles */"]
        for f in self.fields:
            unit = f", {f.unit}" if f.unit and f.unit != "-" else ""
            note = f"  /* {f.doc}{unit} */" if f.doc else ""
            lines.append(f"#define {p}_{f.name.upper()} {self._offsets[f.name]}{note}")
            if f.size > 1:
                lines.append(f"#define {p}_{f.name.upper()}_N {f.size}")
        lines.append(f"#define {p}_SIZE {self.size}")
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """The layout as a Markdown table: offset, field, size, unit, meaning."""
        rows = ["| offset | field | size | unit | meaning |", "|---:|---|---:|---|---|"]
        for f in self.fields:
            doc, unit = (t.replace("|", "\\|") for t in (f.doc, f.unit))
            rows.append(f"| {self._offsets[f.name]} | `{f.name}` | {f.size} | {unit} | {doc} |")
        return "\n".join(rows) + "\n"
