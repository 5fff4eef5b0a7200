"""Time the linear models, the continuous designs and the report's chapters 3 and 4.

Run:  python benchmarks/design.py
Prints one line per measurement (best of several repeats) and a JSON summary line.
"""

from __future__ import annotations

import json
import tempfile
import timeit

from unicyclist import linear, preset
from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.spec import thesis_spec
from unicyclist.report.build import build_report


def best(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    p, s = preset(), thesis_spec()
    out = {
        "full_model_ms": 1e3 * best(lambda: linear.full(p, 2.0, 1.0), 200),
        "longitudinal_design_ms": 1e3 * best(lambda: design_longitudinal(p, s.longitudinal), 20),
        "lateral_design_ms": 1e3 * best(lambda: design_lateral(p, s.lateral), 20),
    }
    with tempfile.TemporaryDirectory() as d:
        out["report_ch3_ch4_s"] = best(
            lambda: build_report(d, p, s, sections=["chapter3", "chapter4"]), 1, repeat=2
        )
    for k, v in out.items():
        print(f"{k:>24}: {v:.3f}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
