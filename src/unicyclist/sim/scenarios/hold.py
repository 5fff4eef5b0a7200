"""The scenarios ``station-keeping`` and ``stop-and-hold`` on the scenario track.

Their controller (:class:`unicyclist.controllers.station.StationKeeper`, an EKF and a
nonlinear MPC) runs in Python, so they declare ``loop="python"``: the registry runs them
through :func:`unicyclist.sim.scenarios.station.execute`, which steps the compiled plant
sample by sample (:mod:`unicyclist.sim.station`). This module only declares them (it
imports nothing heavy, so that ``unicyclist simulate --help`` stays fast); what they do is
described in :mod:`unicyclist.sim.scenarios.station`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    from unicyclist.sim.loop import Simulation
    from unicyclist.sim.results import SimulationResult

__all__ = ["STATION_TAKES"]

STATION_TAKES: tuple[str, ...] = (
    "params",
    "plant",
    "duration",
    "seed",
    "sensors",
    "friction",
    "stiction_ratio",
    "computation_delay",
    "controller",
)
"""The common settings the station scenarios take: no ``--design`` (no design enters
them); ``--controller`` chooses among their own station keepers (no firmware)."""

_PRESET = Option(
    "preset",
    str,
    "auto",
    "torque limits and friction: thesis (4 and 1 N m, 2 N m at the contact), robot (the "
    "--params robot's [motors] and [friction] tables, else scaled from the thesis robot), "
    "auto (robot with --params, else thesis)",
    choices=("auto", "thesis", "robot"),
)
_RADIUS = Option("radius", float, 0.5, "largest allowed drift of the contact point, m")


def _no_engine(ctx: ScenarioContext) -> Simulation:
    raise SimulationError("the station scenarios run sample by sample in Python; use run()")


def _execute(name: str) -> Any:
    def execute(ctx: ScenarioContext) -> SimulationResult:
        from unicyclist.sim.scenarios.station import execute

        return execute(name, ctx)

    return execute


def _figure(scenario: Scenario, runs: dict[str, SimulationResult]) -> Any:
    from unicyclist.sim.scenarios.station import result_figure

    return result_figure(scenario, runs)


def _verdict(result: SimulationResult) -> tuple[dict[str, Any], str | None]:
    from unicyclist.sim.scenarios.station import verdict

    return verdict(result)


def _check(name: str) -> Any:
    def check(duration: float, options: dict[str, Any]) -> None:
        from unicyclist.sim.scenarios.station import check_options

        check_options(name, duration, options)

    return check


def _notice(duration: float) -> str | None:
    from unicyclist.sim.scenarios.station import compile_notice

    return compile_notice(duration)


_COMMON: dict[str, Any] = {
    "plants": ("full",),
    "default_plant": "full",
    "group": "beyond",
    "compare_linear": False,
    "loop": "python",
    "takes": STATION_TAKES,
    "default_sensors": "thesis",
    "history_columns": 48,  # unicyclist.sim.station.HISTORY_COLUMNS (a test keeps them equal)
    "figure": _figure,
    "verdict": _verdict,
    "notice": _notice,
}
_PANELS = (("theta", "phi"), ("Omega", "psi_dot", "eta_dot"), ("Gamma_w", "Gamma_t"))

register(
    Scenario(
        "station-keeping",
        "Station keeping at rest (nonlinear MPC)",
        "hold the robot upright in one place at rest for 60 s (EKF + nonlinear MPC, full "
        "plant, noise, limits, stick-slip friction)",
        60.0,
        _no_engine,
        _PANELS,
        ground_path=True,
        execute=_execute("station-keeping"),
        check=_check("station-keeping"),
        options=(
            Option(
                "initial_deg",
                float,
                1.0,
                "bound of the seeded initial pitch and roll errors (each uniform), deg",
            ),
            _RADIUS,
            _PRESET,
            Option(
                "controller",
                str,
                "nmpc",
                "the station keeper: nmpc (EKF + nonlinear MPC), policy (the learned "
                "policy of fixed cost that ships for the robot), or policy:FILE (one made "
                "by design --auto)",
            ),
        ),
        **_COMMON,
    )
)
register(
    Scenario(
        "stop-and-hold",
        "Stop and hold from riding, then ride off (nonlinear MPC)",
        "ride at 1 rad/s, stop, hold the contact point, ride off again (EKF + nonlinear "
        "MPC, full plant); the hold takes what the phases leave of the duration",
        22.0,
        _no_engine,
        _PANELS,
        ground_path=True,
        execute=_execute("stop-and-hold"),
        check=_check("stop-and-hold"),
        options=(
            Option("speed", float, 1.0, "wheel speed before the stop and after the hold, rad/s"),
            Option("ride", float, 3.0, "time riding before the stop, s"),
            Option("decelerate", float, 3.0, "time to slow down to rest, s"),
            Option("accelerate", float, 3.0, "time to speed up again after the hold, s"),
            Option("ride_off", float, 3.0, "time riding at the end, s"),
            _RADIUS,
            _PRESET,
        ),
        **{**_COMMON, "takes": STATION_TAKES[:-1]},  # one station keeper: no --controller
    )
)
