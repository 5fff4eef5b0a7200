"""The campaign spec: a TOML file naming the scenario, controller, robot, design, sensors,
motors, the quantities varied over the runs and what counts as a successful ride.

:func:`load_campaign` reads and checks it (every key, type and value; every error is one
line naming the key, the value and what was expected), :data:`EXAMPLE` is a commented
example, and :meth:`CampaignSpec.task_config` is the plain data a worker rebuilds the
spec from (:meth:`CampaignSpec.from_config`). Each run's varied values come from
``numpy.random.default_rng([seed, run_id])`` alone (:meth:`CampaignSpec.draw`), and
:meth:`CampaignSpec.run` is the one translation of a run id into the run's robot,
conditions, friction and seed (:class:`Run`) that the batch path, the rerun path and the
report all use.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist.design.bangbang import STICTION_RATIO
from unicyclist.design.spec import DesignSpec, load_spec, thesis_spec
from unicyclist.errors import UnicyclistError
from unicyclist.memory import format_bytes, memory_budget
from unicyclist.params import (
    FIELD_NAMES,
    MotorLimits,
    Parameters,
    load,
    load_motor_limits,
    preset,
    preset_names,
)
from unicyclist.sim.actuators import ACTUATOR_PRESETS, ActuatorConfig, actuator_preset
from unicyclist.sim.loop import LoopSettings, check_delay
from unicyclist.sim.sensors import SENSOR_PRESETS, SensorConfig, sensor_preset
from unicyclist.states import MEASURED_STATES

__all__ = [
    "EXAMPLE",
    "QUANTITIES",
    "CampaignError",
    "CampaignSpec",
    "Distribution",
    "Run",
    "Success",
    "load_campaign",
    "loads_campaign",
]


class CampaignError(UnicyclistError):
    """A campaign spec or output folder that cannot be used as given."""


QUANTITIES: dict[str, tuple[str, float | None, str]] = {
    "wheel_speed": ("rad/s", None, "commanded wheel speed (default: the lateral design speed)"),
    "friction": ("N m", 0.0, "kinematic Coulomb yaw friction at the contact"),
    "stiction_ratio": ("", STICTION_RATIO, "stiction / kinematic friction (>= 1)"),
    "roll0_deg": ("deg", 0.0, "initial roll"),
    "pitch0_deg": ("deg", 0.0, "initial pitch"),
    "heading_step": ("rad", 0.5, "heading command step"),
    "heading_time": ("s", 2.0, "time of the heading step"),
    "speed_step": ("rad/s", 0.0, "wheel-speed command step"),
    "speed_time": ("s", None, "time of the speed step (default: half the duration)"),
}
"""Quantities a ``ride`` campaign may vary: unit, value when not varied, meaning. Robot
parameters are varied as ``"params.NAME"``."""

_CAMPAIGN_KEYS = {
    "scenario": "ride",
    "controller": "robust",
    "plant": "full",
    "params": "thesis",
    "design": "thesis",
    "runs": 1000,
    "seed": 1,
    "duration": 20.0,
    "sensors": "thesis",
    "actuators": "thesis",
    "chunk": 250,
    "computation_delay": 0.0,
}
_SUCCESS_KEYS = {
    "heading_error": 0.1,
    "speed_error": 0.1,
    "speed_error_relative": 0.05,
    "settle_time": 3.0,
    "drift": 0.1,
}
SCENARIOS: dict[str, dict[str, Any]] = {
    "ride": {"controller": "robust", "duration": 20.0},
    "station-keeping": {
        "controller": "nmpc",
        "duration": 60.0,
        "vary": ("friction", "stiction_ratio", "roll0_deg", "pitch0_deg"),
    },
    "stop-and-hold": {
        "controller": "policy",
        "duration": 10.0,
        "vary": ("wheel_speed", "friction", "stiction_ratio", "roll0_deg", "pitch0_deg"),
    },
    "mission": {
        "controller": "policy",
        "duration": 10.0,
        "vary": (
            "wheel_speed",
            "heading_step",
            "friction",
            "stiction_ratio",
            "roll0_deg",
            "pitch0_deg",
        ),
    },
}
"""The scenarios a campaign runs, with their default controller and duration and (where
not every quantity applies) the quantities they may vary besides robot parameters. A
``mission``'s duration is the length of each of its two holds (its legs are 10 s each; the
stop takes what the supervisor needs), its controller the station policy of the mission
supervisor (:mod:`unicyclist.controllers.mission`), which rides with the robot's robust
design; a ``stop-and-hold`` is the end of a mission with the same supervisor: rolling at
the drawn wheel speed from the start, one 10 s leg, the stop, and a hold of ``duration``."""
MISSION_CONTROLLERS = ("policy",)
"""The station parts a ``mission`` or ``stop-and-hold`` campaign's supervisor holds with:
``policy`` (the one that ships for the robot) or ``policy:FILE``."""
SUPERVISED = ("mission", "stop-and-hold")
"""The campaign scenarios the mission supervisor rides (:mod:`unicyclist.studies.campaign.
missions`)."""
STATION_CONTROLLERS = ("nmpc", "policy")
"""The station-keeping controllers a campaign rides: ``nmpc``, the EKF and real-time
nonlinear MPC of :class:`unicyclist.controllers.station.StationKeeper`; ``policy``, the
learned station policy that ships for the robot
(:func:`unicyclist.controllers.policy.policy_for`), or ``policy:FILE``, a policy file
(relative to the spec) made by ``unicyclist design --auto``."""
_TOP_KEYS = ("campaign", "vary", "success")
_DIST_KINDS = ("uniform", "values", "normal", "relative")
MOTORS = ("Gamma_w", "Gamma_t")
"""The motor channels of ``actuators.limits``, ``time_constants`` and ``speed_limits``."""
MAX_SPEC_BYTES = 1 << 20
"""Largest campaign spec file read, bytes (a spec is a few lines)."""
MAX_CHUNKS = 100_000
"""Most chunks (result files) a campaign may have."""
_ROW_OVERHEAD = 8 * 15 + 64
"""Driver memory per run of the dataset read for the summary, bytes, besides 8 per
varied quantity: run id, seed, the row fields and the outcome string."""
_REFERENCE_COLUMNS = 8
"""Reference columns per sample a worker holds for each run of its chunk (at most)."""

EXAMPLE = """\
# unicyclist campaign spec: run it with  unicyclist campaign THIS.toml --out DIR
[campaign]
scenario = "ride"            # the scenario run: ride (a riding controller on a nonlinear
                             # plant), station-keeping (holds at rest) or mission (hold,
                             # ride, stop, hold with the mission supervisor)
controller = "robust"        # riding controller: robust, fixed, scheduled, bangbang, lqg, ...
plant = "full"               # full or thesis nonlinear plant
params = "thesis"            # a preset, a parameter TOML file relative to this spec, or
                             # "design": the robot of the design file (its default there)
design = "thesis"            # a design preset, or a design TOML file relative to this spec
                             # (one of `unicyclist design --auto --out`: the robust design)
runs = 2000                  # number of rides
seed = 1                     # each run's randomness comes from (seed, run_id) alone
duration = 20.0              # s per ride
sensors = "thesis"           # ideal | thesis | { noise_std = { phi = 0.003, ... } }
                             # (channels: Omega, theta_dot, theta, phi_dot, phi, psi_dot,
                             #  psi, eta_dot)
actuators = { preset = "thesis", limits = { Gamma_w = 2.0, Gamma_t = 2.0 } }
                             # ideal | thesis (motor lags) | { preset, limits, time_constants,
                             # speed_limits } by motor (Gamma_w, Gamma_t); a limit of inf is
                             # no limit; a motor without one takes the peak torque of the
                             # robot file's [motors] table, if it has one
chunk = 250                  # runs per task, each committed atomically
computation_delay = 0.001    # s from each sample to its command reaching the motors
                             # (0 to one sample period; the previous command stays until then)

[vary]                       # uniform = [lo, hi] | values = [...] | normal = [mean, sd]
wheel_speed = { uniform = [0.5, 20.0] }     # rad/s
friction = { uniform = [0.0, 10.0] }        # N m kinematic at the contact
stiction_ratio = { values = [1.5] }         # stiction / kinematic
roll0_deg = { uniform = [-5.0, 5.0] }       # deg
pitch0_deg = { uniform = [-5.0, 5.0] }      # deg
heading_step = { values = [0.5] }           # rad, at heading_time (default 2 s)
"params.m_t" = { relative = 0.05 }          # a robot parameter: normal, sd 5 % of nominal

[success]
heading_error = 0.1          # rad, mean |psi_c - psi| over the last settle_time
speed_error = 0.1            # rad/s, mean |Omega_c - Omega| over the last settle_time ...
speed_error_relative = 0.05  # ... or this fraction of the commanded speed, whichever is larger
settle_time = 3.0            # s
# drift = 0.1                # m, scenarios "station-keeping" and "mission": the contact
#                            # point's largest distance from where a hold began
"""


def _fail(source: str, message: str) -> CampaignError:
    return CampaignError(f"{source}: {message}")


def _unknown(source: str, where: str, key: str, allowed: list[str]) -> CampaignError:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return _fail(source, f"unknown key {where}{key!r}{hint}; expected one of {', '.join(allowed)}")


def _finite(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


@dataclass(frozen=True)
class Distribution:
    """How one quantity is drawn per run."""

    kind: str
    """``uniform`` [lo, hi], ``values`` (one of, equally likely), ``normal`` [mean, sd],
    ``relative`` (normal about the nominal value, sd a fraction of it)."""
    args: tuple[float, ...]

    def draw(self, rng: np.random.Generator, nominal: float) -> float:
        a = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "values":
            return float(a[int(rng.integers(len(a)))])
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        return float(nominal * (1.0 + a[0] * rng.standard_normal()))

    def span(self, nominal: float) -> tuple[float, float]:
        """Range covering the draws (normal: mean +- 4 sd)."""
        a = self.args
        if self.kind == "uniform":
            return a[0], a[1]
        if self.kind == "values":
            return min(a), max(a)
        if self.kind == "normal":
            return a[0] - 4 * a[1], a[0] + 4 * a[1]
        return nominal * (1 - 4 * a[0]), nominal * (1 + 4 * a[0])

    def to_toml(self) -> dict[str, Any]:
        if self.kind == "relative":
            return {"relative": self.args[0]}
        return {self.kind: list(self.args)}


def _distribution(source: str, name: str, table: Any, *, parameter: bool) -> Distribution:
    where = f"vary.{name}"
    if not isinstance(table, dict) or len(table) != 1:
        raise _fail(
            source,
            f"{where} = {table!r}: expected one of {{ uniform = [lo, hi] }}, "
            "{ values = [...] }, { normal = [mean, sd] }"
            + (", { relative = sd }" if parameter else ""),
        )
    kind, v = next(iter(table.items()))
    kinds = list(_DIST_KINDS) if parameter else list(_DIST_KINDS[:3])
    if kind not in kinds:
        raise _unknown(source, f"{where}.", kind, kinds)
    if kind == "relative":
        if not _finite(v) or v < 0:
            raise _fail(source, f"{where}.relative = {v!r}: expected a spread >= 0 (a fraction)")
        return Distribution(kind, (float(v),))
    if not isinstance(v, list) or not all(_finite(x) for x in v):
        raise _fail(source, f"{where}.{kind} = {v!r}: expected a list of finite numbers")
    if kind == "values":
        if not v:
            raise _fail(source, f"{where}.values is empty: expected at least one value")
        return Distribution(kind, tuple(float(x) for x in v))
    if len(v) != 2:
        raise _fail(source, f"{where}.{kind} = {v!r}: expected two numbers")
    if kind == "uniform" and v[0] > v[1]:
        raise _fail(source, f"{where}.uniform = {v!r}: lo {v[0]!r} > hi {v[1]!r}")
    if kind == "normal" and v[1] < 0:
        raise _fail(source, f"{where}.normal = {v!r}: standard deviation {v[1]!r} is negative")
    return Distribution(kind, (float(v[0]), float(v[1])))


@dataclass(frozen=True)
class Success:
    """What counts as a successful ride (besides not falling)."""

    heading_error: float = 0.1
    """Largest mean |psi_c - psi| over the last settle_time, rad."""
    speed_error: float = 0.1
    """Largest mean |Omega_c - Omega| over the last settle_time, rad/s ..."""
    speed_error_relative: float = 0.05
    """... or this fraction of the commanded final speed, whichever is larger."""
    settle_time: float = 3.0
    """s."""
    drift: float = 0.1
    """Station keeping: largest distance of the contact point from where the hold
    began, m."""

    def speed_tolerance(self, final_speed: Any) -> Any:
        return np.maximum(self.speed_error, self.speed_error_relative * np.abs(final_speed))

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in _SUCCESS_KEYS}


@dataclass(frozen=True)
class Run:
    """One campaign run, translated from its id by :meth:`CampaignSpec.run` alone."""

    run_id: int
    values: dict[str, float]
    """The varied quantities' drawn values (as recorded in the dataset)."""
    seed: int
    """Sensor-noise seed."""
    robot: Parameters | None
    """The simulated robot; None when the drawn parameters describe no physical robot."""
    conditions: Any
    """:class:`unicyclist.sim.scenarios.ride.RideConditions`; None when the draws make
    no ride (an initial tilt past 90 degrees, say)."""
    kinematic: float
    """Kinematic yaw friction ridden, N m (the draw, at least 0)."""
    stiction: float
    """Breakaway yaw friction ridden, N m (kinematic times a ratio of at least 1)."""
    problem: str = ""
    """Why the run is not ridden (empty for a valid run)."""

    @property
    def valid(self) -> bool:
        return self.robot is not None and self.conditions is not None

    def friction(self) -> Any:
        """The run's :class:`unicyclist.sim.friction.YawFriction`."""
        from unicyclist.sim.friction import YawFriction

        return YawFriction(kinematic=self.kinematic, stiction=self.stiction)


@dataclass(frozen=True)
class CampaignSpec:
    """A checked campaign spec with its robot and design resolved."""

    scenario: str
    controller: str
    plant: str
    params_source: str
    design_source: str
    runs: int
    seed: int
    duration: float
    sensors_source: Any
    actuators_source: Any
    chunk: int
    vary: dict[str, Distribution]
    success: Success
    params: Parameters = field(repr=False)
    design: DesignSpec = field(repr=False)
    sensors: SensorConfig = field(repr=False)
    actuators: ActuatorConfig = field(repr=False)
    firmware: str | None = None
    """SHA-256 of the firmware folder's files when the controller is ``c:DIR``, of the
    station policy file when it is ``policy`` or ``policy:FILE``."""
    computation_delay: float = 0.0
    """Seconds from each sample to the moment its command reaches the motors."""

    @property
    def chunks(self) -> int:
        return -(-self.runs // self.chunk)

    def chunk_range(self, c: int) -> tuple[int, int]:
        return c * self.chunk, min(self.runs, (c + 1) * self.chunk)

    @property
    def varied(self) -> list[str]:
        """Varied quantities in draw order (sorted by name)."""
        return sorted(self.vary)

    def nominal(self, name: str) -> float:
        """The value of a quantity when it is not varied."""
        if name.startswith("params."):
            return float(getattr(self.params, name[7:]))
        if name == "wheel_speed":
            return float(self.design.lateral.wheel_speed)
        if name == "speed_time":
            return 0.5 * self.duration
        d = QUANTITIES[name][1]
        assert d is not None
        return d

    def draw(self, run_id: int) -> tuple[dict[str, float], int]:
        """The varied values of run ``run_id`` and its sensor-noise seed, from
        ``(seed, run_id)`` alone."""
        rng = np.random.default_rng([self.seed, run_id])
        values = {k: self.vary[k].draw(rng, self.nominal(k)) for k in self.varied}
        return values, int(rng.integers(0, 2**31 - 1))

    def value(self, values: dict[str, float], name: str) -> float:
        """``name`` in a run: its drawn value, or the nominal one when not varied."""
        return values[name] if name in values else self.nominal(name)

    def run(self, run_id: int) -> Run:
        """Run ``run_id``: its draws, robot, ride conditions, friction and noise seed.

        The one place a run id becomes a run: the batch path, the rerun and the report
        all call it, so that they ride the same run."""
        from unicyclist.sim.scenarios.ride import RideConditions

        values, seed = self.draw(run_id)
        v = lambda name: self.value(values, name)  # noqa: E731
        problem = ""
        try:
            conditions = RideConditions(
                wheel_speed=v("wheel_speed"),
                roll0_deg=v("roll0_deg"),
                pitch0_deg=v("pitch0_deg"),
                heading_step=v("heading_step"),
                heading_time=v("heading_time"),
                speed_step=v("speed_step"),
                speed_time=v("speed_time"),
            )
        except UnicyclistError as exc:
            conditions, problem = None, f"the drawn conditions make no ride ({exc})"
        robot = self._robot(values)
        if robot is None:
            problem = f"the drawn robot is not physical ({values})"
        kinematic = max(v("friction"), 0.0)
        ratio = max(v("stiction_ratio"), 1.0)
        return Run(
            run_id=int(run_id),
            values=values,
            seed=seed,
            robot=robot,
            conditions=conditions,
            kinematic=kinematic,
            stiction=kinematic * ratio,
            problem=problem,
        )

    def _robot(self, values: dict[str, float]) -> Parameters | None:
        changes = {k[7:]: v for k, v in values.items() if k.startswith("params.")}
        if not changes:
            return self.params
        try:
            return self.params.replace(**changes)
        except UnicyclistError:
            return None

    @property
    def varies_robot(self) -> bool:
        return any(k.startswith("params.") for k in self.vary)

    def speeds(self) -> tuple[float, float]:
        """Lowest and highest wheel speeds any run commands."""
        lo, hi = (
            self.vary["wheel_speed"].span(0.0)
            if "wheel_speed" in self.vary
            else ((self.nominal("wheel_speed"),) * 2)
        )
        s_lo, s_hi = self.vary["speed_step"].span(0.0) if "speed_step" in self.vary else (0.0, 0.0)
        return min(lo, lo + s_lo), max(hi, hi + s_hi)

    def settings(self) -> LoopSettings:
        return LoopSettings(
            sample_period=self.design.sample_period,
            settle_time=self.success.settle_time,
            computation_delay=self.computation_delay,
        )

    def identity(self) -> dict[str, Any]:
        """Everything that determines the dataset: the spec with its robot, design and
        sensors resolved, the firmware's bytes (their hash) and the package version."""
        from unicyclist import __version__

        return {
            "version": __version__,
            "firmware": self.firmware,
            "scenario": self.scenario,
            "controller": self.controller,
            "plant": self.plant,
            "runs": self.runs,
            "seed": self.seed,
            "duration": self.duration,
            "chunk": self.chunk,
            # recorded where it matters, so that a campaign begun before these keys
            # existed keeps its identity (and resumes)
            **({"computation_delay": self.computation_delay} if self.computation_delay else {}),
            "params": self.params.to_dict(),
            "design": self.design.to_dict(),
            "sensors": self.sensors.to_dict(),
            "actuators": self.actuators.to_dict(),
            "vary": {k: self.vary[k].to_toml() for k in self.varied},
            "success": {
                k: v for k, v in self.success.to_dict().items() if judged(self.scenario, k)
            },
        }

    @property
    def key(self) -> str:
        """Short hash of :meth:`identity` (names the Dask tasks)."""
        blob = json.dumps(self.identity(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def task_config(self) -> dict[str, Any]:
        """Plain data from which a worker rebuilds the spec (:meth:`from_config`)."""
        return {**self.identity(), "key": self.key, "speeds": list(self.speeds())}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> CampaignSpec:
        """The spec a :meth:`task_config` describes (on a worker: no files read)."""
        import tomli_w

        from unicyclist.design.spec import loads_spec

        vary = {}
        for k, t in config["vary"].items():
            kind, v = next(iter(t.items()))
            vary[k] = Distribution(kind, tuple(v) if isinstance(v, list) else (v,))
        return cls(
            scenario=config["scenario"],
            controller=config["controller"],
            plant=config["plant"],
            params_source="",
            design_source="",
            runs=config["runs"],
            seed=config["seed"],
            duration=config["duration"],
            sensors_source=None,
            actuators_source=None,
            chunk=config["chunk"],
            vary=vary,
            success=Success(**config["success"]),
            params=Parameters.from_dict(dict(config["params"]), source="campaign parameters"),
            design=loads_spec(tomli_w.dumps(config["design"]), source="campaign design"),
            sensors=SensorConfig.from_dict(config["sensors"]),
            actuators=ActuatorConfig.from_dict(config["actuators"]),
            firmware=config.get("firmware"),
            computation_delay=float(config.get("computation_delay", 0.0)),
        )

    def to_toml(self) -> str:
        """The spec as run (robot and design files as absolute paths)."""
        import tomli_w

        camp = {
            "scenario": self.scenario,
            "controller": self.controller,
            "plant": self.plant,
            "params": self.params_source,
            "design": self.design_source,
            "runs": self.runs,
            "seed": self.seed,
            "duration": self.duration,
            "sensors": self.sensors_source,
            "actuators": self.actuators_source,
            "chunk": self.chunk,
            "computation_delay": self.computation_delay,
        }
        vary = {k: self.vary[k].to_toml() for k in self.varied}
        success = {k: v for k, v in self.success.to_dict().items() if judged(self.scenario, k)}
        return tomli_w.dumps({"campaign": camp, "vary": vary, "success": success})


def _resolve_file(source: str, base: Path, value: Any, what: str, presets: list[str]) -> str:
    if not isinstance(value, str) or not value:
        raise _fail(source, f"campaign.{what} = {value!r}: expected a preset name or a file path")
    if value in presets:
        return value
    p = Path(value)
    if not p.is_absolute():
        p = base / p
    if not p.is_file():
        raise _fail(
            source,
            f"campaign.{what} = {value!r}: neither a preset ({', '.join(presets)}) nor a file "
            f"({str(p)!r} does not exist)",
        )
    return str(p.resolve())


def _firmware_folder(source: str, base: Path, value: str) -> str:
    """``c:DIR`` (relative to the spec) -> ``c:/absolute/DIR``, checked to hold a firmware
    export (what ``unicyclist export firmware --out DIR`` writes)."""
    p = Path(value[2:])
    if not p.is_absolute():
        p = base / p
    if not value[2:] or not (p / "manifest.json").is_file():
        raise _fail(
            source,
            f"campaign.controller = {value!r}: {str(p)!r} is not a firmware folder (no "
            "manifest.json; make one with 'unicyclist export firmware --out DIR')",
        )
    return "c:" + str(p.resolve())


def _policy_file(source: str, base: Path, value: str) -> str:
    """``policy:FILE`` (relative to the spec) -> ``policy:/absolute/FILE``, checked to
    exist."""
    p = Path(value[len("policy:") :])
    if not p.is_absolute():
        p = base / p
    if not value[len("policy:") :] or not p.is_file():
        raise _fail(
            source,
            f"campaign.controller = {value!r}: {str(p)!r} is not a file (make a station "
            "policy with 'unicyclist design --auto --params ROBOT --out FILE')",
        )
    return "policy:" + str(p.resolve())


def policy_digest(source: str, controller: str, params: Parameters) -> str | None:
    """SHA-256 of the bytes of the station policy a ``policy`` or ``policy:FILE``
    controller rides (None for another), after checking it loads and was made for the
    robot ``params`` (one-line :class:`CampaignError` otherwise)."""
    if controller != "policy" and not controller.startswith("policy:"):
        return None
    from unicyclist.controllers.policy import policy_for, shipped_path

    path = Path(controller[len("policy:") :]) if ":" in controller else shipped_path(params)
    try:
        policy_for(params, path)
    except UnicyclistError as exc:
        raise _fail(source, f"campaign.controller = {controller!r}: {exc}") from None
    assert path is not None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def firmware_digest(controller: str) -> str | None:
    """SHA-256 over the names and bytes of the files of a ``c:DIR`` firmware folder
    (None for a Python controller): a re-exported firmware is another campaign."""
    if not controller.startswith("c:"):
        return None
    folder = Path(controller[2:])
    h = hashlib.sha256()
    try:
        for p in sorted(folder.iterdir()):
            if p.name.startswith(".") or not p.is_file():
                continue
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    except OSError as exc:
        raise CampaignError(f"cannot read the firmware folder {str(folder)!r}: {exc}") from None
    return h.hexdigest()


def _channels(
    source: str, where: str, v: Any, names: tuple[str, ...], *, limit: bool
) -> dict[str, float]:
    """A table of channel -> number (``limit``: > 0, ``inf`` for none; else finite >= 0)."""
    if not isinstance(v, dict):
        example = f"{{ {names[min(4, len(names) - 1)]} = {2.0 if limit else 0.003} }}"
        raise _fail(source, f"{where} = {v!r}: expected a table by channel, e.g. {example}")
    out: dict[str, float] = {}
    for k, x in v.items():
        if k not in names:
            raise _unknown(source, f"{where}.", k, list(names))
        bad = isinstance(x, bool) or not isinstance(x, int | float) or math.isnan(x)
        if bad or (limit and not x > 0) or (not limit and not (math.isfinite(x) and x >= 0)):
            want = "a number > 0 (inf: no limit)" if limit else "a finite number >= 0"
            raise _fail(source, f"{where}.{k} = {x!r}: expected {want}")
        out[k] = float(x)
    return out


def _sensors(source: str, v: Any, params: Parameters) -> SensorConfig:
    names = ["ideal", *SENSOR_PRESETS]
    if isinstance(v, str):
        if v not in names:
            raise _unknown(source, "campaign.sensors = ", v, names)
        return sensor_preset(v, params)
    if isinstance(v, dict):
        allowed = ["noise_std", "resolution"]
        for k in v:
            if k not in allowed:
                raise _unknown(source, "campaign.sensors.", k, allowed)
        tables = {
            k: _channels(
                source, f"campaign.sensors.{k}", v.get(k, {}), MEASURED_STATES, limit=False
            )
            for k in allowed
        }
        return SensorConfig(**tables)
    raise _fail(source, f"campaign.sensors = {v!r}: expected a preset name or a table")


def _actuators(source: str, v: Any, motors: MotorLimits | None) -> ActuatorConfig:
    """The motors of the spec; a motor the spec gives no torque limit takes the peak
    torque of the robot's ``[motors]`` table (``motors``), as ``design --auto`` does."""
    names = ["ideal", *ACTUATOR_PRESETS]
    if isinstance(v, str):
        v = {"preset": v}
    if not isinstance(v, dict):
        raise _fail(source, f"campaign.actuators = {v!r}: expected a preset name or a table")
    allowed = ["preset", "limits", "time_constants", "speed_limits"]
    for k in v:
        if k not in allowed:
            raise _unknown(source, "campaign.actuators.", k, allowed)
    base = v.get("preset", "ideal")
    if base not in names:
        raise _unknown(source, "campaign.actuators.preset = ", str(base), names)
    b = actuator_preset(base)
    given = {
        k: _channels(
            source, f"campaign.actuators.{k}", v.get(k, {}), MOTORS, limit=k != "time_constants"
        )
        for k in allowed[1:]
    }
    limits = {**b.limits, **given["limits"]}
    if motors is not None:
        peaks = {"Gamma_w": motors.wheel_peak, "Gamma_t": motors.turntable_peak}
        limits = {**peaks, **limits}
    return ActuatorConfig(
        limits={k: x for k, x in limits.items() if math.isfinite(x)},
        time_constants={**b.time_constants, **given["time_constants"]},
        speed_limits=given["speed_limits"],
    )


def _success(source: str, data: dict[str, Any]) -> Success:
    table = data.get("success", {})
    for k in table:
        if k not in _SUCCESS_KEYS:
            raise _unknown(source, "success.", k, list(_SUCCESS_KEYS))
    s = {**_SUCCESS_KEYS, **table}
    for k, v in s.items():
        if not _finite(v) or v < 0:
            raise _fail(source, f"success.{k} = {v!r}: expected a finite number >= 0")
    if not s["drift"] > 0:
        raise _fail(source, f"success.drift = {s['drift']!r} m: expected a distance > 0")
    if not s["settle_time"] > 0:
        raise _fail(
            source,
            f"success.settle_time = {s['settle_time']!r} s: expected a time > 0 "
            "(the window the tracking errors are averaged over)",
        )
    return Success(**{k: float(v) for k, v in s.items()})


def judged(scenario: str, key: str) -> bool:
    """Whether scenario ``scenario`` judges its runs by the success key ``key``: a ride by
    its tracking, a hold by its drift, a mission by its heading after each change and the
    drift of its holds."""
    if scenario == "mission":
        return key in ("heading_error", "drift")
    if scenario == "stop-and-hold":
        return key == "drift"
    return (scenario == "ride") != (key in ("drift",))


_JUDGES = {
    "ride": "heading and speed tracking",
    "station-keeping": "the contact point's drift",
    "mission": "the heading after each change and the drift of each hold",
    "stop-and-hold": "the drift of the hold after the stop",
}


def _success_applies(source: str, data: dict[str, Any], scenario: str) -> None:
    """A success key that the scenario does not judge is refused by name."""
    for k in data.get("success", {}):
        if not judged(scenario, k):
            by = _JUDGES[scenario]
            raise _fail(
                source, f"success.{k} does not apply to scenario {scenario!r} (it judges {by})"
            )


def _campaign_table(source: str, base: Path, data: dict[str, Any]) -> dict[str, Any]:
    """``[campaign]`` with defaults, its scalar keys checked."""
    from unicyclist.sim import riders, scenarios

    camp = data.get("campaign", {})
    for k in camp:
        if k not in _CAMPAIGN_KEYS:
            raise _unknown(source, "campaign.", k, list(_CAMPAIGN_KEYS))
    name = camp.get("scenario", "ride")
    if not isinstance(name, str) or name not in SCENARIOS:
        hint = "" if isinstance(name, str) and name in scenarios.names() else " (no such scenario)"
        raise _fail(
            source,
            f"campaign.scenario = {name!r}{hint}: campaigns run "
            f"{', '.join(repr(k) for k in list(SCENARIOS)[:-1])} and {list(SCENARIOS)[-1]!r}",
        )
    c = {**_CAMPAIGN_KEYS, **SCENARIOS[name], **camp, "_params_given": "params" in camp}
    c.pop("vary", None)
    if not isinstance(c["controller"], str):
        raise _fail(source, f"campaign.controller = {c['controller']!r}: expected a name")
    if name != "ride":
        allowed = MISSION_CONTROLLERS if name in SUPERVISED else STATION_CONTROLLERS
        if c["controller"].startswith("policy:"):
            c["controller"] = _policy_file(source, base, c["controller"])
        elif c["controller"] not in allowed:
            raise _fail(
                source,
                f"campaign.controller = {c['controller']!r}: scenario {name!r} rides "
                f"{', '.join(allowed)} or policy:FILE "
                f"({SCENARIOS[name]['controller']} is the default)",
            )
        if c["plant"] != "full":
            raise _fail(
                source, f"campaign.plant = {c['plant']!r}: scenario {name!r} runs the full plant"
            )
    elif c["controller"].startswith("c:"):
        c["controller"] = _firmware_folder(source, base, c["controller"])
    elif c["controller"] not in riders.RIDERS:
        try:
            riders.rider(c["controller"])
        except UnicyclistError as exc:
            raise _fail(source, f"campaign.controller: {exc}") from None
    if c["plant"] not in ("full", "thesis"):
        raise _fail(source, f"campaign.plant = {c['plant']!r}: expected 'full' or 'thesis'")
    for k in ("runs", "seed", "chunk"):
        v = c[k]
        top = 2**63 - 1 if k == "seed" else 10**15
        if (
            isinstance(v, bool)
            or not isinstance(v, int)
            or not (0 if k == "seed" else 1) <= v <= top
        ):
            lim = ">= 0 (at most 2**63 - 1)" if k == "seed" else ">= 1 (at most 10**15)"
            raise _fail(source, f"campaign.{k} = {v!r}: expected an integer {lim}")
    return c


def _robot_and_design(source: str, base: Path, c: dict[str, Any]) -> tuple[Any, ...]:
    """(design source, design, params source, params, the robot's [motors] or None)."""
    dsrc = _resolve_file(source, base, c["design"], "design", ["thesis"])
    design = thesis_spec() if dsrc == "thesis" else load_spec(dsrc)
    if not c["_params_given"] and design.robust is not None:
        c["params"] = "design"
    if c["params"] == "design":
        if design.robust is None:
            raise _fail(
                source,
                f"campaign.params = 'design': campaign.design = "
                f"{c['design']!r} holds no robust design (no robot)",
            )
        return dsrc, design, "design", design.robust.params, design.robust.motors
    psrc = _resolve_file(source, base, c["params"], "params", preset_names())
    if psrc in preset_names():
        return dsrc, design, psrc, preset(psrc), None
    return dsrc, design, psrc, load(psrc), load_motor_limits(psrc)


def _vary(source: str, data: dict[str, Any], scenario: str = "ride") -> dict[str, Distribution]:
    vary: dict[str, Distribution] = {}
    allowed = [*QUANTITIES, *(f"params.{f}" for f in FIELD_NAMES)]
    applies = SCENARIOS[scenario].get("vary", tuple(QUANTITIES))
    for k, table in data.get("vary", {}).items():
        if k not in allowed:
            raise _unknown(source, "vary.", k, [*list(QUANTITIES), "params.NAME"])
        if k in QUANTITIES and k not in applies:
            raise _fail(
                source,
                f"vary.{k} does not apply to scenario {scenario!r}; it varies "
                f"{', '.join(applies)} and params.NAME",
            )
        vary[k] = _distribution(source, k, table, parameter=k.startswith("params."))
    if "stiction_ratio" in vary and vary["stiction_ratio"].span(0.0)[0] < 1.0:
        raise _fail(
            source,
            f"vary.stiction_ratio = {vary['stiction_ratio'].to_toml()}: "
            "stiction ratios must be >= 1",
        )
    for k in ("roll0_deg", "pitch0_deg"):
        d = vary.get(k)
        if d is not None and d.kind != "normal" and max(abs(x) for x in d.span(0.0)) >= 90.0:
            raise _fail(source, f"vary.{k} = {d.to_toml()}: initial tilts must lie within ±90 deg")
    if "friction" in vary and vary["friction"].kind != "normal" and vary["friction"].span(0)[0] < 0:
        raise _fail(source, f"vary.friction = {vary['friction'].to_toml()}: friction must be >= 0")
    return vary


def check_sizes(spec: CampaignSpec, source: str = "campaign", workers: int = 1) -> None:
    """Refuse, before any memory is touched, a campaign whose dataset (read whole for the
    summary) or whose chunks (each worker holds one) do not fit the memory rule of
    :mod:`unicyclist.memory`, or that would make more than :data:`MAX_CHUNKS` files."""
    budget = memory_budget()
    rule = "half the physical memory, or $UNICYCLIST_MEMORY_LIMIT"
    need = spec.runs * (_ROW_OVERHEAD + 8 * len(spec.vary))
    if need > budget:
        raise _fail(
            source,
            f"campaign.runs = {spec.runs}: the dataset needs "
            f"{format_bytes(need)} of memory for its summary, more than the "
            f"{format_bytes(budget)} allowed ({rule}); run fewer",
        )
    if spec.chunks > MAX_CHUNKS:
        raise _fail(
            source,
            f"campaign.runs / campaign.chunk = {spec.runs} / {spec.chunk}: "
            f"{spec.chunks} chunks (one file each), more than {MAX_CHUNKS}; "
            "raise campaign.chunk",
        )
    steps = spec.duration / spec.design.sample_period + 2
    if spec.scenario != "ride":
        # a hold or a mission keeps its whole history (one run at a time per worker)
        from unicyclist.sim.station import HISTORY_COLUMNS

        columns = HISTORY_COLUMNS
        if spec.scenario in SUPERVISED:
            from unicyclist.sim.plants import make_plant
            from unicyclist.studies.campaign.missions import run_length, supervisor

            steps = run_length(spec) / spec.design.sample_period + 2
            bound = supervisor(spec).bind(make_plant("full", spec.params, 0.0))
            columns += 2 * bound.initial_state.size  # its states, recorded and in the result
        history = steps * columns * 8 * max(1, workers)
        if history > budget:
            raise _fail(
                source,
                f"campaign.duration = {spec.duration:g} s: each hold keeps "
                f"{format_bytes(history / max(1, workers))} of history, more than the "
                f"{format_bytes(budget)} allowed over {max(1, workers)} worker(s) ({rule}); "
                "hold for less",
            )
        return
    per_chunk = min(spec.chunk, spec.runs) * steps * _REFERENCE_COLUMNS * 8
    if per_chunk * max(1, workers) > budget:
        raise _fail(
            source,
            f"campaign.chunk = {spec.chunk} rides of {spec.duration:g} s: each "
            f"worker needs {format_bytes(per_chunk)} for its chunk's commands, "
            f"more than the {format_bytes(budget)} allowed over "
            f"{max(1, workers)} worker(s) ({rule}); lower campaign.chunk or "
            "campaign.duration",
        )


def loads_campaign(text: str, *, source: str = "<spec>", base: Path | None = None) -> CampaignSpec:
    """Parse and check a campaign spec (``base``: folder that relative files are in).

    Raises
    ------
    CampaignError
        One line naming the key, its value and what was expected.
    """
    base = base or Path.cwd()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _fail(source, f"not a valid TOML file ({exc})") from None
    for k in data:
        if k not in _TOP_KEYS:
            raise _unknown(source, "", k, list(_TOP_KEYS))
    for k in _TOP_KEYS:
        if not isinstance(data.get(k, {}), dict):
            raise _fail(source, f"[{k}] must be a table")
    c = _campaign_table(source, base, data)
    success = _success(source, data)
    _success_applies(source, data, c["scenario"])
    d = c["duration"]
    if c["scenario"] != "ride":
        if not _finite(d) or d <= 0:
            raise _fail(source, f"campaign.duration = {d!r} s: expected a finite number above 0")
    elif not _finite(d) or d <= success.settle_time:
        raise _fail(
            source,
            f"campaign.duration = {d!r} s: expected a finite number above "
            f"success.settle_time = {success.settle_time!r} s",
        )
    try:
        dsrc, design, psrc, params, motors = _robot_and_design(source, base, c)
        sensors = _sensors(source, c["sensors"], params)
        actuators = _actuators(source, c["actuators"], motors)
    except CampaignError:
        raise
    except UnicyclistError as exc:
        raise _fail(source, str(exc)) from None
    if success.settle_time < design.sample_period:
        raise _fail(
            source,
            f"success.settle_time = {success.settle_time!r} s: expected at least "
            f"one sample period ({design.sample_period:g} s)",
        )
    try:
        delay = check_delay(c["computation_delay"], design.sample_period, "computation_delay")
    except UnicyclistError as exc:
        raise _fail(source, f"campaign.{exc}") from None
    spec = CampaignSpec(
        scenario=c["scenario"],
        controller=c["controller"],
        plant=c["plant"],
        params_source=psrc,
        design_source=dsrc,
        runs=c["runs"],
        seed=c["seed"],
        duration=float(d),
        sensors_source=c["sensors"],
        actuators_source=c["actuators"],
        chunk=c["chunk"],
        vary=_vary(source, data, c["scenario"]),
        success=success,
        params=params,
        design=design,
        sensors=sensors,
        actuators=actuators,
        firmware=firmware_digest(c["controller"]) or policy_digest(source, c["controller"], params),
        computation_delay=delay,
    )
    if spec.controller == "bangbang" and "Gamma_t" in actuators.limits:
        from unicyclist.design.bangbang import BangBangSettings

        try:
            BangBangSettings(sample_period=design.sample_period).check_limit(
                actuators.limits["Gamma_t"]
            )
        except UnicyclistError as exc:
            raise _fail(source, f"campaign.actuators: {exc}") from None
    check_sizes(spec, source)
    return spec


def read_spec_text(path: str | Path) -> str:
    """The text of a spec file: a regular file of at most :data:`MAX_SPEC_BYTES`, read
    without blocking (a FIFO or a device is refused, not waited on)."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise CampaignError(f"cannot read campaign spec {str(p)!r}: {exc.strerror}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise CampaignError(
                f"campaign spec {str(p)!r} is not a regular file (a pipe, "
                "device or folder); give a spec file"
            )
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_SPEC_BYTES + 1)
    except OSError as exc:
        raise CampaignError(f"cannot read campaign spec {str(p)!r}: {exc.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > MAX_SPEC_BYTES:
        raise CampaignError(
            f"campaign spec {str(p)!r} is larger than "
            f"{format_bytes(MAX_SPEC_BYTES)}: not a campaign spec"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise CampaignError(f"campaign spec {str(p)!r} is not UTF-8 text") from None


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec file (relative files are relative to it)."""
    p = Path(path)
    return loads_campaign(read_spec_text(p), source=str(p), base=p.resolve().parent)
