"""Robots other than the thesis's, built for tests from its bodies."""

from __future__ import annotations

from pathlib import Path

from unicyclist.params import Parameters, dumps, preset


def scaled_robot(length: float, mass: float) -> Parameters:
    """The thesis's robot with every length scaled by ``length`` and the total mass made
    ``mass`` kg: masses scale alike, inertias as mass x length**2 (so each body's
    triangle inequalities still hold), viscous yaw friction as an inertia, gear ratios
    and gravity unchanged."""
    p = preset("thesis")
    mu = mass / p.total_mass
    d = p.to_dict()
    for k in d:
        if k.startswith("m_"):
            d[k] *= mu
        elif k in ("r_w", "r_f", "l_t"):
            d[k] *= length
        elif k.startswith("I") or k == "f_psi":
            d[k] *= mu * length**2
    return Parameters.from_dict(d, source="scaled thesis robot")


def hobby_robot() -> Parameters:
    """A small hobby robot: wheel radius 6 cm, 2.5 kg in all."""
    return scaled_robot(0.3, 2.5)


def write_robot(p: Parameters, path: Path) -> Path:
    path.write_text(dumps(p), encoding="utf-8")
    return path
