"""The declared layouts every lateral controller shares, and what their bindings share.

The scheduled lateral LQG (:mod:`unicyclist.controllers.lateral`) and the bang-bang
controller (:mod:`unicyclist.controllers.bangbang`) run the same compiled pieces (gain
lookup, Kalman filter, control law, packed longitudinal compensator). Those pieces read

* the constant vector's header :data:`LATERAL_CONSTANTS` (offsets ``C_*``), which each
  controller extends with its own fields (``LATERAL_CONSTANTS.extend(...)``); the gain
  block starts at the offset the header holds in ``GAINS`` (the end of the extended
  header), so that the pieces do not depend on how long it is;
* the reduced gains at one wheel speed, :data:`GAIN_LAYOUT` (offsets ``G_*``);
* the leading states :data:`LATERAL_STATE` (offsets ``Z_*``), which each controller
  extends with its own.

:class:`unicyclist.controllers.lateral.LateralBinding` holds what the two controllers'
bindings have in common.
"""

from __future__ import annotations

from unicyclist.layout import Field, Layout

__all__ = [
    "GAIN_LAYOUT",
    "LATERAL_CONSTANTS",
    "LATERAL_STATE",
]

LATERAL_CONSTANTS = Layout(
    "lateral_constants",
    [
        Field("KPSI", unit="N m/rad", doc="heading gain K_psi"),
        Field("IPD", unit="-", doc="position of phi_dot in y"),
        Field("IPHI", unit="-", doc="position of phi in y"),
        Field("IYAW", unit="-", doc="position of psi_dot in y"),
        Field("IPSI", unit="-", doc="position of psi in y"),
        Field("IOM", unit="-", doc="position of Omega in y (-1: the plant has no wheel speed)"),
        Field(
            "OMOFF",
            unit="rad/s",
            doc="added to the measured Omega (a linear plant's operating wheel speed)",
        ),
        Field("IGT", unit="-", doc="position of Gamma_t in u"),
        Field("SCHED", unit="-", doc="0: fixed gains; 1: spline schedule"),
        Field("FORM", unit="-", doc="0: Kalman filter form x_hat[k|k]; 1: predictor form"),
        Field("NK", unit="-", doc="number of spline knots K"),
        Field("NU", unit="-", doc="number of plant inputs"),
        Field(
            "LONG",
            unit="-",
            doc="offset of the packed longitudinal compensator's constants (-1: none)",
        ),
        Field("LONG_NZ", unit="-", doc="its state length (scratch included)"),
        Field("LONG_NR", unit="-", doc="its number of references"),
        Field(
            "GAINS",
            unit="-",
            doc="offset of the gain block (the header's length): fixed, "
            "the reduced gains; scheduled, ln(knots) then the spline coefficients "
            "(4, K-1, NG) in C order",
        ),
    ],
)
"""Header of every lateral controller's constant vector (each extends it with its own)."""

C_KPSI = LATERAL_CONSTANTS.at("KPSI")
C_IPD = LATERAL_CONSTANTS.at("IPD")
C_IPHI = LATERAL_CONSTANTS.at("IPHI")
C_IYAW = LATERAL_CONSTANTS.at("IYAW")
C_IPSI = LATERAL_CONSTANTS.at("IPSI")
C_IOM = LATERAL_CONSTANTS.at("IOM")
C_OMOFF = LATERAL_CONSTANTS.at("OMOFF")
C_IGT = LATERAL_CONSTANTS.at("IGT")
C_SCHED = LATERAL_CONSTANTS.at("SCHED")
C_FORM = LATERAL_CONSTANTS.at("FORM")
C_NK = LATERAL_CONSTANTS.at("NK")
C_NU = LATERAL_CONSTANTS.at("NU")
C_LONG = LATERAL_CONSTANTS.at("LONG")
C_LONG_NZ = LATERAL_CONSTANTS.at("LONG_NZ")
C_LONG_NR = LATERAL_CONSTANTS.at("LONG_NR")
C_GAINS = LATERAL_CONSTANTS.at("GAINS")

GAIN_LAYOUT = Layout(
    "lateral_gains",
    [
        Field("PHI", 9, doc="reduced discrete model Phi_r on [phi_dot, phi, psi_dot], row by row"),
        Field("GAMMA", 3, unit="per N m", doc="its input column Gamma_r"),
        Field("LQR", 3, unit="N m per state unit", doc="LQ gain g"),
        Field("H", 9, doc="Kalman gain (M in filter form, L in predictor form), row by row"),
    ],
)
"""The reduced gains and model at one wheel speed (one row of the schedule)."""

G_PHI = GAIN_LAYOUT.at("PHI")
G_GAMMA = GAIN_LAYOUT.at("GAMMA")
G_LQR = GAIN_LAYOUT.at("LQR")
G_H = GAIN_LAYOUT.at("H")
NG = GAIN_LAYOUT.size

LATERAL_STATE = Layout(
    "lateral_state",
    [
        Field("phi_dot_hat", unit="rad/s", doc="a-priori estimate x_hat[k|k-1] of phi_dot"),
        Field("phi_hat", unit="rad", doc="a-priori estimate of phi"),
        Field("psi_dot_hat", unit="rad/s", doc="a-priori estimate of psi_dot"),
        Field("psi_c", unit="rad", doc="heading command last read"),
        Field(
            "Gamma_c",
            unit="N m",
            doc="the control law's turntable motor torque this "
            "sample (bang-bang: held over the interval)",
        ),
    ],
)
"""Leading states of every lateral controller (each extends them with its own)."""

Z_XP = LATERAL_STATE.at("phi_dot_hat")
Z_PSIC = LATERAL_STATE.at("psi_c")
Z_GC = LATERAL_STATE.at("Gamma_c")
