"""``unicyclist schedule``: the lateral gain schedule over wheel speed (chapter 5).

Without ``--eval`` it builds the schedule and writes the coefficient tables (``--out``,
TOML or JSON by extension) or prints a summary; with ``--eval W`` it prints what the
schedule gives at wheel speed W.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from unicyclist.cli.common import add_params_option, params_from, print_json, spec_from
from unicyclist.errors import CommandLineError

if TYPE_CHECKING:
    pass

__all__ = ["register", "run"]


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
        type=float,
        metavar=("LO", "HI"),
        default=(0.5, 20.0),
        help="wheel-speed domain in rad/s, LO > 0 (default: 0.5 20)",
    )
    p.add_argument(
        "--points", type=int, default=40, help="grid points, geometric spacing (default 40)"
    )
    p.add_argument(
        "--form",
        choices=("filter", "predictor"),
        default="filter",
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
        "--eval", type=float, metavar="W", help="print the schedule at wheel speed W (rad/s)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from unicyclist.design.schedule import build_schedule

    params = params_from(args)
    spec = spec_from(args)
    lo, hi = args.range
    if args.out is not None:
        suffix = Path(args.out).suffix.lower()
        if suffix not in (".toml", ".json"):
            raise CommandLineError(f"--out {args.out!r}: the file name must end in .toml or .json")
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
    if acc is not None:
        table["schedule"]["accuracy"] = {
            "max_rel_error_gains": acc.worst_gain_rel_error,
            "max_rel_error_model": acc.worst_model_rel_error,
            "note": "largest error against exact designs at the geometric midpoints of "
            "the knot intervals, relative to each gain's largest magnitude (to the "
            "largest element of Phi or Gamma for the model)",
        }
    if args.out is None:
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
        return 0
    path = Path(args.out)
    if path.suffix.lower() == ".toml":
        import tomli_w

        text = tomli_w.dumps(table)
    else:
        text = json.dumps(table, indent=1)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CommandLineError(f"cannot write {str(path)!r}: {exc}") from None
    print(f"wrote {path} ({len(sched.knots)} knots, domain {lo:g} to {hi:g} rad/s)")
    return 0
