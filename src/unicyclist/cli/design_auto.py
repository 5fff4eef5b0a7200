"""``unicyclist design --auto``: the robust riding controller designed for a robot."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from unicyclist.cli.checks import check_not_input, check_out_file
from unicyclist.cli.common import print_json
from unicyclist.cli.exits import one_line
from unicyclist.design.auto import (
    AutoChoices,
    AutoDesign,
    UnrideableRobot,
    auto_design,
    dumps_design,
)
from unicyclist.errors import DesignError, OutputError
from unicyclist.params import Parameters, load, load_motor_limits, motor_preset, preset
from unicyclist.sim.actuators import ACTUATOR_PRESETS

__all__ = [
    "DESIGN_SIGNATURE",
    "MIN_PITCH_STEP",
    "auto_summary",
    "pitch_instability",
    "print_auto",
    "run_auto",
    "run_design_file",
]


MIN_PITCH_STEP = 0.005
"""Floor of ``--sample-period``: T times the robot's pitch instability (rad/s) must be at
least this, i.e. at most 200 samples per time constant of the fastest unstable mode.
Sampling faster gains nothing the design could use, and the design's cost grows as 1/T
(the heading-momentum check steps its loop through 8 s at the sample period)."""
SLOW_PERIOD = 0.002
"""Below this sample period ``design --auto`` says on standard error what it will cost."""


def pitch_instability(params: Parameters) -> float:
    """The pitch instability of ``params`` upright at rest, rad/s (the largest real part
    of the eigenvalues of the longitudinal states of A.14)."""
    import numpy as np

    from unicyclist import linear, states

    A = np.asarray(linear.full(params, 0.0).A)
    idx = [states.FULL_STATES.index(s) for s in ("Omega", "theta_dot", "theta")]
    return float(np.max(np.linalg.eigvals(A[np.ix_(idx, idx)]).real))


def _sample_period(value: str | None, choices: AutoChoices, params: Parameters) -> AutoChoices:
    if value is None:
        return choices
    if value == "auto":
        from unicyclist.design.auto import choose_sample_period

        # chosen from the robot's fastest instability
        return replace(choices, sample_period=choose_sample_period(params))
    try:
        T = float(value)
    except ValueError:
        raise DesignError(f"--sample-period {value!r}: expected seconds or 'auto'") from None
    if not (math.isfinite(T) and T > 0):
        raise DesignError(f"--sample-period {value!r}: expected a positive number of seconds")
    pp = pitch_instability(params)
    floor = MIN_PITCH_STEP / pp if pp > 0 else 0.0
    if T < floor:
        raise DesignError(
            f"--sample-period {value}: this robot's pitch instability is {pp:.3g} rad/s, and "
            f"sampling it more than {1 / MIN_PITCH_STEP:g} times per time constant gains "
            f"nothing while the design's cost grows as 1/T; give at least {floor:.3g} s "
            "(or 'auto')"
        )
    if T < SLOW_PERIOD:
        print(
            f"unicyclist: designing at T = {T:g} s: the design's loop checks step through "
            f"{0.01 / T:.3g} times as many samples as at the default 0.01 s, and take "
            "longer by about as much",
            file=sys.stderr,
        )
    return replace(choices, sample_period=T)


DESIGN_SIGNATURE = b"designed by `unicyclist design --auto`"
"""What every design file of ``design --auto`` holds in its first line."""


def _write_design(path: Path, text: str) -> None:
    from unicyclist.atomic import write_text
    from unicyclist.outlock import output_lock

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {str(path)!r}: cannot make its folder ({exc.strerror})") from None
    with output_lock(path):
        write_text(path, text)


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
    """Design, print what was chosen and the margins, write the design file (and, with
    ``--station-policy``, the station policy beside it)."""
    if getattr(args, "station_policy", False) and args.out is None:
        raise DesignError("--station-policy writes beside the design file: give --out FILE")
    path = getattr(args, "params", None)
    if path:
        params = load(path)
        motors = load_motor_limits(path)
    else:
        params = preset("thesis")
        motors = motor_preset("thesis")
    lags = ACTUATOR_PRESETS["thesis"]
    tc = (lags["Gamma_w_time_constant"], lags["Gamma_t_time_constant"])
    target = None
    if args.out is not None:
        check_not_input(args.out, {"--params": path})
        target = check_out_file(
            args.out,
            suffixes=(".toml",),
            signature=DESIGN_SIGNATURE,
            force=bool(getattr(args, "force", False)),
        )
    choices = _sample_period(getattr(args, "sample_period", None), AutoChoices(), params)
    try:
        d = auto_design(params, motors, time_constants=tc, choices=choices)
    except UnrideableRobot as exc:
        print(f"unicyclist: cannot ride this robot: {one_line(exc)}", file=sys.stderr)
        return 1
    out = auto_summary(d)
    if motors is None:
        out["notes"].insert(0, "no [motors] table in the parameter file: " + d.motors.basis)
    out["notes"].append(
        f"motor lags {tc[0]:g} s (wheel), {tc[1]:g} s (turntable) from chapter 2.2.1 "
        "are in the design model"
    )
    text = dumps_design(d)
    if target is not None:
        _write_design(target, text)
        out["written"] = str(args.out)
    code = 0
    if getattr(args, "station_policy", False) and target is not None:
        code = _station_policy(params, target, text, out)
    print_auto(d, out, json=args.json)
    if code:
        print(f"unicyclist: {out['station_policy']['verdict']}", file=sys.stderr)
    return code


POLICY_HOLD = {"runs": 200, "duration": 60.0, "radius": 0.1, "success": 0.99}
"""The held-out check of ``--station-policy``: holds, their length (s), the drift
allowed (m) and the share that must stay within it."""


def policy_path(design: Path) -> Path:
    """Where ``--station-policy`` writes the policy of design file ``design``."""
    from unicyclist.design.spec import policy_beside

    return policy_beside(design)


def _station_policy(params: Parameters, target: Path, design: str, out: dict[str, Any]) -> int:
    """Train, check and write the station policy beside ``target``; 1 when it fails the
    check of :data:`POLICY_HOLD` (the file is written all the same, its verdict in it)."""
    import json as _json
    from dataclasses import replace as _replace

    from unicyclist.studies.station_policy import evaluate_policy, train_station_policy

    def progress(r: dict[str, Any]) -> None:
        print(f"unicyclist: station policy, {_json.dumps(r)}", file=sys.stderr, flush=True)

    print(
        "unicyclist: training the station policy (DAgger imitation of the MPC; minutes)",
        file=sys.stderr,
        flush=True,
    )
    pol = train_station_policy(params, progress=progress)
    h = POLICY_HOLD
    ev = evaluate_policy(
        pol, params, runs=int(h["runs"]), duration=h["duration"], radius=h["radius"]
    )
    ok = ev["success"] >= h["success"]
    ev["verdict"] = (
        f"the station policy holds {ev['within']} of {ev['runs']} held-out {h['duration']:g} s "
        f"holds within {h['radius']:g} m ({100 * ev['success']:.1f} %"
        + (f", needs {100 * h['success']:g} %" if not ok else "")
        + f"; {ev['held']} stay up"
        + ("" if ev["max_drift_m"] is None else f", largest drift {ev['max_drift_m']:.3g} m")
        + ")"
    )
    import hashlib

    made_for = {"file": target.name, "sha256": hashlib.sha256(design.encode()).hexdigest()}
    pol = _replace(pol, info={**pol.info, "check": ev, "design": made_for})
    path = policy_path(target)
    pol.save(path)
    out["station_policy"] = {**ev, "written": str(path), "meets_check": ok}
    out["notes"].append(ev["verdict"])
    return 0 if ok else 1


def run_design_file(args: argparse.Namespace, d: AutoDesign) -> int:
    """``design --design FILE`` for a file of ``design --auto``: what it holds and the
    margins of its implemented loops, recomputed from its stored gains (exit 1 when a
    loop is unstable on the design's robot)."""
    from unicyclist.design.auto import with_margins

    try:
        dm = with_margins(d)
    except DesignError as exc:
        print(f"UNSTABLE: {one_line(exc)}", file=sys.stderr)
        return 1
    out = auto_summary(dm)
    out["notes"] = [
        f"design file {args.design}: the robust riding controller, gains as "
        "stored; margins recomputed from them"
    ]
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
