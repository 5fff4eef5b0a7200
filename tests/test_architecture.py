"""The import graph runs downwards only: no module imports a layer above its own.

Layers, from the bottom (GUIDE.md, "Layout"): errors; params and states; mechanics;
linear; analysis; design; controllers; sim; studies and export; verify; report and
animation; cli.
Every ``import`` of a ``unicyclist`` module counts, inside functions too (a lazy import
is still an arrow); imports under ``if TYPE_CHECKING:`` are annotations only and do not.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src" / "unicyclist"

LAYERS: dict[str, int] = {
    "errors": 0,
    "params": 1,
    "states": 1,
    "atomic": 1,
    "outlock": 1,
    "seeds": 1,
    "memory": 1,
    "layout": 1,
    "checks": 1,
    "mechanics": 2,
    "linear": 3,
    "analysis": 4,
    "design": 5,
    "controllers": 6,
    "sim": 7,
    "studies": 8,
    "export": 8,
    "hil": 8,
    "gym": 8,
    "verify": 9,
    "report": 10,
    "animation": 10,
    "cli": 11,
    "__init__": 12,
    "__main__": 12,
}
"""Rank of each top-level module or package of ``unicyclist``."""


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                skip.update(id(n) for n in ast.walk(sub))
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "unicyclist":
                out += [(node.lineno, f"unicyclist.{a.name}") for a in node.names]
            elif node.module.startswith("unicyclist."):
                out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("unicyclist.")]
    return out


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "generated" not in p.parts)


def test_every_room_has_a_layer():
    rooms = {p.relative_to(SRC).parts[0].removesuffix(".py") for p in _modules()}
    assert rooms <= LAYERS.keys(), f"add {sorted(rooms - LAYERS.keys())} to LAYERS"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_no_upward_import(path):
    room = path.relative_to(SRC).parts[0].removesuffix(".py")
    rank = LAYERS[room]
    upward = [
        f"line {line}: {target} ({_room(target)}, layer {LAYERS.get(_room(target))})"
        for line, target in _imports(path)
        if LAYERS.get(_room(target), -1) > rank
    ]
    assert not upward, f"{room} (layer {rank}) imports upwards: " + "; ".join(upward)


def test_design_imports_neither_controllers_nor_sim():
    for path in (SRC / "design").rglob("*.py"):
        rooms = {_room(t) for _, t in _imports(path)}
        assert not rooms & {"controllers", "sim"}, path


MAX_LINES = 120
MAX_PARAMETERS = 12

SIZE_EXEMPT = {"sim/engine.py": {"run_one", "_record_row"}}
"""The compiled sample loop and its row writer: split into stages (ordinary or inlined
numba functions, over the run's structures or over plain arrays) they stay bit-for-bit
equal but run up to 2-4 times slower (numba counts the references of every array handed
to a stage, each sample); measured with ``benchmarks/simulate.py``, issue 26."""


def _functions(path: Path) -> list[tuple[str, int, int]]:
    """(name, lines, parameters) of every function in ``path`` (``self``/``cls`` not counted)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            a = node.args
            names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
            count = len(names) + (a.vararg is not None) + (a.kwarg is not None)
            count -= bool(names) and names[0] in ("self", "cls")
            out.append((node.name, node.end_lineno - node.lineno + 1, count))
    return out


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_functions_are_short_and_take_few_parameters(path):
    """No function over 120 lines or with over 12 parameters outside generated code: a
    kernel that needs many arrays takes a bundle described by a layout (issue 26.5)."""
    exempt = SIZE_EXEMPT.get(str(path.relative_to(SRC)), set())
    long = [
        f"{name} ({lines} lines, {count} parameters)"
        for name, lines, count in _functions(path)
        if (lines > MAX_LINES or count > MAX_PARAMETERS) and name not in exempt
    ]
    assert not long, f"{path.relative_to(SRC)}: " + "; ".join(long)


def test_the_size_rule_counts_what_it_says(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    args = ", ".join(f"a{i}" for i in range(MAX_PARAMETERS + 1))
    src = tmp_path / "m.py"
    src.write_text(
        f"def long():\n{body}\n\ndef wide({args}):\n    pass\n\n"
        "class C:\n    def ok(self, " + ", ".join(f"b{i}" for i in range(MAX_PARAMETERS)) + "):\n"
        "        pass\n",
        encoding="utf-8",
    )
    found = {name: (lines, count) for name, lines, count in _functions(src)}
    assert found["long"] == (MAX_LINES + 1, 0)
    assert found["wide"] == (2, MAX_PARAMETERS + 1)
    assert found["ok"] == (2, MAX_PARAMETERS)
