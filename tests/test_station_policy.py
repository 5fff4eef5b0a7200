"""The learned station policy (issue 25): a controller of fixed cost, compiled like the others.

Its compiled step against its numpy forward pass (the reference), its dead reckoning
against the rolling contact's kinematics, its file and the robot it was made for, and the
shipped policy of the thesis robot holding on the full plant with stick-slip friction,
sensor noise, motor lags and a computation delay.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from unicyclist.controllers.policy import (
    CONSTANTS,
    FEATURES,
    STATE,
    StationPolicy,
    features,
    network_layout,
    policy_for,
    policy_kernel,
    robot_fingerprint,
    shipped_path,
)
from unicyclist.errors import ControllerError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import preset
from unicyclist.sim.plants import nonlinear_plant

I = {n: i for i, n in enumerate(NONLINEAR_STATES)}


def random_policy(params=None, *, seed=0, h=(6, 5), every=3, limits=(0.7, 0.4), **kw):
    """A policy with seeded random weights (what it computes, not how well it holds)."""
    params = params or preset("thesis")
    rng = np.random.default_rng(seed)
    n = len(FEATURES)
    return StationPolicy(
        weights=(rng.normal(size=(n, h[0])), rng.normal(size=h), rng.normal(size=(h[1], 2))),
        biases=(rng.normal(size=h[0]), rng.normal(size=h[1]), rng.normal(size=2)),
        x_mean=rng.normal(size=n) * 0.01,
        x_scale=rng.uniform(0.01, 0.1, n),
        x_lo=np.full(n, -kw.get("clip", 1.0)),
        x_hi=np.full(n, kw.get("clip", 1.0)),
        u_mean=np.zeros(2),
        u_scale=np.array([0.5, 0.3]),
        limits=np.array(limits),
        sample_period=0.01,
        every=every,
        wheel_radius=params.r_w,
        robot=robot_fingerprint(params),
    )


def _drive(policy, ys):
    """The compiled kernel over the measurement rows ``ys``: its commands and states."""
    b = policy.bind(nonlinear_plant("full", preset("thesis")))
    z, c = b.initial_state.copy(), b.constants
    out, states = [], []
    for y in ys:
        u = np.zeros(3)
        policy_kernel(0.0, z, np.ascontiguousarray(y), c, u)
        out.append(u.copy())
        states.append(z[: STATE.size].copy())
    return np.array(out), np.array(states)


def test_the_compiled_step_is_its_numpy_forward_pass_with_dead_reckoning_and_hold():
    pol = random_policy(every=3, clip=0.05)
    rng = np.random.default_rng(4)
    ys = rng.normal(size=(40, 12)) * 0.05
    ys[:, I["Omega"]] += 2.0
    u, states = _drive(pol, ys)
    pos, ref = np.zeros(2), np.zeros(2)
    for k, y in enumerate(ys):
        if k > 0:  # rectangle rule on the measured wheel rate and heading
            v = 0.01 * pol.wheel_radius * y[I["Omega"]]
            pos += v * np.array([math.cos(y[I["psi"]]), math.sin(y[I["psi"]])])
        if k % 3 == 0:
            ref = pol.command(features(y, pos))
        np.testing.assert_allclose(u[k, :2], ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(states[k, :2], pos, rtol=0, atol=1e-15)
        assert u[k, 2] == 0.0  # the friction input is not driven
    # between calls the command is held exactly
    assert np.array_equal(u[1], u[0]) and np.array_equal(u[2], u[0])
    assert np.all(np.abs(u[:, :2]) <= pol.limits)  # clipped to the peak torques
    assert np.any(np.abs(u[:, 0]) == pol.limits[0])  # (and the clip was reached)


def test_inputs_are_clipped_to_the_training_range():
    pol = random_policy(clip=0.02)
    f = np.full(len(FEATURES), 0.02)
    np.testing.assert_array_equal(pol.command(f), pol.command(f * 50))
    wide = random_policy(clip=10.0)
    assert not np.array_equal(wide.command(f), wide.command(f * 50))


def test_dead_reckoning_follows_the_contact_point_on_the_full_plant():
    """x' = r_w Omega cos psi, y' = r_w Omega sin psi (rolling without slip): the policy's
    own estimate of where it is agrees with the plant's contact point over a turn."""
    from unicyclist.sim.loop import prepare, simulate

    p = preset("thesis")
    pol = random_policy(p, limits=(1e-9, 1e-9))  # rides no torque: the robot coasts
    plant = nonlinear_plant("full", p)
    x0 = np.zeros(12)
    x0[I["Omega"]] = 3.0
    x0[I["psi_dot"]] = 0.3
    res = simulate(prepare(plant, pol, 1.0, initial=x0))
    z = res.estimates  # the policy's declared state: offset, command, k
    d = res.states[:, [I["x"], I["y"]]] - res.states[0, [I["x"], I["y"]]]
    travelled = float(np.hypot(*d[-1]))
    assert travelled > 0.3
    err = np.hypot(*(z[-1, :2] - d[-1]))
    assert err < 0.02 * travelled  # first order in T: well within 2 % over a metre


def test_a_policy_file_round_trips_and_refuses_what_is_malformed(tmp_path):
    pol = random_policy()
    path = pol.save(tmp_path / "p.json")
    again = StationPolicy.load(path)
    assert again.to_dict() == pol.to_dict()
    data = json.loads(path.read_text())
    cases = {
        "format": {**data, "format": "x"},
        "version": {**data, "version": 2},
        "missing entry 'every'": {k: v for k, v in data.items() if k != "every"},
        "W2": {
            **data,
            "network": {**data["network"], "weights": data["network"]["weights"][:1] * 3},
        },
        "every = 0": {**data, "every": 0},
        "scales": {**data, "network": {**data["network"], "x_scale": [0.0] * 9}},
        "clip range": {**data, "network": {**data["network"], "x_lo": [2.0] * 9}},
        "limits": {**data, "limits": [1.0, -1.0]},
        "sample_period": {**data, "sample_period": float("nan")},
    }
    for words, bad in cases.items():
        f = tmp_path / "bad.json"
        f.write_text(json.dumps(bad))
        with pytest.raises(ControllerError, match=words) as e:
            StationPolicy.load(f)
        assert "\n" not in str(e.value)
        assert str(e.value).startswith(f"station policy {f}: ")  # the file is named
    f.write_text("{not json")
    with pytest.raises(ControllerError, match="not JSON"):
        StationPolicy.load(f)
    with pytest.raises(ControllerError, match="cannot read"):
        StationPolicy.load(tmp_path / "none.json")


def test_a_policy_is_refused_for_another_robot_in_one_line(tmp_path):
    pol = random_policy(preset("thesis"))
    pol.save(tmp_path / "p.json")
    other = preset("thesis").replace(m_t=preset("thesis").m_t * 1.01)
    with pytest.raises(ControllerError, match="made for robot") as e:
        policy_for(other, tmp_path / "p.json")
    assert "design --auto" in str(e.value) and "\n" not in str(e.value)
    policy_for(preset("thesis"), tmp_path / "p.json")  # its own robot is fine
    assert shipped_path(other) is None
    with pytest.raises(ControllerError, match="no station policy ships"):
        policy_for(other)


def test_the_layouts_own_every_constant():
    pol = random_policy(h=(4, 3))
    c = pol.constants(nonlinear_plant("full", preset("thesis")))
    assert c.size == CONSTANTS.size + network_layout(4, 3).size
    head = CONSTANTS.unpack(c[: CONSTANTS.size])
    assert head["every"] == pol.every and head["n_h1"] == 4 and head["n_h2"] == 3
    assert list(head["i_meas"]) == [
        I[n] for n in ("Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "eta_dot", "psi")
    ]
    body = network_layout(4, 3).unpack(c[CONSTANTS.size :])
    np.testing.assert_array_equal(np.reshape(body["W2"], (4, 3)), pol.weights[1])
    assert pol.cost() == {
        "multiply_adds": 9 * 4 + 4 * 3 + 3 * 2,
        "tanh": 7,
        "constants": c.size,
    }


def test_a_plant_without_the_measured_states_or_the_motors_is_refused():
    from types import SimpleNamespace

    full = nonlinear_plant("full", preset("thesis"))
    blind = SimpleNamespace(
        kind="blind",
        state_names=tuple(n for n in full.state_names if n != "psi"),
        input_names=full.input_names,
    )
    with pytest.raises(ControllerError, match="measures psi"):
        random_policy().bind(blind)
    weak = SimpleNamespace(kind="weak", state_names=full.state_names, input_names=("Gamma_w", "F"))
    with pytest.raises(ControllerError, match="no Gamma_t input"):
        random_policy().bind(weak)


# ------------------------------------------------------------------ campaigns and CLI

POLICY_HOLDS = """
[campaign]
scenario = "station-keeping"
controller = "policy:p.json"
runs = 5
chunk = 2
seed = 3
duration = 2.0
computation_delay = 0.001
[vary]
friction = { uniform = [0.0, 2.0] }
roll0_deg = { uniform = [-1.0, 1.0] }
"params.m_t" = { relative = 0.05 }
[success]
drift = 0.05
"""


def test_a_policy_campaign_holds_every_run_compiled_and_reruns_as_its_row_says(tmp_path):
    from unicyclist.studies.campaign import CampaignStore, run_campaign
    from unicyclist.studies.campaign.runs import OUTCOMES, rerun
    from unicyclist.studies.campaign.spec import loads_campaign

    random_policy(limits=(0.5, 0.3)).save(tmp_path / "p.json")
    spec = loads_campaign(POLICY_HOLDS, base=tmp_path)
    assert spec.controller == "policy:" + str((tmp_path / "p.json").resolve())
    res = run_campaign(spec, tmp_path / "out", inline=True, progress=False)
    df = CampaignStore(tmp_path / "out").read()
    assert len(df) == 5 and set(df["outcome"]) <= set(OUTCOMES)
    # the holds ride the policy's torque limits (no actuators.limits given)
    assert (df["max_torque_wheel"] <= 0.5 + 1e-12).all()
    assert (df["max_torque_turntable"] <= 0.3 + 1e-12).all()
    for _, r in df.iterrows():
        fell = not math.isnan(r["t_fall"])
        assert (r["outcome"] == "ok") == (not fell and r["max_drift"] <= 0.05)
    assert (
        sum(res.summary["failure_causes"].values()) + round(res.summary["success"]["rate"] * 5) == 5
    )
    i = int(df["max_drift"].to_numpy().argmax())
    again = rerun(spec, i)
    assert again.metadata["campaign_run"]["outcome"] == df["outcome"][i]
    assert again.metadata["outcome"]["max_drift"] == pytest.approx(df["max_drift"][i], rel=1e-12)


def test_a_policy_campaign_refuses_another_robot_s_policy_and_hashes_the_file(tmp_path):
    from unicyclist.studies.campaign.spec import CampaignError, loads_campaign

    random_policy(seed=1).save(tmp_path / "p.json")
    a = loads_campaign(POLICY_HOLDS, base=tmp_path)
    random_policy(seed=2).save(tmp_path / "p.json")
    b = loads_campaign(POLICY_HOLDS, base=tmp_path)
    assert a.key != b.key  # another policy file is another campaign
    other = preset("thesis").replace(m_t=2.0)
    random_policy(other).save(tmp_path / "p.json")
    with pytest.raises(CampaignError, match="made for robot") as e:
        loads_campaign(POLICY_HOLDS, base=tmp_path)
    assert "\n" not in str(e.value)
    with pytest.raises(CampaignError, match="is not a file"):
        loads_campaign(POLICY_HOLDS.replace("p.json", "none.json"), base=tmp_path)
    with pytest.raises(CampaignError, match="rides nmpc, policy"):
        loads_campaign(POLICY_HOLDS.replace("policy:p.json", "lqg"), base=tmp_path)


def test_simulate_station_keeping_with_a_policy_file(tmp_path, capsys):
    from unicyclist.cli import main

    random_policy(limits=(0.5, 0.3)).save(tmp_path / "p.json")
    out = tmp_path / "sim"
    code = main(
        [
            "simulate",
            "station-keeping",
            "--controller",
            f"policy:{tmp_path / 'p.json'}",
            "--duration",
            "1.0",
            "--seed",
            "5",
            "--computation-delay",
            "0.001",
            "--out",
            str(out),
        ]
    )
    verdict = json.loads((out / "outcome.json").read_text())
    assert code == (0 if verdict["success"] else 1)
    from unicyclist.sim import scenarios
    from unicyclist.sim.results import load_netcdf

    back = load_netcdf(out / "data.nc")
    meta = back.metadata
    assert scenarios.rerun(meta).states.tolist() == back.states.tolist()  # reproducible
    assert meta["controller"]["name"] == "station_policy"
    assert meta["scenario"]["options"]["controller"].startswith("policy:")
    assert meta["settings"]["computation_delay"] == 0.001
    from unicyclist.params import dumps

    hobby = tmp_path / "hobby.toml"
    hobby.write_text(dumps(preset("hobby")))
    code = main(
        ["simulate", "station-keeping", "--params", str(hobby), "--controller",
         f"policy:{tmp_path / 'p.json'}", "--duration", "1.0", "--out", str(tmp_path / "h")]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "made for robot" in err and "Traceback" not in err
    for bad, words in (("c:somewhere", "no firmware to ride"), ("mpc", "expected nmpc, policy")):
        assert (
            main(["simulate", "station-keeping", "--controller", bad, "--out", str(tmp_path / "x")])
            != 0
        )
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err


# ------------------------------------------------------------------ the shipped policy


def test_the_thesis_robot_ships_its_policy_and_it_holds_on_the_full_plant():
    """The shipped policy (trained by ``train_station_policy`` with its defaults) on
    held-out draws: stick-slip friction up to 2 N m, +-10 % masses and inertias, +-2 deg,
    chapter 2 noise, motor lags, 1 ms delay. Its own record says what it was checked to
    do; a short run of the same check agrees with it (issue 25; the full measure is
    ``benchmarks/station.py``)."""
    from unicyclist.studies.station_policy import evaluate_policy

    p = preset("thesis")
    path = shipped_path(p)
    assert path is not None and path.name == f"station_policy_{robot_fingerprint(p)}.json"
    pol = policy_for(p)
    assert pol.info["conditions"]["computation_delay"] == 0.001
    assert pol.every * pol.sample_period == pytest.approx(0.05)  # the MPC's interval
    ev = evaluate_policy(pol, p, runs=12, duration=20.0)
    assert ev["held"] >= 11  # recorded over 200 holds of 60 s: 191 held
    assert ev["max_drift_m"] < 0.5
    rec = pol.info["check"]
    assert rec["runs"] == 200 and rec["held"] / rec["runs"] > 0.9


def test_design_auto_station_policy_writes_the_policy_and_answers_honestly(
    tmp_path, monkeypatch, capsys
):
    """``design --auto --out FILE --station-policy`` trains, checks and writes the policy
    beside the design file; one that does not hold is written with its verdict and the
    command exits 1 saying what fails and by how much. (The training itself is replaced by
    a quick stand-in here: its real run takes minutes, see ``train_station_policy``.)"""
    from unicyclist.cli import design_auto, main
    from unicyclist.studies import station_policy

    monkeypatch.setattr(
        station_policy, "train_station_policy", lambda params, **kw: random_policy(params)
    )
    monkeypatch.setattr(
        design_auto, "POLICY_HOLD", {"runs": 3, "duration": 2.0, "radius": 0.1, "success": 0.99}
    )
    out = tmp_path / "d.toml"
    code = main(["design", "--auto", "--out", str(out), "--station-policy", "--json"])
    err = capsys.readouterr().err
    written = tmp_path / "d.station-policy.json"
    assert written.is_file() and out.is_file()
    pol = StationPolicy.load(written)
    assert pol.info["design"]["file"] == "d.toml"
    import hashlib

    assert pol.info["design"]["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    ev = pol.info["check"]
    assert code == (0 if ev["success"] >= 0.99 else 1)
    if code:
        assert "needs 99 %" in err and "Traceback" not in err
    assert main(["design", "--auto", "--station-policy"]) != 0  # needs --out
    assert "--out" in capsys.readouterr().err


# ------------------------------------------------------------------ training


def test_training_settings_are_checked_in_one_line():
    from unicyclist.errors import DesignError
    from unicyclist.studies.station_policy import PolicyTraining

    for bad, words in (
        ({"expert": 0}, "expert"),
        ({"rounds": -1}, "rounds"),
        ({"rollouts": 2.5}, "rollouts"),
        ({"duration": float("nan")}, "duration"),
        ({"model_error": 0.6}, "model_error"),
        ({"hidden": (8,)}, "hidden"),
    ):
        with pytest.raises(DesignError, match=words) as e:
            PolicyTraining(**bad)
        assert "\n" not in str(e.value)
    assert PolicyTraining(rounds=0).beta(1) == 0.5 and PolicyTraining().beta(3) == 0.0


def test_each_rollout_draws_a_physical_body_within_the_stated_errors():
    from unicyclist.sim.scenarios.station import station_setup
    from unicyclist.studies.station_policy import MASSES_AND_INERTIAS, _draw

    p = preset("thesis")
    setup = station_setup(p, "thesis")
    seen = []
    for seed in range(40):
        q, fr, x0 = _draw(setup, seed, 2.0, 0.1)
        f = np.array([getattr(q, n) / getattr(p, n) for n in MASSES_AND_INERTIAS])
        assert np.all(np.abs(f - 1) <= 0.1 + 1e-12)
        assert 0 <= fr.kinematic <= setup.friction.kinematic
        assert fr.stiction == pytest.approx(1.5 * fr.kinematic)
        assert abs(x0[I["theta"]]) <= math.radians(2.0) and abs(x0[I["phi"]]) <= math.radians(2.0)
        assert q.r_w == p.r_w and q.l_t == p.l_t  # only masses and inertias are drawn
        seen.append(f)
    assert np.ptp(np.array(seen), axis=0).min() > 0.05  # every one of them is drawn
    same, _, _ = _draw(setup, 3, 2.0, 0.0)
    assert same.to_dict() == p.to_dict()
    a, b = _draw(setup, 7, 2.0, 0.1), _draw(setup, 7, 2.0, 0.1)
    assert a[0].to_dict() == b[0].to_dict() and np.array_equal(a[2], b[2])  # seeded


def test_a_fit_reproduces_a_smooth_law_and_records_its_range():
    from unicyclist.sim.scenarios.station import station_setup
    from unicyclist.studies.station_policy import PolicyTraining, fit_policy

    rng = np.random.default_rng(0)
    X = rng.normal(size=(3000, 9)) * np.linspace(0.01, 1.0, 9)
    A = rng.normal(size=(9, 2)) / np.linspace(0.01, 1.0, 9)[:, None] * 0.05
    U = np.tanh(X @ A)
    setup = station_setup(preset("thesis"), "thesis")
    pol = fit_policy(X, U, setup, 5, PolicyTraining(hidden=(16, 16), max_iter=300), seed=1)
    pred = np.array([pol.command(x) for x in X[:300]])
    resid = np.mean((pred - U[:300]) ** 2) / np.var(U[:300])
    assert resid < 0.05  # the network learns the law (R^2 > 0.95)
    span = X.max(axis=0) - X.min(axis=0)
    np.testing.assert_allclose(pol.x_lo, X.min(axis=0) - 0.1 * span)
    np.testing.assert_allclose(pol.x_hi, X.max(axis=0) + 0.1 * span)
    assert pol.limits.tolist() == [setup.limits["Gamma_w"], setup.limits["Gamma_t"]]
    assert pol.every == 5 and pol.robot == robot_fingerprint(preset("thesis"))


@pytest.mark.slow
def test_dagger_runs_on_dask_and_is_reproducible_from_its_seed():
    """A tiny training twice from one seed: the same weights (rollouts come back in seed
    order whatever the workers), each round logged; the teacher's model is compiled (about
    a minute the first time on a machine, then cached)."""
    from unicyclist.studies.campaign import dask_client
    from unicyclist.studies.station_policy import PolicyTraining, train_station_policy

    tr = PolicyTraining(expert=2, rounds=1, rollouts=2, duration=0.5, later_duration=0.5,
                        hidden=(8, 8), max_iter=50, seed=4)  # fmt: skip
    p = preset("thesis")
    with dask_client(workers=2) as client:
        a = train_station_policy(p, training=tr, client=client)
        b = train_station_policy(p, training=tr, client=client)
    assert a.to_dict()["network"] == b.to_dict()["network"]
    assert [r["round"] for r in a.info["rounds"]] == [1]
    assert a.info["samples"] == (2 + 2) * 0.5 / 0.05  # one labelled call per MPC interval
    assert a.info["conditions"]["computation_delay"] == 0.001


def test_the_policy_step_in_c_is_the_compiled_step_to_the_last_bit(tmp_path):
    """The C the export's translator writes for the policy (double, no contracted
    multiply-adds) against the numba step, call by call over a held command and the
    network's calls."""
    import ctypes
    import shutil
    import subprocess

    from unicyclist.export.policy import policy_c

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler")
    pol = random_policy(h=(7, 5), every=2, clip=0.05)
    plant = nonlinear_plant("full", preset("thesis"))
    # double, the network every policy.every calls, by default
    assert policy_c(pol, plant) == policy_c(pol, plant, "double", every_call=False)

    def run_c(every_call: bool) -> np.ndarray:
        entry, text, nz = policy_c(pol, plant, "double", every_call=every_call)
        src = tmp_path / f"p{every_call}.c"
        src.write_text(
            "#include <math.h>\ntypedef double uc_real;\n" + text
            + f"\nvoid step(double *z, double *y, double *u) {{ {entry}(0.0, z, y, u); }}\n"
        )  # fmt: skip
        so = tmp_path / f"p{every_call}.so"
        subprocess.run(
            [gcc, "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", str(src), "-o", str(so), "-lm"],
            check=True,
        )  # fmt: skip
        lib = ctypes.CDLL(str(so))
        lib.step.argtypes = [ctypes.c_void_p] * 3
        z = np.zeros(nz)
        out = []
        for y in ys:
            u = np.zeros(3)
            yk = np.ascontiguousarray(y)
            lib.step(z.ctypes.data, yk.ctypes.data, u.ctypes.data)
            out.append(u)
        return np.array(out)

    rng = np.random.default_rng(9)
    ys = np.ascontiguousarray(rng.normal(size=(30, 12)) * 0.05)
    u_nb, _ = _drive(pol, ys)
    assert run_c(False).tolist() == u_nb.tolist()
    # the timing build runs the network at every call: each call's command is its own
    u_every = run_c(True)
    assert np.all(np.any(u_every[1:, :2] != u_every[:-1, :2], axis=1))
    assert u_every[0].tolist() == u_nb[0].tolist()


def test_a_policy_is_checked_when_it_is_made():
    """What the constructor refuses, each in one line; the edges it accepts."""
    good = random_policy().to_dict()
    net = good["network"]

    def make(**change):
        d = {**good, "network": {**net, **change.pop("network", {})}, **change}
        return StationPolicy.from_dict(d)

    W1, W2, W3 = net["weights"]
    cases = {
        "three matrices": {"network": {"weights": [W1[0], W2, W3]}},
        "three matrices ": {"network": {"weights": [W1, W2[0], W3]}},
        "three each": {"network": {"weights": [W1, W2]}},
        "W1 must be numbers": {"network": {"weights": [[["a"] * 6] * 9, W2, W3]}},
        "u_mean must be 2": {"network": {"u_mean": [0.0]}},
        "scales must be positive": {"network": {"u_scale": [0.0, 1.0]}},
        "every = 0": {"every": 0},
        "every = True": {"every": True},
        "wheel_radius": {"wheel_radius": -0.1},
    }
    for words, change in cases.items():
        with pytest.raises(ControllerError, match=words.strip()) as e:
            make(**change)
        assert "\n" not in str(e.value)
    ok = make(every=1)  # one call per sample is allowed
    assert ok.interval == pytest.approx(0.01) and ok.summary()["interval"] == ok.interval
    assert random_policy(every=3).interval == pytest.approx(0.03)
    ints = make(network={"u_scale": [1, 2]})
    assert ints.u_scale.dtype == np.float64
    assert isinstance(ints.to_dict()["network"]["u_scale"][0], float)
    with pytest.raises(ControllerError, match="u_mean must be numbers"):
        StationPolicy(**{**vars(random_policy()), "u_mean": ["a", "b"]})


def test_every_field_of_the_policy_s_layouts_is_documented():
    """The layouts are the policy's documentation (docs/layouts.md prints its header and
    state); the network's too, each number with what it is and its unit where it has one."""
    for lay in (CONSTANTS, STATE, network_layout(3, 2)):
        for f in lay.fields:
            assert f.doc, (lay.name, f.name)
    units = {f.name: f.unit for f in network_layout(3, 2).fields}
    assert units["u_mean"] == units["u_scale"] == "N m"
