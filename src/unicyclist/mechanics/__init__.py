"""Equations of motion by Kane's method (thesis appendix 1) and their numeric models.

:mod:`.derive` holds the symbolic derivation (sympy, run on demand), :mod:`.codegen`
writes the committed numeric module :mod:`.generated.equations`, :mod:`.models` wraps it
(see there for the state and input order).
"""

from unicyclist.mechanics.models import (
    A12_STATES,
    INPUTS,
    NONLINEAR_STATES,
    Linearisation,
    NonlinearModel,
    full_model,
    linearise,
    param_vector,
    thesis_model,
)

__all__ = [
    "A12_STATES",
    "INPUTS",
    "NONLINEAR_STATES",
    "Linearisation",
    "NonlinearModel",
    "full_model",
    "linearise",
    "param_vector",
    "thesis_model",
]
