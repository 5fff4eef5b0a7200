"""``unicyclist simulate``: run a named scenario and write figures and data.

Writes into ``--out`` (default ``sim-SCENARIO``): ``SCENARIO.png`` (on a nonlinear plant
with the linear plant's response beside it where the scenario compares them),
``data.csv`` (a ``time`` column and one per quantity: true states, estimates, applied
torques, and the sensor readings ``*_meas`` with the configured noise, resolution and
seed, the log ``unicyclist identify`` reads), ``data.nc`` (the same with the
parameters, design, scenario and settings as attributes) and ``events.json``.

The folder is built beside its place and swapped in whole when the run is done
(:mod:`unicyclist.atomic`), under a lock that keeps a second run out
(:mod:`unicyclist.outlock`). Every setting, option and the output folder are checked
before the simulation starts. The seed of the sensor noise is drawn when not given and
recorded, so ``--rerun DIR`` repeats a run byte for byte. A run that falls writes its
files, says ``FELL: ...`` on standard error and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from unicyclist.atomic import recover, staged_folder
from unicyclist.cli.checks import (
    check_out_folder,
    finite_arg,
    nonnegative_arg,
    positive_arg,
    seed_arg,
)
from unicyclist.cli.common import add_params_option, announce_compilation, params_from, spec_from
from unicyclist.errors import CommandLineError, SimulationError, UnicyclistError
from unicyclist.outlock import output_lock
from unicyclist.seeds import resolve_seed

__all__ = ["fall_message", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    from unicyclist.sim import scenarios

    p = sub.add_parser(
        "simulate",
        help="run a simulation scenario (thesis time responses and more)",
        description="Run a named scenario through the sampled-data simulator and write "
        "PNG figures, data.csv, data.nc and events.json. 'unicyclist simulate --list' "
        "lists the scenarios.",
    )
    p.add_argument("scenario", nargs="?", metavar="SCENARIO", help="scenario name")
    p.add_argument("--list", action="store_true", help="list the scenarios, one per line")
    add_params_option(p)
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument(
        "--plant",
        choices=("linear", "thesis", "full"),
        help="plant: linear (as the thesis), thesis (A.12, nonlinear in yaw rate) or full "
        "(fully nonlinear); default: the scenario's",
    )
    p.add_argument("--duration", type=positive_arg, metavar="S", help="simulated time, s")
    p.add_argument(
        "--seed",
        type=seed_arg,
        metavar="N",
        help="seed of the sensor noise, 0 <= N < 2**63 (default: drawn, printed and "
        "recorded, so that the run can be repeated)",
    )
    p.add_argument(
        "--sensors",
        choices=("ideal", "thesis"),
        default="ideal",
        help="sensor model: ideal, or the chapter 2 noise levels (default: ideal)",
    )
    p.add_argument(
        "--friction",
        type=nonnegative_arg,
        metavar="NM",
        help="kinematic (Coulomb) yaw friction at the contact, N m (default: the [friction] "
        "table of --params, else the scenario's)",
    )
    p.add_argument(
        "--stiction-ratio",
        type=finite_arg,
        default=None,
        metavar="R",
        help="stiction / kinematic friction of --friction, >= 1 (default 1.5, as 6.6 assumes)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: sim-SCENARIO); replaced whole when the run succeeds",
    )
    p.add_argument(
        "--rerun",
        metavar="FILE",
        help="repeat the run recorded in a result's data.nc (or its folder) exactly",
    )
    p.add_argument(
        "--controller",
        metavar="NAME|c:DIR",
        help="c:DIR: ride the compiled C firmware in DIR (from 'unicyclist export firmware') "
        "instead of the scenario's Python controller; NAME: the scenario's controller "
        "(ride: fixed, scheduled, bangbang, lqg, ...)",
    )
    seen: set[str] = {"controller"}  # scenario option 'controller' goes through --controller
    for name in scenarios.names():
        for opt in scenarios.get(name).options:
            if opt.name in seen:
                continue
            seen.add(opt.name)
            p.add_argument(
                "--" + opt.name.replace("_", "-"),
                dest=f"opt_{opt.name}",
                metavar=opt.name.upper(),
                type=finite_arg if opt.type is float else opt.type,
                default=None,
                help=opt.help + f" (default {opt.default})",
            )
    p.set_defaults(func=run)


def _scenario_options(args: argparse.Namespace, sc: Any, all_options: list[Any]) -> dict[str, Any]:
    """The scenario options given; one that this scenario does not take is an error."""
    own = {o.name for o in sc.options}
    options: dict[str, Any] = {}
    for opt in all_options:
        v = getattr(args, f"opt_{opt.name}", None)
        if v is None:
            continue
        flag = "--" + opt.name.replace("_", "-")
        if opt.name not in own:
            takes = _option_owners(opt.name)
            raise CommandLineError(
                f"{flag} does not apply to scenario {sc.name!r} (it is an option of "
                f"{', '.join(takes)})"
            )
        if isinstance(v, float) and not math.isfinite(v):
            raise CommandLineError(f"{flag} = {v!r} must be a finite number")
        options[opt.name] = v
    return options


def _option_owners(name: str) -> list[str]:
    from unicyclist.sim import scenarios

    return [n for n in scenarios.names() if any(o.name == name for o in scenarios.get(n).options)]


def _all_options() -> list[Any]:
    from unicyclist.sim import scenarios

    seen: dict[str, Any] = {}
    for name in scenarios.names():
        for opt in scenarios.get(name).options:
            if opt.name != "controller":  # given as --controller
                seen.setdefault(opt.name, opt)
    return list(seen.values())


def _from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Everything the run needs, checked, from the command line (no computation)."""
    from unicyclist.sim import scenarios

    if not args.scenario:
        raise CommandLineError("name a scenario, or use --list to see them")
    sc = scenarios.get(args.scenario)
    kind = args.plant or sc.default_plant
    if kind not in sc.plants:
        raise CommandLineError(
            f"scenario {sc.name!r} runs on the plants {', '.join(sc.plants)}, not {kind!r}"
        )
    if args.stiction_ratio is not None and args.friction is None:
        raise CommandLineError(
            "--stiction-ratio applies only with --friction (the scenario's own friction, "
            "if any, has its own ratio)"
        )
    friction = None
    if args.friction is not None:
        from unicyclist.sim.friction import YawFriction

        ratio = 1.5 if args.stiction_ratio is None else args.stiction_ratio
        friction = YawFriction.from_ratio(args.friction, ratio)
    elif getattr(args, "params", None):
        from unicyclist.params import load_friction

        table = load_friction(args.params)  # an identified robot's [friction] levels
        if table is not None:
            from unicyclist.sim.friction import YawFriction

            friction = YawFriction(**table)
    options = _scenario_options(args, sc, _all_options())
    duration = args.duration
    params = params_from(args)
    spec = spec_from(args)
    _check_history_memory(duration, spec.sample_period)
    sensors = None
    if args.sensors != "ideal":
        from unicyclist.sim.sensors import sensor_preset

        sensors = sensor_preset(args.sensors, params)
    seed = resolve_seed(args.seed)
    firmware = args.controller if args.controller and args.controller.startswith("c:") else None
    if args.controller and not firmware:
        if not any(o.name == "controller" for o in sc.options):
            raise CommandLineError(
                f"--controller {args.controller!r}: scenario {sc.name!r} has no choice of "
                "controller (use c:DIR for compiled firmware)"
            )
        options["controller"] = args.controller
    if firmware:
        from unicyclist.export.compiled import load_controller

        load_controller(firmware)  # a firmware folder that loads, checked first
    return {
        "name": sc.name,
        "params": params,
        "spec": spec,
        "friction_given": args.friction is not None,
        "controller": firmware,
        "kw": {
            "plant": kind,
            "duration": duration,
            "seed": seed,
            "friction": friction,
            "sensors": sensors,
            "options": options,
        },
    }


def _check_history_memory(duration: float | None, sample_period: float) -> None:
    """Refuse a duration whose history would not fit in memory (before any design)."""
    if duration is None:
        return
    from unicyclist.memory import check_history_memory

    check_history_memory(round(duration / sample_period) + 2, 10, what=f"--duration {duration:g} s")


def _from_recording(args: argparse.Namespace) -> dict[str, Any]:
    """The settings recorded in a result's data.nc (``--rerun``)."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.results import load_netcdf

    given = [
        flag
        for flag, v in (
            ("SCENARIO", args.scenario),
            ("--params", args.params),
            ("--design", args.design),
            ("--plant", args.plant),
            ("--duration", args.duration),
            ("--seed", args.seed),
            ("--friction", args.friction),
            ("--stiction-ratio", args.stiction_ratio),
            ("--sensors", None if args.sensors == "ideal" else args.sensors),
            ("--controller", args.controller),
        )
        if v is not None
    ]
    given += [
        "--" + o.name.replace("_", "-")
        for o in _all_options()
        if getattr(args, f"opt_{o.name}", None) is not None
    ]
    if given:
        raise CommandLineError(
            f"--rerun repeats the recorded settings; {given[0]} cannot be given with it"
        )
    path = Path(args.rerun)
    if path.is_dir():
        path = path / "data.nc"
    if not path.is_file():
        raise CommandLineError(f"--rerun {args.rerun!r}: no such file (a result's data.nc)")
    try:
        meta = load_netcdf(path).metadata
    except SimulationError as exc:
        raise CommandLineError(f"{path}: {exc}") from None
    except (OSError, ValueError, KeyError) as exc:
        raise CommandLineError(
            f"{path}: not a result written by 'unicyclist simulate' ({exc})"
        ) from None
    try:
        name, params, spec, kw = scenarios.recorded_arguments(meta)
    except UnicyclistError as exc:
        raise CommandLineError(f"{path}: {exc}") from None
    return {"name": name, "params": params, "spec": spec, "kw": kw}


def run(args: argparse.Namespace) -> int:
    from unicyclist.cli import simulate_station
    from unicyclist.sim import scenarios

    if args.list:
        for name in scenarios.names():
            sc = scenarios.get(name)
            plants = "/".join(sc.plants)
            print(f"{name}  [{plants}]  {sc.summary}")
        for name, line in simulate_station.SUMMARIES.items():
            print(f"{name}  [full]  {line}")
        return 0
    if not args.rerun and args.scenario in simulate_station.NAMES:
        return simulate_station.run_station(args)
    setup = _from_recording(args) if args.rerun else _from_args(args)
    if setup["name"] in simulate_station.NAMES:
        return simulate_station.run_station(args, recorded=setup)
    sc = scenarios.get(setup["name"])
    out = check_out_folder(args.out or f"sim-{sc.name}")
    with output_lock(out):
        recover(out)
        check_out_folder(str(out))
        return _simulate(sc, setup, out)


def _simulate(sc: Any, setup: dict[str, Any], out: Path) -> int:
    from unicyclist.sim import scenarios

    params, spec, kw = setup["params"], setup["spec"], setup["kw"]
    announce_compilation()
    sim = scenarios.build(sc.name, params, spec, **kw)
    if setup.get("friction_given") and (
        sim.plant.index("psi_dot") < 0 or sim.plant.input_index("F") < 0
    ):
        raise CommandLineError(
            f"--friction does not apply to scenario {sc.name!r}: its plant ({sim.plant.kind}) "
            "has no yaw motion for the contact friction to act on"
        )
    from unicyclist.sim.loop import simulate

    controller = setup.get("controller")
    if controller:
        from unicyclist.export.compiled import with_c_controller

        sim = with_c_controller(sim, controller)
    result = simulate(sim)
    kind = kw["plant"]
    runs = {kind: result}
    if controller:
        pass  # the firmware rides the nonlinear plant only
    elif kind != "linear" and sc.compare_linear and "linear" in sc.plants:
        runs = {"linear": scenarios.run(sc.name, params, spec, **{**kw, "plant": "linear"}), **runs}

    from unicyclist.report.scenario_figures import plot_scenario

    fig = plot_scenario(sc, runs)
    names = [f"{sc.name}.png", "data.csv", "data.nc", "events.json"]
    with staged_folder(out, "simulate") as stage:
        fig.savefig(stage / names[0], dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
        result.to_csv(stage / "data.csv")
        result.to_netcdf(stage / "data.nc")
        result.write_events(stage / "events.json")
    stop = result.stop_event
    status = "completed" if stop is None else f"stopped: {stop.kind} at t = {stop.time:.3f} s"
    print(
        json.dumps(
            {
                "scenario": sc.name,
                "plant": kind,
                "seed": kw["seed"],
                "status": status,
                "events": len(result.events),
                "files": [str(out / n) for n in names],
            },
            indent=1,
        ),
        file=sys.stdout,
    )
    if stop is not None:
        print(fall_message(stop, sim.settings), file=sys.stderr)
        return 1
    return 0


def fall_message(stop: Any, settings: Any) -> str:
    """One line saying how a run ended early: ``FELL: roll past 45 deg at t = 0.300 s``."""
    if stop.kind == "fall_pitch":
        what = f"pitch past {math.degrees(settings.pitch_limit):g} deg"
    elif stop.kind == "fall_roll":
        what = f"roll past {math.degrees(settings.roll_limit):g} deg"
    else:
        return f"DIVERGED: the state became non-finite at t = {stop.time:.3f} s"
    return f"FELL: {what} at t = {stop.time:.3f} s"
