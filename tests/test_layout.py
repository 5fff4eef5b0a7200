"""Declared layouts: offsets, names, packing, C defines and documentation."""

import numpy as np
import pytest

from unicyclist.layout import Field, Layout, LayoutError


def _head() -> Layout:
    return Layout("head", [Field("T", unit="s", doc="sample period"), Field("K", 3), Field("n")])


def test_offsets_sizes_and_names_follow_declaration_order():
    lay = _head()
    assert (lay.at("T"), lay.at("K"), lay.at("n")) == (0, 1, 4)
    assert lay.size == len(lay) == 5
    assert lay.size_of("K") == 3
    assert lay.slice("K") == slice(1, 4)
    assert lay.names == ("T", "K[0]", "K[1]", "K[2]", "n")
    assert "K" in lay and "x" not in lay


def test_extension_appends_after_the_base():
    full = _head().extend("full", [Field("x", 2)])
    assert full.at("x") == 5 and full.size == 7
    assert full.names[:5] == _head().names


def test_pack_and_unpack_round_trip():
    lay = _head()
    a = lay.pack({"T": 0.01, "K": [1.0, 2.0, 3.0]}, fill=np.nan)
    assert a[0] == 0.01 and list(a[1:4]) == [1.0, 2.0, 3.0] and np.isnan(a[4])
    back = lay.unpack(a)
    assert back["T"] == 0.01 and back["K"].tolist() == [1.0, 2.0, 3.0]
    assert lay.zeros().shape == (5,)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda lay: lay.at("nope"), "no field 'nope'"),
        (lambda lay: lay.pack({"K": [1.0]}), "takes 3 numbers, got 1"),
        (lambda lay: lay.pack({"zz": 1.0}), "no field 'zz'"),
        (lambda lay: lay.unpack(np.zeros(4)), "needs 5 numbers, got 4"),
    ],
)
def test_misuse_is_named(call, match):
    with pytest.raises(LayoutError, match=match):
        call(_head())


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ([Field("a"), Field("a")], "declared twice"),
        (["a"], "is not a Field"),
    ],
)
def test_bad_declarations_are_refused(fields, match):
    with pytest.raises(LayoutError, match=match):
        Layout("bad", fields)


@pytest.mark.parametrize(
    ("name", "size"), [("1a", 1), ("a b", 1), ("a", 0), ("a", True), ("a", 1.0)]
)
def test_bad_fields_are_refused(name, size):
    with pytest.raises(LayoutError):
        Field(name, size)


def test_c_defines_and_markdown():
    c = _head().c_defines("ctl")
    assert "#define CTL_T 0  /* sample period, s */" in c
    assert "#define CTL_K 1" in c and "#define CTL_K_N 3" in c
    assert c.rstrip().endswith("#define CTL_SIZE 5")
    md = _head().markdown()
    assert "| 1 | `K` | 3 |" in md and md.count("\n") == 5


def test_c_names_that_collide_are_refused():
    with pytest.raises(LayoutError, match="collide as C names"):
        Layout("c", [Field("k"), Field("K")]).c_defines("x")
