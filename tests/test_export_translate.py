"""The Python-to-C translation of compiled steps: Python's semantics kept, unsupported
constructs refused with the function and line named."""

from __future__ import annotations

import ctypes
import math
import subprocess

import numba as nb
import numpy as np
import pytest

from unicyclist.export.compiled import STRICT_FLAGS, c_compiler
from unicyclist.export.translate import (
    DynArray,
    StaticArray,
    TranslationError,
    Translator,
    c_literal,
    helpers_for,
)

needs_cc = pytest.mark.skipif(c_compiler() is None, reason="no C compiler on this machine")

SCALE = 2


@nb.njit(cache=True)
def _sign(v):  # pragma: no cover - compiled
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@nb.njit(cache=True)
def _semantics(x, c, out):  # pragma: no cover - compiled
    """Python arithmetic that C spells differently."""
    n = int(c[0])  # a constant: folded
    a = x[0]
    b = x[1]
    k = int(a)  # truncation toward zero
    out[0] = k
    out[1] = k % 3  # Python's modulo: the divisor's sign
    out[2] = k // 3  # floor division
    out[3] = a % 1.5
    out[4] = math.floor(a) + math.ceil(b)
    out[5] = max(a, b) - min(a, b)
    out[6] = abs(a) + abs(k)
    out[7] = k / 4  # true division of integers
    out[8] = _sign(a) * SCALE
    s = 0.0
    for i in range(n):
        s += c[1 + i] * x[i % 2]
    out[9] = s
    j = 0
    while j < n and c[1 + j] < b:
        j += 1
    out[10] = j
    out[11] = (1 << 3) | k if k >= 0 else -1
    out[12] = a**2 if a > b and not b > 3.0 else math.sqrt(abs(b))
    tmp = np.empty(n)
    for i in range(n):
        tmp[i] = x[0] * i
    out[13] = tmp[n - 1]


@nb.njit(cache=True)
def _tuples(x, c, out):  # pragma: no cover - compiled
    """Tuple unpacking (values taken first), tuples indexed at run time, n-ary max."""
    a, b = x[0], x[1]
    a, b = b, a  # a swap needs temporaries
    i0, f = (0, 0.5) if a > b else (1, 0.25)
    v = (a, b, a * b, f)
    s = 0.0
    for j in range(4):
        s += v[j] * (j + 1)
    a = 100.0  # the tuple keeps the value it was built with
    out[0] = s + v[0]
    out[1] = max(x[0], x[1], 0.5) - min(x[0], -x[1], 0.25, f)
    out[2] = i0
    small = abs(b) < 1.0
    out[3] = 1.0 if small and not a < 0.0 else -1.0


def _build(tmp_path, func, nx, c, nout):
    tr = Translator("double")
    name, _ = tr.function(
        func, [DynArray("x", nx), StaticArray(c, 0, "UC_C"), DynArray("out", nout)]
    )
    funcs = "\n\n".join(tr.program.functions)
    table = ", ".join(c_literal(float(v), "double") for v in c)
    src = f"""#include <math.h>
typedef double uc_real;
#define UC_FLOOR floor
#define UC_CEIL ceil
#define UC_FMOD fmod
static const uc_real UC_C[{c.size}] = {{ {table} }};
{chr(10).join(helpers_for(funcs))}
{funcs}
void entry(uc_real *x, uc_real *out);
void entry(uc_real *x, uc_real *out) {{ (void)UC_C; {name}(x, out); }}
"""
    (tmp_path / "f.c").write_text(src)
    so = tmp_path / "f.so"
    cmd = [
        c_compiler(),
        *STRICT_FLAGS,
        "-fPIC",
        "-shared",
        str(tmp_path / "f.c"),
        "-lm",
        "-o",
        str(so),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr + src
    lib = ctypes.CDLL(str(so))
    lib.entry.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    return lib.entry, src


@needs_cc
def test_python_semantics_kept(tmp_path):
    """Integer modulo, floor division, int(), floor/ceil, min/max, ** and loops give in
    C what numba gives, over signs and magnitudes (seeded)."""
    c = np.array([4.0, 0.5, -1.25, 2.0, 3.5])
    entry, src = _build(tmp_path, _semantics, 2, c, 14)
    assert "UC_C[0]" not in src  # the constant count was folded
    rng = np.random.default_rng(7)
    for _ in range(300):
        x = rng.normal(0, 6, 2)
        want = np.zeros(14)
        got = np.zeros(14)
        _semantics(x, c, want)
        entry(x.ctypes.data, got.ctypes.data)
        np.testing.assert_array_equal(got, want)


@needs_cc
def test_tuples(tmp_path):
    entry, _ = _build(tmp_path, _tuples, 2, np.zeros(1), 4)
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = rng.normal(0, 2, 2)
        want, got = np.zeros(4), np.zeros(4)
        _tuples(x, np.zeros(1), want)
        entry(x.ctypes.data, got.ctypes.data)
        np.testing.assert_array_equal(got, want)


@nb.njit(cache=True)
def _uses_list(x, c, out):  # pragma: no cover - compiled
    out[0] = sum([x[0], x[1]])


@nb.njit(cache=True)
def _runtime_size(x, c, out):  # pragma: no cover - compiled
    a = np.empty(int(x[0]))
    out[0] = a.size


def test_unsupported_construct_named():
    c = np.zeros(1)
    with pytest.raises(TranslationError, match=r"List in .*_uses_list \(.*test_export_trans"):
        Translator().function(
            _uses_list, [DynArray("x", 2), StaticArray(c, 0, "C"), DynArray("out", 1)]
        )
    with pytest.raises(TranslationError, match="size is known only at run time"):
        Translator().function(
            _runtime_size, [DynArray("x", 2), StaticArray(c, 0, "C"), DynArray("out", 1)]
        )


def test_literals_full_precision():
    """Reals are printed so that they read back to the same double (%.17g)."""
    for v in (0.1, 1 / 3, math.pi, -2.5e-300, 1e22, 5e-324):
        assert float(c_literal(v, "double")) == v
    assert c_literal(3, "double") == "3"
    assert c_literal(2.0, "double") == "2.0"
    assert c_literal(0.1, "float").endswith("f")
    assert c_literal(math.inf, "double") == "HUGE_VAL"
