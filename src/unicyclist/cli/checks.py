"""Checks of command-line values, made while parsing, before any work starts.

Each ``*_arg`` function is an ``argparse`` type: it turns the text into a value or
raises :class:`argparse.ArgumentTypeError`, which the parser prints in one line with
exit status 2. Output paths are checked by :func:`check_out_folder` and
:func:`check_out_file` before the computation, so that a run never does its work only
to fail at writing it.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from unicyclist.errors import OutputError, UnicyclistError
from unicyclist.seeds import parse_seed

__all__ = [
    "check_not_input",
    "check_out_file",
    "check_out_folder",
    "finite_arg",
    "nonnegative_arg",
    "positive_arg",
    "positive_int_arg",
    "seed_arg",
    "written_by_us",
]


def _number(text: str) -> float:
    t = text.strip()
    if len(t) > 64:
        raise argparse.ArgumentTypeError(f"{t[:20]}... is not a number of sensible size")
    try:
        v = float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    return v


def finite_arg(text: str) -> float:
    """A finite float."""
    return _number(text)


def positive_arg(text: str) -> float:
    """A finite float > 0."""
    v = _number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def nonnegative_arg(text: str) -> float:
    """A finite float >= 0."""
    v = _number(text)
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be zero or positive")
    return v


def positive_int_arg(text: str) -> int:
    """An integer >= 1 (at most 10**6)."""
    t = text.strip()
    if not t.lstrip("+").isdigit() or len(t) > 12:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive integer")
    v = int(t)
    if not 1 <= v <= 10**6:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer from 1 to 1000000")
    return v


def seed_arg(text: str) -> int:
    """An integer seed in [0, 2**63)."""
    try:
        return parse_seed(text)
    except UnicyclistError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_out_folder(
    path: str, option: str = "--out", *, kind: str | None = None, force: bool = False
) -> Path:
    """The absolute result folder after :func:`unicyclist.atomic.check_target`.

    ``kind`` refuses a result folder of another command; ``force`` (the user's
    ``--force``) allows replacing a folder this command did not write.
    """
    from unicyclist.atomic import check_target

    return check_target(path, option, kind=kind, force=force)


_SCAN = 2**20  # bytes read from each end of an existing file when looking for a signature


def written_by_us(path: str | Path, signature: bytes) -> bool:
    """Whether the file ``path`` holds ``signature`` in its first or last MiB (the mark
    this package puts in every file it writes: a comment, a metadata tag)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(_SCAN)
            if signature in head:
                return True
            size = os.fstat(fh.fileno()).st_size
            if size <= _SCAN:
                return False
            fh.seek(max(size - _SCAN, _SCAN - len(signature)))
            return signature in fh.read()
    except OSError:
        return False


def check_not_input(
    target: str | Path, inputs: dict[str, str | None], option: str = "--out"
) -> None:
    """Refuse an output ``target`` (a file, or a folder replaced whole) that is one of the
    command's input files or holds one: ``inputs`` maps each option (``--params``) to
    the path given, or None. Holds with ``--force`` too: an input is never replaced.

    Raises
    ------
    OutputError
        Naming the output and the input it would replace.
    """
    if not str(target).strip():
        return  # an empty name: check_out_file and check_out_folder say so
    out = Path(os.path.realpath(target))
    for flag, given in inputs.items():
        if not given:
            continue
        src = Path(os.path.realpath(given))
        if src == out or out in src.parents:
            raise OutputError(
                f"{option} {str(target)!r} would replace the {flag} file {given!r}, an input "
                "of this run; write the output elsewhere"
            )


def check_out_file(
    path: str,
    option: str = "--out",
    *,
    suffixes: tuple[str, ...] = (),
    signature: bytes | None = None,
    force: bool = False,
) -> Path:
    """Check that a single output file can be written at ``path`` (before the work).

    With ``signature``, an existing file that does not hold it (a file this command
    did not write, see :func:`written_by_us`) is refused unless ``force``.

    Raises
    ------
    OutputError
        When the name has a wrong suffix, names a folder, is a file this command did not
        write, or its folder is not writable.
    """
    raw = str(path)
    if not raw.strip():
        raise OutputError(f"{option} is empty; give a file name")
    target = Path(os.path.abspath(raw))
    if suffixes and target.suffix.lower() not in suffixes:
        raise OutputError(f"{option} {raw!r}: the file name must end in {' or '.join(suffixes)}")
    if target.is_dir():
        raise OutputError(f"{option} {raw!r} is a folder; give a file name")
    if target.exists() and not target.is_file():
        raise OutputError(f"{option} {raw!r} exists and is not a regular file")
    if target.exists() and not os.access(target, os.W_OK):
        raise OutputError(f"{option} {raw!r} is not writable")
    if signature is not None and target.exists() and not force:
        if not written_by_us(target, signature):
            raise OutputError(
                f"{option} {raw!r} is a file this command did not write; give a new file "
                "name, or --force to replace it"
            )
    anc = target.parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f"{option} {raw!r}: {anc} is not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {raw!r}: the folder {anc} is not writable")
    return target
