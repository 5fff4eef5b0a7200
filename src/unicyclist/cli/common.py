"""Options and helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import Parameters


__all__ = [
    "add_params_option",
    "jsonable",
    "pairs",
    "params_from",
    "print_json",
    "spec_from",
]


def add_params_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--params",
        metavar="FILE",
        help="robot parameters as TOML (default: the thesis's robot, appendix 3)",
    )


def params_from(args: argparse.Namespace) -> Parameters:
    """The robot of ``--params``; without it, the robot a ``--design`` file of
    ``design --auto`` was designed for, else the thesis's."""
    from unicyclist.params import load, preset

    path = getattr(args, "params", None)
    if path:
        return load(path)
    if getattr(args, "design", None):
        robust = spec_from(args).robust
        if robust is not None:
            return robust.params
    return preset("thesis")


def spec_from(args: argparse.Namespace) -> DesignSpec:
    from unicyclist.design.spec import load_spec, thesis_spec

    path = getattr(args, "design", None)
    return load_spec(path) if path else thesis_spec()


def jsonable(obj: Any) -> Any:
    """Convert numpy values for JSON: complex numbers become [re, im] pairs."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            return [[float(z.real), float(z.imag)] for z in obj.ravel()]
        return obj.tolist()
    if isinstance(obj, complex | np.complexfloating):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, np.floating | np.integer | np.bool_):
        return obj.item()
    return obj


def print_json(obj: Any) -> None:
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def pairs(values: Any) -> list[list[float]]:
    """Poles, zeros or eigenvalues as a list of [re, im] pairs (real ones too)."""
    import numpy as np

    arr = np.atleast_1d(np.asarray(values, dtype=complex))
    return [[float(z.real), float(z.imag)] for z in arr]


_ANNOUNCED = False


def simulator_compiled() -> bool:
    """Whether numba's on-disk cache holds the compiled simulation loop.

    Looks for the cache index of :func:`unicyclist.sim.engine.run_one` beside the source
    (``__pycache__``) and under ``NUMBA_CACHE_DIR``, without importing numba.
    """
    import os
    from pathlib import Path

    sim_dir = Path(__file__).resolve().parent.parent / "sim"
    pattern = "engine.run_one-*.nbi"
    if any((sim_dir / "__pycache__").glob(pattern)):
        return True
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")
    return cache_dir is not None and any(Path(cache_dir).rglob(pattern))


def announce_compilation() -> None:
    """Say in one line on standard error that the simulator is about to be compiled,
    when numba has not cached it yet (the first run after an install)."""
    import sys

    global _ANNOUNCED
    if _ANNOUNCED or simulator_compiled():
        return
    _ANNOUNCED = True
    print(
        "unicyclist: compiling the simulator (numba, first run after an install; this "
        "takes a minute or so, later runs start at once)",
        file=sys.stderr,
    )
