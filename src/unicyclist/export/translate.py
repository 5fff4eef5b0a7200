"""Translate compiled controller steps (numba functions) into C99, from their own source.

The runtime controllers are written once, as numba functions over flat float64 arrays
(state ``z``, measurements ``y``, references ``r``, constants ``c``, commands ``u``).
This module reads such a function by its Python object (:func:`inspect.getsource` and
:mod:`ast`) and writes the same computation as C, so the firmware follows the function
wherever it lives and whatever it becomes: there is no second copy of the logic.

The translation *specialises* the step for one bound controller. The constant vector
``c`` is known when the firmware is generated, so every quantity computed from it alone
(sizes, offsets, indices, flags such as the Kalman form or the quantisation mode) is
evaluated here, branches on such flags are resolved, and the remaining reads of ``c``
with run-time indices (gain matrices, spline coefficients) become reads of one ``const``
table printed with full precision. Array sizes are known too (``u.size``), so scratch
arrays (``np.empty(n)``) become fixed-size local arrays and no heap is used.

The subset of Python understood is what the compiled steps use: float and integer
arithmetic, comparisons, ``and``/``or``/``not``, conditional expressions, ``math``
functions, ``abs``/``min``/``max``/``int``/``float``, ``for`` loops over ``range``,
``while`` loops, ``if``/``elif``/``else``, ``break``/``continue``/``return``, local scalars,
array element reads and writes, slices with bounds known at generation time (passed to
callees as pointers), calls of other numba functions (each specialisation becomes one
``static`` C function) and of functions passed as arguments. Anything else raises
:class:`TranslationError` naming the construct and the source line.

Semantics kept: Python's true division of integers (``/``), floor division and modulo
(``//``, ``%``) with Python's signs, ``int()`` truncation toward zero, ``math.floor`` and
``math.ceil`` returning integers (saturated to the ``long`` range in C instead of numba's
undefined overflow), ``abs``, ``min``, ``max`` with Python's choice of operand. Two
differences are documented: a ``for`` loop's variable after the loop holds the stop
value in C (the steps never read it), and arithmetic runs in the chosen precision
(``double`` reproduces the numba step to the last bit with an ISO C compiler that does
not contract multiply-adds; ``float`` halves the state and is checked by its outcome).
"""

from __future__ import annotations

import ast
import inspect
import io
import math
import re
import textwrap
import tokenize
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

from unicyclist.errors import ExportError

__all__ = [
    "CProgram",
    "DynArray",
    "DynScalar",
    "StaticArray",
    "TranslationError",
    "Translator",
    "c_literal",
    "python_function",
]

REAL = "real"
INT = "int"


class TranslationError(ExportError):
    """A controller step uses Python that the C translation does not support."""


def python_function(obj: Any) -> Any:
    """The plain Python function behind a numba dispatcher or cfunc (or ``obj`` itself)."""
    for attr in ("py_func", "_pyfunc"):
        f = getattr(obj, attr, None)
        if f is not None:
            return f
    if inspect.isfunction(obj):
        return obj
    raise TranslationError(f"{obj!r} is not a Python or numba function")


def c_literal(v: float | int | bool, precision: str) -> str:
    """A C literal for ``v``: integers as such, reals with full precision (%.17g, or
    %.9g with an ``f`` suffix for single precision)."""
    if isinstance(v, bool | np.bool_):
        return "1" if v else "0"
    if isinstance(v, int | np.integer):
        return f"{int(v)}L" if abs(int(v)) > 2**31 - 1 else str(int(v))
    x = float(v)
    if math.isnan(x):
        return "(0.0 / 0.0)" if precision == "double" else "(0.0f / 0.0f)"
    if math.isinf(x):
        s = "HUGE_VAL" if precision == "double" else "HUGE_VALF"
        return s if x > 0 else f"(-{s})"
    if precision == "double":
        s = f"{x:.17g}"
    else:
        s = f"{np.float32(x).item():.9g}"
    if not any(ch in s for ch in ".eEn"):
        s += ".0"
    return s if precision == "double" else s + "f"


# ------------------------------------------------------------------ values while translating


@dataclass(frozen=True)
class StaticArray:
    """A constant array known at generation time: the table ``cname`` from ``offset``."""

    data: np.ndarray
    offset: int
    cname: str

    @property
    def size(self) -> int:
        return int(self.data.size) - self.offset


@dataclass(frozen=True)
class DynArray:
    """A run-time array: the C pointer expression ``expr`` to ``size`` reals."""

    expr: str
    size: int


@dataclass(frozen=True)
class DynScalar:
    """A run-time scalar: a C expression of type ``REAL`` or ``INT``."""

    expr: str
    type: str


@dataclass(frozen=True)
class _Func:
    """A Python function to call (a numba function, or a function passed as argument)."""

    func: Any


@dataclass(frozen=True)
class _Builtin:
    name: str


@dataclass(frozen=True)
class _Tuple:
    """A tuple of numbers: unpacked by assignment, or bound to a name as a local array."""

    items: tuple[Any, ...]


_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while".split()
)


def _c_comment(text: str) -> str:
    """Text safe inside a C comment: ASCII, no comment end, no trigraph."""
    text = text.encode("ascii", "replace").decode("ascii")
    return text.replace("*/", "* /").replace("??", "? ?")


def _cname(name: str) -> str:
    """A Python name as a C identifier (C keywords get a trailing underscore)."""
    return name + "_" if name in _C_KEYWORDS or name.startswith("uc_") else name


def _is_static(v: Any) -> bool:
    return isinstance(v, bool | int | float | np.integer | np.floating | np.bool_)


def _py(v: Any) -> Any:
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def _stype(v: Any) -> str:
    return REAL if isinstance(_py(v), float) else INT


def _join(a: str | None, b: str | None) -> str | None:
    if a is None:
        return b
    if b is None:
        return a
    return REAL if REAL in (a, b) else INT


_MATH_REAL = {
    "log": "log",
    "exp": "exp",
    "sqrt": "sqrt",
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "atan": "atan",
    "asin": "asin",
    "acos": "acos",
    "atan2": "atan2",
    "tanh": "tanh",
    "fabs": "fabs",
    "hypot": "hypot",
    "copysign": "copysign",
    "log10": "log10",
    "fmod": "fmod",
    "pow": "pow",
    "sinh": "sinh",
    "cosh": "cosh",
    "expm1": "expm1",
    "log1p": "log1p",
}
_MATH_TEST = {"isnan": "isnan", "isinf": "isinf", "isfinite": "isfinite"}
_CMP = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_BIN = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.BitOr: "|",
    ast.BitAnd: "&",
    ast.BitXor: "^",
    ast.LShift: "<<",
    ast.RShift: ">>",
}
_PYOP = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.FloorDiv: lambda a, b: a // b,
    ast.Mod: lambda a, b: a % b,
    ast.Pow: lambda a, b: a**b,
    ast.BitOr: lambda a, b: a | b,
    ast.BitAnd: lambda a, b: a & b,
    ast.BitXor: lambda a, b: a ^ b,
    ast.LShift: lambda a, b: a << b,
    ast.RShift: lambda a, b: a >> b,
}
_PYCMP = {
    ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b,
    ast.Gt: lambda a, b: a > b,
    ast.GtE: lambda a, b: a >= b,
    ast.Eq: lambda a, b: a == b,
    ast.NotEq: lambda a, b: a != b,
}


# ------------------------------------------------------------------ the program


UC_INT_MAX = 2147483647
"""Saturation of real-to-integer conversions (``long`` holds at least 32 bits)."""

HELPERS: dict[str, str] = {
    "uc_trunc_i": """static long uc_trunc_i(uc_real x)
{
    /* int(x): truncation toward zero, saturated (numba leaves overflow undefined) */
    if (!(x < 2147483647.0)) { return (x > 0) ? 2147483647L : -2147483647L; }
    if (!(x > -2147483647.0)) { return -2147483647L; }
    return (long)x;
}""",
    "uc_floor_i": """static long uc_floor_i(uc_real x)
{
    /* math.floor(x) as an integer, saturated */
    return uc_trunc_i(UC_FLOOR(x));
}""",
    "uc_ceil_i": """static long uc_ceil_i(uc_real x)
{
    /* math.ceil(x) as an integer, saturated */
    return uc_trunc_i(UC_CEIL(x));
}""",
    "uc_imod": """static long uc_imod(long a, long b)
{
    long m = a % b; /* Python's %: the sign of the divisor */
    return (m != 0 && ((m < 0) != (b < 0))) ? m + b : m;
}""",
    "uc_idiv": """static long uc_idiv(long a, long b)
{
    long q = a / b; /* Python's //: rounds toward minus infinity */
    return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}""",
    "uc_fmod": """static uc_real uc_fmod(uc_real a, uc_real b)
{
    uc_real m = UC_FMOD(a, b); /* Python's %: the sign of the divisor */
    return (m != 0 && ((m < 0) != (b < 0))) ? m + b : m;
}""",
    "uc_fmax": "static uc_real uc_fmax(uc_real a, uc_real b) { return (b > a) ? b : a; }",
    "uc_fmin": "static uc_real uc_fmin(uc_real a, uc_real b) { return (b < a) ? b : a; }",
    "uc_imax": "static long uc_imax(long a, long b) { return (b > a) ? b : a; }",
    "uc_imin": "static long uc_imin(long a, long b) { return (b < a) ? b : a; }",
    "uc_iabs": "static long uc_iabs(long a) { return (a < 0) ? -a : a; }",
}
"""Python's semantics where C differs, emitted only where the translated code uses them."""
HELPER_NEEDS = {"uc_floor_i": ("uc_trunc_i",), "uc_ceil_i": ("uc_trunc_i",)}


def helpers_for(code: str) -> list[str]:
    """The helper functions ``code`` calls, in an order that compiles."""
    import re

    want = {h for h in HELPERS if re.search(rf"\b{h}\(", code)}
    for h in list(want):
        want.update(HELPER_NEEDS.get(h, ()))
    return [HELPERS[h] for h in HELPERS if h in want]


@dataclass
class CProgram:
    """The C functions generated so far (callees before callers)."""

    precision: str = "double"
    functions: list[str] = field(default_factory=list)
    names: dict[Any, str] = field(default_factory=dict)
    returns: dict[Any, str | None] = field(default_factory=dict)
    used_names: set[str] = field(default_factory=set)
    origins: list[str] = field(default_factory=list)
    """Python functions translated (``module.qualname``), in order."""

    def unique(self, base: str) -> str:
        name, k = base, 2
        while name in self.used_names:
            name, k = f"{base}_{k}", k + 1
        self.used_names.add(name)
        return name

    def math(self, name: str) -> str:
        return name if self.precision == "double" else name + "f"


class Translator:
    """Specialise and translate Python functions into a :class:`CProgram`.

    Parameters
    ----------
    precision : {"double", "float"}
        The C type of every real (``uc_real`` in the generated code).
    """

    def __init__(self, precision: str = "double") -> None:
        if precision not in ("double", "float"):
            raise TranslationError(f"precision {precision!r} must be 'double' or 'float'")
        self.program = CProgram(precision=precision)
        self._ret_cache: dict[Any, str | None] = {}

    def function(self, func: Any, args: list[Any]) -> tuple[str, str | None]:
        """The C name and return type of ``func`` specialised on ``args`` (static values,
        :class:`StaticArray`, :class:`DynArray`, :class:`DynScalar` or functions)."""
        f = python_function(func)
        key = (f, tuple(_key(a) for a in args))
        if key not in self.program.names:
            _FunctionTranslator(self, f, args).run(key)
        return self.program.names[key], self.program.returns[key]

    def return_type(self, func: Any, args: list[Any]) -> str | None:
        """The C return type of ``func`` on ``args`` (analysis only, nothing emitted)."""
        f = python_function(func)
        key = (f, tuple(_key(a) for a in args))
        if key in self.program.returns:
            return self.program.returns[key]
        if key not in self._ret_cache:
            self._ret_cache[key] = _FunctionTranslator(self, f, args).analyse()
        return self._ret_cache[key]


def _key(a: Any) -> Any:
    if isinstance(a, StaticArray):
        return ("S", a.cname, a.offset, a.size)
    if isinstance(a, DynArray):
        return ("A", a.size)
    if isinstance(a, DynScalar):
        return ("D", a.type)
    if isinstance(a, _Func):
        return ("F", python_function(a.func))
    if callable(a) and not _is_static(a):
        return ("F", python_function(a))
    return ("V", type(_py(a)).__name__, _py(a))


class _Dynamic(Exception):
    """Raised inside static evaluation when an operand is known only at run time."""


class _FunctionTranslator:
    def __init__(self, tr: Translator, func: Any, args: list[Any]) -> None:
        self.tr = tr
        self.prog = tr.program
        self.func = func
        self.precision = tr.program.precision
        try:
            src = textwrap.dedent(inspect.getsource(func))
        except (OSError, TypeError) as exc:
            raise TranslationError(f"cannot read the source of {func!r}: {exc}") from None
        self.src = src
        self.first_line = func.__code__.co_firstlineno
        tree = ast.parse(src)
        fdef = tree.body[0]
        if not isinstance(fdef, ast.FunctionDef):
            raise TranslationError(f"{func.__qualname__} is not a plain function")
        if fdef.name != func.__name__ or len(fdef.args.args) != func.__code__.co_argcount:
            raise TranslationError(
                f"the source file of {func.__module__}.{func.__qualname__} changed since it "
                "was imported; import it again before translating"
            )
        self.fdef = fdef
        self.globals = func.__globals__
        self.closure = dict(
            zip(
                func.__code__.co_freevars,
                [c.cell_contents for c in func.__closure__ or ()],
                strict=True,
            )
        )
        pnames = [a.arg for a in fdef.args.args]
        if len(pnames) != len(args):
            raise TranslationError(
                f"{func.__qualname__} takes {len(pnames)} arguments, called with {len(args)}"
            )
        bound: list[Any] = []
        for n, a in zip(pnames, args, strict=True):
            if isinstance(a, DynArray):
                a = DynArray(_cname(n), a.size)
            elif isinstance(a, DynScalar):
                a = DynScalar(_cname(n), a.type)
            bound.append(a)
        self.params = dict(zip(pnames, bound, strict=True))
        # names assigned once only: a constant assigned once is a constant on every path
        counts: dict[str, int] = {}
        for node in ast.walk(fdef):
            tgts: list[ast.expr] = []
            if isinstance(node, ast.Assign):
                tgts = node.targets
            elif isinstance(node, ast.AugAssign | ast.AnnAssign):
                tgts = [node.target]
            elif isinstance(node, ast.For):
                tgts = [node.target]
            flat: list[ast.expr] = []
            for t in tgts:
                flat += t.elts if isinstance(t, ast.Tuple) else [t]
            for t in flat:
                if isinstance(t, ast.Name):
                    counts[t.id] = counts.get(t.id, 0) + (
                        2 if isinstance(node, ast.For | ast.AugAssign) else 1
                    )
        self.single = {n for n, k in counts.items() if k == 1 and n not in pnames}
        self.comments = self._comments()

    # ---------------------------------------------------------------- errors
    def err(self, node: ast.AST, what: str) -> TranslationError:
        line = self.first_line + getattr(node, "lineno", 1) - 1
        file = inspect.getsourcefile(self.func) or "?"
        return TranslationError(
            f"cannot translate {what} in {self.func.__module__}.{self.func.__qualname__} "
            f"({file}:{line}) to C"
        )

    def _comments(self) -> dict[int, str]:
        out: dict[int, str] = {}
        try:
            for tok in tokenize.generate_tokens(io.StringIO(self.src).readline):
                if tok.type == tokenize.COMMENT:
                    text = _c_comment(tok.string.lstrip("#").strip())
                    if text and not text.startswith(("noqa", "pragma", "fmt:", "type:")):
                        out[tok.start[0]] = text
        except tokenize.TokenError:  # pragma: no cover - source already parsed
            pass
        return out

    # ---------------------------------------------------------------- analysis
    def analyse(self) -> str | None:
        """Binding-time analysis (which locals are run-time variables), then their C
        types; returns the return type (None: no value returned)."""
        self.cparams = {n for n, a in self.params.items() if isinstance(a, DynScalar | DynArray)}
        self.dyn: set[str] = {n for n, a in self.params.items() if isinstance(a, DynScalar)}
        self.types: dict[str, str | None] = {}
        for _ in range(100):
            before = set(self.dyn)
            self.env: dict[str, Any] = {}
            self.mode = "analyse"
            self._walk(self.fdef.body, dynamic=False)
            if self.dyn == before:
                break
        # parameters bound to constants but reassigned at run time become locals
        self.promoted = sorted((self.dyn - self.cparams) & set(self.params))
        self.types = {n: a.type for n, a in self.params.items() if isinstance(a, DynScalar)}
        for n in self.promoted:
            self.types[n] = _stype(self.params[n])
        self.ret: str | None = None
        self.has_return_value = False
        for _ in range(100):
            before_t = dict(self.types)
            before_r = self.ret
            self.env = {}
            self.mode = "types"
            self._walk(self.fdef.body, dynamic=False)
            if self.types == before_t and self.ret == before_r:
                break
        return (self.ret or REAL) if self.has_return_value else None

    def run(self, key: Any) -> None:
        ret_type = self.analyse()
        base = "uc_" + self.func.__name__.lstrip("_")
        cname = self.prog.unique(base)
        self.prog.names[key] = cname
        self.prog.returns[key] = ret_type
        self.env = {}
        self.mode = "emit"
        self.used: set[str] = set()
        self.lines: list[str] = []
        self.comment_done = 0
        self.tmp = 0
        self.tmp_decls: list[str] = []
        self.arrays: list[str] = []
        for n in self.promoted:
            self.lines.append(
                f"    {_cname(n)} = {c_literal(_py(self.params[n]), self.precision)};"
            )
        self._walk(self.fdef.body, dynamic=False, indent=1)
        self._finish(cname, ret_type)

    def _finish(self, cname: str, ret_type: str | None) -> None:
        params = []
        for a in self.params.values():
            if isinstance(a, DynArray):
                params.append(f"uc_real *{a.expr}")
            elif isinstance(a, DynScalar):
                params.append(f"{'uc_real' if a.type == REAL else 'long'} {a.expr}")
        ctype = {None: "void", REAL: "uc_real", INT: "long"}[ret_type]
        doc = ast.get_docstring(self.fdef) or ""
        summary = _c_comment(doc.strip().split("\n\n")[0].replace("\n", " "))
        origin = f"{self.func.__module__}.{self.func.__qualname__}"
        self.prog.origins.append(origin)
        head = [f"/* {origin}: {summary} */" if summary else f"/* {origin} */"]
        head.append(f"static {ctype} {cname}({', '.join(params) or 'void'})")
        body = ["{"]
        for n in sorted(self.dyn - self.cparams):
            t = self.types.get(n) or REAL
            body.append(f"    {'uc_real' if t == REAL else 'long'} {_cname(n)};")
        body += [f"    {d}" for d in self.arrays + self.tmp_decls]
        emitted = "\n".join(self.lines)
        for n, a in self.params.items():
            # a parameter is used when the emitted body names it: one read only inside a
            # branch that constants folded away (``if w_max > 0.0 and v * w > 0.0`` with no
            # top speed) leaves it unused in C although the analysis saw it
            if isinstance(a, DynArray | DynScalar) and (
                n not in self.used or not re.search(rf"\b{re.escape(a.expr)}\b", emitted)
            ):
                body.append(f"    (void){a.expr};")
        for n in sorted(self.dyn - self.cparams):
            if n not in self.used:
                body.append(f"    (void){_cname(n)};")
        self.prog.functions.append("\n".join(head + body + self.lines + ["}"]))

    # ---------------------------------------------------------------- statements
    def _emit(self, indent: int, text: str) -> None:
        if self.mode == "emit":
            self.lines.append("    " * indent + text)

    def _lead_comments(self, node: ast.stmt, indent: int) -> str:
        """Emit comment lines above ``node``; return its own line's comment."""
        if self.mode != "emit":
            return ""
        for ln in sorted(self.comments):
            if self.comment_done < ln < node.lineno:
                self._emit(indent, f"/* {self.comments[ln]} */")
        self.comment_done = max(self.comment_done, node.lineno)
        own = self.comments.get(node.lineno, "")
        if not isinstance(node, ast.If | ast.For | ast.While):
            end = getattr(node, "end_lineno", node.lineno) or node.lineno
            for ln in range(node.lineno + 1, end + 1):
                if ln in self.comments:
                    own = (own + "; " if own else "") + self.comments[ln]
            self.comment_done = max(self.comment_done, end)
        return f" /* {own} */" if own else ""

    def _skip_comments(self, node: ast.stmt) -> None:
        if self.mode == "emit":
            self.comment_done = max(self.comment_done, node.end_lineno or node.lineno)

    def _walk(self, body: list[ast.stmt], dynamic: bool, indent: int = 1) -> None:
        for i, st in enumerate(body):
            if (
                i == 0
                and body is self.fdef.body
                and isinstance(st, ast.Expr)
                and isinstance(st.value, ast.Constant)
                and isinstance(st.value.value, str)
            ):
                continue  # docstring
            self._stmt(st, dynamic, indent)

    def _assign_name(
        self,
        name: str,
        value_node: ast.expr | None,
        value: Any,
        dynamic: bool,
        indent: int,
        tail: str,
        node: ast.AST,
    ) -> None:
        if name in self.params and isinstance(self.params[name], DynArray | StaticArray):
            raise self.err(node, f"assignment to the array argument {name!r}")
        if isinstance(value, DynArray | StaticArray):
            if dynamic:
                raise self.err(node, f"binding the array {name!r} under a run-time condition")
            self.env[name] = value
            return
        if self.mode == "analyse":
            if (dynamic and name not in self.single) or not _is_static(value):
                self.dyn.add(name)
            else:
                self.env[name] = _py(value)
            return
        if name not in self.dyn:
            self.env[name] = _py(value)
            return
        if self.mode == "types":
            self.types[name] = _join(self.types.get(name), self._type(value))
            return
        self.used.add(name)
        self._emit(indent, f"{_cname(name)} = {self._c(value)};{tail}")

    def _stmt(self, st: ast.stmt, dynamic: bool, indent: int) -> None:
        tail = self._lead_comments(st, indent)
        if isinstance(st, ast.Pass):
            return
        if isinstance(st, ast.Expr):
            if isinstance(st.value, ast.Constant):
                return
            v = self._expr(st.value)
            if isinstance(v, DynScalar):
                self._emit(indent, f"{v.expr};{tail}")
            return
        if isinstance(st, ast.Assign):
            if len(st.targets) != 1:
                raise self.err(st, "chained assignment")
            tgt = st.targets[0]
            value = self._expr(st.value)
            if isinstance(tgt, ast.Tuple):
                self._unpack(tgt, value, dynamic, indent, tail, st)
                return
            if isinstance(value, _Tuple):
                value = self._tuple_array(value, st)
            self._store(tgt, value, dynamic, indent, tail, st)
            return
        if isinstance(st, ast.AnnAssign) and st.value is not None:
            self._store(st.target, self._expr(st.value), dynamic, indent, tail, st)
            return
        if isinstance(st, ast.AugAssign):
            cur = self._expr(st.target)
            value = self._binop(st.op, cur, self._expr(st.value), st)
            self._store(st.target, value, dynamic, indent, tail, st)
            return
        if isinstance(st, ast.If):
            cond = self._expr(st.test)
            if _is_static(cond):
                # a branch decided by constants: only the taken one is emitted
                if not cond:
                    self._skip_comments(st.body[-1])
                self._walk(st.body if cond else st.orelse, dynamic, indent)
                self._skip_comments(st)
                return
            self._emit(indent, f"if ({self._cbool(cond)}) {{{tail}")
            self._walk(st.body, True, indent + 1)
            if st.orelse:
                self._emit(indent, "} else {")
                self._walk(st.orelse, True, indent + 1)
            self._emit(indent, "}")
            return
        if isinstance(st, ast.For):
            self._for(st, indent, tail)
            return
        if isinstance(st, ast.While):
            if st.orelse:
                raise self.err(st, "while ... else")
            cond = self._expr(st.test)
            if _is_static(cond) and not cond:
                return
            self._emit(indent, f"while ({self._cbool(cond)}) {{{tail}")
            self._walk(st.body, True, indent + 1)
            self._emit(indent, "}")
            return
        if isinstance(st, ast.Break | ast.Continue):
            self._emit(indent, ("break;" if isinstance(st, ast.Break) else "continue;") + tail)
            return
        if isinstance(st, ast.Return):
            if st.value is None:
                self._emit(indent, f"return;{tail}")
                return
            v = self._expr(st.value)
            if self.mode == "types":
                self.has_return_value = True
                self.ret = _join(self.ret, self._type(v))
            self._emit(indent, f"return {self._c(v)};{tail}")
            return
        raise self.err(st, f"the statement {type(st).__name__}")

    def _unpack(
        self, tgt: ast.Tuple, value: Any, dynamic: bool, indent: int, tail: str, node: ast.stmt
    ) -> None:
        """``a, b = x, y``: every value is taken before any name is assigned."""
        if not isinstance(value, _Tuple) or len(value.items) != len(tgt.elts):
            raise self.err(node, "unpacking anything but a tuple of the same length")
        items = list(value.items)
        names = {e.id for e in tgt.elts if isinstance(e, ast.Name)}
        if self.mode == "emit":
            import re

            for i, v in enumerate(items):
                if isinstance(v, DynScalar) and any(
                    re.search(rf"\b{_cname(n)}\b", v.expr) for n in names
                ):
                    self.tmp += 1
                    tmp = f"t{self.tmp}"
                    ctype = "uc_real" if v.type == REAL else "long"
                    self.tmp_decls.append(f"{ctype} {tmp};")
                    self._emit(indent, f"{tmp} = {v.expr};")
                    items[i] = DynScalar(tmp, v.type)
        for e, v in zip(tgt.elts, items, strict=True):
            self._store(e, v, dynamic, indent, tail, node)
            tail = ""

    def _tuple_array(self, value: _Tuple, node: ast.AST) -> DynArray:
        """A tuple bound to a name: a local array holding its values as they are now."""
        arr = self._local_array(len(value.items), False, node, fill=False)
        if self.mode == "emit":
            for i, v in enumerate(value.items):
                self.lines.append(f"    {arr.expr}[{i}] = {self._c(v)};")
        return arr

    def _store(
        self, tgt: ast.expr, value: Any, dynamic: bool, indent: int, tail: str, node: ast.AST
    ) -> None:
        if isinstance(tgt, ast.Name):
            self._assign_name(tgt.id, None, value, dynamic, indent, tail, node)
            return
        if isinstance(tgt, ast.Subscript):
            arr = self._expr(tgt.value)
            if not isinstance(arr, DynArray):
                raise self.err(node, "a write into a constant array")
            idx = self._index(arr, self._expr(tgt.slice), node)
            if self.mode == "emit":
                self._emit(indent, f"{arr.expr}[{idx}] = {self._c(value)};{tail}")
            return
        raise self.err(node, f"assignment to {type(tgt).__name__}")

    def _for(self, st: ast.For, indent: int, tail: str) -> None:
        if st.orelse:
            raise self.err(st, "for ... else")
        if not isinstance(st.target, ast.Name):
            raise self.err(st, "a for loop over anything but one name")
        it = st.iter
        if not (
            isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range"
        ):
            raise self.err(st, "a for loop over anything but range(...)")
        bounds = [self._expr(a) for a in it.args]
        if len(bounds) == 1:
            start, stop, step = 0, bounds[0], 1
        elif len(bounds) == 2:
            start, stop, step = bounds[0], bounds[1], 1
        elif len(bounds) == 3:
            start, stop, step = bounds
        else:
            raise self.err(st, "range() with these arguments")
        if not _is_static(step) or step == 0:
            raise self.err(st, "range() with a run-time or zero step")
        name = st.target.id
        if self.mode == "analyse":
            self.dyn.add(name)
        elif self.mode == "types":
            self.types[name] = INT
        if _is_static(start) and _is_static(stop) and len(range(start, stop, step)) == 0:
            return
        if self.mode == "emit":
            self.used.add(name)
            stop_c = self._c(stop)
            if not _is_static(stop):
                self.tmp += 1
                tmp = f"stop_{self.tmp}"
                self.tmp_decls.append(f"long {tmp};")
                self._emit(indent, f"{tmp} = {stop_c};")
                stop_c = tmp
            cmp = "<" if step > 0 else ">"
            v = _cname(name)
            inc = f"++{v}" if step == 1 else f"{v} += {step}"
            self._emit(indent, f"for ({v} = {self._c(start)}; {v} {cmp} {stop_c}; {inc}) {{{tail}")
        self._walk(st.body, True, indent + 1)
        self._emit(indent, "}")

    # ---------------------------------------------------------------- expressions
    def _lookup(self, name: str, node: ast.AST) -> Any:
        if name in self.params:
            a = self.params[name]
            if isinstance(a, DynScalar):
                if self.mode == "emit":
                    self.used.add(name)
                return DynScalar(a.expr, self.types.get(name) or a.type)
            if isinstance(a, DynArray):
                if self.mode == "emit":
                    self.used.add(name)
                return a
            if name in self.dyn:
                return self._dyn_var(name)
            return self.env.get(name, a)
        if name in self.dyn:
            return self._dyn_var(name)
        if name in self.env:
            return self.env[name]
        if name in self.closure:
            return self._global(self.closure[name], name, node)
        if name in self.globals:
            return self._global(self.globals[name], name, node)
        import builtins

        if hasattr(builtins, name):
            return _Builtin(name)
        raise self.err(node, f"the name {name!r}")

    def _dyn_var(self, name: str) -> DynScalar:
        if self.mode == "emit":
            self.used.add(name)
        return DynScalar(_cname(name), self.types.get(name) or REAL)

    def _global(self, v: Any, name: str, node: ast.AST) -> Any:
        if _is_static(v) or isinstance(v, ModuleType):
            return _py(v)
        if callable(v):
            return _Func(v)
        raise self.err(node, f"the global {name!r} of type {type(v).__name__}")

    def _expr(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant):
            if _is_static(node.value):
                return node.value
            raise self.err(node, f"the constant {node.value!r}")
        if isinstance(node, ast.Name):
            return self._lookup(node.id, node)
        if isinstance(node, ast.Attribute):
            base = self._expr(node.value)
            if isinstance(base, DynArray | StaticArray):
                if node.attr == "size":
                    return base.size
                raise self.err(node, f"the array attribute .{node.attr}")
            if isinstance(base, ModuleType):
                if base is math and node.attr in ("pi", "e", "inf", "tau"):
                    return getattr(math, node.attr)
                if base is math or base is np:
                    return _Builtin(f"{'math' if base is math else 'np'}.{node.attr}")
                return self._global(getattr(base, node.attr), node.attr, node)
            raise self.err(node, f"the attribute .{node.attr}")
        if isinstance(node, ast.BinOp):
            return self._binop(node.op, self._expr(node.left), self._expr(node.right), node)
        if isinstance(node, ast.UnaryOp):
            v = self._expr(node.operand)
            if isinstance(node.op, ast.Not):
                return (not v) if _is_static(v) else DynScalar(f"(!{self._cbool(v)})", INT)
            if isinstance(node.op, ast.USub):
                return -v if _is_static(v) else DynScalar(f"(-{self._c(v)})", self._type(v))
            if isinstance(node.op, ast.UAdd):
                return v
            if isinstance(node.op, ast.Invert):
                return ~v if _is_static(v) else DynScalar(f"(~{self._c(v)})", INT)
        if isinstance(node, ast.BoolOp):
            vals = [self._expr(v) for v in node.values]
            is_and = isinstance(node.op, ast.And)
            dyn: list[Any] = []
            for v in vals:
                if _is_static(v):
                    if bool(v) != is_and:  # False in `and`, True in `or`: decides
                        if not dyn:
                            return v
                        dyn.append(v)
                        break
                    continue
                dyn.append(v)
            if not dyn:
                return vals[-1]
            sep = " && " if is_and else " || "
            return DynScalar("(" + sep.join(self._cbool(v) for v in dyn) + ")", INT)
        if isinstance(node, ast.Compare):
            left = self._expr(node.left)
            parts: list[Any] = []
            for cop, comp in zip(node.ops, node.comparators, strict=True):
                right = self._expr(comp)
                if type(cop) not in _CMP:
                    raise self.err(node, f"the comparison {type(cop).__name__}")
                if _is_static(left) and _is_static(right):
                    parts.append(bool(_PYCMP[type(cop)](left, right)))
                else:
                    parts.append(
                        DynScalar(f"({self._c(left)} {_CMP[type(cop)]} {self._c(right)})", INT)
                    )
                left = right
            if any(p is False for p in parts):
                return False
            dparts = [p for p in parts if not _is_static(p)]
            if not dparts:
                return True
            return (
                dparts[0]
                if len(dparts) == 1
                else DynScalar("(" + " && ".join(p.expr for p in dparts) + ")", INT)
            )
        if isinstance(node, ast.IfExp):
            cond = self._expr(node.test)
            if _is_static(cond):
                return self._expr(node.body if cond else node.orelse)
            a, b = self._expr(node.body), self._expr(node.orelse)
            if isinstance(a, _Tuple) and isinstance(b, _Tuple) and len(a.items) == len(b.items):
                cb = self._cbool(cond)  # element by element
                return _Tuple(
                    tuple(
                        DynScalar(
                            f"({cb} ? {self._c(x)} : {self._c(y)})",
                            _join(self._type(x), self._type(y)) or REAL,
                        )
                        for x, y in zip(a.items, b.items, strict=True)
                    )
                )
            t = _join(self._type(a), self._type(b))
            return DynScalar(f"({self._cbool(cond)} ? {self._c(a)} : {self._c(b)})", t or REAL)
        if isinstance(node, ast.Subscript):
            return self._subscript(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Tuple):
            items = tuple(self._expr(e) for e in node.elts)
            for v in items:
                if not (_is_static(v) or isinstance(v, DynScalar)):
                    raise self.err(node, "a tuple of anything but numbers")
            return _Tuple(items)
        raise self.err(node, f"the expression {type(node).__name__}")

    def _binop(self, op: ast.operator, a: Any, b: Any, node: ast.AST) -> Any:
        if type(op) not in _PYOP:
            raise self.err(node, f"the operator {type(op).__name__}")
        if _is_static(a) and _is_static(b):
            try:
                return _PYOP[type(op)](_py(a), _py(b))
            except ZeroDivisionError:
                raise self.err(node, "a division by zero of constants") from None
        ta, tb = self._type(a), self._type(b)
        ca, cb = self._c(a), self._c(b)
        both_int = ta == INT and tb == INT
        if isinstance(op, ast.Div):
            if both_int:
                return DynScalar(f"((uc_real){ca} / (uc_real){cb})", REAL)
            return DynScalar(f"({ca} / {cb})", REAL)
        if isinstance(op, ast.FloorDiv):
            if both_int:
                return DynScalar(f"uc_idiv({ca}, {cb})", INT)
            return DynScalar(f"{self.prog.math('floor')}({ca} / {cb})", REAL)
        if isinstance(op, ast.Mod):
            if both_int:
                return DynScalar(f"uc_imod({ca}, {cb})", INT)
            return DynScalar(f"uc_fmod({ca}, {cb})", REAL)
        if isinstance(op, ast.Pow):
            if _is_static(b) and isinstance(_py(b), int) and 0 <= b <= 4:
                if b == 0:
                    return 1 if ta == INT else 1.0
                return DynScalar("(" + " * ".join([ca] * int(b)) + ")", ta)
            return DynScalar(f"{self.prog.math('pow')}({ca}, {cb})", REAL)
        if type(op) in (ast.BitOr, ast.BitAnd, ast.BitXor, ast.LShift, ast.RShift):
            if not both_int and self.mode == "emit":
                raise self.err(node, "a bitwise operator on reals")
            if _is_static(a) and not ca.endswith("L"):
                ca += "L"  # shifts of long, not of int
            return DynScalar(f"({ca} {_BIN[type(op)]} {cb})", INT)
        if both_int and isinstance(op, ast.Add) and (_is_static(a) and a == 0):
            return b
        if both_int and isinstance(op, ast.Add | ast.Sub) and (_is_static(b) and b == 0):
            return a
        return DynScalar(f"({ca} {_BIN[type(op)]} {cb})", REAL if not both_int else INT)

    def _index(self, arr: DynArray | StaticArray, idx: Any, node: ast.AST) -> str:
        if isinstance(idx, DynArray | StaticArray) or not (
            _is_static(idx) or isinstance(idx, DynScalar)
        ):
            raise self.err(node, "an index that is not a number")
        if _is_static(idx):
            i = _py(idx)
            if not isinstance(i, int):
                raise self.err(node, "a real-valued index")
            if i < 0:
                i += arr.size
            if not 0 <= i < arr.size and self.mode == "emit":
                raise self.err(node, f"index {idx} outside an array of {arr.size}")
            if isinstance(arr, StaticArray):
                return str(arr.offset + i)
            return str(i)
        if idx.type != INT and self.mode == "emit":
            raise self.err(node, "a real-valued index")
        if isinstance(arr, StaticArray):
            return f"{arr.offset} + {idx.expr}" if arr.offset else idx.expr
        return idx.expr

    def _subscript(self, node: ast.Subscript) -> Any:
        arr = self._expr(node.value)
        if not isinstance(arr, DynArray | StaticArray):
            raise self.err(node, "indexing something that is not an array")
        sl = node.slice
        if isinstance(sl, ast.Slice):
            if sl.step is not None:
                raise self.err(node, "a slice with a step")
            lo = 0 if sl.lower is None else self._expr(sl.lower)
            hi = arr.size if sl.upper is None else self._expr(sl.upper)
            if not (_is_static(lo) and _is_static(hi)):
                raise self.err(node, "a slice whose bounds are known only at run time")
            lo, hi, _ = slice(int(lo), int(hi)).indices(arr.size)
            hi = max(hi, lo)
            if isinstance(arr, StaticArray):
                if hi != arr.size:
                    # a bounded view of the constants: keep the bound for .size
                    return StaticArray(arr.data[: arr.offset + hi], arr.offset + lo, arr.cname)
                return StaticArray(arr.data, arr.offset + lo, arr.cname)
            return DynArray(f"({arr.expr} + {lo})" if lo else arr.expr, hi - lo)
        idx = self._expr(sl)
        if isinstance(arr, StaticArray) and _is_static(idx):
            i = _py(idx)
            if not isinstance(i, int):
                raise self.err(node, "a real-valued index")
            if i < 0:
                i += arr.size
            if not 0 <= i < arr.size:
                raise self.err(node, f"index {idx} outside the constants ({arr.size})")
            return float(arr.data[arr.offset + i])
        if self.mode == "analyse" and isinstance(arr, DynArray):
            return DynScalar("?", REAL)
        name = arr.cname if isinstance(arr, StaticArray) else arr.expr
        return DynScalar(f"{name}[{self._index(arr, idx, node)}]", REAL)

    def _local_array(self, n: Any, zero: bool, node: ast.AST, fill: bool = True) -> DynArray:
        if not _is_static(n) or not isinstance(_py(n), int) or n < 0:
            raise self.err(node, "an array whose size is known only at run time")
        if self.mode != "emit":
            return DynArray("?", int(n))
        self.tmp += 1
        name = f"a{self.tmp}"
        self.arrays.append(f"uc_real {name}[{max(int(n), 1)}];")
        init = "0" if self.precision == "double" else "0.0f"
        if int(n) > 0 and fill:
            lines = f"for (i_{name} = 0; i_{name} < {int(n)}; ++i_{name}) {{ {name}[i_{name}] = {init}; }}"
            self.tmp_decls.append(f"long i_{name};")
            self.lines.append("    " + lines)
        return DynArray(name, int(n))

    def _call(self, node: ast.Call) -> Any:
        if node.keywords:
            raise self.err(node, "keyword arguments")
        fn = self._expr(node.func)
        args = [self._expr(a) for a in node.args]
        if isinstance(fn, _Builtin):
            return self._builtin(fn.name, args, node)
        if isinstance(fn, _Func) or (callable(fn) and not _is_static(fn)):
            target = fn.func if isinstance(fn, _Func) else fn
            return self._user_call(target, args, node)
        raise self.err(node, "a call of something that is not a function")

    def _user_call(self, target: Any, args: list[Any], node: ast.AST) -> Any:
        bound: list[Any] = []
        for a in args:
            if isinstance(a, DynScalar):
                bound.append(DynScalar("?", a.type))
            elif isinstance(a, _Func):
                bound.append(a.func)
            else:
                bound.append(a)
        if self.mode == "analyse":
            # the callee's result is a run-time value; its type is settled later
            return DynScalar("?", REAL)
        if self.mode == "types":
            return DynScalar("?", self.tr.return_type(target, bound) or INT)
        cname, ret = self.tr.function(target, bound)
        cargs = [
            self._c(a) if isinstance(a, DynScalar) else a.expr
            for a in args
            if isinstance(a, DynScalar | DynArray)
        ]
        return DynScalar(f"{cname}({', '.join(cargs)})", ret or INT)

    def _builtin(self, name: str, args: list[Any], node: ast.AST) -> Any:
        static = all(_is_static(a) for a in args)
        m = self.prog.math
        if name in ("np.empty", "np.zeros"):
            if len(args) != 1:
                raise self.err(node, f"{name} with {len(args)} arguments")
            return self._local_array(args[0], name == "np.zeros", node)
        if name == "len" and len(args) == 1 and isinstance(args[0], DynArray | StaticArray):
            return args[0].size
        if static and name in ("int", "float", "abs", "max", "min", "bool", "round"):
            import builtins

            return _py(getattr(builtins, name)(*args))
        if static and name.startswith("math."):
            try:
                return _py(getattr(math, name[5:])(*args))
            except (ValueError, OverflowError, AttributeError):
                raise self.err(node, f"{name}{tuple(args)} of constants") from None
        cs = [self._c(a) for a in args]
        ts = [self._type(a) for a in args]
        if name == "int" and len(args) == 1:
            return args[0] if ts[0] == INT else DynScalar(f"uc_trunc_i({cs[0]})", INT)
        if name == "float" and len(args) == 1:
            return DynScalar(f"((uc_real){cs[0]})", REAL)
        if name == "bool" and len(args) == 1:
            return DynScalar(f"({cs[0]} != 0)", INT)
        if name == "abs" and len(args) == 1:
            if ts[0] == INT:
                return DynScalar(f"uc_iabs({cs[0]})", INT)
            return DynScalar(f"{m('fabs')}({cs[0]})", REAL)
        if name in ("max", "min") and len(args) >= 2:
            acc, t = cs[0], ts[0]
            for c2, t2 in zip(cs[1:], ts[1:], strict=True):  # Python: left to right
                if t == INT and t2 == INT:
                    acc = f"uc_i{name}({acc}, {c2})"
                else:
                    acc, t = f"uc_f{name}({acc}, {c2})", REAL
            return DynScalar(acc, t)
        if name in ("math.floor", "math.ceil") and len(args) == 1:
            if ts[0] == INT:
                return args[0]
            return DynScalar(f"uc_{name[5:]}_i({cs[0]})", INT)
        if name.startswith("math.") and name[5:] in _MATH_TEST and len(args) == 1:
            return DynScalar(f"({_MATH_TEST[name[5:]]}({cs[0]}) != 0)", INT)
        if name.startswith("math.") and name[5:] in _MATH_REAL:
            return DynScalar(f"{m(_MATH_REAL[name[5:]])}({', '.join(cs)})", REAL)
        raise self.err(node, f"the function {name}")

    # ---------------------------------------------------------------- C text
    def _type(self, v: Any) -> str:
        if _is_static(v):
            return _stype(v)
        if isinstance(v, DynScalar):
            return v.type
        raise TranslationError(f"{v!r} is not a number")

    def _c(self, v: Any) -> str:
        if _is_static(v):
            return c_literal(_py(v), self.precision)
        if isinstance(v, DynScalar):
            return v.expr
        raise TranslationError(f"{v!r} used as a number")

    def _cbool(self, v: Any) -> str:
        return self._c(v)
