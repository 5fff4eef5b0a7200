"""The scenario registry: what a scenario is, how one is built, run and run again.

A :class:`Scenario` builds a :class:`unicyclist.sim.loop.Simulation` for a robot, a
design spec and a plant kind (``linear`` as the thesis simulated, ``thesis`` for the
A.12 model nonlinear in yaw rate, ``full`` for the fully nonlinear model), and says which
quantities its figure shows. Each family of scenarios is a module of this package that
calls :func:`register` when imported; :mod:`unicyclist.sim.scenarios` imports every family
explicitly. A scenario declares how its loop runs (:attr:`Scenario.loop`: the compiled
engine, or sample by sample in Python for a controller that runs in Python, such as the
station-keeping MPC), which of the common settings it takes (:data:`COMMON_SETTINGS`) and
its own options (:class:`Option`); ``unicyclist simulate SCENARIO`` builds its parser
from these declarations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim import PLANT_KINDS

# The registry is imported to list scenarios and their options (``unicyclist simulate
# --help``): what builds and runs them is imported when a scenario is built.
if TYPE_CHECKING:
    from unicyclist.design.lateral import LateralDesign
    from unicyclist.design.longitudinal import LongitudinalDesign
    from unicyclist.design.spec import DesignSpec
    from unicyclist.params import MotorLimits
    from unicyclist.sim.actuators import ActuatorConfig
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings, Simulation
    from unicyclist.sim.results import SimulationResult
    from unicyclist.sim.sensors import SensorConfig

__all__ = [
    "COMMON_SETTINGS",
    "LOOPS",
    "PLANT_KINDS",
    "SCENARIOS",
    "Option",
    "Scenario",
    "ScenarioContext",
    "get",
    "names",
    "recorded_arguments",
    "register",
    "rerun",
    "run",
]

DEG = math.pi / 180.0

COMMON_SETTINGS: tuple[str, ...] = (
    "params",
    "design",
    "plant",
    "duration",
    "seed",
    "sensors",
    "friction",
    "stiction_ratio",
    "controller",
    "computation_delay",
)
"""The settings every scenario may take (``--params``, ``--design``, ...); a scenario
lists in :attr:`Scenario.takes` those it does."""

LOOPS: tuple[str, ...] = ("engine", "python")
"""How a scenario's loop runs: ``engine``, :attr:`Scenario.build` gives a
:class:`~unicyclist.sim.loop.Simulation` that the compiled engine runs; ``python``,
:attr:`Scenario.execute` steps the plant sample by sample from Python
(:mod:`unicyclist.sim.station`), for controllers that cannot run compiled."""


@dataclass(frozen=True)
class Option:
    """A scenario-specific setting, offered on the command line as ``--NAME``."""

    name: str
    """Python identifier; the command line spells it with dashes."""
    type: type
    default: Any
    help: str
    """What it sets, with its unit after a comma (``"hold interval, s"``)."""
    choices: tuple[str, ...] = ()
    """The values a text option accepts (empty: any)."""

    @property
    def flag(self) -> str:
        """The command-line spelling, ``--hold-interval``."""
        return "--" + self.name.replace("_", "-")


@dataclass
class ScenarioContext:
    """What a scenario's builder receives."""

    params: Parameters
    spec: DesignSpec
    plant: str
    duration: float
    seed: int | None = None
    friction: YawFriction | None = None
    """None: the scenario's own friction (usually none)."""
    sensors: SensorConfig | None = None
    actuators: ActuatorConfig | None = None
    settings: LoopSettings | None = None
    options: dict[str, Any] = field(default_factory=dict)
    motors: MotorLimits | None = None
    """The robot's own motors (a parameter file's ``[motors]`` table, or the default
    scaled from the thesis robot's), where the robot came from a file; None: the
    scenario's own. Only scenarios that model motor limits from the robot read it."""
    computation_delay: float = 0.0
    """Seconds from each sample to the moment its command reaches the motors (0 to one
    sample period; :attr:`unicyclist.sim.loop.LoopSettings.computation_delay`)."""

    def option(self, name: str, default: Any = None) -> Any:
        """A scenario option's value.

        Parameters
        ----------
        name : str
            The option's name.
        default : object, optional
            Returned when the option is not set.

        Returns
        -------
        object
        """
        return self.options.get(name, default)

    @property
    def sample_period(self) -> float:
        return self.settings.sample_period if self.settings else self.spec.sample_period

    def loop_settings(self) -> LoopSettings:
        from unicyclist.sim.loop import LoopSettings

        st = self.settings or LoopSettings(sample_period=self.spec.sample_period)
        return with_delay(st, self.computation_delay)

    def longitudinal(self) -> LongitudinalDesign:
        from unicyclist.design.longitudinal import design_longitudinal

        return design_longitudinal(self.params, self.spec.longitudinal)

    def lateral(self) -> LateralDesign:
        from unicyclist.design.lateral import design_lateral

        return design_lateral(self.params, self.spec.lateral)


@dataclass(frozen=True)
class Scenario:
    """A named, reproducible simulation."""

    name: str
    title: str
    """Figure title (the thesis figure it reproduces, where it does)."""
    summary: str
    """One line for ``unicyclist simulate --list``."""
    duration: float
    build: Callable[[ScenarioContext], Simulation] = field(repr=False)
    panels: tuple[tuple[str, ...], ...]
    """Quantities per figure panel: state names, ``<state>_hat`` estimates, input names
    (applied torques) and ``<input>_cmd`` (commands)."""
    plants: tuple[str, ...] = PLANT_KINDS
    default_plant: str = "linear"
    group: str = "thesis"
    """``thesis`` (a thesis figure), ``beyond`` or ``friction``."""
    ground_path: bool = False
    options: tuple[Option, ...] = ()
    compare_linear: bool = True
    """Whether figures on a nonlinear plant show the linear plant's response beside."""
    loop: str = "engine"
    """One of :data:`LOOPS`."""
    execute: Callable[[ScenarioContext], SimulationResult] | None = field(default=None, repr=False)
    """For ``loop="python"``: runs the scenario and returns its result, its metadata
    recording what :func:`recorded_arguments` needs to run it again."""
    takes: tuple[str, ...] = COMMON_SETTINGS
    """The :data:`COMMON_SETTINGS` this scenario takes; any other is refused by name."""
    default_sensors: str = "ideal"
    """The sensor model when none is given (``ideal`` or a preset name), for ``--help``."""
    history_columns: int = 10
    """Floats kept per sample instant (the memory check before a long run)."""
    figure: Callable[[Scenario, dict[str, SimulationResult]], Any] | None = field(
        default=None, repr=False
    )
    """Draws the result figure (default
    :func:`unicyclist.report.scenario_figures.plot_scenario`)."""
    verdict: Callable[[SimulationResult], tuple[dict[str, Any], str | None]] | None = field(
        default=None, repr=False
    )
    """A run's measures for the printed summary and, when it failed without falling, one
    line saying how (``FAILED: ...``)."""
    notice: Callable[[float], str | None] | None = field(default=None, repr=False)
    """A line said before a run of the given duration (s), e.g. that a model compiles."""
    check: Callable[[float, dict[str, Any]], None] | None = field(default=None, repr=False)
    """Checks the duration (s) and the options given, before any work (raises
    :class:`SimulationError`)."""

    def __post_init__(self) -> None:
        if self.loop not in LOOPS:
            raise SimulationError(
                f"scenario {self.name!r}: loop {self.loop!r} is not one of {LOOPS}"
            )
        if self.loop == "python" and self.execute is None:
            raise SimulationError(f"scenario {self.name!r} runs in Python but has no execute")
        unknown = set(self.takes) - set(COMMON_SETTINGS)
        if unknown:
            raise SimulationError(
                f"scenario {self.name!r} takes unknown settings {sorted(unknown)}"
            )


SCENARIOS: dict[str, Scenario] = {}
"""Every registered scenario by name, in registration order."""


def register(scenario: Scenario) -> Scenario:
    """Add a scenario to the registry (an existing name is an error).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its name must be new).

    Returns
    -------
    Scenario
        The same scenario.
    """
    if scenario.name in SCENARIOS:
        raise SimulationError(f"scenario {scenario.name!r} is already registered")
    SCENARIOS[scenario.name] = scenario
    return scenario


def names() -> list[str]:
    """The registered scenarios' names."""
    return list(SCENARIOS)


def get(name: str) -> Scenario:
    """The scenario ``name``; a :class:`SimulationError` naming the closest one if none.

    Parameters
    ----------
    name : str
        Scenario name, e.g. ``"fig-4.8.2.5"``.

    Returns
    -------
    Scenario
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(name, list(SCENARIOS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SimulationError(
            f"unknown scenario {name!r}{hint}; 'unicyclist simulate --list' lists them"
        ) from None


def run(
    name: str,
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str | None = None,
    duration: float | None = None,
    seed: int | None = None,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    options: dict[str, Any] | None = None,
    motors: MotorLimits | None = None,
) -> SimulationResult:
    """Build and run a scenario in its loop; the result's metadata records everything used.

    Parameters
    ----------
    name : str
        Scenario name.
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    plant : str, optional
        Plant kind (default the scenario's).
    duration : float, optional
        Simulated time, s (default the scenario's).
    seed : int, optional
        Seed of the sensor noise.
    friction : YawFriction, optional
        Coulomb yaw friction (default the scenario's).
    sensors : SensorConfig, optional
        Sensor model (default the scenario's).
    actuators : ActuatorConfig, optional
        Motor limits and lags.
    settings : LoopSettings, optional
        Loop settings (their ``computation_delay`` applies to every scenario, also to one
        that makes its own settings).
    options : dict, optional
        Scenario-specific options by name.
    motors : MotorLimits, optional
        The robot's own motors (:attr:`ScenarioContext.motors`).

    Returns
    -------
    SimulationResult
    """
    sc, ctx = _context(
        name,
        params,
        spec,
        dict(
            plant=plant,
            duration=duration,
            seed=seed,
            friction=friction,
            sensors=sensors,
            actuators=actuators,
            settings=settings,
            options=options,
            motors=motors,
        ),
    )
    if sc.execute is not None and sc.loop == "python":
        result = sc.execute(ctx)
        result.metadata.update(_recorded(sc, ctx))
        return result
    from unicyclist.sim.loop import simulate

    return simulate(_built(sc, ctx))


def rerun(metadata: dict[str, Any]) -> SimulationResult:
    """Run again the scenario recorded in a result's metadata (e.g. read back from a
    NetCDF file with :func:`unicyclist.sim.results.load_netcdf`).

    Parameters
    ----------
    metadata : dict
        ``SimulationResult.metadata`` of a scenario run.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        When the metadata lacks an entry needed to rerun, or holds invalid values.
    """
    name, params, spec, kw = recorded_arguments(metadata)
    return run(name, params, spec, **kw)


def recorded_arguments(
    metadata: dict[str, Any],
) -> tuple[str, Parameters, DesignSpec, dict[str, Any]]:
    """The arguments of :func:`run` that repeat a recorded run.

    Each configuration is rebuilt by its own ``from_dict`` from what its ``to_dict``
    recorded.

    Parameters
    ----------
    metadata : dict
        ``SimulationResult.metadata`` of a scenario run.

    Returns
    -------
    tuple
        ``(name, params, spec, keywords)``.

    Raises
    ------
    SimulationError
        When the metadata lacks an entry or holds invalid values.
    """
    from unicyclist.design.spec import DesignSpec
    from unicyclist.sim.actuators import ActuatorConfig
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings
    from unicyclist.sim.sensors import SensorConfig

    try:
        sc = metadata["scenario"]
        params = Parameters.from_dict(dict(metadata["parameters"]), source="recorded run")
        spec = DesignSpec.from_dict(metadata["design_spec"])
        kw = {
            "plant": sc.get("plant", metadata["plant"]["kind"]),
            "duration": metadata["duration"],
            "seed": metadata["seed"],
            "friction": YawFriction.from_dict(metadata["friction"]),
            "sensors": SensorConfig.from_dict(metadata["sensors"]),
            "actuators": ActuatorConfig.from_dict(metadata["actuators"]),
            "settings": LoopSettings.from_dict(metadata["settings"]),
            "options": sc.get("options", {}),
        }
        return sc["name"], params, spec, kw
    except KeyError as exc:
        raise SimulationError(f"the recorded run lacks {exc.args[0]!r}; cannot rerun it") from None
    except TypeError as exc:
        raise SimulationError(f"the recorded run holds invalid settings ({exc})") from None


def build(
    name: str,
    params: Parameters,
    spec: DesignSpec,
    *,
    plant: str | None = None,
    duration: float | None = None,
    seed: int | None = None,
    friction: YawFriction | None = None,
    sensors: SensorConfig | None = None,
    actuators: ActuatorConfig | None = None,
    settings: LoopSettings | None = None,
    options: dict[str, Any] | None = None,
    motors: MotorLimits | None = None,
) -> Simulation:
    """The :class:`Simulation` of an ``engine`` scenario, not yet run.

    Raises
    ------
    SimulationError
        On an unknown scenario or plant, or a scenario whose loop runs in Python (it has
        no compiled simulation: :func:`run` runs it).
    """
    sc, ctx = _context(
        name,
        params,
        spec,
        dict(
            plant=plant,
            duration=duration,
            seed=seed,
            friction=friction,
            sensors=sensors,
            actuators=actuators,
            settings=settings,
            options=options,
            motors=motors,
        ),
    )
    if sc.loop != "engine":
        raise SimulationError(
            f"scenario {name!r} runs sample by sample in Python (its controller cannot run "
            "in the compiled engine); run it with run()"
        )
    return _built(sc, ctx)


def _context(
    name: str, params: Parameters, spec: DesignSpec, kw: dict[str, Any]
) -> tuple[Scenario, ScenarioContext]:
    """The scenario and the context its builder receives (options with their defaults)."""
    sc = get(name)
    kind = kw["plant"] or sc.default_plant
    if kind not in sc.plants:
        raise SimulationError(
            f"scenario {name!r} runs on the plants {', '.join(sc.plants)}, not {kind!r}"
        )
    opts = {o.name: o.default for o in sc.options}
    opts.update(kw["options"] or {})
    duration = kw["duration"]
    delay = kw["settings"].computation_delay if kw["settings"] is not None else 0.0
    ctx = ScenarioContext(
        params=params,
        spec=spec,
        plant=kind,
        duration=float(duration if duration is not None else sc.duration),
        seed=kw["seed"],
        friction=kw["friction"],
        sensors=kw["sensors"],
        actuators=kw["actuators"],
        settings=kw["settings"],
        options=opts,
        motors=kw["motors"],
        computation_delay=delay,
    )
    return sc, ctx


def _recorded(sc: Scenario, ctx: ScenarioContext) -> dict[str, Any]:
    """What every result records of its scenario, robot and design."""
    return {
        "scenario": {
            "name": sc.name,
            "title": sc.title,
            "plant": ctx.plant,
            "options": ctx.options,
        },
        "parameters": ctx.params.to_dict(),
        "design_spec": ctx.spec.to_dict(),
    }


def with_delay(settings: LoopSettings, delay: float) -> LoopSettings:
    """``settings`` with the computation delay ``delay`` (checked against its sample
    period: :class:`SimulationError` naming both)."""
    if settings.computation_delay == delay:
        return settings
    from dataclasses import replace

    return replace(settings, computation_delay=delay)


def _built(sc: Scenario, ctx: ScenarioContext) -> Simulation:
    sim = sc.build(ctx)
    if sim.settings.computation_delay != ctx.computation_delay:
        # a builder that makes its own loop settings: the delay asked for still applies
        sim = sim.with_(settings=with_delay(sim.settings, ctx.computation_delay))
    sim.metadata.update(_recorded(sc, ctx))
    return sim
