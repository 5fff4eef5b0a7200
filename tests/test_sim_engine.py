"""The sampled-data loop: consistency with exact discretisation, events, sensors,
actuators, results files."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from unicyclist import linear
from unicyclist.controllers import lti as ctl
from unicyclist.design.discrete import zoh
from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim import loop, plants
from unicyclist.sim.actuators import ActuatorConfig, actuator_preset
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.results import load_netcdf
from unicyclist.sim.sensors import SensorConfig, sensor_preset

P = preset("thesis")
SPEC = thesis_spec()
T = 0.01


@pytest.fixture(scope="module")
def lat():
    return design_lateral(P, SPEC.lateral)


@pytest.fixture(scope="module")
def lon():
    return design_longitudinal(P, SPEC.longitudinal)


def exact_loop(plant_ss, comp, x0, n, refs):
    """Reference: the same loop with the plant discretised exactly (ZOH), in numpy."""
    A, B = np.asarray(plant_ss.A), np.asarray(plant_ss.B)
    names = list(plant_ss.state_labels)
    inputs = list(plant_ss.input_labels)
    Phi, Gam = zoh(A, B, T)
    x = np.array(x0, float)
    z = np.zeros(len(comp.state_names))
    xs = [x.copy()]
    for _ in range(n):
        v = np.array([refs[s] if s in refs else x[names.index(s)] for s in comp.input_names])
        w = comp.C @ z + comp.D @ v
        u = np.zeros(len(inputs))
        for j, o in enumerate(comp.output_names):
            u[inputs.index(o)] = w[j]
        z = comp.Phi @ z + comp.Gamma @ v
        x = Phi @ x + Gam @ u
        xs.append(x.copy())
    return np.array(xs)


def test_linear_plant_matches_exact_discretisation(lat):
    c = ctl.lateral_lqg(lat, T)
    plant = plants.linear_lateral(P, 2.0)
    r = loop.simulate(
        loop.prepare(plant, c, 10.0, initial={"phi": 0.05}, references={"psi_c": 0.5})
    )
    x0 = plant.initial_state({"phi": 0.05})
    ref = exact_loop(linear.lateral_heading(P, 2.0), c, x0, 1000, {"psi_c": 0.5})
    assert r.states.shape == ref.shape
    assert np.max(np.abs(r.states - ref)) < 1e-8


def test_zoh_matches_scipy_cont2discrete(lon):
    sys = lon.compensator
    Phi, Gam = zoh(sys.A, sys.B, T)

    Ad, Bd, *_ = scipy.signal.cont2discrete((sys.A, sys.B, sys.C, sys.D), T, method="zoh")
    assert np.allclose(Phi, Ad, atol=1e-13) and np.allclose(Gam, Bd, atol=1e-13)


def test_lqr_outer_loop_closed_loop_poles(lon):
    """The no-filter controller built here closes to the poles of 3.6 (published)."""
    c = ctl.longitudinal_lqr_outer(lon, T)
    plant = lon.plant
    # continuous version of the same structure: rebuild from the controller's pieces
    Ac = np.asarray(lon.lag.A)
    k0 = lon.outer_gain
    g = np.asarray(lon.lqr.gain).reshape(1, 2)
    A, B = np.asarray(plant.A), np.asarray(plant.B)
    Cc, Dc, Bc = (np.asarray(m) for m in (lon.lag.C, lon.lag.D, lon.lag.B))
    # u = Cc xc + Dc k0 (0 - Omega) - g x_r ;  xc' = Ac xc + Bc k0 (0 - Omega)
    K = np.hstack([-Dc * k0, -g])  # on [Omega, theta_dot, theta]
    Acl = np.block([[A + B @ K, B @ Cc], [np.hstack([-Bc * k0, np.zeros((1, 2))]), Ac]])
    poles = np.sort_complex(np.linalg.eigvals(Acl))
    published = np.sort_complex(np.array([-4.73, -8.07, -2.04 + 1.04j, -2.04 - 1.04j]))
    assert np.max(np.abs(poles - published)) < 0.01
    # and the discrete controller's D / C agree with the continuous pieces
    assert c.D[0, c.input_names.index("theta")] == pytest.approx(-g[0, 1])


def test_lqg_inner_is_the_compensator_without_outer_loop(lat):
    """With K_psi -> the heading input removed, the lead's compensator and the inner
    LQG built here have the same filter dynamics."""
    inner = ctl.lateral_lqg_inner(lat, T)
    full = ctl.lateral_lqg(lat, T)
    assert np.allclose(inner.Phi, full.Phi, atol=1e-12)


def test_pitch_fall_is_an_event_not_an_error(lon):
    c = ctl.zero_controller(["Gamma_w"], T)
    plant = plants.linear_longitudinal(P)
    settings = loop.LoopSettings(pitch_limit=math.radians(30))
    r = loop.simulate(loop.prepare(plant, c, 5.0, initial={"theta": 0.01}, settings=settings))
    assert r.fell and r.stop_event is not None and r.stop_event.kind == "fall_pitch"
    # theta grows like 0.01 cosh(8.127 t) from rest: crossing 30 deg near t = 0.72 s
    t_cross = math.acosh(math.radians(30) / 0.01) / 8.1272
    assert abs(r.stop_event.time - t_cross) < 2e-3
    assert r.time[-2] < r.stop_event.time <= r.time[-1]
    assert abs(r.state("theta")[-1]) > math.radians(30)
    assert r.summary["status"] == 10


def test_non_finite_state_is_caught():
    A = [[1e6]]  # explodes within a few steps
    plant = plants.linear_plant(A, [[0.0]], ("theta",), ("Gamma_w",))
    c = ctl.zero_controller(["Gamma_w"], T)
    settings = loop.LoopSettings(pitch_limit=1e308, integrator="rk4")
    r = loop.simulate(loop.prepare(plant, c, 1.0, initial={"theta": 1.0}, settings=settings))
    assert r.stop_event is not None and r.stop_event.kind == "non_finite"
    assert r.stop_event.time < 0.5 and not np.isfinite(r.state("theta")[-1])
    assert np.all(np.isfinite(r.state("theta")[:-1]))


def test_torque_limit_and_motor_lag():
    # a body I psi_ddot = n Gamma: a saturated constant command through a lag
    I, n, tau, lim = 0.5, 4.0, 0.05, 0.2
    plant = plants.linear_plant(
        [[0.0, 0.0], [1.0, 0.0]], [[n / I], [0.0]], ("psi_dot", "psi"), ("Gamma_t",)
    )
    c = ctl.zero_controller(["Gamma_t"], T)
    act = ActuatorConfig(limits={"Gamma_t": lim}, time_constants={"Gamma_t": tau})
    r = loop.simulate(loop.prepare(plant, c, 1.0, feedforward={"Gamma_t": 1.0}, actuators=act))
    t = r.time
    assert np.all(r.torque("Gamma_t", commanded=True) == lim)
    torque = lim * (1 - np.exp(-t / tau))
    assert np.max(np.abs(r.torque("Gamma_t") - torque)) < 2e-7  # RK4, h = T / 2
    rate = n * lim / I * (t - tau * (1 - np.exp(-t / tau)))
    assert np.max(np.abs(r.state("psi_dot") - rate)) < 1e-6
    assert r.summary["saturated_fraction"] == 1.0
    assert actuator_preset("thesis").time_constants == {"Gamma_w": 0.019, "Gamma_t": 0.00924}


def test_sensor_noise_is_seeded_and_quantised(lat):
    sens = sensor_preset("thesis", P, quantise=True)
    assert sens.noise_std["phi_dot"] == pytest.approx(math.radians(0.15))
    assert sens.noise_std["Omega"] == pytest.approx(0.16 / P.n_w)
    c = ctl.lateral_lqg(lat, T)
    plant = plants.linear_lateral(P, 2.0)

    def go(seed):
        return loop.simulate(loop.prepare(plant, c, 3.0, sensors=sens, seed=seed))

    a, b, d = go(1), go(1), go(2)
    assert np.array_equal(a.states, b.states)
    assert not np.array_equal(a.states, d.states)
    assert np.max(np.abs(a.state("phi"))) > 0  # noise moved it
    ideal = loop.simulate(loop.prepare(plant, c, 3.0, sensors=SensorConfig()))
    assert np.all(ideal.states == 0.0)


def test_results_round_trip(tmp_path, lat):
    c = ctl.lateral_lqg(lat, T)
    plant = plants.linear_lateral(P, 2.0)
    sim = loop.prepare(
        plant,
        c,
        5.0,
        references={"psi_c": 1.0},
        friction=YawFriction(0.5, 0.75),
        metadata={"scenario": {"name": "test"}},
    )
    r = loop.simulate(sim)
    df = r.to_dataframe()
    assert list(df.columns[:6]) == ["time", "phi_dot", "phi", "psi_dot", "psi", "eta_dot"]
    assert {"phi_hat", "phi_dot_hat", "psi_dot_hat", "Gamma_t", "F", "Gamma_t_cmd"} <= set(
        df.columns
    )
    r.to_csv(tmp_path / "data.csv")
    r.to_netcdf(tmp_path / "data.nc")
    r.write_events(tmp_path / "events.json")
    back = load_netcdf(tmp_path / "data.nc")
    assert np.array_equal(back.states, r.states)
    assert np.array_equal(back.friction_mode, r.friction_mode)
    assert [e.kind for e in back.events] == [e.kind for e in r.events]
    assert back.metadata["friction"] == {"kinematic": 0.5, "stiction": 0.75}
    assert back.metadata["controller"]["name"] == "lateral_lqg"
    ev = json.loads((tmp_path / "events.json").read_text())
    assert ev["completed"] and ev["events"][0]["kind"] == "breakaway"
    import pandas as pd

    csv = pd.read_csv(tmp_path / "data.csv")
    assert np.allclose(csv["psi"], r.state("psi"), atol=1e-9)


def test_reproduce_from_metadata(lat):
    """The controller recorded in a result rebuilds the same run."""
    c = ctl.lateral_lqg(lat, T)
    plant = plants.linear_lateral(P, 2.0)
    r = loop.simulate(loop.prepare(plant, c, 2.0, references={"psi_c": 1.0}))
    d = r.metadata["controller"]
    c2 = ctl.LinearController(
        name=d["name"],
        Phi=np.array(d["Phi"]),
        Gamma=np.array(d["Gamma"]),
        C=np.array(d["C"]),
        D=np.array(d["D"]),
        input_names=tuple(d["inputs"]),
        output_names=tuple(d["outputs"]),
        state_names=tuple(d["states"]),
        sample_period=d["sample_period"],
    )
    r2 = loop.simulate(loop.prepare(plant, c2, 2.0, references={"psi_c": 1.0}))
    assert np.array_equal(r.states, r2.states)


def test_bad_inputs_raise_simulation_errors(lat):
    plant = plants.linear_lateral(P, 2.0)
    c = ctl.lateral_lqg(lat, T)
    with pytest.raises(SimulationError, match="duration"):
        loop.prepare(plant, c, -1.0)
    with pytest.raises(SimulationError, match="reference 'Omega_c'"):
        loop.prepare(plant, c, 1.0, references={"Omega_c": 1.0})
    with pytest.raises(SimulationError, match="initial condition for 'theta'"):
        loop.prepare(plant, c, 1.0, initial={"theta": 0.1})
    with pytest.raises(SimulationError, match="drives 'Gamma_w'"):
        loop.prepare(plant, ctl.zero_controller(["Gamma_w"], T), 1.0)
    with pytest.raises(SimulationError, match="substeps"):
        loop.LoopSettings(substeps=0)
    for cap in (-1, 2.5, True, "10"):
        with pytest.raises(SimulationError, match="event_capacity = .* must be an integer >= 0"):
            loop.LoopSettings(event_capacity=cap)
    assert loop.LoopSettings(event_capacity=0).event_capacity == 0  # events counted, none kept
    with pytest.raises(SimulationError, match="torque limit"):
        ActuatorConfig(limits={"Gamma_t": -1.0})


def test_control_lqr_built_compensator_runs_on_linear_full():
    """A controller built in the test from control.lqr on the full linear model."""
    plant = plants.linear_full(P, 2.0)
    sys = linear.full(P, 2.0)
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, :2]
    # regulate everything but eta_dot (uncontrollable integrator)
    keep = [0, 1, 2, 3, 4, 5]
    K, _, _ = control.lqr(A[np.ix_(keep, keep)], B[keep], np.eye(6), np.eye(2) * 10)
    names = tuple(np.array(sys.state_labels)[keep])
    c = ctl.LinearController(
        name="lqr",
        Phi=np.zeros((0, 0)),
        Gamma=np.zeros((0, 6)),
        C=np.zeros((2, 0)),
        D=-np.asarray(K),
        input_names=names,
        output_names=("Gamma_w", "Gamma_t"),
        state_names=(),
        sample_period=T,
    )
    r = loop.simulate(loop.prepare(plant, c, 8.0, initial={"phi": 0.02, "theta": 0.02}))
    assert r.completed
    assert abs(r.state("phi")[-1]) < 1e-3 and abs(r.state("theta")[-1]) < 1e-3
    assert scipy.linalg.norm(r.states[-1, :6]) < 1e-2


def test_summary_row_is_the_declared_layout(lon):
    """The engine's summary row is declared once (engine.SUMMARY, a unicyclist.layout
    Layout); SUMMARY_FIELDS and N_SUMMARY are read off it, and a pitch fall writes its
    fields where the layout says: status = the fall's event code, t_end its time, the
    largest pitch beyond the limit, no heading state (NaN)."""
    from unicyclist.sim import engine

    assert engine.SUMMARY_FIELDS == engine.SUMMARY.names and len(engine.SUMMARY_FIELDS) == 17
    assert engine.N_SUMMARY == engine.SUMMARY.size
    assert engine.SUMMARY.at("status") == 0 and engine.SUMMARY.at("final_wheel_speed") == 16
    c = ctl.zero_controller(["Gamma_w"], T)
    settings = loop.LoopSettings(pitch_limit=math.radians(30))
    sim = loop.prepare(
        plants.linear_longitudinal(P), c, 5.0, initial={"theta": 0.01}, settings=settings
    )
    r = loop.simulate(sim)
    row = engine.SUMMARY.unpack([r.summary[f] for f in engine.SUMMARY_FIELDS])
    assert row["status"] == engine.EV_PITCH
    assert r.stop_event is not None and r.stop_event.time <= row["t_end"]
    assert row["t_end"] == pytest.approx(r.time[-1], abs=1e-12)
    assert row["max_abs_pitch"] > math.radians(30)
    assert math.isnan(row["final_heading"]) and math.isnan(row["settled_heading_error"])
    assert row["rms_command_0"] == 0.0 and row["stuck_fraction"] == 0.0
