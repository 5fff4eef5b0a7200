"""Yaw friction at the wheel's contact with the ground (thesis 6.2, figure 6.2.1).

Three parts act on the yaw motion of wheel and frame:

- **viscous** friction, a moment ``-f_psi psi_dot`` linear in the yaw rate. It is part of
  the equations of motion (appendix 1), so it lives in the plant and comes from
  :attr:`unicyclist.params.Parameters.f_psi`;
- **kinematic** (Coulomb) friction of constant magnitude ``kinematic`` opposing the yaw
  rate while the wheel slips in yaw;
- **stiction** (breakaway friction): while the yaw rate is zero, the contact supplies
  whatever torque keeps it zero, up to ``stiction``; the wheel breaks free when the torque
  needed would exceed it.

The last two enter the plant through its friction input ``F``. :class:`YawFriction` holds
their levels; :mod:`unicyclist.sim.engine` simulates the stick-slip switching.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from unicyclist import checks
from unicyclist.design.bangbang import STICTION_RATIO
from unicyclist.errors import SimulationError

__all__ = ["STICTION_RATIO", "YawFriction"]


@dataclass(frozen=True)
class YawFriction:
    """Coulomb levels of the yaw friction, N m at the contact (not motor side).

    ``stiction`` must be at least ``kinematic`` (a body that slips against a given level
    sticks at no lower one). Both zero: no Coulomb friction (the thesis's linear
    simulations); viscous friction stays in the plant.
    """

    kinematic: float = 0.0
    """Kinematic (dynamic) Coulomb friction torque while slipping, N m."""
    stiction: float = 0.0
    """Breakaway torque while stuck, N m (>= kinematic)."""

    def __post_init__(self) -> None:
        for name in ("kinematic", "stiction"):
            v = checks.nonnegative(
                f"friction {name}", getattr(self, name), error=SimulationError, unit="N m"
            )
            object.__setattr__(self, name, v)
        if self.stiction < self.kinematic:
            raise SimulationError(
                f"friction stiction = {self.stiction:g} N m is below the kinematic level "
                f"{self.kinematic:g} N m; breakaway needs at least the kinematic torque"
            )

    @classmethod
    def from_ratio(cls, kinematic: float, stiction_ratio: float) -> YawFriction:
        """Kinematic level and the ratio stiction / kinematic (6.6 assumes about
        :data:`STICTION_RATIO`)."""
        if (
            isinstance(stiction_ratio, bool)
            or not isinstance(stiction_ratio, int | float)
            or not math.isfinite(stiction_ratio)
            or stiction_ratio < 1.0
        ):
            raise SimulationError(
                f"stiction ratio = {stiction_ratio!r} must be a finite number >= 1 "
                "(stiction is at least the kinematic friction)"
            )
        return cls(kinematic=kinematic, stiction=kinematic * float(stiction_ratio))

    @property
    def active(self) -> bool:
        """Whether any Coulomb friction is modelled."""
        return self.stiction > 0.0

    def to_dict(self) -> dict[str, float]:
        return {"kinematic": self.kinematic, "stiction": self.stiction}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> YawFriction:
        """The friction :meth:`to_dict` recorded.

        Parameters
        ----------
        data : dict
            ``{"kinematic": ..., "stiction": ...}``, N m.

        Returns
        -------
        YawFriction
        """
        return cls(**data)
