"""``unicyclist simulate``: run a named scenario and write figures and data.

Writes into ``--out`` (default ``sim-SCENARIO``): ``SCENARIO.png`` (on a nonlinear plant
with the linear plant's response beside it where the scenario compares them),
``data.csv`` (a ``time`` column and one per quantity: true states, estimates, applied
torques, and the sensor readings ``*_meas`` with the configured noise, resolution and
seed, the log ``unicyclist identify`` reads), ``data.nc`` (the same with the
parameters, design, scenario and settings as attributes) and ``events.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from unicyclist.cli.common import add_params_option, announce_compilation, params_from, spec_from
from unicyclist.errors import CommandLineError

__all__ = ["register", "run"]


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
    p.add_argument("--duration", type=float, metavar="S", help="simulated time, s")
    p.add_argument("--seed", type=int, metavar="N", help="seed of the sensor noise")
    p.add_argument(
        "--sensors",
        choices=("ideal", "thesis"),
        default="ideal",
        help="sensor model: ideal, or the chapter 2 noise levels (default: ideal)",
    )
    p.add_argument(
        "--friction",
        type=float,
        metavar="NM",
        help="kinematic (Coulomb) yaw friction at the contact, N m (default: the [friction] "
        "table of --params, else the scenario's)",
    )
    p.add_argument(
        "--stiction-ratio",
        type=float,
        default=1.5,
        metavar="R",
        help="stiction / kinematic friction (default 1.5, as 6.6 assumes)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: sim-SCENARIO)")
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
                type=opt.type,
                default=None,
                help=opt.help + f" (default {opt.default})",
            )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from unicyclist.sim import scenarios

    if args.list:
        for name in scenarios.names():
            sc = scenarios.get(name)
            plants = "/".join(sc.plants)
            print(f"{name}  [{plants}]  {sc.summary}")
        return 0
    if not args.scenario:
        raise CommandLineError("name a scenario, or use --list to see them")
    sc = scenarios.get(args.scenario)
    params = params_from(args)
    spec = spec_from(args)
    kind = args.plant or sc.default_plant
    if kind not in sc.plants:
        raise CommandLineError(
            f"scenario {sc.name!r} runs on the plants {', '.join(sc.plants)}, not {kind!r}"
        )
    announce_compilation()
    friction = None
    if args.friction is not None:
        from unicyclist.sim.friction import YawFriction

        friction = YawFriction.from_ratio(args.friction, args.stiction_ratio)
    elif getattr(args, "params", None):
        from unicyclist.params import load_friction

        table = load_friction(args.params)  # an identified robot's [friction] levels
        if table is not None:
            from unicyclist.sim.friction import YawFriction

            friction = YawFriction(**table)
    sensors = None
    if args.sensors != "ideal":
        from unicyclist.sim.sensors import sensor_preset

        sensors = sensor_preset(args.sensors, params)
    options: dict[str, Any] = {}
    for opt in sc.options:
        v = getattr(args, f"opt_{opt.name}", None)
        if v is not None:
            options[opt.name] = v
    firmware = args.controller if args.controller and args.controller.startswith("c:") else None
    if args.controller and not firmware:
        if not any(o.name == "controller" for o in sc.options):
            raise CommandLineError(
                f"--controller {args.controller!r}: scenario {sc.name!r} has no choice of "
                "controller (use c:DIR for compiled firmware)"
            )
        options["controller"] = args.controller
    common = {
        "duration": args.duration,
        "seed": args.seed,
        "friction": friction,
        "sensors": sensors,
        "options": options,
    }
    if firmware:
        from unicyclist.export.compiled import with_c_controller
        from unicyclist.sim.loop import simulate

        sim = scenarios.build(sc.name, params, spec, plant=kind, **common)
        result = simulate(with_c_controller(sim, firmware))
    else:
        result = scenarios.run(sc.name, params, spec, plant=kind, **common)
    runs = {kind: result}
    if firmware:
        pass  # the firmware rides the nonlinear plant only
    elif kind != "linear" and sc.compare_linear and "linear" in sc.plants:
        runs = {"linear": scenarios.run(sc.name, params, spec, plant="linear", **common), **runs}

    out = Path(args.out or f"sim-{sc.name}")
    out.mkdir(parents=True, exist_ok=True)
    from unicyclist.report.scenario_figures import plot_scenario

    fig = plot_scenario(sc, runs)
    png = out / f"{sc.name}.png"
    fig.savefig(png, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    result.to_csv(out / "data.csv")
    result.to_netcdf(out / "data.nc")
    result.write_events(out / "events.json")
    stop = result.stop_event
    status = "completed" if stop is None else f"stopped: {stop.kind} at t = {stop.time:.3f} s"
    print(
        json.dumps(
            {
                "scenario": sc.name,
                "plant": kind,
                "status": status,
                "events": len(result.events),
                "files": [
                    str(png),
                    str(out / "data.csv"),
                    str(out / "data.nc"),
                    str(out / "events.json"),
                ],
            },
            indent=1,
        ),
        file=sys.stdout,
    )
    return 0
