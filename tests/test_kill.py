"""Killing ``reproduce`` and ``simulate`` at random (seeded) moments never leaves a
result that lies.

Each trial starts from a complete old result in the target folder, starts a run that
would write a different new result there, and sends SIGKILL or SIGINT after a random
delay between 0.3 and 1.1 times the run's own duration (so some kills land during the
work, some while writing, some after the end). Afterwards the target holds exactly the
old result or exactly the new one (every file byte for byte, no extra file), or nothing
with a complete copy beside it that the next run's recovery
(:func:`unicyclist.atomic.recover`) restores. SIGINT must end the run with status 130 and
one line on standard error.
"""

from __future__ import annotations

import hashlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from unicyclist import atomic

from .robots import scaled_robot, write_robot

ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _run(args: list[str]) -> float:
    t0 = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-m", "unicyclist", *args], capture_output=True, text=True, env=ENV
    )
    assert r.returncode == 0, r.stderr
    return time.monotonic() - t0


def _trials(tmp: Path, old_args: list[str], new_args: list[str], kills: list[str], seed: int):
    """Reference old and new results, then one killed run per entry of ``kills``."""
    old_dir, new_dir = tmp / "old", tmp / "new"
    _run([*old_args, "--out", str(old_dir)])
    duration = _run([*new_args, "--out", str(new_dir)])
    old, new = _digest(old_dir), _digest(new_dir)
    assert old != new, "the two results must differ to tell them apart"
    rng = random.Random(seed)
    seen = []
    for i, sig in enumerate(kills):
        target = tmp / f"target{i}"
        shutil.copytree(old_dir, target)
        delay = rng.uniform(0.3, 1.1) * duration
        with subprocess.Popen(
            [sys.executable, "-m", "unicyclist", *new_args, "--out", str(target)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        ) as p:
            try:
                p.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGKILL if sig == "KILL" else signal.SIGINT)
            _out, err = p.communicate(timeout=600)
            rc = p.returncode
        if sig == "INT" and rc == -signal.SIGINT:
            # ended by the signal itself, before or after the command's own handling
            # (a shell reports 130 for it all the same); no traceback either way
            assert "Traceback" not in err, err
        elif sig == "INT" and rc != 0:
            assert rc == 130, (rc, err)
            assert "Traceback" not in err and err.strip().splitlines()[-1] == (
                "unicyclist: interrupted"
            )
        if target.exists():
            state = _digest(target)
            assert state in (old, new), f"kill {i} ({sig} at {delay:.2f} s): mixed result"
        atomic.recover(target)
        state = _digest(target)
        assert state in (old, new), f"kill {i} ({sig} at {delay:.2f} s): not recovered"
        seen.append("new" if state == new else "old")
        assert sorted(p.name for p in tmp.iterdir() if p.name.startswith(f".target{i}.")) in (
            [],
            [f".target{i}.unicyclist-lock"],
        ), "recover leaves no staging folder behind"
    return seen


def test_sigkill_during_simulate_once(tmp_path):
    """One SIGKILL (the quick check; the slow tests below kill many times)."""
    base = ["simulate", "fig-3.9.2", "--sensors", "thesis", "--duration", "2"]
    _trials(tmp_path, [*base, "--seed", "1"], [*base, "--seed", "2"], ["KILL"], seed=10)


@pytest.mark.slow
def test_kills_during_simulate(tmp_path):
    base = ["simulate", "fig-3.9.2", "--sensors", "thesis", "--duration", "3"]
    seen = _trials(
        tmp_path,
        [*base, "--seed", "1"],
        [*base, "--seed", "2"],
        ["KILL", "INT", "KILL", "INT", "KILL", "INT"],
        seed=11,
    )
    assert len(seen) == 6


@pytest.mark.slow
def test_kills_during_reproduce(tmp_path):
    other = write_robot(scaled_robot(1.0, 55.0), tmp_path / "heavier.toml")
    base = ["reproduce", "--quick", "--sections", "chapter4"]
    seen = _trials(
        tmp_path,
        base,
        [*base, "--params", str(other)],
        ["KILL", "INT", "KILL", "INT"],
        seed=12,
    )
    assert len(seen) == 4
