"""``unicyclist identify``: fit a robot's parameters and yaw friction to its sensor logs.

Reads one or more logs (CSV: ``time``, ``Gamma_w``, ``Gamma_t`` and ``*_meas`` sensor
columns, as ``unicyclist simulate --out`` writes), fits the parameters the logs determine
by the prediction-error method on the nonlinear model, and writes ``--out`` (a parameter
file every command reads, with a ``[friction]`` table) and, with ``--report DIR``, a page
with residuals, validation, the parameter table with intervals and the designs before
and after. Prints a JSON summary. Exit status 1 where the fitted values describe no
physical robot, where the fit does not follow the logs, or where the logs determine no
combination of the parameters or not every one named in ``--fit`` (nothing is written
then, and the message names the parameters), 2 for bad input. Every output is checked
before any work: an ``--out`` file or a ``--report`` folder this command did not write is
never replaced without ``--force``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from unicyclist.cli.common import add_params_option, params_from

if TYPE_CHECKING:
    from unicyclist.design.spec import DesignSpec
    from unicyclist.studies.identify.fit import Identification, Prediction

__all__ = ["register", "run"]


def _limit(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    if name not in ("Gamma_w", "Gamma_t") or not value:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected Gamma_w=NM or Gamma_t=NM (motor torque limit, N m)"
        )
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: the limit must be a positive number")
    return name, v


def _measured(text: str) -> tuple[str, tuple[float, float]]:
    name, _, rest = text.partition("=")
    value, _, rel = rest.partition(":")
    if not name or not value or not rel:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected NAME=VALUE:REL (a parameter measured apart from the logs, "
            "its relative standard deviation), e.g. I2_W=0.0152:0.03"
        )
    try:
        v, r = float(value), float(rel)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: VALUE and REL must be numbers") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: the measured value must be positive")
    if not (math.isfinite(r) and 0 < r < 1):
        raise argparse.ArgumentTypeError(
            f"{text!r}: the relative standard deviation {r!r} must be within (0, 1)"
        )
    return name, (v, r)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help="fit a robot's parameters and yaw friction to its sensor logs",
        description="Grey-box identification (prediction-error method through an extended "
        "Kalman filter on the nonlinear model) of the parameters the logs determine, with "
        "standard errors, 95 %% intervals and an identifiability analysis. Writes a "
        "parameter file with a [friction] table.",
    )
    p.add_argument("logs", nargs="+", metavar="LOG.csv", help="sensor logs of one robot")
    add_params_option(p)
    p.add_argument(
        "--fit",
        default="auto",
        metavar="NAMES",
        help="comma-separated parameters to fit (and 'kinematic'), or 'auto': those the "
        "logs determine (default auto)",
    )
    p.add_argument(
        "--model",
        choices=("thesis", "full"),
        default="full",
        help="model of the predictor: full (the nonlinear model, default) or thesis (A.12, "
        "expanded about the median wheel speed of the logs)",
    )
    p.add_argument("--out", required=True, metavar="FITTED.toml", help="fitted parameter file")
    p.add_argument("--report", metavar="DIR", help="write the report page into DIR")
    p.add_argument(
        "--validate",
        action="append",
        default=[],
        metavar="LOG.csv",
        help="log kept out of the fit and predicted with the fitted robot (repeatable; "
        "default: the last quarter of the last log is held out)",
    )
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument(
        "--torque-limit",
        action="append",
        type=_limit,
        default=[],
        metavar="NAME=NM",
        help="motor torque limit, e.g. Gamma_w=5; a logged torque beyond it is an error",
    )
    p.add_argument(
        "--measured",
        action="append",
        type=_measured,
        default=[],
        metavar="NAME=VALUE:REL",
        help="a parameter measured apart from the logs and its relative standard deviation, "
        "e.g. I2_W=0.0152:0.03 (the wheel's spin inertia from a pendulum test, which the "
        "roll critical speed rests on and a log barely shows); repeatable",
    )
    p.add_argument("--resample", action="store_true", help="resample uneven time")
    p.add_argument("--drop-nan", action="store_true", help="drop rows with missing values")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an --out file or a --report folder this command did not write",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=0.1,
        metavar="REL",
        help="largest relative standard error of a determined combination (default 0.1)",
    )
    p.set_defaults(func=run)


_HEADER = "# Identified by unicyclist identify"
"""First line of every parameter file ``identify`` writes (what makes it replaceable)."""
_REPORT_KIND = "identify-report"


def _check_outputs(args: argparse.Namespace) -> tuple[Path, Path | None]:
    """Every output checked before any work: ``--out`` a file name this command may
    write (absent, or written by ``identify`` before, or ``--force``), ``--report`` a
    folder it may replace, neither of them one of the logs."""
    from unicyclist.cli.checks import check_out_file, check_out_folder
    from unicyclist.errors import OutputError

    out = check_out_file(args.out, "--out")
    if out.exists() and not args.force:
        try:
            with open(out, encoding="utf-8", errors="replace") as fh:
                first = fh.readline(200)
        except OSError:
            first = ""
        if not first.startswith(_HEADER):
            raise OutputError(
                f"--out {args.out!r} exists and was not written by unicyclist identify; "
                "give a new file name, or --force to replace it"
            )
    report = None
    if args.report is not None:
        report = check_out_folder(args.report, "--report", kind=_REPORT_KIND, force=args.force)
    inputs = {Path(f).resolve() for f in [*args.logs, *args.validate]}
    if out.resolve() in inputs:
        raise OutputError(f"--out {args.out!r} is one of the logs; give another file name")
    if report is not None:
        inside = [f for f in inputs if report == f or report in f.parents]
        if inside or report == out or report in out.parents:
            what = f"holds the log {str(inside[0])!r}" if inside else "holds --out"
            raise OutputError(f"--report {args.report!r} {what}; give another folder")
    return out, report


def run(args: argparse.Namespace) -> int:
    from unicyclist.design.spec import load_spec, thesis_spec
    from unicyclist.errors import CommandLineError
    from unicyclist.params import FIELD_NAMES, load_friction
    from unicyclist.studies.identify import fit as idf
    from unicyclist.studies.identify.logs import read_log

    if not (math.isfinite(args.tolerance) and 0 < args.tolerance < 1):
        raise CommandLineError(f"--tolerance {args.tolerance:g}: expected 0 < REL < 1")
    out, report = _check_outputs(args)
    measured = dict(args.measured)
    unknown = [k for k in measured if k not in FIELD_NAMES]
    if unknown:
        raise CommandLineError(
            f"--measured {unknown[0]}: not a parameter name; expected one of "
            + ", ".join(FIELD_NAMES)
        )
    start = params_from(args)
    friction = load_friction(args.params) if args.params else None
    spec = load_spec(args.design) if args.design else thesis_spec()
    limits = dict(args.torque_limit)
    kw = {"torque_limits": limits, "resample": args.resample, "drop_nan": args.drop_nan}
    logs = [read_log(f, **kw) for f in args.logs]
    validation = [read_log(f, **kw) for f in args.validate]
    if not validation:
        head, tail = logs[-1].split(0.75)
        logs = [*logs[:-1], head]
        validation = [tail]
    result = idf.identify(
        logs,
        start,
        fit=args.fit,
        model=args.model,
        friction=friction,
        tolerance=args.tolerance,
        measured=measured,
    )
    refused = _refusal(result)
    if refused:
        print(f"unicyclist: identify: {refused}; nothing written", file=sys.stderr)
        return 1
    preds = [
        (
            idf.predict(result.values, result.friction["kinematic"], v, model=args.model),
            idf.predict(
                start.to_dict(), (friction or {}).get("kinematic", 0.0), v, model=args.model
            ),
        )
        for v in validation
    ]
    files = _write(result, preds, spec, out, report)
    summary = result.summary()
    summary["validation"] = [
        {
            "log": a.log.path,
            "one_step_rms": a.one_step_rms,
            "ahead_rms": a.ahead_rms,
            "start_one_step_rms": b.one_step_rms,
            "start_ahead_rms": b.ahead_rms,
            "horizon_s": a.horizon,
        }
        for a, b in preds
    ]
    summary["files"] = files
    print(json.dumps(summary, indent=1, allow_nan=False, default=str))
    return 0


def _refusal(result: Identification) -> str | None:
    """Why nothing is written (exit 1), or None."""
    if result.params is None:
        return result.notes[-1]
    if result.failed:
        return (
            f"the fit did not follow the logs (prediction errors {result.innovation_rms:.3g} "
            "times the sensors' noise, about 1 expected): try starting values nearer the "
            "robot's" + ("" if result.model == "full" else " or --model full")
        )
    return result.refusal


def _write(
    result: Identification,
    preds: list[tuple[Prediction, Prediction]],
    spec: DesignSpec,
    out: Path,
    report: Path | None,
) -> list[str]:
    """The fitted file and the report folder, each whole or not at all."""
    from unicyclist.atomic import staged_folder, write_text
    from unicyclist.outlock import output_lock

    out.parent.mkdir(parents=True, exist_ok=True)
    with output_lock(out):  # one writer; the file appears whole
        write_text(out, result.toml())
    files = [str(out)]
    if report is not None:
        from unicyclist.atomic import recover
        from unicyclist.studies.identify.report import write_report

        with output_lock(report):
            recover(report)
            with staged_folder(report, _REPORT_KIND) as stage:
                written = write_report(result, preds, spec, stage)
        files += [str(report / Path(f).relative_to(stage)) for f in written]
    return files
