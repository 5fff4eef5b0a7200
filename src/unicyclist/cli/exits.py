"""Exit statuses of the command line and the guard that maps outcomes to them.

====  ===================================================================================
0     a good result
1     a result was produced, but the physics went wrong: an unstable loop, a fall, an
      inaccurate schedule; one line on standard error says what (``FELL: ...``)
2     bad input: a file, option or value that cannot be used (one line, no traceback)
130   interrupted (Ctrl-C, SIGINT); outputs are left as they were before the run
====  ===================================================================================

A closed standard output (``unicyclist ... | head``) ends the command quietly with the
status it would have had.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from unicyclist.errors import UnicyclistError

__all__ = ["BAD_INPUT", "INTERRUPTED", "OK", "PHYSICS", "guarded", "one_line"]

OK = 0
PHYSICS = 1
BAD_INPUT = 2
INTERRUPTED = 130


def one_line(message: object) -> str:
    """A message on one line (newlines of nested messages joined with '; ')."""
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush cannot fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def guarded(call: Callable[[], int | None]) -> int:
    """Run ``call`` and turn its outcome into an exit status (see the module's table)."""
    try:
        status = int(call() or 0)
        sys.stdout.flush()
        return status
    except UnicyclistError as exc:
        print(f"unicyclist: error: {one_line(exc)}", file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        print("unicyclist: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return OK
