"""The runtime controller interface: the step signature and what a bound controller shows."""

from __future__ import annotations

import numpy as np
from numba import types

from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController


def test_step_signature_is_contiguous_float64():
    # step(t, z, y, r, c, u): a float64 time and five C-contiguous float64 vectors, no
    # return value, so that the step can be called from C with plain double pointers
    assert CONTROLLER_SIG.return_type == types.void
    assert CONTROLLER_SIG.args[0] == types.float64
    assert len(CONTROLLER_SIG.args) == 6
    for a in CONTROLLER_SIG.args[1:]:
        assert isinstance(a, types.Array)
        assert a.dtype == types.float64 and a.ndim == 1 and a.layout == "C"


def test_bound_controller_repr_is_short():
    # the compiled step, the constant vector, the initial state and the description are
    # left out of the repr: they are long (or opaque) and say nothing at a glance
    bc = BoundController(
        name="demo",
        step=object(),
        constants=np.arange(500.0) + 0.123,
        initial_state=np.full(40, 7.25),
        state_names=("x1",),
        reference_names=("psi_c",),
        description={"weights": "Q = diag(1, 10)"},
    )
    text = repr(bc)
    assert "demo" in text and "x1" in text and "psi_c" in text
    for absent in (
        "step=",
        "constants=",
        "initial_state=",
        "description=",
        "0.123",
        "7.25",
        "Q = diag",
        "object at",
    ):
        assert absent not in text
    assert bc.description == {"weights": "Q = diag(1, 10)"}
    assert BoundController("n", None, np.zeros(1), np.zeros(1), (), ()).description == {}
