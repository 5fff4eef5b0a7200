"""The ``model`` table: columns stay apart whatever the size of the numbers."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from unicyclist.cli.model import matrix_table

finite = st.floats(allow_nan=False, allow_infinity=False)


@given(
    A=st.lists(st.lists(finite, min_size=3, max_size=3), min_size=3, max_size=3),
    B=st.lists(st.lists(finite, min_size=2, max_size=2), min_size=3, max_size=3),
)
def test_every_cell_reads_back(A, B):
    states, inputs = ["x", "theta_dot", "y"], ["u", "F"]
    lines = matrix_table(states, inputs, A, B)
    assert lines[0].split() == [*states, "|", *inputs]
    for name, ra, rb, line in zip(states, A, B, lines[1:], strict=True):
        cells = line.split()
        assert cells[0] == name + "'" and cells[4] == "|"
        values = [float(c) for c in cells[1:4] + cells[5:]]
        for v, x in zip(values, ra + rb, strict=True):
            assert v == float(f"{x:.5g}")
