"""Firmware: the riding controllers as dependency-free C, generated from their compiled
steps and verified against them.

- :mod:`unicyclist.export.translate`: numba step functions (Python source, via ``ast``)
  into C99, specialised on the controller's constants;
- :mod:`unicyclist.export.runtime`: the firmware step around a controller (sensor
  checks, torque limits, status bits), itself a numba function that is translated;
- :mod:`unicyclist.export.riding`: the riding controllers offered, by name;
- :mod:`unicyclist.export.generate`: the firmware folder (sources, harness, test
  vectors, manifest, README);
- :mod:`unicyclist.export.compiled`: compiling it, the CSV harness, the Cortex-M4F
  cross-compile, and the compiled C as a controller in the simulator (``c:DIR``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["layouts_page", "write_layouts_page"]

_INTRO = """\
# Flat array layouts

Generated from the declared layouts (`unicyclist.layout.Layout`) of the runtime
controllers (`unicyclist.controllers.layouts()`), of the firmware step
(`unicyclist.export.runtime`) and of the simulator's summary and batch rows
(`unicyclist.sim.engine.SUMMARY`, `unicyclist.sim.batch.BATCH_INPUTS`); do not edit:
regenerate with

    PYTHONPATH=src python -c "from unicyclist.export import write_layouts_page; write_layouts_page('docs/layouts.md')"

Each compiled step reads its constants and state from flat float64 arrays; the
offsets below are the integer constants its module derives from these declarations
(``C_*``, ``Z_*``, ``G_*``, ``F_*``...), and the firmware's C ``#define``s
(`UC_Z_*` in `unicyclist_controller.h`, `UC_C_*` in `unicyclist_controller.c`) are
written from the same declarations. An extended layout repeats its base's fields first.
Variable-size blocks (gain tables, schedules, a packed compensator) follow a header at
the offset the header names.
"""


def layouts_page() -> str:
    """The Markdown page of every controller, firmware and simulator layout
    (``docs/layouts.md``).

    Returns
    -------
    str
    """
    from unicyclist.controllers import layouts
    from unicyclist.export import runtime
    from unicyclist.sim.batch import BATCH_INPUTS
    from unicyclist.sim.engine import SUMMARY

    every = {
        **layouts(),
        **{lay.name: lay for lay in runtime.LAYOUTS},
        SUMMARY.name: SUMMARY,
        BATCH_INPUTS.name: BATCH_INPUTS,
    }
    parts = [_INTRO]
    for name, lay in every.items():
        parts.append(f"\n## `{name}` ({lay.size} slots)\n\n{lay.markdown()}")
    return "".join(parts)


def write_layouts_page(path: str | Path, *, check: bool = False) -> bool:
    """Write :func:`layouts_page` to ``path``; with ``check``, only say whether the file
    there is current.

    Parameters
    ----------
    path : str or Path
        The page (``docs/layouts.md``).
    check : bool
        Compare instead of writing.

    Returns
    -------
    bool
        True when the file is (or now is) current.
    """
    p = Path(path)
    text = layouts_page()
    if check:
        return p.is_file() and p.read_text(encoding="utf-8") == text
    p.write_text(text, encoding="utf-8")
    return True
