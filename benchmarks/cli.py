"""Latency of the command line: ``--help`` and a design, against a bare interpreter.

    python benchmarks/cli.py [--repeat N]

Runs each command ``N`` times (default 7) in a fresh interpreter with this checkout's
``src`` first on the path and takes the median wall time:

* ``python -c pass`` (``python_startup_s``);
* ``unicyclist --help`` and ``unicyclist COMMAND --help`` for every command
  (``help_s``: the slowest of their medians);
* ``unicyclist design`` (``design_s``: a full design of the thesis robot, printed).

The last line is JSON ``{"help_s", "python_startup_s", "design_s", "help_over_startup_s",
"per_command"}``. The target is ``help_s - python_startup_s <= 0.3`` s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _median_time(cmd: list[str], repeat: int) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=False)  # fmt: skip
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    from unicyclist.cli import COMMANDS

    py = sys.executable
    startup = _median_time([py, "-c", "pass"], a.repeat)
    per = {"(none)": _median_time([py, "-m", "unicyclist", "--help"], a.repeat)}
    for name in COMMANDS:
        per[name] = _median_time([py, "-m", "unicyclist", name, "--help"], a.repeat)
    design = _median_time([py, "-m", "unicyclist", "design"], max(1, a.repeat // 2))
    help_s = max(per.values())
    for k, v in per.items():
        print(f"unicyclist {k if k != '(none)' else ''} --help: {v:.3f} s")
    print(f"python -c pass: {startup:.3f} s; unicyclist design: {design:.3f} s")
    print(
        json.dumps(
            {
                "help_s": round(help_s, 4),
                "python_startup_s": round(startup, 4),
                "design_s": round(design, 4),
                "help_over_startup_s": round(help_s - startup, 4),
                "per_command": {k: round(v, 4) for k, v in per.items()},
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
