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

Everything the step needs is in the constant vector ``c`` and the state ``z`` (layouts
below, indices as module constants), so that the same function can be written in C.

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

__all__ = [
    "REFERENCE_NAMES",
    "STATE_NAMES",
    "RobustController",
    "robust_kernel",
    "robust_step",
]

# ---- constant vector c: header
C_T = 0  # sample period, s
C_NK = 1  # number of knots
C_I_OM = 2  # measurement indices: Omega, theta_dot, theta, phi_dot, phi, psi_dot, psi
C_I_TD = 3
C_I_TH = 4
C_I_PD = 5
C_I_PHI = 6
C_I_YAW = 7
C_I_PSI = 8
C_O_W = 9  # command indices: Gamma_w, Gamma_t
C_O_T = 10
C_LIM_W = 11  # peak motor torques, N m
C_LIM_T = 12
C_LAG_W = 13  # exp(-T / tau) of the motor lags
C_LAG_T = 14
C_EPSI_MAX = 15  # clip of the heading error, rad
C_IPSI_MAX = 16  # clamp of its integral, rad s
C_EOM_MAX = 17  # clip of the speed error, rad/s
C_IOM_MAX = 18  # clamp of its integral, rad
C_WFILT = 19  # exp(-T / tau) of the wheel-speed estimate
C_THR = 20  # stuck threshold on the yaw rate, rad/s
C_FGAIN = 21  # friction estimator weight per sample
C_FS_RATIO = 22  # breakaway prior / kinematic estimate
C_BRK_FRAC = 23  # breakaway only when the loop asks for this fraction of it
C_REC_LO = 24  # |phi| where the heading loop starts to fade, rad
C_REC_HI = 25  # |phi| beyond which only roll is controlled, rad
C_F_MAX = 26  # bound of the friction estimates, N m at the contact
C_OM_OFF = 27  # added to the Omega measurement (operating speed of a linear plant)
C_L1 = 28  # observer gains (yaw rate, disturbance)
C_L2 = 29
C_FS_MIN = 30  # smallest breakaway torque tried, N m at the contact
C_COMP = 31  # 1: friction compensation on
C_ANG = 32  # complementary filter gain of the roll and pitch estimates, per sample
C_KR = 33  # roll-rate observer gain, per sample
C_FS_UP = 34  # samples stuck while pushing before the breakaway estimate is raised
C_REC_REL = 35  # release factor of the recovery mode per sample
C_HEAD_SHARE = 36  # share of the peak torque the heading error or its integral may ask
C_I_ETA = 37  # measurement index of eta_dot (-1: not measured)
C_NW = 38  # gear ratios: wheel motor shaft speed n_w (Omega - theta_dot),
C_NT = 39  # turntable motor shaft speed -n_t eta_dot
C_WMAX_W = 40  # top (no-load) shaft speeds the commands respect, rad/s (0: none)
C_WMAX_T = 41
C_DUMP_ON = 42  # |turntable shaft speed| / top speed above which a stuck wheel dumps (0: off)
C_DUMP_RATE = 43  # rise of the dump torque per sample while the wheel stays stuck, N m
C_DUMP_CAP_UP = 44  # recovery of the dump cap per sample towards the peak, N m
C_DUMP_SLIP_N = 45  # samples of yaw the way a dump pushes that count as breaking loose
C_HEAD_RATE = 46  # largest change of the heading reference per sample, rad (0: none)
C_DUMP_CAP_FRAC = 47  # a dump's cap after it broke the wheel loose / the torque that did
C_DUMP_SLIP_RATE = 48  # |yaw rate| beyond which a dump counts as slipping, rad/s
C_DUMP_HELD = 49  # 1: the slip test reads the whole held torque, 0: the dump's own only
C_HOP = 50  # largest heading hop, rad (0: no hops)
C_HOP_DONE = 51  # |psi - hop target| within which a hop counts as reached, rad
C_HOP_READY = 52  # next hop once |turntable shaft speed| / top speed is below this
HEADER = 54
NKL = len(LATERAL_STATES)  # 6 lateral gains per knot
NYM = 7  # model rows per knot: a_pd, a_yy, b_t, b_f (yaw), r_phi, r_yaw, r_t (roll)
NLON = len(LONGITUDINAL_STATES)  # 5 longitudinal gains
# body: log knots (nk), lateral gains (nk x 6), recovery gains (nk x 6), model rows
# (nk x 7), longitudinal gain (5)

# ---- state z
STATE_NAMES: tuple[str, ...] = (
    "wheel_speed_estimate",  # W_hat, rad/s
    "a_w",  # modelled wheel motor torque, N m
    "a_t",  # modelled turntable motor torque, N m
    "int_e_psi",  # integral of the heading error, rad s
    "int_e_Omega",  # integral of the speed error, rad
    "psi_dot_hat",  # observed yaw rate, rad/s
    "yaw_disturbance",  # d, rad/s^2
    "kinematic_friction",  # F_k estimate, N m at the contact
    "breakaway_friction",  # F_s estimate, N m at the contact
    "stuck_samples",  # consecutive samples stuck while pushing
    "recovery",  # 0 normal .. 1 roll only
    "friction_command",  # compensation torque this sample, N m (motor)
    "phi_hat",  # roll estimate (rate gyro integrated, pulled towards the inclinometer), rad
    "theta_hat",  # pitch estimate, likewise, rad
    "phi_dot_pred",  # roll-rate prediction for this sample (A.14 roll row), rad/s
    "dump_torque",  # momentum-dump braking torque level, N m (motor)
    "dump_cap",  # largest dump torque that has not broken the wheel loose, N m (motor)
    "dump_slip_samples",  # consecutive samples of yaw the way the dump pushes
    "heading_reference",  # psi_c slew-limited, rad
)
"""The controller's states, in order."""
(Z_W, Z_AW, Z_AT, Z_IPSI, Z_IOM, Z_YAW, Z_D, Z_FK, Z_FS, Z_STUCK, Z_REC, Z_UF, Z_PHI, Z_TH,
 Z_PD, Z_DMP, Z_DCAP, Z_DSLIP, Z_PSIR) = range(19)
NZ = len(STATE_NAMES)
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


@nb.njit(cache=True, nogil=True, error_model="numpy")
def robust_kernel(t, z, y, r, c, u):  # pragma: no cover - compiled
    """One sample of the robust controller (layouts: module constants)."""
    for j in range(u.size):
        u[j] = 0.0
    T = c[C_T]
    nk = int(c[C_NK])
    o_k = HEADER
    o_lat = o_k + nk
    o_rec = o_lat + nk * NKL
    o_ym = o_rec + nk * NKL
    o_lon = o_ym + nk * NYM
    psi_c = r[0]
    om_c = r[1]
    om = y[int(c[C_I_OM])] + c[C_OM_OFF]
    th_d = y[int(c[C_I_TD])]
    ph_d_meas = y[int(c[C_I_PD])]
    # roll and pitch: the rate gyro integrated, pulled towards the inclinometer
    ka = c[C_ANG] if t > 0.0 else 1.0  # the first sample starts from the inclinometers
    ph = z[Z_PHI] + ka * (y[int(c[C_I_PHI])] - z[Z_PHI])
    th = z[Z_TH] + ka * (y[int(c[C_I_TH])] - z[Z_TH])
    z[Z_TH] = th + T * th_d
    yaw = y[int(c[C_I_YAW])]
    psi = y[int(c[C_I_PSI])]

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
    K = np.empty(NKL)
    Kr = np.empty(NKL)
    for j in range(NKL):
        k0 = c[o_lat + i0 * NKL + j]
        k1 = c[o_lat + (i0 + 1) * NKL + j]
        K[j] = k0 + f * (k1 - k0)
        k0 = c[o_rec + i0 * NKL + j]
        k1 = c[o_rec + (i0 + 1) * NKL + j]
        Kr[j] = k0 + f * (k1 - k0)
    ym = np.empty(NYM)
    for j in range(NYM):
        m0 = c[o_ym + i0 * NYM + j]
        m1 = c[o_ym + (i0 + 1) * NYM + j]
        ym[j] = m0 + f * (m1 - m0)
    a_pd, a_yy, b_t, b_f = ym[0], ym[1], ym[2], ym[3]
    r_phi, r_yaw, r_t = ym[4], ym[5], ym[6]
    kr = c[C_KR] if t > 0.0 else 1.0
    ph_d = z[Z_PD] + kr * (ph_d_meas - z[Z_PD])
    z[Z_PHI] = ph + T * ph_d

    # 2. yaw observer (prediction made last sample, corrected now) and friction level
    inn = yaw - z[Z_YAW]
    yaw_hat = z[Z_YAW] + c[C_L1] * inn
    d_hat = z[Z_D] + c[C_L2] * inn / T
    fmax = c[C_F_MAX]
    stuck = abs(yaw_hat) < c[C_THR]
    fk = z[Z_FK]
    if not stuck and abs(yaw_hat) > 2.0 * c[C_THR] and b_f != 0.0:
        level = -(d_hat / b_f) * _sgn(yaw_hat)  # friction opposes the yaw rate (6.2)
        fk += c[C_FGAIN] * (_clip(level, 0.0, fmax) - fk)
    z[Z_FK] = fk
    fs = max(z[Z_FS], c[C_FS_RATIO] * fk, c[C_FS_MIN])

    # 3. lateral loop, heading terms faded in recovery
    ie = int(c[C_I_ETA])
    w_t = -c[C_NT] * y[ie] if ie >= 0 else 0.0  # turntable motor shaft speed
    if c[C_HEAD_RATE] > 0.0 or c[C_HOP] > 0.0:
        # the heading reference moves towards psi_c in hops or at a set rate: a step would
        # first kick the body the wrong way at the peak torque (the roll lean a turn
        # needs), and a slow turn slips for long, each spinning the turntable up
        if t > 0.0:
            dr = _wrap(psi_c - z[Z_PSIR])
            if c[C_HOP] > 0.0:
                # the next hop once the last is reached and a dump has slowed the turntable
                if (abs(w_t) < c[C_HOP_READY] * c[C_WMAX_T]
                        and abs(_wrap(psi - z[Z_PSIR])) < c[C_HOP_DONE]):
                    z[Z_PSIR] += _clip(dr, -c[C_HOP], c[C_HOP])
            else:
                z[Z_PSIR] += _clip(dr, -c[C_HEAD_RATE], c[C_HEAD_RATE])
        else:
            z[Z_PSIR] = psi_c
        psi_c = z[Z_PSIR]
    e = _wrap(psi - psi_c)
    # saturation-aware heading loop: its error and integral are clipped where they alone
    # would ask for a set fraction of the peak torque
    lim_t = c[C_LIM_T]
    emax = c[C_EPSI_MAX]
    if K[3] != 0.0:
        emax = min(emax, c[C_HEAD_SHARE] * lim_t / abs(K[3]))
    imax = c[C_IPSI_MAX]
    if K[4] != 0.0:
        imax = min(imax, c[C_HEAD_SHARE] * lim_t / abs(K[4]))
    clipped = abs(e) > emax
    e = _clip(e, -emax, emax)
    z[Z_IPSI] = _clip(z[Z_IPSI], -imax, imax)
    x6 = (ph_d, ph, yaw, e, z[Z_IPSI], z[Z_AT])
    un = 0.0  # riding gains
    ur = 0.0  # recovery gains (torque-limited design, heading ignored)
    for j in range(NKL):
        un -= K[j] * x6[j]
        if j < 3 or j == 5:
            ur -= Kr[j] * x6[j]
    # recovery: entered on a large roll,
    # left slowly (release factor C_REC_REL per sample, from the design's recovery_release)
    lo, hi = c[C_REC_LO], c[C_REC_HI]
    want = _clip((abs(ph) - lo) / (hi - lo), 0.0, 1.0)
    rec = z[Z_REC]
    rec = want if want > rec else rec + (want - rec) * c[C_REC_REL]
    z[Z_REC] = rec
    ul = (1.0 - rec) * un + rec * ur

    # 4. friction compensation (motor torque per contact torque: b_f / b_t)
    ratio = b_f / b_t if b_t != 0.0 else 0.0
    uf = 0.0
    if c[C_COMP] != 0.0:
        if not stuck:
            uf = fk * _sgn(yaw_hat) * ratio
            z[Z_STUCK] = 0.0
        else:
            # a stuck contact holds whatever it can: push through only for a real request
            req = abs(ul / ratio) if ratio != 0.0 else 0.0
            if req > c[C_BRK_FRAC] * fs:
                uf = _sgn(ul) * fs * abs(ratio)
                z[Z_STUCK] += 1.0
                if z[Z_STUCK] >= c[C_FS_UP]:
                    fs = min(1.2 * fs, fmax)  # the push did not release it: raise F_s
                    z[Z_STUCK] = 0.0
            else:
                z[Z_STUCK] = 0.0
    z[Z_FS] = max(fs * (1.0 - T), c[C_FS_MIN])  # decay towards the prior
    # momentum dump: while the contact holds the yaw, brake a fast turntable; the floor
    # takes the reaction as long as it stays below the stiction, which is found by raising
    # the braking torque until the wheel slips the way the reaction pushes it (then the
    # dump stops and its cap drops below the torque the contact held when it slipped, the
    # loop's share included). While dumping, requests that would drive the turntable
    # further are dropped: the stuck contact would hold them anyway.
    ud = 0.0
    wmax_t = c[C_WMAX_T]
    if c[C_DUMP_ON] > 0.0 and wmax_t > 0.0:
        cap = z[Z_DCAP]
        lvl = z[Z_DMP]
        spd = abs(w_t) / wmax_t
        push = -_sgn(w_t) * b_t  # sign of the body's yaw acceleration a dump causes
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
            if uf * w_t > 0.0:
                uf = 0.0
            if ul * w_t > 0.0:
                ul = 0.0
            elif whole:
                mag = max(min(mag, cap - abs(ul)), 0.0)  # the cap bounds the whole held torque
            ud = -_sgn(w_t) * mag
        else:
            if quiet:
                cap = min(cap + c[C_DUMP_CAP_UP], lim_t)
            lvl = 0.0
        z[Z_DMP] = lvl
        z[Z_DCAP] = cap
    # the command on the turntable motor's torque-speed line at its measured shaft speed
    ut = _on_speed_line(ul + uf + ud, lim_t, w_t, c[C_WMAX_T])
    z[Z_UF] = uf
    if abs(ul + uf) < lim_t and ut == ul + uf + ud and rec < 0.05 and not clipped:
        # conditional integration
        z[Z_IPSI] = _clip(z[Z_IPSI] + T * e, -imax, imax)

    # 5. longitudinal loop
    eo = _clip(om - om_c, -c[C_EOM_MAX], c[C_EOM_MAX])
    x5 = (eo, th_d, th, z[Z_IOM], z[Z_AW])
    uw = 0.0
    for j in range(NLON):
        uw -= c[o_lon + j] * x5[j]
    lim_w = c[C_LIM_W]
    uwc = _on_speed_line(uw, lim_w, c[C_NW] * (om - th_d), c[C_WMAX_W])
    if abs(uw) < lim_w and uwc == uw:
        z[Z_IOM] = _clip(z[Z_IOM] + T * eo, -c[C_IOM_MAX], c[C_IOM_MAX])

    # 6. commands, motor models, observer prediction for the next sample
    u[int(c[C_O_W])] = uwc
    u[int(c[C_O_T])] = ut
    z[Z_AW] = c[C_LAG_W] * z[Z_AW] + (1.0 - c[C_LAG_W]) * uwc
    a_t_now = z[Z_AT]
    z[Z_AT] = c[C_LAG_T] * z[Z_AT] + (1.0 - c[C_LAG_T]) * ut
    a_mid = 0.5 * (a_t_now + z[Z_AT])
    z[Z_YAW] = yaw_hat + T * (a_pd * ph_d + a_yy * yaw_hat + b_t * a_mid + d_hat)
    z[Z_PD] = ph_d + T * (r_phi * ph + r_yaw * yaw_hat + r_t * a_mid)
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
        for k, s in zip((C_I_OM, C_I_TD, C_I_TH, C_I_PD, C_I_PHI, C_I_YAW, C_I_PSI), need,
                        strict=True):  # fmt: skip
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
        for k, top in ((C_WMAX_W, d.motors.wheel_speed_max),
                       (C_WMAX_T, d.motors.turntable_speed_max)):  # fmt: skip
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
        z0 = np.zeros(NZ)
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
