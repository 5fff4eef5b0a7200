"""Seeds as a user gives them (``--seed`` text, a number in a spec): the edges of the
range, signs, over-long text, and the name a refusal gives."""

from __future__ import annotations

import pytest

from unicyclist.errors import SeedError
from unicyclist.seeds import SEED_BOUND, check_seed, parse_seed, resolve_seed


def test_the_range_ends_at_two_to_the_63():
    assert SEED_BOUND == 2**63
    assert check_seed(2**63 - 1) == 2**63 - 1
    with pytest.raises(SeedError, match="from 0 to 2\\*\\*63 - 1"):
        check_seed(2**63)
    assert parse_seed(str(2**63 - 1)) == 2**63 - 1
    with pytest.raises(SeedError):
        parse_seed(str(2**63))


def test_a_refusal_names_what_was_refused():
    with pytest.raises(SeedError, match=r"^seed = -1 must"):
        check_seed(-1)
    with pytest.raises(SeedError, match=r"^campaign seed = 1.5 must"):
        check_seed(1.5, "campaign seed")


@pytest.mark.parametrize(("text", "value"), [("+5", 5), (" 7 ", 7), ("+12", 12), ("0", 0)])
def test_seed_text_with_a_sign_or_spaces(text, value):
    assert parse_seed(text) == value


@pytest.mark.parametrize("text", ["+x", "+x5", "-x5", "+", "-", "5x", "", "1e3", "0x10"])
def test_seed_text_that_is_no_integer_is_refused_in_one_line(text):
    with pytest.raises(SeedError, match="must be an integer"):
        parse_seed(text)


def test_negative_seed_text_is_refused_as_out_of_range():
    with pytest.raises(SeedError, match=r"^seed = -5 must"):
        parse_seed("-5")


def test_long_seed_text_is_shortened_only_past_25_characters():
    # 25 digits: out of range, named in full
    with pytest.raises(SeedError, match=r"^seed = 1{25} must"):
        parse_seed("1" * 25)
    # 26 digits: not converted, shortened to 20 in the message
    with pytest.raises(SeedError, match=r"^seed 1{20}\.\.\. must"):
        parse_seed("1" * 26)


def test_resolve_keeps_a_given_seed_and_draws_a_missing_one():
    assert resolve_seed(5) == 5
    assert resolve_seed(0) == 0
    drawn = {resolve_seed(None) for _ in range(4)}
    assert all(0 <= s < SEED_BOUND for s in drawn) and len(drawn) > 1
    with pytest.raises(SeedError):
        resolve_seed(-3)
