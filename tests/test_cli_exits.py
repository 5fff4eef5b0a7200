"""The command line's exit statuses and messages (unicyclist.cli.exits): what each outcome
returns and how a message reads."""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist.cli import exits
from unicyclist.errors import SimulationError, UnicyclistError


def test_the_statuses_are_the_documented_numbers():
    assert (exits.OK, exits.PHYSICS, exits.BAD_INPUT, exits.INTERRUPTED) == (0, 1, 2, 130)


@pytest.mark.parametrize(("returned", "status"), [(None, 0), (0, 0), (1, 1), (2, 2)])
def test_a_call_s_own_status_is_passed_on(returned, status, capsys):
    assert exits.guarded(lambda: returned) == status
    assert capsys.readouterr().err == ""


def test_an_error_of_the_package_is_one_line_and_status_2(capsys):
    def bad():
        raise SimulationError("duration = np.float64(-1.0) s\nmust be positive")

    assert exits.guarded(bad) == exits.BAD_INPUT
    assert capsys.readouterr().err == "unicyclist: error: duration = -1 s; must be positive\n"


def test_ctrl_c_is_130_and_a_closed_pipe_ends_quietly(capsys, monkeypatch):
    def interrupted():
        raise KeyboardInterrupt

    assert exits.guarded(interrupted) == exits.INTERRUPTED
    assert capsys.readouterr().err == "unicyclist: interrupted\n"
    silenced = []
    monkeypatch.setattr(exits, "_silence_stdout", lambda: silenced.append(True))

    def closed():
        raise BrokenPipeError

    assert exits.guarded(closed) == exits.OK and silenced == [True]


def test_an_error_outside_the_package_is_not_swallowed():
    def bug():
        raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):
        exits.guarded(bug)
    assert issubclass(SimulationError, UnicyclistError)


@pytest.mark.parametrize(
    ("text", "plain"),
    [
        ("T = np.float64(0.01) s", "T = 0.01 s"),
        ("n = np.int64(3)", "n = 3"),
        ("flag np.True_ and np.False_", "flag True and False"),
        ("name np.str_('phi')", "name 'phi'"),
        ("z = np.complex128(1+2j)", "z = 1+2j"),  # its digits as numpy printed them
        ("x = np.float32(2.5), y = np.float64(1e-07)", "x = 2.5, y = 1e-07"),
        ("no numpy here: 7.0", "no numpy here: 7.0"),
    ],
)
def test_numpy_reprs_read_as_plain_values(text, plain):
    assert exits.plain_numbers(text) == plain
    assert exits.plain_numbers(text) == exits.one_line(text)


def test_one_line_joins_the_lines_of_nested_messages():
    assert exits.one_line("first\n  second  \n\nthird") == "first; second; third"
    assert exits.one_line(ValueError(f"a = {np.float64(3.0)!r}")) == "a = 3"


def test_a_reader_that_stops_early_ends_the_command_quietly_with_its_status():
    """``unicyclist ... | head`` closes the pipe: the command's output fails to flush, it
    ends with status 0 and no "Exception ignored" noise at the interpreter's exit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import unicyclist

    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(unicyclist.__file__).resolve().parents[1])
    env.pop("PYTHONUNBUFFERED", None)  # a pipe's output is buffered, as for a user
    code = (
        "import sys, time; from unicyclist.cli.exits import guarded; time.sleep(0.3); "
        "sys.exit(guarded(lambda: print('x' * 100)))"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before the command writes
    with p.stderr:
        err = p.stderr.read().decode()
    assert p.wait() == 0 and err == ""


def test_ctrl_c_that_a_library_turns_into_another_error_is_still_an_interrupt(capsys):
    """Ctrl-C inside matplotlib's renderer comes out as "ValueError: Invalid bounding
    box"; the command still ends as interrupted (130, one line, no traceback), and a bug
    without a Ctrl-C is not hidden."""
    import os
    import signal

    def draw():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):  # the handler runs at the next bytecode
                pass
        except KeyboardInterrupt:
            raise ValueError("Invalid bounding box") from None

    assert exits.guarded(draw) == exits.INTERRUPTED
    assert capsys.readouterr().err == "unicyclist: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored

    def bug():
        raise ValueError("Invalid bounding box")

    with pytest.raises(ValueError):
        exits.guarded(bug)
