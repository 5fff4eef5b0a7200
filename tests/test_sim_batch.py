"""Batches and the tight-tolerance reference loop."""

from __future__ import annotations

import numpy as np
import pytest

from unicyclist.design.spec import thesis_spec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim import batch, engine, loop, plants, reference, scenarios
from unicyclist.sim.friction import YawFriction

P = preset("thesis")
SPEC = thesis_spec()


@pytest.fixture(scope="module")
def heading_sim():
    return scenarios.build("heading-stick-slip", P, SPEC, duration=6.0)


def test_batch_matches_single_runs(heading_sim):
    kin = np.array([0.0, 0.2, 0.5, 0.8])
    b = batch.run_batch(heading_sim, kinematic=kin, stiction=1.5 * kin, progress=False)
    assert b.summary.shape == (4, len(engine.SUMMARY_FIELDS))
    for i, k in enumerate(kin):
        one = loop.simulate(heading_sim.with_(friction=YawFriction(k, 1.5 * k)))
        for f in ("final_heading", "max_abs_roll", "stick_slip_events", "stuck_fraction"):
            assert b.column(f)[i] == pytest.approx(one.summary[f], rel=1e-12, abs=1e-15)
    assert b.column("stick_slip_events")[0] == 0  # no friction: no events
    assert np.all(b.column("stick_slip_events")[1:] > 0)
    df = b.to_dataframe()
    assert list(df.columns[:3]) == ["kinematic", "stiction", "seed"]
    assert b.bytes_per_run < 200


def test_batch_over_seeds_and_parameters():
    from unicyclist.sim.sensors import sensor_preset

    sim = scenarios.build(
        "fig-4.8.2.5", P, SPEC, duration=3.0, sensors=sensor_preset("thesis", P), seed=1
    )
    b = batch.run_batch(sim, seeds=[1, 1, 2], progress=False)
    assert b.column("final_heading")[0] == b.column("final_heading")[1]
    assert b.column("final_heading")[0] != b.column("final_heading")[2]
    robots = [P, P.replace(m_t=30.0)]
    b = batch.run_batch(
        sim, params=robots, plant_for=lambda q: plants.linear_lateral(q, 2.0), progress=False
    )
    assert b.runs == 2 and b.column("max_abs_roll")[0] != b.column("max_abs_roll")[1]
    with pytest.raises(SimulationError, match="common length"):
        batch.run_batch(sim, kinematic=[0.1, 0.2], seeds=[1, 2, 3])
    with pytest.raises(SimulationError, match="plant_for"):
        batch.run_batch(sim, params=robots)


def test_engine_agrees_with_tight_reference(heading_sim):
    """Exact linear steps and RK4 substeps both agree with solve_ivp (rtol 1e-10)."""
    X, events = reference.reference_states(heading_sim)
    r = loop.simulate(heading_sim)
    i, j = heading_sim.plant.index("psi"), heading_sim.plant.index("phi")
    assert np.max(np.abs(r.states[:, i] - X[:, i])) < 1e-9
    assert np.max(np.abs(r.states[:, j] - X[:, j])) < 1e-9
    assert [e.kind for e in r.events] == [k for _, k in events]
    assert np.max(np.abs(np.array([e.time for e in r.events]) - [t for t, _ in events])) < 1e-9
    rk4 = heading_sim.with_(settings=loop.LoopSettings(integrator="rk4"))
    assert not rk4.exact and heading_sim.exact
    r2 = loop.simulate(rk4)
    assert np.max(np.abs(r2.states[:, i] - X[:, i])) < 1e-7


def test_nonlinear_engine_agrees_with_reference():
    sim = scenarios.build("fig-4.8.2.5", P, SPEC, plant="thesis", duration=4.0)
    X, _ = reference.reference_states(sim)
    r = loop.simulate(sim)
    i = sim.plant.index("psi")
    assert np.max(np.abs(r.states[:, i] - X[:, i])) < 1e-8


@pytest.mark.parametrize("kind", ["thesis", "full"])
def test_stick_slip_on_nonlinear_plants(kind):
    """Stuck yaw on a coupled nonlinear plant: the constraint torque (from the model's
    acceleration, affine in F) holds psi_dot at exactly zero; the run agrees with the
    tight reference, events included."""
    sim = scenarios.build(
        "heading-stick-slip",
        P,
        SPEC,
        plant=kind,
        duration=3.0,
        friction=YawFriction.from_ratio(0.5, 1.5),
    )
    r = loop.simulate(sim)
    stuck = r.friction_mode == 1
    assert stuck.any() and np.all(r.state("psi_dot")[stuck] == 0.0)
    assert np.all(np.abs(r.friction_torque[stuck]) <= 0.75 + 1e-12)
    X, events = reference.reference_states(sim)
    i = sim.plant.index("psi")
    assert np.max(np.abs(r.states[:, i] - X[:, i])) < 1e-8
    assert [e.kind for e in r.events] == [k for _, k in events]
