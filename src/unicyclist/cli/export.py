"""``unicyclist export firmware``: the riding controller as dependency-free C.

Writes into ``--out``: ``unicyclist_controller.h``/``.c`` (C99), ``harness.c``,
``test_vectors.csv`` (a closed-loop run of the Python firmware step on the full plant),
``manifest.json`` and ``README.md``. Where a C compiler exists it then compiles the
folder with ``-std=c99 -Wall -Wextra -Werror -pedantic -O2``, runs the harness on the
test vectors and prints the largest torque difference (exit 1 if above the tolerance:
1e-9 N m in double precision).

``--target cortex-m4f`` writes, beside the same files, a Makefile project for a
Cortex-M4F (:mod:`unicyclist.export.cortex_m4`; float precision unless ``--precision``
says otherwise) and, where ``arm-none-eabi-gcc`` is installed, builds it.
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
        "--target",
        choices=("portable", "cortex-m4f"),
        default="portable",
        help="portable: C99 sources with a host harness (default); cortex-m4f: the same "
        "plus a Makefile project for a Cortex-M4F (QEMU mps2-an386 port and a template "
        "for an STM32-class board, the serial protocol, hold-then-cut safety)",
    )
    f.add_argument(
        "--precision",
        choices=("double", "float"),
        default=None,
        help="C type of the reals (default double; float for --target cortex-m4f)",
    )
    f.add_argument(
        "--hold-samples",
        type=int,
        default=None,
        metavar="N",
        help="cortex-m4f: samples the last safe command is held without a good sensor "
        "frame before the motors are cut (default 5)",
    )
    f.add_argument(
        "--deadline-ms",
        type=int,
        default=None,
        metavar="MS",
        help="cortex-m4f: milliseconds without a sensor frame before a sample is held "
        "(default 100)",
    )
    f.add_argument(
        "--board-sensors",
        action="store_true",
        help="cortex-m4f: read the board's own sensors at a fixed-rate tick "
        "(hal_read_sensors) instead of sensor frames over the link",
    )
    f.add_argument("--sample-period", type=float, metavar="T", help="s (default: the design's)")
    f.add_argument(
        "--torque-limit",
        nargs=2,
        type=float,
        metavar=("GW", "GT"),
        help="wheel and turntable motor torque limits, N m (default: the peak torques of "
        "the robot's motors: its [motors] table, the thesis robot's, or the default "
        "scaled to the robot)",
    )
    f.add_argument(
        "--range",
        nargs=3,
        action="append",
        metavar=("NAME", "LO", "HI"),
        default=[],
        help="valid range of an input channel (repeatable), e.g. --range psi_dot -20 20",
    )
    f.add_argument("--no-check", action="store_true", help="do not compile and check")
    f.add_argument("--out", metavar="DIR", required=True, help="output folder")
    f.add_argument(
        "--force",
        action="store_true",
        help="write into --out even if it holds files this command did not write",
    )
    f.set_defaults(func=run)
    p.set_defaults(func=_need_what, parser=p)


def _need_what(args: argparse.Namespace) -> int:
    raise CommandLineError("name what to export: 'unicyclist export firmware --out DIR'")


def _check_options(args: argparse.Namespace) -> None:
    """Refuse what would make a silently wrong firmware (before any work)."""
    import math

    if args.torque_limit:
        names = (("Gamma_w", "wheel"), ("Gamma_t", "turntable"))
        for (name, motor), v in zip(names, args.torque_limit, strict=True):
            if not math.isfinite(v) or v <= 0:
                raise CommandLineError(
                    f"--torque-limit: {name} = {v:g} N m ({motor} motor) must be a positive "
                    "finite number (a motor always has a peak torque; leave --torque-limit "
                    "out for the motors' own)"
                )
    m4 = getattr(args, "target", "portable") == "cortex-m4f"
    for flag, given in (
        ("--hold-samples", getattr(args, "hold_samples", None) is not None),
        ("--deadline-ms", getattr(args, "deadline_ms", None) is not None),
        ("--board-sensors", bool(getattr(args, "board_sensors", False))),
    ):
        if given and not m4:
            raise CommandLineError(f"{flag} applies only with --target cortex-m4f")
    if m4 and args.hold_samples is not None and not 0 <= args.hold_samples <= 1000:
        raise CommandLineError(f"--hold-samples {args.hold_samples}: expected 0 to 1000")
    if m4 and args.deadline_ms is not None and not 1 <= args.deadline_ms <= 60000:
        raise CommandLineError(f"--deadline-ms {args.deadline_ms}: expected 1 to 60000")


def run(args: argparse.Namespace) -> int:
    ranges: dict[str, tuple[float, float]] = {}
    for name, lo, hi in args.range:
        try:
            ranges[name] = (float(lo), float(hi))
        except ValueError:
            raise CommandLineError(f"--range {name} {lo} {hi}: LO and HI must be numbers") from None
    _check_options(args)
    if args.precision is None:
        args.precision = (
            "float" if getattr(args, "target", "portable") == "cortex-m4f" else "double"
        )
    force = bool(getattr(args, "force", False))
    out = check_out_folder(args.out, kind="firmware", force=force)
    with output_lock(out):
        recover(out)
        check_out_folder(str(out), kind="firmware", force=force)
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
    from unicyclist.params import load_motor_limits

    path = getattr(args, "params", None)
    fw = build_firmware(
        params_from(args),
        spec_from(args),
        args.controller,
        precision=args.precision,
        sample_period=args.sample_period,
        torque_limits=tuple(args.torque_limit) if args.torque_limit else None,
        ranges=ranges,
        motors=load_motor_limits(path) if path else None,
    )
    m4 = getattr(args, "target", "portable") == "cortex-m4f"
    with staged_folder(out, "firmware") as stage:  # the folder appears whole, or not at all
        if m4:
            from unicyclist.export import cortex_m4

            manifest = cortex_m4.write_project(
                fw,
                stage,
                hold_samples=args.hold_samples
                if args.hold_samples is not None
                else cortex_m4.DEFAULT_HOLD_SAMPLES,
                deadline_ms=args.deadline_ms
                if args.deadline_ms is not None
                else cortex_m4.DEFAULT_DEADLINE_MS,
                link_sensors=not args.board_sensors,
            )
        else:
            manifest = write_firmware(fw, stage)
    report: dict[str, Any] = {
        "controller": fw.controller,
        "precision": fw.precision,
        "out": str(args.out),
        "test_vectors": manifest["test_vectors"],
        "test_vector_run": (manifest["test_vector_run"] or {}).get("status"),
        "state_bytes": manifest["sizes"]["state_bytes"],
        "torque_limits": manifest["torque_limits"],
        "torque_limit_basis": manifest["torque_limit_basis"],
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
            ref = np.loadtxt(
                Path(args.out) / "test_vectors.csv", delimiter=",", skiprows=1, ndmin=2
            )
            diff = float(np.max(np.abs(got[:, :2] - ref[:, -3:-1]))) if len(ref) else 0.0
            same_status = bool(np.all(got[:, 2] == ref[:, -1]))
            report["max_abs_torque_diff"] = diff
            report["status_equal"] = same_status
            if fw.precision == "double" and (diff > DOUBLE_TOLERANCE or not same_status):
                print(
                    f"MISMATCH: the compiled C disagrees with the test vectors (largest torque "
                    f"difference {diff:.3g} N m, tolerance {DOUBLE_TOLERANCE:g}; status words "
                    f"{'equal' if same_status else 'differ'}); do not flash it",
                    file=sys.stderr,
                )
                status = 1
            arm = cross_compile(args.out)
            report["cortex_m4"] = arm if arm is not None else "skipped: no arm-none-eabi-gcc"
        if m4:
            report["firmware"] = _build_m4(args.out)
    if m4:
        report["hold_samples"] = manifest["cortex_m4"]["hold_samples"]
        report["deadline_ms"] = manifest["cortex_m4"]["deadline_ms"]
    print(json.dumps(report, indent=1), file=sys.stdout)
    return status


def _build_m4(folder: str) -> Any:
    """Build the Cortex-M4F project with make (both ports); sizes of the QEMU build."""
    from unicyclist.export import cortex_m4

    why = cortex_m4.arm_toolchain()
    if why is not None:
        return f"skipped: {why}"
    elf = cortex_m4.build(folder, "mps2_an386")
    cortex_m4.build(folder, "board_template")
    return {"elf": str(elf), "sizes": cortex_m4.elf_sizes(elf)}
