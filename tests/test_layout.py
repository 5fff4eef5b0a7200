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


def test_markdown_escapes_pipes_and_c_defines_leave_out_the_flag_unit():
    lay = Layout("l", [Field("e", unit="-", doc="|x| above this"), Field("f", unit="-")])
    assert "| 0 | `e` | 1 | - | \\|x\\| above this |" in lay.markdown()
    assert "#define P_E 0  /* |x| above this */" in lay.c_defines("p")


# ------------------------------------------------------------------ the controllers' layouts


def test_every_controller_layout_is_listed_and_the_docs_page_is_current():
    """docs/layouts.md is what the declarations give (regenerate with
    ``write_layouts_page('docs/layouts.md')``, see its first lines)."""
    from pathlib import Path

    from unicyclist.controllers import layouts
    from unicyclist.export import layouts_page, write_layouts_page

    every = layouts()
    want = ("lateral_constants", "bang_bang_constants", "bang_bang_state", "lti_constants")
    assert set(want) | {"robust_constants", "robust_state"} <= set(every)
    page = Path(__file__).resolve().parent.parent / "docs" / "layouts.md"
    assert write_layouts_page(page, check=True), "docs/layouts.md is stale: regenerate it"
    for name in every:
        assert f"## `{name}`" in layouts_page()


def test_bang_bang_extends_the_shared_lateral_header():
    """The bang-bang controller's header and state start with the shared lateral ones
    (declared once in controllers/header.py) and append its own fields; its gains start
    where its header ends, as the shared pieces read from ``GAINS``."""
    from unicyclist.controllers import bangbang, header, lateral

    pairs = [
        (header.LATERAL_CONSTANTS, bangbang.CONSTANTS),
        (header.LATERAL_STATE, bangbang.STATE),
        (header.LATERAL_CONSTANTS, lateral.CONSTANTS),
        (header.LATERAL_STATE, lateral.STATE),
    ]
    for base, ext in pairs:
        assert ext.fields[: len(base.fields)] == base.fields
    assert bangbang.C_N == header.LATERAL_CONSTANTS.size  # its own fields follow
    assert bangbang.STATE_NAMES == bangbang.STATE.names
    assert bangbang.STATE_NAMES[bangbang.Z_F] == "friction_estimate"


def test_derived_offsets_match_their_layouts():
    """Every ``C_*``/``Z_*`` integer of the robust controller is its field's offset."""
    from unicyclist.controllers import robust

    for f in robust.CONSTANTS.fields:
        assert getattr(robust, f"C_{f.name}") == robust.CONSTANTS.at(f.name)
    assert robust.HEADER == robust.CONSTANTS.size and robust.NZ == len(robust.STATE_NAMES)
    assert robust.STATE_NAMES[robust.Z_PSIR] == "heading_reference"
