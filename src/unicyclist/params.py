"""Physical parameters of a unicycle robot: wheel, frame and turntable.

A :class:`Parameters` value holds every quantity of the thesis's appendix 3, in SI
units. It comes from a named preset (:func:`preset`) or from a TOML file
(:func:`load`); nothing in the library supplies a physical value on its own.

The three bodies and their principal axes (thesis, appendix 1):

- wheel ``W``: axis 1 along the direction of travel, 2 the spin axis, 3 vertical;
- frame ``F``: pivots on the wheel axle; its centre of mass is ``r_f`` above the axle;
- turntable ``T``: spins about the frame's vertical axis 3; its centre of mass is
  ``l_t`` above the axle.

The TOML form has one key per quantity, named as the fields below, either at the top
level or inside a ``[parameters]`` table. Beside ``[parameters]`` a file may carry a
``[friction]`` table with the Coulomb yaw friction levels ``kinematic`` and ``stiction``
(N m at the contact; :func:`load_friction` reads it), as identified robots have.
"""

from __future__ import annotations

import difflib
import math
import os
import stat
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from unicyclist.errors import ParameterError, ParameterTypeError, UnicyclistError

__all__ = [
    "MotorLimits",
    "Parameters",
    "default_motor_limits",
    "dumps",
    "friction_table",
    "load",
    "load_friction",
    "load_motor_limits",
    "loads",
    "loads_motor_limits",
    "motor_limits",
    "motor_preset",
    "motor_table",
    "preset",
    "preset_names",
    "read_input_text",
    "read_input_toml",
    "save",
]


@dataclass(frozen=True)
class Parameters:
    """Rigid-body and drive parameters of a turntable unicycle (SI units)."""

    m_w: float
    """Wheel mass, kg."""
    r_w: float
    """Wheel radius, m."""
    I1_W: float
    """Wheel moment of inertia about its axis 1 (forward, a diameter), kg m^2."""
    I2_W: float
    """Wheel moment of inertia about its spin axis 2, kg m^2."""
    I3_W: float
    """Wheel moment of inertia about its axis 3 (vertical, a diameter), kg m^2."""
    m_f: float
    """Frame mass, kg."""
    r_f: float
    """Height of the frame's centre of mass above the wheel axle, m."""
    I1_F: float
    """Frame moment of inertia about axis 1 (roll) through its centre of mass, kg m^2."""
    I2_F: float
    """Frame moment of inertia about axis 2 (pitch) through its centre of mass, kg m^2."""
    I3_F: float
    """Frame moment of inertia about axis 3 (yaw) through its centre of mass, kg m^2."""
    m_t: float
    """Turntable mass, kg."""
    l_t: float
    """Height of the turntable's centre of mass above the wheel axle, m."""
    I1_T: float
    """Turntable moment of inertia about axis 1 through its centre of mass, kg m^2."""
    I2_T: float
    """Turntable moment of inertia about axis 2 through its centre of mass, kg m^2."""
    I3_T: float
    """Turntable moment of inertia about its spin axis 3, kg m^2."""
    f_psi: float
    """Viscous yaw friction coefficient at the wheel contact, N m s/rad (>= 0)."""
    n_w: float
    """Wheel gear ratio (wheel torque = n_w x motor torque)."""
    n_t: float
    """Turntable gear ratio (turntable torque = n_t x motor torque)."""
    g: float
    """Gravitational acceleration, m/s^2."""

    def __post_init__(self) -> None:
        _validate(self)
        for k in FIELD_NAMES:  # plain floats: numpy scalars would leak into TOML and JSON
            object.__setattr__(self, k, float(getattr(self, k)))

    # convenience aggregates used by several models
    @property
    def total_mass(self) -> float:
        """Total mass of wheel, frame and turntable, kg."""
        return self.m_w + self.m_f + self.m_t

    @property
    def yaw_inertia_wheel_frame(self) -> float:
        """Yaw inertia of wheel and frame, I3_W + I3_F (the I3 of thesis 6.5), kg m^2."""
        return self.I3_W + self.I3_F

    def replace(self, **changes: float) -> Parameters:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - set(FIELD_NAMES)
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(f"unknown parameter {name!r}{_suggest(name)}")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{name: value}`` dictionary."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "parameters") -> Parameters:
        """Build from a mapping with exactly one entry per field; errors name the key."""
        if not isinstance(data, dict):
            raise ParameterError(
                f"{source}: expected a table of parameters, got {type(data).__name__}"
            )
        unknown = [k for k in data if k not in FIELD_NAMES]
        if unknown:
            k = unknown[0]
            if isinstance(data[k], dict):  # a misspelt table name
                close = difflib.get_close_matches(k, _TABLES, n=1, cutoff=0.5)
                hint = f" (did you mean [{close[0]}]?)" if close else ""
                raise ParameterError(
                    f"{source}: unknown table [{k}]{hint}; a parameter file holds "
                    "[parameters] (or the parameters at the top level), [friction], [motors]"
                )
            raise ParameterError(f"{source}: unknown parameter {k!r}{_suggest(k)}")
        missing = [k for k in FIELD_NAMES if k not in data]
        if missing:
            raise ParameterError(
                f"{source}: missing parameter{'s' if len(missing) > 1 else ''} "
                + ", ".join(repr(m) for m in missing)
            )
        values: dict[str, float] = {}
        for k in FIELD_NAMES:
            v = data[k]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ParameterError(
                    f"{source}: parameter {k!r} = {v!r} is not a number ({_DOC[k]})"
                )
            try:
                values[k] = float(v)
            except OverflowError:
                raise ParameterError(
                    f"{source}: parameter {k!r} = {str(v)[:12]}... ({len(str(v))} digits) is "
                    f"too large for a floating-point number ({_DOC[k]})"
                ) from None
        try:
            return cls(**values)
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None


FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Parameters))
_DOC: dict[str, str] = {
    "m_w": "wheel mass, kg",
    "r_w": "wheel radius, m",
    "I1_W": "wheel inertia about axis 1, kg m^2",
    "I2_W": "wheel inertia about its spin axis, kg m^2",
    "I3_W": "wheel inertia about axis 3, kg m^2",
    "m_f": "frame mass, kg",
    "r_f": "frame centre of mass above the axle, m",
    "I1_F": "frame inertia about axis 1, kg m^2",
    "I2_F": "frame inertia about axis 2, kg m^2",
    "I3_F": "frame inertia about axis 3, kg m^2",
    "m_t": "turntable mass, kg",
    "l_t": "turntable centre of mass above the axle, m",
    "I1_T": "turntable inertia about axis 1, kg m^2",
    "I2_T": "turntable inertia about axis 2, kg m^2",
    "I3_T": "turntable inertia about its spin axis, kg m^2",
    "f_psi": "viscous yaw friction, N m s/rad",
    "n_w": "wheel gear ratio",
    "n_t": "turntable gear ratio",
    "g": "gravitational acceleration, m/s^2",
}
_POSITIVE = (
    "m_w",
    "r_w",
    "I1_W",
    "I2_W",
    "I3_W",
    "m_f",
    "r_f",
    "I1_F",
    "I2_F",
    "I3_F",
    "m_t",
    "l_t",
    "I1_T",
    "I2_T",
    "I3_T",
    "n_w",
    "n_t",
    "g",
)
_NON_NEGATIVE = ("f_psi",)
_BODIES = {"wheel": "W", "frame": "F", "turntable": "T"}
_TABLES = ("parameters", "friction", "motors")


def _show(v: object) -> str:
    """A value for a message: a number as Python prints a float (never numpy's repr)."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        try:
            return repr(float(v))
        except OverflowError:
            return f"{str(v)[:12]}... ({len(str(v))} digits)"
    return repr(v)


def _suggest(name: str) -> str:
    close = difflib.get_close_matches(name, FIELD_NAMES, n=1, cutoff=0.5)
    if not close:
        close = [n for n in FIELD_NAMES if n.lower() == name.lower()]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _validate(p: Parameters) -> None:
    for k in FIELD_NAMES:
        v = getattr(p, k)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ParameterTypeError(f"parameter {k!r} = {v!r} is not a number ({_DOC[k]})")
        if not math.isfinite(v):
            raise ParameterError(
                f"parameter {k!r} = {_show(v)} must be a finite number ({_DOC[k]})"
            )
    for k in _POSITIVE:
        v = getattr(p, k)
        if v <= 0:
            raise ParameterError(f"parameter {k!r} = {_show(v)} must be positive ({_DOC[k]})")
    for k in _NON_NEGATIVE:
        v = getattr(p, k)
        if v < 0:
            raise ParameterError(
                f"parameter {k!r} = {_show(v)} must be zero or positive ({_DOC[k]})"
            )
    for body, s in _BODIES.items():
        i1, i2, i3 = (getattr(p, f"I{j}_{s}") for j in (1, 2, 3))
        for a, b, c, (na, nb, nc) in (
            (i1, i2, i3, ("I1", "I2", "I3")),
            (i2, i3, i1, ("I2", "I3", "I1")),
            (i3, i1, i2, ("I3", "I1", "I2")),
        ):
            # principal moments of a real body satisfy the triangle inequality
            if a + b < c * (1.0 - 1e-12):
                raise ParameterError(
                    f"{body} inertias violate the triangle inequality: {na}_{s} + {nb}_{s} = "
                    f"{a + b:g} < {nc}_{s} = {c:g} kg m^2; no rigid body has these principal "
                    "moments"
                )


# ----------------------------------------------------------------------------- presets

_PRESETS: dict[str, dict[str, float]] = {
    # Thesis appendix 3 (values of the Stanford study, reference [14] of the thesis).
    "thesis": {
        "m_w": 2.1,
        "r_w": 0.2,
        "I1_W": 0.02,
        "I2_W": 0.04,
        "I3_W": 0.02,
        "m_f": 23.2,
        "r_f": 0.45,
        "I1_F": 1.35,
        "I2_F": 1.51,
        "I3_F": 0.36,
        "m_t": 24.0,
        "l_t": 0.8,
        "I1_T": 0.3,
        "I2_T": 0.3,
        "I3_T": 0.6,
        "f_psi": 0.0245,
        "n_w": 12.0,
        "n_t": 36.0,
        "g": 9.81,
    },
    # A hobby-scale robot (not from the thesis): 6 cm wheel (r_w = 3 cm), 2.5 kg in all,
    # inertias of a disc wheel, a 10 x 5 x 20 cm frame box and a 16 cm disc turntable,
    # small gear motors; viscous yaw friction scaled from the thesis's by M g r_w.
    "hobby": {
        "m_w": 0.15,
        "r_w": 0.03,
        "I1_W": 3.4e-5,
        "I2_W": 6.75e-5,
        "I3_W": 3.4e-5,
        "m_f": 1.35,
        "r_f": 0.08,
        "I1_F": 4.8e-3,
        "I2_F": 5.6e-3,
        "I3_F": 1.4e-3,
        "m_t": 1.0,
        "l_t": 0.15,
        "I1_T": 1.7e-3,
        "I2_T": 1.7e-3,
        "I3_T": 3.2e-3,
        "f_psi": 1.9e-4,
        "n_w": 30.0,
        "n_t": 20.0,
        "g": 9.81,
    },
}


def preset_names() -> list[str]:
    """Names accepted by :func:`preset`."""
    return sorted(_PRESETS)


def preset(name: str = "thesis") -> Parameters:
    """A named parameter set; ``"thesis"`` is the robot of the thesis's appendix 3."""
    try:
        return Parameters.from_dict(dict(_PRESETS[name]), source=f"preset {name!r}")
    except KeyError:
        raise ParameterError(
            f"unknown preset {name!r}; available: {', '.join(preset_names())}"
        ) from None


# ----------------------------------------------------------------------------- TOML I/O


def loads(text: str, *, source: str = "<string>") -> Parameters:
    """Parse parameters from TOML text (keys at top level or in ``[parameters]``)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: not a valid TOML file ({exc})") from None
    if isinstance(data, dict) and "motors" in data:
        motor_table(data, source=source)  # checked here too: every key, before any work
        data = {k: v for k, v in data.items() if k != "motors"}  # read by loads_motor_limits
    table: Any = data.get("parameters", data) if isinstance(data, dict) else data
    if "parameters" in data and len(data) > 1:
        friction_table(data, source=source)
        extra = sorted(k for k in data if k not in ("parameters", "friction"))
    else:
        extra = []
    if extra:
        raise ParameterError(
            f"{source}: unexpected top-level key {extra[0]!r} beside the [parameters] table"
        )
    return Parameters.from_dict(table, source=source)


_FRICTION_KEYS = ("kinematic", "stiction")


def friction_table(data: dict[str, Any], *, source: str = "<string>") -> dict[str, float] | None:
    """The checked ``[friction]`` table of parsed TOML data (None where there is none).

    Keys ``kinematic`` and ``stiction``: Coulomb yaw friction levels at the contact, N m,
    zero or positive, stiction at least the kinematic level (thesis 6.2).
    """
    fr = data.get("friction") if isinstance(data, dict) else None
    if fr is None:
        return None
    if not isinstance(fr, dict):
        raise ParameterError(f"{source}: [friction] must be a table, got {type(fr).__name__}")
    unknown = [k for k in fr if k not in _FRICTION_KEYS]
    if unknown:
        close = difflib.get_close_matches(unknown[0], _FRICTION_KEYS, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ParameterError(
            f"{source}: unknown [friction] key {unknown[0]!r}{hint}; expected kinematic, stiction"
        )
    out: dict[str, float] = {}
    for k in _FRICTION_KEYS:
        if k not in fr:
            raise ParameterError(f"{source}: [friction] lacks {k!r} (N m at the contact)")
        v = fr[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
            raise ParameterError(
                f"{source}: [friction] {k} = {v!r} must be a number >= 0 (N m at the contact)"
            )
        out[k] = float(v)
    if out["stiction"] < out["kinematic"]:
        raise ParameterError(
            f"{source}: [friction] stiction = {out['stiction']:g} N m is below kinematic = "
            f"{out['kinematic']:g} N m"
        )
    return out


def load_friction(path: str | Path) -> dict[str, float] | None:
    """The ``[friction]`` table of a parameter file, or None if it has none."""
    text = read_input_text(path, "parameter file")
    loads(text, source=str(path))  # the same checks and messages as for the parameters
    return friction_table(tomllib.loads(text), source=str(path))


def load(path: str | Path) -> Parameters:
    """Read parameters from a TOML file."""
    text = read_input_text(path, "parameter file")
    return loads(text, source=str(path))


def dumps(params: Parameters) -> str:
    """TOML text with a ``[parameters]`` table, one key per quantity, units as comments."""
    lines = ["[parameters]"]
    for k in FIELD_NAMES:
        lines.append(f"{k} = {float(getattr(params, k))!r}  # {_DOC[k]}")
    return "\n".join(lines) + "\n"


def save(params: Parameters, path: str | Path) -> None:
    """Write parameters to a TOML file that :func:`load` reads back exactly (atomically:
    a temporary file renamed into place)."""
    from unicyclist.atomic import write_text

    write_text(path, dumps(params))


# ------------------------------------------------------------------------ motor limits

MOTOR_FIELDS: tuple[str, ...] = (
    "wheel_continuous",
    "wheel_peak",
    "turntable_continuous",
    "turntable_peak",
)
_MOTOR_DOC = {
    "wheel_continuous": "continuous torque of the wheel motor, N m at its shaft",
    "wheel_peak": "peak torque of the wheel motor, N m at its shaft",
    "turntable_continuous": "continuous torque of the turntable motor, N m at its shaft",
    "turntable_peak": "peak torque of the turntable motor, N m at its shaft",
    "wheel_speed_max": "top speed of the wheel motor, rad/s at its shaft",
    "turntable_speed_max": "top speed of the turntable motor, rad/s at its shaft",
}


@dataclass(frozen=True)
class MotorLimits:
    """Torque (and optionally speed) limits of the two motors, at the motor shafts.

    The loads feel ``n_w`` and ``n_t`` times these torques. Peak torques bound every
    command (the simulator saturates there); continuous torques are what the motors
    may deliver indefinitely, which a design should not ask for in steady riding.
    """

    wheel_continuous: float
    """Continuous torque of the wheel motor, N m (shaft)."""
    wheel_peak: float
    """Peak torque of the wheel motor, N m (shaft); at least the continuous one."""
    turntable_continuous: float
    """Continuous torque of the turntable motor, N m (shaft)."""
    turntable_peak: float
    """Peak torque of the turntable motor, N m (shaft); at least the continuous one."""
    wheel_speed_max: float = math.inf
    """Top speed of the wheel motor, rad/s (shaft); infinite (``inf`` in a file, or the
    key left out) means no top speed."""
    turntable_speed_max: float = math.inf
    """Top speed of the turntable motor, rad/s (shaft); infinite (``inf`` in a file, or
    the key left out) means no top speed."""
    basis: str = "given"
    """Where the values come from (a parameter file, a preset, the scaled default)."""

    def __post_init__(self) -> None:
        for k in (*MOTOR_FIELDS, "wheel_speed_max", "turntable_speed_max"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v):
                raise ParameterError(
                    f"motor limit {k!r} = {_show(v)} is not a number ({_MOTOR_DOC[k]})"
                )
            if not v > 0:
                raise ParameterError(
                    f"motor limit {k!r} = {_show(v)} must be positive ({_MOTOR_DOC[k]})"
                )
            if k in MOTOR_FIELDS and not math.isfinite(v):
                raise ParameterError(
                    f"motor limit {k!r} = {_show(v)} must be finite ({_MOTOR_DOC[k]})"
                )
            object.__setattr__(self, k, float(v))
        for m in ("wheel", "turntable"):
            c, p = getattr(self, f"{m}_continuous"), getattr(self, f"{m}_peak")
            if p < c:
                raise ParameterError(
                    f"motor limit '{m}_peak' = {p:g} N m is below '{m}_continuous' = {c:g} "
                    "N m; a motor's peak torque is at least its continuous torque"
                )

    def to_dict(self) -> dict[str, float | str]:
        d: dict[str, float | str] = {k: getattr(self, k) for k in MOTOR_FIELDS}
        for k in ("wheel_speed_max", "turntable_speed_max"):
            if math.isfinite(getattr(self, k)):
                d[k] = getattr(self, k)
        d["basis"] = self.basis
        return d

    def dumps(self) -> str:
        """A ``[motors]`` TOML table (append it to a parameter file)."""
        lines = ["[motors]"]
        for k, v in self.to_dict().items():
            if k != "basis":
                lines.append(f"{k} = {float(v)!r}  # {_MOTOR_DOC[k]}")
        return "\n".join(lines) + "\n"


# Chapter 2.2.1 rates the motors by voltage and current only (turntable M080: 40.3 V,
# 5 A; wheel M0301: 24 V, 16.5 A). Basis of the torques below, stated as assumptions:
# the torque constant of a DC motor equals its back-EMF constant, taken as rated voltage
# over an assumed rated speed of 3000 rpm (314.16 rad/s, usual for such low-inertia
# servo motors), so K_t = 0.1283 N m/A (M080) and 0.0764 N m/A (M0301); continuous
# torque = K_t x rated current; peak torque = 3 x continuous (the low end of the 3-5
# peak-to-rated current ratio of brushed DC servo amplifiers); top speed = 3000 rpm.
_RATED_SPEED = 3000.0 * 2.0 * math.pi / 60.0
_PEAK_RATIO = 3.0
_MOTOR_PRESETS: dict[str, dict[str, float]] = {
    "thesis": {
        "wheel_continuous": 24.0 / _RATED_SPEED * 16.5,
        "wheel_peak": _PEAK_RATIO * 24.0 / _RATED_SPEED * 16.5,
        "turntable_continuous": 40.3 / _RATED_SPEED * 5.0,
        "turntable_peak": _PEAK_RATIO * 40.3 / _RATED_SPEED * 5.0,
        "wheel_speed_max": _RATED_SPEED,
        "turntable_speed_max": _RATED_SPEED,
    },
}
MOTOR_BASIS: dict[str, str] = {
    "thesis": "chapter 2.2.1 ratings (M080 40.3 V 5 A, M0301 24 V 16.5 A); torque constant "
    "= rated voltage / assumed 3000 rpm rated speed; continuous = K_t x rated current; "
    "peak = 3 x continuous (assumed)",
}


def motor_preset(name: str = "thesis") -> MotorLimits:
    """The motor limits of a named robot (``"thesis"``: derived from chapter 2, see
    :data:`MOTOR_BASIS`)."""
    try:
        d = _MOTOR_PRESETS[name]
    except KeyError:
        raise ParameterError(
            f"unknown motor preset {name!r}; available: {', '.join(sorted(_MOTOR_PRESETS))}"
        ) from None
    return MotorLimits(**d, basis=f"preset {name!r}: {MOTOR_BASIS[name]}")


def friction_scale(params: Parameters) -> float:
    """Weight times wheel radius, ``M g r_w``, of ``params`` over the thesis robot's
    (appendix 3): the factor that carries a yaw friction level stated for the thesis
    robot over to another robot, since the contact's friction torque grows with the
    load on the tyre and the contact patch's size, which follow weight and wheel size."""
    ref = preset("thesis")
    return params.total_mass * params.g * params.r_w / (ref.total_mass * ref.g * ref.r_w)


def default_motor_limits(params: Parameters) -> MotorLimits:
    """Limits for a robot whose file gives none: the thesis robot's load-side torques
    scaled by weight times wheel radius, ``M g r_w``, and divided by this robot's gear
    ratios (continuous and peak in the thesis's ratio; no speed limit). The wheel motor's
    scale is at least the ratio of the frame's gravity moments ``(m_f r_f + m_t l_t) g``,
    so that a tall robot keeps the thesis robot's torque reserve in pitch.

    The yaw friction a robot meets and the torques that balance it both grow with its
    weight and wheel size, which is why the default follows ``M g r_w``.
    """
    ref = preset("thesis")
    lim = motor_preset("thesis")
    scale = friction_scale(params)

    def lean_moment(p: Parameters) -> float:
        return (p.m_f * p.r_f + p.m_t * p.l_t) * p.g

    # the wheel also keeps the thesis robot's ratio of torque to the frame's gravity moment
    wscale = max(scale, lean_moment(params) / lean_moment(ref))
    return MotorLimits(
        wheel_continuous=lim.wheel_continuous * ref.n_w * wscale / params.n_w,
        wheel_peak=lim.wheel_peak * ref.n_w * wscale / params.n_w,
        turntable_continuous=lim.turntable_continuous * ref.n_t * scale / params.n_t,
        turntable_peak=lim.turntable_peak * ref.n_t * scale / params.n_t,
        basis=f"default: the thesis robot's load-side torques scaled by M g r_w "
        f"(x {scale:.4g}; wheel x {wscale:.4g}, at least the frame's gravity-moment ratio) "
        "and divided by the gear ratios; no limits were given",
    )


def loads_motor_limits(text: str, *, source: str = "<string>") -> MotorLimits | None:
    """The ``[motors]`` table of a parameter file's TOML text, or None if it has none."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: not a valid TOML file ({exc})") from None
    return motor_table(data, source=source)


def motor_table(data: dict[str, Any], *, source: str = "<string>") -> MotorLimits | None:
    """The checked ``[motors]`` table of parsed TOML data (None where there is none)."""
    table = data.get("motors") if isinstance(data, dict) else None
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: [motors] must be a table of motor limits")
    allowed = (*MOTOR_FIELDS, "wheel_speed_max", "turntable_speed_max")
    for k in table:
        if k not in allowed:
            close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(f"{source}: unknown motor limit {k!r}{hint}")
    missing = [k for k in MOTOR_FIELDS if k not in table]
    if missing:
        raise ParameterError(
            f"{source}: [motors] lacks {', '.join(repr(m) for m in missing)} "
            "(continuous and peak torque of both motors, N m at the shaft)"
        )
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ParameterError(f"{source}: motor limit {k!r} = {v!r} is not a number")
    try:
        values = {k: float(v) for k, v in table.items()}
    except OverflowError:
        raise ParameterError(
            f"{source}: a motor limit is too large for a floating-point number"
        ) from None
    try:
        return MotorLimits(**values, basis=f"file {source}")
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None


def load_motor_limits(path: str | Path) -> MotorLimits | None:
    """The ``[motors]`` table of a parameter file, or None if it has none."""
    return loads_motor_limits(read_input_text(path, "parameter file"), source=str(path))


def motor_limits(params: Parameters, given: MotorLimits | None = None) -> MotorLimits:
    """``given`` if there is one, else :func:`default_motor_limits` for ``params``."""
    return given if given is not None else default_motor_limits(params)


# ------------------------------------------------------------------ bounded input files

MAX_INPUT_BYTES = 16 * 2**20
"""Largest input file read (16 MiB): a design file with its schedule is a few KiB."""


def read_input_text(
    path: str | Path,
    what: str = "file",
    *,
    error: type[UnicyclistError] = ParameterError,
    limit: int = MAX_INPUT_BYTES,
) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``limit`` bytes.

    The reader of every small file a user hands in (parameter, design and campaign
    files): a path that is a FIFO nobody writes to, a device that never ends
    (``/dev/zero``) or a folder is refused before it is opened, and at most ``limit``
    bytes are read, so that any such input costs bounded time and memory.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages (``"parameter file"``).
    error : type
        The :class:`UnicyclistError` subclass to raise (the caller's layer).
    limit : int
        Most bytes read; a longer file is refused.

    Raises
    ------
    UnicyclistError
        Of class ``error``, naming the path: missing, not a regular file (a pipe, a
        device, a folder), longer than ``limit``, unreadable or not UTF-8.
    """
    p = Path(path)
    if not str(path).strip():
        raise error(f"the {what} name is empty")
    try:
        st = os.stat(p)
    except OSError as exc:
        raise error(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{what} {str(p)!r} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(
            f"{what} {str(p)!r} is not a regular file (a pipe, socket or device); "
            "give a file on disk"
        )
    try:
        # O_NONBLOCK: should the path turn into a FIFO between stat and open, never wait
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    if len(raw) > limit:
        raise error(f"{what} {str(p)!r} is longer than {limit:,} bytes; it cannot be a {what}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{p}: not a valid TOML file (not UTF-8 text)") from None


def read_input_toml(
    path: str | Path,
    what: str = "file",
    *,
    error: type[UnicyclistError] = ParameterError,
    limit: int = MAX_INPUT_BYTES,
) -> dict[str, Any]:
    """The parsed TOML of ``path`` read by :func:`read_input_text` (same bounds)."""
    text = read_input_text(path, what, error=error, limit=limit)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not a valid TOML file ({exc})") from None
