"""Helpers of the hostile-input test files of each command (tests/test_cli_*.py)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

SRC = str(Path(__file__).resolve().parent.parent / "src")


@dataclass
class Res:
    rc: int
    out: str
    err: str


def cli(*args: str) -> Res:
    """``unicyclist ARGS`` in this process (argparse's exit caught)."""
    from unicyclist.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(args))
        except SystemExit as exc:
            rc = int(exc.code or 0)
    return Res(rc, out.getvalue(), err.getvalue())


def subcli(*args: str, cwd: str | Path | None = None, timeout: float = 120) -> Res:
    """``unicyclist ARGS`` in a fresh interpreter, bounded by ``timeout`` (for inputs that
    could hang this process: a FIFO, an endless device)."""
    env = {**os.environ, "PYTHONPATH": SRC}
    r = subprocess.run(
        [sys.executable, "-m", "unicyclist", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=env,
    )
    return Res(r.returncode, r.stdout, r.stderr)


def bad_input(res: Res, *fragments: str) -> str:
    """Assert exit 2 with one line on standard error naming ``fragments``; the line."""
    assert res.rc == 2, (res.rc, res.err[-2000:])
    lines = res.err.strip().splitlines()
    assert len(lines) == 1, res.err
    line = lines[0]
    assert line.startswith("unicyclist: error: "), line
    assert "Traceback" not in res.err and "np.float" not in line and "np.int" not in line
    for f in fragments:
        assert f in line, (f, line)
    return line


def interrupted(res: Res) -> None:
    """Assert the exit of a Ctrl-C: status 130, one line, no traceback."""
    assert res.rc == 130, (res.rc, res.err[-2000:])
    assert res.err.strip() == "unicyclist: interrupted", res.err


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path
