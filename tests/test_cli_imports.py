"""``unicyclist --help`` and ``unicyclist COMMAND --help`` import no heavy library: the
command line answers at once (latency itself is measured by ``benchmarks/cli.py``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from unicyclist.cli import COMMANDS

HEAVY = ("numba", "scipy", "control", "matplotlib", "sympy", "numpy")

_PROBE = """
import sys
from unicyclist.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("LOADED:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("argv", [["--help"]] + [[c, "--help"] for c in COMMANDS])
def test_help_imports_no_heavy_library(argv):
    out = subprocess.run(
        [sys.executable, "-c", _PROBE.format(argv=argv, heavy=HEAVY)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    loaded = out.stdout.rsplit("LOADED:", 1)[1].strip()
    assert loaded == "", f"unicyclist {' '.join(argv)} imported {loaded}"
