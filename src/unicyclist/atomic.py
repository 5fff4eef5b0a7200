"""All-or-nothing outputs: atomic file writes and result folders swapped in whole.

A single file is written under a temporary name in its own folder, flushed, fsynced and
renamed over the target (:func:`write_bytes`, :func:`write_text`, :func:`replacing`), so
a reader sees the complete old file or the complete new one, never a part.

A result made of several files (a report, a simulation's folder) is built in a staging
folder beside the target (:func:`staged_folder`). Once every file is written and
synced, the staging folder is renamed ``.NAME.unicyclist-ready`` (complete) and
exchanged with the target in one atomic step where the system allows it (Linux
``renameat2``); elsewhere the old target is renamed ``.NAME.unicyclist-old`` and the
ready folder renamed to the target. A kill can land between two of these renames; the
next writer of the target calls :func:`recover` first, which puts the complete copy back
under the target's name and removes leftovers. So at every instant the target holds a
complete old or a complete new result, or (between two renames, where no atomic
exchange exists) nothing and a complete copy beside it that :func:`recover` restores.

Every result folder holds a marker file :data:`MARKER`; :func:`check_target` refuses to
replace a folder without one, so that ``--out`` never swaps away a user's own folder.

The writer must hold the target's lock (:mod:`unicyclist.outlock`) around
:func:`recover` and :func:`staged_folder`: the fixed names beside the target assume one
writer at a time.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

from unicyclist.errors import OutputError

__all__ = [
    "MARKER",
    "check_target",
    "is_result_folder",
    "recover",
    "replacing",
    "result_kind",
    "staged_folder",
    "write_bytes",
    "write_text",
]

MARKER = ".unicyclist-result"
"""File inside every result folder: JSON with the kind of result (``report``, ...)."""

_READY = ".unicyclist-ready"
_OLD = ".unicyclist-old"
_STAGING = ".unicyclist-staging-"
_TMP = ".unicyclist-tmp-"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return  # platforms without directory handles
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def _tmp_name(path: Path) -> Path:
    # ends in the target's suffix, for writers that choose the format by it
    tag = f"{os.getpid()}-{secrets.token_hex(4)}"
    return path.with_name(f".{path.name}{_TMP}{tag}{path.suffix}")


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success sync it and rename it over
    ``path``. For writers that take a file name (matplotlib, pandas, xarray).

    Raises
    ------
    OutputError
        When the folder cannot be written (the message names the file).
    """
    target = Path(path)
    tmp = _tmp_name(target)
    try:
        yield tmp
        if not tmp.exists():
            raise OutputError(f"{target}: the writer produced no file")
        _fsync_file(tmp)
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary name, fsync, rename)."""
    target = Path(path)
    with replacing(target) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return target


def write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def _beside(target: Path, suffix: str) -> Path:
    return target.with_name(f".{target.name}{suffix}")


def is_result_folder(path: str | Path) -> bool:
    """Whether ``path`` is a folder written by :func:`staged_folder`."""
    return (Path(path) / MARKER).is_file()


def result_kind(path: str | Path) -> str | None:
    """The kind recorded in a result folder's marker, or None (no marker, unreadable)."""
    try:
        kind = json.loads((Path(path) / MARKER).read_text(encoding="utf-8")).get("kind")
    except (OSError, ValueError, AttributeError):
        return None
    return kind if isinstance(kind, str) else None


def _listing(folder: Path, most: int = 3) -> str:
    names = sorted(p.name for p in folder.iterdir())
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def check_target(
    path: str | Path, what: str = "--out", *, kind: str | None = None, force: bool = False
) -> Path:
    """Check, before any work, that a result folder can be written at ``path``.

    The target may be absent (its nearest existing ancestor must be a writable folder),
    an empty folder, or a folder written before by this package (of the same ``kind``
    when one is given). Any other folder is refused, naming what is in it, unless
    ``force`` is true. Returns the absolute path.

    Raises
    ------
    OutputError
        Naming the path and what is wrong with it.
    """
    raw = str(path)
    if not raw.strip():
        raise OutputError(f"{what} is empty; give a folder name")
    target = Path(os.path.abspath(raw))
    if target.parent == target:
        raise OutputError(f"{what} {raw!r}: cannot replace the root folder")
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            raise OutputError(f"{what} {raw!r} exists and is not a folder")
        if target.is_symlink():
            raise OutputError(f"{what} {raw!r} is a symbolic link; give the folder itself")
        if not force and any(target.iterdir()):
            if not is_result_folder(target):
                raise OutputError(
                    f"{what} {raw!r} holds files this command did not write "
                    f"({_listing(target)}); give a new or empty folder, or --force"
                )
            found = result_kind(target)
            if kind is not None and found != kind:
                raise OutputError(
                    f"{what} {raw!r} holds a {found or 'unknown'} result, not a {kind} "
                    "result; give a new or empty folder, or --force"
                )
    anc = target.parent
    while not anc.exists():
        if anc.is_symlink():
            raise OutputError(f"{what} {raw!r}: {anc} is a broken symbolic link")
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f"{what} {raw!r}: {anc} is not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {raw!r}: the folder {anc} is not writable")
    return target


def recover(path: str | Path) -> str | None:
    """Finish or undo a swap that a kill interrupted; remove stale staging folders.

    Returns what was done (``"restored new"``, ``"restored old"``) or None. Call with
    the target's lock held.
    """
    target = Path(os.path.abspath(path))
    parent = target.parent
    if not parent.is_dir():
        return None
    ready, old = _beside(target, _READY), _beside(target, _OLD)
    done = None
    if not target.exists():
        if ready.is_dir():
            os.rename(ready, target)
            done = "restored new"
        elif old.is_dir():
            os.rename(old, target)
            done = "restored old"
        if done:
            _fsync_dir(parent)
    for leftover in (ready, old):
        if leftover.exists():
            shutil.rmtree(leftover, ignore_errors=True)
    prefix = f".{target.name}{_STAGING}"
    tmp_prefix = f".{target.name}{_TMP}"
    for p in parent.iterdir():
        if p.name.startswith(prefix):
            shutil.rmtree(p, ignore_errors=True)
        elif p.name.startswith(tmp_prefix):
            with contextlib.suppress(OSError):
                p.unlink()
    return done


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM during the renames (delivered right after)."""
    held = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``).

    Returns False where the system or the file system cannot (the caller then renames
    twice, and :func:`recover` covers the instant between)."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0


def _sync_tree(root: Path) -> None:
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            _fsync_file(Path(dirpath) / f)
        _fsync_dir(Path(dirpath))


@contextlib.contextmanager
def staged_folder(path: str | Path, kind: str) -> Iterator[Path]:
    """Build a result folder beside ``path`` and swap it in whole on success.

    Yields the staging folder to write into. When the ``with`` block ends normally the
    staging folder (with a :data:`MARKER` naming ``kind``) replaces ``path``; when it
    raises (an error, an interrupt) the staging folder is deleted and ``path`` is left
    as it was. Call :func:`check_target` before, and hold the target's lock.

    Raises
    ------
    OutputError
        When the staging folder cannot be made or the swap fails (naming the folder).
    """
    target = Path(os.path.abspath(path))
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = target.with_name(f".{target.name}{_STAGING}{os.getpid()}-{secrets.token_hex(4)}")
        stage.mkdir()
    except OSError as exc:
        raise OutputError(f"cannot write the folder {str(target)!r}: {exc.strerror}") from None
    try:
        yield stage
        (stage / MARKER).write_text(json.dumps({"kind": kind}) + "\n", encoding="utf-8")
        _sync_tree(stage)
        ready, old = _beside(target, _READY), _beside(target, _OLD)
        with _signals_held():
            os.rename(stage, ready)
            _fsync_dir(target.parent)
            if target.exists() and _exchange(ready, target):
                # one atomic step: the target is the new result, ready holds the old one
                _fsync_dir(target.parent)
                shutil.rmtree(ready, ignore_errors=True)
            else:
                if target.exists():
                    os.rename(target, old)
                os.rename(ready, target)
                _fsync_dir(target.parent)
        shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise OutputError(f"cannot write the folder {str(target)!r}: {exc.strerror}") from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
