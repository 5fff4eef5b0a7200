"""Design specification: weights, noise intensities and outer-loop gains.

A :class:`DesignSpec` holds every choice a designer makes in chapters 3 and 4 (the LQR
weights Q and R, the Kalman filter's process and sensor noise intensities, the lag network
and the outer-loop gains K0 and K_psi, the lateral design wheel speed). :func:`thesis_spec`
returns the thesis's choices; :func:`load_spec` reads a TOML file whose tables override
any of them, e.g.::

    [longitudinal]
    Q = [[1.0, 0.0], [0.0, 10.0]]
    R = 100.0
    outer_gain = -0.17

    [lateral]
    wheel_speed = 2.0
    heading_gain = -0.06
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import DesignError, DesignTypeError

__all__ = [
    "MIN_SAMPLE_PERIOD",
    "DesignSpec",
    "LateralSpec",
    "LongitudinalSpec",
    "load_spec",
    "loads_spec",
    "thesis_spec",
]

if TYPE_CHECKING:
    from unicyclist.design.auto import AutoDesign

Matrix = NDArray[np.float64]

MIN_SAMPLE_PERIOD = 1e-6
"""Shortest sample period a design file may give, s (1 microsecond)."""

ROBUST_TABLES = ("robust", "parameters", "motors")
"""Top-level tables of a design file that hold a robust controller's design."""


def _matrix(value: Any, name: str, shape: tuple[int, int], *, definite: str) -> Matrix:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{name} = {value!r} is not a numeric matrix") from None
    except OverflowError:
        raise DesignError(
            f"{name} holds a number too large for floating point (finite values expected)"
        ) from None
    if a.ndim == 0:
        a = a * np.eye(shape[0]) if shape[0] == shape[1] else a
    if a.ndim == 1 and a.shape[0] == shape[0] and shape[0] == shape[1]:
        a = np.diag(a)
    if a.shape != shape:
        raise DesignError(f"{name} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise DesignError(f"{name} = {a.tolist()} must be finite")
    if not np.allclose(a, a.T, atol=1e-12 * max(1.0, float(np.abs(a).max()))):
        raise DesignError(f"{name} = {a.tolist()} must be symmetric")
    ev = np.linalg.eigvalsh((a + a.T) / 2)
    if definite == "positive" and ev.min() <= 0:
        raise DesignError(f"{name} = {a.tolist()} must be positive definite")
    if definite == "semi" and ev.min() < -1e-12 * max(1.0, float(np.abs(ev).max())):
        raise DesignError(f"{name} = {a.tolist()} must be positive semidefinite")
    return a


def _scalar(value: Any, name: str, *, positive: bool = False, nonzero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DesignTypeError(f"{name} = {value!r} is not a number")
    try:
        v = float(value)
    except OverflowError:
        raise DesignError(
            f"{name} = {str(value)[:12]}... ({len(str(value))} digits) is too large for a "
            "floating-point number"
        ) from None
    if not math.isfinite(v):
        raise DesignError(f"{name} = {v!r} must be finite")
    if positive and v <= 0:
        raise DesignError(f"{name} = {v!r} must be positive")
    if nonzero and v == 0:
        raise DesignError(f"{name} = {v!r} must be non-zero")
    return v


class _ArrayFieldsEqual:
    """Equality over the dataclass's fields where some of them are numpy arrays (the
    generated ``==`` would ask an array for its truth value); such specs are unhashable."""

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            if isinstance(getattr(self, f.name), np.ndarray)
            else getattr(self, f.name) == getattr(other, f.name)
            for f in fields(self)  # type: ignore[arg-type]
            if f.compare
        )


@dataclass(frozen=True, eq=False)
class LongitudinalSpec(_ArrayFieldsEqual):
    """Chapter 3 choices. The lag network is K1(s) = (b0 s + b1) / (a0 s + a1) (3.6)."""

    Q: Matrix = field(default_factory=lambda: np.diag([1.0, 10.0]))
    """LQR state weight on [theta_dot, theta] (3.5.2)."""
    R: float = 100.0
    """LQR weight on the wheel motor torque (3.5.2)."""
    process_intensity: float = 1.0
    """Kalman process-noise intensity Xi, entering through the input B (3.7)."""
    sensor_covariance: Matrix = field(default_factory=lambda: np.diag([20.0, 2.0]))
    """Kalman sensor-noise intensity V on [theta_dot, theta] (3.7)."""
    lag_numerator: tuple[float, float] = (3.0, 24.0)
    """Lag network numerator coefficients, highest power first (3.6)."""
    lag_denominator: tuple[float, float] = (8.0, 24.0)
    """Lag network denominator coefficients, highest power first (3.6)."""
    outer_gain: float = -0.17
    """K0, N m per rad/s, on the wheel-speed error Omega_c - Omega (negative: the
    positive feedback of 3.6)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "Q", _matrix(self.Q, "longitudinal.Q", (2, 2), definite="semi"))
        object.__setattr__(self, "R", _scalar(self.R, "longitudinal.R", positive=True))
        object.__setattr__(
            self,
            "process_intensity",
            _scalar(self.process_intensity, "longitudinal.process_intensity", positive=True),
        )
        object.__setattr__(
            self,
            "sensor_covariance",
            _matrix(
                self.sensor_covariance,
                "longitudinal.sensor_covariance",
                (2, 2),
                definite="positive",
            ),
        )
        for nm in ("lag_numerator", "lag_denominator"):
            v = getattr(self, nm)
            if not isinstance(v, list | tuple) or len(v) != 2:
                raise DesignError(f"longitudinal.{nm} = {v!r} must be two coefficients [c1, c0]")
            object.__setattr__(self, nm, tuple(_scalar(c, f"longitudinal.{nm}") for c in v))
        a0, a1 = self.lag_denominator
        if a0 == 0:
            raise DesignError("longitudinal.lag_denominator must be first order (a0 != 0)")
        if a1 / a0 <= 0:  # (+ 0.0 below: a pole at the origin is printed 0, not -0)
            raise DesignError(
                f"longitudinal.lag_denominator = {list(self.lag_denominator)} puts the lag "
                f"pole at s = {-a1 / a0 + 0.0:g}; it must be in the left half plane"
            )
        object.__setattr__(
            self, "outer_gain", _scalar(self.outer_gain, "longitudinal.outer_gain", nonzero=True)
        )


@dataclass(frozen=True, eq=False)
class LateralSpec(_ArrayFieldsEqual):
    """Chapter 4 choices."""

    wheel_speed: float = 2.0
    """Design wheel speed Omega_o, rad/s (4.2)."""
    Q: Matrix = field(default_factory=lambda: np.eye(3))
    """LQR state weight on [phi_dot, phi, psi_dot] (4.7.2.1)."""
    R: float = 100.0
    """LQR weight on the turntable motor torque (4.7.2.1)."""
    process_intensity: float = 1.0
    """Kalman process-noise intensity Xi, through the input B (4.7.2.2)."""
    sensor_covariance: Matrix = field(default_factory=lambda: np.diag([10.0, 1.0, 10.0]))
    """Kalman sensor-noise intensity V on [phi_dot, phi, psi_dot] (4.7.2.2)."""
    heading_gain: float = -0.06
    """K_psi, N m per rad, on the heading error psi_c - psi (negative: the positive
    feedback of 4.8.2)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheel_speed", _scalar(self.wheel_speed, "lateral.wheel_speed"))
        object.__setattr__(self, "Q", _matrix(self.Q, "lateral.Q", (3, 3), definite="semi"))
        object.__setattr__(self, "R", _scalar(self.R, "lateral.R", positive=True))
        object.__setattr__(
            self,
            "process_intensity",
            _scalar(self.process_intensity, "lateral.process_intensity", positive=True),
        )
        object.__setattr__(
            self,
            "sensor_covariance",
            _matrix(
                self.sensor_covariance, "lateral.sensor_covariance", (3, 3), definite="positive"
            ),
        )
        object.__setattr__(
            self, "heading_gain", _scalar(self.heading_gain, "lateral.heading_gain", nonzero=True)
        )


@dataclass(frozen=True)
class DesignSpec:
    """All design choices of chapters 3 and 4 (and the sample period of 3.12)."""

    longitudinal: LongitudinalSpec = field(default_factory=LongitudinalSpec)
    lateral: LateralSpec = field(default_factory=LateralSpec)
    sample_period: float = 0.01
    """Controller sample period T, s (3.12); at least :data:`MIN_SAMPLE_PERIOD`."""
    robust: AutoDesign | None = field(default=None, compare=False, repr=False)
    """The robust riding controller's design (``unicyclist design --auto``), when the
    design file holds one; the ``robust`` riding controller then rides it instead of
    designing one for the robot it is given."""
    station_policy_file: str | None = field(default=None, compare=False, repr=False)
    """The learned station policy beside the design file (:func:`policy_beside`, written
    by ``unicyclist design --auto --station-policy``), when the file holds a robust design
    and the policy is there; the mission supervisor holds with it."""

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "sample_period", _scalar(self.sample_period, "sample_period", positive=True)
        )
        if self.sample_period < MIN_SAMPLE_PERIOD:
            raise DesignError(
                f"sample_period = {self.sample_period:g} s is below {MIN_SAMPLE_PERIOD:g} s; "
                "no controller samples that fast, and the sampled loop's poles crowd onto "
                "z = 1 where rounding decides stability"
            )
        if self.robust is not None and self.robust.sample_period != self.sample_period:
            raise DesignError(
                f"sample_period = {self.sample_period:g} s differs from the robust design's "
                f"{float(self.robust.sample_period):g} s"
            )

    def with_robust(self, design: AutoDesign | None) -> DesignSpec:
        """The same spec holding the robust design ``design`` (and its sample period)."""
        T = self.sample_period if design is None else design.sample_period
        return replace(self, sample_period=T, robust=design)

    def with_wheel_speed(self, wheel_speed: float) -> DesignSpec:
        """The same spec with the lateral design wheel speed changed."""
        return replace(self, lateral=replace(self.lateral, wheel_speed=wheel_speed))

    def to_dict(self) -> dict[str, Any]:
        """A TOML/JSON-friendly dictionary that :func:`loads_spec` reads back."""

        def conv(obj: Any) -> dict[str, Any]:
            out: dict[str, Any] = {}
            for f in fields(obj):
                v = getattr(obj, f.name)
                out[f.name] = (
                    v.tolist()
                    if isinstance(v, np.ndarray)
                    else (list(v) if isinstance(v, tuple) else v)
                )
            return out

        out = {
            "sample_period": self.sample_period,
            "longitudinal": conv(self.longitudinal),
            "lateral": conv(self.lateral),
        }
        if self.robust is not None:
            from unicyclist.design.auto import design_tables

            out.update(design_tables(self.robust))
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DesignSpec:
        """The spec :meth:`to_dict` recorded.

        Parameters
        ----------
        data : dict
            ``{"sample_period", "longitudinal": {...}, "lateral": {...}}``.

        Returns
        -------
        DesignSpec
        """
        robust = None
        if "robust" in data:
            from unicyclist.design.auto import design_from_tables

            robust = design_from_tables(data, source="recorded design")
        return cls(
            longitudinal=LongitudinalSpec(**data["longitudinal"]),
            lateral=LateralSpec(**data["lateral"]),
            sample_period=data["sample_period"],
            robust=robust,
        )


def thesis_spec() -> DesignSpec:
    """The thesis's design choices (3.5.2, 3.6, 3.7, 4.7.2.1, 4.7.2.2, 4.8.2, 3.12)."""
    return DesignSpec()


def _sub(cls: type, table: Any, section: str) -> Any:
    if not isinstance(table, dict):
        raise DesignError(f"[{section}] must be a table")
    names = [f.name for f in fields(cls)]
    for k in table:
        if k not in names:
            close = difflib.get_close_matches(k, names, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DesignError(f"unknown design key {section}.{k}{hint}")
    return cls(**table)


def loads_spec(text: str, *, source: str = "<string>") -> DesignSpec:
    """A design spec from TOML text; absent keys keep the thesis's values."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{source}: not a valid TOML file ({exc})") from None
    allowed = {"longitudinal", "lateral", "sample_period", *ROBUST_TABLES}
    for k in data:
        if k not in allowed:
            close = difflib.get_close_matches(k, sorted(allowed), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DesignError(f"{source}: unknown design key {k!r}{hint}")
    robust = None
    if any(k in data for k in ROBUST_TABLES):
        from unicyclist.design.auto import design_from_tables

        robust = design_from_tables(data, source=source)
    T = data.get("sample_period", 0.01 if robust is None else robust.sample_period)
    lateral = data.get("lateral", {})
    if robust is not None and isinstance(lateral, dict) and "wheel_speed" not in lateral:
        # the design speed of a robust design: the middle of its schedule (geometric)
        lateral = {**lateral, "wheel_speed": float(np.sqrt(robust.knots[0] * robust.knots[-1]))}
    try:
        return DesignSpec(
            longitudinal=_sub(LongitudinalSpec, data.get("longitudinal", {}), "longitudinal"),
            lateral=_sub(LateralSpec, lateral, "lateral"),
            sample_period=T,
            robust=robust,
        )
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None


def policy_beside(design: str | Path) -> Path:
    """Where ``design --auto --station-policy`` writes the policy of design file
    ``design``: ``STEM.station-policy.json`` beside it."""
    p = Path(design)
    return p.with_name(p.stem + ".station-policy.json")


def load_spec(path: str | Path) -> DesignSpec:
    """Read a design spec from a TOML file (with the station policy beside it, if the
    file holds a robust design and there is one: :attr:`DesignSpec.station_policy_file`)."""
    from dataclasses import replace

    from unicyclist.params import read_input_text

    text = read_input_text(path, "design file", error=DesignError)  # bounded: no FIFO waits
    spec = loads_spec(text, source=str(Path(path)))
    beside = policy_beside(path)
    if spec.robust is not None and beside.is_file():
        spec = replace(spec, station_policy_file=str(beside))
    return spec
