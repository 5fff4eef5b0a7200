"""``unicyclist simulate station-keeping | stop-and-hold``: the station-keeping MPC on the full plant.

These two scenarios run the EKF and nonlinear MPC of
:mod:`unicyclist.controllers.station` in the sample-by-sample loop of
:mod:`unicyclist.sim.station` (the optimiser runs in Python, not inside the compiled
engine), always on the full nonlinear plant with the chapter 2 sensor noise, the motor
lags, torque limits and stick-slip yaw friction (the thesis robot: limits of 4 and 1 N m,
friction 2 N m; a robot of ``--params FILE``: the peak torques of its ``[motors]`` table
and its ``[friction]`` table, each scaled from the thesis robot's where the file has
none). ``--out`` gets what the
other scenarios write (``SCENARIO.png``, ``data.csv``, ``data.nc``, ``events.json``, so
``unicyclist animate`` and ``--rerun`` read it) plus ``outcome.json`` (the verdict, drift
and MPC solve times). A fall, or a run that ends with the contact point beyond the
0.5 m radius, says so on standard error and exits with status 1.

The MPC's linearised model is compiled to C with the system's compiler for runs of 30 s
or more (about a minute per robot, then cached; see
:mod:`unicyclist.mechanics.casadi_codegen`); a shorter run uses the cached library if
there is one and the interpreted model otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from unicyclist.errors import CommandLineError

__all__ = ["NAMES", "SUMMARIES", "run_station"]

SUMMARIES: dict[str, str] = {
    "station-keeping": "hold the robot upright in one place at rest for 60 s (EKF + "
    "nonlinear MPC, full plant, noise, limits, stick-slip friction)",
    "stop-and-hold": "ride at 1 rad/s, stop, hold the contact point, ride off again "
    "(EKF + nonlinear MPC, full plant)",
}
"""One line per scenario for ``unicyclist simulate --list``."""

NAMES: tuple[str, ...] = tuple(SUMMARIES)

COMPILE_FROM = 30.0
"""Runs at least this long (s) compile the MPC's model to C when it is not cached."""

_NOT_HERE = (
    ("--design", "design"),
    ("--controller", "controller"),
)


def _check(args: argparse.Namespace) -> None:
    for flag, attr in _NOT_HERE:
        if getattr(args, attr, None) is not None:
            raise CommandLineError(
                f"{flag} does not apply to scenario {args.scenario!r} (its controller is the "
                "station-keeping MPC)"
            )
    if args.plant not in (None, "full"):
        raise CommandLineError(
            f"scenario {args.scenario!r} runs on the full plant only, not {args.plant!r}"
        )
    for name, v in vars(args).items():
        if name.startswith("opt_") and v is not None:
            flag = "--" + name.removeprefix("opt_").replace("_", "-")
            raise CommandLineError(f"{flag} does not apply to scenario {args.scenario!r}")
    if args.stiction_ratio is not None and args.friction is None:
        raise CommandLineError("--stiction-ratio applies only with --friction")


def run_station(args: argparse.Namespace, recorded: dict[str, Any] | None = None) -> int:
    """Run one station scenario from the parsed command line (or a recorded run)."""
    from unicyclist.atomic import recover, staged_folder
    from unicyclist.cli.checks import check_out_folder
    from unicyclist.cli.common import announce_compilation, params_from
    from unicyclist.outlock import output_lock
    from unicyclist.params import MotorLimits
    from unicyclist.seeds import resolve_seed

    preset, motors = "thesis", None
    if recorded is None:
        _check(args)
        name = args.scenario
        params = params_from(args)
        seed = resolve_seed(args.seed)
        duration = args.duration
        friction = None
        if getattr(args, "params", None):
            # another robot: its own [motors] and [friction] tables, else scaled defaults
            from unicyclist.params import load_friction, load_motor_limits
            from unicyclist.sim.friction import YawFriction

            preset, motors = "robot", load_motor_limits(args.params)
            table = load_friction(args.params)
            if table is not None:
                friction = YawFriction(**table)
        if args.friction is not None:
            from unicyclist.sim.friction import YawFriction

            ratio = 1.5 if args.stiction_ratio is None else args.stiction_ratio
            friction = YawFriction.from_ratio(args.friction, ratio)
    else:
        name, params = recorded["name"], recorded["params"]
        seed, duration = recorded["kw"]["seed"], recorded["kw"]["duration"]
        friction = recorded["kw"]["friction"]
        lim = recorded["kw"]["actuators"].limits
        preset = "robot"
        motors = MotorLimits(wheel_continuous=lim["Gamma_w"], wheel_peak=lim["Gamma_w"],
                             turntable_continuous=lim["Gamma_t"], turntable_peak=lim["Gamma_t"],
                             basis="recorded run")  # fmt: skip
    out = check_out_folder(args.out or f"sim-{name}")
    with output_lock(out):
        recover(out)
        check_out_folder(str(out))
        announce_compilation()
        from unicyclist.mechanics.casadi_codegen import system_compiler
        from unicyclist.sim.scenarios.station import (
            STATION_SCENARIOS,
            plot_station_run,
            run_station_scenario,
        )

        T = duration if duration is not None else STATION_SCENARIOS[name][1]
        # compiling (about a minute, once) pays off from about half a minute of riding
        compiled: bool | str = "cached"
        if T >= COMPILE_FROM and system_compiler() is not None:
            compiled = True
            print("unicyclist: the MPC's model is compiled to C if not yet cached (about a "
                  "minute, once per robot)", file=sys.stderr)  # fmt: skip
        outcome, result = run_station_scenario(
            name, params, seed=seed, duration=duration, friction=friction,
            compiled=compiled, preset=preset, motors=motors,
        )  # fmt: skip
        names = [f"{name}.png", "data.csv", "data.nc", "events.json", "outcome.json"]
        with staged_folder(out, "simulate") as stage:
            plot_station_run(outcome, stage / names[0], result.metadata["scenario"]["title"])
            result.to_csv(stage / "data.csv")
            result.to_netcdf(stage / "data.nc")
            result.write_events(stage / "events.json")
            (Path(stage) / "outcome.json").write_text(
                json.dumps(outcome.to_dict(), indent=1), encoding="utf-8"
            )
    status = "completed" if not outcome.fell else f"fell at t = {outcome.hold_time:.3f} s"
    print(json.dumps({"scenario": name, "plant": "full", "seed": seed, "status": status,
                      "success": outcome.success, "max_drift_m": round(outcome.max_drift, 4),
                      "solve_ms_median": round(outcome.solve_ms_median, 2),
                      "files": [str(out / n) for n in names]}, indent=1))  # fmt: skip
    if outcome.fell:
        print(f"FELL: at t = {outcome.hold_time:.3f} s", file=sys.stderr)
        return 1
    if not outcome.success:
        print(f"FAILED: the contact point drifted {outcome.max_drift:.2f} m from its hold "
              "point (more than 0.5 m)", file=sys.stderr)  # fmt: skip
        return 1
    return 0
