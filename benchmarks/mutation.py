"""Mutation testing of the core modules: how many planted bugs the fast tests catch.

Each mutant is a copy of one module with one small change (an operator, a comparison, a
number, a boolean). The module's fast test selection (``benchmarks/mutation.toml``) runs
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
``if TYPE_CHECKING`` blocks, and lines marked ``# pragma: no mutate``.

Usage (long: run it by hand, not in CI; run it niced on a shared machine)::

    nice -n 10 python benchmarks/mutation.py                 # every configured module
    nice -n 10 python benchmarks/mutation.py params linear   # some modules (config keys)
    python benchmarks/mutation.py --list params              # the mutants, not run
    nice -n 10 python benchmarks/mutation.py --sample 60 sim/engine-loop   # a seeded sample

Modules configured with ``NUMBA_DISABLE_JIT`` still load the compiled plant and controller
steps (``cfunc``) from numba's cache in ``src/``: in a fresh checkout, run their tests once
with the JIT (``pytest tests/test_sim_batch.py``) before mutating them.

``--sample N`` runs a seeded random sample of N mutants of each module (``--seed``
picks it; the same seed gives the same sample) and states the score with its 95 %
Wilson interval, for a module too slow to run whole.

Results are cached in ``.mutation-cache/`` by mutant and test files, so a rerun only runs
what changed (``--fresh`` ignores the cache; ``--keep-killed``, while tests are being
added, keeps the kills found with older test files and reruns only the survivors). The last line printed is
one line of JSON ``{"mutants", "killed", "equivalent", "survived", "score", ...}`` with
``score = (killed + equivalent) / mutants``.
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


def _changes(node: ast.AST) -> list[tuple[str, ast.AST]]:
    """(operator name, mutated copy) for each single change of ``node`` itself."""
    out: list[tuple[str, ast.AST]] = []
    new: Any
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOP:
        new = copy.copy(node)
        new.op = _BINOP[type(node.op)]()
        out.append((f"{type(node.op).__name__}->{type(new.op).__name__}", new))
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
    seen: dict[str, int] = {}
    out: list[Mutant] = []
    for node in ast.walk(tree):
        if id(node) in skip or getattr(node, "lineno", None) in no_lines:
            continue
        if only_functions is not None and scopes.get(id(node), "").split(".")[0] not in (
            only_functions
        ):
            continue
        for opname, new in _changes(node):
            before = ast.unparse(node)
            after = ast.unparse(new)
            h = hashlib.sha1(f"{before}|{after}".encode()).hexdigest()[:8]
            base = f"{module}:{scopes.get(id(node), '<module>')}:{opname}:{h}"
            seen[base] = seen.get(base, 0) + 1
            ident = base if seen[base] == 1 else f"{base}#{seen[base]}"
            mutated = _Replace(id(node), new).visit(tree)
            src = ast.unparse(mutated)
            _Replace(id(new), node).visit(tree)  # put the original node back
            line = getattr(node, "lineno", 0)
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


def _mutants_of(key: str, cfg: dict) -> list[Mutant]:
    only = cfg.get("only_functions")
    return mutants(
        key, ROOT / cfg["path"], set(cfg.get("skip_functions", [])), set(only) if only else None
    )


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
):
    """Run every mutant of one configured module; returns its counts and survivors.
    ``cached_only``: run nothing, count what the cache holds (``not_run``: the rest)."""
    rel = cfg["path"]
    tests = [*cfg["tests"], *cfg.get("pytest_args", [])]
    env_extra = {k: str(v) for k, v in cfg.get("env", {}).items()}
    ms = _mutants_of(key, cfg)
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
        elif cached_only:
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
    args = ap.parse_args(argv)
    config = tomllib.loads(CONFIG.read_text())["modules"]
    equivalent = {
        k: v["reason"] for k, v in tomllib.loads(EQUIVALENT.read_text()).get("mutant", {}).items()
    }
    keys = args.modules or list(config)
    unknown = [k for k in keys if k not in config]
    if unknown:
        ap.error(f"unknown module {unknown[0]!r}; configured: {', '.join(config)}")
    if args.list:
        for k in keys:
            for m in _mutants_of(k, config[k]):
                print(f"{m.ident}  L{m.line}: {m.before} -> {m.after}")
        return 0
    total = {"mutants": 0, "killed": 0, "equivalent": 0, "survived": 0}
    not_run = 0
    per_module = {}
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
        )
        if c.get("sampled_from"):
            lo, hi = wilson(c["killed"] + c["equivalent"], c["mutants"])
            sampled[k] = {"of": c["sampled_from"], "n": c["mutants"], "seed": args.seed,
                          "score_95": [round(lo, 4), round(hi, 4)]}  # fmt: skip
        per_module[k] = round(_score(c), 4)
        for f in total:
            total[f] += c[f]
        not_run += c.get("not_run", 0)
    tmp.cleanup()
    extra: dict[str, Any] = {"not_run": not_run} if not_run else {}
    if sampled:
        extra["sampled"] = sampled
    print(json.dumps({**total, "score": round(_score(total), 4), **extra, "modules": per_module}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
