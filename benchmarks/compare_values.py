"""Compare two ``values.json`` files of ``unicyclist reproduce`` row for row.

    python benchmarks/compare_values.py OLD/values.json NEW/values.json [--rtol 0]

Rows are matched by ``id``; each row's published value, computed value, tolerance and
verdict are compared (computed values exactly, or to ``--rtol``). Prints the rows that
differ, then one line of JSON: ``{"rows_old", "rows_new", "identical", "missing",
"added", "different"}``. Exit status 0 when every row is identical, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any


def _same(a: Any, b: Any, rtol: float) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y, rtol) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        if a == b or (math.isnan(a) and math.isnan(b)):
            return True
        return rtol > 0 and abs(a - b) <= rtol * max(abs(a), abs(b))
    return a == b


def compare(old: list[dict[str, Any]], new: list[dict[str, Any]], rtol: float = 0.0) -> dict:
    """Row-by-row differences between two lists of comparisons (matched by ``id``)."""
    o = {r["id"]: r for r in old}
    n = {r["id"]: r for r in new}
    different = []
    for k in o.keys() & n.keys():
        fields = [f for f in sorted(o[k].keys() | n[k].keys())
                  if not _same(o[k].get(f), n[k].get(f), rtol)]  # fmt: skip
        if fields:
            different.append({"id": k, "fields": fields})
    return {
        "rows_old": len(old),
        "rows_new": len(new),
        "order_same": [r["id"] for r in old] == [r["id"] for r in new],
        "missing": sorted(o.keys() - n.keys()),
        "added": sorted(n.keys() - o.keys()),
        "different": sorted(different, key=lambda d: d["id"]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rtol", type=float, default=0.0)
    a = ap.parse_args()
    with open(a.old, encoding="utf-8") as f:
        old = json.load(f)
    with open(a.new, encoding="utf-8") as f:
        new = json.load(f)
    res = compare(old, new, a.rtol)
    for d in res["different"]:
        print(f"{d['id']}: {', '.join(d['fields'])}")
    res["identical"] = not (res["missing"] or res["added"] or res["different"])
    print(json.dumps(res))
    return 0 if res["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
