"""``unicyclist design --auto``: the robust riding controller designed for a robot."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from unicyclist.cli.common import print_json
from unicyclist.design.auto import (
    AutoChoices,
    AutoDesign,
    UnrideableRobot,
    auto_design,
    dumps_design,
)
from unicyclist.errors import DesignError
from unicyclist.params import load, load_motor_limits, motor_preset, preset
from unicyclist.sim.actuators import ACTUATOR_PRESETS

__all__ = ["auto_summary", "print_auto", "run_auto", "run_design_file"]


def _sample_period(value: str | None, choices: AutoChoices) -> AutoChoices:
    if value is None:
        return choices
    if value == "auto":
        return choices  # chosen below from the robot's fastest instability
    try:
        T = float(value)
    except ValueError:
        raise DesignError(f"--sample-period = {value!r}: expected seconds or 'auto'") from None
    if not (math.isfinite(T) and T > 0):
        raise DesignError(f"--sample-period = {value!r} s must be positive")
    return replace(choices, sample_period=T)


def auto_summary(d: AutoDesign) -> dict[str, Any]:
    """What the design chose, its margins (worst knot per loop) and why."""
    return {
        "sample_period": d.sample_period,
        "knots": d.knots.tolist(),
        "motors": d.motors.to_dict(),
        "motor_time_constants": list(d.time_constants),
        "margins": [
            {
                "point": m.point,
                "worst_wheel_speed": m.wheel_speed,
                "gain_margin": [m.gain_down, m.gain_up],
                "phase_margin_deg": m.phase_deg,
                "disk_margin": m.disk_alpha,
                "disk_gain_margin": list(m.disk_gain),
                "disk_phase_margin_deg": m.disk_phase_deg,
            }
            for m in d.worst_margins().values()
        ],
        "choices": {k: v for k, v in vars(d.choices).items()},
        "notes": list(d.notes),
    }


def run_auto(args: argparse.Namespace) -> int:
    """Design, print what was chosen and the margins, write the design file."""
    path = getattr(args, "params", None)
    if path:
        params = load(path)
        motors = load_motor_limits(path)
    else:
        params = preset("thesis")
        motors = motor_preset("thesis")
    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    choices = _sample_period(getattr(args, "sample_period", None), AutoChoices())
    if getattr(args, "sample_period", None) == "auto":
        from unicyclist.design.auto import choose_sample_period

        choices = replace(choices, sample_period=choose_sample_period(params))
    try:
        d = auto_design(params, motors, time_constants=tc, choices=choices)
    except UnrideableRobot as exc:
        print(f"unicyclist: cannot ride this robot: {exc}", file=sys.stderr)
        return 1
    out = auto_summary(d)
    if motors is None:
        out["notes"].insert(0, "no [motors] table in the parameter file: " + d.motors.basis)
    out["notes"].append(
        f"motor lags {tc[0]:g} s (wheel), {tc[1]:g} s (turntable) from chapter 2.2.1 "
        "are in the design model"
    )
    if args.out:
        target = Path(args.out)
        fd, tmp = tempfile.mkstemp(dir=target.parent or Path("."), prefix=f".{target.name}.")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(dumps_design(d))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        out["written"] = str(target)
    print_auto(d, out, json=args.json)
    return 0


def run_design_file(args: argparse.Namespace, d: AutoDesign) -> int:
    """``design --design FILE`` for a file of ``design --auto``: what it holds and the
    margins of its implemented loops, recomputed from its stored gains (exit 1 when a
    loop is unstable on the design's robot)."""
    from unicyclist.design.auto import with_margins

    try:
        dm = with_margins(d)
    except DesignError as exc:
        print(f"UNSTABLE: {exc}", file=sys.stderr)
        return 1
    out = auto_summary(dm)
    out["notes"] = [f"design file {args.design}: the robust riding controller, gains as "
                    "stored; margins recomputed from them"]  # fmt: skip
    print_auto(dm, out, json=args.json)
    return 0


def print_auto(d: AutoDesign, out: dict[str, Any], *, json: bool) -> None:
    """Print :func:`auto_summary` ``out`` of design ``d`` as JSON or as text."""
    if json:
        print_json(out)
        return
    print(f"Robust riding controller for this robot (sample period {d.sample_period:g} s)")
    for n in out["notes"]:
        print(f"  - {n}")
    print("  margins of the implemented loop (sampled, with motor lags; worst knot):")
    for m in out["margins"]:
        print(
            f"    {m['point']:8s} at {m['worst_wheel_speed']:.3g} rad/s: gain "
            f"{m['gain_margin'][0]:.3g}-{m['gain_margin'][1]:.3g}, phase "
            f"{m['phase_margin_deg']:.3g} deg, disk {m['disk_margin']:.3g} (gain "
            f"{m['disk_gain_margin'][0]:.3g}-{m['disk_gain_margin'][1]:.3g}, phase "
            f"{m['disk_phase_margin_deg']:.3g} deg)"
        )
    if out.get("written"):
        print(f"  written to {out['written']}")
