"""Turntable momentum and the motors' top speeds in the robust controller's design.

While the wheel slips, the yaw friction takes angular momentum from the robot at its own
rate (6.2) and the turntable motor's reaction keeps it in the turntable; with the
turntable motor on its torque-speed line that momentum is bounded, so ``design --auto``
sizes the heading loop from the motor's top speed.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from unicyclist import linear
from unicyclist.controllers.robust import RobustController
from unicyclist.design.auto import (
    AutoChoices,
    auto_design,
    heading_momentum,
    lateral_gain,
    lateral_model,
    momentum_budget,
    turntable_inertia,
)
from unicyclist.params import motor_limits, motor_preset, preset
from unicyclist.sim import plants
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import simulate
from unicyclist.sim.rides import E1, _prepare, random_robot

TC = (0.019, 0.00924)  # thesis 2.2.1 motor lags
P = preset("thesis")


def _with_eta_dot(p, W):
    """The lateral design model with the turntable speed eta_dot as a seventh state."""
    A, B = lateral_model(p, W, TC[1])
    f = linear.full(p, W)
    A0, B0 = np.asarray(f.A), np.asarray(f.B)
    Aa = np.zeros((7, 7))
    Aa[:6, :6] = A
    Aa[6, :3] = A0[6, 3:6]  # eta_dot row of A.14 on phi_dot, phi, psi_dot
    Aa[6, 5] = B0[6, 1]  # ... and on the lagged turntable torque
    Ba = np.vstack([B, [[0.0]]])
    return Aa, Ba


@pytest.mark.parametrize("p", [P, random_robot(3)], ids=["thesis", "random"])
def test_turntable_speed_is_not_controllable_at_a_held_heading(p):
    """A.14 with viscous yaw friction only: one combination of yaw rate, roll, heading and
    turntable speed (the yaw angular momentum plus the viscous friction's share) is
    conserved whatever the motor does (PBH test at s = 0), and the turntable speed enters
    it with weight J_T / (J_T + J_b). So no state feedback, LQ weight or not, returns eta_dot to zero at a held heading:
    only the Coulomb contact (slip direction, stick) takes momentum out."""
    for W in (1.0, 5.0):
        A, B = _with_eta_dot(p, W)
        M = np.hstack([A, B])
        U, S, _ = np.linalg.svd(M)
        assert S[-1] <= 1e-12 * S[0]
        w = U[:, -1] / U[2, -1]  # normalised on psi_dot
        assert abs(w[6]) > 0.1  # eta_dot is in the conserved quantity
        # J_T (psi_dot + eta_dot) + J_b psi_dot + ...: the body's yaw inertia J_b is
        # n_t / b_t (A.14's yaw row on Gamma_t), the turntable's J_T its spin moment
        J_t = turntable_inertia(p)
        J_b = p.n_t / np.asarray(linear.full(p, W).B)[5, 1]
        assert w[6] == pytest.approx(J_t / (J_t + J_b), rel=1e-6)


@pytest.mark.parametrize("p", [P, random_robot(3), random_robot(11)], ids=["thesis", "r3", "r11"])
def test_turntable_inertia_is_its_spin_moment(p):
    """With the body held, the motor spins the turntable about its own axis: the inertia
    the design reads from A.14 is the turntable's third principal moment (A.14 inputs)."""
    assert turntable_inertia(p) == pytest.approx(p.I3_T, rel=1e-9)


def test_momentum_budget_follows_the_top_speed():
    m = motor_preset("thesis")
    c = AutoChoices()
    b = momentum_budget(P, m, c)
    assert b == pytest.approx(P.I3_T * 0.5 * m.turntable_speed_max / P.n_t, rel=1e-9)
    assert momentum_budget(
        P, replace(m, turntable_speed_max=2 * m.turntable_speed_max), c
    ) == pytest.approx(2 * b)
    assert math.isinf(momentum_budget(P, motor_limits(preset("hobby")), c))


def test_heading_momentum_is_friction_times_net_slip_time():
    m = motor_preset("thesis")
    c = AutoChoices()
    K = lateral_gain(P, 5.0, c, m, TC[1])
    h1 = heading_momentum(P, 5.0, K, c, m, TC[1], 1.0)
    assert h1 > 0.5  # the slow heading loop of the default clips slips for seconds
    assert heading_momentum(P, 5.0, K, c, m, TC[1], 2.0) == pytest.approx(2 * h1)
    assert heading_momentum(P, 5.0, K, c, m, TC[1], 0.0) == 0.0
    fast = replace(c, heading_error_clip=0.5, heading_torque_share=8.0)
    assert heading_momentum(P, 5.0, K, fast, m, TC[1], 1.0) < 0.5 * h1


@pytest.fixture(scope="module")
def designs():
    m = motor_preset("thesis")
    fast = replace(m, turntable_speed_max=10 * m.turntable_speed_max)
    free = replace(m, wheel_speed_max=math.inf, turntable_speed_max=math.inf)
    return {
        "top": auto_design(P, m, time_constants=TC, margins=False),
        "fast_motor": auto_design(P, fast, time_constants=TC, margins=False),
        "no_top": auto_design(P, free, time_constants=TC, margins=False),
    }


def test_design_heading_clips_react_to_the_top_speed(designs):
    c0 = AutoChoices()
    top, fast, free = (
        designs["top"].choices,
        designs["fast_motor"].choices,
        designs["no_top"].choices,
    )
    assert (free.heading_error_clip, free.heading_torque_share) == (
        c0.heading_error_clip,
        c0.heading_torque_share,
    )
    assert top.heading_torque_share > fast.heading_torque_share >= c0.heading_torque_share
    assert top.heading_error_clip <= max(c0.heading_error_clip, c0.momentum_heading_step)
    assert any("fits its budget" in n for n in designs["top"].notes)
    # the gains themselves do not change: only how hard the heading loop is driven
    assert np.array_equal(designs["top"].lateral_gains, designs["no_top"].lateral_gains)
    assert np.array_equal(designs["top"].recovery_gains, designs["no_top"].recovery_gains)


def _turn(d, top: bool):
    W = 5.0
    pl = plants.make_plant("full", P, W)
    sim = _prepare(P, RobustController(d).bind(pl), E1, d.motors, W, d.sample_period, top)
    x0 = pl.initial_state({"phi": math.radians(2.0)})
    return simulate(sim.with_(x0=x0, friction=YawFriction(1.5, 2.25), seed=5))


def test_turn_with_top_speeds_keeps_the_turntable_within_its_budget(designs):
    """0.5 rad heading step at 5 rad/s against 1.5 N m friction (stiction 2.25 N m),
    thesis noise, lags and the 314 rad/s top speeds enforced: the design for the top
    speed settles and leaves the turntable within its budget speed; the default heading
    clips without momentum dumps (a slow turn, the design for a motor without top speed)
    spin the turntable to its top speed and fall."""
    d = designs["top"]
    top = d.motors.turntable_speed_max
    r = _turn(d, True)
    assert r.stop_event is None
    shaft = -P.n_t * r.state("eta_dot")
    assert np.max(np.abs(shaft)) <= 1.02 * top
    last = r.time >= r.time[-1] - 3.0
    assert np.mean(np.abs(shaft[last])) <= d.choices.turntable_speed * top
    err = r.state("psi")[last] - 0.5
    assert np.mean(np.abs(err)) <= 0.02
    # the default clips (a slow turn, the design for a motor without top speed) with
    # neither momentum dumps nor a slewed reference: the turntable reaches its top speed
    # and the robot falls; the dumps alone save the same slow turn
    plain = replace(designs["no_top"].choices, momentum_dump=0.0, heading_rate=0.0)
    slow = _turn(replace(d, choices=plain), True)
    assert slow.stop_event is not None and slow.stop_event.kind == "fall_roll"
    dumped = _turn(replace(d, choices=replace(plain, momentum_dump=0.1)), True)
    assert dumped.stop_event is None


# ------------------------------------------------------ the motors' torque-speed lines


def test_controller_keeps_the_turntable_below_its_top_speed_by_itself(designs):
    """The same turn on a plant whose motors have no top speed: the controller keeps its
    turntable command on the motor's torque-speed line (measured shaft speed), so the
    turntable stays near or below the top speed; with the line off it goes far past."""
    d = designs["top"]
    top = d.motors.turntable_speed_max
    r = _turn(d, False)
    assert r.stop_event is None
    assert np.max(np.abs(P.n_t * r.state("eta_dot"))) <= 1.05 * top
    off = _turn(replace(d, choices=replace(d.choices, motor_speed_line=0.0)), False)
    assert np.max(np.abs(P.n_t * off.state("eta_dot"))) > 1.2 * top


def test_design_files_record_the_line_and_older_files_keep_peak_torques_only(designs):
    from unicyclist.controllers.robust import C_WMAX_T, C_WMAX_W
    from unicyclist.design.auto import dumps_design, loads_design

    d = designs["top"]
    text = dumps_design(d)
    assert "motor_speed_line = 1.0" in text
    pl = plants.make_plant("full", P, 5.0)
    c = RobustController(loads_design(text)).constants(pl)
    assert (c[C_WMAX_W], c[C_WMAX_T]) == (d.motors.wheel_speed_max, d.motors.turntable_speed_max)
    old = loads_design(text.replace("motor_speed_line = 1.0\n", ""))  # written before it
    assert old.choices.motor_speed_line == 0.0
    assert (RobustController(old).constants(pl)[[C_WMAX_W, C_WMAX_T]] == 0.0).all()
    free = RobustController(designs["no_top"]).constants(pl)
    assert (free[[C_WMAX_W, C_WMAX_T]] == 0.0).all()  # motors without top speeds


def test_motor_speed_line_choice_is_zero_or_one():
    from unicyclist.errors import DesignError

    with pytest.raises(DesignError, match="motor_speed_line = 0.5 must be 0 or 1"):
        AutoChoices(motor_speed_line=0.5)


# ------------------------------------------------------------ momentum dumps, slewed turns


def _stuck_with_spinning_turntable(d, share: float, seconds: float = 4.0):
    """The robot upright at 5 rad/s, no heading change, against 6 N m kinematic friction
    (stiction 9 N m: the yaw stays stuck), its turntable spinning at ``share`` of the top
    speed; thesis noise and lags, top speeds enforced."""
    W = 5.0
    pl = plants.make_plant("full", P, W)
    env = replace(E1, heading_step=0.0, duration=seconds)
    sim = _prepare(P, RobustController(d).bind(pl), env, d.motors, W, d.sample_period, True)
    x0 = pl.initial_state({})
    x0[pl.state_names.index("eta_dot")] = -share * d.motors.turntable_speed_max / P.n_t
    return simulate(sim.with_(x0=x0, friction=YawFriction(6.0, 9.0), seed=3))


def test_stuck_robot_dumps_its_turntable_momentum_without_breaking_away(designs):
    """Held yaw, turntable at 80 % of its top speed: the controller brakes the turntable
    while the contact holds, so the floor takes its momentum; the heading hardly moves
    (no breakaway) and the robot rides on. Without dumps the turntable keeps spinning."""
    d = designs["top"]
    r = _stuck_with_spinning_turntable(d, 0.8)
    assert r.stop_event is None
    eta = np.abs(r.state("eta_dot"))
    last = r.time >= r.time[-1] - 1.0
    assert np.max(eta[last]) <= 0.3 * eta[0]
    assert np.max(np.abs(r.state("psi"))) <= 0.03
    off = _stuck_with_spinning_turntable(
        replace(d, choices=replace(d.choices, momentum_dump=0.0)), 0.8
    )
    assert np.min(np.abs(off.state("eta_dot"))[off.time >= off.time[-1] - 1.0]) >= 0.6 * eta[0]


def test_dumps_and_slewed_reference_only_with_a_turntable_top_speed(designs):
    """Motors without top speeds ride exactly as before: no dump, no slewed reference;
    design files written before these choices read 0 (off)."""
    from unicyclist.controllers.robust import C_DUMP_ON, C_HEAD_RATE
    from unicyclist.design.auto import dumps_design, loads_design

    pl = plants.make_plant("full", P, 5.0)
    top = RobustController(designs["top"]).constants(pl)
    assert top[C_DUMP_ON] == AutoChoices().momentum_dump > 0.0
    assert top[C_HEAD_RATE] == pytest.approx(
        AutoChoices().heading_rate * designs["top"].sample_period
    )
    free = RobustController(designs["no_top"]).constants(pl)
    assert free[C_DUMP_ON] == 0.0 and free[C_HEAD_RATE] == 0.0
    text = dumps_design(designs["top"])
    assert "momentum_dump = 0.1" in text and "heading_rate = 1.0" in text
    old = loads_design(
        text.replace("momentum_dump = 0.1\n", "").replace("heading_rate = 1.0\n", "")
    )
    assert (old.choices.momentum_dump, old.choices.heading_rate) == (0.0, 0.0)
    c = RobustController(old).constants(pl)
    assert c[C_DUMP_ON] == 0.0 and c[C_HEAD_RATE] == 0.0


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("momentum_dump", 1.0),
        ("momentum_dump", -0.1),
        ("heading_rate", -1.0),
        ("heading_rate", math.inf),
    ],
)
def test_dump_and_heading_rate_choices_are_checked(name, bad):
    from unicyclist.errors import DesignError

    with pytest.raises(DesignError, match=rf"auto design {name} = "):
        AutoChoices(**{name: bad})


# ------------------------------------------------------- heading hops, the dump's slip test


def test_hop_momentum_is_the_turntable_budget_over_the_friction():
    """One hop may slip for (1 - hop_ready) L / F, L = J_T omega_max / n_t; a dump empties
    a full turntable in L / min(F_s, n_t Gamma_peak) at best (6.2 momentum bookkeeping)."""
    from unicyclist.design.auto import hop_momentum
    from unicyclist.errors import DesignError

    m = motor_preset("thesis")
    c = AutoChoices()
    L, ts, td = hop_momentum(P, m, c, 10.0)
    assert L == pytest.approx(P.I3_T * m.turntable_speed_max / P.n_t, rel=1e-12)
    assert L == pytest.approx(5.236, abs=1e-3)  # 0.6 kg m^2 x 314.16 / 36 rad/s
    assert ts == pytest.approx((1.0 - c.hop_ready) * L / 10.0)
    assert td == pytest.approx(L / 15.0)  # stiction 1.5 x 10 N m, below n_t x peak = 69 N m
    assert hop_momentum(P, m, c, 10.0, stiction=100.0)[2] == pytest.approx(
        L / (P.n_t * m.turntable_peak)
    )
    assert hop_momentum(P, m, c, 5.0)[1] == pytest.approx(2.0 * ts)
    assert all(math.isinf(v) for v in hop_momentum(P, motor_limits(preset("hobby")), c, 1.0))
    with pytest.raises(DesignError, match="friction = 0.0 N m must be positive"):
        hop_momentum(P, m, c, 0.0)


def _hop_turn(d, seconds: float = 12.0):
    """0.5 rad heading step at 2 s, 8 rad/s against 8 N m (stiction 12 N m), 1 deg roll,
    thesis noise and lags, top speeds enforced."""
    W = 8.0
    pl = plants.make_plant("full", P, W)
    env = replace(E1, duration=seconds)
    sim = _prepare(P, RobustController(d).bind(pl), env, d.motors, W, d.sample_period, True)
    x0 = pl.initial_state({"phi": math.radians(1.0)})
    return simulate(sim.with_(x0=x0, friction=YawFriction(8.0, 12.0), seed=5))


def test_heading_turns_in_hops_with_the_turntable_emptied_between_them(designs):
    """High friction at a high wheel speed: the heading reference moves in hops of at most
    ``heading_hop``, each started only once the turntable is below ``hop_ready`` of its top
    speed, and the turn settles without the turntable reaching its top speed; the same
    turn slewed at ``heading_rate`` (no hops) spins it to its top speed and falls."""
    d = designs["top"]
    c = d.choices
    top = d.motors.turntable_speed_max
    r = _hop_turn(d)
    assert r.stop_event is None
    ref = r.estimate("heading_reference")
    steps = np.diff(ref)
    moved = np.flatnonzero(np.abs(steps) > 1e-12)
    assert 5 <= moved.size <= 8  # 0.5 rad in hops of at most 0.1 rad
    assert np.max(np.abs(steps)) <= c.heading_hop + 1e-12
    shaft = np.abs(P.n_t * r.state("eta_dot"))
    assert np.all(shaft[moved + 1] <= 1.1 * c.hop_ready * top)  # the measured speed, noisy
    assert np.max(shaft) < top
    last = r.time >= r.time[-1] - 3.0
    assert np.mean(np.abs(r.state("psi")[last] - 0.5)) <= 0.02
    slew = _hop_turn(replace(d, choices=replace(c, heading_hop=0.0)))
    assert slew.stop_event is not None and slew.stop_event.kind == "fall_roll"


def _dump_breaks_loose(d, level: float, held: float) -> float:
    """One controller sample with a dump at ``level`` N m (motor) that has just broken the
    wheel loose (the gyro reads it yawing the way the dump pushes for the set time) while
    the modelled motor torque in the dump's direction is ``held``; returns the new cap."""
    from unicyclist.controllers import robust as rb

    pl = plants.make_plant("full", P, 5.0)
    bound = RobustController(d).bind(pl)
    c = bound.constants
    z = bound.initial_state.copy()
    names = pl.state_names
    y = np.zeros(len(names))
    y[names.index("Omega")] = 5.0
    top = d.motors.turntable_speed_max
    y[names.index("eta_dot")] = -0.8 * top / P.n_t  # shaft speed +0.8 top: the dump brakes < 0
    y[names.index("psi_dot")] = -0.1  # the body yaws the way the dump's reaction pushes it
    z[rb.Z_DMP] = level
    z[rb.Z_AT] = -held
    z[rb.Z_DSLIP] = c[rb.C_DUMP_SLIP_N] - 1.0
    u = np.zeros(2)
    rb.robust_kernel(1.0, z, y, np.array([0.0, 5.0]), c, u)
    assert z[rb.Z_DMP] == 0.0 and z[rb.Z_DSLIP] == 0.0  # the dump stopped
    return float(z[rb.Z_DCAP])


def test_dump_slip_test_reads_the_whole_torque_the_contact_held(designs):
    """The wheel slips the way a 0.2 N m dump pushes while the loop held 0.8 N m more the
    same way: the contact held 1 N m, so the new cap is 0.7 x 1 N m (the stiction is
    about that, not 0.2 N m); the old test (``dump_held_torque = 0``) caps at 0.7 x 0.2.
    A held torque below the dump's own level leaves the dump's level as the measure."""
    d = designs["top"]
    frac = d.choices.dump_cap_fraction
    assert _dump_breaks_loose(d, 0.2, 1.0) == pytest.approx(frac * 1.0)
    assert _dump_breaks_loose(d, 0.2, 0.1) == pytest.approx(frac * 0.2)
    old = replace(d, choices=replace(d.choices, dump_held_torque=0.0))
    assert _dump_breaks_loose(old, 0.2, 1.0) == pytest.approx(frac * 0.2)
    half = replace(d, choices=replace(d.choices, dump_cap_fraction=0.5))
    assert _dump_breaks_loose(half, 0.2, 1.0) == pytest.approx(0.5)


def test_hop_and_slip_test_choices_in_design_files(designs):
    """Design files record the new choices; files written before them read hops and the
    whole-torque slip test off and the dump's cap fraction 0.7 and slip rate 3 x the stuck
    threshold (what the controller used before they were choices)."""
    from unicyclist.controllers.robust import (
        C_DUMP_CAP_FRAC,
        C_DUMP_HELD,
        C_DUMP_SLIP_RATE,
        C_HOP,
        C_HOP_DONE,
        C_HOP_READY,
    )
    from unicyclist.design.auto import dumps_design, loads_design

    d = designs["top"]
    pl = plants.make_plant("full", P, 5.0)
    c = RobustController(d).constants(pl)
    ch = d.choices
    assert (c[C_HOP], c[C_HOP_DONE], c[C_HOP_READY]) == (
        ch.heading_hop,
        0.5 * ch.heading_hop,
        ch.hop_ready,
    )
    assert c[C_DUMP_HELD] == 1.0
    text = dumps_design(d)
    for k in (
        "heading_hop = 0.1",
        "hop_ready = 0.15",
        "dump_held_torque = 1.0",
        "dump_cap_fraction = 0.7",
        "dump_slip_rate = 3.0",
    ):
        assert k in text
    for k in (
        "heading_hop",
        "hop_ready",
        "dump_held_torque",
        "dump_cap_fraction",
        "dump_slip_rate",
    ):
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(f"{k} ="))
    old = loads_design(text)
    assert (old.choices.heading_hop, old.choices.dump_held_torque) == (0.0, 0.0)
    co = RobustController(old).constants(pl)
    assert co[C_HOP] == 0.0 and co[C_DUMP_HELD] == 0.0
    assert co[C_DUMP_CAP_FRAC] == 0.7
    assert co[C_DUMP_SLIP_RATE] == pytest.approx(3.0 * old.choices.friction_rate_threshold)
    free = RobustController(designs["no_top"]).constants(pl)
    assert free[C_HOP] == 0.0  # no top speed: no hops


@pytest.mark.parametrize(
    ("name", "bad", "msg"),
    [
        ("heading_hop", -0.1, ">= 0"),
        ("heading_hop", math.nan, ">= 0"),
        ("hop_ready", 0.0, r"in \(0, 1\)"),
        ("hop_ready", 1.0, r"in \(0, 1\)"),
        ("dump_cap_fraction", 0.0, r"in \(0, 1\]"),
        ("dump_cap_fraction", 1.5, r"in \(0, 1\]"),
        ("dump_slip_rate", 0.0, "positive"),
        ("dump_held_torque", 0.5, "0 or 1"),
    ],
)
def test_hop_and_slip_test_choices_are_checked(name, bad, msg):
    from unicyclist.errors import DesignError

    with pytest.raises(DesignError, match=rf"auto design {name} = .* must be {msg}"):
        AutoChoices(**{name: bad})
