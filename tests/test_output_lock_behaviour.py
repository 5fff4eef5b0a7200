"""One writer per output folder (unicyclist.outlock) as a user meets it: a second run is
refused at once, the lock is made in folders that do not exist yet, and another process
can write once the first has finished."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from unicyclist.errors import OutputBusy, OutputError
from unicyclist.outlock import lock_path, output_lock

_TAKE = (
    "import sys\n"
    "from filelock import FileLock, Timeout\n"
    "try:\n"
    "    FileLock(sys.argv[1], timeout=0).acquire()\n"
    "except Timeout:\n"
    "    sys.exit(7)\n"
)


def _other_process_can_lock(path) -> bool:
    r = subprocess.run([sys.executable, "-c", _TAKE, str(path)], capture_output=True, timeout=60)
    assert r.returncode in (0, 7), r.stderr.decode()
    return r.returncode == 0


def test_a_second_writer_is_refused_at_once(tmp_path):
    target = tmp_path / "out"
    with output_lock(target):
        t0 = time.perf_counter()
        with pytest.raises(OutputBusy), output_lock(target):
            pass
        assert time.perf_counter() - t0 < 0.8  # no waiting by default


def test_lock_in_folders_not_made_yet(tmp_path):
    target = tmp_path / "a" / "b" / "c" / "out"
    with output_lock(target) as path:
        assert path == lock_path(target) and path.parent.is_dir()


def test_another_process_writes_once_the_first_is_done(tmp_path):
    target = tmp_path / "out"
    with output_lock(target) as path:
        assert not _other_process_can_lock(path)
        keep = path
    assert _other_process_can_lock(keep)


def test_a_target_under_a_file_is_refused_naming_the_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    target = tmp_path / "notes.txt" / "out"
    with pytest.raises(OutputError, match=r"^cannot write in .*notes\.txt"), output_lock(target):
        pass
