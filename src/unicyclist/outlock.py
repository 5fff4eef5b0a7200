"""One writer per output: a lock file beside each output folder or file.

A run that writes a result folder or file holds :func:`output_lock` on it from before
its work starts until the result is in place. A second run into the same target, from
this process or another, is refused at once with :class:`unicyclist.errors.OutputBusy`
(the command line prints it in one line, exit status 2) instead of mixing its files
with the first run's. The lock is ``.NAME.unicyclist-lock`` in the target's folder,
held by the operating system (``filelock``), so it is released when its holder dies,
even by SIGKILL.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from unicyclist.errors import OutputBusy, OutputError

__all__ = ["lock_path", "output_lock"]


def lock_path(target: str | Path) -> Path:
    """Where the lock of ``target`` lies: ``.NAME.unicyclist-lock`` beside it."""
    t = Path(os.path.abspath(target))
    return t.with_name(f".{t.name}.unicyclist-lock")


@contextlib.contextmanager
def output_lock(target: str | Path, *, timeout: float = 0.0) -> Iterator[Path]:
    """Hold the lock of ``target`` (waiting at most ``timeout`` seconds).

    Creates the target's parent folders when needed.

    Raises
    ------
    OutputBusy
        When another run holds the lock (the message names the target).
    OutputError
        When the lock file cannot be made.
    """
    from filelock import FileLock, Timeout

    path = lock_path(target)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot write in {str(path.parent)!r}: {exc.strerror}") from None
    lock = FileLock(str(path), timeout=timeout)
    try:
        lock.acquire()
    except Timeout:
        raise OutputBusy(
            f"{str(target)!r} is being written by another unicyclist run (lock {path}); "
            "wait for it to finish or choose another output"
        ) from None
    except OSError as exc:
        raise OutputError(f"cannot make the lock file {str(path)!r}: {exc.strerror}") from None
    try:
        yield path
    finally:
        lock.release()
