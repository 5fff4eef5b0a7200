"""Options and helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from unicyclist.design.spec import DesignSpec, load_spec, thesis_spec
from unicyclist.params import Parameters, load, preset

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
    path = getattr(args, "params", None)
    return load(path) if path else preset("thesis")


def spec_from(args: argparse.Namespace) -> DesignSpec:
    path = getattr(args, "design", None)
    return load_spec(path) if path else thesis_spec()


def jsonable(obj: Any) -> Any:
    """Convert numpy values for JSON: complex numbers become [re, im] pairs."""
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
    arr = np.atleast_1d(np.asarray(values, dtype=complex))
    return [[float(z.real), float(z.imag)] for z in arr]
