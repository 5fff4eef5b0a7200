"""The robust riding controller: one compiled step over flat float64 arrays.

Per sample the step (:func:`robust_kernel`) does, in order:

1. **wheel-speed estimate** ``W_hat``: a first-order low-pass of the tachometer (time
   constant from the design); the lateral gains and yaw model are looked up at it (linear
   interpolation in log wheel speed between the knots of
   :class:`unicyclist.design.auto.AutoDesign`, held at the ends), never at the raw
   reading, so that the wheel-speed swing a roll disturbance causes does not move them;
2. **yaw observer and friction estimate**: a two-state observer of the yaw rate and of
   an unknown yaw acceleration ``d`` driven by the A.14 yaw row with the modelled motor
   torque, ``psi_ddot = a_pd phi_dot + a_yy psi_dot + b_t a_t + d``; while the wheel
   slips, ``d / b_f`` is the contact friction, and its component against the yaw rate
   updates the kinematic level ``F_k`` (6.2); the wheel counts as **stuck** while the
   observed yaw rate stays below a threshold;
3. **lateral loop**: ``u_t = -K(W_hat) [phi_dot, phi, psi_dot, e_psi, int e_psi, a_t]``
   with the heading error ``e_psi = psi - psi_c`` wrapped and clipped, its integral
   clamped and frozen while the command saturates (no windup); the heading terms fade out
   as ``|phi|`` grows (**recovery mode**: beyond the design's second roll level only roll
   is controlled);
4. **friction compensation**, every sample: while slipping, ``+F_k sign(psi_dot) b_f /
   b_t`` cancels the kinematic friction; while stuck, the breakaway torque ``F_s`` is
   added in the direction the loop asks for, and only when the loop asks for at least a
   set fraction of it; ``F_s`` starts at a multiple of ``F_k`` and rises while a push
   fails to free the wheel;
5. **longitudinal loop**: ``u_w = -K_w [Omega - Omega_c, theta_dot, theta,
   int(Omega - Omega_c), a_w]``, integral clamped and frozen at saturation;
6. both commands are limited to the motors' peak torques and, where the design's motors
   have top speeds, to their DC torque-speed lines at the measured shaft speeds
   (``n_w (Omega - theta_dot)``, ``-n_t eta_dot``): a motor driving in its direction of
   motion gives at most ``peak (1 - |w| / w_max)``, so the turntable is not driven
   towards its top speed; the integrators stop while a line limits the command; the
   modelled motor torques ``a`` advance through the first-order lags (the motor is not
   measured).

Where the turntable motor has a top speed (its angular momentum is then bounded), two more
things happen. While the contact holds the yaw a fast turntable is braked (a **momentum
dump**: the floor takes the reaction as long as it stays below the stiction); the braking
torque rises until the rate gyro shows the wheel slipping the way it pushes, then stops,
and later dumps are capped below the torque the contact held when it slipped (the riding
loop's share included, so that a slip the loop helped cause does not drop the cap far below
the stiction). And the heading reference moves towards a new heading in **hops** (at most
a set size each; the next once the last is reached and a dump has brought the turntable
below a set share of its top speed) rather than stepping (a step first kicks the body the
wrong way at the peak torque) or slewing (a slow turn slips for long, and every second of
slip costs the friction times a second of turntable momentum; see
:func:`unicyclist.design.auto.hop_momentum` for what a hop may cost and a dump returns).
Without hops, the reference slews at a set rate.

Everything the step needs is in the constant vector ``c`` and the state ``z``, declared
as the layouts :data:`CONSTANTS` and :data:`STATE` (offsets ``C_*``, ``Z_*`` derived from
them); the kernel's stages pass the sample's working values in a :data:`WORK` array
(offsets ``W_*``), so that the same functions can be written in C.

References
----------
Thesis 2.2.1 (motor lags), 3.2 and 4.2 (models), 4.8.2 (heading loop), 5.3 (gains looked
up at the wheel speed each sample), 6.2 and 6.5 (yaw friction and its compensation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.design.auto import LATERAL_STATES, LONGITUDINAL_STATES, AutoDesign
from unicyclist.errors import ControllerError
from unicyclist.layout import Field, Layout

__all__ = [
    "CONSTANTS",
    "REFERENCE_NAMES",
    "STATE",
    "STATE_NAMES",
    "RobustController",
    "robust_kernel",
    "robust_step",
]

# ---- constant vector c: header
CONSTANTS = Layout(
    "robust_constants",
    [
        Field("T", unit="s", doc="sample period"),
        Field("NK", unit="-", doc="number of knots"),
        Field("I_OM", unit="-", doc="position of Omega in y"),
        Field("I_TD", unit="-", doc="position of theta_dot in y"),
        Field("I_TH", unit="-", doc="position of theta in y"),
        Field("I_PD", unit="-", doc="position of phi_dot in y"),
        Field("I_PHI", unit="-", doc="position of phi in y"),
        Field("I_YAW", unit="-", doc="position of psi_dot in y"),
        Field("I_PSI", unit="-", doc="position of psi in y"),
        Field("O_W", unit="-", doc="position of Gamma_w in u"),
        Field("O_T", unit="-", doc="position of Gamma_t in u"),
        Field("LIM_W", unit="N m", doc="peak wheel motor torque"),
        Field("LIM_T", unit="N m", doc="peak turntable motor torque"),
        Field("LAG_W", doc="exp(-T / tau) of the wheel motor lag"),
        Field("LAG_T", doc="exp(-T / tau) of the turntable motor lag"),
        Field("EPSI_MAX", unit="rad", doc="clip of the heading error"),
        Field("IPSI_MAX", unit="rad s", doc="clamp of its integral"),
        Field("EOM_MAX", unit="rad/s", doc="clip of the speed error"),
        Field("IOM_MAX", unit="rad", doc="clamp of its integral"),
        Field("WFILT", doc="exp(-T / tau) of the wheel-speed estimate"),
        Field("THR", unit="rad/s", doc="stuck threshold on the yaw rate"),
        Field("FGAIN", doc="friction estimator weight per sample"),
        Field("FS_RATIO", doc="breakaway prior / kinematic estimate"),
        Field("BRK_FRAC", doc="breakaway only when the loop asks for this fraction of it"),
        Field("REC_LO", unit="rad", doc="roll where the heading loop starts to fade"),
        Field("REC_HI", unit="rad", doc="roll beyond which only roll is controlled"),
        Field("F_MAX", unit="N m", doc="bound of the friction estimates (at the contact)"),
        Field(
            "OM_OFF",
            unit="rad/s",
            doc="added to the Omega measurement (operating speed of a linear plant)",
        ),
        Field("L1", doc="yaw observer gain of the yaw rate"),
        Field("L2", doc="yaw observer gain of the disturbance"),
        Field("FS_MIN", unit="N m", doc="smallest breakaway torque tried (at the contact)"),
        Field("COMP", unit="-", doc="1: friction compensation on"),
        Field("ANG", doc="complementary filter gain of the roll and pitch estimates, per sample"),
        Field("KR", doc="roll-rate observer gain, per sample"),
        Field(
            "FS_UP",
            unit="-",
            doc="samples stuck while pushing before the breakaway estimate is raised",
        ),
        Field("REC_REL", doc="release factor of the recovery mode per sample"),
        Field(
            "HEAD_SHARE", doc="share of the peak torque the heading error or its integral may ask"
        ),
        Field("I_ETA", unit="-", doc="position of eta_dot in y (-1: not measured)"),
        Field("NW", doc="wheel gear ratio: motor shaft speed n_w (Omega - theta_dot)"),
        Field("NT", doc="turntable gear ratio: motor shaft speed -n_t eta_dot"),
        Field(
            "WMAX_W",
            unit="rad/s",
            doc="top (no-load) wheel motor shaft speed the commands respect (0: none)",
        ),
        Field("WMAX_T", unit="rad/s", doc="the turntable motor's (0: none)"),
        Field(
            "DUMP_ON",
            doc="turntable shaft speed / top speed above which a stuck wheel "
            "dumps momentum (0: off)",
        ),
        Field(
            "DUMP_RATE",
            unit="N m",
            doc="rise of the dump torque per sample while the wheel stays stuck",
        ),
        Field(
            "DUMP_CAP_UP", unit="N m", doc="recovery of the dump cap per sample towards the peak"
        ),
        Field(
            "DUMP_SLIP_N",
            unit="-",
            doc="samples of yaw the way a dump pushes that count as breaking loose",
        ),
        Field(
            "HEAD_RATE",
            unit="rad",
            doc="largest change of the heading reference per sample (0: none)",
        ),
        Field(
            "DUMP_CAP_FRAC", doc="a dump's cap after it broke the wheel loose / the torque that did"
        ),
        Field(
            "DUMP_SLIP_RATE", unit="rad/s", doc="yaw rate beyond which a dump counts as slipping"
        ),
        Field(
            "DUMP_HELD",
            unit="-",
            doc="1: the slip test reads the whole held torque, 0: the dump's own only",
        ),
        Field("HOP", unit="rad", doc="largest heading hop (0: no hops)"),
        Field(
            "HOP_DONE",
            unit="rad",
            doc="distance to the hop target within which a hop counts as reached",
        ),
        Field("HOP_READY", doc="next hop once the turntable shaft speed / top speed is below this"),
    ],
)
"""Header of the robust controller's constant vector; the body follows at its end: log
knots (nk), lateral gains (nk x 6), recovery gains (nk x 6), model rows (nk x 7), the
longitudinal gain (5)."""
C_T = CONSTANTS.at("T")
C_NK = CONSTANTS.at("NK")
C_I_OM = CONSTANTS.at("I_OM")
C_I_TD = CONSTANTS.at("I_TD")
C_I_TH = CONSTANTS.at("I_TH")
C_I_PD = CONSTANTS.at("I_PD")
C_I_PHI = CONSTANTS.at("I_PHI")
C_I_YAW = CONSTANTS.at("I_YAW")
C_I_PSI = CONSTANTS.at("I_PSI")
C_O_W = CONSTANTS.at("O_W")
C_O_T = CONSTANTS.at("O_T")
C_LIM_W = CONSTANTS.at("LIM_W")
C_LIM_T = CONSTANTS.at("LIM_T")
C_LAG_W = CONSTANTS.at("LAG_W")
C_LAG_T = CONSTANTS.at("LAG_T")
C_EPSI_MAX = CONSTANTS.at("EPSI_MAX")
C_IPSI_MAX = CONSTANTS.at("IPSI_MAX")
C_EOM_MAX = CONSTANTS.at("EOM_MAX")
C_IOM_MAX = CONSTANTS.at("IOM_MAX")
C_WFILT = CONSTANTS.at("WFILT")
C_THR = CONSTANTS.at("THR")
C_FGAIN = CONSTANTS.at("FGAIN")
C_FS_RATIO = CONSTANTS.at("FS_RATIO")
C_BRK_FRAC = CONSTANTS.at("BRK_FRAC")
C_REC_LO = CONSTANTS.at("REC_LO")
C_REC_HI = CONSTANTS.at("REC_HI")
C_F_MAX = CONSTANTS.at("F_MAX")
C_OM_OFF = CONSTANTS.at("OM_OFF")
C_L1 = CONSTANTS.at("L1")
C_L2 = CONSTANTS.at("L2")
C_FS_MIN = CONSTANTS.at("FS_MIN")
C_COMP = CONSTANTS.at("COMP")
C_ANG = CONSTANTS.at("ANG")
C_KR = CONSTANTS.at("KR")
C_FS_UP = CONSTANTS.at("FS_UP")
C_REC_REL = CONSTANTS.at("REC_REL")
C_HEAD_SHARE = CONSTANTS.at("HEAD_SHARE")
C_I_ETA = CONSTANTS.at("I_ETA")
C_NW = CONSTANTS.at("NW")
C_NT = CONSTANTS.at("NT")
C_WMAX_W = CONSTANTS.at("WMAX_W")
C_WMAX_T = CONSTANTS.at("WMAX_T")
C_DUMP_ON = CONSTANTS.at("DUMP_ON")
C_DUMP_RATE = CONSTANTS.at("DUMP_RATE")
C_DUMP_CAP_UP = CONSTANTS.at("DUMP_CAP_UP")
C_DUMP_SLIP_N = CONSTANTS.at("DUMP_SLIP_N")
C_HEAD_RATE = CONSTANTS.at("HEAD_RATE")
C_DUMP_CAP_FRAC = CONSTANTS.at("DUMP_CAP_FRAC")
C_DUMP_SLIP_RATE = CONSTANTS.at("DUMP_SLIP_RATE")
C_DUMP_HELD = CONSTANTS.at("DUMP_HELD")
C_HOP = CONSTANTS.at("HOP")
C_HOP_DONE = CONSTANTS.at("HOP_DONE")
C_HOP_READY = CONSTANTS.at("HOP_READY")
HEADER = CONSTANTS.size
NKL = len(LATERAL_STATES)  # 6 lateral gains per knot
NYM = 7  # model rows per knot: a_pd, a_yy, b_t, b_f (yaw), r_phi, r_yaw, r_t (roll)
NLON = len(LONGITUDINAL_STATES)  # 5 longitudinal gains

# ---- state z
STATE = Layout(
    "robust_state",
    [
        Field("wheel_speed_estimate", unit="rad/s", doc="W_hat"),
        Field("a_w", unit="N m", doc="modelled wheel motor torque"),
        Field("a_t", unit="N m", doc="modelled turntable motor torque"),
        Field("int_e_psi", unit="rad s", doc="integral of the heading error"),
        Field("int_e_Omega", unit="rad", doc="integral of the speed error"),
        Field("psi_dot_hat", unit="rad/s", doc="observed yaw rate"),
        Field("yaw_disturbance", unit="rad/s^2", doc="d"),
        Field("kinematic_friction", unit="N m", doc="F_k estimate, at the contact"),
        Field("breakaway_friction", unit="N m", doc="F_s estimate, at the contact"),
        Field("stuck_samples", unit="-", doc="consecutive samples stuck while pushing"),
        Field("recovery", doc="0 normal .. 1 roll only"),
        Field("friction_command", unit="N m", doc="compensation torque this sample (motor)"),
        Field(
            "phi_hat",
            unit="rad",
            doc="roll estimate (rate gyro integrated, pulled towards the inclinometer)",
        ),
        Field("theta_hat", unit="rad", doc="pitch estimate, likewise"),
        Field(
            "phi_dot_pred", unit="rad/s", doc="roll-rate prediction for this sample (A.14 roll row)"
        ),
        Field("dump_torque", unit="N m", doc="momentum-dump braking torque level (motor)"),
        Field(
            "dump_cap",
            unit="N m",
            doc="largest dump torque that has not broken the wheel loose (motor)",
        ),
        Field(
            "dump_slip_samples", unit="-", doc="consecutive samples of yaw the way the dump pushes"
        ),
        Field("heading_reference", unit="rad", doc="psi_c slew-limited or hopping"),
    ],
)
"""The controller's states, in order."""
STATE_NAMES: tuple[str, ...] = STATE.names
Z_W = STATE.at("wheel_speed_estimate")
Z_AW = STATE.at("a_w")
Z_AT = STATE.at("a_t")
Z_IPSI = STATE.at("int_e_psi")
Z_IOM = STATE.at("int_e_Omega")
Z_YAW = STATE.at("psi_dot_hat")
Z_D = STATE.at("yaw_disturbance")
Z_FK = STATE.at("kinematic_friction")
Z_FS = STATE.at("breakaway_friction")
Z_STUCK = STATE.at("stuck_samples")
Z_REC = STATE.at("recovery")
Z_UF = STATE.at("friction_command")
Z_PHI = STATE.at("phi_hat")
Z_TH = STATE.at("theta_hat")
Z_PD = STATE.at("phi_dot_pred")
Z_DMP = STATE.at("dump_torque")
Z_DCAP = STATE.at("dump_cap")
Z_DSLIP = STATE.at("dump_slip_samples")
Z_PSIR = STATE.at("heading_reference")
NZ = STATE.size
REFERENCE_NAMES: tuple[str, ...] = ("psi_c", "Omega_c")


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _clip(v, lo, hi):  # pragma: no cover - compiled
    return lo if v < lo else (hi if v > hi else v)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sgn(v):  # pragma: no cover - compiled
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _wrap(v):  # pragma: no cover - compiled
    """``v`` wrapped to [-pi, pi): a heading difference, not a winding."""
    return v - 2.0 * math.pi * math.floor((v + math.pi) / (2.0 * math.pi))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _on_speed_line(v, peak, w, w_max):  # pragma: no cover - compiled
    """``v`` clipped to +-peak and, with a top speed ``w_max > 0``, to the DC motor's
    torque-speed line at shaft speed ``w`` (driving: ``peak (1 - |w| / w_max)``, at least
    zero; braking: ``peak``)."""
    v = _clip(v, -peak, peak)
    if w_max > 0.0 and v * w > 0.0:
        lim = max(peak * (1.0 - abs(w) / w_max), 0.0)
        v = _clip(v, -lim, lim)
    return v


_stage = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
"""A stage of :func:`robust_kernel`, inlined into it (numba IR inlining: the split costs
no calls)."""

# ---- the working values of one sample, passed between the kernel's stages
WORK = Layout(
    "robust_work",
    [
        Field("om", unit="rad/s", doc="measured wheel speed (plus a linear plant's offset)"),
        Field("th_d", unit="rad/s", doc="measured pitch rate"),
        Field("ph", unit="rad", doc="roll estimate this sample"),
        Field("th", unit="rad", doc="pitch estimate this sample"),
        Field("ph_d", unit="rad/s", doc="roll-rate estimate this sample"),
        Field("yaw", unit="rad/s", doc="measured yaw rate"),
        Field("psi", unit="rad", doc="measured heading"),
        Field("K", NKL, doc="riding gains at the wheel-speed estimate"),
        Field("Kr", NKL, doc="recovery gains at the wheel-speed estimate"),
        Field("a_pd", unit="1/s", doc="yaw model row: per roll rate"),
        Field("a_yy", unit="1/s", doc="per yaw rate"),
        Field("b_t", doc="per turntable motor torque"),
        Field("b_f", doc="per contact friction torque"),
        Field("r_phi", doc="roll model row: per roll"),
        Field("r_yaw", doc="per yaw rate"),
        Field("r_t", doc="per turntable motor torque"),
        Field("yaw_hat", unit="rad/s", doc="observed yaw rate"),
        Field("d_hat", unit="rad/s^2", doc="observed yaw disturbance"),
        Field("stuck", unit="-", doc="1: the observed yaw rate is below the threshold"),
        Field("fk", unit="N m", doc="kinematic friction estimate"),
        Field("fs", unit="N m", doc="breakaway friction estimate"),
        Field("w_t", unit="rad/s", doc="turntable motor shaft speed"),
        Field("e", unit="rad", doc="heading error, wrapped and clipped"),
        Field("imax", unit="rad s", doc="clamp of the heading error's integral"),
        Field("clipped", unit="-", doc="1: the heading error was clipped"),
        Field("rec", doc="recovery level"),
        Field("ul", unit="N m", doc="lateral loop's turntable torque"),
        Field("uf", unit="N m", doc="friction compensation torque"),
        Field("ud", unit="N m", doc="momentum-dump torque"),
    ],
)
"""Working values of one sample of :func:`robust_kernel`, passed between its stages."""
W_OM = WORK.at("om")
W_THD = WORK.at("th_d")
W_PH = WORK.at("ph")
W_TH = WORK.at("th")
W_PHD = WORK.at("ph_d")
W_YAW = WORK.at("yaw")
W_PSI = WORK.at("psi")
W_K = WORK.at("K")
W_KR = WORK.at("Kr")
W_YM = WORK.at("a_pd")  # the NYM model rows, a_pd .. r_t
W_APD = WORK.at("a_pd")
W_AYY = WORK.at("a_yy")
W_BT = WORK.at("b_t")
W_BF = WORK.at("b_f")
W_RPHI = WORK.at("r_phi")
W_RYAW = WORK.at("r_yaw")
W_RT = WORK.at("r_t")
W_YAWH = WORK.at("yaw_hat")
W_DH = WORK.at("d_hat")
W_STUCK = WORK.at("stuck")
W_FK = WORK.at("fk")
W_FS = WORK.at("fs")
W_WT = WORK.at("w_t")
W_E = WORK.at("e")
W_IMAX = WORK.at("imax")
W_CLIP = WORK.at("clipped")
W_REC = WORK.at("rec")
W_UL = WORK.at("ul")
W_UF = WORK.at("uf")
W_UD = WORK.at("ud")
NWORK = WORK.size
assert W_RT - W_YM == NYM - 1


@_stage
def _measure(t, z, y, c, w):  # pragma: no cover - compiled
    """Stage 1: roll and pitch estimates, the wheel-speed estimate and the schedule
    lookup (linear in log W, held at the ends) into ``w``."""
    T = c[C_T]
    nk = int(c[C_NK])
    o_k = HEADER
    o_lat = o_k + nk
    o_rec = o_lat + nk * NKL
    o_ym = o_rec + nk * NKL
    om = y[int(c[C_I_OM])] + c[C_OM_OFF]
    th_d = y[int(c[C_I_TD])]
    ph_d_meas = y[int(c[C_I_PD])]
    # roll and pitch: the rate gyro integrated, pulled towards the inclinometer
    ka = c[C_ANG] if t > 0.0 else 1.0  # the first sample starts from the inclinometers
    ph = z[Z_PHI] + ka * (y[int(c[C_I_PHI])] - z[Z_PHI])
    th = z[Z_TH] + ka * (y[int(c[C_I_TH])] - z[Z_TH])
    z[Z_TH] = th + T * th_d
    w[W_OM] = om
    w[W_THD] = th_d
    w[W_PH] = ph
    w[W_TH] = th
    w[W_YAW] = y[int(c[C_I_YAW])]
    w[W_PSI] = y[int(c[C_I_PSI])]

    # 1. wheel-speed estimate and schedule lookup (linear in log W, held at the ends)
    a = c[C_WFILT] if t > 0.0 else 0.0  # the first sample starts from the tachometer
    w_hat = a * z[Z_W] + (1.0 - a) * om
    z[Z_W] = w_hat
    lw = math.log(max(abs(w_hat), 1e-9))
    i0 = 0
    f = 0.0
    if lw <= c[o_k]:
        i0, f = 0, 0.0
    elif lw >= c[o_k + nk - 1]:
        i0, f = nk - 2, 1.0
    else:
        i0 = 0
        while i0 < nk - 2 and lw > c[o_k + i0 + 1]:
            i0 += 1
        f = (lw - c[o_k + i0]) / (c[o_k + i0 + 1] - c[o_k + i0])
    for j in range(NKL):
        k0 = c[o_lat + i0 * NKL + j]
        k1 = c[o_lat + (i0 + 1) * NKL + j]
        w[W_K + j] = k0 + f * (k1 - k0)
        k0 = c[o_rec + i0 * NKL + j]
        k1 = c[o_rec + (i0 + 1) * NKL + j]
        w[W_KR + j] = k0 + f * (k1 - k0)
    for j in range(NYM):
        m0 = c[o_ym + i0 * NYM + j]
        m1 = c[o_ym + (i0 + 1) * NYM + j]
        w[W_YM + j] = m0 + f * (m1 - m0)
    kr = c[C_KR] if t > 0.0 else 1.0
    ph_d = z[Z_PD] + kr * (ph_d_meas - z[Z_PD])
    z[Z_PHI] = ph + T * ph_d
    w[W_PHD] = ph_d


@_stage
def _yaw_observer(z, c, w):  # pragma: no cover - compiled
    """Stage 2: the yaw observer (prediction made last sample, corrected now), the
    stuck test and the friction levels into ``w``."""
    T = c[C_T]
    b_f = w[W_BF]
    inn = w[W_YAW] - z[Z_YAW]
    yaw_hat = z[Z_YAW] + c[C_L1] * inn
    d_hat = z[Z_D] + c[C_L2] * inn / T
    stuck = abs(yaw_hat) < c[C_THR]
    fk = z[Z_FK]
    if not stuck and abs(yaw_hat) > 2.0 * c[C_THR] and b_f != 0.0:
        level = -(d_hat / b_f) * _sgn(yaw_hat)  # friction opposes the yaw rate (6.2)
        fk += c[C_FGAIN] * (_clip(level, 0.0, c[C_F_MAX]) - fk)
    z[Z_FK] = fk
    w[W_YAWH] = yaw_hat
    w[W_DH] = d_hat
    w[W_STUCK] = 1.0 if stuck else 0.0
    w[W_FK] = fk
    w[W_FS] = max(z[Z_FS], c[C_FS_RATIO] * fk, c[C_FS_MIN])


@_stage
def _heading_reference(t, z, c, w, psi_c):  # pragma: no cover - compiled
    """Stage 3a: the heading reference, moved towards ``psi_c`` in hops or at a set rate
    where the design asks for it; returns the reference the loop follows."""
    if c[C_HEAD_RATE] > 0.0 or c[C_HOP] > 0.0:
        # the heading reference moves towards psi_c in hops or at a set rate: a step would
        # first kick the body the wrong way at the peak torque (the roll lean a turn
        # needs), and a slow turn slips for long, each spinning the turntable up
        if t > 0.0:
            dr = _wrap(psi_c - z[Z_PSIR])
            if c[C_HOP] > 0.0:
                # the next hop once the last is reached and a dump has slowed the turntable
                if (
                    abs(w[W_WT]) < c[C_HOP_READY] * c[C_WMAX_T]
                    and abs(_wrap(w[W_PSI] - z[Z_PSIR])) < c[C_HOP_DONE]
                ):
                    z[Z_PSIR] += _clip(dr, -c[C_HOP], c[C_HOP])
            else:
                z[Z_PSIR] += _clip(dr, -c[C_HEAD_RATE], c[C_HEAD_RATE])
        else:
            z[Z_PSIR] = psi_c
        psi_c = z[Z_PSIR]
    return psi_c


@_stage
def _lateral_loop(z, c, w, psi_c):  # pragma: no cover - compiled
    """Stage 3b: the lateral loop, heading terms faded in recovery, into ``w[W_UL]``."""
    e = _wrap(w[W_PSI] - psi_c)
    # saturation-aware heading loop: its error and integral are clipped where they alone
    # would ask for a set fraction of the peak torque
    lim_t = c[C_LIM_T]
    k3 = w[W_K + 3]
    k4 = w[W_K + 4]
    emax = c[C_EPSI_MAX]
    if k3 != 0.0:
        emax = min(emax, c[C_HEAD_SHARE] * lim_t / abs(k3))
    imax = c[C_IPSI_MAX]
    if k4 != 0.0:
        imax = min(imax, c[C_HEAD_SHARE] * lim_t / abs(k4))
    w[W_CLIP] = 1.0 if abs(e) > emax else 0.0
    e = _clip(e, -emax, emax)
    z[Z_IPSI] = _clip(z[Z_IPSI], -imax, imax)
    x6 = (w[W_PHD], w[W_PH], w[W_YAW], e, z[Z_IPSI], z[Z_AT])
    un = 0.0  # riding gains
    ur = 0.0  # recovery gains (torque-limited design, heading ignored)
    for j in range(NKL):
        un -= w[W_K + j] * x6[j]
        if j < 3 or j == 5:
            ur -= w[W_KR + j] * x6[j]
    # recovery: entered on a large roll,
    # left slowly (release factor C_REC_REL per sample, from the design's recovery_release)
    lo, hi = c[C_REC_LO], c[C_REC_HI]
    want = _clip((abs(w[W_PH]) - lo) / (hi - lo), 0.0, 1.0)
    rec = z[Z_REC]
    rec = want if want > rec else rec + (want - rec) * c[C_REC_REL]
    z[Z_REC] = rec
    w[W_E] = e
    w[W_IMAX] = imax
    w[W_REC] = rec
    w[W_UL] = (1.0 - rec) * un + rec * ur


@_stage
def _friction_command(z, c, w):  # pragma: no cover - compiled
    """Stage 4: friction compensation (motor torque per contact torque: b_f / b_t) into
    ``w[W_UF]``; the breakaway estimate raised while a push fails, decayed to its prior."""
    T = c[C_T]
    b_t = w[W_BT]
    ratio = w[W_BF] / b_t if b_t != 0.0 else 0.0
    fs = w[W_FS]
    ul = w[W_UL]
    uf = 0.0
    if c[C_COMP] != 0.0:
        if w[W_STUCK] == 0.0:
            uf = w[W_FK] * _sgn(w[W_YAWH]) * ratio
            z[Z_STUCK] = 0.0
        else:
            # a stuck contact holds whatever it can: push through only for a real request
            req = abs(ul / ratio) if ratio != 0.0 else 0.0
            if req > c[C_BRK_FRAC] * fs:
                uf = _sgn(ul) * fs * abs(ratio)
                z[Z_STUCK] += 1.0
                if z[Z_STUCK] >= c[C_FS_UP]:
                    fs = min(1.2 * fs, c[C_F_MAX])  # the push did not release it: raise F_s
                    z[Z_STUCK] = 0.0
            else:
                z[Z_STUCK] = 0.0
    z[Z_FS] = max(fs * (1.0 - T), c[C_FS_MIN])  # decay towards the prior
    w[W_UF] = uf


@_stage
def _momentum_dump(z, c, w):  # pragma: no cover - compiled
    """Stage 4b: the momentum dump into ``w[W_UD]`` (dropping requests in ``w[W_UL]``,
    ``w[W_UF]`` that would drive the turntable further while it dumps).

    While the contact holds the yaw, brake a fast turntable; the floor takes the reaction
    as long as it stays below the stiction, which is found by raising the braking torque
    until the wheel slips the way the reaction pushes it (then the dump stops and its cap
    drops below the torque the contact held when it slipped, the loop's share included).
    """
    w[W_UD] = 0.0
    wmax_t = c[C_WMAX_T]
    if not (c[C_DUMP_ON] > 0.0 and wmax_t > 0.0):
        return
    w_t = w[W_WT]
    yaw = w[W_YAW]
    lim_t = c[C_LIM_T]
    cap = z[Z_DCAP]
    lvl = z[Z_DMP]
    spd = abs(w_t) / wmax_t
    push = -_sgn(w_t) * w[W_BT]  # sign of the body's yaw acceleration a dump causes
    slip_rate = c[C_DUMP_SLIP_RATE]
    # the rate gyro itself (the observer's yaw rate errs while the held torque changes)
    if lvl > 0.0 and yaw * push > slip_rate:
        z[Z_DSLIP] += 1.0
    else:
        z[Z_DSLIP] = 0.0
    broke = z[Z_DSLIP] >= c[C_DUMP_SLIP_N]
    quiet = abs(yaw) < slip_rate
    whole = c[C_DUMP_HELD] != 0.0
    if broke:
        # the motor torque (modelled, lagged) the contact held in the dump's direction
        held = max(lvl, -_sgn(w_t) * z[Z_AT]) if whole else lvl
        cap = max(c[C_DUMP_CAP_FRAC] * held, c[C_DUMP_RATE])
        lvl = 0.0
        z[Z_DSLIP] = 0.0
    elif quiet and spd > c[C_DUMP_ON]:
        cap = min(cap + c[C_DUMP_CAP_UP], lim_t)
        lvl = min(lvl + c[C_DUMP_RATE], cap)
        # fade out as the turntable nears the dump threshold
        mag = lvl * min(1.0, (spd - c[C_DUMP_ON]) / c[C_DUMP_ON])
        if w[W_UF] * w_t > 0.0:
            w[W_UF] = 0.0
        ul = w[W_UL]
        if ul * w_t > 0.0:
            w[W_UL] = 0.0
        elif whole:
            mag = max(min(mag, cap - abs(ul)), 0.0)  # the cap bounds the whole held torque
        w[W_UD] = -_sgn(w_t) * mag
    else:
        if quiet:
            cap = min(cap + c[C_DUMP_CAP_UP], lim_t)
        lvl = 0.0
    z[Z_DMP] = lvl
    z[Z_DCAP] = cap


@_stage
def _longitudinal(z, c, w, om_c):  # pragma: no cover - compiled
    """Stage 5: the longitudinal loop; returns the wheel motor command."""
    T = c[C_T]
    om = w[W_OM]
    th_d = w[W_THD]
    o_lon = HEADER + int(c[C_NK]) * (1 + 2 * NKL + NYM)
    eo = _clip(om - om_c, -c[C_EOM_MAX], c[C_EOM_MAX])
    x5 = (eo, th_d, w[W_TH], z[Z_IOM], z[Z_AW])
    uw = 0.0
    for j in range(NLON):
        uw -= c[o_lon + j] * x5[j]
    lim_w = c[C_LIM_W]
    uwc = _on_speed_line(uw, lim_w, c[C_NW] * (om - th_d), c[C_WMAX_W])
    if abs(uw) < lim_w and uwc == uw:
        z[Z_IOM] = _clip(z[Z_IOM] + T * eo, -c[C_IOM_MAX], c[C_IOM_MAX])
    return uwc


@nb.njit(cache=True, nogil=True, error_model="numpy")
def robust_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the robust controller (layouts :data:`CONSTANTS`, :data:`STATE`;
    the stages pass their values in a :data:`WORK` array)."""
    for j in range(u.size):
        u[j] = 0.0
    T = c[C_T]
    w = np.empty(NWORK)
    _measure(t, z, y, c, w)  # 1. estimates, schedule lookup
    _yaw_observer(z, c, w)  # 2. yaw observer and friction level
    # 3. lateral loop, heading terms faded in recovery
    ie = int(c[C_I_ETA])
    w[W_WT] = -c[C_NT] * y[ie] if ie >= 0 else 0.0  # turntable motor shaft speed
    psi_c = _heading_reference(t, z, c, w, r[0])
    _lateral_loop(z, c, w, psi_c)
    _friction_command(z, c, w)  # 4. friction compensation and the momentum dump
    _momentum_dump(z, c, w)
    ul = w[W_UL]
    uf = w[W_UF]
    ud = w[W_UD]
    lim_t = c[C_LIM_T]
    # the command on the turntable motor's torque-speed line at its measured shaft speed
    ut = _on_speed_line(ul + uf + ud, lim_t, w[W_WT], c[C_WMAX_T])
    z[Z_UF] = uf
    imax = w[W_IMAX]
    if abs(ul + uf) < lim_t and ut == ul + uf + ud and w[W_REC] < 0.05 and w[W_CLIP] == 0.0:
        # conditional integration
        z[Z_IPSI] = _clip(z[Z_IPSI] + T * w[W_E], -imax, imax)
    uwc = _longitudinal(z, c, w, r[1])  # 5. longitudinal loop

    # 6. commands, motor models, observer prediction for the next sample
    u[int(c[C_O_W])] = uwc
    u[int(c[C_O_T])] = ut
    z[Z_AW] = c[C_LAG_W] * z[Z_AW] + (1.0 - c[C_LAG_W]) * uwc
    a_t_now = z[Z_AT]
    z[Z_AT] = c[C_LAG_T] * z[Z_AT] + (1.0 - c[C_LAG_T]) * ut
    a_mid = 0.5 * (a_t_now + z[Z_AT])
    yaw_hat = w[W_YAWH]
    d_hat = w[W_DH]
    ph_d = w[W_PHD]
    z[Z_YAW] = yaw_hat + T * (w[W_APD] * ph_d + w[W_AYY] * yaw_hat + w[W_BT] * a_mid + d_hat)
    z[Z_PD] = ph_d + T * (w[W_RPHI] * w[W_PH] + w[W_RYAW] * yaw_hat + w[W_RT] * a_mid)
    z[Z_D] = d_hat


@nb.cfunc(CONTROLLER_SIG, cache=True)
def robust_step(t, z, y, r, c, u):  # pragma: no cover - compiled
    """The controller step for the sampled-data engine."""
    robust_kernel(t, z, y, r, c, u)


Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class RobustController:
    """The robust riding controller of an :class:`unicyclist.design.auto.AutoDesign`.

    ``compensate``: friction compensation on (the default) or off (for comparison).
    ``observer_bandwidth``: the yaw observer's double continuous-time pole, at minus this, rad/s.
    """

    design: AutoDesign
    name: str = "robust"
    compensate: bool = True
    observer_bandwidth: float = 60.0

    @property
    def sample_period(self) -> float:
        return self.design.sample_period

    def constants(self, plant: Any) -> Matrix:
        """The constant vector of :func:`robust_step` for ``plant``."""
        names = tuple(plant.state_names)
        need = ("Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "psi")
        for s in need:
            if s not in names:
                raise ControllerError(
                    f"the robust controller measures {s!r}, which the {plant.kind} plant "
                    f"does not have (states: {', '.join(names)})"
                )
        for s in ("Gamma_w", "Gamma_t"):
            if s not in plant.input_names:
                raise ControllerError(f"the {plant.kind} plant has no {s} input to drive")
        d = self.design
        ch = d.choices
        T = ch.sample_period
        h = np.zeros(HEADER)
        h[C_T] = T
        h[C_NK] = d.knots.size
        for k, s in zip(
            (C_I_OM, C_I_TD, C_I_TH, C_I_PD, C_I_PHI, C_I_YAW, C_I_PSI), need, strict=True
        ):
            h[k] = names.index(s)
        h[C_O_W] = plant.input_names.index("Gamma_w")
        h[C_O_T] = plant.input_names.index("Gamma_t")
        h[C_LIM_W] = d.motors.wheel_peak
        h[C_LIM_T] = d.motors.turntable_peak
        tw, tt = d.time_constants
        h[C_LAG_W] = math.exp(-T / tw) if tw > 0 else 0.0
        h[C_LAG_T] = math.exp(-T / tt) if tt > 0 else 0.0
        h[C_EPSI_MAX] = ch.heading_error_clip
        h[C_IPSI_MAX] = ch.heading * ch.heading_integral_time
        p = d.params
        h[C_EOM_MAX] = ch.speed_error_clip / p.r_w
        h[C_IOM_MAX] = ch.speed_error_clip / p.r_w * ch.speed_integral_time
        h[C_WFILT] = math.exp(-T / ch.wheel_speed_filter)
        h[C_THR] = ch.friction_rate_threshold
        h[C_FGAIN] = ch.friction_gain
        h[C_FS_RATIO] = ch.stiction_prior
        h[C_BRK_FRAC] = ch.breakaway_fraction
        h[C_REC_LO], h[C_REC_HI] = ch.recovery_roll
        h[C_REC_REL] = 1.0 - math.exp(-T / ch.recovery_release)
        h[C_HEAD_SHARE] = ch.heading_torque_share
        ratio = float(np.min(np.abs(d.yaw_model[:, 2] / d.yaw_model[:, 3])))
        h[C_F_MAX] = ratio * d.motors.turntable_peak
        h[C_OM_OFF] = plant.wheel_speed if plant.kind == "linear" else 0.0
        # observer: double pole at -bw (continuous), i.e. z = exp(-bw T)
        zp = math.exp(-self.observer_bandwidth * T)
        h[C_L1] = 1.0 - zp * zp
        h[C_L2] = (1.0 - zp) ** 2
        h[C_FS_MIN] = 0.005 * p.total_mass * p.g * p.r_w
        h[C_COMP] = 1.0 if self.compensate else 0.0
        h[C_ANG] = 1.0 - math.exp(-T / ch.attitude_filter)
        h[C_KR] = 1.0 - math.exp(-T / ch.roll_rate_filter)
        h[C_I_ETA] = names.index("eta_dot") if "eta_dot" in names else -1
        h[C_NW], h[C_NT] = p.n_w, p.n_t
        for k, top in (
            (C_WMAX_W, d.motors.wheel_speed_max),
            (C_WMAX_T, d.motors.turntable_speed_max),
        ):
            on = ch.motor_speed_line != 0.0 and math.isfinite(top)
            h[k] = top if on else 0.0
        if ch.momentum_dump > 0.0 and h[C_WMAX_T] > 0.0 and h[C_I_ETA] >= 0:
            h[C_DUMP_ON] = ch.momentum_dump
            h[C_DUMP_RATE] = d.motors.turntable_peak * T / ch.dump_rise_time
            h[C_DUMP_CAP_UP] = d.motors.turntable_peak * T / ch.dump_cap_recovery
            h[C_DUMP_SLIP_N] = max(2.0, math.ceil(ch.dump_slip_time / T))
            h[C_DUMP_CAP_FRAC] = ch.dump_cap_fraction
            h[C_DUMP_SLIP_RATE] = ch.dump_slip_rate * ch.friction_rate_threshold
            h[C_DUMP_HELD] = ch.dump_held_torque
        if ch.heading_rate > 0.0 and h[C_WMAX_T] > 0.0:
            h[C_HEAD_RATE] = ch.heading_rate * T
        if ch.heading_hop > 0.0 and h[C_DUMP_ON] > 0.0:  # hops wait for dumps
            h[C_HOP] = ch.heading_hop
            h[C_HOP_DONE] = 0.5 * ch.heading_hop  # a hop is reached within half its size
            h[C_HOP_READY] = ch.hop_ready
        tlag = max(tt, T)
        h[C_FS_UP] = max(2.0, math.ceil(3.0 * tlag / T) + 1.0)  # motor lag and observer
        body = np.concatenate(
            [
                np.log(d.knots),
                d.lateral_gains.ravel(),
                d.recovery_gains.ravel(),
                d.yaw_model.ravel(),
                d.longitudinal_gain.ravel(),
            ]
        )
        return np.ascontiguousarray(np.concatenate([h, body]), dtype=float)

    def bind(self, plant: Any) -> BoundController:
        """A :class:`unicyclist.controllers.interface.BoundController` for ``plant``."""
        c = self.constants(plant)
        z0 = STATE.zeros()
        z0[Z_W] = plant.wheel_speed
        z0[Z_DCAP] = self.design.motors.turntable_peak
        return BoundController(
            name=self.name,
            step=robust_step,
            constants=c,
            initial_state=z0,
            state_names=STATE_NAMES,
            reference_names=REFERENCE_NAMES,
            description=self.to_dict(),
            state_layout=STATE,
        )

    def to_dict(self) -> dict[str, Any]:
        d = self.design
        return {
            "name": self.name,
            "type": "robust riding controller: scheduled discrete LQ with integral action, "
            "yaw friction observer and compensation, recovery mode",
            "sample_period": d.sample_period,
            "knots": d.knots.tolist(),
            "lateral_gains": d.lateral_gains.tolist(),
            "longitudinal_gain": d.longitudinal_gain.tolist(),
            "compensate": self.compensate,
            "observer_bandwidth": self.observer_bandwidth,
            "motors": d.motors.to_dict(),
        }
