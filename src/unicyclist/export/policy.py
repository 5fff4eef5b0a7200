"""The learned station policy's step in C99, translated from its compiled step.

:func:`policy_c` specialises :func:`unicyclist.controllers.policy.policy_kernel` for one
policy bound to one plant with the firmware export's translator
(:mod:`unicyclist.export.translate`): the network's numbers become one ``const`` table,
the hidden layers fixed-size state, so the C needs no heap and reads nothing but its
arguments and the table. In double precision (compiled without contracting multiply-adds)
it reproduces the numba step to the last bit; the float build is what a Cortex-M4F runs.
"""

from __future__ import annotations

from typing import Any

__all__ = ["policy_c"]


def policy_c(
    policy: Any, plant: Any, precision: str = "double", *, every_call: bool = False
) -> tuple[str, str, int]:
    """The policy's step for ``plant`` in C.

    Parameters
    ----------
    policy
        A :class:`~unicyclist.controllers.policy.StationPolicy`.
    plant
        The plant it is bound to (the order of the measurements ``y``).
    precision : {"double", "float"}
        The C type ``uc_real`` stands for (the caller defines it).
    every_call
        Run the network at every call (the worst case, for timing) instead of every
        ``policy.every`` samples.

    Returns
    -------
    tuple
        ``(entry, text, state_size)``: the name of the C function ``void entry(uc_real t,
        uc_real *z, uc_real *y, uc_real *u)``, the C text (the constant table, helpers and
        functions) and the length of its state ``z`` (zeros at the start).
    """
    from unicyclist.controllers.policy import CONSTANTS, policy_kernel
    from unicyclist.export.generate import _table
    from unicyclist.export.translate import (
        DynArray,
        DynScalar,
        StaticArray,
        Translator,
        helpers_for,
    )

    b = policy.bind(plant)
    c = b.constants.copy()
    if every_call:
        c[CONSTANTS.at("every")] = 1.0
    tr = Translator(precision)
    entry, _ = tr.function(
        policy_kernel,
        [
            DynScalar("t", "real"),
            DynArray("z", b.initial_state.size),
            DynArray("y", len(plant.state_names)),
            StaticArray(c, 0, "UC_C"),
            DynArray("u", len(plant.input_names)),
        ],
    )
    funcs = "\n\n".join(tr.program.functions)
    text = _table("UC_C", c, precision) + "\n" + "\n".join(helpers_for(funcs)) + "\n" + funcs
    return entry, text, int(b.initial_state.size)
