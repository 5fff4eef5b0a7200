"""The campaign spec: a TOML file naming the scenario, controller, robot, design, sensors,
motors, the quantities varied over the runs and what counts as a successful ride.

:func:`load_campaign` reads and checks it (every error is one line naming the key, the
value and what was expected), :data:`EXAMPLE` is a commented example, and
:meth:`CampaignSpec.task_config` is the plain data a worker rebuilds the simulation from.
Each run's varied values come from ``numpy.random.default_rng([seed, run_id])`` alone
(:meth:`CampaignSpec.draw`), so any run can be recomputed on its own.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist.design.spec import DesignSpec, load_spec, thesis_spec
from unicyclist.errors import UnicyclistError
from unicyclist.params import FIELD_NAMES, Parameters, load, preset, preset_names
from unicyclist.sim.actuators import ACTUATOR_PRESETS, ActuatorConfig, actuator_preset
from unicyclist.sim.loop import LoopSettings
from unicyclist.sim.sensors import SENSOR_PRESETS, SensorConfig, sensor_preset

__all__ = [
    "EXAMPLE",
    "QUANTITIES",
    "CampaignError",
    "CampaignSpec",
    "Distribution",
    "Success",
    "load_campaign",
    "loads_campaign",
]


class CampaignError(UnicyclistError):
    """A campaign spec or output folder that cannot be used as given."""


QUANTITIES: dict[str, tuple[str, float | None, str]] = {
    "wheel_speed": ("rad/s", None, "commanded wheel speed (default: the lateral design speed)"),
    "friction": ("N m", 0.0, "kinematic Coulomb yaw friction at the contact"),
    "stiction_ratio": ("", 1.5, "stiction / kinematic friction (>= 1)"),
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
}
_SUCCESS_KEYS = {
    "heading_error": 0.1,
    "speed_error": 0.1,
    "speed_error_relative": 0.05,
    "settle_time": 3.0,
}
_TOP_KEYS = ("campaign", "vary", "success")
_DIST_KINDS = ("uniform", "values", "normal", "relative")

EXAMPLE = '''\
# unicyclist campaign spec: run it with  unicyclist campaign THIS.toml --out DIR
[campaign]
scenario = "ride"            # the scenario run (ride: both controllers on a nonlinear plant)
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
actuators = { preset = "thesis", limits = { Gamma_w = 2.0, Gamma_t = 2.0 } }
                             # ideal | thesis (motor lags) | { preset, limits, time_constants }
chunk = 250                  # runs per task, each committed atomically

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
'''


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
            "{ values = [...] }, { normal = [mean, sd] }" + (", { relative = sd }" if parameter else ""),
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

    def speed_tolerance(self, final_speed: Any) -> Any:
        return np.maximum(self.speed_error, self.speed_error_relative * np.abs(final_speed))

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in _SUCCESS_KEYS}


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

    def speeds(self) -> tuple[float, float]:
        """Lowest and highest wheel speeds any run commands."""
        lo, hi = self.vary["wheel_speed"].span(0.0) if "wheel_speed" in self.vary else (
            (self.nominal("wheel_speed"),) * 2
        )
        s_lo, s_hi = self.vary["speed_step"].span(0.0) if "speed_step" in self.vary else (0.0, 0.0)
        return min(lo, lo + s_lo), max(hi, hi + s_hi)

    def settings(self) -> LoopSettings:
        return LoopSettings(sample_period=self.design.sample_period,
                            settle_time=self.success.settle_time)  # fmt: skip

    def identity(self) -> dict[str, Any]:
        """Everything that determines the dataset (resolved robot and design included)."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "plant": self.plant,
            "runs": self.runs,
            "seed": self.seed,
            "duration": self.duration,
            "chunk": self.chunk,
            "params": self.params.to_dict(),
            "design": self.design.to_dict(),
            "sensors": self.sensors.to_dict(),
            "actuators": self.actuators.to_dict(),
            "vary": {k: self.vary[k].to_toml() for k in self.varied},
            "success": self.success.to_dict(),
        }

    @property
    def key(self) -> str:
        """Short hash of :meth:`identity` (names the Dask tasks)."""
        blob = json.dumps(self.identity(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def task_config(self) -> dict[str, Any]:
        """Plain data from which a worker rebuilds the simulation (no compiled objects)."""
        return {**self.identity(), "key": self.key, "speeds": list(self.speeds())}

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
        }
        vary = {k: self.vary[k].to_toml() for k in self.varied}
        return tomli_w.dumps({"campaign": camp, "vary": vary, "success": self.success.to_dict()})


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
        return SensorConfig(noise_std=dict(v.get("noise_std", {})),
                            resolution=dict(v.get("resolution", {})))  # fmt: skip
    raise _fail(source, f"campaign.sensors = {v!r}: expected a preset name or a table")


def _actuators(source: str, v: Any) -> ActuatorConfig:
    names = ["ideal", *ACTUATOR_PRESETS]
    if isinstance(v, str):
        if v not in names:
            raise _unknown(source, "campaign.actuators = ", v, names)
        return actuator_preset(v)
    if isinstance(v, dict):
        allowed = ["preset", "limits", "time_constants"]
        for k in v:
            if k not in allowed:
                raise _unknown(source, "campaign.actuators.", k, allowed)
        base = v.get("preset", "ideal")
        if base not in names:
            raise _unknown(source, "campaign.actuators.preset = ", str(base), names)
        b = actuator_preset(base)
        return ActuatorConfig(
            limits={**b.limits, **dict(v.get("limits", {}))},
            time_constants={**b.time_constants, **dict(v.get("time_constants", {}))},
        )
    raise _fail(source, f"campaign.actuators = {v!r}: expected a preset name or a table")


def loads_campaign(text: str, *, source: str = "<spec>", base: Path | None = None) -> CampaignSpec:
    """Parse and check a campaign spec (``base``: folder that relative files are in).

    Raises
    ------
    CampaignError
        One line naming the key, its value and what was expected.
    """
    from unicyclist.sim import riders, scenarios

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
    camp = data.get("campaign", {})
    for k in camp:
        if k not in _CAMPAIGN_KEYS:
            raise _unknown(source, "campaign.", k, list(_CAMPAIGN_KEYS))
    c = {**_CAMPAIGN_KEYS, **camp}
    known = scenarios.names()
    if c["scenario"] != "ride":
        hint = "" if c["scenario"] in known else " (no such scenario)"
        raise _fail(source, f"campaign.scenario = {c['scenario']!r}{hint}: campaigns run the "
                            "'ride' scenario")  # fmt: skip
    if isinstance(c["controller"], str) and c["controller"].startswith("c:"):
        c["controller"] = _firmware_folder(source, base, c["controller"])
    elif c["controller"] not in riders.RIDERS:
        try:
            riders.rider(str(c["controller"]))
        except UnicyclistError as exc:
            raise _fail(source, f"campaign.controller: {exc}") from None
    if c["plant"] not in ("full", "thesis"):
        raise _fail(source, f"campaign.plant = {c['plant']!r}: expected 'full' or 'thesis'")
    for k in ("runs", "seed", "chunk"):
        v = c[k]
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "seed" else 1):
            lim = ">= 0" if k == "seed" else ">= 1"
            raise _fail(source, f"campaign.{k} = {v!r}: expected an integer {lim}")
    success = data.get("success", {})
    for k in success:
        if k not in _SUCCESS_KEYS:
            raise _unknown(source, "success.", k, list(_SUCCESS_KEYS))
    s = {**_SUCCESS_KEYS, **success}
    for k, v in s.items():
        if not _finite(v) or v < 0:
            raise _fail(source, f"success.{k} = {v!r}: expected a number >= 0")
    d = c["duration"]
    if not _finite(d) or d <= s["settle_time"]:
        raise _fail(source, f"campaign.duration = {d!r} s: expected a number above "
                            f"success.settle_time = {s['settle_time']!r} s")  # fmt: skip
    try:
        dsrc = _resolve_file(source, base, c["design"], "design", ["thesis"])
        design = thesis_spec() if dsrc == "thesis" else load_spec(dsrc)
        if "params" not in camp and design.robust is not None:
            c["params"] = "design"
        if c["params"] == "design":
            if design.robust is None:
                raise _fail(source, f"campaign.params = 'design': campaign.design = "
                                    f"{c['design']!r} holds no robust design (no robot)")  # fmt: skip
            psrc, params = "design", design.robust.params
        else:
            psrc = _resolve_file(source, base, c["params"], "params", preset_names())
            params = preset(psrc) if psrc in preset_names() else load(psrc)
        sensors = _sensors(source, c["sensors"], params)
        actuators = _actuators(source, c["actuators"])
    except CampaignError:
        raise
    except UnicyclistError as exc:
        raise _fail(source, str(exc)) from None
    vary: dict[str, Distribution] = {}
    allowed = [*QUANTITIES, *(f"params.{f}" for f in FIELD_NAMES)]
    for k, table in data.get("vary", {}).items():
        if k not in allowed:
            raise _unknown(source, "vary.", k, [*list(QUANTITIES), "params.NAME"])
        vary[k] = _distribution(source, k, table, parameter=k.startswith("params."))
    if "stiction_ratio" in vary and vary["stiction_ratio"].span(0.0)[0] < 1.0:
        raise _fail(source, f"vary.stiction_ratio = {vary['stiction_ratio'].to_toml()}: "
                            "stiction ratios must be >= 1")  # fmt: skip
    if "friction" in vary and vary["friction"].kind != "normal" and vary["friction"].span(0)[0] < 0:
        raise _fail(source, f"vary.friction = {vary['friction'].to_toml()}: friction must be >= 0")
    spec = CampaignSpec(
        scenario=c["scenario"], controller=c["controller"], plant=c["plant"],
        params_source=psrc, design_source=dsrc, runs=c["runs"], seed=c["seed"],
        duration=float(d), sensors_source=c["sensors"], actuators_source=c["actuators"],
        chunk=c["chunk"], vary=vary, success=Success(**{k: float(v) for k, v in s.items()}),
        params=params, design=design, sensors=sensors, actuators=actuators,
    )  # fmt: skip
    if spec.controller == "bangbang" and "Gamma_t" in actuators.limits:
        from unicyclist.design.bangbang import BangBangSettings

        try:
            BangBangSettings(sample_period=design.sample_period).check_limit(
                actuators.limits["Gamma_t"]
            )
        except UnicyclistError as exc:
            raise _fail(source, f"campaign.actuators: {exc}") from None
    return spec


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec file (relative files are relative to it)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CampaignError(f"cannot read campaign spec {str(p)!r}: {exc}") from None
    return loads_campaign(text, source=str(p), base=p.resolve().parent)
