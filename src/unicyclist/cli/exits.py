"""Exit statuses of the command line and the guard that maps outcomes to them.

====  ===================================================================================
0     a good result
1     a result was produced, but the physics went wrong; one line on standard error says
      what: an unstable loop (``design``), a robot ``design --auto`` cannot ride, a fall
      or a station-keeping drift (``simulate``), a schedule less accurate than its
      tolerance (``schedule``), a log that cannot determine the parameters (``identify``),
      firmware whose test ride fell (``export``)
2     bad input: a file, option or value that cannot be used, an option the chosen mode
      would ignore, an output the command did not write (without ``--force``), a size
      over the memory budget (one line, no traceback, before any work)
130   interrupted (Ctrl-C, SIGINT); outputs are left as they were before the run (a
      campaign keeps the chunks it committed and resumes from them)
====  ===================================================================================

A closed standard output (``unicyclist ... | head``) ends the command quietly with the
status it would have had.
"""

from __future__ import annotations

import os
import re
import signal
import sys
from collections.abc import Callable
from typing import Any

from unicyclist.errors import UnicyclistError

__all__ = [
    "BAD_INPUT",
    "INTERRUPTED",
    "OK",
    "PHYSICS",
    "guarded",
    "one_line",
    "plain_numbers",
]

OK = 0
PHYSICS = 1
BAD_INPUT = 2
INTERRUPTED = 130


_NUMPY_REPR = re.compile(
    r"np\.(?:float|int|uint|complex)\d*\(([^()]*)\)|np\.(True|False)_|np\.str_\('([^']*)'\)"
)


def _plain(match: re.Match[str]) -> str:
    number, boolean, text = match.groups()
    if boolean is not None:
        return boolean
    if text is not None:
        return repr(text)
    try:
        return f"{float(number):g}"
    except ValueError:
        return number  # a complex number, or one numpy printed otherwise: its digits


def plain_numbers(message: str) -> str:
    """``message`` with numpy scalar reprs written as plain values: ``np.float64(7.0)``
    becomes ``7``, ``np.True_`` ``True``, ``np.str_('a')`` ``'a'``."""
    return _NUMPY_REPR.sub(_plain, message)


def one_line(message: object) -> str:
    """A message on one line (newlines of nested messages joined with '; '), numpy
    scalar reprs written as plain numbers (:func:`plain_numbers`)."""
    text = "; ".join(part.strip() for part in str(message).splitlines() if part.strip())
    return plain_numbers(text)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush cannot fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


class _Interrupt:
    """The SIGINT handler while a command runs: it remembers the signal, then raises
    ``KeyboardInterrupt`` as Python's own handler does. A library that turns the
    interrupt into another exception on its way out (matplotlib's renderer reports
    "Invalid bounding box" when Ctrl-C lands inside a draw) still ends the command as
    interrupted."""

    def __init__(self) -> None:
        self.seen = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.seen = True
        raise KeyboardInterrupt


def guarded(call: Callable[[], int | None]) -> int:
    """Run ``call`` and turn its outcome into an exit status (see the module's table)."""
    interrupt = _Interrupt()
    try:
        previous = signal.signal(signal.SIGINT, interrupt)
    except ValueError:  # not the main thread: Python's own handling stays
        previous = None
    try:
        status = int(call() or 0)
        sys.stdout.flush()
        return status
    except UnicyclistError as exc:
        if interrupt.seen:
            return _interrupted()
        print(f"unicyclist: error: {one_line(exc)}", file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:
        _silence_stdout()
        return OK
    except Exception:
        if interrupt.seen:
            return _interrupted()
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _interrupted() -> int:
    print("unicyclist: interrupted", file=sys.stderr)
    return INTERRUPTED
