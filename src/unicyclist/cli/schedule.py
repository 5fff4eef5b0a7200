"""``unicyclist schedule``: the lateral gain schedule over wheel speed (chapter 5).

Without ``--eval`` it builds the schedule and writes the coefficient tables (``--out``,
TOML or JSON by extension, written atomically under a lock) or prints a summary; with
``--eval W`` it prints what the schedule gives at wheel speed W.

The schedule is checked against exact designs between its knots; when its error exceeds
``--tolerance`` it is not written (exit status 1, ``INACCURATE: ...`` on standard error)
unless ``--force`` is given, which writes it and still exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from unicyclist.atomic import recover, write_text
from unicyclist.cli.checks import check_not_input, check_out_file, finite_arg, positive_arg
from unicyclist.cli.common import add_params_option, params_from, print_json, spec_from
from unicyclist.errors import OutputError, ScheduleError
from unicyclist.outlock import output_lock

__all__ = ["DEFAULT_TOLERANCE", "MAX_POINTS", "SIGNATURE", "accuracy_verdict", "register", "run"]

DEFAULT_TOLERANCE = 0.01
"""Largest relative error between the knots accepted without --force (1 %)."""
MAX_POINTS = 2000
"""Most grid points (each is one exact discrete design)."""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "schedule",
        help="gain schedule of the discrete lateral controller over wheel speed (chapter 5)",
        description="Compute exact discrete lateral designs (3.12 weights) on a grid of "
        "wheel speeds and a cubic-spline schedule in ln(Omega) through them; write its "
        "coefficient tables or evaluate it at one wheel speed.",
    )
    add_params_option(p)
    p.add_argument(
        "--design", metavar="FILE", help="design choices as TOML (default: the thesis's)"
    )
    p.add_argument(
        "--range",
        nargs=2,
        type=finite_arg,
        metavar=("LO", "HI"),
        default=None,
        help="wheel-speed domain in rad/s, LO > 0 (default: 0.5 20)",
    )
    p.add_argument(
        "--points",
        type=_points_arg,
        default=None,
        help="grid points, geometric spacing, 4 to 2000 (default 40)",
    )
    p.add_argument(
        "--tolerance",
        type=positive_arg,
        default=None,
        metavar="REL",
        help="largest relative error of the schedule against exact designs between the "
        f"knots, gains and model alike (default {DEFAULT_TOLERANCE:g}); above it the "
        "schedule is refused (exit status 1)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write a schedule that misses --tolerance anyway (with a warning, exit status "
        "1), and replace an --out file that 'schedule' did not write",
    )
    p.add_argument(
        "--form",
        choices=("filter", "predictor"),
        default=None,
        help="Kalman gain form: filter (current estimate, default) or predictor",
    )
    p.add_argument(
        "--clamp",
        action="store_true",
        help="hold the end values outside the domain instead of refusing",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="FILE", help="write the tables (.toml or .json)")
    out.add_argument(
        "--eval", type=finite_arg, metavar="W", help="print the schedule at wheel speed W (rad/s)"
    )
    p.set_defaults(func=run)


_SPLINE_ONLY = (
    ("range", "--range"),
    ("points", "--points"),
    ("form", "--form"),
    ("clamp", "--clamp"),
    ("tolerance", "--tolerance"),
)


def _points_arg(text: str) -> int:
    t = text.strip()
    if not t.lstrip("+-").isdigit() or len(t) > 12:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(t)


SIGNATURE = "written by `unicyclist schedule`"
"""What every table file of ``schedule --out`` holds (a TOML comment, a JSON key)."""


def _dumps(table: dict[str, Any], suffix: str) -> str:
    if suffix == ".toml":
        import tomli_w

        return f"# gain schedule {SIGNATURE}\n" + tomli_w.dumps(table)
    return json.dumps({"comment": f"gain schedule {SIGNATURE}", **table}, indent=1)


def run(args: argparse.Namespace) -> int:
    params = params_from(args)
    spec = spec_from(args)
    if spec.robust is not None:
        ignored = [f for key, f in _SPLINE_ONLY if getattr(args, key) not in (None, False)]
        if ignored:
            raise ScheduleError(
                f"{ignored[0]} does not apply to the schedule of a robust design file "
                f"({args.design}): its knots and gains are stored in it"
            )
    for key, value in (("range", (0.5, 20.0)), ("points", 40), ("form", "filter")):
        if getattr(args, key) is None:
            setattr(args, key, value)
    if not 4 <= args.points <= MAX_POINTS:
        raise ScheduleError(f"--points {args.points} must be an integer >= 4 and <= {MAX_POINTS}")
    if args.eval is not None:
        for flag, given in (("--force", args.force), ("--tolerance", args.tolerance is not None)):
            if given:
                raise ScheduleError(
                    f"{flag} applies to writing or summarising a schedule, not to --eval"
                )
    if args.tolerance is None:
        args.tolerance = DEFAULT_TOLERANCE
    out = None
    if args.out is not None:
        check_not_input(args.out, {"--params": args.params, "--design": args.design})
        out = check_out_file(
            args.out, suffixes=(".toml", ".json"), signature=SIGNATURE.encode(), force=args.force
        )
    run_fn = _run if spec.robust is None else _run_robust
    if out is None:
        return run_fn(args, params, spec, None)
    with output_lock(out):
        recover(out)  # temporary files of a killed run
        return run_fn(args, params, spec, out)


def _run_robust(args: argparse.Namespace, params: Any, spec: Any, out: Path | None) -> int:
    """The schedule of a robust design file (``design --auto``): its knots and gains
    as designed (exact at every knot, linear in ln(Omega) between them and held at the
    ends, as the controller looks them up)."""
    import numpy as np

    from unicyclist.design.auto import LATERAL_STATES, LONGITUDINAL_STATES

    d = spec.robust
    lw = np.log(d.knots)
    if args.eval is not None:
        W = float(args.eval)
        if not W > 0:
            raise ScheduleError(f"--eval {W!r}: the wheel speed must be positive, rad/s")
        x = float(np.clip(np.log(W), lw[0], lw[-1]))
        gains = [float(np.interp(x, lw, d.lateral_gains[:, j])) for j in range(len(LATERAL_STATES))]
        print_json(
            {
                "controller": "robust",
                "wheel_speed": W,
                "held_at_end": bool(x != np.log(W)),
                "lateral_gain": dict(zip(LATERAL_STATES, gains, strict=True)),
                "longitudinal_gain": dict(
                    zip(LONGITUDINAL_STATES, d.longitudinal_gain.tolist(), strict=True)
                ),
            }
        )
        return 0
    table = {
        "robust_schedule": {
            "sample_period": d.sample_period,
            "domain": [float(d.knots[0]), float(d.knots[-1])],
            "lateral_states": list(LATERAL_STATES),
            "knots": d.knots.tolist(),
            "lateral_gains": d.lateral_gains.tolist(),
            "recovery_gains": d.recovery_gains.tolist(),
            "longitudinal_states": list(LONGITUDINAL_STATES),
            "longitudinal_gain": d.longitudinal_gain.tolist(),
            "interpolation": "linear in ln(Omega) between the knots, held at the ends",
        }
    }
    if out is None:
        t = table["robust_schedule"]
        print_json(
            {
                "controller": "robust",
                "domain": t["domain"],
                "knots": len(d.knots),
                "sample_period": d.sample_period,
                "interpolation": t["interpolation"],
            }
        )
        return 0
    _write(out, _dumps(table, out.suffix.lower()))
    print(
        f"wrote {args.out} (robust design: {len(d.knots)} knots, domain "
        f"{d.knots[0]:.4g} to {d.knots[-1]:.4g} rad/s)"
    )
    return 0


def _run(args: argparse.Namespace, params: Any, spec: Any, out: Path | None) -> int:
    from unicyclist.design.schedule import build_schedule

    lo, hi = args.range
    sched = build_schedule(
        params,
        spec,
        lo=lo,
        hi=hi,
        points=args.points,
        form=args.form,
        out_of_range="clamp" if args.clamp else "refuse",
        check=args.eval is None,
    )
    if args.eval is not None:
        g = sched(args.eval)
        print_json(
            {
                "wheel_speed": g.wheel_speed,
                "lqr_gain": g.lqr_gain.ravel().tolist(),
                "kalman_gain": g.kalman_gain.tolist(),
                "kalman_form": g.kalman_form,
                "Phi": g.Phi.tolist(),
                "Gamma": g.Gamma.tolist(),
            }
        )
        return 0
    table: dict[str, Any] = {"schedule": sched.to_table()}
    acc = sched.accuracy
    verdict = None
    if acc is not None:
        table["schedule"]["accuracy"] = {
            "max_rel_error_gains": acc.worst_gain_rel_error,
            "max_rel_error_model": acc.worst_model_rel_error,
            "tolerance": args.tolerance,
            "note": "largest error against exact designs at the geometric midpoints of "
            "the knot intervals, relative to each gain's largest magnitude (to the "
            "largest element of Phi or Gamma for the model)",
        }
        verdict = accuracy_verdict(
            acc.worst_gain_rel_error, acc.worst_model_rel_error, args.tolerance
        )
    if verdict is not None and out is not None and not args.force:
        more = "more --points, " if args.points < MAX_POINTS else ""
        print(
            f"INACCURATE: {verdict}; nothing written ({more}a narrower --range, "
            "or --force to write it anyway)",
            file=sys.stderr,
        )
        return 1
    if out is None:
        print_json(
            {
                "domain": list(sched.domain),
                "knots": len(sched.knots),
                "sample_period": sched.T,
                "kalman_form": sched.kalman_form,
                "out_of_range": sched.out_of_range,
                "accuracy": table["schedule"].get("accuracy"),
            }
        )
        if verdict is not None:
            print(f"INACCURATE: {verdict}", file=sys.stderr)
            return 1
        return 0
    _write(out, _dumps(table, out.suffix.lower()))
    print(f"wrote {args.out} ({len(sched.knots)} knots, domain {lo:g} to {hi:g} rad/s)")
    if verdict is not None:
        print(f"INACCURATE: {verdict}; written anyway (--force)", file=sys.stderr)
        return 1
    return 0


def _write(out: Path, text: str) -> None:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {str(out)!r}: cannot make its folder ({exc.strerror})") from None
    write_text(out, text)


def accuracy_verdict(gain_error: float, model_error: float, tolerance: float) -> str | None:
    """None when both errors are within ``tolerance``, else one line saying which is not."""
    worst = []
    if not gain_error <= tolerance:
        worst.append(f"gain error {gain_error:.3g}")
    if not model_error <= tolerance:
        worst.append(f"model error {model_error:.3g}")
    if not worst:
        return None
    return (
        f"the schedule's {' and '.join(worst)} between the knots exceed the tolerance "
        f"{tolerance:g} (relative)"
    )
