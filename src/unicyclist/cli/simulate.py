"""``unicyclist simulate``: run a named scenario and write figures and data.

Every scenario, the station-keeping MPC's included, runs on one track: the registry
(:mod:`unicyclist.sim.scenarios.registry`) declares how its loop runs, which of the common
settings it takes and its own options; this command builds one sub-parser per scenario
from those declarations (``unicyclist simulate SCENARIO --help`` lists the common options
it takes and its own, with units and defaults), refuses by name an option the scenario
does not take, resolves the robot's friction and motors in one place
(:func:`_robot_conditions`) and writes every result the same way.

Writes into ``--out`` (default ``sim-SCENARIO``): ``SCENARIO.png`` (on a nonlinear plant
with the linear plant's response beside it where the scenario compares them),
``data.csv`` (a ``time`` column and one per quantity: true states, estimates, applied
torques, and the sensor readings ``*_meas`` with the configured noise, resolution and
seed, the log ``unicyclist identify`` reads), ``data.nc`` (the same with the
parameters, design, scenario and settings as attributes), ``events.json`` and, for a
scenario that judges its run (station keeping), ``outcome.json``.

The folder is built beside its place and swapped in whole when the run is done
(:mod:`unicyclist.atomic`), under a lock that keeps a second run out
(:mod:`unicyclist.outlock`); a folder this command did not write is refused unless
``--force``. Every setting, option, the memory the run needs and the output folder are
checked before the simulation starts. The seed of the sensor noise is drawn when not
given and recorded, so ``--rerun DIR`` repeats a run byte for byte. A run that falls (or
fails its scenario's verdict) writes its files, says ``FELL: ...`` (``FAILED: ...``) on
standard error and exits with status 1.
"""

from __future__ import annotations

import argparse
import difflib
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

KIND = "simulate"
"""The result kind of this command's folders (:func:`unicyclist.atomic.check_target`)."""

_FLAGS = ("--list", "--force", "-h", "--help")
"""The options that take no value (every other takes exactly one)."""
_TOP = ("--list", "--rerun", "--out", "--force", "-h", "--help")
"""The options of ``simulate`` itself (without a scenario)."""


# ---------------------------------------------------------------- the parsers


def _simulate_parser(base: type) -> type:
    """``simulate``'s parser: the scenario name first, whatever precedes it; without a
    scenario, only the command's own options."""

    class SimulateParser(base):
        def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
            words = list(sys.argv[1:] if args is None else args)
            return super().parse_known_args(self._scenario_first(words), namespace)

        def _scenario_first(self, words: list[str]) -> list[str]:
            from unicyclist.sim import scenarios

            i = 0
            while i < len(words):
                w = words[i]
                if w == "--":
                    break
                if w.startswith("-"):
                    i += 1 if ("=" in w or _top_flag(w) in _FLAGS) else 2
                    continue
                try:
                    scenarios.get(w)
                except SimulationError as exc:
                    self.error(str(exc))
                self._subparsers._group_actions[0].choices[w].fill()
                return [w, *words[:i], *words[i + 1 :]]
            for w in words:
                if w.startswith("-") and _top_flag(w) not in _TOP:
                    flag = w.split("=", 1)[0]
                    if "--rerun" in (_top_flag(v) for v in words):
                        self.error(
                            f"--rerun repeats the recorded settings; {flag} cannot be given with it"
                        )
                    self.error(
                        f"{flag} is an option of a scenario: name the scenario "
                        f"('unicyclist simulate SCENARIO {flag} ...')"
                    )
            return words

    return SimulateParser


def _top_flag(word: str) -> str:
    """A top-level option by its spelling or a unique abbreviation (else the word)."""
    flag = word.split("=", 1)[0]
    if flag in _TOP:
        return flag
    found = (
        [f for f in _TOP if f.startswith(flag)] if flag.startswith("--") and flag != "--" else []
    )
    return found[0] if len(found) == 1 else flag


def _scenario_parser(base: type) -> type:
    """A scenario's parser: an option it does not take is refused by name."""

    class ScenarioParser(base):
        scenario: Any = None
        filled = False

        def fill(self) -> None:
            """Add the scenario's options (only for the scenario named: building all
            would slow every start of the command)."""
            if self.filled or self.scenario is None:
                return
            self.filled = True
            sc = self.scenario
            _add_common(self, sc)
            _add_output(self, argparse.SUPPRESS)
            own = [o for o in sc.options if o.name != "controller"]  # given as --controller
            if own:
                g = self.add_argument_group(f"options of {sc.name}")
                for opt in own:
                    g.add_argument(
                        opt.flag, dest=f"opt_{opt.name}", default=None, **_option_kw(opt)
                    )

        def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
            ns, extras = super().parse_known_args(args, namespace)
            if extras and self.scenario is not None:
                self.error(_refusal(self.scenario, extras))
            return ns, extras

    return ScenarioParser


def _refusal(sc: Any, extras: list[str]) -> str:
    """Why the words ``extras`` are not options of scenario ``sc``."""
    from unicyclist.sim import scenarios

    flag = next((e.split("=", 1)[0] for e in extras if e.startswith("-")), None)
    if flag is None:
        return f"unexpected argument {extras[0]!r} after scenario {sc.name!r}"
    if flag in ("--rerun", "--list"):
        return (
            f"{flag} takes no scenario ('unicyclist simulate {flag}"
            f"{' DIR' if flag == '--rerun' else ''}')"
        )
    common = {"--" + n.replace("_", "-") for n in scenarios.COMMON_SETTINGS}
    if flag in common:
        return f"{flag} does not apply to scenario {sc.name!r}"
    owners = [n for n in scenarios.names() if any(o.flag == flag for o in scenarios.get(n).options)]
    if owners:
        shown = ", ".join(owners[:6]) + (", ..." if len(owners) > 6 else "")
        return f"{flag} does not apply to scenario {sc.name!r} (it is an option of {shown})"
    own = [o.flag for o in sc.options] + sorted(common)
    close = difflib.get_close_matches(flag, own, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    return f"scenario {sc.name!r} has no option {flag}{hint}"


def register(sub: argparse._SubParsersAction) -> None:
    from unicyclist.sim import scenarios

    p = sub.add_parser(
        "simulate",
        help="run a simulation scenario (thesis time responses and more)",
        description="Run a named scenario and write PNG figures, data.csv, data.nc and "
        "events.json. 'unicyclist simulate SCENARIO --help' shows the options a scenario "
        "takes; 'unicyclist simulate --list' lists the scenarios one per line.",
    )
    base = type(p)
    p.__class__ = _simulate_parser(base)
    p.add_argument("--list", action="store_true", help="list the scenarios, one per line")
    p.add_argument(
        "--rerun",
        metavar="FILE",
        help="repeat the run recorded in a result's data.nc (or its folder) exactly",
    )
    _add_output(p, None)
    scn = p.add_subparsers(
        dest="scenario",
        metavar="SCENARIO",
        parser_class=_scenario_parser(base),
        title="scenarios",
        description="'unicyclist simulate SCENARIO --help' shows a scenario's options",
    )
    for name in scenarios.names():
        sc = scenarios.get(name)
        sp = scn.add_parser(name, help=sc.summary, description=f"{sc.title}: {sc.summary}.")
        sp.scenario = sc  # its options are added when it is named (ScenarioParser.fill)
    p.set_defaults(func=run, scenario=None)


def _add_output(p: argparse.ArgumentParser, default: Any) -> None:
    """``--out`` and ``--force``; ``default`` SUPPRESS on a scenario's parser, so that
    they keep what the command's own parser read when the scenario's does not see them."""
    p.add_argument(
        "--out",
        metavar="DIR",
        default=default,
        help="output folder (default: sim-SCENARIO); replaced whole when the run is done",
    )
    p.add_argument(
        "--force",
        action="store_true",
        default=False if default is None else default,
        help="replace --out even if it holds files this command did not write",
    )


def _option_kw(opt: Any) -> dict[str, Any]:
    """``add_argument`` keywords of a scenario's own option."""
    text = opt.help
    head, sep, rest = text.partition(": ")
    if sep and " " not in head:  # "ride: initial roll, deg" -> "initial roll, deg"
        text = rest
    kw: dict[str, Any] = {"metavar": opt.name.upper()}
    if opt.type is float:
        kw["type"] = finite_arg
    elif opt.type is int:
        kw["type"] = int
    if opt.choices:
        kw["choices"] = opt.choices
        kw.pop("metavar")
    shown = (
        ""
        if opt.default is None
        else f" (default: {opt.default:g})"
        if isinstance(opt.default, float)
        else f" (default: {opt.default})"
    )
    kw["help"] = (text + shown).replace("%", "%%")
    return kw


def _add_common(sp: argparse.ArgumentParser, sc: Any) -> None:
    """The common settings scenario ``sc`` takes (:attr:`Scenario.takes`)."""
    takes = set(sc.takes)
    if "params" in takes:
        add_params_option(sp)
    if "design" in takes:
        sp.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    if "plant" in takes:
        sp.add_argument(
            "--plant",
            choices=("linear", "thesis", "full"),
            help="plant: linear (as the thesis), thesis (A.12, nonlinear in yaw rate) or full "
            f"(fully nonlinear); this scenario: {', '.join(sc.plants)} (default: "
            f"{sc.default_plant})",
        )
    if "duration" in takes:
        sp.add_argument(
            "--duration",
            type=positive_arg,
            metavar="S",
            help=f"simulated time, s (default: {sc.duration:g})",
        )
    if "seed" in takes:
        sp.add_argument(
            "--seed",
            type=seed_arg,
            metavar="N",
            help="seed of the sensor noise, 0 <= N < 2**63 (default: drawn, "
            "printed and recorded, so that the run can be repeated)",
        )
    if "sensors" in takes:
        sp.add_argument(
            "--sensors",
            choices=("ideal", "thesis"),
            default=None,
            help="sensor model: ideal, or the chapter 2 noise levels (default: "
            f"{sc.default_sensors})",
        )
    if "friction" in takes:
        sp.add_argument(
            "--friction",
            type=nonnegative_arg,
            metavar="NM",
            help="kinematic (Coulomb) yaw friction at the contact, N m (default: "
            "the [friction] table of --params, else the scenario's)",
        )
    if "stiction_ratio" in takes:
        sp.add_argument(
            "--stiction-ratio",
            type=finite_arg,
            default=None,
            metavar="R",
            help="stiction / kinematic friction of --friction, >= 1 (default: 1.5, as 6.6 assumes)",
        )
    if "computation_delay" in takes:
        sp.add_argument(
            "--computation-delay",
            type=nonnegative_arg,
            default=None,
            metavar="S",
            help="time from each sample to the moment its command reaches the motors, "
            "0 to one sample period, s (default: 0; the previous command stays until then)",
        )
    if "controller" in takes:
        own = next((o for o in sc.options if o.name == "controller"), None)
        extra = f"; NAME: {own.help.partition(': ')[2]} (default: {own.default})" if own else ""
        if sc.loop == "python" and own:
            sp.add_argument(
                "--controller",
                metavar="NAME",
                help=f"{own.help} (default: {own.default})",
            )
        else:
            sp.add_argument(
                "--controller",
                metavar="c:DIR" + ("|NAME" if own else ""),
                help="c:DIR: ride the compiled C firmware in DIR (from 'unicyclist "
                "export firmware') instead of the scenario's Python controller" + extra,
            )


# ---------------------------------------------------------------- the settings


def _own_help(sc: Any) -> str:
    """What a scenario's own ``controller`` option says of its choices."""
    own = next((o for o in sc.options if o.name == "controller"), None)
    return own.help.partition(": ")[2] if own else "none"


def _scenario_options(args: argparse.Namespace, sc: Any) -> dict[str, Any]:
    """The scenario's own options given on the command line."""
    return {
        o.name: getattr(args, f"opt_{o.name}")
        for o in sc.options
        if getattr(args, f"opt_{o.name}", None) is not None
    }


def _robot_conditions(args: argparse.Namespace, params: Any) -> tuple[Any, Any]:
    """The one place that resolves the contact friction and the robot's motors.

    Friction: ``--friction`` (with ``--stiction-ratio``), else the ``[friction]`` table
    of ``--params``, else None (the scenario's own). Motors: the ``[motors]`` table of
    ``--params`` (the default scaled from the thesis robot's when it has none), else None
    (the scenario's own).
    """
    friction_nm = getattr(args, "friction", None)
    ratio = getattr(args, "stiction_ratio", None)
    path = getattr(args, "params", None)
    if ratio is not None and friction_nm is None:
        raise CommandLineError(
            "--stiction-ratio applies only with --friction (the scenario's own friction, "
            "if any, has its own ratio)"
        )
    friction = motors = None
    if friction_nm is not None:
        from unicyclist.sim.friction import YawFriction
        from unicyclist.sim.scenarios.bangbang import DEFAULT_STICTION_RATIO

        friction = YawFriction.from_ratio(
            friction_nm, DEFAULT_STICTION_RATIO if ratio is None else ratio
        )
    if path:
        from unicyclist.params import load_friction, load_motor_limits, motor_limits

        table = load_friction(path)  # an identified robot's [friction] levels
        if table is not None and friction is None:
            from unicyclist.sim.friction import YawFriction

            friction = YawFriction(**table)
        motors = motor_limits(params, load_motor_limits(path))
    return friction, motors


def _sensors(args: argparse.Namespace, params: Any) -> Any:
    """``--sensors`` as given (None when not given: the scenario's own)."""
    name = getattr(args, "sensors", None)
    if name is None:
        return None
    if name == "ideal":
        from unicyclist.sim.sensors import SensorConfig

        return SensorConfig()
    from unicyclist.sim.sensors import sensor_preset

    return sensor_preset(name, params)


def _from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Everything the run needs, checked, from the command line (no computation)."""
    from unicyclist.sim import scenarios

    if not args.scenario:
        raise CommandLineError(
            "name a scenario ('unicyclist simulate --help' lists them), or --rerun DIR"
        )
    sc = scenarios.get(args.scenario)
    kind = getattr(args, "plant", None) or sc.default_plant
    if kind not in sc.plants:
        raise CommandLineError(
            f"scenario {sc.name!r} runs on the plants {', '.join(sc.plants)}, not {kind!r}"
        )
    params = params_from(args)
    spec = spec_from(args)
    duration = getattr(args, "duration", None)
    _check_history_memory(sc, duration, spec.sample_period)
    friction, motors = _robot_conditions(args, params)
    options = _scenario_options(args, sc)
    if sc.check is not None:
        sc.check(sc.duration if duration is None else duration, options)
    controller = getattr(args, "controller", None)
    firmware = controller if controller and controller.startswith("c:") else None
    if controller and not firmware:
        if not any(o.name == "controller" for o in sc.options):
            raise CommandLineError(
                f"--controller {controller!r}: scenario {sc.name!r} has no choice of "
                "controller (use c:DIR for compiled firmware)"
            )
        options["controller"] = controller
    if firmware and sc.loop == "python":
        raise CommandLineError(
            f"--controller {controller!r}: scenario {sc.name!r} has no firmware to ride "
            "(its controllers: " + _own_help(sc) + ")"
        )
    if firmware:
        from unicyclist.export.compiled import load_controller

        load_controller(firmware)  # a firmware folder that loads, checked first
    inputs = [
        (f, getattr(args, a, None)) for f, a in (("--params", "params"), ("--design", "design"))
    ]
    return {
        "name": sc.name,
        "params": params,
        "spec": spec,
        "friction_given": getattr(args, "friction", None) is not None,
        "controller": firmware,
        "inputs": [*inputs, ("--controller", firmware[2:] if firmware else None)],
        "kw": {
            "plant": kind,
            "duration": duration,
            "seed": resolve_seed(getattr(args, "seed", None)),
            "friction": friction,
            "sensors": _sensors(args, params),
            "options": options,
            "motors": motors,
            "settings": _delay_settings(getattr(args, "computation_delay", None), spec),
        },
    }


def _delay_settings(delay: float | None, spec: Any) -> Any:
    """Loop settings carrying ``--computation-delay`` (None when it is not given: the
    scenario's own settings)."""
    if delay is None:
        return None
    from unicyclist.sim.loop import LoopSettings

    return LoopSettings(sample_period=spec.sample_period, computation_delay=delay)


def _check_history_memory(sc: Any, duration: float | None, sample_period: float) -> None:
    """Refuse a duration whose history would not fit in memory (before any design)."""
    from unicyclist.memory import check_history_memory

    T = sc.duration if duration is None else duration
    what = f"--duration {T:g} s" if duration is not None else f"{sc.name} ({T:g} s)"
    check_history_memory(round(T / sample_period) + 2, sc.history_columns, what=what)


def _from_recording(args: argparse.Namespace) -> dict[str, Any]:
    """The settings recorded in a result's data.nc (``--rerun``)."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.results import load_netcdf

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
        scenarios.get(name)
    except UnicyclistError as exc:
        raise CommandLineError(f"{path}: {exc}") from None
    return {
        "name": name,
        "params": params,
        "spec": spec,
        "kw": kw,
        "inputs": [("--rerun", str(path))],
    }


def _check_inputs_outside(out: Path, inputs: list[tuple[str, Any]]) -> None:
    """No input of the run lies inside the folder the run replaces."""
    for flag, value in inputs:
        if not value:
            continue
        src = Path(value).resolve()
        if src == out or out in src.parents:
            raise CommandLineError(
                f"--out {str(out)!r} holds the input {flag} {value!r}, which the result "
                "would replace; give another folder"
            )


# ---------------------------------------------------------------- the run


def run(args: argparse.Namespace) -> int:
    from unicyclist.sim import scenarios

    if args.list:
        if args.scenario or args.rerun:
            raise CommandLineError("--list takes no scenario and no --rerun")
        for name in scenarios.names():
            sc = scenarios.get(name)
            print(f"{name}  [{'/'.join(sc.plants)}]  {sc.summary}")
        return 0
    setup = _from_recording(args) if args.rerun else _from_args(args)
    sc = scenarios.get(setup["name"])
    target = f"sim-{sc.name}" if args.out is None else args.out  # '' is refused, not defaulted
    out = check_out_folder(target, kind=KIND, force=args.force)
    _check_inputs_outside(out, setup["inputs"])
    with output_lock(out):
        recover(out)
        check_out_folder(str(out), kind=KIND, force=args.force)
        return _simulate(sc, setup, out)


def _engine_runs(sc: Any, setup: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """The runs of an ``engine`` scenario (with the linear plant's beside, where it
    compares them) and its loop settings."""
    from unicyclist.sim import scenarios
    from unicyclist.sim.loop import simulate

    params, spec, kw = setup["params"], setup["spec"], setup["kw"]
    sim = scenarios.build(sc.name, params, spec, **kw)
    if setup.get("friction_given") and (
        sim.plant.index("psi_dot") < 0 or sim.plant.input_index("F") < 0
    ):
        raise CommandLineError(
            f"--friction does not apply to scenario {sc.name!r}: its plant ({sim.plant.kind}) "
            "has no yaw motion for the contact friction to act on"
        )
    controller = setup.get("controller")
    if controller:
        from unicyclist.export.compiled import with_c_controller

        sim = with_c_controller(sim, controller)
    kind = kw["plant"]
    runs = {kind: simulate(sim)}
    # the firmware rides the nonlinear plant only
    if not controller and kind != "linear" and sc.compare_linear and "linear" in sc.plants:
        runs = {"linear": scenarios.run(sc.name, params, spec, **{**kw, "plant": "linear"}), **runs}
    return runs, sim.settings


def _simulate(sc: Any, setup: dict[str, Any], out: Path) -> int:
    from unicyclist.sim import scenarios

    kw = setup["kw"]
    kind = kw["plant"] or sc.default_plant
    announce_compilation()
    duration = sc.duration if kw["duration"] is None else kw["duration"]
    line = sc.notice(duration) if sc.notice else None
    if line:
        print(line, file=sys.stderr)
    if sc.loop == "engine":
        runs, settings = _engine_runs(sc, setup)
        result = runs[kind]
    else:
        from unicyclist.sim.loop import LoopSettings

        result = scenarios.run(sc.name, setup["params"], setup["spec"], **kw)
        runs, settings = {kind: result}, LoopSettings.from_dict(result.metadata["settings"])
    if sc.figure is not None:
        fig = sc.figure(sc, runs)
    else:
        from unicyclist.report.scenario_figures import plot_scenario

        fig = plot_scenario(sc, runs)
    fields, failure = sc.verdict(result) if sc.verdict else ({}, None)
    names = [f"{sc.name}.png", "data.csv", "data.nc", "events.json"]
    outcome = result.metadata.get("outcome")
    if outcome is not None:
        names.append("outcome.json")
    with staged_folder(out, KIND) as stage:
        fig.savefig(stage / names[0], dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
        result.to_csv(stage / "data.csv")
        result.to_netcdf(stage / "data.nc")
        result.write_events(stage / "events.json")
        if outcome is not None:
            text = json.dumps(_json_ready(outcome), indent=1, allow_nan=False)
            (Path(stage) / "outcome.json").write_text(text, encoding="utf-8")
    stop = result.stop_event
    status = "completed" if stop is None else f"stopped: {stop.kind} at t = {stop.time:.3f} s"
    summary = {
        "scenario": sc.name,
        "plant": kind,
        "seed": kw["seed"],
        "status": status,
        "events": len(result.events),
        **fields,
        "files": [str(out / n) for n in names],
    }
    print(json.dumps(_json_ready(summary), indent=1, allow_nan=False), file=sys.stdout)
    if stop is not None:
        print(fall_message(stop, settings), file=sys.stderr)
        return 1
    if failure:
        print(failure, file=sys.stderr)
        return 1
    return 0


def _json_ready(obj: Any) -> Any:
    """Plain JSON values: numpy scalars as Python ones, a non-finite number as null."""
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # a numpy scalar
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def fall_message(stop: Any, settings: Any) -> str:
    """One line saying how a run ended early: ``FELL: roll past 45 deg at t = 0.300 s``."""
    if stop.kind == "fall_pitch":
        what = f"pitch past {math.degrees(settings.pitch_limit):g} deg"
    elif stop.kind == "fall_roll":
        what = f"roll past {math.degrees(settings.roll_limit):g} deg"
    else:
        return f"DIVERGED: the state became non-finite at t = {stop.time:.3f} s"
    return f"FELL: {what} at t = {stop.time:.3f} s"
