"""The robust controller's compiled step on hand-built inputs, each output worked by hand.

The kernel ``robust_kernel(t, z, y, r, c, u)`` is called directly on a constant vector
written here entry by entry (small round numbers, a three-knot schedule), on measurements
in a permuted order and on chosen controller states, so that every mode's output can be
computed by hand: the longitudinal loop and its saturation, the torque-speed lines, the
schedule lookup in log wheel speed, the roll and yaw estimates, the friction estimate and
its compensation (slipping, stuck, breakaway raised), the saturation-aware heading loop,
recovery mode, the slewed and hopping heading reference and the momentum dump. The last
block checks ``RobustController.constants`` / ``bind`` on real designs.

References
----------
Thesis 2.2.1 (motor lags), 4.8.2 (heading loop), 5.3 (gains looked up at the wheel speed),
6.2 and 6.5 (yaw friction, its estimate and compensation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from unicyclist.controllers import robust as rb
from unicyclist.controllers.robust import NZ, STATE_NAMES, RobustController, robust_kernel
from unicyclist.design.auto import auto_design
from unicyclist.errors import ControllerError
from unicyclist.params import motor_preset, preset
from unicyclist.sim import plants

# measurements in a permuted order; slot 8 is no state (it holds a value that a wrong
# index would read)
Y = {
    "eta_dot": 0,
    "theta_dot": 1,
    "theta": 2,
    "Omega": 3,
    "phi": 4,
    "phi_dot": 5,
    "psi": 6,
    "psi_dot": 7,
}
SPARE = -7.0
KNOTS = (0.1, 1.0, 10.0)
BASE = {
    "T": 0.01,
    "I_OM": Y["Omega"],
    "I_TD": Y["theta_dot"],
    "I_TH": Y["theta"],
    "I_PD": Y["phi_dot"],
    "I_PHI": Y["phi"],
    "I_YAW": Y["psi_dot"],
    "I_PSI": Y["psi"],
    "O_W": 2,
    "O_T": 0,
    "LIM_W": 2.0,
    "LIM_T": 1.0,
    "LAG_W": 0.5,
    "LAG_T": 0.25,
    "EPSI_MAX": 0.3,
    "IPSI_MAX": 0.2,
    "EOM_MAX": 5.0,
    "IOM_MAX": 1.0,
    "WFILT": 0.5,
    "THR": 0.1,
    "FGAIN": 0.5,
    "FS_RATIO": 1.5,
    "BRK_FRAC": 0.5,
    "REC_LO": 0.2,
    "REC_HI": 0.4,
    "F_MAX": 3.0,
    "OM_OFF": 0.0,
    "L1": 0.5,
    "L2": 0.25,
    "FS_MIN": 0.05,
    "COMP": 1.0,
    "ANG": 0.5,
    "KR": 0.5,
    "FS_UP": 3.0,
    "REC_REL": 0.1,
    "HEAD_SHARE": 0.5,
    "I_ETA": Y["eta_dot"],
    "NW": 2.0,
    "NT": 2.5,
}
# a yaw model with the yaw acceleration per contact torque b_f = -2 b_t (ratio -2)
YM = (0.5, -0.2, 2.0, -4.0, 9.0, 0.3, -1.5)
Z = {n: k for k, n in enumerate(STATE_NAMES)}


def consts(lat=None, rec=None, ym=None, lon=None, knots=KNOTS, **header):
    """The constant vector: header entries by name (``C_`` dropped), then the body."""
    nk = len(knots)
    h = np.zeros(rb.HEADER)
    h[rb.C_NK] = nk
    for k, v in {**BASE, **header}.items():
        h[getattr(rb, "C_" + k)] = v

    def rows(v, n):
        a = np.zeros((nk, n)) if v is None else np.asarray(v, dtype=float)
        return np.broadcast_to(a, (nk, n)).ravel()

    body = [np.log(knots), rows(lat, 6), rows(rec, 6), rows(ym, 7), rows(lon, 5)]
    return np.ascontiguousarray(np.concatenate([h, *body]))


def step(c, t=1.0, r=(0.0, 0.0), z=None, **y):
    """One call of the kernel; returns the next state and the commands (3 slots)."""
    zz = np.zeros(NZ)
    for k, v in (z or {}).items():
        zz[Z[k]] = v
    yy = np.zeros(9)
    yy[8] = SPARE
    for k, v in y.items():
        yy[Y[k]] = v
    u = np.full(3, np.nan)
    robust_kernel(float(t), zz, yy, np.asarray(r, dtype=float), c, u)
    return zz, u


def approx(v):
    return pytest.approx(v, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------- small helpers


def test_helpers_clip_sign_wrap():
    assert rb._clip(2.0, -1.0, 1.0) == 1.0 and rb._clip(-2.0, -1.0, 1.0) == -1.0
    assert rb._clip(0.5, -1.0, 1.0) == 0.5
    assert (rb._sgn(3.0), rb._sgn(-0.1), rb._sgn(0.0)) == (1.0, -1.0, 0.0)
    assert (rb._sgn(0.5), rb._sgn(-3.0)) == (1.0, -1.0)
    assert rb._wrap(math.pi) == -math.pi and rb._wrap(-math.pi) == -math.pi
    assert rb._wrap(7.0) == approx(7.0 - 2 * math.pi)
    assert rb._wrap(-7.0) == approx(-7.0 + 2 * math.pi)
    assert rb._wrap(0.25) == 0.25


@pytest.mark.parametrize(
    ("v", "w", "w_max", "want"),
    [
        (1.8, 5.0, 20.0, 1.5),  # driving: peak (1 - |w| / w_max) = 2 (1 - 1/4)
        (-1.8, -5.0, 20.0, -1.5),
        (1.0, 5.0, 20.0, 1.0),  # below the line
        (1.8, -5.0, 20.0, 1.8),  # braking: only the peak
        (-3.0, 5.0, 20.0, -2.0),
        (3.0, 0.0, 20.0, 2.0),  # at rest: the peak
        (1.0, 29.0, 20.0, 0.0),  # beyond the top speed: no drive at all
        (1.8, 5.0, 0.0, 1.8),  # no top speed: peak only
        (2.5, 5.0, 0.0, 2.0),
        (1.5, 0.5, 1.0, 1.0),  # a top speed of 1 rad/s: line at 2 (1 - 0.5)
        (0.9, 1.0, 1.25, 0.4),
    ],
)
def test_torque_speed_line(v, w, w_max, want):
    assert rb._on_speed_line(v, 2.0, w, w_max) == approx(want)


# ---------------------------------------------------------------- longitudinal loop

LON = (0.1, 0.2, 0.3, 0.4, 0.5)


@pytest.mark.parametrize(("omega", "offset"), [(3.0, 0.0), (2.0, 1.0)])
def test_longitudinal_loop_and_command_slots(omega, offset):
    c = consts(lon=LON, OM_OFF=offset)
    z, u = step(
        c,
        r=(0.0, 1.0),
        Omega=omega,
        theta_dot=0.5,
        theta=0.2,
        z={"theta_hat": 0.1, "int_e_Omega": 0.3, "a_w": 0.4, "wheel_speed_estimate": 1.0},
    )
    th = 0.1 + 0.5 * (0.2 - 0.1)  # complementary filter: 0.15
    uw = -(0.1 * 2.0 + 0.2 * 0.5 + 0.3 * th + 0.4 * 0.3 + 0.5 * 0.4)
    assert u[2] == approx(uw)  # wheel command in its slot
    assert u[0] == 0.0 and u[1] == 0.0  # turntable idle, the undriven input zeroed
    assert z[Z["int_e_Omega"]] == approx(0.3 + 0.01 * 2.0)
    assert z[Z["a_w"]] == approx(0.5 * 0.4 + 0.5 * uw)
    assert z[Z["theta_hat"]] == approx(th + 0.01 * 0.5)
    assert z[Z["wheel_speed_estimate"]] == approx(0.5 * 1.0 + 0.5 * 3.0)


@pytest.mark.parametrize(
    ("omega", "om_c", "i0", "want_u", "want_i"),
    [(10.0, 1.0, 0.98, -0.5, 1.0), (-10.0, 0.0, -0.98, 0.5, -1.0)],
)
def test_speed_error_clip_and_integral_clamp(omega, om_c, i0, want_u, want_i):
    c = consts(lon=(0.1, 0, 0, 0, 0))
    z, u = step(c, r=(0.0, om_c), Omega=omega, z={"int_e_Omega": i0})
    assert u[2] == approx(want_u)  # the error clipped at 5 rad/s
    assert z[Z["int_e_Omega"]] == approx(want_i)  # clamped at 1 rad


@pytest.mark.parametrize(
    ("om_c", "want_u", "integrates"),
    [(3.0, 2.0, False), (4.0, 2.0, False), (-2.0, -2.0, False), (2.9, 1.9, True)],
)
def test_saturated_speed_loop_freezes_its_integral(om_c, want_u, integrates):
    c = consts(lon=(1.0, 0, 0, 0, 0))
    z, u = step(c, r=(0.0, om_c), Omega=1.0, z={"int_e_Omega": 0.3})
    assert u[2] == approx(want_u)  # at exactly the peak (om_c = 3) too: no integration
    want_i = 0.3 + 0.01 * (1.0 - om_c) if integrates else 0.3
    assert z[Z["int_e_Omega"]] == approx(want_i)


@pytest.mark.parametrize(
    ("omega", "om_c", "w_max", "want_u", "integrates"),
    [
        (3.0, 4.8, 20.0, 1.5, False),  # shaft 2 (3 - 0.5) = 5 of 20: line at 1.5
        (3.0, 4.0, 20.0, 1.0, True),
        (3.0, -0.5, 20.0, -2.0, False),  # braking: peak only
        (15.0, 16.0, 20.0, 0.0, False),  # shaft 29 beyond the top speed
        (3.0, 4.8, 0.0, 1.8, True),  # no top speed
    ],
)
def test_wheel_command_on_its_torque_speed_line(omega, om_c, w_max, want_u, integrates):
    c = consts(lon=(1.0, 0, 0, 0, 0), WMAX_W=w_max)
    z, u = step(c, r=(0.0, om_c), Omega=omega, theta_dot=0.5, z={"int_e_Omega": 0.3})
    assert u[2] == approx(want_u)
    want_i = 0.3 + 0.01 * (omega - om_c) if integrates else 0.3
    assert z[Z["int_e_Omega"]] == approx(want_i)


def test_each_motor_on_its_own_top_speed():
    # wheel top speed 20 rad/s, turntable's 10: the wheel's line at shaft 5 is 1.5 N m
    c = consts(lon=(1.0, 0, 0, 0, 0), WMAX_W=20.0, WMAX_T=10.0)
    _, u = step(c, r=(0.0, 4.8), Omega=3.0, theta_dot=0.5)
    assert u[2] == approx(1.5)
    # ... and the turntable's at shaft 5 is 0.5 N m
    c = consts(lat=(0, 0, 0, 2.0, 0, 0), COMP=0.0, HEAD_SHARE=10.0, WMAX_W=20.0, WMAX_T=10.0)
    _, u = step(c, psi=-0.3, eta_dot=-2.0)
    assert u[0] == approx(0.5)


# ---------------------------------------------------------------- schedule lookup

LAT = (
    (0.1, 0.2, 0.3, 0.4, 0.5, 0.6),
    (0.2, 0.3, 0.5, 0.7, 1.1, 1.3),
    (0.4, 0.1, 0.6, 0.2, 0.8, 0.3),
)
REC = (
    (1.0, 2.0, 3.0, 9.0, 9.0, 4.0),
    (2.0, 1.0, 5.0, 9.0, 9.0, 1.0),
    (3.0, 3.0, 1.0, 9.0, 9.0, 2.0),
)
YMS = (
    (0.5, -0.2, 2.0, -4.0, 9.0, 0.3, -1.5),
    (1.0, -0.4, 3.0, -5.0, 7.0, 0.6, -2.5),
    (0.2, -0.1, 1.0, -3.0, 5.0, 0.1, -0.5),
)


def _interp(w, rows):
    """Rows interpolated linearly in log wheel speed, held at the end knots (numpy)."""
    lw = math.log(max(abs(w), 1e-9))
    a = np.asarray(rows)
    return np.array([np.interp(lw, np.log(KNOTS), a[:, j]) for j in range(a.shape[1])])


@pytest.mark.parametrize(
    "w", [0.05, math.sqrt(0.1), 0.5, 1.0, math.sqrt(10.0), 50.0, -math.sqrt(10.0), 0.0]
)
def test_gains_and_models_are_looked_up_at_the_estimated_wheel_speed(w):
    c = consts(lat=LAT, rec=REC, ym=YMS, COMP=0.0, LIM_T=100.0)
    z0 = {"wheel_speed_estimate": w, "psi_dot_hat": 0.0, "int_e_psi": 0.02, "a_t": 0.1}
    y = dict(Omega=w, phi_dot=0.2, phi=0.04, psi_dot=0.6, psi=0.05)
    z, u = step(c, z=z0, **y)
    assert z[Z["wheel_speed_estimate"]] == approx(w)
    # phi_dot, phi, yaw rate (the gyro's), e, int e, a_t
    x6 = np.array([0.1, 0.02, 0.6, 0.05, 0.02, 0.1])
    K = _interp(w, LAT)
    assert u[0] == pytest.approx(-K @ x6, rel=1e-9)
    # the observer's predictions for the next sample use the yaw and roll rows
    a_pd, a_yy, b_t, _, r_phi, r_yaw, r_t = _interp(w, YMS)
    a_mid = 0.5 * (0.1 + (0.25 * 0.1 + 0.75 * u[0]))
    d_hat = 0.25 * 0.6 / 0.01
    assert z[Z["psi_dot_hat"]] == pytest.approx(
        0.3 + 0.01 * (a_pd * 0.1 + a_yy * 0.3 + b_t * a_mid + d_hat), rel=1e-9
    )
    assert z[Z["phi_dot_pred"]] == pytest.approx(
        0.1 + 0.01 * (r_phi * 0.02 + r_yaw * 0.3 + r_t * a_mid), rel=1e-9
    )
    # roll beyond the second level: the recovery gains alone, heading columns unused
    z, u = step(c, z=z0, **{**y, "phi": 1.0})
    Kr = _interp(w, REC)
    xr = np.array([0.1, 0.5, 0.6, 0.0, 0.0, 0.1])
    assert u[0] == pytest.approx(-Kr @ xr, rel=1e-9)
    assert z[Z["recovery"]] == 1.0


# ---------------------------------------------------------------- estimates


def test_first_sample_starts_from_the_sensors():
    c = consts(HEAD_RATE=0.05)
    z, _ = step(
        c,
        t=0.0,
        r=(1.0, 0.0),
        Omega=3.0,
        theta_dot=0.5,
        theta=0.2,
        phi=0.04,
        phi_dot=0.3,
        z={
            "theta_hat": 0.9,
            "phi_hat": 0.9,
            "phi_dot_pred": 0.9,
            "wheel_speed_estimate": 9.0,
            "heading_reference": 0.2,
        },
    )
    assert z[Z["theta_hat"]] == approx(0.2 + 0.01 * 0.5)
    assert z[Z["phi_hat"]] == approx(0.04 + 0.01 * 0.3)
    assert z[Z["wheel_speed_estimate"]] == 3.0
    assert z[Z["heading_reference"]] == 1.0  # no slew at the start


def test_roll_and_pitch_estimates_later_samples():
    c = consts()
    z, _ = step(
        c,
        theta_dot=0.5,
        theta=0.2,
        phi=0.04,
        phi_dot=0.3,
        z={"theta_hat": 0.1, "phi_hat": 0.02, "phi_dot_pred": 0.1},
    )
    assert z[Z["theta_hat"]] == approx(0.15 + 0.01 * 0.5)
    assert z[Z["phi_hat"]] == approx(0.03 + 0.01 * 0.2)


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_yaw_observer_friction_estimate_and_slip_compensation(s):
    c = consts(ym=YM, LIM_T=10.0)
    z0 = {
        "psi_dot_hat": 0.4 * s,
        "yaw_disturbance": 1.0 * s,
        "kinematic_friction": 1.0,
        "stuck_samples": 2.0,
        "a_t": 0.2,
        "phi_dot_pred": 0.1,
        "phi_hat": 0.02,
    }
    z, u = step(c, z=z0, psi_dot=0.6 * s, phi_dot=0.3, phi=0.04)
    yaw_hat = 0.5 * s  # 0.4 + 0.5 (0.6 - 0.4)
    d_hat = (1.0 + 0.25 * 0.2 / 0.01) * s  # 6
    fk = 1.0 + 0.5 * (1.5 - 1.0)  # level -(d / b_f) sgn = 1.5
    uf = fk * s * (-2.0)  # F_k sign(psi_dot) b_f / b_t
    assert z[Z["kinematic_friction"]] == approx(fk)
    assert z[Z["breakaway_friction"]] == approx(1.5 * fk * (1 - 0.01))
    assert z[Z["stuck_samples"]] == 0.0
    assert u[0] == approx(uf) and z[Z["friction_command"]] == approx(uf)
    a_t = 0.25 * 0.2 + 0.75 * uf
    assert z[Z["a_t"]] == approx(a_t)
    a_mid = 0.5 * (0.2 + a_t)
    assert z[Z["psi_dot_hat"]] == approx(
        yaw_hat + 0.01 * (0.5 * 0.2 - 0.2 * yaw_hat + 2.0 * a_mid + d_hat)
    )
    assert z[Z["phi_dot_pred"]] == approx(0.2 + 0.01 * (9.0 * 0.03 + 0.3 * yaw_hat - 1.5 * a_mid))
    assert z[Z["yaw_disturbance"]] == approx(d_hat)
    assert z[Z["phi_hat"]] == approx(0.03 + 0.01 * 0.2)


@pytest.mark.parametrize(("d", "want_fk"), [(20.0, 1.0 + 0.5 * (3.0 - 1.0)), (-20.0, 0.5)])
def test_friction_level_is_bounded(d, want_fk):
    c = consts(ym=YM, LIM_T=10.0)
    z, _ = step(
        c, z={"psi_dot_hat": 0.5, "yaw_disturbance": d, "kinematic_friction": 1.0}, psi_dot=0.5
    )
    assert z[Z["kinematic_friction"]] == approx(want_fk)  # level clipped to [0, 3]


def test_friction_level_only_updates_well_above_the_threshold():
    # observed yaw rate exactly twice the threshold: slipping, but no update
    c = consts(ym=YM, LIM_T=10.0)
    z, u = step(
        c, z={"psi_dot_hat": 0.2, "yaw_disturbance": 6.0, "kinematic_friction": 1.0}, psi_dot=0.2
    )
    assert z[Z["kinematic_friction"]] == 1.0
    assert u[0] == approx(-2.0)  # slipping: the level compensated
    # exactly at the threshold: still slipping (stuck is strictly below)
    z, u = step(c, z={"psi_dot_hat": 0.1, "kinematic_friction": 1.0}, psi_dot=0.1)
    assert u[0] == approx(-2.0)


def test_friction_level_updates_beyond_twice_the_threshold():
    c = consts(ym=YM, LIM_T=10.0)
    z, _ = step(
        c, z={"psi_dot_hat": 0.25, "yaw_disturbance": 6.0, "kinematic_friction": 1.0}, psi_dot=0.25
    )
    assert z[Z["kinematic_friction"]] == approx(1.0 + 0.5 * (1.5 - 1.0))


def test_heading_integral_runs_beside_the_compensation():
    # slipping: u_f = 0.1 F_k * (-2) = -0.2; the loop asks 0.25, together 0.05 of 0.3 N m
    c = consts(ym=YM, lat=(0, 0, 0, 1.0, 0, 0), LIM_T=0.3, HEAD_SHARE=10.0)
    z0 = {"psi_dot_hat": 0.5, "yaw_disturbance": 0.4, "kinematic_friction": 0.1}
    z, u = step(c, z=z0, psi_dot=0.5, psi=-0.25)
    assert z[Z["friction_command"]] == approx(-0.2)
    assert u[0] == approx(0.25 - 0.2)
    assert z[Z["int_e_psi"]] == approx(-0.0025)


UNIT_YM = (0.5, -0.2, 1.0, 1.0, 9.0, 0.3, -1.5)  # b_t = b_f = 1: ratio 1


def test_friction_estimate_and_compensation_with_unit_model_entries():
    c = consts(ym=UNIT_YM, LIM_T=10.0)
    z0 = {"psi_dot_hat": 0.5, "yaw_disturbance": -2.0, "kinematic_friction": 1.0}
    z, u = step(c, z=z0, psi_dot=0.5)
    assert z[Z["kinematic_friction"]] == approx(1.5)  # level -(-2 / 1) = 2
    assert u[0] == approx(1.5)
    # stuck: a push of F_s = 1.5 F_k for a request of 2 N m
    c = consts(ym=UNIT_YM, lat=KPD, LIM_T=10.0)
    z, u = step(c, z={"kinematic_friction": 1.0}, phi_dot=4.0)
    assert z[Z["friction_command"]] == approx(-1.5) and u[0] == approx(-3.5)
    assert z[Z["stuck_samples"]] == 1.0


def test_no_friction_update_or_compensation_without_a_contact_model():
    ym = (0.5, -0.2, 2.0, 0.0, 9.0, 0.3, -1.5)  # b_f = 0
    c = consts(ym=ym, LIM_T=10.0)
    z, u = step(
        c, z={"psi_dot_hat": 0.5, "yaw_disturbance": 6.0, "kinematic_friction": 1.0}, psi_dot=0.5
    )
    assert z[Z["kinematic_friction"]] == 1.0 and u[0] == 0.0
    ym = (0.5, -0.2, 0.0, -4.0, 9.0, 0.3, -1.5)  # b_t = 0: no ratio
    c = consts(ym=ym, lat=(1.0, 0, 0, 0, 0, 0), LIM_T=10.0)
    z, u = step(c, z={"kinematic_friction": 1.0}, phi_dot=4.0)  # stuck, a big request
    assert u[0] == approx(-2.0) and z[Z["stuck_samples"]] == 0.0


# ---------------------------------------------------------------- stuck wheel: breakaway

KPD = (1.0, 0, 0, 0, 0, 0)  # u_t = -phi_dot (estimate = half the gyro reading here)


@pytest.mark.parametrize(
    ("gyro", "z_fs", "n0", "want_uf", "want_n", "want_fs"),
    [
        (2.0, 0.0, 1.0, 0.0, 0.0, 1.5),  # asks 1 N m: 0.5 at the contact < 0.5 * 1.5
        (3.0, 0.0, 1.0, 0.0, 0.0, 1.5),  # exactly the fraction: no push
        (4.0, 0.0, 0.0, -3.0, 1.0, 1.5),  # push with F_s = 1.5 F_k: 1.5 * |b_f / b_t|
        (-4.0, 0.0, 0.0, 3.0, 1.0, 1.5),
        (4.0, 0.0, 1.0, -3.0, 2.0, 1.5),
        (4.0, 0.0, 2.0, -3.0, 0.0, 1.8),  # third push in a row: F_s raised by 20 %
        (8.0, 2.9, 2.0, -5.8, 0.0, 3.0),  # ... up to the bound
    ],
)
def test_stuck_wheel_breakaway(gyro, z_fs, n0, want_uf, want_n, want_fs):
    c = consts(ym=YM, lat=KPD, LIM_T=10.0)
    z0 = {"kinematic_friction": 1.0, "breakaway_friction": z_fs, "stuck_samples": n0}
    z, u = step(c, z=z0, phi_dot=gyro)
    ul = -0.5 * gyro
    assert z[Z["friction_command"]] == approx(want_uf)
    assert u[0] == approx(ul + want_uf)
    assert z[Z["stuck_samples"]] == want_n
    assert z[Z["breakaway_friction"]] == approx(want_fs * (1 - 0.01))
    assert z[Z["kinematic_friction"]] == 1.0  # no update while stuck


def test_breakaway_floor_and_compensation_off():
    c = consts(ym=YM, lat=KPD, LIM_T=10.0)
    z, _ = step(c, z={"breakaway_friction": 0.0})
    assert z[Z["breakaway_friction"]] == 0.05  # F_s never below its floor
    c = consts(ym=YM, lat=KPD, LIM_T=10.0, COMP=0.0)
    z, u = step(c, z={"kinematic_friction": 1.0, "stuck_samples": 1.0}, phi_dot=4.0)
    assert u[0] == approx(-2.0) and z[Z["friction_command"]] == 0.0
    assert z[Z["stuck_samples"]] == 1.0
    z, u = step(c, z={"kinematic_friction": 1.0, "psi_dot_hat": 0.5}, psi_dot=0.5)
    assert u[0] == 0.0  # slipping, compensation off


# ---------------------------------------------------------------- heading loop

KH = (0.0, 0.0, 0.0, 1.0, 0.5, 0.0)


@pytest.mark.parametrize(
    ("psi", "psi_c", "want_u", "want_i"),
    [
        (0.1, 0.0, -(0.1 + 0.025), 0.05 + 0.01 * 0.1),
        (0.3, 0.0, -(0.3 + 0.025), 0.05 + 0.01 * 0.3),  # exactly at the clip: integrates
        (0.5, 0.0, -(0.3 + 0.025), 0.05),  # clipped: the integral waits
        (-0.5, 0.0, 0.3 - 0.025, 0.05),
        (3.0, -3.0, -(6.0 - 2 * math.pi) - 0.025, 0.05 + 0.01 * (6.0 - 2 * math.pi)),  # wrapped
    ],
)
def test_heading_error_clip_and_integral(psi, psi_c, want_u, want_i):
    c = consts(lat=KH, COMP=0.0)
    z, u = step(c, r=(psi_c, 0.0), psi=psi, z={"int_e_psi": 0.05, "heading_reference": 0.7})
    assert u[0] == approx(want_u)
    assert z[Z["int_e_psi"]] == approx(want_i)
    assert z[Z["heading_reference"]] == 0.7  # no slew or hops configured: not used


@pytest.mark.parametrize("k3", [4.0, -4.0])
def test_heading_error_clip_from_the_torque_share(k3):
    # share 0.5 of 1 N m over |K_e| = 4: the error is clipped at 0.125 rad
    c = consts(lat=(0, 0, 0, k3, 0.5, 0), COMP=0.0)
    z, u = step(c, psi=0.2, z={"int_e_psi": 0.05})
    assert u[0] == approx(-(k3 * 0.125 + 0.5 * 0.05))
    assert z[Z["int_e_psi"]] == 0.05


def test_heading_clips_from_unit_gains_and_without_an_integral_gain():
    # share 0.1 of 1 N m over unit gains: error and integral held within 0.1
    c = consts(lat=(0, 0, 0, 1.0, 1.0, 0), COMP=0.0, HEAD_SHARE=0.1)
    z, u = step(c, psi=0.2, z={"int_e_psi": 0.15})
    assert u[0] == approx(-0.2) and z[Z["int_e_psi"]] == 0.1
    # no integral gain: the error clip still follows the error gain (0.5 / 4)
    c = consts(lat=(0, 0, 0, 4.0, 0, 0), COMP=0.0)
    _, u = step(c, psi=0.2)
    assert u[0] == approx(-0.5)


def test_heading_integral_clamp_from_the_torque_share():
    # share 0.5 over K_i = 5: the integral is held within 0.1 rad s (before use too)
    c = consts(lat=(0, 0, 0, 1.0, 5.0, 0), COMP=0.0)
    z, u = step(c, psi=-0.01, z={"int_e_psi": 0.15})
    assert u[0] == approx(-(-0.01 + 5.0 * 0.1))
    assert z[Z["int_e_psi"]] == approx(0.1 - 0.01 * 0.01)


def test_heading_integral_waits_at_the_peak_torque():
    c = consts(lat=(1.0, 0, 0, 1.0, 0, 0), COMP=0.0, HEAD_SHARE=10.0, LIM_T=0.3)
    z, u = step(c, psi=0.1, phi_dot=1.0, z={"int_e_psi": 0.01})
    assert u[0] == approx(-0.3)  # -0.6 limited
    assert z[Z["int_e_psi"]] == 0.01
    ul = -0.25 - 0.05
    c = consts(lat=(1.0, 0, 0, 1.0, 0, 0), COMP=0.0, HEAD_SHARE=10.0, LIM_T=abs(ul))
    z, u = step(c, psi=0.05, phi_dot=0.5, z={"int_e_psi": 0.01})
    assert u[0] == ul  # exactly the peak: still no integration
    assert z[Z["int_e_psi"]] == 0.01


@pytest.mark.parametrize(("rec", "integrates"), [(0.05, False), (0.04, True)])
def test_heading_integral_waits_in_recovery(rec, integrates):
    c = consts(lat=KH, COMP=0.0, REC_REL=0.0)
    z, _ = step(c, psi=0.1, z={"int_e_psi": 0.05, "recovery": rec})
    assert z[Z["recovery"]] == rec
    assert z[Z["int_e_psi"]] == approx(0.05 + 0.001 if integrates else 0.05)


# ---------------------------------------------------------------- recovery mode

KALL = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
KREC = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


@pytest.mark.parametrize(
    ("phi", "rec0", "want_rec"),
    [
        (0.6, 0.0, 0.5),
        (-0.6, 0.0, 0.5),
        (0.6, 0.8, 0.8 - 0.1 * 0.3),
        (0.0, 0.8, 0.72),
        (2.0, 0.3, 1.0),
    ],
)
def test_recovery_mode_blends_the_gains(phi, rec0, want_rec):
    c = consts(lat=KALL, rec=KREC, COMP=0.0, LIM_T=100.0, HEAD_SHARE=100.0)
    z, u = step(
        c,
        phi=phi,
        phi_dot=0.2,
        psi_dot=0.4,
        psi=0.1,
        z={"int_e_psi": 0.05, "a_t": 0.1, "recovery": rec0},
    )
    ph = 0.5 * phi
    x6 = np.array([0.1, ph, 0.4, 0.1, 0.05, 0.1])
    un = -np.dot(KALL, x6)
    ur = -np.dot(KREC, x6 * np.array([1, 1, 1, 0, 0, 1]))
    rec = z[Z["recovery"]]
    assert rec == pytest.approx(want_rec, rel=1e-9)
    assert u[0] == pytest.approx((1 - rec) * un + rec * ur, rel=1e-9)
    assert z[Z["int_e_psi"]] == 0.05  # no heading integration in recovery


# ---------------------------------------------------------------- heading reference


@pytest.mark.parametrize(
    ("ref0", "psi_c", "want_ref"),
    [(0.2, 1.0, 0.25), (0.2, 0.22, 0.22), (0.2, -1.0, 0.15), (3.1, -3.1, 3.15)],
)
def test_heading_reference_slews(ref0, psi_c, want_ref):
    c = consts(lat=(0, 0, 0, 1.0, 0, 0), COMP=0.0, LIM_T=100.0, HEAD_RATE=0.05)
    z, u = step(c, r=(psi_c, 0.0), z={"heading_reference": ref0})
    assert z[Z["heading_reference"]] == approx(want_ref)
    e = max(min(-rb._wrap(want_ref), 0.3), -0.3)
    assert u[0] == approx(-e)


HOPS = {"HOP": 0.4, "HOP_DONE": 0.2, "HOP_READY": 0.5, "WMAX_T": 10.0}


@pytest.mark.parametrize(
    ("psi", "psi_c", "eta_dot", "want_ref"),
    [
        (0.05, 1.0, 0.0, 0.4),  # reached, turntable slow: one hop of 0.4 rad
        (0.05, 0.1, 0.0, 0.1),  # the rest of the turn
        (0.0, -1.0, 0.0, -0.4),
        (0.25, 1.0, 0.0, 0.0),  # the last hop not reached
        (0.2, 1.0, 0.0, 0.0),  # exactly half a hop away: not reached
        (0.05, 1.0, -2.4, 0.0),  # turntable shaft at 6 of 10 rad/s
        (0.05, 1.0, -2.0, 0.0),  # exactly at the ready share
        (0.05, 1.0, -1.6, 0.4),
    ],
)
def test_heading_reference_hops(psi, psi_c, eta_dot, want_ref):
    c = consts(lat=(0, 0, 0, 1.0, 0, 0), COMP=0.0, LIM_T=100.0, **HOPS)
    z, _ = step(c, r=(psi_c, 0.0), psi=psi, eta_dot=eta_dot, z={"heading_reference": 0.0})
    assert z[Z["heading_reference"]] == approx(want_ref)


def test_next_hop_waits_for_the_last_one_reached():
    c = consts(lat=(0, 0, 0, 1.0, 0, 0), COMP=0.0, LIM_T=100.0, **HOPS)
    z, _ = step(c, r=(1.0, 0.0), psi=0.45, z={"heading_reference": 0.4})
    assert z[Z["heading_reference"]] == approx(0.8)  # 0.05 rad from the last hop's target
    z, _ = step(c, r=(1.0, 0.0), psi=0.15, z={"heading_reference": 0.4})
    assert z[Z["heading_reference"]] == 0.4  # 0.25 rad short of it


def test_hops_start_at_the_reference():
    c = consts(lat=(0, 0, 0, 1.0, 0, 0), COMP=0.0, LIM_T=100.0, **HOPS)
    z, u = step(c, t=0.0, r=(1.0, 0.0), psi=0.9, z={"heading_reference": 0.0})
    assert z[Z["heading_reference"]] == 1.0
    assert u[0] == approx(0.1)


# ---------------------------------------------------------------- turntable torque-speed line


@pytest.mark.parametrize(
    ("psi", "eta_dot", "i_eta", "want_u", "integrates"),
    [
        (-0.2, -2.0, 0, 0.4, True),  # shaft 5 of 10 rad/s: line at 0.5 N m
        (-0.3, -2.0, 0, 0.5, False),  # 0.6 asked: on the line, the integral waits
        (0.3, -2.0, 0, -0.6, True),  # braking
        (-0.3, -5.0, 0, 0.0, False),  # beyond the top speed
        (-0.3, -5.0, -1, 0.6, True),  # speed not measured: peak only
    ],
)
def test_turntable_command_on_its_torque_speed_line(psi, eta_dot, i_eta, want_u, integrates):
    c = consts(lat=(0, 0, 0, 2.0, 0, 0), COMP=0.0, HEAD_SHARE=10.0, WMAX_T=10.0, I_ETA=i_eta)
    z, u = step(c, psi=psi, eta_dot=eta_dot, z={"int_e_psi": 0.01})
    assert u[0] == approx(want_u)
    assert z[Z["int_e_psi"]] == approx(0.01 + 0.01 * psi if integrates else 0.01)


def test_turntable_without_a_speed_measurement_is_limited_by_its_peak_only():
    c = consts(lat=(0, 0, 0, 4.0, 0, 0), COMP=0.0, HEAD_SHARE=10.0, WMAX_T=10.0, I_ETA=-1)
    _, u = step(c, psi=-0.3, eta_dot=-2.0)
    assert u[0] == 1.0  # 1.2 asked


# ---------------------------------------------------------------- momentum dump

DUMP = {
    "WMAX_T": 10.0,
    "DUMP_ON": 0.1,
    "DUMP_RATE": 0.05,
    "DUMP_CAP_UP": 0.01,
    "DUMP_SLIP_N": 2.0,
    "DUMP_CAP_FRAC": 0.7,
    "DUMP_SLIP_RATE": 0.3,
    "DUMP_HELD": 1.0,
}


def _dump(
    eta_dot=-2.0, gyro=0.0, yaw=0.0, lvl=0.2, cap=0.8, slip=0.0, a_t=0.0, lat=KPD, psi=0.0, **h
):
    """A stuck wheel (yaw rate as given), turntable shaft at -2.5 eta_dot (5 rad/s of 10)."""
    c = consts(ym=YM, lat=lat, **{**DUMP, **h})
    z0 = {
        "dump_torque": lvl,
        "dump_cap": cap,
        "dump_slip_samples": slip,
        "a_t": a_t,
        "psi_dot_hat": yaw,
    }
    return step(c, z=z0, eta_dot=eta_dot, phi_dot=gyro, psi_dot=yaw, psi=psi)


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_dump_raises_its_torque_against_the_turntable(s):
    z, u = _dump(eta_dot=-2.0 * s)
    assert z[Z["dump_cap"]] == approx(0.81)
    assert z[Z["dump_torque"]] == approx(0.25)
    assert u[0] == approx(-0.25 * s)
    assert z[Z["dump_slip_samples"]] == 0.0


def test_dump_fades_near_its_threshold_and_is_capped():
    z, u = _dump(eta_dot=-0.6)  # 15 % of the top speed: half way out of the fade
    assert u[0] == pytest.approx(-0.25 * 0.5, rel=1e-9)
    z, u = _dump(lvl=0.2, cap=0.2)
    assert z[Z["dump_torque"]] == approx(0.21) and u[0] == approx(-0.21)
    z, u = _dump(lvl=0.2, cap=0.995)
    assert z[Z["dump_cap"]] == 1.0  # the cap recovers up to the peak


def test_dump_with_a_slow_turntable_motor():
    # top speed 1 rad/s, shaft at 0.5 rad/s: the same dump as at 5 of 10 rad/s
    z, u = _dump(eta_dot=-0.2, WMAX_T=1.0)
    assert z[Z["dump_torque"]] == approx(0.25) and u[0] == approx(-0.25)


def test_dump_drops_small_requests_that_drive_the_turntable():
    z, u = _dump(gyro=-0.2)  # the loop asks +0.1 N m
    assert u[0] == approx(-0.25) and z[Z["friction_command"]] == 0.0


def test_dump_drops_requests_that_drive_the_turntable():
    # the loop asks +0.3 N m the way the turntable spins: dropped, and the breakaway push
    # it would earn (F_s = 0.05 at the floor) too
    z, u = _dump(gyro=-0.6)
    assert u[0] == approx(-0.25) and z[Z["friction_command"]] == 0.0


@pytest.mark.parametrize(
    ("cap", "held", "want_u"),
    [
        (0.8, 1.0, -0.3 - 0.1 - 0.25),
        (0.4, 1.0, -0.3 - 0.1 - 0.11),
        (0.2, 1.0, -0.3 - 0.1),
        (0.2, 0.0, -0.3 - 0.1 - 0.21),
    ],
)
def test_dump_cap_bounds_the_whole_held_torque(cap, held, want_u):
    # the loop brakes 0.3 N m (and earns a 0.1 N m push): the dump adds up to cap - 0.3
    z, u = _dump(gyro=0.6, cap=cap, DUMP_HELD=held)
    assert u[0] == approx(want_u)
    assert z[Z["friction_command"]] == approx(-0.1)


def test_heading_integral_runs_during_a_dump():
    # the heading loop brakes 0.3 N m (push 0.1 N m), the dump adds 0.25 N m: 0.65 in all
    z, u = _dump(lat=(0, 0, 0, 1.0, 0, 0), psi=0.3)
    assert u[0] == approx(-0.3 - 0.1 - 0.25)
    assert z[Z["int_e_psi"]] == approx(0.01 * 0.3)


@pytest.mark.parametrize(
    ("yaw", "lvl", "slip", "want_slip", "want_lvl", "want_cap"),
    [
        (-0.2, 0.2, 0.0, 1.0, 0.25, 0.81),  # yawing the way the dump pushes: counted
        (-0.15, 0.2, 1.0, 0.0, 0.25, 0.81),  # exactly the slip rate: not counted
        (-0.2, 0.0, 1.0, 0.0, 0.05, 0.81),  # no dump running: not counted
        (-0.2, 0.2, 1.0, 0.0, 0.0, 0.7 * 0.5),  # second sample: broke loose, cap 0.7 held
        (0.5, 0.2, 0.0, 0.0, 0.0, 0.8),  # yawing fast the other way: dump stops, cap kept
        (0.3, 0.2, 0.0, 0.0, 0.0, 0.8),  # exactly the slip rate: not quiet
    ],
)
def test_dump_slip_test(yaw, lvl, slip, want_slip, want_lvl, want_cap):
    z, _ = _dump(yaw=yaw, lvl=lvl, slip=slip, a_t=-0.5)
    assert z[Z["dump_slip_samples"]] == want_slip
    assert z[Z["dump_torque"]] == approx(want_lvl)
    assert z[Z["dump_cap"]] == approx(want_cap)


@pytest.mark.parametrize(
    ("held", "lvl", "a_t", "want_cap"),
    [
        (1.0, 0.2, -0.5, 0.35),
        (0.0, 0.2, -0.5, 0.14),
        (1.0, 0.3, -0.1, 0.21),
        (1.0, 0.01, 0.0, 0.05),
    ],
)
def test_dump_cap_after_breaking_loose(held, lvl, a_t, want_cap):
    z, u = _dump(yaw=-0.2, lvl=lvl, slip=1.0, a_t=a_t, DUMP_HELD=held)
    assert z[Z["dump_cap"]] == approx(want_cap)  # never below one step of the dump
    assert z[Z["dump_torque"]] == 0.0 and z[Z["dump_slip_samples"]] == 0.0
    assert u[0] == 0.0


def test_no_dump_below_its_threshold_or_when_off():
    z, u = _dump(eta_dot=-0.4)  # exactly 10 %: no dump, the cap recovers
    assert u[0] == 0.0 and z[Z["dump_torque"]] == 0.0 and z[Z["dump_cap"]] == approx(0.81)
    z, u = _dump(eta_dot=-0.4, cap=0.995)
    assert z[Z["dump_cap"]] == 1.0
    for h in ({"DUMP_ON": 0.0}, {"WMAX_T": 0.0}):
        z, u = _dump(lvl=0.3, cap=0.6, slip=1.0, **h)
        assert u[0] == 0.0
        assert (z[Z["dump_torque"]], z[Z["dump_cap"]], z[Z["dump_slip_samples"]]) == (0.3, 0.6, 1.0)


# ---------------------------------------------------------------- constants and binding

TC = (0.019, 0.00924)  # thesis 2.2.1 motor lags
P = preset("thesis")


@dataclass(frozen=True)
class _Plant:
    kind: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    wheel_speed: float = 0.0


STATES = ("eta_dot", "psi", "Omega", "phi", "theta", "psi_dot", "phi_dot", "theta_dot", "x")


@pytest.fixture(scope="module")
def design():
    return auto_design(P, motor_preset("thesis"), time_constants=TC, margins=False)


def _h(c):
    return {k[2:]: c[getattr(rb, k)] for k in dir(rb) if k.startswith("C_")}


def test_constants_follow_the_design(design):
    # choices other than the defaults where a default of 1 would hide a product or quotient
    ch = replace(design.choices, heading_integral_time=1.7, dump_cap_recovery=1.3)
    d = replace(design, choices=ch)
    pl = _Plant("full", STATES, ("x", "Gamma_t", "Gamma_w"), 4.0)
    c = RobustController(d).constants(pl)
    h = _h(c)
    T = ch.sample_period
    assert h["T"] == T and h["NK"] == d.knots.size
    for k, s in (
        ("I_OM", "Omega"),
        ("I_TD", "theta_dot"),
        ("I_TH", "theta"),
        ("I_PD", "phi_dot"),
        ("I_PHI", "phi"),
        ("I_YAW", "psi_dot"),
        ("I_PSI", "psi"),
        ("I_ETA", "eta_dot"),
    ):
        assert h[k] == STATES.index(s)
    assert (h["O_W"], h["O_T"]) == (2, 1)
    assert h["LIM_W"] == d.motors.wheel_peak and h["LIM_T"] == d.motors.turntable_peak
    assert h["LAG_W"] == approx(math.exp(-T / TC[0])) and h["LAG_T"] == approx(math.exp(-T / TC[1]))
    assert h["EPSI_MAX"] == ch.heading_error_clip
    assert h["IPSI_MAX"] == approx(ch.heading * ch.heading_integral_time)
    assert h["EOM_MAX"] == approx(ch.speed_error_clip / P.r_w)
    assert h["IOM_MAX"] == approx(ch.speed_error_clip / P.r_w * ch.speed_integral_time)
    assert h["WFILT"] == approx(math.exp(-T / ch.wheel_speed_filter))
    assert h["THR"] == ch.friction_rate_threshold and h["FGAIN"] == ch.friction_gain
    assert h["FS_RATIO"] == ch.stiction_prior and h["BRK_FRAC"] == ch.breakaway_fraction
    assert (h["REC_LO"], h["REC_HI"]) == ch.recovery_roll
    assert h["REC_REL"] == approx(1 - math.exp(-T / ch.recovery_release))
    assert h["HEAD_SHARE"] == ch.heading_torque_share
    # the bound of the friction estimates: the peak turntable torque at the contact
    fmax = np.min(np.abs(d.yaw_model[:, 2] / d.yaw_model[:, 3])) * d.motors.turntable_peak
    assert h["F_MAX"] == approx(fmax) and h["OM_OFF"] == 0.0
    assert h["FS_MIN"] == approx(0.005 * P.total_mass * P.g * P.r_w) and h["COMP"] == 1.0
    assert h["ANG"] == approx(1 - math.exp(-T / ch.attitude_filter))
    assert h["KR"] == approx(1 - math.exp(-T / ch.roll_rate_filter))
    assert (h["NW"], h["NT"]) == (P.n_w, P.n_t)
    assert h["WMAX_W"] == d.motors.wheel_speed_max and h["WMAX_T"] == d.motors.turntable_speed_max
    pk = d.motors.turntable_peak
    assert h["DUMP_ON"] == ch.momentum_dump
    assert h["DUMP_RATE"] == approx(pk * T / ch.dump_rise_time)
    assert h["DUMP_CAP_UP"] == approx(pk * T / ch.dump_cap_recovery)
    assert h["DUMP_SLIP_N"] == 3.0  # 0.03 s of 0.01 s samples
    assert h["DUMP_CAP_FRAC"] == ch.dump_cap_fraction
    assert h["DUMP_SLIP_RATE"] == approx(ch.dump_slip_rate * ch.friction_rate_threshold)
    assert h["DUMP_HELD"] == ch.dump_held_torque
    assert h["HEAD_RATE"] == approx(ch.heading_rate * T)
    assert (h["HOP"], h["HOP_DONE"], h["HOP_READY"]) == approx(
        (ch.heading_hop, 0.5 * ch.heading_hop, ch.hop_ready)
    )
    assert h["FS_UP"] == 4.0  # 3 samples of the lag (the sample period is the longer) + 1
    # the observer's error dynamics [[1 - L1 - L2, T], [-L2 / T, 1]]: a double pole exp(-60 T)
    zp = math.exp(-60.0 * T)
    F = np.array([[1 - h["L1"] - h["L2"], T], [-h["L2"] / T, 1.0]])
    assert np.trace(F) == approx(2 * zp) and np.linalg.det(F) == pytest.approx(zp * zp, rel=1e-9)
    nk = d.knots.size
    body = c[rb.HEADER :]
    assert body.size == nk * (1 + 6 + 6 + 7) + 5
    np.testing.assert_array_equal(body[:nk], np.log(d.knots))
    np.testing.assert_array_equal(body[nk : 7 * nk], d.lateral_gains.ravel())
    np.testing.assert_array_equal(body[7 * nk : 13 * nk], d.recovery_gains.ravel())
    np.testing.assert_array_equal(body[13 * nk : 20 * nk], d.yaw_model.ravel())
    np.testing.assert_array_equal(body[20 * nk :], d.longitudinal_gain.ravel())


def test_constants_switches(design):
    d, ch = design, design.choices
    pl = _Plant("linear", tuple(s for s in STATES if s != "eta_dot"), ("Gamma_w", "Gamma_t"), 4.0)
    h = _h(RobustController(d, compensate=False, observer_bandwidth=30.0).constants(pl))
    assert h["OM_OFF"] == 4.0 and h["COMP"] == 0.0 and h["I_ETA"] == -1.0
    assert h["DUMP_ON"] == 0.0 and h["HOP"] == 0.0  # dumps need the turntable speed, hops dumps
    assert h["HEAD_RATE"] == approx(ch.heading_rate * ch.sample_period)
    zp = math.exp(-30.0 * ch.sample_period)
    assert (h["L1"], h["L2"]) == approx((1 - zp * zp, (1 - zp) ** 2))
    full = _Plant("full", STATES, ("Gamma_w", "Gamma_t"))
    off = replace(d, choices=replace(ch, motor_speed_line=0.0))
    h = _h(RobustController(off).constants(full))
    assert h["WMAX_W"] == 0.0 and h["WMAX_T"] == 0.0 and h["DUMP_ON"] == 0.0
    assert h["HEAD_RATE"] == 0.0 and h["HOP"] == 0.0
    h = _h(RobustController(replace(d, choices=replace(ch, momentum_dump=0.0))).constants(full))
    assert h["DUMP_ON"] == 0.0 and h["DUMP_RATE"] == 0.0 and h["HOP"] == 0.0
    assert h["HEAD_RATE"] > 0.0
    h = _h(
        RobustController(
            replace(d, choices=replace(ch, heading_rate=0.0, heading_hop=0.0))
        ).constants(full)
    )
    assert h["HEAD_RATE"] == 0.0 and h["DUMP_ON"] > 0.0
    assert (h["HOP"], h["HOP_DONE"], h["HOP_READY"]) == (0.0, 0.0, 0.0)
    free = replace(d.motors, wheel_speed_max=math.inf, turntable_speed_max=math.inf)
    h = _h(RobustController(replace(d, motors=free)).constants(full))
    assert h["WMAX_W"] == 0.0 and h["WMAX_T"] == 0.0 and h["DUMP_ON"] == 0.0
    slow = replace(d.motors, turntable_speed_max=0.8)  # a top speed below 1 rad/s still counts
    h = _h(RobustController(replace(d, motors=slow)).constants(full))
    assert h["WMAX_T"] == 0.8 and h["DUMP_ON"] == ch.momentum_dump
    assert h["HEAD_RATE"] == approx(ch.heading_rate * ch.sample_period)
    h = _h(RobustController(replace(d, time_constants=(0.0, 0.0))).constants(full))
    assert h["LAG_W"] == 0.0 and h["LAG_T"] == 0.0 and h["FS_UP"] == 4.0
    h = _h(RobustController(replace(d, time_constants=(0.019, 0.035))).constants(full))
    assert h["FS_UP"] == math.ceil(3 * 0.035 / 0.01) + 1.0  # 12 samples
    slow = replace(ch, dump_slip_time=0.001)
    assert _h(RobustController(replace(d, choices=slow)).constants(full))["DUMP_SLIP_N"] == 2.0
    slow = replace(ch, dump_slip_time=0.051)
    assert _h(RobustController(replace(d, choices=slow)).constants(full))["DUMP_SLIP_N"] == 6.0


@pytest.mark.parametrize(
    ("states", "inputs", "msg"),
    [
        (tuple(s for s in STATES if s != "phi_dot"), ("Gamma_w", "Gamma_t"), "'phi_dot'"),
        (tuple(s for s in STATES if s != "psi"), ("Gamma_w", "Gamma_t"), "'psi'"),
        (STATES, ("Gamma_w",), "no Gamma_t input"),
        (STATES, ("Gamma_t",), "no Gamma_w input"),
    ],
)
def test_constants_refuse_a_plant_it_cannot_drive(design, states, inputs, msg):
    with pytest.raises(ControllerError, match=msg):
        RobustController(design).constants(_Plant("odd", states, inputs))


def test_bind_and_description(design):
    d = design
    pl = plants.make_plant("full", P, 3.0)
    ctl = RobustController(d)
    assert ctl.compensate is True and ctl.observer_bandwidth == 60.0 and ctl.name == "robust"
    b = ctl.bind(pl)
    assert b.step is rb.robust_step and b.name == "robust"
    np.testing.assert_array_equal(b.constants, ctl.constants(pl))
    want = np.zeros(NZ)
    want[Z["wheel_speed_estimate"]] = 3.0
    want[Z["dump_cap"]] = d.motors.turntable_peak
    np.testing.assert_array_equal(b.initial_state, want)
    assert b.state_names == STATE_NAMES and b.reference_names == ("psi_c", "Omega_c")
    assert ctl.sample_period == d.sample_period
    dd = b.description
    assert dd == ctl.to_dict()
    assert dd["name"] == "robust" and dd["compensate"] is True
    assert dd["observer_bandwidth"] == 60.0 and dd["sample_period"] == d.sample_period
    assert dd["knots"] == d.knots.tolist() and dd["lateral_gains"] == d.lateral_gains.tolist()
    assert dd["longitudinal_gain"] == d.longitudinal_gain.tolist()
    assert dd["motors"] == d.motors.to_dict()
