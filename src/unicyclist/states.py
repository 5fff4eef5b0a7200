"""The one source of truth for the names and order of states, inputs and outputs.

Every layer (linear models, designs, simulator, report, command line) takes its labels
from here, and python-control systems carry them as signal names. The symbols are the
thesis's: Omega wheel rate (perturbation), theta pitch, phi roll, psi heading (yaw),
eta turntable angle relative to the frame.
"""

from __future__ import annotations

__all__ = [
    "A12_STATES",
    "FULL_INPUTS",
    "FULL_STATES",
    "LATERAL_DISCRETE_STATES",
    "LATERAL_HEADING_STATES",
    "LATERAL_INPUTS",
    "LATERAL_REDUCED_STATES",
    "LATERAL_STATES",
    "LONGITUDINAL_INPUTS",
    "LONGITUDINAL_REDUCED_STATES",
    "LONGITUDINAL_STATES",
    "MEASURED_STATES",
    "NONLINEAR_STATES",
    "SIMULATION_STATES",
    "UNITS",
    "index",
]

# Appendix 1, A.14: the seven perturbation states and three inputs of the linear model.
FULL_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "eta_dot",
)
FULL_INPUTS: tuple[str, ...] = ("Gamma_w", "Gamma_t", "F")

# Appendix 1, A.8-A.12: the state of the nonlinear models. Rates of the independent
# speeds, their angles, the wheel's angle and the contact point; Omega and eta_dot are
# total rates (not perturbations).
NONLINEAR_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
    "eta",
    "chi",
    "x",
    "y",
)
# The thesis's A.12 model carries its reference rates as two constant states.
A12_STATES: tuple[str, ...] = (*NONLINEAR_STATES, "Omega_o", "eta_dot_o")

# 3.2 and 3.5.1: longitudinal model and its reduced (inner-loop) plant.
LONGITUDINAL_STATES: tuple[str, ...] = ("Omega", "theta_dot", "theta")
LONGITUDINAL_INPUTS: tuple[str, ...] = ("Gamma_w",)
LONGITUDINAL_REDUCED_STATES: tuple[str, ...] = ("theta_dot", "theta")

# 4.2 and 4.7.2: lateral model, its reduced plant, and with heading appended (4.8.2, 5.2.2).
LATERAL_STATES: tuple[str, ...] = ("phi_dot", "phi", "psi_dot", "eta_dot")
LATERAL_INPUTS: tuple[str, ...] = ("Gamma_t", "F")
LATERAL_REDUCED_STATES: tuple[str, ...] = ("phi_dot", "phi", "psi_dot")
LATERAL_HEADING_STATES: tuple[str, ...] = ("phi_dot", "phi", "psi_dot", "eta_dot", "psi")
LATERAL_DISCRETE_STATES: tuple[str, ...] = LATERAL_HEADING_STATES

UNITS: dict[str, str] = {
    "Omega": "rad/s",
    "theta_dot": "rad/s",
    "theta": "rad",
    "phi_dot": "rad/s",
    "phi": "rad",
    "psi_dot": "rad/s",
    "psi": "rad",
    "eta_dot": "rad/s",
    "eta": "rad",
    "chi": "rad",
    "Gamma_w": "N m",
    "Gamma_t": "N m",
    "F": "N m",
    "x": "m",
    "y": "m",
}


def index(names: tuple[str, ...], *wanted: str) -> list[int]:
    """Positions of ``wanted`` in ``names``; a clear KeyError names a missing one."""
    out = []
    for w in wanted:
        try:
            out.append(names.index(w))
        except ValueError:
            raise KeyError(f"{w!r} is not one of {names}") from None
    return out


# Simulator: the order of state columns in result files; the full nonlinear
# model adds the contact point's ground position x, y (m).
SIMULATION_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
    "x",
    "y",
)

# Sensors: the states a robot's instruments read (chapter 2: tachometers, rate gyros,
# inclinometers, a heading reference). Logs name them ``<state>_meas``.
MEASURED_STATES: tuple[str, ...] = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
)
