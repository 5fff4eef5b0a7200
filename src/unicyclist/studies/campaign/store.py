"""The campaign folder: one writer at a time, chunks committed atomically, parts checked.

A folder holds ``campaign.json`` (:meth:`CampaignSpec.identity`: everything the runs
depend on, firmware bytes and package version included), ``spec.toml`` (the spec as run),
the marker of :mod:`unicyclist.atomic` (kind ``campaign``) and ``runs.parquet/`` with one
file per chunk, ``part-NNNNNN.parquet``, written atomically
(:func:`unicyclist.atomic.write_bytes`) and stamped with the campaign's key. On resume
:meth:`CampaignStore.scan` checks every part: a part that cannot be read, holds other run
ids or columns, or belongs to another campaign is named and recomputed; a file that is not
one of this campaign's parts is named and left out. No run is ever counted twice.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unicyclist import atomic
from unicyclist.errors import OutputError
from unicyclist.studies.campaign.runs import ROW_FIELDS
from unicyclist.studies.campaign.spec import CampaignError, CampaignSpec

__all__ = ["KIND", "CampaignStore", "Scan"]

KIND = "campaign"
"""The result kind in a campaign folder's marker (:data:`unicyclist.atomic.MARKER`)."""

_PART = re.compile(r"part-(\d{6,})\.parquet")
_KEY = b"unicyclist.campaign"
_OWN_FILES = ("spec.toml", "campaign.json", "summary.json", "index.html")


@dataclass
class Scan:
    """What a campaign folder's ``runs.parquet/`` holds for a spec."""

    done: set[int] = field(default_factory=set)
    """Chunks whose part is complete and this campaign's."""
    corrupt: dict[int, str] = field(default_factory=dict)
    """Chunk -> why its part cannot be used (it is recomputed)."""
    stray: list[str] = field(default_factory=list)
    """Files that are no part of this campaign (left out, never counted)."""


class CampaignStore:
    """A campaign folder: one writer at a time, chunks committed atomically."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.parts = self.out / "runs.parquet"

    @contextmanager
    def writer(self) -> Iterator[CampaignStore]:
        """Hold the folder's lock (another campaign writing there is an error)."""
        from filelock import FileLock, Timeout

        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CampaignError(f"cannot create campaign folder {str(self.out)!r}: {exc}") from None
        lock = FileLock(str(self.out / ".lock"))
        try:
            lock.acquire(timeout=0)
        except Timeout:
            raise CampaignError(
                f"another campaign is writing to {str(self.out)!r}; wait for it or use "
                "another --out"
            ) from None
        try:
            for stale in self.parts.glob(".part-*"):  # temporary files of a killed writer
                if "tmp-" in stale.name:
                    stale.unlink(missing_ok=True)
            yield self
        finally:
            lock.release()

    def part(self, c: int) -> Path:
        return self.parts / f"part-{c:06d}.parquet"

    def _part_files(self) -> dict[int, Path]:
        found: dict[int, Path] = {}
        if self.parts.is_dir():
            for p in self.parts.iterdir():
                m = _PART.fullmatch(p.name)
                if m and p.is_file():
                    found[int(m.group(1))] = p
        return found

    def committed(self) -> set[int]:
        """Chunks with a part file (unchecked; :meth:`scan` checks them)."""
        return set(self._part_files())

    # -------------------------------------------------------------- identity

    def identity(self) -> dict[str, Any] | None:
        """The recorded ``campaign.json`` (None in a new folder)."""
        path = self.out / "campaign.json"
        if not path.exists():
            return None
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise CampaignError(f"cannot read {str(path)!r}: {exc}") from None
        if not isinstance(old, dict):
            raise CampaignError(f"{str(path)!r} is not a campaign record (not a JSON table)")
        return old

    def check_identity(self, spec: CampaignSpec, *, restart: bool = False) -> None:
        """Record the campaign in a new folder; refuse a folder holding another one
        (saying what changed), or with ``restart`` discard its runs and start anew."""
        ident = json.loads(json.dumps(spec.identity()))
        old = self.identity()
        if old is not None and old == ident:
            return
        if old is not None and not restart:
            raise CampaignError(
                f"{str(self.out)!r} holds a different campaign ({_first_difference(old, ident)}); "
                "rerun its own spec to resume it, use another --out, or --restart to discard "
                "its runs"
            )
        if old is not None:
            for p in self._part_files().values():
                p.unlink(missing_ok=True)
            for name in ("summary.json", "index.html"):
                (self.out / name).unlink(missing_ok=True)
        # the marker first: a folder interrupted here is still this command's own
        atomic.write_text(self.out / atomic.MARKER, json.dumps({"kind": KIND}) + "\n")
        atomic.write_text(self.out / "spec.toml", spec.to_toml())
        atomic.write_text(self.out / "campaign.json", json.dumps(ident, indent=1, sort_keys=True))

    # -------------------------------------------------------------- parts

    def commit(self, c: int, columns: dict[str, Any], key: str = "") -> None:
        """Write one chunk's rows atomically, stamped with the campaign's key."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(columns).replace_schema_metadata({_KEY: key.encode(), b"chunk": str(c)})
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf, compression="zstd")
        try:
            atomic.write_bytes(self.part(c), buf.getvalue().to_pybytes())
        except OutputError as exc:
            raise CampaignError(str(exc)) from None

    def _check_part(self, spec: CampaignSpec, c: int, path: Path) -> str | None:
        """Why the part of chunk ``c`` cannot be used, or None."""
        import numpy as np
        import pyarrow.parquet as pq

        try:
            pf = pq.ParquetFile(path)
            meta = pf.schema_arrow.metadata or {}
            ids = pf.read(columns=["run_id"]).column("run_id").to_numpy()
        except Exception as exc:  # pyarrow raises many kinds for a damaged file
            return f"cannot be read ({type(exc).__name__}: {str(exc)[:80]})"
        if meta.get(_KEY, b"").decode(errors="replace") != spec.key:
            return "belongs to another campaign"
        want = ["run_id", "seed", *spec.varied, *ROW_FIELDS]
        if sorted(pf.schema_arrow.names) != sorted(want):
            return "has other columns"
        lo, hi = spec.chunk_range(c)
        if ids.size != hi - lo or not np.array_equal(ids, np.arange(lo, hi)):
            return f"does not hold exactly runs {lo}..{hi - 1}"
        return None

    def scan(self, spec: CampaignSpec) -> Scan:
        """Check every file of ``runs.parquet/`` against ``spec`` (see the module)."""
        s = Scan()
        files = self._part_files()
        for c, p in sorted(files.items()):
            if c >= spec.chunks:
                s.stray.append(p.name)
                continue
            why = self._check_part(spec, c, p)
            if why is None:
                s.done.add(c)
            else:
                s.corrupt[c] = why
        named = {p.name for p in files.values()}
        if self.parts.is_dir():
            s.stray += sorted(
                p.name
                for p in self.parts.iterdir()
                if p.name not in named and not p.name.startswith(".")
            )
        return s

    def read(self, columns: list[str] | None = None) -> Any:
        """The dataset as a pandas DataFrame sorted by run_id (this campaign's parts only:
        files beyond its chunks or under other names are left out).

        Raises
        ------
        CampaignError
            For a folder without runs, or parts that hold the same run twice.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        files = self._part_files()
        ident = self.identity() or {}
        runs, chunk = ident.get("runs"), ident.get("chunk")
        if isinstance(runs, int) and isinstance(chunk, int) and chunk > 0:
            files = {c: p for c, p in files.items() if c < -(-runs // chunk)}
        if not files:
            raise CampaignError(f"{str(self.out)!r} holds no committed runs")
        try:
            tables = [pq.read_table(files[c], columns=columns) for c in sorted(files)]
        except Exception as exc:  # a damaged part: say which campaign folder
            raise CampaignError(
                f"{str(self.parts)!r}: a part cannot be read ({exc}); rerun "
                "the campaign to recompute it"
            ) from None
        df = pa.concat_tables(tables).to_pandas()
        if "run_id" in df and not df["run_id"].is_unique:
            raise CampaignError(
                f"{str(self.parts)!r} holds some runs twice; rerun the "
                "campaign to recompute its damaged parts"
            )
        return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def _first_difference(a: Any, b: Any, path: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}{k} only in {'the new spec' if k in b else 'the folder'}"
            if a[k] != b[k]:
                if not path and k == "firmware":
                    return "the firmware files changed since it started"
                if not path and k == "version":
                    return f"unicyclist version: {a[k]!r} there, {b[k]!r} now"
                return _first_difference(a[k], b[k], f"{path}{k}.")
    return f"{path.rstrip('.')}: {a!r} there, {b!r} now"
