"""The turntable-momentum sizing of ``design --auto`` against a loop simulated here.

:func:`unicyclist.design.auto.heading_momentum` answers a heading step with the
discrete lateral loop, its heading error and integral clipped as the controller clips
them, and counts the friction's take while the wheel slips (6.2). Here the same loop is
written out from that description (its own ZOH, state by state), on gains chosen so
that each clip binds in turn and on a loop slow enough to slip past the 8 s horizon;
the choice of the heading clips (:data:`HEADING_SPEEDUPS`) is checked for minimality on
the thesis robot and on a heavy robot whose friction scale is not 1, and the design
notes for motors with and without top speeds.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from unicyclist.design import auto
from unicyclist.design.auto import AutoChoices
from unicyclist.params import friction_scale, motor_preset, preset

from .robots import scaled_robot

TC = (0.019, 0.00924)  # thesis 2.2.1 motor lags
P = preset("thesis")
M = motor_preset("thesis")
W = 5.0


def reference_momentum(
    p, wheel_speed, K, c, motors, tau_t, friction, horizon=8.0, integral_share_clip=True
):
    """Friction times the net slipping time of the clipped discrete loop's step answer.

    States [phi_dot, phi, psi_dot, e_psi, integral of e_psi, a_t]; the error fed back is
    clipped at min(heading_error_clip, share x peak / |K_e|), the integral at
    min(heading x integral time, share x peak / |K_i|) and integrated only while the
    command is below the peak and the error unclipped; the command saturates at the peak.
    """
    A, B = auto.lateral_model(p, wheel_speed, tau_t)
    n = A.shape[0]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * c.sample_period)
    Phi, Gam = E[:n, :n], E[:n, n]
    k = np.ravel(K)
    peak = motors.turntable_peak
    e_clip = c.heading_error_clip
    if k[3]:
        e_clip = min(e_clip, c.heading_torque_share * peak / abs(k[3]))
    i_clip = c.heading * c.heading_integral_time
    if k[4] and integral_share_clip:
        i_clip = min(i_clip, c.heading_torque_share * peak / abs(k[4]))
    att = np.zeros(3)  # phi_dot, phi, psi_dot
    lag = 0.0
    err = -c.momentum_heading_step
    integral = 0.0
    net = 0.0
    for _ in range(round(horizon / c.sample_period)):
        fed = float(np.clip(err, -e_clip, e_clip))
        integral = float(np.clip(integral, -i_clip, i_clip))
        x = np.r_[att, fed, integral, lag]
        ask = -float(k @ x)
        u = float(np.clip(ask, -peak, peak))
        if abs(ask) < peak and abs(err) <= e_clip:
            integral += c.sample_period * fed
        x = Phi @ x + Gam * u
        err += x[3] - fed
        att, lag = x[:3], x[5]
        if abs(att[2]) > c.friction_rate_threshold:
            net += c.sample_period * (1.0 if att[2] > 0 else -1.0)
    return friction * abs(net)


@pytest.fixture(scope="module")
def K():
    return auto.lateral_gain(P, W, AutoChoices(), M, TC[1]).ravel()


def _cases(K):
    c0 = AutoChoices()
    slow = replace(c0, heading_torque_share=0.2)  # still slipping after 20 s
    k_no_i = K.copy()
    k_no_i[4] = 0.0
    k_no_e = K.copy()
    k_no_e[3] = 0.0  # the heading held by the integral alone
    # a weak heading gain and a stiff integral: the error is fed unclipped early and the
    # integral reaches its clips
    k_int = K.copy()
    k_int[3] *= 0.1
    k_int[4] *= 3.0
    c_int = replace(c0, heading_error_clip=0.6)
    return {
        "default": (K, c0),
        # the integral's torque-share clip binds (1 x peak / |K_i|, below 0.2 x 2 rad s)
        "long integral time": (k_int, replace(c_int, heading=0.2, heading_integral_time=2.0)),
        # its own clip binds (0.05 x 4 rad s)
        "integral clip binds": (k_int, replace(c_int, heading=0.05, heading_integral_time=4.0)),
        "no integral gain": (k_no_i, replace(c0, heading_integral_time=0.5)),
        "no heading gain": (k_no_e, replace(c0, heading_integral_time=2.0)),
        "slow turn": (K, slow),
        # the clip equal to the step: the first sample's error is fed unclipped
        "clip at the step": (
            k_int,
            replace(c_int, heading_error_clip=0.5, heading_torque_share=8.0),
        ),
    }


@pytest.mark.parametrize(
    "case",
    [
        "default",
        "long integral time",
        "integral clip binds",
        "no integral gain",
        "no heading gain",
        "slow turn",
        "clip at the step",
    ],
)
def test_heading_momentum_against_the_loop_written_out(K, case):
    k, c = _cases(K)[case]
    got = auto.heading_momentum(P, W, k, c, M, TC[1], 1.7)
    assert got == pytest.approx(reference_momentum(P, W, k, c, M, TC[1], 1.7), rel=1e-9, abs=1e-12)


def test_the_cases_are_sensitive(K):
    # each case is one where a changed rule would change the answer: the horizon, the
    # integral's clip (product of allowance and time), the integral gain's torque clip
    cs = _cases(K)
    k, c = cs["slow turn"]
    assert reference_momentum(P, W, k, c, M, TC[1], 1.0) != pytest.approx(
        reference_momentum(P, W, k, c, M, TC[1], 1.0, horizon=9.0), rel=1e-3
    )
    k, c = cs["integral clip binds"]
    base = reference_momentum(P, W, k, c, M, TC[1], 1.0)
    other = replace(c, heading_integral_time=1.0 / c.heading_integral_time)
    assert base != pytest.approx(reference_momentum(P, W, k, other, M, TC[1], 1.0), rel=1e-3)
    k, c = cs["long integral time"]
    base = reference_momentum(P, W, k, c, M, TC[1], 1.0)
    assert base != pytest.approx(
        reference_momentum(P, W, k, c, M, TC[1], 1.0, integral_share_clip=False), rel=1e-3
    )


def test_heading_momentum_starts_from_a_zero_integral(K):
    # from rest with no integral yet: with a stiff integral gain, a nonzero start would
    # push the turntable at once
    k = K.copy()
    k[4] *= 30.0
    c = replace(AutoChoices(), heading_integral_time=5.0, heading_torque_share=8.0)
    got = auto.heading_momentum(P, W, k, c, M, TC[1], 1.0)
    assert got == pytest.approx(reference_momentum(P, W, k, c, M, TC[1], 1.0), rel=1e-9)


@pytest.mark.parametrize(
    "robot,top_speed,factor",
    [
        ("thesis", 1.0, 8.0),
        ("thesis", 1.6, 4.0),
        ("thesis", 3.0, 2.0),
        ("thesis", 6.0, 1.0),
        ("heavy", 1.0, 8.0),
    ],
)
def test_heading_clips_chosen_by_the_first_doubling_that_fits(robot, top_speed, factor):
    # the clip and torque share are raised by 1, 2, 4, 8 until a heading step fits the
    # momentum budget (which grows with the turntable's top speed) at every knot, against
    # the design friction scaled by M g r_w
    p = P if robot == "thesis" else scaled_robot(1.5, 120.0)
    m = replace(M, turntable_speed_max=top_speed * M.turntable_speed_max)
    c = AutoChoices()
    knots = np.geomspace(c.speed_range[0] / p.r_w, c.speed_range[1] / p.r_w, c.knots)
    Kl = np.array([auto.lateral_gain(p, w, c, m, TC[1])[0] for w in knots])
    F = c.design_friction * friction_scale(p)
    if robot == "heavy":
        assert friction_scale(p) > 2.0
    budget = auto.momentum_budget(p, m, c)
    cs, note = auto._heading_for_momentum(p, knots, Kl, c, m, TC[1])
    assert cs.heading_torque_share / c.heading_torque_share == factor
    cap = max(c.heading_error_clip, c.momentum_heading_step)
    assert cs.heading_error_clip == pytest.approx(min(c.heading_error_clip * factor, cap))
    assert f"(x{factor:g})" in note

    def cost(s):
        t = replace(
            c,
            heading_error_clip=min(c.heading_error_clip * s, cap),
            heading_torque_share=c.heading_torque_share * s,
        )
        return max(
            auto.heading_momentum(p, w, k, t, m, TC[1], F) for w, k in zip(knots, Kl, strict=True)
        )

    fits = cost(factor) <= budget
    assert ("does NOT fit" not in note) == fits
    if fits:
        assert all(cost(s) > budget for s in (1.0, 2.0, 4.0, 8.0) if s < factor)
    else:
        assert factor == 8.0


@pytest.fixture(scope="module")
def designs():
    free = replace(M, wheel_speed_max=math.inf, turntable_speed_max=math.inf)
    off = AutoChoices(motor_speed_line=0.0, momentum_dump=0.0, heading_rate=0.0)
    return {
        "top": auto.auto_design(P, M, time_constants=TC, margins=False),
        "no_top": auto.auto_design(P, free, time_constants=TC, margins=False),
        "top_off": auto.auto_design(P, M, choices=off, time_constants=TC, margins=False),
        "top_slewed": auto.auto_design(
            P, M, choices=AutoChoices(heading_hop=0.0), time_constants=TC, margins=False
        ),
    }


NOTES = (
    "commands kept on the motors' torque-speed lines",
    "momentum dumps:",
    "heading turns in hops of at most",
    "heading reference slewed at",
)


def test_notes_of_the_top_speed_measures(designs):
    # each measure that needs a top speed is stated where it is used, and only there;
    # the heading turns in hops (with dumps) or, without hops, its reference is slewed
    for key, want in (
        ("top", (True, True, True, False)),
        ("no_top", (False,) * 4),
        ("top_off", (False,) * 4),
        ("top_slewed", (True, True, False, True)),
    ):
        notes = designs[key].notes
        got = tuple(any(n.startswith(s) for n in notes) for s in NOTES)
        assert got == want, key
    top = designs["top"].notes
    assert any("top speeds wheel" in n and "turntable" in n for n in top)
    assert any(n.startswith("momentum dumps:") and "0.1 x its top speed" in n for n in top)
    assert any(n.startswith("heading turns in hops of at most 0.1 rad") for n in top)
    slewed = designs["top_slewed"].notes
    assert any(n.startswith("heading reference slewed at 1 rad/s") for n in slewed)


def test_wheel_top_speed_alone_keeps_the_line_note():
    # a wheel motor with a top speed and a turntable motor without: the torque-speed line
    # is kept (for the wheel), no dump or slewed reference
    m = replace(M, turntable_speed_max=math.inf)
    d = auto.auto_design(P, m, time_constants=TC, margins=False)
    got = tuple(any(n.startswith(s) for n in d.notes) for s in NOTES)
    assert got == (True, False, False, False)
    line = next(n for n in d.notes if n.startswith(NOTES[0]))
    assert "wheel" in line and "turntable" not in line


def test_dump_counts_a_breakaway_after_three_samples(designs):
    # 0.03 s of yaw the way the dump pushes: three samples at T = 0.01 s (at least two)
    from unicyclist.controllers.robust import C_DUMP_SLIP_N, RobustController
    from unicyclist.sim import plants

    d = designs["top"]
    assert d.choices.dump_slip_time == 0.03 and d.sample_period == 0.01
    c = RobustController(d).constants(plants.make_plant("full", P, 5.0))
    assert c[C_DUMP_SLIP_N] == 3


def test_dump_cap_recovers_in_one_second(designs):
    # after a breakaway the dump's cap climbs back to the peak torque in 1 s: per sample,
    # the peak times T / 1 s
    from unicyclist.controllers.robust import C_DUMP_CAP_UP, RobustController
    from unicyclist.sim import plants

    d = designs["top"]
    assert d.choices.dump_cap_recovery == 1.0
    c = RobustController(d).constants(plants.make_plant("full", P, 5.0))
    assert c[C_DUMP_CAP_UP] == pytest.approx(d.motors.turntable_peak * 0.01 / 1.0, rel=1e-12)


def test_turntable_inertia_with_a_unit_input_column():
    # n_t equal to I3_T: the motor's input column sums to exactly one
    assert auto.turntable_inertia(P.replace(n_t=P.I3_T)) == pytest.approx(P.I3_T, rel=1e-12)


@pytest.mark.parametrize("stiction", [math.inf, 1.9, math.nan])
def test_hop_momentum_rejects_a_stiction_below_the_friction_or_not_finite(stiction):
    from unicyclist.errors import DesignError

    with pytest.raises(DesignError, match="stiction = "):
        auto.hop_momentum(P, M, AutoChoices(), 2.0, stiction)


def test_hop_note_states_the_scaled_design_friction():
    # the heavy robot's design friction is 2 N m x M g r_w over the thesis robot's
    from unicyclist.params import motor_limits

    p = scaled_robot(1.5, 120.0)
    # its default motors (the thesis's torques scaled by M g r_w), with the thesis's top speeds
    m = replace(
        motor_limits(p, None),
        wheel_speed_max=M.wheel_speed_max,
        turntable_speed_max=M.turntable_speed_max,
    )
    d = auto.auto_design(p, m, time_constants=TC, margins=False)
    F = AutoChoices().design_friction * friction_scale(p)
    hop = next(n for n in d.notes if n.startswith("heading turns in hops"))
    assert f"at the design friction {F:.3g} N m" in hop
    # and what a hop may slip, and a dump takes, at five times that friction
    _, ts5, td5 = auto.hop_momentum(p, m, d.choices, 5.0 * F)
    assert f"{ts5:.3g} s at 5 x it, where a dump empties it in {td5:.3g} s" in hop


def test_hop_momentum_takes_a_stiction_equal_to_the_friction():
    L, _, td = auto.hop_momentum(P, M, AutoChoices(), 2.0, 2.0)
    assert td == pytest.approx(L / min(2.0, P.n_t * M.turntable_peak), rel=1e-12)


def test_dump_cap_fraction_may_be_one():
    # the cap after a breakaway is a share of the torque that broke it, at most all of it
    from unicyclist.errors import DesignError

    assert AutoChoices(dump_cap_fraction=1.0).dump_cap_fraction == 1.0
    with pytest.raises(DesignError, match="dump_cap_fraction = "):
        AutoChoices(dump_cap_fraction=1.01)
