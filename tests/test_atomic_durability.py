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
        name = os.readlink(f"/proc/self/fd/{fd}") if sys.platform == "linux" else str(fd)
        calls.append(name)
        sizes.append((name, os.fstat(fd).st_size))  # what is on its way to the disk
        return real(fd)

    sizes: list[tuple[str, int]] = []
    monkeypatch.setattr(os, "fsync", record)
    return calls, sizes


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
def test_a_file_write_syncs_the_data_and_the_folder(tmp_path, fsyncs):
    calls, sizes = fsyncs
    target = tmp_path / "out.txt"
    atomic.write_text(target, "hello")
    assert target.read_text() == "hello"
    tmp = [n for c, n in sizes if ".unicyclist-tmp-" in c]
    assert tmp and all(n == 5 for n in tmp), sizes  # all the data, at every sync
    assert str(tmp_path) in calls, calls  # the folder entry, after it


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
def test_a_replaced_file_is_synced_before_its_rename(tmp_path, fsyncs):
    calls, sizes = fsyncs
    with atomic.replacing(tmp_path / "plot.txt") as tmp:
        Path(tmp).write_text("abc")  # a writer that does not sync
    assert [n for c, n in sizes if ".unicyclist-tmp-" in c] == [3]
    assert str(tmp_path) in calls


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
def test_a_result_folder_is_synced_file_by_file(tmp_path, fsyncs):
    calls, _ = fsyncs
    with atomic.staged_folder(tmp_path / "result", "report") as stage:
        (stage / "sub").mkdir()
        (stage / "sub" / "data.csv").write_text("1,2\n")
    assert any(c.endswith("/sub/data.csv") for c in calls), calls
    assert any(c.endswith("/sub") for c in calls), calls


def test_a_failing_writer_leaves_no_temporary_file(tmp_path):
    with pytest.raises(RuntimeError), atomic.replacing(tmp_path / "out.txt") as tmp:
        Path(tmp).write_text("half")
        raise RuntimeError("writer failed")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("exchange", [True, False])
def test_replacing_a_result_leaves_only_the_result(tmp_path, monkeypatch, exchange):
    if not exchange:  # a system or file system without the one-step swap
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    for text in ("old", "new"):
        with atomic.staged_folder(tmp_path / "result", "report") as stage:
            (stage / "f.txt").write_text(text)
    assert [p.name for p in tmp_path.iterdir()] == ["result"]
    assert (tmp_path / "result" / "f.txt").read_text() == "new"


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


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc/self/fd")
@pytest.mark.parametrize("exchange", [True, False])
def test_the_folder_is_synced_after_each_rename_of_a_result(
    tmp_path, fsyncs, monkeypatch, exchange
):
    if not exchange:
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    calls, _ = fsyncs
    with atomic.staged_folder(tmp_path / "result", "report") as stage:
        (stage / "f.txt").write_text("old")
    calls.clear()
    with atomic.staged_folder(tmp_path / "result", "report") as stage:
        (stage / "f.txt").write_text("new")
    assert calls.count(str(tmp_path)) >= 2, calls  # staged -> ready, then the swap


def _folder(path: Path, text: str) -> Path:
    path.mkdir()
    (path / "f.txt").write_text(text)
    return path


def test_after_a_kill_between_the_renames_the_old_result_comes_back(tmp_path):
    target = tmp_path / "result"
    _folder(tmp_path / ".result.unicyclist-old", "old")
    assert atomic.recover(target) == "restored old"
    assert (target / "f.txt").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["result"]


def test_after_a_kill_before_the_swap_the_new_result_is_put_in_place(tmp_path):
    target = tmp_path / "result"
    _folder(tmp_path / ".result.unicyclist-ready", "new")
    _folder(tmp_path / ".result.unicyclist-old", "old")
    assert atomic.recover(target) == "restored new"
    assert (target / "f.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["result"]


def test_stale_staging_folders_and_temporary_files_are_removed(tmp_path):
    target = _folder(tmp_path / "result", "kept")
    _folder(tmp_path / ".result.unicyclist-staging-123-abcd", "half")
    (tmp_path / ".result.unicyclist-tmp-123-abcd.csv").write_text("half")
    (tmp_path / ".other.unicyclist-tmp-1.csv").write_text("another target's")
    assert atomic.recover(target) is None
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.unicyclist-tmp-1.csv", "result"]
    assert (target / "f.txt").read_text() == "kept"


def test_a_refusal_lists_three_files_without_more(tmp_path):
    for name in ("a.txt", "b.txt", "c.txt"):
        (tmp_path / name).write_text("x")
    with pytest.raises(OutputError, match=r"\(a\.txt, b\.txt, c\.txt\)"):
        atomic.check_target(tmp_path)


def test_a_result_folder_in_folders_not_made_yet(tmp_path):
    target = tmp_path / "runs" / "today" / "result"
    with atomic.staged_folder(target, "report") as stage:
        (stage / "f.txt").write_text("x")
    assert (target / "f.txt").read_text() == "x"
    assert atomic.result_kind(target) == "report"
