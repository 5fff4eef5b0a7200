"""Seeds (unicyclist.seeds) and the history-memory check (unicyclist.memory)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from unicyclist.errors import SimulationError, UnicyclistError
from unicyclist.memory import check_history_memory, format_bytes
from unicyclist.seeds import SEED_BOUND, check_seed, draw_seed, engine_seed, parse_seed


@given(st.integers(0, SEED_BOUND - 1))
def test_every_seed_in_range_round_trips(seed):
    assert check_seed(seed) == seed
    assert parse_seed(str(seed)) == seed
    e = engine_seed(seed)
    assert 0 <= e < 2**32
    if seed < 2**32:
        assert e == seed  # small seeds keep their streams


@given(st.one_of(st.integers(max_value=-1), st.integers(min_value=SEED_BOUND)))
def test_seeds_out_of_range_are_refused(seed):
    with pytest.raises(UnicyclistError, match="2\\*\\*63"):
        check_seed(seed)
    with pytest.raises(UnicyclistError, match="2\\*\\*63"):
        parse_seed(str(seed))


@pytest.mark.parametrize("bad", [True, 1.0, "3", None])
def test_non_integers_are_refused(bad):
    with pytest.raises(UnicyclistError):
        check_seed(bad)


def test_drawn_seeds_are_in_range_and_differ():
    seeds = {draw_seed() for _ in range(20)}
    assert len(seeds) == 20 and all(0 <= s < SEED_BOUND for s in seeds)


def test_engine_seed_folds_the_upper_half():
    assert engine_seed(5) != engine_seed(5 + 2**32)
    assert engine_seed(None) == -1


def test_simulation_refuses_a_bad_seed(thesis, spec):
    from unicyclist.sim import scenarios

    with pytest.raises(SimulationError, match="2\\*\\*63"):
        scenarios.build("friction-stop", thesis, spec, seed=-1)


def test_history_memory(monkeypatch):
    monkeypatch.setenv("UNICYCLIST_MEMORY_LIMIT", str(10 * 2**20))
    assert check_history_memory(1000, 10, what="x") == 80_000
    with pytest.raises(SimulationError, match="needs 76.3 MiB") as exc:
        check_history_memory(10**6, 10, what="--duration 1e4 s")
    assert "--duration 1e4 s" in str(exc.value) and "10 MiB" in str(exc.value)
    assert format_bytes(745 * 2**30) == "745 GiB"


def test_simulation_refuses_a_history_too_big(thesis, spec):
    from unicyclist.sim import scenarios

    with pytest.raises(SimulationError, match="GiB"):
        scenarios.build("fig-3.6.7", thesis, spec, duration=1e9)
