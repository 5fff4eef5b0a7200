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
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from unicyclist.errors import ParameterError

__all__ = [
    "Parameters",
    "dumps",
    "friction_table",
    "load",
    "load_friction",
    "loads",
    "preset",
    "preset_names",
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
    "m_w", "r_w", "I1_W", "I2_W", "I3_W", "m_f", "r_f", "I1_F", "I2_F", "I3_F",
    "m_t", "l_t", "I1_T", "I2_T", "I3_T", "n_w", "n_t", "g",
)  # fmt: skip
_NON_NEGATIVE = ("f_psi",)
_BODIES = {"wheel": "W", "frame": "F", "turntable": "T"}


def _suggest(name: str) -> str:
    close = difflib.get_close_matches(name, FIELD_NAMES, n=1, cutoff=0.5)
    if not close:
        close = [n for n in FIELD_NAMES if n.lower() == name.lower()]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _validate(p: Parameters) -> None:
    for k in FIELD_NAMES:
        v = getattr(p, k)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ParameterError(f"parameter {k!r} = {v!r} is not a number ({_DOC[k]})")
        if not math.isfinite(v):
            raise ParameterError(f"parameter {k!r} = {v!r} must be a finite number ({_DOC[k]})")
    for k in _POSITIVE:
        v = getattr(p, k)
        if v <= 0:
            raise ParameterError(f"parameter {k!r} = {v!r} must be positive ({_DOC[k]})")
    for k in _NON_NEGATIVE:
        v = getattr(p, k)
        if v < 0:
            raise ParameterError(f"parameter {k!r} = {v!r} must be zero or positive ({_DOC[k]})")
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
        "m_w": 2.1, "r_w": 0.2, "I1_W": 0.02, "I2_W": 0.04, "I3_W": 0.02,
        "m_f": 23.2, "r_f": 0.45, "I1_F": 1.35, "I2_F": 1.51, "I3_F": 0.36,
        "m_t": 24.0, "l_t": 0.8, "I1_T": 0.3, "I2_T": 0.3, "I3_T": 0.6,
        "f_psi": 0.0245, "n_w": 12.0, "n_t": 36.0, "g": 9.81,
    },
}  # fmt: skip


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
        raise ParameterError(
            f"{source}: unknown [friction] key {unknown[0]!r}; expected kinematic, stiction"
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
    load(path)  # the same checks and messages as for the parameters
    data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
    return friction_table(data, source=str(path))


def load(path: str | Path) -> Parameters:
    """Read parameters from a TOML file."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {str(p)!r}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParameterError(f"{p}: not a valid TOML file (not UTF-8 text)") from None
    return loads(text, source=str(p))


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
