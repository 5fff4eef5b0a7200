"""Layouts at their edges: a two-slot block (the smallest that is not a scalar), fields
left out of a pack, integer input read back as floats, unknown names for every query."""

import numpy as np
import pytest

from unicyclist.layout import Field, Layout, LayoutError


def _pair() -> Layout:
    return Layout("pair", [Field("a"), Field("v", 2), Field("b")])


def test_size_of_an_unknown_field_is_named():
    with pytest.raises(LayoutError, match="no field 'nope'"):
        _pair().size_of("nope")


def test_fields_left_out_of_a_pack_are_zero_by_default():
    a = _pair().pack({"a": 3.0})
    assert a.tolist() == [3.0, 0.0, 0.0, 0.0]


def test_a_two_slot_block_reads_back_as_an_array_and_scalars_as_floats():
    back = _pair().unpack([1, 2, 3, 4])
    assert back["a"] == 1.0 and isinstance(back["a"], float)
    assert isinstance(back["v"], np.ndarray) and back["v"].tolist() == [2.0, 3.0]
    assert back["v"].dtype == np.float64  # integers in, floats out
    assert back["b"] == 4.0


def test_c_defines_give_sizes_for_blocks_only():
    text = _pair().c_defines("p")
    assert "#define P_V_N 2" in text
    assert "P_A_N" not in text and "P_B_N" not in text
    assert "#define P_B 3" in text and "#define P_SIZE 4" in text
