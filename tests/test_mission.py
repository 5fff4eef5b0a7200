"""The mission supervisor (issue 25, item 4): the whole ride in one compiled step.

Its switches on measured inputs (what runs in each mode, what each switch resets), its
speed reference (ramps, the start speed, the handover), a whole mission of the thesis
robot on the full plant with sensor noise, motor lags and limits, stick-slip friction and
a computation delay, its verdict, its campaign and its firmware.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from unicyclist.controllers import mission as M
from unicyclist.controllers import policy as P
from unicyclist.controllers import robust as R
from unicyclist.controllers.mission import MissionSupervisor, mission_kernel
from unicyclist.controllers.robust import RobustController
from unicyclist.errors import ControllerError, SimulationError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import preset
from unicyclist.sim.plants import make_plant
from unicyclist.sim.riders import robust_design
from unicyclist.sim.scenarios.mission import (
    MissionPlan,
    judge_mission,
    mission_references,
    mission_supervisor,
)

I = {n: i for i, n in enumerate(NONLINEAR_STATES)}


@pytest.fixture(scope="module")
def thesis_sup():
    return mission_supervisor(preset("thesis"))


@pytest.fixture(scope="module")
def bound(thesis_sup):
    return thesis_sup.bind(make_plant("full", preset("thesis"), 0.0))


class Driver:
    """The compiled kernel sample by sample on given measurements and references."""

    def __init__(self, b):
        self.c = b.constants
        self.z = b.initial_state.copy()
        self.k = 0
        self.T = float(self.c[M.C_T])

    def step(self, y, omega_c, psi_c=0.0):
        u = np.zeros(3)
        r = np.array([psi_c, omega_c])
        mission_kernel(self.k * self.T, self.z, np.asarray(y, dtype=float), r, self.c, u)
        self.k += 1
        self.last_u = u
        return u

    @property
    def mode(self):
        return M.MODES[int(self.z[M.Z_MODE])]

    @property
    def ref(self):
        return float(self.z[M.Z_REF])

    def ride_state(self, name):
        zr = int(self.c[M.C_Z_RIDE])
        return float(self.z[zr + R.STATE.at(name)])

    def hold_state(self, name, n=1):
        zh = int(self.c[M.C_Z_HOLD]) + P.STATE.at(name)
        return self.z[zh : zh + n]


def measured(**v):
    y = np.zeros(len(NONLINEAR_STATES))
    for k, x in v.items():
        y[I[k]] = x
    return y


def test_defaults_scale_with_the_riding_design(thesis_sup):
    """Every threshold comes from the riding design's lowest scheduled speed, not from
    the thesis robot (which is what makes them carry to another robot)."""
    lo = float(np.min(thesis_sup.riding.design.knots))
    hi = float(np.max(thesis_sup.riding.design.knots))
    assert thesis_sup.start_speed == pytest.approx(min(6 * lo, hi))
    assert thesis_sup.accel == pytest.approx(thesis_sup.start_speed)
    assert thesis_sup.decel == pytest.approx(0.5 * lo)
    assert thesis_sup.hand_speed == pytest.approx(2 * lo)
    assert thesis_sup.rest == pytest.approx(0.01 * lo)
    d = thesis_sup.to_dict()
    assert d["riding"]["name"] == "robust" and d["station"]["name"] == "station_policy"


def test_a_command_within_rest_holds_and_a_new_start_forgets_the_last_ride(bound, thesis_sup):
    d = Driver(bound)
    for _ in range(10):
        d.step(measured(), 0.5 * thesis_sup.rest)  # within rest: a hold
    assert d.mode == "hold"
    # a ride whose heading stays off its command winds up the heading integral
    for _ in range(400):
        d.step(measured(Omega=4.0), 4.0, psi_c=0.05)
    wound = d.ride_state("int_e_psi")
    assert abs(wound) > 0.005  # at its clamp
    d.step(measured(Omega=4.0), 0.0)
    d.step(measured(Omega=0.5 * thesis_sup.hand_speed), 0.0)
    assert d.mode == "hold"
    d.step(measured(), 4.0, psi_c=0.05)  # a new start: the riding state from scratch
    assert d.mode == "ride"
    assert abs(d.ride_state("int_e_psi")) <= 0.01 * 0.05 + 1e-12  # one sample's worth
    assert d.ride_state("dump_cap") == thesis_sup.riding.design.motors.turntable_peak


def test_a_backward_start_below_the_start_speed_heads_for_it_backwards(bound, thesis_sup):
    d = Driver(bound)
    refs = []
    for k in range(200):
        d.step(measured(Omega=0.0 if k == 0 else 0.9 * refs[-1]), -0.5)
        refs.append(d.ref)
    assert min(refs) == pytest.approx(-thesis_sup.start_speed)


def test_the_record_and_the_exercise(thesis_sup, bound):
    d = thesis_sup.to_dict()
    for k in ("rest", "start_speed", "accel", "decel", "hand_speed", "hand_roll"):
        assert d[k] == getattr(thesis_sup, k)
    assert d["accel"] != d["decel"]
    assert bound.description == d
    assert bound.state_layout is M.STATE and bound.state_names == M.STATE.names
    sup = MissionSupervisor(thesis_sup.riding, thesis_sup.station, hand_speed=2.9)
    for W in (1.0, 5.0):
        ex = sup.exercise(W)
        top = max(W, sup.start_speed)
        assert ex["duration"] == pytest.approx(8.0 + (top - 2.9) / sup.decel + 4.0)
        assert ex["initial"] == {"Omega": 0.0, "phi": 0.005}
        t = np.array([0.0, 1.99, 2.0, 3.99, 4.0, 7.99, 8.0, 30.0])
        np.testing.assert_array_equal(
            ex["references"]["Omega_c"](t), [0, 0, top, top, top, top, 0, 0]
        )
        np.testing.assert_array_equal(
            ex["references"]["psi_c"](t), [0, 0, 0, 0, 0.3, 0.3, 0.3, 0.3]
        )


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"rest": -0.1}, "mission rest"),
        ({"start_speed": 0.0}, "mission start_speed"),
        ({"accel": math.nan}, "mission accel"),
        ({"decel": -1.0}, "mission decel"),
        ({"hand_speed": 0.0}, "mission hand_speed"),
        ({"hand_roll": math.inf}, "mission hand_roll"),
        ({"rest": 5.0, "start_speed": 4.0}, "must be below its start speed"),
        ({"rest": 4.0, "start_speed": 4.0}, "must be below its start speed"),
    ],
)
def test_bad_settings_are_refused_by_name(thesis_sup, kw, match):
    with pytest.raises(ControllerError, match=match):
        MissionSupervisor(thesis_sup.riding, thesis_sup.station, **kw)


def test_policy_of_another_period_or_robot_is_refused(thesis_sup):
    other = replace(thesis_sup.station, sample_period=0.02)
    with pytest.raises(ControllerError, match="runs at 0.02 s, its riding controller at 0.01 s"):
        MissionSupervisor(thesis_sup.riding, other)
    hobby = preset("hobby")
    sup = MissionSupervisor(RobustController(robust_design(hobby)), thesis_sup.station)
    with pytest.raises(ControllerError, match="was made for robot .*not this one"):
        sup.bind(make_plant("full", hobby, 0.0))


def test_hold_runs_the_policy_alone(bound):
    """At rest command the supervisor is the station policy, sample for sample."""
    pol = P.policy_for(preset("thesis"))
    pb = pol.bind(make_plant("full", preset("thesis"), 0.0))
    d = Driver(bound)
    zp = pb.initial_state.copy()
    rng = np.random.default_rng(1)
    for k in range(12):
        y = measured(Omega=rng.normal(0, 0.3), phi=rng.normal(0, 0.01), theta=rng.normal(0, 0.01))
        u = d.step(y, 0.0)
        up = np.zeros(3)
        P.policy_kernel(k * 0.01, zp, y, pb.constants, up)
        np.testing.assert_array_equal(u, up)
        assert d.mode == "hold"
    assert int(d.z[M.Z_SWITCHES]) == 0


def test_start_resets_the_riding_controller_from_the_measurements(bound, thesis_sup):
    d = Driver(bound)
    for _ in range(5):
        d.step(measured(Omega=-0.3, phi=0.004), 0.0)
    last = d.hold_state("command", 2).copy()
    y = measured(Omega=-0.3, phi=0.03, theta=-0.02, psi=1.2)
    d.step(y, 5.0, psi_c=0.0)
    assert d.mode == "ride" and int(d.z[M.Z_SWITCHES]) == 1
    # the wheel swings backwards in the hold: the reference starts from standstill and
    # has taken one step of the start's acceleration
    assert d.ref == pytest.approx(thesis_sup.accel * 0.01)
    assert d.z[M.Z_ORIGIN] == pytest.approx(1.2)
    # the modelled motor torques start at the policy's last commands, then take one lag
    # step towards this sample's commands
    u = d.last_u
    for name, j in (("a_w", 0), ("a_t", 1)):
        lag = math.exp(-0.01 / thesis_sup.riding.design.time_constants[j])
        assert d.ride_state(name) == pytest.approx(lag * last[j] + (1 - lag) * u[j], abs=1e-12)
        assert last[j] != 0.0
    assert d.ride_state("heading_reference") == pytest.approx(1.2, abs=0.2)
    # the riding controller starts from what is measured, not where the hold left it
    assert d.ride_state("phi_hat") == pytest.approx(0.03, abs=0.003)
    assert d.ride_state("theta_hat") == pytest.approx(-0.02, abs=0.002)


@pytest.mark.parametrize("om", [0.1, 0.6])
def test_a_start_with_the_wheel_rolling_the_commanded_way_starts_from_its_speed(bound, om):
    d = Driver(bound)
    d.step(measured(), 0.0)
    d.step(measured(Omega=om), 5.0)
    assert d.mode == "ride"
    assert d.ref == pytest.approx(om + float(bound.constants[M.C_ACCEL]) * 0.01)
    # the wheel-speed estimate starts at the measured speed (then one filter step)
    assert d.ride_state("wheel_speed_estimate") == pytest.approx(om, abs=0.01)


def test_start_heads_for_the_start_speed_then_the_command(bound, thesis_sup):
    """A command below the start speed is reached from above: first the start speed,
    then (under way) the command; the heading origin is set on getting under way."""
    d = Driver(bound)
    want = 0.5 * thesis_sup.start_speed
    refs = []
    for k in range(1000):  # 1 s up to the start speed, 6 s down to the command
        # the measured wheel follows the reference with a lag
        om = 0.0 if k == 0 else 0.9 * refs[-1]
        d.step(measured(Omega=om, psi=0.1 * k * 0.01), want)
        refs.append(d.ref)
        if d.z[M.Z_STARTED] == 1.0 and "under_way" not in locals():
            under_way = k
            # the heading loop starts afresh from here: its reference at the heading,
            # its integral (wound by the start's yaw) from one sample's worth
            assert d.ride_state("heading_reference") == pytest.approx(0.1 * k * 0.01)
            assert abs(d.ride_state("int_e_psi")) < 1e-9
        elif k == 50:
            assert abs(d.ride_state("int_e_psi")) > 1e-4  # the start's yaw winds it
    assert "under_way" in locals()
    refs = np.array(refs)
    assert refs.max() == pytest.approx(thesis_sup.start_speed)
    assert refs[-1] == pytest.approx(want, abs=1e-9)
    assert d.z[M.Z_STARTED] == 1.0
    # the origin is the heading when the wheel reached 0.9 of the command
    assert 0.0 < d.z[M.Z_ORIGIN] < 0.1 * 4.0
    steps = np.diff(refs)
    assert steps.max() <= thesis_sup.accel * 0.01 + 1e-12
    assert -steps.min() <= thesis_sup.decel * 0.01 + 1e-12


def test_stop_ramps_down_and_hands_over_only_when_slow_and_upright(bound, thesis_sup):
    d = Driver(bound)
    for _ in range(30):  # a hold first: the policy dead-reckons an offset
        d.step(measured(Omega=0.8, psi=0.3), 0.0)
    assert np.all(d.hold_state("offset", 2) != 0.0)
    d.step(measured(), 4.0)
    for _ in range(300):
        d.step(measured(Omega=4.0), 4.0)
    assert d.mode == "ride" and d.ref == pytest.approx(4.0)
    d.step(measured(Omega=4.0), 0.0)
    assert d.mode == "stop"
    r0 = d.ref
    d.step(measured(Omega=4.0), 0.0)
    assert r0 - d.ref == pytest.approx(thesis_sup.decel * 0.01)
    # slow but rolled: no handover
    hs = thesis_sup.hand_speed
    d.step(measured(Omega=0.5 * hs, phi=2 * thesis_sup.hand_roll), 0.0)
    assert d.mode == "stop"
    # a ride command again before the handover rides again
    d.step(measured(Omega=0.5 * hs), 3.0)
    assert d.mode == "ride"
    d.step(measured(Omega=0.5 * hs), 0.0)
    assert d.mode == "stop"
    d.step(measured(Omega=0.5 * hs, phi=0.5 * thesis_sup.hand_roll), 0.0)
    assert d.mode == "hold" and d.ref == 0.0
    assert np.all(d.hold_state("offset", 2) == 0.0)  # a new hold point
    assert d.hold_state("k")[0] == 1.0  # its first call was this sample's
    assert int(d.z[M.Z_SWITCHES]) == 5


def test_the_stop_reference_never_reverses(bound, thesis_sup):
    """Stopping from riding backwards ramps up towards zero, not past it."""
    d = Driver(bound)
    d.step(measured(), -4.0)
    for _ in range(300):
        d.step(measured(Omega=-4.0), -4.0)
    assert d.ref == pytest.approx(-4.0)
    refs = []
    for _ in range(2000):
        d.step(measured(Omega=-4.0), 0.0)
        refs.append(d.ref)
    assert max(refs) == 0.0 and np.all(np.diff(refs) >= 0)


def test_in_a_ride_it_is_the_riding_controller():
    """Bound to a plant rolling at its operating point, the supervisor starts under way
    and commands, sample for sample, what the robust controller alone commands (ideal
    sensors: its speed reference starts at the measured wheel speed)."""
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings, prepare, simulate

    p = preset("thesis")
    sup = mission_supervisor(p)
    runs = []
    for ctrl in (sup, sup.riding):
        plant = make_plant("full", p, 6.0)
        sim = prepare(
            plant,
            ctrl,
            4.0,
            initial={"phi": 0.02},
            references={"psi_c": lambda t: 0.4 * (t >= 1.0), "Omega_c": 6.0},
            friction=YawFriction(kinematic=0.5, stiction=0.75),
            settings=LoopSettings(sample_period=0.01),
            seed=3,
        )
        runs.append(simulate(sim))
    np.testing.assert_array_equal(runs[0].commands, runs[1].commands)
    assert set(np.unique(runs[0].estimate("mode"))) == {1.0}


def test_a_batch_of_rides_at_other_speeds_rides_like_the_riding_controller():
    """Rides of one batch share the initial controller state bound at one speed; each
    rides from its own (a campaign of rides with controller = "mission")."""
    from unicyclist.sim.batch import run_batch
    from unicyclist.sim.loop import LoopSettings, prepare
    from unicyclist.sim.sensors import sensor_preset

    p = preset("thesis")
    sup = mission_supervisor(p)
    W = np.array([1.5, 6.0, 15.0])
    X0 = np.zeros((3, len(NONLINEAR_STATES)))
    X0[:, I["Omega"]] = W
    X0[:, I["phi"]] = 0.03
    fell, pitch = [], []
    for ctrl in (sup, sup.riding):
        sim = prepare(
            make_plant("full", p, 2.0),
            ctrl,
            8.0,
            references={"psi_c": 0.0, "Omega_c": 1.0},
            sensors=sensor_preset("thesis", p),
            settings=LoopSettings(sample_period=0.01),
        )
        R = np.zeros((3, sim.n_steps, 2))
        names = sim.controller.reference_names
        R[:, :, names.index("Omega_c")] = W[:, None]
        b = run_batch(sim, seeds=np.arange(3), initial=X0, references=R, progress=False)
        status = b.summary[:, list(b.fields).index("status")]
        final = b.summary[:, list(b.fields).index("final_wheel_speed")]
        fell.append(status != 0)
        np.testing.assert_allclose(final[status == 0], W[status == 0], rtol=0.05)
        pitch.append(b.column("max_abs_pitch"))
    np.testing.assert_array_equal(fell[0], fell[1])
    # no speed reference dragged from the bound speed: the body pitches as the riding
    # controller's does
    np.testing.assert_allclose(pitch[0], pitch[1], rtol=0.1)


def test_plan_checks_and_references():
    for k, v in (("wheel_speed", 0.0), ("hold", -1.0), ("leg", math.nan), ("hold_radius", 0)):
        with pytest.raises(SimulationError, match=f"mission {k}"):
            MissionPlan(**{"wheel_speed": 5.0, k: v})
    plan = MissionPlan(wheel_speed=5.0, heading_step=0.4, hold=2.0, leg=3.0)
    refs = mission_references(plan)
    t = np.array([0.0, 1.99, 2.0, 4.99, 5.0, 8.0, 10.99, 11.0, 20.0])
    np.testing.assert_array_equal(refs["Omega_c"](t), [0, 0, 5, 5, 5, 5, 5, 0, 0])
    np.testing.assert_array_equal(refs["psi_c"](t), [0, 0, 0, 0, 0.4, 0.0, 0.0, 0.0, 0.0])


class _FakeResult:
    """What judge_mission reads of a result."""

    def __init__(self, t, states, estimates, status=0):
        self.time = t
        self._s = states
        self._e = estimates
        self.summary = {"status": status}

    def state(self, name):
        return self._s[name]

    def estimate(self, name):
        return self._e[name]


def _fake(plan, *, drift=0.0, heading_miss=0.0, rest_at=None, status=0, end=None):
    """A made-up run: held until the ride, riding the heading commands exactly (plus
    ``heading_miss``), at rest from ``rest_at``, drifting ``drift`` in the last hold.
    Dyadic numbers throughout, so that a boundary case is exact."""
    T = 0.0078125
    t = np.arange(0.0, end or 40.0, T)
    mode = np.where(t < plan.ride_start, 0, 1)
    rest_at = plan.ride_end + 2.0 if rest_at is None else rest_at
    mode = np.where(t >= rest_at, 0, mode)
    psi = 0.25 + mission_references(plan)["psi_c"](t) + heading_miss
    x = np.where(t >= rest_at, drift * np.clip(t - rest_at, 0, 1), 0.0)
    return _FakeResult(
        t,
        {"psi": psi, "x": x, "y": np.zeros_like(t)},
        {"mode": mode, "heading_origin": np.full_like(t, 0.25)},
        status,
    )


def test_judge_names_what_failed():
    plan = MissionPlan(wheel_speed=5.0, hold=5.0, leg=5.0)
    assert judge_mission(_fake(plan, end=plan.ride_end + 8.0), plan).success
    o = judge_mission(_fake(plan, heading_miss=0.08, end=plan.ride_end + 8.0), plan)
    assert not o.success and "heading missed its command by 0.080 rad" in o.reason
    o = judge_mission(_fake(plan, drift=0.25, end=plan.ride_end + 8.0), plan)
    assert "drifted 0.250 m" in o.reason and o.hold_drifts[-1] == pytest.approx(0.25)
    o = judge_mission(_fake(plan, rest_at=plan.ride_end + 6.0, end=plan.ride_end + 8.0), plan)
    assert "did not come to rest" in o.reason
    o = judge_mission(_fake(plan, status=11, end=12.0), plan)
    assert o.fell and o.reason.startswith("fell at") and math.isnan(o.heading_errors[0])
    d = o.to_dict()
    assert d["heading_errors"] == [None, None] and d["success"] is False
    # never back at rest: no hold after the ride (the first hold does not count)
    o = judge_mission(_fake(plan, rest_at=1e9, end=plan.ride_end + 8.0), plan)
    assert "did not come to rest" in o.reason and math.isnan(o.rest_time)


def test_judge_at_its_boundaries_and_a_full_turn():
    """A heading error of exactly the tolerance passes, as does a drift of exactly the
    radius; a heading a whole turn round is on its command."""
    plan = MissionPlan(wheel_speed=5.0, heading_step=0.5, hold=5.0, leg=5.0,
                       heading_tolerance=0.0625, hold_radius=0.25)  # fmt: skip
    end = plan.ride_end + 8.0
    assert judge_mission(_fake(plan, heading_miss=0.0625, end=end), plan).success
    assert not judge_mission(_fake(plan, heading_miss=0.0703125, end=end), plan).success
    assert judge_mission(_fake(plan, drift=0.25, end=end), plan).success
    assert not judge_mission(_fake(plan, drift=0.2578125, end=end), plan).success
    o = judge_mission(_fake(plan, heading_miss=2 * math.pi + 0.03125, end=end), plan)
    assert o.success and o.heading_errors[0] == pytest.approx(0.03125)
    o = judge_mission(_fake(plan, heading_miss=-2 * math.pi - 0.03125, end=end), plan)
    assert o.success and o.heading_errors[0] == pytest.approx(0.03125)


def test_the_scenario_s_speed_and_its_options():
    """Its default speed is 1 m/s (within the design's speeds), an option sets it."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios

    p = preset("thesis")
    sim = scenarios.build("mission", p, thesis_spec(), seed=1)
    assert sim.metadata["mission"]["wheel_speed"] == pytest.approx(1.0 / p.r_w)
    assert sim.metadata["mission"]["leg"] == 5.0 and sim.metadata["mission"]["hold"] == 10.0
    sim = scenarios.build(
        "mission", p, thesis_spec(), seed=1, options={"wheel_speed": 7.0, "leg": 3.0}
    )
    plan = MissionPlan(**sim.metadata["mission"])
    assert (plan.wheel_speed, plan.leg) == (7.0, 3.0)
    sup = mission_supervisor(p)
    assert sim.duration == pytest.approx(plan.duration(sup))
    assert sim.settings.sample_period == sup.sample_period


def test_the_scenario_rides_a_design_file_and_a_policy_file(tmp_path):
    """``--design-file`` and ``--policy``: that design at its sample period and that
    policy (here the thesis robot's, remade for 0.02 s), not the defaults."""
    from dataclasses import replace

    from unicyclist.design.auto import dumps_design
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios

    p = preset("thesis")
    (tmp_path / "d.toml").write_text(dumps_design(robust_design(p, 0.02)), encoding="utf-8")
    pol = P.policy_for(p)
    replace(pol, sample_period=0.02, every=3).save(tmp_path / "p.json")
    opts = {"design_file": str(tmp_path / "d.toml"), "policy": str(tmp_path / "p.json")}
    sim = scenarios.build("mission", p, thesis_spec(), seed=1, options=opts)
    assert sim.settings.sample_period == 0.02
    sup = sim.metadata["supervisor"]
    assert sup["sample_period"] == 0.02 and sup["station"]["interval"] == pytest.approx(0.06)


def test_whole_mission_on_the_full_plant():
    """The thesis robot holds, starts, rides 1 m/s with two heading changes, stops and
    holds again, with yaw friction (0.5 N m, stiction 1.5x), chapter 2 sensor noise, the
    2.2.1 motor lags and peak torques and a 1 ms computation delay."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios
    from unicyclist.sim.friction import YawFriction
    from unicyclist.sim.loop import LoopSettings

    res = scenarios.run(
        "mission",
        preset("thesis"),
        thesis_spec(),
        seed=1,
        friction=YawFriction(kinematic=0.5, stiction=0.75),
        settings=LoopSettings(sample_period=0.01, computation_delay=0.001),
    )
    plan = MissionPlan(**res.metadata["mission"])
    o = judge_mission(res, plan)
    assert o.success, o.reason
    assert max(o.heading_errors) < plan.heading_tolerance
    assert len(o.hold_drifts) == 2 and max(o.hold_drifts) < plan.hold_radius
    mode = res.estimate("mode")
    assert set(np.unique(mode)) == {0.0, 1.0, 2.0}
    # the robot rode: it went somewhere and came back to rest
    x, y = res.state("x"), res.state("y")
    assert math.hypot(x[-1] - x[0], y[-1] - y[0]) > 10.0
    assert abs(res.state("Omega")[-200:]).mean() < 1.0
    fields, failed = scenarios.get("mission").verdict(res)
    assert fields["success"] and failed is None


def test_mission_firmware_vectors_cover_every_mode():
    """The firmware export's test vectors ride the supervisor's exercise: every mode."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.export.generate import build_firmware, closed_loop_run

    fw = build_firmware(preset("thesis"), thesis_spec(), "mission")
    assert fw.exercise is not None
    res = closed_loop_run(fw)
    names = list(res.estimate_names)
    mode = res.estimates[:, names.index("mode")]
    assert set(np.unique(mode)) == {0.0, 1.0, 2.0}
    assert not res.fell


def test_the_mission_figure_shows_the_run():
    """What the figure shows, read back from it: the verdict, each panel's axes, the
    commands and the measured wheel speed, the holds shaded, a circle of the hold radius
    at each hold point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios
    from unicyclist.sim.scenarios.mission import mission_figure

    sc = scenarios.get("mission")
    res = scenarios.run("mission", preset("thesis"), thesis_spec(), seed=2,
                        options={"hold": 2.0, "leg": 2.0})  # fmt: skip
    plan = MissionPlan(**res.metadata["mission"])
    o = judge_mission(res, plan)
    fig = mission_figure(sc, {"full": res})
    try:
        verdict = "succeeded" if o.success else o.reason
        assert fig._suptitle.get_text() == f"{sc.title}: {verdict}"
        ax = fig.axes
        labels = [(a.get_xlabel(), a.get_ylabel(), a.get_title()) for a in ax[:4]]
        assert labels == [
            ("time (s)", "wheel speed (rad/s)", "Speed (holds shaded)"),
            ("time (s)", "heading (rad)", "Heading while riding"),
            ("time (s)", "angle (deg)", "Roll and pitch"),
            ("x (m)", "y (m)", "Contact point on the ground"),
        ]
        t = res.time
        lines = ax[0].get_lines()
        np.testing.assert_array_equal(lines[0].get_ydata(), mission_references(plan)["Omega_c"](t))
        np.testing.assert_array_equal(lines[1].get_ydata(), res.estimate("speed_reference"))
        np.testing.assert_array_equal(lines[2].get_ydata(), res.state("Omega"))
        roll = ax[2].get_lines()
        np.testing.assert_allclose(roll[0].get_ydata(), np.degrees(res.state("phi")))
        np.testing.assert_allclose(roll[1].get_ydata(), np.degrees(res.state("theta")))
        holds = len(o.hold_drifts)
        assert holds == 2
        for a in ax[:3]:  # the holds shaded in each time panel
            assert len([p for p in a.patches if not isinstance(p, Circle)]) == holds
        circles = [p for p in ax[3].patches if isinstance(p, Circle)]
        assert len(circles) == holds and {c.radius for c in circles} == {plan.hold_radius}
        x, y = res.state("x"), res.state("y")
        assert circles[0].center == pytest.approx((x[0], y[0]))
    finally:
        plt.close(fig)


def test_judge_checks_each_leg_at_its_end_and_the_last_hold_to_its_length():
    """The heading is judged at the last sample of each leg (a heading that arrives in
    the leg's last second passes); the last hold must last the plan's hold, to within a
    sample or two; a leg the run never reached does not hide a miss of another."""
    plan = MissionPlan(wheel_speed=5.0, hold=5.0, leg=5.0)
    end = plan.ride_end + 8.0
    run = _fake(plan, end=end)
    (t1, _), (t2, _) = plan.changes()
    late = (run.time >= t1) & (run.time < t2 - 0.5)  # on its command 0.5 s before the end
    run._s["psi"] = np.where(late, run._s["psi"] + 0.2, run._s["psi"])
    assert judge_mission(run, plan).success
    T = 0.0078125
    rest_at = plan.ride_end + 2.0
    short = _fake(plan, rest_at=rest_at, end=rest_at + plan.hold - T + 1e-9)
    assert judge_mission(short, plan).success
    shorter = _fake(plan, rest_at=rest_at, end=rest_at + plan.hold - 3 * T)
    assert "did not come to rest" in judge_mission(shorter, plan).reason
    cut = _fake(plan, heading_miss=0.08, end=t2 + 1.0)  # ends inside the last leg, upright
    o = judge_mission(cut, plan)
    assert math.isnan(o.heading_errors[1])
    assert "missed its command by 0.080 rad" in o.reason


def test_simulate_mission_on_the_command_line(tmp_path):
    """``unicyclist simulate mission``: its options, the common settings it takes (the
    friction here) and the one it refuses (``--controller``), one run, its verdict."""

    from unicyclist.cli import main

    out = tmp_path / "m"
    code = main(["simulate", "mission", "--hold", "2", "--leg", "2", "--friction", "0.5",
                 "--seed", "4", "--out", str(out)])  # fmt: skip
    assert code in (0, 1)
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert files == ["data.csv", "data.nc", "events.json", "mission.png"]
    with pytest.raises(SystemExit) as e:
        main(["simulate", "mission", "--controller", "robust", "--out", str(tmp_path / "x")])
    assert e.value.code == 2


def test_a_mission_built_without_a_seed_rides_seed_0():
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios

    assert scenarios.build("mission", preset("thesis"), thesis_spec()).seed == 0


def test_the_policy_beside_a_design_file_is_the_mission_s(tmp_path):
    """``design --auto --station-policy`` writes ``STEM.station-policy.json`` beside the
    design file; the design file then brings its policy to the mission supervisor of
    ``simulate mission`` (``--design`` or ``--design-file``) and of ``export firmware
    --controller mission``."""
    from dataclasses import replace

    from unicyclist.design.auto import dumps_design
    from unicyclist.design.spec import load_spec, policy_beside, thesis_spec
    from unicyclist.export.generate import build_firmware
    from unicyclist.sim import scenarios

    p = preset("thesis")
    design = tmp_path / "robot-design.toml"
    design.write_text(dumps_design(robust_design(p)), encoding="utf-8")
    assert load_spec(design).station_policy_file is None  # none beside it yet
    pol = P.policy_for(p)
    replace(pol, every=pol.every + 2).save(policy_beside(design))
    assert policy_beside(design) == tmp_path / "robot-design.station-policy.json"
    spec = load_spec(design)
    assert spec.station_policy_file == str(policy_beside(design))
    interval = (pol.every + 2) * pol.sample_period
    for kw in ({"options": {"design_file": str(design)}}, {}):
        sim = scenarios.build("mission", p, spec if not kw else thesis_spec(), seed=1, **kw)
        assert sim.metadata["supervisor"]["station"]["interval"] == pytest.approx(interval)
    fw = build_firmware(p, spec, "mission")
    assert fw.bound.description["station"]["interval"] == pytest.approx(interval)
    # a design file without a robust design brings none
    plain = tmp_path / "plain.toml"
    plain.write_text("sample_period = 0.01\n", encoding="utf-8")
    policy_beside(plain).write_text("not a policy", encoding="utf-8")
    assert load_spec(plain).station_policy_file is None


def test_a_duration_given_is_the_run_s():
    """A duration asked for is ridden as asked (0: the whole mission)."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.sim import scenarios

    p = preset("thesis")
    assert scenarios.build("mission", p, thesis_spec(), duration=0.5).duration == 0.5
    whole = scenarios.build("mission", p, thesis_spec())
    plan = MissionPlan(**whole.metadata["mission"])
    assert whole.duration == pytest.approx(plan.duration(mission_supervisor(p)))
