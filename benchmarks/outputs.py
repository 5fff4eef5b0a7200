"""Cost of trustworthy outputs: refusing bad input, and writing a result folder whole.

Run:  python benchmarks/outputs.py
Measures (best of several repeats):

- ``refuse_*_s``: wall time of the command line from start to its exit-2 refusal of a
  bad ``--duration`` and of an ``--out`` that is a file (the checks run before any
  computation; the time is the interpreter's start and the imports);
- ``write_direct_s`` / ``write_staged_s``: writing one simulation's four files straight
  into a folder versus staged beside it, synced and swapped in (unicyclist.atomic);
- ``swap_s``: the staging, sync and renames alone for a folder of 50 files of 100 kB.

Ends with one line of JSON.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

from unicyclist import atomic, preset
from unicyclist.design.spec import thesis_spec
from unicyclist.sim import scenarios


def best(fn, number: int = 1, repeat: int = 5) -> float:  # type: ignore[no-untyped-def]
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def cli_seconds(*args: str) -> float:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "unicyclist", *args], capture_output=True, env=env)
    dt = time.perf_counter() - t0
    assert r.returncode == 2, r.stderr
    return dt


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    (tmp / "file.txt").write_text("x")
    refuse_duration = min(cli_seconds("simulate", "fig-3.6.7", "--duration", "-1")
                          for _ in range(3))  # fmt: skip
    refuse_out = min(cli_seconds("simulate", "fig-3.6.7", "--out", str(tmp / "file.txt"))
                     for _ in range(3))  # fmt: skip
    print(f"refuse --duration -1: {refuse_duration:.2f} s; --out FILE: {refuse_out:.2f} s")

    result = scenarios.run("fig-3.9.2", preset("thesis"), thesis_spec(), duration=6.0)

    def direct() -> None:
        d = tmp / "direct"
        d.mkdir(exist_ok=True)
        result.to_csv(d / "data.csv")
        result.to_netcdf(d / "data.nc")
        result.write_events(d / "events.json")

    def staged() -> None:
        with atomic.staged_folder(tmp / "staged", "simulate") as s:
            result.to_csv(s / "data.csv")
            result.to_netcdf(s / "data.nc")
            result.write_events(s / "events.json")

    t_direct, t_staged = best(direct), best(staged)
    print(f"write one result: direct {t_direct * 1e3:.1f} ms, staged {t_staged * 1e3:.1f} ms")
    blob = os.urandom(100_000)

    def swap() -> None:
        with atomic.staged_folder(tmp / "many", "test") as s:
            for i in range(50):
                (s / f"f{i}.bin").write_bytes(blob)

    t_swap = best(swap)
    print(f"stage, sync and swap 50 x 100 kB: {t_swap * 1e3:.1f} ms")
    print(
        json.dumps(
            {
                "benchmark": "outputs",
                "refuse_duration_s": round(refuse_duration, 3),
                "refuse_out_file_s": round(refuse_out, 3),
                "write_direct_s": round(t_direct, 4),
                "write_staged_s": round(t_staged, 4),
                "swap_50_files_s": round(t_swap, 4),
            }
        )
    )


if __name__ == "__main__":
    main()
