"""``unicyclist hil``: ride a scenario with the firmware in the loop, in lock step.

``--qemu DIR`` builds the Cortex-M4F project in DIR (``unicyclist export firmware
--target cortex-m4f --out DIR``) with make and runs it under ``qemu-system-arm``
(started and stopped by this command); ``--port DEVICE`` talks to a board over a serial
port (pyserial). The simulator is the plant: one sensor frame and one command frame
per sample. The result folder is that of ``simulate`` (``data.csv``, ``data.nc``,
``events.json``, a figure; ``unicyclist animate`` reads it) plus ``hil.json``, the frame
statistics of the host and of the firmware and its log.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from unicyclist.atomic import recover, staged_folder
from unicyclist.cli.checks import check_out_folder
from unicyclist.cli.common import add_params_option, params_from, spec_from
from unicyclist.errors import CommandLineError
from unicyclist.outlock import output_lock

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "hil",
        help="ride a scenario with the firmware in the loop (QEMU or a serial port)",
        description="Close the loop between the simulator (the plant) and the firmware "
        "(the controller) over the framed serial protocol, one sensor and one command "
        "frame per sample; write the result like 'simulate' plus hil.json (frame "
        "statistics).",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="a scenario on the full plant, e.g. ride")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--qemu",
        metavar="FIRMWARE_DIR",
        help="a --target cortex-m4f export: build it and run it under QEMU",
    )
    where.add_argument("--port", metavar="DEVICE", help="a serial port with the board")
    p.add_argument("--baud", type=int, default=921600, help="serial baud rate (default 921600)")
    add_params_option(p)
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument("--duration", type=float, help="s (default: the scenario's)")
    p.add_argument("--seed", type=int, default=1, help="seed of the sensor noise (default 1)")
    p.add_argument(
        "--sensors",
        choices=("ideal", "thesis"),
        default="ideal",
        help="sensor noise (default ideal)",
    )
    p.add_argument(
        "--deadline-ms",
        type=int,
        metavar="MS",
        help="set the firmware's deadline first (default: its own)",
    )
    p.add_argument(
        "--inject",
        action="append",
        default=[],
        metavar="K:FAULT",
        help="inject a fault at sample K (repeatable): corrupt, drop or future",
    )
    p.add_argument(
        "--timeout", type=float, default=2.0, help="s to wait for each command frame (default 2)"
    )
    p.add_argument("--out", metavar="DIR", help="result folder (default hil-SCENARIO)")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into --out even if it holds files this command did not write",
    )
    p.set_defaults(func=run)


def _faults(items: list[str]) -> dict[int, str]:
    from unicyclist.hil.loop import FAULTS

    out: dict[int, str] = {}
    for item in items:
        k, _, fault = item.partition(":")
        if not k.isdigit() or fault not in FAULTS:
            raise CommandLineError(
                f"--inject {item!r}: expected K:FAULT with K a sample index and FAULT one "
                f"of {', '.join(FAULTS)}"
            )
        out[int(k)] = fault
    return out


def _simulation(args: argparse.Namespace) -> Any:
    import math

    from unicyclist.sim import scenarios

    sc = scenarios.get(args.scenario)
    if "full" not in sc.plants:
        raise CommandLineError(
            f"scenario {sc.name!r} runs on {', '.join(sc.plants)}; the firmware rides the "
            "full plant"
        )
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise CommandLineError(f"--duration {args.duration:g}: expected a positive number of s")
    params, spec = params_from(args), spec_from(args)
    sensors = None
    if args.sensors != "ideal":
        from unicyclist.sim.sensors import sensor_preset

        sensors = sensor_preset(args.sensors, params)
    sim = scenarios.build(
        sc.name, params, spec, plant="full", duration=args.duration, seed=args.seed, sensors=sensors
    )
    from unicyclist.hil.loop import check_references

    check_references(sim)  # before the emulator or the board is started
    return sc, sim


def run(args: argparse.Namespace) -> int:
    inject = _faults(args.inject)
    if args.timeout <= 0 or args.timeout != args.timeout:
        raise CommandLineError(f"--timeout {args.timeout}: expected a positive number of s")
    if args.deadline_ms is not None and not 1 <= args.deadline_ms <= 60000:
        raise CommandLineError(f"--deadline-ms {args.deadline_ms}: expected 1 to 60000")
    if args.qemu:
        from unicyclist.export.cortex_m4 import read_project
        from unicyclist.hil.link import qemu_available

        read_project(args.qemu)
        why = qemu_available()
        if why is not None:
            raise CommandLineError(f"--qemu: {why}")
    out = check_out_folder(args.out or f"hil-{args.scenario}", kind="hil", force=args.force)
    with output_lock(out):
        recover(out)
        check_out_folder(str(out), kind="hil", force=args.force)
        sc, sim = _simulation(args)
        return _ride(args, sc, sim, out, inject)


def _open_link(args: argparse.Namespace) -> Any:
    if args.qemu:
        from unicyclist.export.cortex_m4 import build
        from unicyclist.hil.link import QemuLink

        return QemuLink(build(args.qemu, "mps2_an386"))
    from unicyclist.hil.link import SerialLink

    return SerialLink(args.port, args.baud)


def _ride(args: argparse.Namespace, sc: Any, sim: Any, out: Path, inject: dict[int, str]) -> int:
    from unicyclist.hil.link import Channel
    from unicyclist.hil.loop import ride

    with _open_link(args) as link:
        result, stats = ride(
            sim,
            Channel(link),
            inject=inject,
            deadline_ms=args.deadline_ms,
            reply_timeout=args.timeout,
        )
        stats["firmware_uart_log"] = link.log()
    stats["link"] = f"qemu:{args.qemu}" if args.qemu else f"serial:{args.port}"
    if args.qemu:
        from unicyclist.export.cortex_m4 import read_project

        exported = read_project(args.qemu).get("robot", {}).get("parameters")
        same = exported == json.loads(json.dumps(sim.metadata.get("parameters")))
        stats["firmware_robot"] = "same" if same else "differs"
        if not same:
            print(
                "unicyclist: note: the firmware was exported for other robot parameters "
                "than the plant of this ride",
                file=sys.stderr,
            )
    from unicyclist.report.scenario_figures import plot_scenario

    fig = plot_scenario(sc, {"full": result})
    names = [f"{sc.name}.png", "data.csv", "data.nc", "events.json", "hil.json"]
    with staged_folder(out, "hil") as stage:
        fig.savefig(stage / names[0], dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
        result.to_csv(stage / "data.csv")
        result.to_netcdf(stage / "data.nc")
        result.write_events(stage / "events.json")
        (stage / "hil.json").write_text(json.dumps(stats, indent=1) + "\n", encoding="utf-8")
    stop = result.stop_event
    status = "completed" if stop is None else f"stopped: {stop.kind} at t = {stop.time:.3f} s"
    host = stats["host"]
    print(
        json.dumps(
            {
                "scenario": sc.name,
                "link": stats["link"],
                "status": status,
                "events": len(result.events),
                "commands": host["commands"],
                "no_answer": host["no_answer"],
                "firmware": stats["firmware"],
                "files": [str(out / n) for n in names],
            },
            indent=1,
        ),
        file=sys.stdout,
    )
    code = 0
    line = anomalies(stats)
    if line:
        print(f"unicyclist: link anomalies: {line}", file=sys.stderr)
    if host["no_answer"]:
        print(
            f"unicyclist: the firmware did not answer sample {host['first_no_answer_sample']} "
            f"within {stats['reply_timeout_s']:g} s; the rest of the ride ran with zero "
            "torque",
            file=sys.stderr,
        )
        code = 1
    if stop is not None:
        from unicyclist.cli.simulate import fall_message

        print(fall_message(stop, sim.settings), file=sys.stderr)
        code = 1
    return code


def anomalies(stats: dict[str, Any]) -> str:
    """One line naming every nonzero anomaly counter of a ride (empty: none)."""
    fw = stats.get("firmware") or {}
    names = ("crc_errors", "malformed", "dropped", "future", "stale", "missed", "held", "cuts")
    parts = [
        f"firmware {k.replace('_', ' ')} {fw[k]}"
        for k in names
        if isinstance(fw.get(k), int) and fw[k]
    ]
    if "error" in fw:
        parts.append(f"no telemetry ({fw['error']})")
    link = stats.get("host_link") or {}
    for k in ("crc_errors", "malformed", "unexpected"):
        if link.get(k):
            parts.append(f"host {k.replace('_', ' ')} {link[k]}")
    if stats["host"]["no_answer"]:
        parts.append(f"host unanswered samples {stats['host']['no_answer']}")
    if stats.get("firmware_log"):
        parts.append("firmware log: " + " | ".join(stats["firmware_log"]))
    return "; ".join(parts)
