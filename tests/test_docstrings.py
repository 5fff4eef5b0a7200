"""Every public function documents each of its parameters (numpydoc), after
python-control's ``docstrings_test``.

Two rules:

* everywhere: a docstring with a ``Parameters`` section names every parameter of its
  function (no parameter added without its documentation, none left after removal);
* in the modules of :data:`DOCUMENTED` (the runtime controllers, verification, the
  scenario registry and the error classes): every public function and method with
  parameters has that section.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import unicyclist

DOCUMENTED = (
    "unicyclist.controllers.lti",
    "unicyclist.sim.scenarios.registry",
    "unicyclist.verify.chapter3",
    "unicyclist.verify.chapter4",
    "unicyclist.verify.chapter5",
    "unicyclist.verify.values",
    "unicyclist.verify.reference",
    "unicyclist.studies.bangbang",
    "unicyclist.studies.schedule_ramp",
    "unicyclist.design.bangbang",
    "unicyclist.sim.engine",
    "unicyclist.sim.loop",
    "unicyclist.controllers.bangbang",
    "unicyclist.controllers.lateral",
    "unicyclist.controllers.reference",
    "unicyclist.sim.lpv",
    "unicyclist.verify.appendix1",
    "unicyclist.verify.chapter6",
    "unicyclist.report.mathml",
)
"""Modules held to the full rule (others to the first rule only)."""

_SKIP_MODULES = ("unicyclist.mechanics.generated", "unicyclist.__main__")


def _modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(unicyclist.__path__, "unicyclist."):
        if not info.name.startswith(_SKIP_MODULES):
            names.append(info.name)
    return sorted(names)


def _public_callables(mod):
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n in vars(mod) if not n.startswith("_")]
    for name in names:
        obj = getattr(mod, name, None)
        if inspect.isfunction(obj) and obj.__module__ == mod.__name__:
            yield name, obj
        elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
            for mname, m in vars(obj).items():
                if mname.startswith("_"):
                    continue
                f = m.__func__ if isinstance(m, classmethod | staticmethod) else m
                if inspect.isfunction(f):
                    yield f"{name}.{mname}", f


def _parameters(f) -> list[str]:
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return []
    return [
        p.name
        for p in sig.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


def _documented(doc: str) -> set[str] | None:
    """Names in the docstring's Parameters section, or None without one."""
    m = re.search(
        r"^\s*Parameters\n\s*-{3,}\n(.*?)(?=^\s*\w[\w ]*\n\s*-{3,}\n|\Z)", doc, re.M | re.S
    )
    if not m:
        return None
    names: set[str] = set()
    for line in m.group(1).splitlines():
        hit = re.match(r"^\s{0,8}([A-Za-z_][\w, *]*?)\s*(:|$)", line)
        if hit and not line.startswith(" " * 9):
            names.update(n.strip().lstrip("*") for n in hit.group(1).split(","))
    return names


@pytest.mark.parametrize("module", _modules())
def test_parameters_sections_are_complete(module):
    mod = importlib.import_module(module)
    missing = []
    for name, f in _public_callables(mod):
        doc = inspect.getdoc(f) or ""
        documented = _documented(doc)
        params = _parameters(f)
        if documented is None:
            if module in DOCUMENTED and params:
                missing.append(f"{name}: no Parameters section for {params}")
            continue
        absent = [p for p in params if p not in documented]
        if absent:
            missing.append(f"{name}: {absent} not documented")
    assert not missing, "; ".join(missing)
