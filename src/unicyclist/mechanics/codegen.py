"""Write the numeric module generated from the Kane derivation.

Run ``python -m unicyclist.mechanics.codegen`` after changing :mod:`.derive`; it rewrites
``generated/equations.py`` (committed, so that nothing is derived at import time). The
generated module records the digest of the sources it was made from (:data:`SOURCES`);
``--check`` (and a test) fail when the sources have changed since, whatever sympy
version is installed.

The generated functions are plain arithmetic on scalars (common subexpressions
eliminated by :func:`sympy.cse`), with the linear solve for the accelerations unrolled
as an LU factorisation without pivoting (the mass matrix is symmetric positive definite
for the full model, and a small perturbation of one for the thesis's model). They are
compiled by numba (``@njit``); the undecorated Python functions (``.py_func``) accept
complex arrays too, which :func:`unicyclist.mechanics.models.linearise` uses for
complex-step derivatives.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import re
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from unicyclist.mechanics.derive import Equations, derive, thesis_equations
from unicyclist.params import FIELD_NAMES
from unicyclist.states import A12_STATES, FULL_INPUTS, NONLINEAR_STATES

__all__ = ["GENERATED", "SOURCES", "generate", "is_current", "main", "source_digest"]

GENERATED = Path(__file__).parent / "generated" / "equations.py"

INPUTS: tuple[str, ...] = FULL_INPUTS
SOURCES: tuple[Path, ...] = (Path(__file__).parent / "derive.py", Path(__file__))
"""The code the generated module is made from (with the parameter, state and input
names): its digest changes when any of them does."""


def source_digest() -> str:
    """SHA-256 of :data:`SOURCES` and of the parameter, state and input names: the
    generated module records it and :func:`is_current` compares it, so that the staleness
    check needs neither sympy nor its version to agree.

    A source counts by its syntax tree (``ast.dump``), so reformatting it or editing a
    comment leaves the digest as it was; any change to the code or a docstring does not."""
    h = hashlib.sha256()
    for path in SOURCES:
        h.update(ast.dump(ast.parse(path.read_text(encoding="utf-8"))).encode("utf-8"))
    h.update(repr((tuple(FIELD_NAMES), NONLINEAR_STATES, A12_STATES, INPUTS)).encode("utf-8"))
    return h.hexdigest()


def recorded_digest(text: str) -> str | None:
    """The ``SOURCE_DIGEST`` a generated module's text records, if any."""
    m = re.search(r'^SOURCE_DIGEST = "([0-9a-f]{64})"$', text, re.M)
    return m.group(1) if m else None


def is_current() -> bool:
    """Whether the committed generated module was made from the current sources."""
    if not GENERATED.exists():
        return False
    return recorded_digest(GENERATED.read_text(encoding="utf-8")) == source_digest()


_PRINTER = NumPyPrinter({"fully_qualified_modules": False})


def _code(e: sp.Expr) -> str:
    return str(_PRINTER.doprint(e))


def _header_unpack(states: tuple[str, ...], used: set[str], indent: str) -> list[str]:
    lines = []
    for i, n in enumerate(states):
        if n in used:
            lines.append(f"{indent}{n} = x[{i}]")
    for i, n in enumerate(INPUTS):
        if n in used:
            lines.append(f"{indent}{n} = u[{i}]")
    return lines


def _param_unpack(used: set[str], indent: str) -> list[str]:
    return [f"{indent}{k} = p[{i}]" for i, k in enumerate(FIELD_NAMES) if k in used]


def _lu_solve(n: int, indent: str) -> list[str]:
    """Unrolled Doolittle LU without pivoting of m{i}_{j}, solving in place into f{i}."""
    out = [f"{indent}# LU factorisation without pivoting, then substitution"]
    for k in range(n):
        for i in range(k + 1, n):
            out.append(f"{indent}l = m{i}_{k} / m{k}_{k}")
            for j in range(k + 1, n):
                out.append(f"{indent}m{i}_{j} = m{i}_{j} - l * m{k}_{j}")
            out.append(f"{indent}f{i} = f{i} - l * f{k}")
    for i in reversed(range(n)):
        terms = "".join(f" - m{i}_{j} * a{j}" for j in range(i + 1, n))
        out.append(f"{indent}a{i} = (f{i}{terms}) / m{i}_{i}")
    return out


def _rhs_function(name: str, eq: Equations, states: tuple[str, ...], doc: str) -> str:
    n = len(eq.speeds)
    exprs: list[sp.Expr] = []
    targets: list[str] = []
    for i in range(n):
        for j in range(n):
            exprs.append(eq.mass[i, j])
            targets.append(f"m{i}_{j}")
    for i in range(n):
        exprs.append(eq.forcing[i])
        targets.append(f"f{i}")
    kin_x = eq.kinematics[sp.Symbol("x")]
    kin_y = eq.kinematics[sp.Symbol("y")]
    exprs += [kin_x, kin_y]
    targets += ["xd", "yd"]
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("c"), optimizations="basic")
    used = {s.name for e in exprs for s in e.free_symbols}
    ind = "    "
    lines = ["@njit(cache=True)", f"def {name}(x, u, p, out):", f'{ind}"""{doc}"""']
    lines += _header_unpack(states, used, ind)
    lines += _param_unpack(used, ind)
    for s, e in repl:
        lines.append(f"{ind}{s} = {_code(e)}")
    for t, e in zip(targets, red, strict=True):
        lines.append(f"{ind}{t} = {_code(e)}")
    lines += _lu_solve(n, ind)
    speed_names = [s.name for s in eq.speeds]
    for i, st in enumerate(states):
        if st in speed_names:
            rhs = f"a{speed_names.index(st)}"
        elif st in ("x", "y"):
            rhs = "xd" if st == "x" else "yd"
        elif st in ("Omega_o", "eta_dot_o"):
            rhs = "0.0"
        else:
            rate = eq.kinematics[sp.Symbol(st)]
            rhs = rate.name if isinstance(rate, sp.Symbol) else _code(rate)
            rhs = f"x[{states.index(rhs)}]" if rhs in states else rhs
        lines.append(f"{ind}out[{i}] = {rhs}")
    return "\n".join(lines) + "\n"


def _scalar_function(
    name: str, args: str, exprs: list[sp.Expr], states: tuple[str, ...], doc: str, extra: str = ""
) -> str:
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("c"), optimizations="basic")
    used = {s.name for e in exprs for s in e.free_symbols}
    ind = "    "
    lines = ["@njit(cache=True)", f"def {name}({args}):", f'{ind}"""{doc}"""']
    lines += _header_unpack(states, used, ind)
    if extra:
        lines.append(extra)
    lines += _param_unpack(used, ind)
    for s, e in repl:
        lines.append(f"{ind}{s} = {_code(e)}")
    if len(red) == 1 and "out" not in args:
        lines.append(f"{ind}return {_code(red[0])}")
    else:
        for i, e in enumerate(red):
            lines.append(f"{ind}out[{i}] = {_code(e)}")
    return "\n".join(lines) + "\n"


def generate() -> str:
    """Derive both models and return the text of the generated module."""
    full = derive(exact=True)
    carrier = derive(exact=False)
    thesis = thesis_equations(carrier)
    parts = [
        '"""Equations of motion generated from the Kane derivation. DO NOT EDIT.',
        "",
        "Regenerate with ``python -m unicyclist.mechanics.codegen``. Arguments: state",
        "``x``, inputs ``u`` = (Gamma_w, Gamma_t, F), parameters ``p`` in the order of",
        "``PARAM_NAMES``; ``out`` receives the state derivative.",
        '"""',
        "",
        "# ruff: noqa",
        "from numba import njit",
        "from numpy import cos, sin",
        "",
        f"PARAM_NAMES = {tuple(FIELD_NAMES)!r}",
        f'SOURCE_DIGEST = "{source_digest()}"',
        f"NONLINEAR_STATES = {NONLINEAR_STATES!r}",
        f"A12_STATES = {A12_STATES!r}",
        f"INPUTS = {INPUTS!r}",
        "",
        "",
        _rhs_function(
            "full_rhs",
            full,
            NONLINEAR_STATES,
            "Fully nonlinear model: d/dt of the NONLINEAR_STATES vector.",
        ),
        "",
        _scalar_function(
            "full_energy",
            "x, p",
            [full.energy],
            NONLINEAR_STATES,
            "Kinetic plus gravitational energy of the full model (J).",
        ),
        "",
        _scalar_function(
            "full_constraints",
            "x, xdot, p, out",
            [full.constraints[0], full.constraints[1]],
            NONLINEAR_STATES,
            "Velocity of the wheel's contact material point along and across the heading"
            " (m/s), given the contact point's ground velocity xdot[10], xdot[11].",
            extra="    x_dot = xdot[10]\n    y_dot = xdot[11]",
        ),
        "",
        _rhs_function(
            "thesis_rhs",
            thesis,
            A12_STATES,
            "The thesis's A.12 model (first order in all perturbations except yaw rate):"
            " d/dt of the A12_STATES vector.",
        ),
        "",
        _scalar_function(
            "thesis_energy",
            "x, p",
            [carrier.energy],
            A12_STATES,
            "Energy of the carrier-axes (A.8) model at this state (J).",
        ),
    ]
    return "\n".join(parts).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command line: write (default) or ``--check`` the generated module."""
    ap = argparse.ArgumentParser(prog="python -m unicyclist.mechanics.codegen")
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed file is stale")
    args = ap.parse_args(argv)
    if args.check:
        if not is_current():
            print(f"{GENERATED} is stale; run python -m unicyclist.mechanics.codegen")
            return 1
        print(f"{GENERATED} is up to date")
        return 0
    text = generate()
    GENERATED.parent.mkdir(parents=True, exist_ok=True)
    GENERATED.write_text(text, encoding="utf-8")
    print(f"wrote {GENERATED}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
