"""The Gymnasium environments (issue 29, items 1, 2, 5): API conformance, seeding, falls,
agreement with the simulator's engine, the vector environment, bad input."""

from __future__ import annotations

import math
import warnings

import gymnasium
import numba as nb
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import unicyclist.gym as ug
from unicyclist.controllers.interface import CONTROLLER_SIG, BoundController
from unicyclist.errors import SimulationError, SimulationTypeError
from unicyclist.gym.pilco import HORIZON, pilco_cost, pilco_params
from unicyclist.params import preset
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.loop import LoopSettings, prepare, simulate
from unicyclist.sim.plants import nonlinear_plant

SHORT = {"duration": 0.3}  # 30 control intervals


@nb.cfunc(CONTROLLER_SIG, cache=True)
def _zero(t, z, y, r, c, u):  # pragma: no cover - compiled
    for j in range(u.size):
        u[j] = 0.0


def _rollout(env, actions, seed):
    obs, info = env.reset(seed=seed)
    rows = [(obs, 0.0, False, False, info["state"])]
    for a in actions:
        obs, rew, term, trunc, info = env.step(a)
        rows.append((obs, rew, term, trunc, info["state"]))
        if term or trunc:
            break
    return rows


@pytest.mark.parametrize("env_id", ug.ENV_IDS)
def test_check_env(env_id):
    env = gymnasium.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # infinite observation bounds, unnormalised actions
        check_env(env.unwrapped)
    env.close()


def test_registered_on_import_with_native_vector_entry():
    for env_id in ug.ENV_IDS:
        assert env_id in gymnasium.registry
    envs = gymnasium.make_vec(
        "Unicyclist-Ride-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    assert isinstance(envs.unwrapped, ug.RideVectorEnv)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    assert envs.unwrapped.num_envs == 2


def test_seeded_reset_reproducible():
    a, b = ug.RideEnv(sensors="thesis", **SHORT), ug.RideEnv(sensors="thesis", **SHORT)
    acts = np.random.default_rng(0).uniform(-1, 1, (10, 2)) * a.robot.limits
    ra, rb = _rollout(a, acts, 7), _rollout(b, acts, 7)
    for x, y in zip(ra, rb, strict=True):
        assert np.array_equal(x[0], y[0]) and x[1] == y[1] and np.array_equal(x[4], y[4])
    other = _rollout(b, acts, 8)
    assert not np.array_equal(ra[0][4], other[0][4])  # another seed, another episode
    # the draws lie in the envelope E1 (thesis robot: speed 0.2-2 m/s, r_w = 0.2 m)
    W = ra[0][0][ug.OBSERVATION_NAMES.index("Omega_c")]
    assert 1.0 <= W <= 10.0


def test_fall_terminates_and_then_needs_reset():
    env = ug.RideEnv(friction=False)
    env.reset(seed=0, options={"wheel_speed": 0.0, "roll": 0.1, "pitch": 0.1})
    steps = 0
    while steps < 1000:
        _, _, term, trunc, info = env.step(np.zeros(2))
        steps += 1
        if term:
            break
    assert term and not trunc and steps < 200
    assert info["event"] in ("fall_pitch", "fall_roll") and info["success"] is False
    fall = env.robot.fall_angle
    th, ph = info["state"][env.robot.index("theta")], info["state"][env.robot.index("phi")]
    assert max(abs(th), abs(ph)) >= fall  # stopped in the substep that crossed the limit
    with pytest.raises(ug.ResetNeeded):
        env.step(np.zeros(2))
    with pytest.raises(gymnasium.error.ResetNeeded):  # Gymnasium's class too
        env.step(np.zeros(2))


def test_open_loop_equals_engine_and_conserves_energy():
    """Zero torque, no friction, no viscous yaw friction: a tilted robot rolling at
    3 rad/s falls; the environment's trajectory equals the engine's open-loop simulation
    of the same full plant (thesis appendix 1 without its approximations, A.8-A.12) to
    1e-9, and the total mechanical energy stays constant (no torque does work)."""
    p = preset("thesis").replace(f_psi=0.0)
    env = ug.RideEnv(p, friction=False, top_speeds=False, duration=5.0)
    _, info = env.reset(seed=0, options={"wheel_speed": 3.0, "roll": 0.02, "pitch": 0.01})
    x0 = info["state"]
    states = [x0]
    while True:
        _, _, term, trunc, info = env.step(np.zeros(2))
        states.append(info["state"])
        if term or trunc:
            break
    assert term  # it fell
    X = np.array(states)
    plant = nonlinear_plant("full", p, 3.0)
    zero = BoundController("zero", _zero, np.zeros(0), np.zeros(0), (), ())
    mot = env.robot.motors
    act = ActuatorConfig(limits={"Gamma_w": mot.wheel_peak, "Gamma_t": mot.turntable_peak})
    res = simulate(
        prepare(
            plant,
            zero,
            5.0,
            initial=x0,
            actuators=act,
            settings=LoopSettings(sample_period=0.01, substeps=2),
        )
    )
    assert res.summary["status"] != 0 and res.states.shape == X.shape
    np.testing.assert_allclose(X, res.states, rtol=0, atol=1e-9)
    model = plant.model
    E = np.array([model.energy(x, p) for x in X])
    assert np.ptp(E) < 1e-6 * abs(E[0])
    tilt = np.abs(X[:, [env.robot.index("theta"), env.robot.index("phi")]]).max(axis=1)
    assert tilt[-1] > 20 * tilt[0]


def test_vector_env_equals_single_envs():
    N, seed = 3, 11
    venv = ug.RideVectorEnv(N, sensors="thesis", duration=0.2)
    singles = [ug.RideEnv(sensors="thesis", duration=0.2) for _ in range(N)]
    vo, _ = venv.reset(seed=seed)
    so = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(vo, np.array(so))
    rng = np.random.default_rng(3)
    pending = [False] * N
    for _ in range(45):  # two episodes of 20 steps and the autoresets between them
        acts = rng.uniform(-0.5, 0.5, (N, 2)) * venv.robot.limits
        vo, vr, vt, vtr, _ = venv.step(acts)
        for i, e in enumerate(singles):
            if pending[i]:  # next-step autoreset: a fresh episode, reward 0
                o, r, t, tr = e.reset()[0], 0.0, False, False
                pending[i] = False
            else:
                o, r, t, tr, _ = e.step(acts[i])
                pending[i] = t or tr
            np.testing.assert_array_equal(vo[i], o)
            assert vr[i] == r and vt[i] == t and vtr[i] == tr
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP


def test_station_holds_heading_and_speed_commands_at_zero():
    env = ug.StationEnv(**SHORT)
    obs, _ = env.reset(seed=4)
    i_w, i_p = ug.OBSERVATION_NAMES.index("Omega_c"), ug.OBSERVATION_NAMES.index("psi_c")
    assert obs[i_w] == 0.0 and obs[i_p] == 0.0
    assert env.task.weights.position > 0


@pytest.mark.parametrize(
    ("action", "error", "match"),
    [
        (np.zeros(3), SimulationError, "shape"),
        (np.zeros((1, 2)), SimulationError, "shape"),
        (np.array([np.nan, 0.0]), SimulationError, "non-finite"),
        (np.array([0.0, np.inf]), SimulationError, "non-finite"),
        (np.array([1e3, 0.0]), SimulationError, "outside the motor's range"),
        ("left", SimulationTypeError, "not numeric"),
    ],
)
def test_bad_actions_are_refused(action, error, match):
    env = ug.RideEnv(**SHORT)
    env.reset(seed=0)
    before = env.state
    with pytest.raises(error, match=match):
        env.step(action)
    assert np.array_equal(env.state, before)  # nothing was integrated


def test_clip_actions_clips_to_the_peaks():
    env = ug.RideEnv(clip_actions=True, top_speeds=False, **SHORT)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1e3, -1e3]))
    np.testing.assert_array_equal(info["applied"], [env.robot.limits[0], -env.robot.limits[1]])


def test_bad_options_and_settings():
    env = ug.RideEnv(**SHORT)
    with pytest.raises(ug.ResetNeeded):
        env.step(np.zeros(2))
    with pytest.raises(SimulationError, match="unknown reset option 'speed'"):
        env.reset(options={"speed": 1.0})
    with pytest.raises(SimulationError, match="fall angle"):
        env.reset(options={"roll": 1.0})
    with pytest.raises(SimulationTypeError, match="unknown setting 'frictoin'"):
        ug.RideEnv(frictoin=False)
    with pytest.raises(SimulationError, match="unknown envelope field"):
        ug.RideEnv(envelope={"speeds": (0, 1)})
    with pytest.raises(SimulationError, match="neither a preset"):
        ug.RideEnv("no-such-robot")
    with pytest.raises(SimulationError, match="threads"):
        ug.RideVectorEnv(2, threads=0)
    with pytest.raises(SimulationError, match="num_envs"):
        ug.RideVectorEnv(0)
    venv = ug.RideVectorEnv(2, **SHORT)
    with pytest.raises(ug.ResetNeeded):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    with pytest.raises(SimulationError, match="shape"):
        venv.step(np.zeros(2))
    pilco = ug.PilcoUnicycleEnv()
    with pytest.raises(SimulationError, match="unknown reset option 'seed'"):
        pilco.reset(options={"seed": 1})
    with pytest.raises(SimulationTypeError, match="not numeric"):
        pilco.reset(options={"state": ["upright"] * 12})
    with pytest.raises(SimulationError, match="12 finite numbers"):
        pilco.reset(options={"state": np.zeros(11)})
    pilco.reset(seed=0)
    with pytest.raises(SimulationError, match="outside"):
        pilco.step(np.array([11.0, 0.0]))  # the turntable's limit is 10 N m


def test_pilco_task_as_published():
    """PILCO's unicycle (scenarios/unicycle of the PILCO MATLAB release,
    github.com/UCL-SML/pilco-matlab: dynamics_unicycle.m, settings_unicycle.m,
    loss_unicycle.m): robot, limits, horizon, cost and fall."""
    p = pilco_params()
    assert (p.m_w, p.m_f, p.m_t, p.r_w, p.r_f, p.l_t, p.g) == (
        1.0,
        23.5,
        10.0,
        0.225,
        0.54,
        0.81,
        9.82,
    )
    assert (p.I2_W, p.I1_W, p.I3_T, p.I1_T) == (0.0484, 0.0242, 0.2, 1.3)
    env = ug.PilcoUnicycleEnv(noise=False)
    assert np.array_equal(env.action_space.high, [10.0, 50.0]) and HORIZON == 67
    names = env.robot.plant.state_names
    assert pilco_cost(np.zeros((1, len(names))), names)[0] == 0.0
    lying = np.zeros((1, len(names)))
    lying[0, names.index("phi")] = math.pi / 2
    # lying on its side: the top is r + r_w = 1.03 m low and as far out sideways, so
    # d^2 = 8 (1.03)^2 + (1.03)^2 / 2 in loss_unicycle.m's weights
    d2 = 8.5 * 1.03**2
    assert pilco_cost(lying, names)[0] == pytest.approx(1.0 - math.exp(-0.5 * d2), rel=1e-12)
    # upright at rest is an equilibrium: zero torque rides out the 10 s horizon
    env.reset(seed=0, options={"state": np.zeros(len(names))})
    rewards, flags = [], []
    for _ in range(HORIZON):
        _, rew, term, trunc, _ = env.step(np.zeros(2))
        rewards.append(rew)
        flags.append((term, trunc))
    assert rewards == [0.0] * HORIZON
    assert flags == [(False, False)] * (HORIZON - 1) + [(False, True)]
    # PILCO's variables and signs: pitch and wheel rate negated, ground turned by pi
    x0 = np.zeros(len(names))
    x0[names.index("theta")], x0[names.index("Omega")], x0[names.index("x")] = 0.1, 2.0, 1.0
    obs, _ = env.reset(options={"state": x0})
    pil = dict(zip(ug.pilco.OBSERVATION_NAMES, obs, strict=True))
    assert (pil["psif"], pil["dpsiw"], pil["xc"], pil["yc"]) == (-0.1, -2.0, 1.0, 0.0)
    # tilted, it falls (|pitch| or |roll| > pi/2); the fall is charged cost 1 per step left
    x0 = np.zeros(len(names))
    x0[names.index("theta")] = 0.1
    env.reset(seed=0, options={"state": x0})
    total, k = 0.0, 0
    while True:
        _, rew, term, trunc, info = env.step(np.zeros(2))
        k += 1
        total += rew
        if term or trunc:
            break
    assert term and info["event"] == "fall_pitch" and rew == -(HORIZON - k + 1)
    assert -HORIZON <= total < -(HORIZON - k)


def test_reward_is_the_documented_sum():
    """The reward of unicyclist.gym.task's docstring, recomputed from the state reached."""
    env = ug.StationEnv(**SHORT)  # every term weighted, the position one too
    env.reset(seed=5, options={"roll": 0.03, "pitch": -0.02})
    w, rb = env.task.weights, env.robot
    for k in range(5):
        obs, rew, _, _, info = env.step(np.array([0.3, -0.2]) * (k - 2))
        x = dict(zip(rb.plant.state_names, info["state"], strict=True))
        Wc, Pc = obs[8], obs[9]
        fall = rb.fall_angle
        dpsi = math.remainder(x["psi"] - Pc, 2 * math.pi)
        expected = (
            w.alive
            - w.tilt * ((x["theta"] / fall) ** 2 + (x["phi"] / fall) ** 2)
            - w.speed * min(1.0, (rb.params.r_w * (x["Omega"] - Wc) / w.speed_scale) ** 2)
            - w.heading * min(1.0, (dpsi / w.heading_scale) ** 2)
            - w.position * min(1.0, (x["x"] ** 2 + x["y"] ** 2) / w.position_scale**2)
            - w.effort * np.mean((info["applied"] / rb.limits) ** 2)
        )
        assert rew == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_any_robot_by_preset_file_or_parameters(tmp_path):
    from unicyclist.params import dumps, motor_limits

    hobby = preset("hobby")
    path = tmp_path / "hobby.toml"
    path.write_text(
        dumps(hobby) + "\n[motors]\nwheel_continuous = 0.05\nwheel_peak = 0.1\n"
        "turntable_continuous = 0.02\nturntable_peak = 0.04\n"
    )
    by_file = ug.RideEnv(path, **SHORT)
    assert by_file.robot.params == hobby
    np.testing.assert_array_equal(by_file.action_space.high, [0.1, 0.04])  # the file's motors
    by_name = ug.RideEnv("hobby", **SHORT)
    expected = motor_limits(hobby)  # no [motors] table: the scaled default
    np.testing.assert_array_equal(
        by_name.action_space.high, [expected.wheel_peak, expected.turntable_peak]
    )
    obs, _ = ug.RideEnv(hobby, **SHORT).reset(seed=0)
    # E1's forward speeds 0.2-2 m/s on a 3 cm wheel
    assert 0.2 / 0.03 <= obs[ug.OBSERVATION_NAMES.index("Omega_c")] <= 2.0 / 0.03


def test_controller_policy_rides_as_the_engine_does():
    """A riding controller driven through the environment's API (observations in, torques
    out) gives the closed loop the engine simulates with the same controller bound to the
    same plant (ideal sensors, no motor lags, no Coulomb friction), to 1e-9."""
    env = ug.RideEnv(friction=False, duration=1.0)
    policy = ug.ControllerPolicy(env, "lqg")
    obs, info = env.reset(seed=2, options={"heading_step": 0.0})
    policy.reset(obs)
    states = [info["state"]]
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        states.append(info["state"])
        done = term or trunc
    W = obs[ug.OBSERVATION_NAMES.index("Omega_c")]
    plant = nonlinear_plant("full", env.robot.params, W)
    mot = env.robot.motors
    act = ActuatorConfig(
        limits={"Gamma_w": mot.wheel_peak, "Gamma_t": mot.turntable_peak},
        speed_limits={"Gamma_w": mot.wheel_speed_max, "Gamma_t": mot.turntable_speed_max},
    )
    res = simulate(
        prepare(
            plant,
            policy.controller,
            1.0,
            initial=states[0],
            references={"psi_c": 0.0, "Omega_c": W},
            actuators=act,
            settings=LoopSettings(sample_period=0.01),
        )
    )
    np.testing.assert_allclose(np.array(states), res.states, rtol=0, atol=1e-9)
