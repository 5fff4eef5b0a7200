"""CasADi functions compiled to machine code with the system C compiler, cached on disk.

CasADi evaluates an ``SX`` function in its virtual machine, one instruction at a time.
The linearised Runge-Kutta step of the full model (value and Jacobians, some 10^5
instructions) costs about half a millisecond that way; compiled C runs it several times
faster. :func:`compiled` writes the function's C code (:class:`casadi.CodeGenerator`),
compiles it into a shared library and loads it with :func:`casadi.external`.

Compiling takes from seconds to about a minute, so the library is kept in a cache folder
(``$UNICYCLIST_CACHE_DIR``, else ``$XDG_CACHE_HOME/unicyclist``, else
``~/.cache/unicyclist``) under the hash of its C source and flags: the same function
compiles once per machine. The library is written under a temporary name and renamed
into place, so processes compiling the same function at once do not see a partial file.
Without a C compiler, or if compiling fails, the interpreted function is returned
unchanged (same results, slower).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import casadi as ca

__all__ = ["cache_dir", "compiled", "system_compiler"]

FLAGS: tuple[str, ...] = ("-O1", "-fPIC", "-shared")
"""Compiler flags: ``-O1`` runs within a few percent of ``-O2`` on this code and compiles
several times faster."""


def system_compiler() -> str | None:
    """The C compiler to use (``$CC``, ``cc``, ``gcc`` or ``clang``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def cache_dir() -> Path:
    """The folder of compiled libraries (see the module docstring)."""
    d = os.environ.get("UNICYCLIST_CACHE_DIR")
    if d:
        return Path(d)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "unicyclist"


def compiled(fn: Any, flags: tuple[str, ...] = FLAGS, *, build: bool = True) -> Any:
    """``fn`` compiled to a shared library (cached), or ``fn`` itself where that fails.

    Parameters
    ----------
    fn
        A :class:`casadi.Function`.
    flags
        Flags of the C compiler.
    build
        Compile the library when the cache lacks it; if false, a library not yet
        cached gives ``fn`` back (a short run need not wait for the compiler).

    Returns
    -------
    casadi.Function
        The same inputs and outputs as ``fn``.
    """
    cc = system_compiler()
    if cc is None:
        return fn
    name = fn.name()
    with tempfile.TemporaryDirectory(prefix="unicyclist-cg-") as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        src = Path(tmp) / f"{name}.c"
        text = src.read_bytes()
        key = hashlib.sha256(text + " ".join([cc, *flags]).encode()).hexdigest()[:20]
        folder = cache_dir() / "casadi"
        lib = folder / f"{name}-{key}.so"
        if not lib.exists():
            if not build:
                return fn
            try:
                folder.mkdir(parents=True, exist_ok=True)
                part = folder / f".{lib.name}.{os.getpid()}.part"
                p = subprocess.run(
                    [cc, *flags, str(src), "-lm", "-o", str(part)],
                    capture_output=True,
                    text=True,
                    check=False,
                )
                if p.returncode != 0:
                    part.unlink(missing_ok=True)
                    return fn
                os.replace(part, lib)
            except OSError:
                return fn
    return ca.external(name, str(lib))
