"""Mutation testing of the core modules: how many planted bugs the fast tests catch.

Each mutant is a copy of one module with one small change: an operator, a comparison, a
number, a boolean, a statement dropped; and the classes that find the bugs people plant by
hand (issue 28): a keyword argument dropped at a call (an option not passed on), one
element dropped from a tuple used as a dictionary or cache key, the values of two
adjacent entries of a mapping (names or codes) or of two adjacent named constants
swapped, ``ceil`` and ``floor`` swapped or dropped and ``/`` made ``//`` at a partition
(inside ``int``, ``round``, ``range``, ``ceil``, ``floor``), ``-(-a // b)`` made
``a // b``, and a parameter's default set to ``None`` (numbers and booleans have their
``number+1`` and ``flipBool``). The module's fast test selection (``benchmarks/mutation.toml``) runs
against it in a scratch copy of ``src/``; a mutant is *killed* when a test fails (or the
run exceeds its time limit), *equivalent* when it survives and
``benchmarks/mutation_equivalent.toml`` explains why no test can tell it from the
original, and *survived* otherwise. Equivalent mutants are matched by a stable identifier
``module:function:operator:hash`` (the hash is of the changed expression's source, so it
does not move with line numbers).

The mutants are generated from the syntax tree (mutmut 2 style, one file rewritten in
place in a scratch copy) rather than by mutmut 3, whose trampolines numba's ``@njit``
cannot compile. Not mutated: docstrings and other string literals (messages have their
own tests), the arguments of ``raise`` (error messages), type annotations, ``__all__``,
``if TYPE_CHECKING`` blocks, the style keywords of plotting calls (:data:`STYLE_KEYWORDS`:
a line's width, a marker's size, a colour, a font size; they change how a figure looks,
and a figure's tests read back what it shows, its data, labels and verdict), and lines
marked ``# pragma: no mutate``.

Usage (long: run it by hand, not in CI; run it niced on a shared machine)::

    nice -n 10 python benchmarks/mutation.py                 # every configured module
    nice -n 10 python benchmarks/mutation.py params linear   # some modules (config keys)
    python benchmarks/mutation.py --list params              # the mutants, not run
    nice -n 10 python benchmarks/mutation.py --sample 60 sim/engine-loop   # a seeded sample

Modules configured with ``NUMBA_DISABLE_JIT`` still load the compiled plant and controller
steps (``cfunc``) from numba's cache in ``src/``: in a fresh checkout, run their tests once
with the JIT (``pytest tests/test_sim_batch.py``) before mutating them.

``--changed REV`` keeps the tables whose module or test files differ from the git
revision ``REV`` (committed or not); ``--budget S`` starts no mutant after S seconds
(the rest are counted ``not_run``); ``--fail-under SCORE`` exits 1 below that overall
score; ``--ci`` is the fast subset for CI (see ``_CI``: the last commit's tables, a
seeded sample of each, four minutes)::

    python benchmarks/mutation.py --ci

``--sample N`` runs a seeded random sample of N mutants of each module (``--seed``
picks it; the same seed gives the same sample) and states the score with its 95 %
Wilson interval, for a module too slow to run whole.

Results are cached in ``.mutation-cache/`` by mutant and test files, so a rerun only runs
what changed (``--fresh`` ignores the cache; ``--keep-killed``, while tests are being
added, keeps the kills found with older test files and reruns only the survivors). The last line printed is
one line of JSON ``{"mutants", "killed", "equivalent", "survived", "score", ...}`` with
``score = (killed + equivalent) / mutants``, ``tables`` (config key -> score) and
``modules`` (module path -> its ``mutants``, ``killed``, ``equivalent``, ``survived``,
``score``, summed over the tables that split one module).
"""

from __future__ import annotations

import argparse
import ast
import copy
import hashlib
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
CONFIG = Path(__file__).with_name("mutation.toml")
EQUIVALENT = Path(__file__).with_name("mutation_equivalent.toml")
CACHE = ROOT / ".mutation-cache"

_BINOP = {
    ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
    ast.FloorDiv: ast.Div, ast.Mod: ast.Div, ast.Pow: ast.Mult, ast.MatMult: ast.Mult,
}  # fmt: skip
_CMP = {
    ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq, ast.In: ast.NotIn, ast.NotIn: ast.In, ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
}  # fmt: skip
_BOOL = {ast.And: ast.Or, ast.Or: ast.And}


@dataclass(frozen=True)
class Mutant:
    """One single change of a module."""

    ident: str
    """Stable identifier ``module:function:operator:hash`` (``#k`` for repeats)."""
    line: int
    before: str
    after: str
    source: str
    """The whole mutated module."""


def _no_mutate_lines(text: str) -> set[int]:
    return {i + 1 for i, ln in enumerate(text.splitlines()) if "pragma: no mutate" in ln}


STYLE_KEYWORDS = frozenset(
    {"lw", "linewidth", "ls", "linestyle", "ms", "markersize", "color", "alpha", "fontsize",
     "zorder", "figsize", "dpi"}
)  # fmt: skip
"""Keyword arguments of plotting calls that set only how a figure looks (not mutated)."""


def _skipped_nodes(tree: ast.Module, skip_functions: set[str]) -> set[int]:
    """ids of nodes that are not mutated (see the module docstring)."""
    skip: set[int] = set()

    def drop(node: ast.AST) -> None:
        for sub in ast.walk(node):
            skip.add(id(sub))

    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            if isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
                drop(body[0])  # docstring
        if isinstance(node, ast.Raise):
            drop(node)
        elif isinstance(node, ast.keyword) and node.arg in STYLE_KEYWORDS:
            drop(node)
        elif isinstance(node, ast.arg) and node.annotation is not None:
            drop(node.annotation)
        elif isinstance(node, ast.AnnAssign):
            drop(node.annotation)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            if node.returns is not None:
                drop(node.returns)
            for d in node.decorator_list:
                drop(d)
            if node.name in skip_functions:
                drop(node)
        elif isinstance(node, ast.ClassDef):
            for d in node.decorator_list:
                drop(d)
        elif isinstance(node, ast.Assign):
            if any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
                drop(node)
        elif isinstance(node, ast.If):
            t = node.test
            if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
                isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
            ):
                drop(node)
        elif isinstance(node, ast.JoinedStr):
            drop(node)
    return skip


def _scopes(tree: ast.Module) -> dict[int, str]:
    """Qualified name of the function or class enclosing each node."""
    out: dict[int, str] = {}

    def visit(node: ast.AST, scope: str) -> None:
        for child in ast.iter_child_nodes(node):
            s = scope
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                s = f"{scope}.{child.name}" if scope else child.name
            out[id(child)] = s or "<module>"
            visit(child, s)

    visit(tree, "")
    return out


_PARTITION_CALLS = {"int", "round", "range", "ceil", "floor", "math.ceil", "math.floor", "np.ceil",
                    "np.floor", "numpy.ceil", "numpy.floor", "divmod"}  # fmt: skip
_CEIL_FLOOR = {"ceil": "floor", "floor": "ceil"}
_KEY_WORDS = ("key", "cache", "memo")


def _dotted(node: ast.AST) -> str:
    """``a.b.c`` for a name or attribute chain, else ``""``."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return f"{head}.{node.attr}" if head else ""
    return ""


def _at_partition(node: ast.AST, parents: dict[int, ast.AST]) -> bool:
    """Whether ``node`` is (within an arithmetic expression) an argument of a call that
    makes a whole number of it: ``int``, ``round``, ``range``, ``ceil``, ``floor``."""
    p = parents.get(id(node))
    while isinstance(p, ast.BinOp | ast.UnaryOp):
        p = parents.get(id(p))
    return isinstance(p, ast.Call) and _dotted(p.func) in _PARTITION_CALLS


def _is_key_tuple(node: ast.Tuple, parents: dict[int, ast.AST]) -> bool:
    """A tuple used as a dictionary or cache key: a key of a dict display, the index of
    a subscript of something named ``*cache*``/``*memo*``/``*key*``, or the value
    assigned to a name with ``key`` in it."""
    p = parents.get(id(node))
    if isinstance(p, ast.Dict):
        return any(k is node for k in p.keys)
    if isinstance(p, ast.Subscript) and p.slice is node:
        return any(w in _dotted(p.value).lower() for w in _KEY_WORDS)
    if isinstance(p, ast.Assign) and p.value is node:
        return any(isinstance(t, ast.Name) and "key" in t.id.lower() for t in p.targets)
    return False


def _is_constant_assign(stmt: ast.stmt) -> bool:
    """``NAME = <number or string>`` with an upper-case name (a named constant)."""
    return (
        isinstance(stmt, ast.Assign)
        and len(stmt.targets) == 1
        and isinstance(stmt.targets[0], ast.Name)
        and stmt.targets[0].id.isupper()
        and isinstance(stmt.value, ast.Constant)
        and isinstance(stmt.value.value, int | float | str)
        and not isinstance(stmt.value.value, bool)
    )


def _swap_constants(node: ast.Module | ast.ClassDef) -> list[tuple[str, ast.AST, str, str, int]]:
    """Two adjacent named constants of one body with their values swapped (the last
    element: the first one's line)."""
    out: list[tuple[str, ast.AST, str, str, int]] = []
    body = node.body
    for k in range(len(body) - 1):
        a, b = body[k], body[k + 1]
        if not (_is_constant_assign(a) and _is_constant_assign(b)):
            continue
        assert isinstance(a, ast.Assign) and isinstance(b, ast.Assign)
        va, vb = a.value, b.value
        assert isinstance(va, ast.Constant) and isinstance(vb, ast.Constant)
        if type(va.value) is not type(vb.value) or va.value == vb.value:
            continue
        new = copy.copy(node)
        new.body = list(body)
        new.body[k] = ast.Assign(targets=a.targets, value=vb, lineno=a.lineno)
        new.body[k + 1] = ast.Assign(targets=b.targets, value=va, lineno=b.lineno)
        before = f"{ast.unparse(a)}; {ast.unparse(b)}"
        after = f"{ast.unparse(new.body[k])}; {ast.unparse(new.body[k + 1])}"
        out.append(("swapConstants", new, before, after, a.lineno))
    return out


def _simple_value(v: ast.expr) -> bool:
    """A mapping's value that names or codes something: a name, an attribute, an
    integer or a short word (not a float of a data table, nor a sentence)."""
    if isinstance(v, ast.Name | ast.Attribute):
        return True
    if isinstance(v, ast.Constant) and not isinstance(v.value, bool | float):
        return not isinstance(v.value, str) or (len(v.value) <= 40 and v.value.split() == [v.value])
    return False


def _swap_entries(node: ast.Dict) -> list[tuple[str, ast.AST, str, str]]:
    """Two adjacent entries of a mapping display with their values swapped (a
    code-to-name table read wrongly); values that name or code something only."""
    out: list[tuple[str, ast.AST, str, str]] = []
    for k in range(len(node.keys) - 1):
        ka, kb = node.keys[k], node.keys[k + 1]
        va, vb = node.values[k], node.values[k + 1]
        if ka is None or kb is None:
            continue  # a ``**other`` entry
        if not (_simple_value(va) and _simple_value(vb)) or ast.dump(va) == ast.dump(vb):
            continue
        new = copy.copy(node)
        new.values = list(node.values)
        new.values[k], new.values[k + 1] = vb, va
        ta, tb, sa, sb = (ast.unparse(x) for x in (ka, kb, va, vb))
        out.append(
            ("swapEntries", new, f"{{{ta}: {sa}, {tb}: {sb}}}", f"{{{ta}: {sb}, {tb}: {sa}}}")
        )
    return out


def _changed_defaults(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
    """A parameter's default set to ``None`` (numbers and booleans have their own
    ``number+1`` and ``flipBool`` mutants; a ``None`` default is left alone)."""
    out: list[tuple] = []
    a = node.args
    slots = [("defaults", k, d) for k, d in enumerate(a.defaults)]
    slots += [("kw_defaults", k, d) for k, d in enumerate(a.kw_defaults) if d is not None]
    for field, k, d in slots:
        if isinstance(d, ast.Constant) and (
            d.value is None or isinstance(d.value, bool | int | float)
        ):
            continue
        new = copy.copy(node)
        new.args = copy.copy(a)
        vals = list(getattr(a, field))
        vals[k] = ast.Constant(None)
        setattr(new.args, field, vals)
        pos = a.posonlyargs + a.args
        name = (pos[len(pos) - len(a.defaults) + k] if field == "defaults" else a.kwonlyargs[k]).arg
        out.append(("default->None", new, f"{name}={ast.unparse(d)}", f"{name}=None"))
    return out


def _call_changes(node: ast.Call) -> list[tuple[str, ast.AST]]:
    """A keyword argument dropped (an option not passed on); ``ceil`` and ``floor``
    swapped or dropped (a partition's rounding)."""
    out: list[tuple] = []
    for k, kw in enumerate(node.keywords):
        if kw.arg is None or kw.arg in STYLE_KEYWORDS:
            continue  # ``**options``; a figure's style
        new = copy.copy(node)
        new.keywords = node.keywords[:k] + node.keywords[k + 1 :]
        out.append(
            ("dropKwarg", new, ast.unparse(node), f"(without {kw.arg}={ast.unparse(kw.value)})")
        )
    name = _dotted(node.func)
    last = name.rsplit(".", 1)[-1]
    if last in _CEIL_FLOOR and len(node.args) == 1 and not node.keywords:
        new = copy.copy(node)
        if isinstance(node.func, ast.Attribute):
            new.func = ast.Attribute(value=node.func.value, attr=_CEIL_FLOOR[last], ctx=ast.Load())
        else:
            new.func = ast.Name(id=_CEIL_FLOOR[last], ctx=ast.Load())
        out.append((f"{last}->{_CEIL_FLOOR[last]}", new))
        out.append((f"drop{last.capitalize()}", node.args[0]))
    return out


def _is_ceil_div(node: ast.UnaryOp) -> bool:
    """``-(-a // b)``: the ceiling of ``a / b`` in integers."""
    v = node.operand
    return (
        isinstance(node.op, ast.USub)
        and isinstance(v, ast.BinOp)
        and isinstance(v.op, ast.FloorDiv)
        and isinstance(v.left, ast.UnaryOp)
        and isinstance(v.left.op, ast.USub)
    )


def _changes(node: ast.AST, parents: dict[int, ast.AST] | None = None) -> list[tuple]:
    """(operator name, mutated copy) for each single change of ``node`` itself, or
    (operator name, mutated copy, before, after) where the change's text is not the
    node's (two statements of a body swapped, a parameter's default). ``parents`` maps
    each node's id to its parent (the classes that look at the context need it)."""
    parents = parents or {}
    out: list[tuple] = []
    new: Any
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOP:
        new = copy.copy(node)
        new.op = _BINOP[type(node.op)]()
        out.append((f"{type(node.op).__name__}->{type(new.op).__name__}", new))
        if isinstance(node.op, ast.Div) and _at_partition(node, parents):
            new = copy.copy(node)
            new.op = ast.FloorDiv()
            out.append(("Div->FloorDiv", new))
    elif isinstance(node, ast.AugAssign) and type(node.op) in _BINOP:
        new = copy.copy(node)
        new.op = _BINOP[type(node.op)]()
        out.append((f"Aug{type(node.op).__name__}->{type(new.op).__name__}", new))
        out.append(("dropStatement", ast.Pass()))
    elif isinstance(node, ast.Compare):
        for k, op in enumerate(node.ops):
            if type(op) in _CMP:
                new = copy.copy(node)
                new.ops = list(node.ops)
                new.ops[k] = _CMP[type(op)]()
                out.append((f"{type(op).__name__}->{type(new.ops[k]).__name__}", new))
    elif isinstance(node, ast.BoolOp):
        new = copy.copy(node)
        new.op = _BOOL[type(node.op)]()
        out.append((f"{type(node.op).__name__}->{type(new.op).__name__}", new))
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not | ast.USub):
        out.append((f"drop{type(node.op).__name__}", node.operand))
        if _is_ceil_div(node):  # -(-a // b) -> a // b: rounds down instead of up
            assert isinstance(node.operand, ast.BinOp) and isinstance(
                node.operand.left, ast.UnaryOp
            )
            floor = ast.BinOp(
                left=node.operand.left.operand, op=ast.FloorDiv(), right=node.operand.right
            )
            out.append(("ceilDiv->floorDiv", floor))
    elif isinstance(node, ast.Call):
        out.extend(_call_changes(node))
    elif isinstance(node, ast.Tuple) and len(node.elts) > 1 and _is_key_tuple(node, parents):
        for k in range(len(node.elts)):  # a key that misses one of its inputs
            new = copy.copy(node)
            new.elts = node.elts[:k] + node.elts[k + 1 :]
            out.append((f"dropKey{k}", new))
    elif isinstance(node, ast.Dict):
        out.extend(_swap_entries(node))
    elif isinstance(node, ast.Module | ast.ClassDef):
        out.extend(_swap_constants(node))
    elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
        out.extend(_changed_defaults(node))
    elif isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool):
            out.append(("flipBool", ast.Constant(not v)))
        elif isinstance(v, int | float) and not isinstance(v, complex):
            out.append(("number+1", ast.Constant(v + 1)))
    elif isinstance(node, ast.For) and isinstance(node.iter, ast.Tuple | ast.List):
        elts = node.iter.elts
        if len(elts) > 1 and not all(isinstance(e, ast.Constant) for e in elts):
            for k in range(len(elts)):  # a loop over listed cases that forgets one
                new = copy.copy(node)
                new.iter = type(node.iter)(elts=elts[:k] + elts[k + 1 :], ctx=ast.Load())
                out.append((f"dropCase{k}", new))
    elif (isinstance(node, ast.Expr) and not isinstance(node.value, ast.Constant)) or (
        isinstance(node, ast.Assign)
        and all(isinstance(t, ast.Subscript | ast.Attribute) for t in node.targets)
    ):
        out.append(("dropStatement", ast.Pass()))  # an update or element write forgotten
    elif isinstance(node, ast.Break):
        out.append(("break->continue", ast.Continue()))
    elif isinstance(node, ast.Continue):
        out.append(("continue->break", ast.Break()))
    return out


class _Replace(ast.NodeTransformer):
    def __init__(self, target: int, new: ast.AST) -> None:
        self.target, self.new = target, new

    def generic_visit(self, node: ast.AST) -> ast.AST:
        if id(node) == self.target:
            return self.new
        return super().generic_visit(node)


def _short(text: str) -> str:
    first = text.splitlines()[0] if text else text
    return first if len(first) <= 90 and "\n" not in text else first[:87] + "..."


def mutants(
    module: str, path: Path, skip_functions: set[str], only_functions: set[str] | None = None
) -> list[Mutant]:
    """Every mutant of the file ``path`` (``module`` names it in the identifiers), in
    the functions ``only_functions`` (top-level names) where that is given."""
    text = path.read_text()
    tree = ast.parse(text)
    skip = _skipped_nodes(tree, skip_functions)
    no_lines = _no_mutate_lines(text)
    scopes = _scopes(tree)
    parents = {id(c): p for p in ast.walk(tree) for c in ast.iter_child_nodes(p)}
    seen: dict[str, int] = {}
    out: list[Mutant] = []
    for node in ast.walk(tree):
        if id(node) in skip or getattr(node, "lineno", None) in no_lines:
            continue
        scope = scopes.get(id(node), "<module>")
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            scope = scopes.get(id(node.body[0]), scope)  # its defaults are its own
        if only_functions is not None and scope.split(".")[0] not in only_functions:
            continue
        for change in _changes(node, parents):
            opname, new = change[0], change[1]
            before = change[2] if len(change) > 2 else ast.unparse(node)
            after = change[3] if len(change) > 2 else ast.unparse(new)
            line = change[4] if len(change) > 4 else getattr(node, "lineno", 0)
            if line in no_lines:
                continue
            h = hashlib.sha1(f"{before}|{after}".encode()).hexdigest()[:8]
            base = f"{module}:{scope}:{opname}:{h}"
            seen[base] = seen.get(base, 0) + 1
            ident = base if seen[base] == 1 else f"{base}#{seen[base]}"
            mutated = _Replace(id(node), new).visit(tree)
            src = ast.unparse(mutated)
            _Replace(id(new), node).visit(tree)  # put the original node back
            out.append(Mutant(ident, line, _short(before), _short(after), src))
    return out


def _write(path: Path, text: str) -> None:
    """Write a module and make sure no stale bytecode of it is used: Python checks the
    whole-second modification time and the size, which a one-character mutant written
    within the same second keeps."""
    path.write_text(text)
    for pyc in (path.parent / "__pycache__").glob(f"{path.stem}.*.pyc"):
        pyc.unlink()
    _write.stamp = getattr(_write, "stamp", int(time.time())) + 2  # type: ignore[attr-defined]
    os.utime(path, (_write.stamp, _write.stamp))  # type: ignore[attr-defined]


NEW_CLASSES = ("dropKwarg", "dropKey", "swapEntries", "swapConstants", "ceil->", "floor->",
               "dropCeil", "dropFloor", "Div->FloorDiv", "ceilDiv->", "default->None")  # fmt: skip
"""Operator names (prefixes) of the classes added for issue 28 (``--ops new``)."""


def operator_of(ident: str) -> str:
    """The operator part of a mutant's identifier ``module:function:operator:hash``."""
    return ident.split(":")[2]


def _mutants_of(key: str, cfg: dict, ops: tuple[str, ...] | None = None) -> list[Mutant]:
    only = cfg.get("only_functions")
    ms = mutants(
        key, ROOT / cfg["path"], set(cfg.get("skip_functions", [])), set(only) if only else None
    )
    if ops:
        ms = [m for m in ms if operator_of(m.ident).startswith(ops)]
    return ms


def _digest(*paths: Path) -> str:
    h = hashlib.sha1()
    for p in paths:
        h.update(p.read_bytes())
    return h.hexdigest()


def _run_tests(scratch: Path, tests: list[str], env_extra: dict[str, str], timeout: float):
    env = dict(os.environ, PYTHONPATH=str(scratch / "src"), **env_extra)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    cmd = [sys.executable, "-m", "pytest", *_PYTEST_ARGS, *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, ""
    tail = r.stdout.decode(errors="replace").strip().splitlines()[-1:] or [""]
    return ("survived" if r.returncode == 0 else "killed"), time.perf_counter() - t0, tail[0]


_PYTEST_ARGS = ["-x", "-q", "--no-header", "-p", "no:cacheprovider", "-o",
                "addopts=--strict-markers"]  # fmt: skip


def _ours(name: str) -> bool:
    return name.split(".")[0] in ("unicyclist", "tests")


class _ForkRunner:
    """Runs the tests in a forked child of a process that has imported their
    dependencies once (numpy, scipy, control, numba, pytest...), so that each mutant
    costs the tests and the project's own modules, not the interpreter's start."""

    def __init__(self, scratch: Path, tests: list[str]) -> None:
        import pytest

        self.tests = tests
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        if str(scratch / "src") not in sys.path:
            sys.path.insert(0, str(scratch / "src"))
        # tests that start `python -m unicyclist` in a subprocess must import the mutant
        # too, not whatever copy the environment has installed
        os.environ["PYTHONPATH"] = str(scratch / "src")
        os.chdir(ROOT)
        # import what the tests import, then forget the project's own modules
        self._quiet(lambda: pytest.main(["--collect-only", *_PYTEST_ARGS, *tests]))
        for name in [n for n in sys.modules if _ours(n)]:
            del sys.modules[name]

    @staticmethod
    def _quiet(fn):
        saved = os.dup(1), os.dup(2)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        try:
            return fn()
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(null)

    def __call__(self, timeout: float) -> tuple[str, float, str]:
        import pytest

        sys.stdout.flush()
        t0 = time.perf_counter()
        pid = os.fork()
        if pid == 0:  # the child runs the tests on the freshly imported mutant
            code = 3
            try:
                for name in [n for n in sys.modules if _ours(n)]:
                    del sys.modules[name]
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, 1)
                os.dup2(null, 2)
                code = int(pytest.main([*_PYTEST_ARGS, *self.tests]))
            finally:
                os._exit(code)
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                code = os.waitstatus_to_exitcode(status)
                return ("survived" if code == 0 else "killed"), time.perf_counter() - t0, ""
            if time.perf_counter() - t0 > timeout:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return "timeout", time.perf_counter() - t0, ""
            time.sleep(0.02)


def run_module(
    key: str,
    cfg: dict,
    equivalent: dict[str, str],
    scratch: Path,
    *,
    fresh: bool,
    verbose: bool,
    keep_killed: bool = False,
    cached_only: bool = False,
    sample: int = 0,
    seed: int = 0,
    deadline: float = math.inf,
    ops: tuple[str, ...] | None = None,
):
    """Run every mutant of one configured module; returns its counts and survivors.
    ``cached_only``: run nothing, count what the cache holds (``not_run``: the rest);
    ``deadline`` (a ``time.time()``): start no mutant after it (the rest: ``not_run``);
    ``ops``: only the mutants whose operator starts with one of these."""
    rel = cfg["path"]
    tests = [*cfg["tests"], *cfg.get("pytest_args", [])]
    env_extra = {k: str(v) for k, v in cfg.get("env", {}).items()}
    ms = _mutants_of(key, cfg, ops)
    of = len(ms)
    if 0 < sample < of:  # a seeded sample, in the module's order
        keep = set(random.Random(f"{seed}:{key}").sample(range(of), sample))
        ms = [m for k, m in enumerate(ms) if k in keep]
    test_paths = [ROOT / t.split("::")[0] for t in cfg["tests"]] + [ROOT / "tests" / "conftest.py"]
    tdig = _digest(*sorted(set(test_paths)))
    CACHE.mkdir(exist_ok=True)
    cache_file = CACHE / f"{key.replace('/', '_')}.json"
    cache = {} if fresh or not cache_file.exists() else json.loads(cache_file.read_text())
    target = scratch / rel
    original = target.read_text()
    run: Any = None
    base_t = 0.0
    if not cached_only:
        # baseline: the unmutated (re-printed) module must pass, and gives the time limit
        _write(target, ast.unparse(ast.parse(original)))
        if not hasattr(os, "fork"):  # fresh interpreters where there is no fork

            def run(timeout: float) -> tuple[str, float, str]:
                return _run_tests(scratch, tests, env_extra, timeout)
        else:
            run = _ForkRunner(scratch, tests)
        status, base_t, tail = run(1800.0)
        if status != "survived":
            raise SystemExit(f"{key}: the tests fail on the unmutated module: {tail}")
    limit = 4.0 * base_t + 60.0  # generous: a loaded machine slows single runs down
    counts: dict[str, float] = {
        "mutants": 0, "killed": 0, "equivalent": 0, "survived": 0, "timeout": 0, "not_run": 0
    }  # fmt: skip
    survivors, stale = [], []
    t_mod = time.perf_counter()
    for m in ms:
        ck = hashlib.sha1(f"{m.source}|{tests}|{env_extra}".encode()).hexdigest()
        hit = cache.get(ck)
        if isinstance(hit, dict) and (
            hit["tests"] == tdig or (keep_killed and hit["status"] != "survived")
        ):
            status = hit["status"]
        elif cached_only or time.time() > deadline:
            counts["not_run"] += 1
            continue
        else:
            _write(target, m.source)
            status, dt, _ = run(limit)
            if verbose:
                print(f"  ({dt:.1f} s)", end="")
            cache[ck] = {"status": status, "tests": tdig}
            cache_file.write_text(json.dumps(cache))
        counts["mutants"] += 1
        if status in ("killed", "timeout"):
            counts["killed"] += 1
            counts["timeout"] += status == "timeout"
            if m.ident in equivalent:
                stale.append(m.ident)
        elif m.ident in equivalent:
            counts["equivalent"] += 1
        else:
            counts["survived"] += 1
            survivors.append(m)
        if verbose:
            print(f"  {status:9s} {m.ident}  L{m.line}: {m.before} -> {m.after}", flush=True)
    if not cached_only:
        _write(target, original)
    counts["seconds"] = round(time.perf_counter() - t_mod, 1)
    counts["baseline_s"] = round(base_t, 1)
    if len(ms) < of:
        counts["sampled_from"] = of
    return counts, survivors, stale


def _report(key: str, cfg: dict, equivalent: dict[str, str], scratch: Path, **kw) -> dict:
    c, survivors, stale = run_module(key, cfg, equivalent, scratch, **kw)
    for m in survivors:
        print(f"  SURVIVED {m.ident}  L{m.line}: {m.before} -> {m.after}")
    for s in stale:
        print(f"  note: {s} is listed as equivalent but was killed")
    print(
        f"  {key}: {c['mutants']} mutants, {c['killed']} killed ({c['timeout']} by time "
        f"limit), {c['equivalent']} equivalent, {c['survived']} survived, score "
        f"{_score(c):.3f} ({c['seconds']} s; tests {c['baseline_s']} s per run)"
        + (f"; {c['not_run']} not run yet" if c.get("not_run") else ""),
        flush=True,
    )
    if c.get("sampled_from"):
        lo, hi = wilson(c["killed"] + c["equivalent"], c["mutants"])
        print(
            f"  {key}: a seeded sample of {c['mutants']} of its {c['sampled_from']} mutants; "
            f"score 95 % interval [{lo:.3f}, {hi:.3f}]",
            flush=True,
        )
    return c


def _isolated(key: str, cfg: dict, equivalent: dict[str, str], scratch: Path, **kw) -> dict:
    """:func:`_report` in a forked child of this still light process, so that each
    module's settings (``env``, read by numba at import) and imports start afresh."""
    if not hasattr(os, "fork"):
        return _report(key, cfg, equivalent, scratch, **kw)
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = Path(f.name)
    sys.stdout.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.environ.update({k: str(v) for k, v in cfg.get("env", {}).items()})
            out.write_text(json.dumps(_report(key, cfg, equivalent, scratch, **kw)))
            code = 0
        except BaseException:
            traceback.print_exc()  # the child's exit below would swallow it
        finally:
            sys.stdout.flush()
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    text = out.read_text()
    out.unlink()
    if os.waitstatus_to_exitcode(status) != 0 or not text:
        raise SystemExit(f"{key}: the mutation run failed")
    return json.loads(text)


def wilson(k: float, n: float, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n`` (binomial sampling)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    mid = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, mid - half), min(1.0, mid + half)


_CI = {"changed": "HEAD~1", "sample": 10, "budget": 240.0, "fail_under": 0.8}
"""What ``--ci`` means: the tables whose module or tests the last commit changed, a
seeded sample of 10 mutants of each, four minutes in all, and a score of 0.8 at least
(a sample of 10 from a module scoring 0.95 has three survivors about one time in 85)."""


def by_path(counts: dict[str, dict], paths: dict[str, str]) -> dict[str, dict]:
    """The tables' counts summed per module path (two tables may split one module),
    each with its score."""
    out: dict[str, dict] = {}
    for key, c in counts.items():
        row = out.setdefault(
            paths[key], dict.fromkeys(("mutants", "killed", "equivalent", "survived"), 0)
        )
        for f in ("mutants", "killed", "equivalent", "survived"):
            row[f] += c[f]
    for row in out.values():
        row["score"] = round(_score(row), 4)
    return out


def tables_for(files: list[str], config: dict[str, dict]) -> list[str]:
    """The tables (in config order) whose module or one of whose test files is among
    ``files`` (paths relative to the repository root)."""
    changed = set(files)
    out = []
    for key, cfg in config.items():
        tests = {t.split("::")[0] for t in cfg["tests"]}
        if cfg["path"] in changed or tests & changed:
            out.append(key)
    return out


def _changed_files(rev: str) -> list[str] | None:
    """Files that differ from ``rev`` (committed or not) and new untracked files; None
    where git cannot tell."""
    try:
        diff = subprocess.run(
            ["git", "diff", "--name-only", rev, "--"], cwd=ROOT, capture_output=True, text=True
        )
        new = subprocess.run(
            ["git", "ls-files", "--others", "--exclude-standard"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
    except OSError:
        return None
    if diff.returncode != 0:
        return None
    return diff.stdout.split() + new.stdout.split()


def _score(c: dict) -> float:
    return (c["killed"] + c["equivalent"]) / c["mutants"] if c["mutants"] else 1.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modules", nargs="*", help="config keys (default: all, in config order)")
    ap.add_argument("--list", action="store_true", help="list the mutants, run nothing")
    ap.add_argument("--fresh", action="store_true", help="ignore cached outcomes")
    ap.add_argument(
        "--keep-killed",
        action="store_true",
        help="while adding tests: reuse cached kills from older test files, rerun the rest",
    )
    ap.add_argument(
        "--cached-only",
        action="store_true",
        help="run nothing: the figures of the cached outcomes (a run cut short)",
    )
    ap.add_argument("-v", "--verbose", action="store_true", help="one line per mutant")
    ap.add_argument(
        "--sample",
        type=int,
        default=0,
        metavar="N",
        help="a seeded random sample of N mutants per module (0: all)",
    )
    ap.add_argument("--seed", type=int, default=0, help="the seed of --sample")
    ap.add_argument(
        "--changed",
        metavar="REV",
        help="only the tables whose module or tests changed since the git revision REV",
    )
    ap.add_argument(
        "--budget",
        type=float,
        default=0.0,
        metavar="S",
        help="start no mutant after S seconds in all (the rest: not_run; 0: no limit)",
    )
    ap.add_argument(
        "--fail-under",
        type=float,
        default=None,
        metavar="SCORE",
        help="exit 1 when the overall score of what ran is below SCORE",
    )
    ap.add_argument(
        "--ops",
        metavar="OP,...",
        help="only mutants whose operator starts with one of these ('new': the issue-28 classes)",
    )
    ap.add_argument(
        "--ci",
        action="store_true",
        help=f"the CI subset: --changed {_CI['changed']} --sample {_CI['sample']} "
        f"--budget {_CI['budget']:g} --fail-under {_CI['fail_under']} unless given",
    )
    args = ap.parse_args(argv)
    ops: tuple[str, ...] | None = None
    if args.ops:
        names = [o.strip() for o in args.ops.split(",") if o.strip()]
        ops = tuple(x for o in names for x in (NEW_CLASSES if o == "new" else (o,)))
    if args.ci:
        args.changed = args.changed or _CI["changed"]
        args.sample = args.sample or _CI["sample"]
        args.budget = args.budget or _CI["budget"]
        args.fail_under = _CI["fail_under"] if args.fail_under is None else args.fail_under
    config = tomllib.loads(CONFIG.read_text())["modules"]
    equivalent = {
        k: v["reason"] for k, v in tomllib.loads(EQUIVALENT.read_text()).get("mutant", {}).items()
    }
    keys = args.modules or list(config)
    unknown = [k for k in keys if k not in config]
    if unknown:
        ap.error(f"unknown module {unknown[0]!r}; configured: {', '.join(config)}")
    if args.changed:
        files = _changed_files(args.changed)
        if files is None and args.ci:  # a shallow clone without the last commit's parent
            print(f"--ci: git cannot compare with {args.changed!r}; nothing to run")
            return 0
        if files is None:
            ap.error(f"--changed: git cannot compare with {args.changed!r}")
        picked = set(tables_for(files, config))
        keys = [k for k in keys if k in picked]
        print(f"changed since {args.changed}: {', '.join(keys) or 'no configured module'}")
    deadline = time.time() + args.budget if args.budget > 0 else math.inf
    if args.list:
        for k in keys:
            for m in _mutants_of(k, config[k], ops):
                print(f"{m.ident}  L{m.line}: {m.before} -> {m.after}")
        return 0
    total = {"mutants": 0, "killed": 0, "equivalent": 0, "survived": 0}
    not_run = 0
    per_module = {}
    per_count: dict[str, dict] = {}
    sampled: dict[str, dict] = {}
    tmp = tempfile.TemporaryDirectory(prefix="unicyclist-mutation-")
    scratch = Path(tmp.name)
    # the numba caches come along (copy2 keeps the time stamps they are keyed on): the
    # compiled controller steps (cfunc) load from them even with NUMBA_DISABLE_JIT set
    shutil.copytree(ROOT / "src", scratch / "src", ignore=shutil.ignore_patterns("*.egg-info"))
    for k in keys:
        print(f"== {k} ({config[k]['path']}; tests: {' '.join(config[k]['tests'])})", flush=True)
        c = _isolated(
            k,
            config[k],
            equivalent,
            scratch,
            fresh=args.fresh,
            verbose=args.verbose,
            keep_killed=args.keep_killed,
            cached_only=args.cached_only,
            sample=args.sample,
            seed=args.seed,
            deadline=deadline,
            ops=ops,
        )
        if c.get("sampled_from"):
            lo, hi = wilson(c["killed"] + c["equivalent"], c["mutants"])
            sampled[k] = {"of": c["sampled_from"], "n": c["mutants"], "seed": args.seed,
                          "score_95": [round(lo, 4), round(hi, 4)]}  # fmt: skip
        per_module[k] = round(_score(c), 4)
        per_count[k] = c
        for f in total:
            total[f] += c[f]
        not_run += c.get("not_run", 0)
    tmp.cleanup()
    extra: dict[str, Any] = {"not_run": not_run} if not_run else {}
    if sampled:
        extra["sampled"] = sampled
    paths = {k: config[k]["path"] for k in per_count}
    score = round(_score(total), 4)
    print(
        json.dumps(
            {**total, "score": score, **extra, "tables": per_module,
             "modules": by_path(per_count, paths)}
        )
    )  # fmt: skip
    if args.fail_under is not None and score < args.fail_under:
        print(f"mutation score {score} is below {args.fail_under}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
