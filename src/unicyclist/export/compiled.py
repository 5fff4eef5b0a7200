"""Build a generated firmware folder with the system C compiler and run it.

:func:`compile_firmware` compiles the folder with the strict flags the firmware must pass
(``-std=c99 -Wall -Wextra -Werror -pedantic``), into the CSV harness or a shared
library. :class:`CFirmware` loads that library through :mod:`ctypes` and gives the
simulator a controller whose step calls the compiled C (numba calls the C function from
its compiled loop), so ``unicyclist simulate --controller c:DIR`` judges the firmware
itself. :func:`cross_compile` builds the object for a Cortex-M4F and reports its size.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
from numba import types

from unicyclist.errors import ExportError
from unicyclist.export import runtime

__all__ = [
    "STRICT_FLAGS",
    "CFirmware",
    "c_compiler",
    "compile_firmware",
    "cross_compile",
    "load_controller",
    "run_harness",
]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
CORTEX_M4_FLAGS = (
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-mcpu=cortex-m4",
    "-mthumb",
    "-mfloat-abi=hard",
    "-mfpu=fpv4-sp-d16",
    "-Os",
)
SOURCES = ("unicyclist_controller.c", "harness.c")
HEADER = "unicyclist_controller.h"


def c_compiler() -> str | None:
    """The system C compiler (``$CC``, ``cc``, ``gcc`` or ``clang``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def _run(cmd: list[str], cwd: Path) -> None:
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise ExportError(f"compiling the firmware failed ({' '.join(cmd)}):\n{p.stderr.strip()}")


def compile_firmware(
    folder: str | Path,
    out: str | Path,
    *,
    library: bool = False,
    flags: tuple[str, ...] = STRICT_FLAGS,
) -> Path:
    """Compile the firmware in ``folder`` into the harness program (or, with
    ``library``, a shared library) at ``out``.

    Raises
    ------
    ExportError
        No C compiler, or the sources do not compile with ``flags``.
    """
    cc = c_compiler()
    if cc is None:
        raise ExportError("no C compiler found (set CC, or install cc/gcc/clang)")
    folder = Path(folder).resolve()
    cmd = [cc, *flags]
    if library:
        cmd += ["-fPIC", "-shared", "-Wl,-Bsymbolic", "-DUC_HARNESS_LIBRARY"]
    cmd += [str(folder / s) for s in SOURCES] + ["-lm", "-o", str(Path(out).resolve())]
    _run(cmd, folder)
    return Path(out)


def run_harness(program: str | Path, csv_text: str) -> np.ndarray:
    """Run the harness on CSV input; returns rows of Gamma_w, Gamma_t, status."""
    p = subprocess.run([str(program)], input=csv_text, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise ExportError(f"the harness failed: {p.stderr.strip()}")
    lines = p.stdout.strip().splitlines()[1:]
    if not lines:
        return np.zeros((0, 3))
    return np.array([[float(v) for v in ln.split(",")] for ln in lines])


def cross_compile(folder: str | Path) -> dict[str, int] | None:
    """Compile the controller for a Cortex-M4F with ``arm-none-eabi-gcc`` and measure
    its sections (bytes); None where that compiler is not installed."""
    gcc = shutil.which("arm-none-eabi-gcc")
    size = shutil.which("arm-none-eabi-size")
    if gcc is None or size is None:
        return None
    folder = Path(folder).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / "unicyclist_controller.o"
        _run(
            [gcc, *CORTEX_M4_FLAGS, "-c", str(folder / "unicyclist_controller.c"), "-o", str(obj)],
            folder,
        )
        p = subprocess.run([size, "-A", str(obj)], capture_output=True, text=True, check=True)
    sec: dict[str, int] = {}
    for ln in p.stdout.splitlines():
        parts = ln.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sec[parts[0]] = sec.get(parts[0], 0) + int(parts[1])
    text = sum(v for k, v in sec.items() if k.startswith(".text"))
    rodata = sum(v for k, v in sec.items() if k.startswith(".rodata"))
    data = sum(v for k, v in sec.items() if k.startswith((".data", ".bss")))
    return {"text": text, "rodata": rodata, "data": data}


def host_sizes(library: str | Path) -> dict[str, int]:
    """Sections of a compiled host object or library (``size -A``), bytes."""
    size = shutil.which("size")
    if size is None:
        return {}
    p = subprocess.run([size, "-A", str(library)], capture_output=True, text=True, check=True)
    out = {"text": 0, "rodata": 0}
    for ln in p.stdout.splitlines():
        parts = ln.split()
        if len(parts) >= 2 and parts[1].isdigit():
            if parts[0] == ".text":
                out["text"] += int(parts[1])
            elif parts[0] == ".rodata":
                out["rodata"] += int(parts[1])
    return out


# ------------------------------------------------------------------ in the simulator

_V = types.float64[::1]
_SIG = types.void(types.float64, _V, _V, _V, _V, _V)
_STEPS: dict[str, Any] = {}


def _c_step(fn: Any) -> Any:
    """An engine step calling the C ``uc_host_step`` through ctypes."""
    nrec, r_in, r_out = runtime.NREC, runtime.R_IN, runtime.R_OUT

    @nb.cfunc(_SIG)
    def step(t, z, y, r, c, u):  # pragma: no cover - compiled
        runtime.adapter_inputs(z, y, r, c)
        fn(z[nrec:].ctypes, t, z[r_in:r_out].ctypes, z[r_out:nrec].ctypes)
        runtime.adapter_outputs(z, u, c)

    return step


@dataclass
class CFirmware:
    """A generated firmware folder, compiled and loaded as a simulator controller.

    Parameters
    ----------
    folder : path
        What ``unicyclist export firmware --out`` wrote.
    """

    folder: Path
    manifest: dict[str, Any] = field(init=False)
    _lib: Any = field(init=False, repr=False)
    _step: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        mpath = self.folder / "manifest.json"
        if not mpath.is_file():
            raise ExportError(
                f"controller folder {str(self.folder)!r} has no manifest.json; expected what "
                "'unicyclist export firmware --out DIR' writes"
            )
        try:
            self.manifest = json.loads(mpath.read_text())
        except json.JSONDecodeError as exc:
            raise ExportError(f"{mpath}: not valid JSON ({exc})") from None
        for s in (*SOURCES, HEADER):
            if not (self.folder / s).is_file():
                raise ExportError(f"controller folder {str(self.folder)!r} lacks {s}")
        import hashlib

        key = hashlib.sha256(
            b"".join((self.folder / n).read_bytes() for n in (*SOURCES, HEADER))
        ).hexdigest()
        if key not in _STEPS:
            # the loaded library stays mapped after its file is removed
            with tempfile.TemporaryDirectory(prefix="unicyclist-fw-") as tmp:
                so = compile_firmware(self.folder, Path(tmp) / "libunicyclist_fw.so", library=True)
                lib = ctypes.CDLL(str(so))
            f = lib.uc_host_step
            f.restype = None
            f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]
            lib.uc_host_state_size.restype = ctypes.c_size_t
            lib.uc_host_init.argtypes = [ctypes.c_void_p]
            lib.uc_host_init.restype = None
            _STEPS[key] = (lib, _c_step(f))
        self._lib = _STEPS[key][0]
        self._step = _STEPS[key][1]

    @property
    def name(self) -> str:
        return f"c:{self.folder}"

    @property
    def sample_period(self) -> float:
        return float(self.manifest["sample_period"])

    def state_reals(self) -> int:
        """float64 slots holding the C state struct."""
        n = int(self._lib.uc_host_state_size())
        return (n + 7) // 8

    def bind(self, plant: Any, reference_names: tuple[str, ...] = ("Omega_c", "psi_c")) -> Any:
        """A controller for the engine on ``plant`` (a nonlinear plant with the
        firmware's measurements); references are read by name from ``reference_names``."""
        from unicyclist.controllers.interface import BoundController

        if plant.kind == "linear" or "Omega" not in plant.state_names:
            raise ExportError(
                f"the C controller {self.name} rides the nonlinear plants (full, thesis), not "
                f"the {plant.kind} plant; use --plant full"
            )
        z = np.zeros(runtime.NREC + self.state_reals())
        self._lib.uc_host_init(z[runtime.NREC :].ctypes.data)
        a = runtime.adapter_constants(plant.state_names, tuple(reference_names), plant.input_names)
        names: tuple[str, ...] = ()
        if self.manifest.get("precision") == "double":  # the state struct holds doubles
            names = tuple(self.manifest.get("state_names", ()))[: self.state_reals()]
        return BoundController(
            name=self.name,
            step=self._step,
            constants=a,
            initial_state=z,
            state_names=runtime.RECORD + names,
            reference_names=tuple(reference_names),
            description={
                "name": self.name,
                "type": "compiled C firmware",
                "controller": self.manifest.get("controller"),
                "precision": self.manifest.get("precision"),
            },
        )


def load_controller(spec: str) -> CFirmware:
    """``c:DIR`` -> the compiled firmware in DIR."""
    if not spec.startswith("c:") or len(spec) <= 2:
        raise ExportError(f"controller = {spec!r} must be 'c:DIR' (a firmware folder)")
    return CFirmware(Path(spec[2:]))


def with_c_controller(sim: Any, spec: str) -> Any:
    """``sim`` with its controller replaced by the compiled firmware ``spec`` (c:DIR),
    reading the same references."""
    fw = load_controller(spec)
    if abs(fw.sample_period - sim.settings.sample_period) > 1e-12:
        raise ExportError(
            f"the C controller's sample period {fw.sample_period:g} s differs from the "
            f"simulation's {sim.settings.sample_period:g} s"
        )
    refs = tuple(sim.controller.reference_names)
    missing = [n for n in runtime.COMMANDS if n not in refs]
    if missing:
        raise ExportError(
            f"the scenario gives no {', '.join(missing)} reference, which the C controller "
            "reads; pick a scenario that rides the nonlinear plant with both loops"
        )
    return sim.with_(controller=fw.bind(sim.plant, refs))
