"""The mutant generator of benchmarks/mutation.py: small modules in, the expected mutants
out, with identifiers that stay put when the code around them moves."""

from __future__ import annotations

import ast
import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parent.parent / "benchmarks" / "mutation.py"


def _load():
    spec = importlib.util.spec_from_file_location("unicyclist_mutation_tool", _PATH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


tool = _load()


def _mutants(tmp_path: Path, source: str, op: str | None = None, **kw):
    f = tmp_path / "m.py"
    f.write_text(textwrap.dedent(source))
    ms = tool.mutants("m", f, set(), **kw)
    return [m for m in ms if op is None or m.ident.split(":")[2].startswith(op)]


def _runs(m) -> None:
    """The mutated module is valid Python."""
    compile(m.source, "<mutant>", "exec")


# ---------------------------------------------------------------- a keyword argument dropped


def test_drop_keyword_argument_at_a_call(tmp_path):
    src = """
    def design(params, sample_period=0.01):
        return make(params, sample_period=sample_period, method="zoh")
    """
    ms = _mutants(tmp_path, src, "dropKwarg")
    assert [m.after for m in ms] == [
        "(without sample_period=sample_period)",
        "(without method='zoh')",
    ]
    assert all(m.ident.startswith("m:design:dropKwarg:") for m in ms)
    tree = ast.parse(ms[0].source)
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call))
    assert [k.arg for k in call.keywords] == ["method"]
    _runs(ms[1])


def test_double_star_options_are_not_dropped(tmp_path):
    ms = _mutants(tmp_path, "def f(**kw):\n    return g(1, **kw)\n", "dropKwarg")
    assert ms == []


# ---------------------------------------------------------------- a key missing one element


def test_cache_key_tuple_loses_each_element(tmp_path):
    src = """
    _CACHE = {}
    def cached(params, sample_period):
        key = (params, float(sample_period))
        if key not in _CACHE:
            _CACHE[key] = object()
        return _CACHE[key]
    """
    ms = _mutants(tmp_path, src, "dropKey")
    assert [(m.before, m.after) for m in ms] == [
        ("(params, float(sample_period))", "(float(sample_period),)"),
        ("(params, float(sample_period))", "(params,)"),
    ]
    assert [m.ident.split(":")[2] for m in ms] == ["dropKey0", "dropKey1"]


def test_subscript_of_a_cache_and_dict_display_keys(tmp_path):
    src = """
    def f(memo, a, b, grid):
        memo[a, b] = 1
        table = {(a, b): 2}
        return grid[a, b]
    """
    ms = _mutants(tmp_path, src, "dropKey")
    # memo[a, b] and the dict display's key, not the array index grid[a, b]
    assert len(ms) == 4
    assert all("grid" not in m.before for m in ms)


# ---------------------------------------------------------------- two entries / constants swapped


def test_two_entries_of_a_mapping_swapped(tmp_path):
    src = """
    NAMES = {0: "upright", 1: "fell_forward", 2: "fell_sideways"}
    """
    ms = _mutants(tmp_path, src, "swapEntries")
    assert [m.after for m in ms] == [
        "{0: 'fell_forward', 1: 'upright'}",
        "{1: 'fell_sideways', 2: 'fell_forward'}",
    ]
    ns: dict = {}
    exec(ms[0].source, ns)
    assert ns["NAMES"] == {0: "fell_forward", 1: "upright", 2: "fell_sideways"}


def test_data_tables_and_sentences_are_not_swapped(tmp_path):
    src = """
    DATA = {"m_w": 2.1, "r_w": 0.2}
    HELP = {"m_w": "wheel mass, kg", "r_w": "wheel radius, m"}
    SAME = {"a": 1, "b": 1}
    """
    assert _mutants(tmp_path, src, "swapEntries") == []


def test_two_named_constants_swapped(tmp_path):
    src = """
    FALL_FORWARD = 1
    FALL_SIDEWAYS = 2
    lower = 3
    """
    ms = _mutants(tmp_path, src, "swapConstants")
    assert len(ms) == 1
    m = ms[0]
    assert m.ident.startswith("m:<module>:swapConstants:")
    assert m.line == 2
    assert (m.before, m.after) == (
        "FALL_FORWARD = 1; FALL_SIDEWAYS = 2",
        "FALL_FORWARD = 2; FALL_SIDEWAYS = 1",
    )
    ns: dict = {}
    exec(m.source, ns)
    assert (ns["FALL_FORWARD"], ns["FALL_SIDEWAYS"], ns["lower"]) == (2, 1, 3)


def test_constants_in_a_class_body_swapped(tmp_path):
    src = """
    class Outcome:
        OK = "ok"
        FELL = "fell"
    """
    ms = _mutants(tmp_path, src, "swapConstants")
    assert [m.after for m in ms] == ["OK = 'fell'; FELL = 'ok'"]


# ---------------------------------------------------------------- partitions


def test_floor_division_and_true_division_at_a_partition(tmp_path):
    src = """
    import math
    def chunks(n, size, x, y):
        a = n // size
        b = int(n / size)
        c = x / y
        return a, b, c
    """
    ops = [(m.ident.split(":")[2], m.before) for m in _mutants(tmp_path, src, None)]
    assert ("FloorDiv->Div", "n // size") in ops
    assert ("Div->FloorDiv", "n / size") in ops  # inside int(): a partition
    assert ("Div->FloorDiv", "x / y") not in ops  # plain arithmetic: only Div->Mult


def test_ceil_and_floor_swapped_or_dropped(tmp_path):
    src = """
    import math
    def n_chunks(n, size):
        return math.ceil(n / size)
    """
    ms = _mutants(tmp_path, src, None)
    by_op = {m.ident.split(":")[2]: m for m in ms}
    assert by_op["ceil->floor"].after == "math.floor(n / size)"
    assert by_op["dropCeil"].after == "n / size"
    assert by_op["Div->FloorDiv"].after == "n // size"  # ceil's argument: a partition
    ns: dict = {}
    exec(by_op["ceil->floor"].source, ns)
    assert ns["n_chunks"](10, 4) == 2


def test_ceiling_division_idiom_rounds_down(tmp_path):
    ms = _mutants(tmp_path, "def f(n, k):\n    return -(-n // k)\n", "ceilDiv")
    assert [(m.before, m.after) for m in ms] == [("-(-n // k)", "n // k")]
    ns: dict = {}
    exec(ms[0].source, ns)
    assert ns["f"](10, 4) == 2


# ---------------------------------------------------------------- a default changed


def test_default_of_a_parameter_set_to_none(tmp_path):
    src = """
    def design(params, method="zoh", *, period=DEFAULT_PERIOD, cache=None, n=3, flag=True):
        return params
    """
    ms = _mutants(tmp_path, src, "default->None")
    assert [(m.before, m.after) for m in ms] == [
        ("method='zoh'", "method=None"),
        ("period=DEFAULT_PERIOD", "period=None"),
    ]
    assert all(m.ident.startswith("m:design:default->None:") for m in ms)
    # numbers and booleans keep their own mutants
    ops = {m.ident.split(":")[2] for m in _mutants(tmp_path, src)}
    assert {"number+1", "flipBool"} <= ops


def test_methods_defaults_carry_the_method_name(tmp_path):
    src = """
    class Designer:
        def run(self, mode="fast"):
            return mode
    """
    (m,) = _mutants(tmp_path, src, "default->None")
    assert m.ident.startswith("m:Designer.run:default->None:")


# ---------------------------------------------------------------- stability and exclusions


def test_identifiers_do_not_move_with_line_numbers(tmp_path):
    src = """
    NAMES = {0: "a", 1: "b"}
    A = 1
    B = 2
    def f(x, y=NAME):
        key = (x, y)
        return g(x, opt=y), math.ceil(x)
    """
    first = [m.ident for m in _mutants(tmp_path, src)]
    shifted = [m.ident for m in _mutants(tmp_path, "\n\n# a comment\n" + textwrap.dedent(src))]
    assert first == shifted
    assert len(set(first)) == len(first)


def test_only_functions_and_no_mutate_lines(tmp_path):
    src = """
    A = 1
    B = 2
    def f(x, mode="a"):
        return g(x, opt=1)
    def h(x):
        return g(x, opt=2)  # pragma: no mutate
    """
    idents = [m.ident for m in _mutants(tmp_path, src, only_functions={"f"})]
    assert idents and all(i.startswith("m:f:") for i in idents)
    assert any(":default->None:" in i for i in idents)
    all_idents = [m.ident for m in _mutants(tmp_path, src)]
    assert not any(i.startswith("m:h:dropKwarg") for i in all_idents)
    assert any(":swapConstants:" in i for i in all_idents)


def test_raise_arguments_are_not_mutated(tmp_path):
    src = """
    def f(x):
        raise ValueError(msg(x, where=1))
    """
    assert _mutants(tmp_path, src, "dropKwarg") == []


def test_module_table_counts_by_path():
    counts = {
        "a": {"mutants": 4, "killed": 3, "equivalent": 1, "survived": 0},
        "a-loop": {"mutants": 2, "killed": 1, "equivalent": 0, "survived": 1},
        "b": {"mutants": 0, "killed": 0, "equivalent": 0, "survived": 0},
    }
    paths = {"a": "src/a.py", "a-loop": "src/a.py", "b": "src/b.py"}
    out = tool.by_path(counts, paths)
    assert out["src/a.py"] == {
        "mutants": 6, "killed": 4, "equivalent": 1, "survived": 1, "score": 0.8333
    }  # fmt: skip
    assert out["src/b.py"]["score"] == 1.0


@pytest.mark.parametrize(
    ("changed", "expected"),
    [
        (["src/unicyclist/x.py"], ["x"]),
        (["tests/test_x.py"], ["x"]),
        (["src/unicyclist/y.py", "docs/a.md"], ["y", "y-loop"]),
        (["README.md"], []),
    ],
)
def test_changed_files_select_their_tables(changed, expected):
    config = {
        "x": {"path": "src/unicyclist/x.py", "tests": ["tests/test_x.py"]},
        "y": {"path": "src/unicyclist/y.py", "tests": ["tests/test_y.py::test_one"]},
        "y-loop": {"path": "src/unicyclist/y.py", "tests": ["tests/test_y.py"]},
    }
    assert tool.tables_for(changed, config) == expected


def test_new_classes_filter_keeps_only_the_issue_28_mutants(tmp_path):
    src = """
    import math
    CODES = {0: "a", 1: "b"}
    A = 1
    B = 2
    def f(x, n, mode="m"):
        key = (x, n)
        y = x + 1
        return g(x, opt=1), math.ceil(n / 2), -(-n // 2)
    """
    ms = _mutants(tmp_path, src)
    new = {
        tool.operator_of(m.ident)
        for m in ms
        if tool.operator_of(m.ident).startswith(tool.NEW_CLASSES)
    }
    old = {tool.operator_of(m.ident) for m in ms} - new
    assert new == {
        "swapEntries", "swapConstants", "default->None", "dropKey0", "dropKey1", "dropKwarg",
        "ceil->floor", "dropCeil", "Div->FloorDiv", "ceilDiv->floorDiv",
    }  # fmt: skip
    assert {"Add->Sub", "number+1", "FloorDiv->Div", "dropUSub"} <= old


def test_the_style_of_a_plot_is_not_mutated(tmp_path):
    """A line's width, a marker's size, a colour, a font size: how a figure looks, not
    what it shows; the data, the labels and the statements are mutated as ever."""
    ms = _mutants(
        tmp_path,
        """
        def draw(ax, t, y):
            ax.plot(t, y, "k--", lw=0.8, color="C2", ms=4, label="y")
            ax.legend(fontsize=8)
            ax.set(xlabel="t", ylim=(0, 1))
        """,
    )
    for m in ms:
        _runs(m)
    dropped = [m.after for m in ms if m.ident.split(":")[2] == "dropKwarg"]
    assert not any(k in a for a in dropped for k in ("lw=", "color=", "ms=", "fontsize="))
    numbers = sorted(m.before for m in ms if m.ident.split(":")[2] == "number+1")
    assert numbers == ["0", "1"]  # the axis range's, not 0.8, 4 or 8
    ops = {m.ident.split(":")[2] for m in ms}
    assert "dropStatement" in ops  # the plot and the legend can still go
    assert any(m.after == "(without label='y')" for m in ms)  # a label is not style
    assert any(m.after == "(without ylim=(0, 1))" for m in ms)  # nor an axis range
    assert tool.STYLE_KEYWORDS >= {"lw", "ms", "color", "fontsize"}
