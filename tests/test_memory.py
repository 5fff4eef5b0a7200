"""The memory rule (unicyclist.memory): the budget, sizes in words and the refusals a user
meets before anything is allocated."""

from __future__ import annotations

import os

import pytest

from unicyclist.errors import AnimationError, SimulationError
from unicyclist.memory import check_history_memory, check_memory, format_bytes, memory_budget


def test_the_budget_is_half_the_physical_memory_unless_the_environment_says(monkeypatch):
    monkeypatch.delenv("UNICYCLIST_MEMORY_LIMIT", raising=False)
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert memory_budget() == total // 2
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1e6")
    assert memory_budget() == 1_000_000
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1")  # one byte is a limit
    assert memory_budget() == 1
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "0")  # not a limit: the default
    assert memory_budget() == total // 2
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "lots")
    with pytest.raises(SimulationError, match="UNICYCLIST_MEMORY_LIMIT = 'lots' must be a number"):
        memory_budget()


def test_the_budget_falls_back_to_8_gib_halved_without_sysconf(monkeypatch):
    monkeypatch.delenv("UNICYCLIST_MEMORY_LIMIT", raising=False)

    def broken(name):
        raise ValueError(name)

    monkeypatch.setattr(os, "sysconf", broken)
    assert memory_budget() == 4 * 2**30


@pytest.mark.parametrize(
    ("n", "text"),
    [
        (0, "0 B"),
        (1023, "1023 B"),
        (1024, "1 KiB"),
        (1536, "1.5 KiB"),
        (2**20, "1 MiB"),
        (3 * 2**30, "3 GiB"),
        (2**40, "1 TiB"),
        (2**20 - 1, "1.02e+03 KiB"),
    ],
)
def test_sizes_read_in_binary_units(n, text):
    assert format_bytes(n) == text


def test_check_memory_at_the_budget_and_above_it(monkeypatch):
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "1000")
    assert check_memory(1000, what="x", advice="y") == 1000  # the budget itself is allowed
    with pytest.raises(SimulationError) as e:
        check_memory(1001, what="a video of 9 frames", advice="show fewer")
    assert str(e.value) == (
        "a video of 9 frames needs 1001 B of memory, more than the 1000 B allowed (half "
        "the physical memory, or $UNICYCLIST_MEMORY_LIMIT); show fewer"
    )
    with pytest.raises(AnimationError, match="^x needs nan B of memory"):  # no traceback
        check_memory(float("nan"), what="x", advice="y", error=AnimationError)
    assert format_bytes(float("inf")) == "inf B"


def test_check_history_memory_counts_rows_columns_and_item_size(monkeypatch):
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", "8000")
    assert check_history_memory(100, 10, what="x") == 8000  # exactly the budget
    assert check_history_memory(100, 20, what="x", itemsize=4) == 8000
    with pytest.raises(SimulationError) as e:
        check_history_memory(101, 10, what="--duration 1 s")
    assert str(e.value) == (
        "--duration 1 s needs 7.89 KiB of memory for its history (101 samples), more than "
        "the 7.81 KiB allowed (half the physical memory, or $UNICYCLIST_MEMORY_LIMIT); "
        "shorten the run"
    )
