"""Time the discrete designs and the gain schedule of chapter 5.

Run:  python benchmarks/schedule.py
Prints one line per measurement (best of several repeats) and a JSON summary line:
the cost of one frozen discrete design, of building a schedule (with and without the
accuracy check against exact designs between knots), of one scheduled-gain evaluation
(what the controller pays each sample) and of one controller step.
"""

from __future__ import annotations

import os

# The matrices are 3 x 3 to 8 x 8: a multi-threaded BLAS only adds overhead, and on a
# busy machine its spinning threads make each design ~20 times slower. Measure with one
# thread unless the caller says otherwise.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import json  # noqa: E402
import timeit  # noqa: E402

import numpy as np  # noqa: E402

from unicyclist import preset  # noqa: E402
from unicyclist.controllers.reference import ScheduledController  # noqa: E402
from unicyclist.design import schedule as S  # noqa: E402
from unicyclist.design.spec import thesis_spec  # noqa: E402


def best(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    p, s = preset(), thesis_spec()
    sched = S.build_schedule(p, s, lo=0.5, hi=20.0, points=40, check=False)
    ctrl = ScheduledController(sched, s.lateral.heading_gain)
    rng = np.random.default_rng(0)
    speeds = iter(np.exp(rng.uniform(np.log(0.5), np.log(20.0), 10**7)))
    y = np.array([0.01, 0.02, 0.0])
    out = {
        "design_point_ms": 1e3 * best(lambda: S.design_point(p, 3.0, s), 50),
        "build_40_knots_ms": 1e3
        * best(lambda: S.build_schedule(p, s, lo=0.5, hi=20.0, points=40, check=False), 3),
        "build_40_knots_checked_ms": 1e3
        * best(lambda: S.build_schedule(p, s, lo=0.5, hi=20.0, points=40), 1, repeat=3),
        "polynomial_fits_1_20_ms": 1e3
        * best(lambda: S.fit_polynomials(p, np.arange(1.0, 21.0), s), 1, repeat=3),
        "eval_vector_us": 1e6 * best(lambda: sched.vector(next(speeds)), 20000),
        "eval_gains_us": 1e6 * best(lambda: sched(next(speeds)), 20000),
        "controller_step_us": 1e6 * best(lambda: ctrl.step(next(speeds), y, 0.0, 0.1), 20000),
    }
    for k, v in out.items():
        print(f"{k:>28}: {v:.3f}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
