"""All-or-nothing outputs (unicyclist.atomic) and one writer per output (unicyclist.outlock).

The invariant: at every instant a target holds a complete old or a complete new result,
or (between two renames of a swap) nothing, with a complete copy beside it that
:func:`unicyclist.atomic.recover` restores. A kill is simulated by making the k-th
file-system call of a write fail, for every k.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unicyclist import atomic
from unicyclist.errors import OutputBusy, OutputError
from unicyclist.outlock import lock_path, output_lock


class Killed(BaseException):
    """Stands for SIGKILL: nothing after it runs, no cleanup of ours either."""


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != atomic.MARKER
    }


def _write_result(target: Path, files: dict[str, bytes]) -> None:
    with atomic.staged_folder(target, "test") as stage:
        for name, data in files.items():
            (stage / name).parent.mkdir(parents=True, exist_ok=True)
            (stage / name).write_bytes(data)


def _killing(monkeypatch, k: int, exchange: bool) -> None:
    """Make the k-th rename, exchange or rmtree the moment the process dies; without
    ``exchange`` the system is one without an atomic exchange of two paths."""
    calls = {"n": 0}
    real_rename, real_rmtree, real_exchange = os.rename, atomic.shutil.rmtree, atomic._exchange

    def tick() -> None:  # from the k-th call on, nothing runs
        calls["n"] += 1
        if calls["n"] >= k:
            raise Killed

    def rename(a, b):  # type: ignore[no-untyped-def]
        tick()
        return real_rename(a, b)

    def rmtree(p, *a, **kw):  # type: ignore[no-untyped-def]
        tick()
        return real_rmtree(p, *a, **kw)

    def swap(a, b):  # type: ignore[no-untyped-def]
        tick()
        return real_exchange(a, b) if exchange else False

    monkeypatch.setattr(atomic.os, "rename", rename)
    monkeypatch.setattr(atomic.shutil, "rmtree", rmtree)
    monkeypatch.setattr(atomic, "_exchange", swap)


files = st.dictionaries(
    st.sampled_from(["a.txt", "b.png", "figures/c.png", "values.json"]),
    st.binary(min_size=0, max_size=64),
    min_size=1,
)


@pytest.mark.parametrize("exchange", [True, False])
@pytest.mark.parametrize("k", range(1, 8))
@settings(max_examples=5)
@given(old=files, new=files)
def test_kill_at_any_step_of_a_swap_leaves_old_or_new(tmp_path_factory, old, new, k, exchange):
    root = tmp_path_factory.mktemp("swap")
    target = root / "result"
    _write_result(target, old)
    mp = pytest.MonkeyPatch()
    try:
        _killing(mp, k, exchange)
        try:
            _write_result(target, new)
            killed = False
        except Killed:
            killed = True
    finally:
        mp.undo()
    if target.exists():
        assert _tree(target) in (old, new)
    atomic.recover(target)
    assert _tree(target) in (old, new)
    if not killed:
        assert _tree(target) == new
    assert [p.name for p in root.iterdir()] == ["result"], "no leftovers after recover"


def test_atomic_exchange_swaps_two_folders(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "f").write_text("A")
    if not atomic._exchange(a, b):
        pytest.skip("no atomic exchange of two paths on this system")
    assert (b / "f").read_text() == "A" and not (a / "f").exists()


def test_an_error_inside_leaves_the_old_result(tmp_path):
    target = tmp_path / "r"
    _write_result(target, {"a": b"old"})
    with pytest.raises(RuntimeError), atomic.staged_folder(target, "test") as stage:
        (stage / "a").write_bytes(b"half")
        raise RuntimeError("simulated failure")
    assert _tree(target) == {"a": b"old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_an_interrupt_inside_leaves_the_old_result(tmp_path):
    target = tmp_path / "r"
    _write_result(target, {"a": b"old"})
    with pytest.raises(KeyboardInterrupt), atomic.staged_folder(target, "test") as stage:
        (stage / "a").write_bytes(b"half")
        raise KeyboardInterrupt
    assert _tree(target) == {"a": b"old"}


@given(old=st.binary(max_size=200), new=st.binary(max_size=200), k=st.integers(0, 2))
def test_single_file_write_is_old_or_new(tmp_path_factory, old, new, k):
    root = tmp_path_factory.mktemp("file")
    path = root / "f.bin"
    atomic.write_bytes(path, old)
    real = os.replace
    calls = {"n": 0}

    def replace(a, b):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == k:
            raise Killed
        return real(a, b)

    mp = pytest.MonkeyPatch()
    mp.setattr(atomic.os, "replace", replace)
    try:
        try:
            atomic.write_bytes(path, new)
        except Killed:
            pass
    finally:
        mp.undo()
    assert path.read_bytes() in (old, new)
    atomic.recover(path)  # removes temporary files a kill left
    assert [p.name for p in root.iterdir()] == ["f.bin"]


def test_check_target_refuses_a_foreign_folder(tmp_path):
    (tmp_path / "mine.txt").write_text("x")
    with pytest.raises(OutputError, match=r"did not write \(mine.txt\).*--force"):
        atomic.check_target(tmp_path)
    assert atomic.check_target(tmp_path, force=True) == tmp_path
    assert atomic.check_target(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    with pytest.raises(OutputError, match="not a folder"):
        atomic.check_target(tmp_path / "mine.txt" / "x")
    with pytest.raises(OutputError, match="not a folder"):
        atomic.check_target(tmp_path / "mine.txt")


def test_check_target_refuses_a_result_of_another_kind(tmp_path):
    target = tmp_path / "r"
    _write_result(target, {"a": b"1"})
    found = atomic.result_kind(target)
    assert found is not None
    assert atomic.check_target(target, kind=found) == target
    with pytest.raises(OutputError, match=f"holds a {found} result, not a campaign result"):
        atomic.check_target(target, kind="campaign")
    assert atomic.check_target(target, kind="campaign", force=True) == target
    assert atomic.result_kind(tmp_path) is None


def test_result_folder_can_be_replaced(tmp_path):
    target = tmp_path / "r"
    _write_result(target, {"a": b"1"})
    assert atomic.is_result_folder(target)
    assert atomic.check_target(target) == target


def test_lock_refuses_a_second_writer(tmp_path):
    target = tmp_path / "out"
    with output_lock(target) as path:
        assert path == lock_path(target)
        with pytest.raises(OutputBusy, match="another unicyclist run"), output_lock(target):
            pass
    with output_lock(target):  # released
        pass
