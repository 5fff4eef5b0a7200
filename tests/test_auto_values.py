"""Automatic robust design piece by piece: the choices' rules, the design models against
the A.14 state-space models, Riccati gains and margins in closed form for scalar loops,
the rideability checks at their thresholds, design files by hand."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest
import scipy.linalg
import tomli_w

from unicyclist import linear, preset
from unicyclist.design import auto
from unicyclist.design.auto import AutoChoices, LoopMargins
from unicyclist.errors import DesignError
from unicyclist.params import default_motor_limits, motor_preset

from .robots import hobby_robot, scaled_robot

# ------------------------------------------------------------------ choices

NOT_POSITIVE = (
    "motor_speed_line",
    "momentum_dump",
    "heading_rate",
    "dump_held_torque",
    "heading_hop",
    "hop_ready",
    "dump_cap_fraction",
)
FIELDS = [f.name for f in dataclasses.fields(AutoChoices) if f.name not in NOT_POSITIVE]
"""The positive choices (``motor_speed_line`` and ``dump_held_torque`` are 0 or 1,
``momentum_dump``, ``heading_rate`` and ``heading_hop`` may be 0 = off, ``hop_ready`` and
``dump_cap_fraction`` are fractions: tests/test_robust_momentum.py)."""


@pytest.mark.parametrize("name", FIELDS)
def test_every_choice_must_be_a_positive_number(name):
    default = getattr(AutoChoices(), name)
    pair = isinstance(default, tuple)
    for bad in (True, "1", None):
        v = (default[0], bad) if pair else bad
        with pytest.raises(DesignError, match=rf"auto design {name} = .* must be a number"):
            AutoChoices(**{name: v})
    for bad in (0.0, -1.0, math.nan, math.inf, 0):
        v = (bad, default[1]) if pair else bad
        if name == "knots" and bad == 0:
            continue
        with pytest.raises(
            DesignError, match=rf"auto design {name} = .* must be (positive|a finite number)$"
        ):
            AutoChoices(**{name: v})


def test_ranges_must_increase_and_knots_be_whole():
    for name in ("speed_range", "recovery_roll"):
        for bad in ((1.0, 1.0), (2.0, 1.0)):
            with pytest.raises(DesignError, match=rf"auto design {name} = .* must increase"):
                AutoChoices(**{name: bad})
    assert AutoChoices(speed_range=(0.5, 0.5000001)).speed_range == (0.5, 0.5000001)
    assert AutoChoices(recovery_roll=(0.01, 0.02)).recovery_roll == (0.01, 0.02)
    for bad in (1, 2.5, 16.0):
        with pytest.raises(DesignError, match=r"auto design knots = .* must be an integer >= 2"):
            AutoChoices(knots=bad)
    assert AutoChoices(knots=2).knots == 2


# ------------------------------------------------------------------ design models


@pytest.mark.parametrize("tau", [0.0, 0.02])
def test_lateral_model_against_the_reduced_lateral_plant(thesis, tau):
    # states [phi_dot, phi, psi_dot, e_psi, int e_psi, a_t]: A.14's reduced lateral rows
    # driven by the lagged torque a_t, e_psi' = psi_dot, (int e_psi)' = e_psi,
    # a_t' = (u - a_t) / tau (tau = 0 is taken as 1e-4 s)
    red = linear.lateral_reduced(thesis, 3.0)
    A, B = auto.lateral_model(thesis, 3.0, tau)
    t = tau if tau > 0 else 1e-4
    want = np.zeros((6, 6))
    want[:3, :3] = red.A
    want[:3, 5] = np.asarray(red.B)[:, 0]
    want[3, 2] = want[4, 3] = 1.0
    want[5, 5] = -1.0 / t
    np.testing.assert_allclose(A, want, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(B, np.r_[0, 0, 0, 0, 0, 1.0 / t].reshape(6, 1))


@pytest.mark.parametrize("tau", [0.0, 0.01])
def test_longitudinal_model_against_the_longitudinal_plant(tau):
    p = hobby_robot()
    lon = linear.longitudinal(p)  # states [Omega, theta_dot, theta]
    A, B = auto.longitudinal_model(p, tau)
    t = tau if tau > 0 else 1e-4
    want = np.zeros((5, 5))
    want[:3, :3] = lon.A
    want[:3, 4] = np.asarray(lon.B)[:, 0]
    want[3, 0] = 1.0
    want[4, 4] = -1.0 / t
    np.testing.assert_allclose(A, want, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(B, np.r_[0, 0, 0, 0, 1.0 / t].reshape(5, 1))


def test_yaw_row_and_poles(thesis):
    # the yaw and roll rows of A.14 at a wheel speed, read off the full model
    f = linear.full(thesis, 2.5)
    A, B = np.asarray(f.A), np.asarray(f.B)
    S, U = list(f.state_labels), list(f.input_labels)
    k, j = S.index("psi_dot"), S.index("phi_dot")
    want = [
        A[k, S.index("phi_dot")],
        A[k, k],
        B[k, U.index("Gamma_t")],
        B[k, U.index("F")],
        A[j, S.index("phi")],
        A[j, k],
        B[j, U.index("Gamma_t")],
    ]
    np.testing.assert_array_equal(auto._yaw_row(thesis, 2.5), want)
    lon = linear.longitudinal(thesis)
    assert auto._pitch_pole(thesis) == pytest.approx(max(np.linalg.eigvals(lon.A).real))
    # roll pole sqrt(A(phi_dot, phi)) at rest (4.2 prints A(1,2) = 10.9: 3.30 rad/s)
    assert auto._roll_pole(thesis) == pytest.approx(math.sqrt(10.9), abs=0.01)
    assert auto._roll_pole(thesis) == pytest.approx(math.sqrt(A[j, S.index("phi")]), rel=1e-12)


def test_zoh_matches_the_discrete_module(thesis):
    from unicyclist.design.discrete import zoh

    A, B = auto.lateral_model(thesis, 2.0, 0.01)
    Phi, Gam = auto._zoh(A, B, 0.01)
    ref = zoh(A, B, 0.01)
    np.testing.assert_allclose(Phi, ref.Phi, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Gam, ref.Gamma, rtol=1e-12, atol=1e-15)
    A2 = np.array([[0.0, 1.0], [2.0, -1.0]])
    B2 = np.array([[0.0, 1.0], [1.0, 0.5]])  # two inputs
    Phi2, Gam2 = auto._zoh(A2, B2, 0.1)
    np.testing.assert_allclose(Phi2, scipy.linalg.expm(A2 * 0.1), rtol=1e-12)
    assert Gam2.shape == (2, 2)
    np.testing.assert_allclose(Gam2, zoh(A2, B2, 0.1).Gamma, rtol=1e-12)


# ------------------------------------------------------------------ gains


def test_scalar_dlqr_is_the_golden_ratio():
    # x+ = x + u, cost x^2 + u^2: P^2 = P + 1, P = golden ratio, K = P / (1 + P) = 1/P
    phi = (1 + math.sqrt(5)) / 2
    K = auto._dlqr(np.eye(1), np.eye(1), np.eye(1), np.eye(1))
    assert K[0, 0] == pytest.approx(1 / phi, rel=1e-12)
    # a heavier input weight R = 4: P^2 = P + 4... -> P = (1 + sqrt 17) / 2 scaled:
    # P = 1 + P - P^2 / (4 + P)  ->  P^2 - P - 4 = 0, K = P / (4 + P)
    P = (1 + math.sqrt(17)) / 2
    K = auto._dlqr(np.eye(1), np.eye(1), np.eye(1), 4 * np.eye(1))
    assert K[0, 0] == pytest.approx(P / (4 + P), rel=1e-12)
    with pytest.raises(DesignError, match="no stabilising solution of the discrete Riccati"):
        auto._dlqr(np.array([[2.0]]), np.array([[0.0]]), np.eye(1), np.eye(1))


def test_peak_command_is_the_largest_command_of_the_free_response():
    Phi = np.array([[1.0, 0.1], [0.0, 1.0]])
    Gam = np.array([[0.005], [0.1]])
    K = np.array([[2.0, 2.5]])
    x0 = np.array([0.0, 1.0])
    Acl = Phi - Gam @ K
    u = [float((K @ np.linalg.matrix_power(Acl, k) @ x0)[0]) for k in range(400)]
    assert auto._peak_command(Phi, Gam, K, x0) == pytest.approx(max(abs(v) for v in u))
    # a command that grows: the largest of the first 400 samples
    grow = auto._peak_command(
        np.array([[1.01]]), np.array([[1.0]]), np.array([[0.0]]) + 1e-3, np.array([1.0])
    )
    assert grow == pytest.approx(1e-3 * (1.01 - 1e-3) ** 399, rel=1e-9)


def _scalar_gain(a, r):
    P = scipy.linalg.solve_discrete_are(np.array([[a]]), np.eye(1), np.eye(1), np.array([[r]]))
    return P[0, 0] * a / (r + P[0, 0])


def test_saturation_aware_doubles_the_torque_weight_until_within_the_peak():
    # scalar x+ = 1.2 x + u from x0 = 1: the command of the first sample is the peak,
    # K x0 = K; the weight doubles until K <= the peak torque
    a, x0 = 1.2, np.array([1.0])
    for peak in (0.9, 0.6, 0.45, 0.38):  # above a - 1/a, the cheap-control limit
        n = next(k for k in range(41) if _scalar_gain(a, 2.0**k) <= peak)
        K = auto._saturation_aware(np.array([[a]]), np.eye(1), np.eye(1), np.eye(1), x0, peak)
        assert K[0, 0] == pytest.approx(_scalar_gain(a, 2.0**n), rel=1e-9)
    # never within: the 40th doubling is kept
    K = auto._saturation_aware(np.array([[a]]), np.eye(1), np.eye(1), np.eye(1), x0, 0.0)
    assert K[0, 0] == pytest.approx(_scalar_gain(a, 2.0**40), rel=1e-6)


def _bryson_gain(Phi, Gam, allow, T, x0, peak):
    Q = np.diag([T / a**2 for a in allow])
    R = T / allow[-1] ** 2
    for k in range(41):
        P = scipy.linalg.solve_discrete_are(Phi, Gam, Q, np.array([[R * 2.0**k]]))
        K = np.linalg.solve(R * 2.0**k + Gam.T @ P @ Gam, Gam.T @ P @ Phi)
        Acl = Phi - Gam @ K
        u = max(abs(float((K @ np.linalg.matrix_power(Acl, i) @ x0)[0])) for i in range(400))
        if u <= peak:
            break
    return K


def test_lateral_gain_bryson_weights(thesis):
    # allowances: roll rate roll/roll_time, roll, the yaw rate whose roll coupling
    # balances gravity at the roll allowance, heading, its integral, the continuous
    # turntable torque; recovery from the design roll within the peak torque
    c = AutoChoices(sample_period=0.01)
    lim = motor_preset("thesis")
    W, tau = 4.0, 0.01
    red = linear.lateral_reduced(thesis, W)
    grav, coupling = abs(red.A[0, 1]), abs(red.A[0, 2])
    allow = [
        c.roll / c.roll_time,
        c.roll,
        grav * c.roll / coupling,
        c.heading,
        c.heading * c.heading_integral_time,
        lim.turntable_continuous,
    ]
    Phi, Gam = auto._zoh(*auto.lateral_model(thesis, W, tau), 0.01)
    x0 = np.array([0.0, c.design_attitude, 0, 0, 0, 0])
    want = _bryson_gain(Phi, Gam, allow, 0.01, x0, lim.turntable_peak)
    np.testing.assert_allclose(auto.lateral_gain(thesis, W, c, lim, tau), want, rtol=1e-6)
    # a smaller torque fraction is a smaller torque allowance
    half = dataclasses.replace(c, torque_fraction=0.5)
    allow[-1] *= 0.5
    want = _bryson_gain(Phi, Gam, allow, 0.01, x0, lim.turntable_peak)
    np.testing.assert_allclose(auto.lateral_gain(thesis, W, half, lim, tau), want, rtol=1e-6)


def test_longitudinal_gain_bryson_weights():
    p = hobby_robot()
    c = AutoChoices(sample_period=0.005)
    lim = default_motor_limits(p)
    om = c.speed / p.r_w
    allow = [om, c.pitch / c.pitch_time, c.pitch, om * c.speed_integral_time, lim.wheel_continuous]
    Phi, Gam = auto._zoh(*auto.longitudinal_model(p, 0.0), 0.005)
    x0 = np.array([0.0, 0.0, c.pitch_design_attitude, 0.0, 0.0])
    want = _bryson_gain(Phi, Gam, allow, 0.005, x0, lim.wheel_peak)
    np.testing.assert_allclose(auto.longitudinal_gain(p, c, lim, 0.0), want, rtol=1e-6)
    # a weak wheel motor: recovering the design pitch within its peak torque needs a
    # heavier torque weight than Bryson's
    weak = dataclasses.replace(lim, wheel_peak=lim.wheel_continuous)
    assert auto._peak_command(Phi, Gam, _bryson_gain(Phi, Gam, allow, 0.005, x0, np.inf), x0) > (
        weak.wheel_peak
    )
    want = _bryson_gain(Phi, Gam, allow, 0.005, x0, weak.wheel_peak)
    np.testing.assert_allclose(auto.longitudinal_gain(p, c, weak, 0.0), want, rtol=1e-6)


# ------------------------------------------------------------------ margins


def test_margins_of_a_scalar_loop_in_closed_form():
    # x+ = 1.5 x + u, u = -k x: stable for k in (0.5, 2.5); with a phase factor
    # |1.5 - e^{j phi}| < 1 for cos(phi) > 0.75; S - 1/2 = (z - 2.5) / (2 (z - 0.5)),
    # largest at z = 1: 1.5, so alpha = 2/3, a = 1/3
    m = auto.loop_margins(np.array([[1.5]]), np.eye(1), np.array([1.0]), "Gamma_t", 3)
    assert (m.point, m.wheel_speed) == ("Gamma_t", 3.0) and type(m.wheel_speed) is float
    assert m.gain_up == pytest.approx(2.5, rel=1e-9)
    assert m.gain_down == pytest.approx(0.5, rel=1e-9)
    assert m.phase_deg == pytest.approx(math.degrees(math.acos(0.75)), rel=1e-9)
    assert m.disk_alpha == pytest.approx(2.0 / 3.0, rel=1e-6)
    assert m.disk_gain == pytest.approx((0.5, 2.0), rel=1e-6)
    assert m.disk_phase_deg == pytest.approx(math.degrees(2 * math.atan(1 / 3)), rel=1e-6)


def test_margins_bounds_and_unstable_loop():
    # a loop that stays stable for any factor up to 1e3 either way: the search bounds
    m = auto.loop_margins(np.array([[0.5]]), np.eye(1), np.array([0.0]), "Gamma_w", 0.0)
    assert m.gain_up == 1e3 and m.gain_down == pytest.approx(1e-3)
    assert m.phase_deg == pytest.approx(180.0)
    # S = 1, alpha = 2: the disk margin is capped short of a disk through the origin
    assert m.disk_alpha == pytest.approx(2.0)
    assert m.disk_gain[0] == pytest.approx((1 - 0.999999) / (1 + 0.999999))
    # unstable as designed: no margin at all
    u = auto.loop_margins(np.array([[1.5]]), np.eye(1), np.array([0.1]), "Gamma_t", 2.0)
    assert (u.gain_down, u.gain_up, u.phase_deg, u.disk_alpha) == (1.0, 1.0, 0.0, 0.0)
    assert u.disk_gain == (1.0, 1.0) and u.disk_phase_deg == 0.0


def test_worst_margins_per_point():
    def lm(point, w, alpha):
        return LoopMargins(point, w, 0.5, 2.0, 40.0, alpha, (0.5, 2.0), 30.0)

    ms = (
        lm("Gamma_t", 1.0, 0.8),
        lm("Gamma_t", 2.0, 0.6),
        lm("Gamma_t", 4.0, 0.7),
        lm("Gamma_w", 0.0, 0.9),
    )
    d = _hand_design([1.0, 2.0, 4.0])
    worst = dataclasses.replace(d, margins=ms).worst_margins()
    assert worst["Gamma_t"].wheel_speed == 2.0 and worst["Gamma_w"].disk_alpha == 0.9
    assert set(worst) == {"Gamma_t", "Gamma_w"}
    assert d.worst_margins() == {}


# ------------------------------------------------------------------ rideability


@pytest.mark.parametrize("robot", ["thesis", "hobby", "small"])
def test_sample_period_choice(robot):
    p = {"thesis": preset("thesis"), "hobby": hobby_robot(), "small": scaled_robot(0.05, 0.3)}[
        robot
    ]
    pp = max(np.linalg.eigvals(linear.longitudinal(p).A).real)
    want = next((T for T in (0.01, 0.005, 0.002, 0.001) if pp * T <= 0.1), 0.001)
    assert auto.choose_sample_period(p) == want


def test_rideable_thresholds(thesis):
    lim = motor_preset("thesis")
    c = AutoChoices()
    notes = auto.check_rideable(thesis, lim, c)
    assert len(notes) == 3
    pp = auto._pitch_pole(thesis)
    # the pitch instability times T at most 0.35
    T_max = 0.35 / pp
    auto.check_rideable(thesis, lim, AutoChoices(sample_period=T_max * 0.999))
    with pytest.raises(auto.UnrideableRobot, match=rf"needs T <= {T_max:.3g} s"):
        auto.check_rideable(thesis, lim, AutoChoices(sample_period=T_max * 1.001))
    # the wheel motor recovers a 5 degree pitch with 20 % to spare
    need = (
        1.2
        * (thesis.m_f * thesis.r_f + thesis.m_t * thesis.l_t)
        * thesis.g
        * math.sin(math.radians(5.0))
    )
    peak = need / thesis.n_w
    auto.check_rideable(thesis, dataclasses.replace(lim, wheel_peak=peak * 1.001), c)
    with pytest.raises(auto.UnrideableRobot, match=rf"needs {need:.3g} N m at the wheel"):
        auto.check_rideable(
            thesis,
            dataclasses.replace(lim, wheel_peak=peak * 0.999, wheel_continuous=peak * 0.5),
            c,
        )
    # a 10 degree lean needs more
    with pytest.raises(auto.UnrideableRobot, match="cannot recover a 10 deg pitch"):
        auto.check_rideable(
            thesis, dataclasses.replace(lim, wheel_peak=peak * 1.5), c, max_lean=math.radians(10.0)
        )
    # the turntable breaks stiction 1.5 x friction (scaled by M g r_w) twice over, at the
    # contact: the turntable torque reaches it b_t / b_f times
    yr = auto._yaw_row(thesis, c.speed_range[0] / thesis.r_w)
    Fs = 1.5 * 2.0 * thesis.total_mass * thesis.g * thesis.r_w / (49.3 * 9.81 * 0.2)
    tpeak = 2.0 * Fs / abs(yr[2] / yr[3])
    ok = dataclasses.replace(lim, turntable_peak=tpeak * 1.001, turntable_continuous=tpeak / 2)
    auto.check_rideable(thesis, ok, c)
    weak = dataclasses.replace(lim, turntable_peak=tpeak * 0.999, turntable_continuous=tpeak / 2)
    with pytest.raises(auto.UnrideableRobot, match=rf"stiction of {Fs:.3g} N m with margin 2"):
        auto.check_rideable(thesis, weak, c)
    with pytest.raises(auto.UnrideableRobot, match="stiction"):
        auto.check_rideable(thesis, ok, c, friction=2.01)


# ------------------------------------------------------------------ design files


def _tables(knots, *, gain=0.0):
    n = len(knots)
    return {
        "robust": {
            "sample_period": 0.01,
            "time_constants": [0.01, 0.02],
            "knots": list(knots),
            "lateral_gains": [[gain + i for i in range(6)]] * n,
            "recovery_gains": [[2.0 * gain] * 6] * n,
            "yaw_model": [[float(i) for i in range(7)]] * n,
            "longitudinal_gain": [1.0, 2.0, 3.0, 4.0, 5.0],
            "choices": {"knots": n, "speed_range": [0.2, 3.0], "roll": 0.05},
        },
        "parameters": preset("thesis").to_dict(),
    }


def _hand_design(knots):
    return auto.design_from_tables(_tables(knots))


def test_design_from_hand_tables():
    d = _hand_design([1.0, 2.0, 4.0])
    assert d.knots.tolist() == [1.0, 2.0, 4.0]
    assert d.lateral_gains.shape == (3, 6) and d.lateral_gains[1, 5] == 5.0
    assert d.recovery_gains.shape == (3, 6) and d.yaw_model.shape == (3, 7)
    assert d.longitudinal_gain.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert d.time_constants == (0.01, 0.02)
    assert d.choices.speed_range == (0.2, 3.0) and d.choices.roll == 0.05
    assert d.sample_period == 0.01 and d.margins == ()
    assert d.motors == default_motor_limits(preset("thesis"))
    # written and read back exactly
    again = auto.loads_design(auto.dumps_design(d))
    for k in ("knots", "lateral_gains", "recovery_gains", "yaw_model", "longitudinal_gain"):
        np.testing.assert_array_equal(getattr(again, k), getattr(d, k))
    assert again.choices == d.choices and again.time_constants == d.time_constants
    assert auto.design_tables(d)["robust"]["knots"] == [1.0, 2.0, 4.0]
    t = _tables([1.0, 2.0])
    del t["robust"]["time_constants"]
    assert auto.design_from_tables(t).time_constants == (0.0, 0.0)
    # a [motors] table is the design's motors
    lim = dataclasses.replace(motor_preset("thesis"), turntable_peak=9.5)
    t["motors"] = tomllib.loads(lim.dumps())["motors"]
    own = auto.design_from_tables(t)
    assert own.motors.turntable_peak == 9.5
    # the file holds the motors and the sample period too
    back = auto.loads_design(auto.dumps_design(own))
    assert back.motors.turntable_peak == 9.5 and back.motors == own.motors
    tables = auto.design_tables(dataclasses.replace(own, choices=AutoChoices(sample_period=0.005)))
    assert tables["robust"]["sample_period"] == 0.005
    assert tables["motors"]["turntable_peak"] == 9.5


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t: t.pop("robust"), r"src: no \[robust\] table"),
        (lambda t: t.update(robust=3), r"src: \[robust\] must be a table, not int"),
        (lambda t: t.pop("parameters"), r"src: no \[parameters\] table"),
        (lambda t: t["robust"].update(choices=3), r"src: \[robust.choices\] must be a table"),
        (
            lambda t: t["robust"]["choices"].update(rol=1.0),
            r"unknown key robust.choices.rol \(did you mean 'roll'\?\)",
        ),
        (
            lambda t: t["robust"]["choices"].update(zzzzzz=1.0),
            r"unknown key robust.choices.zzzzzz$",
        ),
        (
            lambda t: t["robust"]["choices"].update(speed_range=[1.0]),
            r"robust.choices.speed_range = \[1.0\]: expected \[lo, hi\]",
        ),
        (
            lambda t: t["robust"]["choices"].update(recovery_roll=0.1),
            r"robust.choices.recovery_roll = 0.1: expected \[lo, hi\]",
        ),
        (
            lambda t: t["robust"]["choices"].update(sample_period=0.02),
            r"robust.sample_period = 0.01 differs from robust.choices.sample_period = 0.02",
        ),
        (lambda t: t["robust"]["choices"].update(roll=-1.0), r"src: auto design roll = -1.0"),
        (lambda t: t["robust"].update(knots=[1.0]), r"knots = \[1.0\]: expected at least two"),
        (lambda t: t["robust"].update(knots=3.0), r"knots = 3.0: expected at least two"),
        (lambda t: t["robust"].update(knots=[2.0, 1.0]), "knots must be positive and increasing"),
        (lambda t: t["robust"].update(knots=[0.0, 1.0]), "knots must be positive and increasing"),
        (lambda t: t["robust"].update(knots=[1.0, 1.0]), "knots must be positive and increasing"),
        (lambda t: t["robust"].update(knots=[1.0, "x"]), r"\[robust\] knots is not a table"),
        (lambda t: t["robust"].pop("yaw_model"), r"\[robust\] lacks 'yaw_model'"),
        (
            lambda t: t["robust"].update(lateral_gains=[[1.0] * 6]),
            r"lateral_gains has 6 numbers; expected 2 x 6",
        ),
        (
            lambda t: t["robust"].update(longitudinal_gain=[1.0, 2.0, 3.0, 4.0, math.nan]),
            r"longitudinal_gain must hold finite numbers",
        ),
        (
            lambda t: t["robust"].update(time_constants=[0.01, -0.02]),
            r"time_constants = \[0.01, -0.02\] s must be >= 0",
        ),
        (lambda t: t["robust"].update(time_constants=[-0.01, 0.02]), r"must be >= 0"),
    ],
)
def test_bad_design_tables(change, match):
    t = _tables([1.0, 2.0])
    change(t)
    with pytest.raises(DesignError, match=match):
        auto.design_from_tables(t, source="src")


def test_design_text_and_file_errors(tmp_path):
    with pytest.raises(DesignError, match=r"f.toml: not a valid TOML file"):
        auto.loads_design("[robust", source="f.toml")
    with pytest.raises(DesignError, match="cannot read design file"):
        auto.load_design(tmp_path / "absent.toml")
    path = tmp_path / "d.toml"
    path.write_text(tomli_w.dumps(_tables([1.0, 3.0])), encoding="utf-8")
    assert auto.load_design(path).knots.tolist() == [1.0, 3.0]


def test_zero_gains_are_an_unstable_implemented_loop():
    d = auto.design_from_tables(_tables([1.0, 2.0], gain=0.0))
    d = dataclasses.replace(d, lateral_gains=np.zeros((2, 6)))
    with pytest.raises(DesignError, match=r"implemented Gamma_t loop is unstable at 1 rad/s"):
        auto.with_margins(d)


# ------------------------------------------------------------------ the whole design


@pytest.fixture(scope="module")
def small_design(thesis):
    c = AutoChoices(knots=2, speed_range=(0.4, 1.6))
    return auto.auto_design(thesis, motor_preset("thesis"), time_constants=(0.01, 0.02), choices=c)


def test_auto_design_assembles_its_parts(thesis, small_design):
    d, c, lim = small_design, small_design.choices, small_design.motors
    np.testing.assert_allclose(d.knots, [0.4 / thesis.r_w, 1.6 / thesis.r_w], rtol=1e-12)
    assert d.time_constants == (0.01, 0.02) and d.params == thesis
    # the recovery gains are designed with the heading clip as given (design --auto may
    # raise the clip afterwards for the turntable's momentum budget)
    given = AutoChoices(knots=2, speed_range=(0.4, 1.6))
    rec = dataclasses.replace(
        given, design_attitude=given.recovery_attitude, heading=10.0 * given.heading_error_clip
    )
    for i, W in enumerate(d.knots):
        np.testing.assert_allclose(
            d.lateral_gains[i], auto.lateral_gain(thesis, W, c, lim, 0.02)[0]
        )
        np.testing.assert_allclose(
            d.recovery_gains[i], auto.lateral_gain(thesis, W, rec, lim, 0.02)[0]
        )
        np.testing.assert_array_equal(d.yaw_model[i], auto._yaw_row(thesis, W))
    np.testing.assert_allclose(d.longitudinal_gain, auto.longitudinal_gain(thesis, c, lim, 0.01)[0])
    # margins at each knot (lateral) and of the longitudinal loop, on the lagged models
    assert [m.point for m in d.margins] == ["Gamma_t", "Gamma_t", "Gamma_w"]
    A, B = auto.lateral_model(thesis, d.knots[1], 0.02)
    want = auto.loop_margins(*auto._zoh(A, B, 0.01), d.lateral_gains[1], "Gamma_t", d.knots[1])
    assert d.margins[1] == want
    A, B = auto.longitudinal_model(thesis, 0.01)
    assert d.margins[2] == auto.loop_margins(
        *auto._zoh(A, B, 0.01), d.longitudinal_gain, "Gamma_w", 0.0
    )
    assert any("2 geometric knots" in n for n in d.notes)
    text = auto.dumps_design(d)
    assert text.count("# margins at ") == 2 and "[robust.choices]" in text
    # the heading clip checked against the turntable's momentum budget, with its note
    cs, note = auto._heading_for_momentum(thesis, d.knots, d.lateral_gains, given, lim, 0.02)
    assert note in d.notes and cs == d.choices
    # what was chosen and why: one comment line per note
    for n in d.notes:
        assert f"# - {n}\n" in text


def test_documented_default_choices():
    # the allowances and settings as the AutoChoices docstrings state them; each one
    # shapes every automatic design, so a change must be deliberate (and documented)
    c = AutoChoices()
    assert (c.sample_period, c.speed_range, c.knots) == (0.01, (0.1, 4.0), 16)
    assert (c.roll, c.roll_time, c.heading, c.heading_integral_time) == (0.04, 0.5, 0.01, 1.0)
    assert (c.pitch, c.pitch_time, c.speed, c.speed_integral_time) == (0.02, 0.2, 0.05, 2.0)
    assert c.design_attitude == 0.01 and c.pitch_design_attitude == math.radians(5.0)
    assert (c.recovery_attitude, c.recovery_release, c.recovery_roll) == (0.035, 0.5, (0.06, 0.1))
    assert (c.torque_fraction, c.heading_error_clip, c.heading_torque_share) == (1.0, 0.15, 1.0)
    assert (c.speed_error_clip, c.attitude_filter, c.wheel_speed_filter) == (0.5, 0.2, 0.5)
    assert (c.friction_rate_threshold, c.roll_rate_filter, c.friction_gain) == (0.01, 0.001, 0.05)
    # stiction about 1.5 times the kinematic friction (6.6)
    assert (c.stiction_prior, c.breakaway_fraction) == (1.5, 0.3)


def _exactly(x0, f, target):
    """The float next to x0 (within 60 ulps) at which f hits target exactly."""
    for k in range(61):
        for x in (x0 + k * np.spacing(x0), x0 - k * np.spacing(x0)):
            if f(x) == target:
                return x
    raise AssertionError(f"no float near {x0!r} gives exactly {target!r}")


def test_rideable_exactly_at_each_threshold(thesis):
    # each rule refuses only beyond its threshold: pitch pole x T = 0.35, wheel torque
    # = 1.2 x the gravity moment, turntable torque at the contact = 2 x stiction
    lim, c = motor_preset("thesis"), AutoChoices()
    pp = auto._pitch_pole(thesis)
    T = _exactly(0.35 / pp, lambda T: pp * T, 0.35)
    auto.check_rideable(thesis, lim, AutoChoices(sample_period=T))
    p = thesis
    need = 1.2 * ((p.m_f * p.r_f + p.m_t * p.l_t) * p.g * math.sin(math.radians(5.0)))
    wp = _exactly(need / p.n_w, lambda w: p.n_w * w, need)
    auto.check_rideable(p, dataclasses.replace(lim, wheel_peak=wp, wheel_continuous=wp / 2), c)
    yr = auto._yaw_row(p, c.speed_range[0] / p.r_w)
    Fs2 = 2.0 * (1.5 * 2.0 * (p.total_mass * p.g * p.r_w / (49.3 * 9.81 * 0.2)))
    tp = _exactly(Fs2 / abs(yr[2] / yr[3]), lambda t: abs(yr[2] / yr[3]) * t, Fs2)
    auto.check_rideable(
        p, dataclasses.replace(lim, turntable_peak=tp, turntable_continuous=tp / 2), c
    )


def test_sample_period_of_a_very_fast_robot():
    # a pitch pole above 100 rad/s: even 1 ms gives pp T > 0.1; 1 ms is the shortest
    p = scaled_robot(0.002, 0.1)
    assert auto._pitch_pole(p) > 100.0
    assert auto.choose_sample_period(p) == 0.001


def test_margins_close_to_one_and_a_marginal_loop():
    # x+ = 1.5 x + u, u = -0.6 k x: pole 1.5 - 0.6 k, stable for k in (5/6, 25/6): both
    # gain margins within a factor 2 of nominal
    m = auto.loop_margins(np.array([[1.5]]), np.eye(1), np.array([0.6]), "Gamma_t", 1.0)
    assert m.gain_up == pytest.approx(25 / 6, rel=1e-9)
    assert m.gain_down == pytest.approx(5 / 6, rel=1e-9)
    # K = 2: pole -0.5, stable for k in (1/4, 5/4): an upper margin below 2
    m = auto.loop_margins(np.array([[1.5]]), np.eye(1), np.array([2.0]), "Gamma_t", 1.0)
    assert m.gain_up == pytest.approx(1.25, rel=1e-9)
    assert m.gain_down == pytest.approx(0.25, rel=1e-9)
    # K = 0.5 puts the pole exactly on the unit circle: not stable, no margin
    z = auto.loop_margins(np.array([[1.5]]), np.eye(1), np.array([0.5]), "Gamma_t", 1.0)
    assert (z.gain_down, z.gain_up, z.disk_alpha) == (1.0, 1.0, 0.0)


def test_saturation_aware_stops_at_a_peak_equal_to_the_limit():
    # the limit exactly the peak command after two doublings: two doublings, not three
    a, x0 = np.array([[1.2]]), np.array([1.0])
    K2 = auto._dlqr(a, np.eye(1), np.eye(1), 4.0 * np.eye(1))
    peak = auto._peak_command(a, np.eye(1), K2, x0)
    K = auto._saturation_aware(a, np.eye(1), np.eye(1), np.eye(1), x0, peak)
    np.testing.assert_array_equal(K, K2)


def test_lateral_gain_heading_integral_allowance(thesis):
    # the allowance of the heading error's integral is heading x heading_integral_time
    c = AutoChoices(heading_integral_time=4.0)
    lim = motor_preset("thesis")
    red = linear.lateral_reduced(thesis, 2.0)
    yaw = abs(red.A[0, 1]) * c.roll / abs(red.A[0, 2])
    allow = [
        c.roll / c.roll_time,
        c.roll,
        yaw,
        c.heading,
        c.heading * 4.0,
        lim.turntable_continuous,
    ]
    Phi, Gam = auto._zoh(*auto.lateral_model(thesis, 2.0, 0.0), 0.01)
    x0 = np.array([0.0, c.design_attitude, 0, 0, 0, 0])
    want = _bryson_gain(Phi, Gam, allow, 0.01, x0, lim.turntable_peak)
    np.testing.assert_allclose(auto.lateral_gain(thesis, 2.0, c, lim, 0.0), want, rtol=1e-6)


def test_motor_lags_default_to_none(thesis):
    # without time constants the design model has no motor lag (the 1e-4 s stand-in)
    c = AutoChoices(knots=2, speed_range=(0.4, 1.6))
    d = auto.auto_design(thesis, motor_preset("thesis"), choices=c, margins=False)
    assert d.time_constants == (0.0, 0.0) and d.margins == ()
    lim = motor_preset("thesis")
    np.testing.assert_allclose(
        d.lateral_gains[0], auto.lateral_gain(thesis, d.knots[0], c, lim, 0.0)[0]
    )
    np.testing.assert_allclose(d.longitudinal_gain, auto.longitudinal_gain(thesis, c, lim, 0.0)[0])


def test_roll_pole_of_a_slow_robot():
    # a 20 x larger robot falls over slowly: sqrt(A(phi_dot, phi)) below 1 rad/s
    p = scaled_robot(20.0, 500.0)
    f = linear.full(p, 0.0)
    S = list(f.state_labels)
    a = np.asarray(f.A)[S.index("phi_dot"), S.index("phi")]
    assert 0 < a < 1
    assert auto._roll_pole(p) == pytest.approx(math.sqrt(a), rel=1e-12)


def test_disk_margin_of_a_two_state_loop():
    # L(z) = K (zI - Phi)^-1 Gam of a two-state loop, |S - 1/2| on a fine grid of the
    # unit circle, S = 1 / (1 + L)
    Phi = np.array([[1.1, 0.1], [0.0, 0.9]])
    Gam = np.array([[0.02], [0.1]])
    K = np.array([3.0, 1.5])
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gam @ K.reshape(1, 2)))) < 1
    th = np.linspace(1e-4, math.pi, 200001)
    z = np.exp(1j * th)
    x2 = 0.1 / (z - 0.9)  # (zI - Phi) x = Gam, Phi upper triangular
    x1 = (0.02 + 0.1 * x2) / (z - 1.1)
    L = 3.0 * x1 + 1.5 * x2
    alpha = 1.0 / np.max(np.abs(1.0 / (1.0 + L) - 0.5))
    m = auto.loop_margins(Phi, Gam, K, "Gamma_t", 1.0)
    assert m.disk_alpha == pytest.approx(alpha, rel=1e-4)


def test_worst_margin_ties_go_to_the_first_knot():
    def lm(w, alpha):
        return LoopMargins("Gamma_t", w, 0.5, 2.0, 40.0, alpha, (0.5, 2.0), 30.0)

    d = dataclasses.replace(_hand_design([1.0, 2.0]), margins=(lm(1.0, 0.6), lm(2.0, 0.6)))
    assert d.worst_margins()["Gamma_t"].wheel_speed == 1.0


def test_bryson_gains_of_strong_motors(thesis):
    # peak torques far above need: no doubling of the torque weight, Bryson's rule alone
    c = AutoChoices()
    lim = dataclasses.replace(motor_preset("thesis"), wheel_peak=1e6, turntable_peak=1e6)
    red = linear.lateral_reduced(thesis, 3.0)
    yaw = abs(red.A[0, 1]) * c.roll / abs(red.A[0, 2])
    allow = [c.roll / c.roll_time, c.roll, yaw, c.heading, c.heading, lim.turntable_continuous]
    Phi, Gam = auto._zoh(*auto.lateral_model(thesis, 3.0, 0.0), 0.01)
    want = _bryson_gain(Phi, Gam, allow, 0.01, np.zeros(6), np.inf)
    np.testing.assert_allclose(auto.lateral_gain(thesis, 3.0, c, lim, 0.0), want, rtol=1e-6)
    om = c.speed / thesis.r_w
    allow = [om, c.pitch / c.pitch_time, c.pitch, om * c.speed_integral_time, lim.wheel_continuous]
    Phi, Gam = auto._zoh(*auto.longitudinal_model(thesis, 0.0), 0.01)
    want = _bryson_gain(Phi, Gam, allow, 0.01, np.zeros(5), np.inf)
    np.testing.assert_allclose(auto.longitudinal_gain(thesis, c, lim, 0.0), want, rtol=1e-6)
