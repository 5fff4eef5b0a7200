"""``unicyclist export firmware``: the riding controller as dependency-free C.

Writes into ``--out``: ``unicyclist_controller.h``/``.c`` (C99), ``harness.c``,
``test_vectors.csv`` (a closed-loop run of the Python firmware step on the full plant),
``manifest.json`` and ``README.md``. Where a C compiler exists it then compiles the
folder with ``-std=c99 -Wall -Wextra -Werror -pedantic -O2``, runs the harness on the
test vectors and prints the largest torque difference (exit 1 if above the tolerance:
1e-9 N m in double precision).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from unicyclist.atomic import recover, staged_folder
from unicyclist.cli.checks import check_out_folder
from unicyclist.cli.common import add_params_option, params_from, spec_from
from unicyclist.errors import CommandLineError
from unicyclist.outlock import output_lock

__all__ = ["register", "run"]

DOUBLE_TOLERANCE = 1e-9
"""N m: the harness must reproduce the Python torques this closely in double precision."""


def register(sub: argparse._SubParsersAction) -> None:
    from unicyclist.export import riding

    p = sub.add_parser(
        "export",
        help="export a riding controller (firmware in C)",
        description="Export the design for use outside Python.",
    )
    what = p.add_subparsers(dest="what", metavar="WHAT")
    f = what.add_parser(
        "firmware",
        help="the riding controller as dependency-free C99 with harness and test vectors",
        description="Generate C99 firmware (no heap, reentrant, const gain tables) for a "
        "riding controller, longitudinal and lateral loops together, from its compiled "
        "step; write a CSV harness, test vectors from a closed-loop run on the full plant, "
        "manifest.json and a README; compile and check it where a C compiler exists.",
    )
    add_params_option(f)
    f.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    f.add_argument(
        "--controller",
        default=riding.DEFAULT,
        choices=riding.names(),
        help=f"riding controller (default {riding.DEFAULT}; with a --design file of "
        "'design --auto', its robust design): "
        + "; ".join(f"{n}: {riding.get(n).summary}" for n in riding.names()),
    )
    f.add_argument(
        "--precision", choices=("double", "float"), default="double",
        help="C type of the reals (default double)",
    )  # fmt: skip
    f.add_argument("--sample-period", type=float, metavar="T", help="s (default: the design's)")
    f.add_argument(
        "--torque-limit", nargs=2, type=float, metavar=("GW", "GT"),
        help="wheel and turntable motor torque limits, N m (default: the robot's, if given)",
    )  # fmt: skip
    f.add_argument(
        "--range", nargs=3, action="append", metavar=("NAME", "LO", "HI"), default=[],
        help="valid range of an input channel (repeatable), e.g. --range psi_dot -20 20",
    )  # fmt: skip
    f.add_argument("--no-check", action="store_true", help="do not compile and check")
    f.add_argument("--out", metavar="DIR", required=True, help="output folder")
    f.set_defaults(func=run)
    p.set_defaults(func=_need_what, parser=p)


def _need_what(args: argparse.Namespace) -> int:
    raise CommandLineError("name what to export: 'unicyclist export firmware --out DIR'")


def run(args: argparse.Namespace) -> int:
    ranges: dict[str, tuple[float, float]] = {}
    for name, lo, hi in args.range:
        try:
            ranges[name] = (float(lo), float(hi))
        except ValueError:
            raise CommandLineError(f"--range {name} {lo} {hi}: LO and HI must be numbers") from None
    out = check_out_folder(args.out)
    with output_lock(out):
        recover(out)
        check_out_folder(str(out))
        return _export(args, out, ranges)


def _export(args: argparse.Namespace, out: Any, ranges: dict[str, tuple[float, float]]) -> int:
    import numpy as np

    from unicyclist.export.compiled import (
        c_compiler,
        compile_firmware,
        cross_compile,
        run_harness,
    )
    from unicyclist.export.generate import build_firmware, write_firmware

    fw = build_firmware(
        params_from(args),
        spec_from(args),
        args.controller,
        precision=args.precision,
        sample_period=args.sample_period,
        torque_limits=tuple(args.torque_limit) if args.torque_limit else None,
        ranges=ranges,
    )
    with staged_folder(out, "firmware") as stage:  # the folder appears whole, or not at all
        manifest = write_firmware(fw, stage)
    report: dict[str, Any] = {
        "controller": fw.controller,
        "precision": fw.precision,
        "out": str(args.out),
        "test_vectors": manifest["test_vectors"],
        "test_vector_run": (manifest["test_vector_run"] or {}).get("status"),
        "state_bytes": manifest["sizes"]["state_bytes"],
    }
    status = 0
    if (manifest["test_vector_run"] or {}).get("fell"):
        # the firmware is what was designed, but the design did not ride the robot
        print(
            f"unicyclist: the {fw.controller} controller fell in the test-vector ride "
            f"({manifest['test_vector_run']['status']}); check the design before flashing it",
            file=sys.stderr,
        )
        status = 1
    if not args.no_check:
        if c_compiler() is None:
            report["check"] = "skipped: no C compiler found"
        else:
            import tempfile
            from pathlib import Path

            with tempfile.TemporaryDirectory() as tmp:
                exe = compile_firmware(args.out, Path(tmp) / "harness")
                text = (Path(args.out) / "test_vectors.csv").read_text()
                got = run_harness(exe, text)
            ref = np.loadtxt(Path(args.out) / "test_vectors.csv", delimiter=",", skiprows=1,
                             ndmin=2)  # fmt: skip
            diff = float(np.max(np.abs(got[:, :2] - ref[:, -3:-1]))) if len(ref) else 0.0
            same_status = bool(np.all(got[:, 2] == ref[:, -1]))
            report["max_abs_torque_diff"] = diff
            report["status_equal"] = same_status
            if fw.precision == "double" and (diff > DOUBLE_TOLERANCE or not same_status):
                status = 1
            arm = cross_compile(args.out)
            report["cortex_m4"] = arm if arm is not None else "skipped: no arm-none-eabi-gcc"
    print(json.dumps(report, indent=1), file=sys.stdout)
    return status
