"""What the all-or-nothing writers promise beyond the files' contents: data and folder
entries synced to disk before the rename, no file handles left open, the one-step swap
used wherever the system offers it, and refusals that name the option and the folder."""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import pytest

from unicyclist import atomic
from unicyclist.errors import OutputError


@pytest.fixture
def fsyncs(monkeypatch):
    """The file descriptors os.fsync is called on, as the paths they point at."""
    calls: list[str] = []
    real = os.fsync

    def record(fd):
        calls.append(os.readlink(f"/proc/self/fd/{fd}") if sys.platform == "linux" else str(fd))
        return real(fd)

    monkeypatch.setattr(os, "fsync", record)
    return calls


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
def test_a_file_write_syncs_the_data_and_the_folder(tmp_path, fsyncs):
    target = tmp_path / "out.txt"
    atomic.write_text(target, "hello")
    assert target.read_text() == "hello"
    assert any(".unicyclist-tmp-" in c for c in fsyncs), fsyncs  # the data, before the rename
    assert str(tmp_path) in fsyncs, fsyncs  # the folder entry, after it


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
def test_writes_leave_no_file_handle_open(tmp_path):
    before = len(os.listdir("/proc/self/fd"))
    for k in range(20):
        atomic.write_text(tmp_path / f"f{k}.txt", "x")
        with atomic.replacing(tmp_path / f"g{k}.txt") as tmp:
            Path(tmp).write_text("y")
    assert len(os.listdir("/proc/self/fd")) <= before + 1


def _system_exchanges(a: Path, b: Path) -> bool:
    """renameat2(RENAME_EXCHANGE) called here, independently of the module."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn(-100, os.fsencode(a), -100, os.fsencode(b), 2) == 0


def test_the_one_step_swap_is_used_where_the_system_has_it(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "f").write_text("A")
    (b / "g").write_text("B")
    if not _system_exchanges(a, b):  # swaps them: A is now in b
        pytest.skip("no atomic exchange of two paths on this system or file system")
    assert (b / "f").read_text() == "A"
    assert atomic._exchange(a, b) is True  # and back
    assert (a / "f").read_text() == "A" and (b / "g").read_text() == "B"


def test_a_refusal_names_the_option_and_a_few_of_the_files(tmp_path):
    for name in ("a.txt", "b.txt", "c.txt", "d.txt", "e.txt"):
        (tmp_path / name).write_text("x")
    with pytest.raises(OutputError, match=r"^--out .*\(a\.txt, b\.txt, c\.txt and 2 more\)"):
        atomic.check_target(tmp_path)
    with pytest.raises(OutputError, match=r"^--report-dir "):
        atomic.check_target(tmp_path, "--report-dir")
