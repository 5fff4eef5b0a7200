"""The gain-scheduled discrete lateral LQG in the simulator (chapter 5 on the nonlinear
plants): the compiled step against the plain-Python controller of design.schedule, and the
wheel-speed ramp where frozen gains fail and scheduled ones hold."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from unicyclist.cli import main
from unicyclist.controllers import lti as ctl
from unicyclist.controllers.lateral import STATE_NAMES, ScheduledLQG, scheduled_lqg_kernel
from unicyclist.controllers.reference import ScheduledController
from unicyclist.design import schedule as S
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import DesignError, SimulationError
from unicyclist.params import preset
from unicyclist.report.scenario_figures import plot_ramp
from unicyclist.sim import plants, scenarios
from unicyclist.sim.scenarios import schedule_ramp as SS
from unicyclist.studies import schedule_ramp as RS

P = preset("thesis")
SPEC = thesis_spec()
T = SPEC.sample_period
K_PSI = SPEC.lateral.heading_gain


@pytest.fixture(scope="module")
def sched():
    return S.build_schedule(P, SPEC, lo=0.5, hi=24.0, points=16, check=False)


@pytest.fixture(scope="module")
def ramp_runs():
    return RS.compare_ramp(P, SPEC, plant="full")


def _one_step(c: ScheduledLQG, plant, y: np.ndarray, x_pred: np.ndarray, psi_c: float):
    """The compiled kernel for one sample: (motor torques, controller state after)."""
    b = c.bind(plant)
    z = b.initial_state.copy()
    z[:3] = x_pred
    u = np.zeros(plant.m)
    scheduled_lqg_kernel(
        0.0, z, y, np.array([psi_c, *([2.0] * (len(b.reference_names) - 1))]), b.constants, u
    )
    return u, z


@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_compiled_step_equals_the_python_schedule(sched, form):
    """At wheel speeds on and between the knots (and beyond the domain, where the compiled
    step holds the end values) the torque and the new estimate are the plain-Python
    ScheduledController's, fed the same measurements."""
    sc = (
        sched
        if form == "filter"
        else S.build_schedule(P, SPEC, lo=0.5, hi=24.0, points=16, form="predictor", check=False)
    )
    c = ScheduledLQG.scheduled(SPEC, sc)
    plant = plants.make_plant("full", P, 2.0)
    rng = np.random.default_rng(5)
    lo, hi = sc.domain
    for w in (float(sc.knots[3]), 1.3, 2.0, 4.7, 11.0, 23.0, 0.3, 40.0):
        y = plant.initial_state({})
        red = rng.normal(scale=0.1, size=3)
        for name, v in zip(("phi_dot", "phi", "psi_dot"), red, strict=True):
            y[plant.index(name)] = v
        y[plant.index("psi")] = 0.2
        y[plant.index("Omega")] = w
        x_pred = rng.normal(scale=0.05, size=3)
        u, z = _one_step(c, plant, y, x_pred, 0.7)
        ref = ScheduledController(sc, K_PSI)
        ref.reset(x_pred)
        u_ref = ref.step(min(max(w, lo), hi), red, 0.2, 0.7)
        assert u[plant.input_index("Gamma_t")] == pytest.approx(u_ref, rel=1e-11, abs=1e-13)
        np.testing.assert_allclose(z[:3], ref.x_pred, rtol=1e-11, atol=1e-13)
        assert z[STATE_NAMES.index("schedule_speed")] == w
        assert z[STATE_NAMES.index("Gamma_c")] == u[plant.input_index("Gamma_t")]
        assert u[plant.input_index("Gamma_w")] == 0.0  # nothing packed
        # the gains the compiled step used are the schedule's (at knots: the exact design)
        g = c.gains_at(w)
        if w == float(sc.knots[3]):
            exact = S.design_point(P, w, SPEC, form=form)
            np.testing.assert_allclose(g.lqr_gain, exact.lqr.gain, rtol=1e-9)


def test_fixed_gains_ignore_the_wheel_speed_and_equal_the_design():
    c = ScheduledLQG.fixed(P, SPEC)
    plant = plants.make_plant("thesis", P, 2.0)
    ref_gains = ScheduledController.fixed(S.design_point(P, 2.0, SPEC))
    y = plant.initial_state({"phi": 0.05, "phi_dot": -0.1, "psi_dot": 0.02, "psi": 0.1})
    for w in (2.0, 9.0):
        y[plant.index("Omega")] = w
        u, z = _one_step(c, plant, y, np.array([0.01, 0.04, 0.0]), -0.3)
        ref = ScheduledController(ref_gains, K_PSI)
        ref.reset([0.01, 0.04, 0.0])
        u_ref = ref.step(w, [-0.1, 0.05, 0.02], 0.1, -0.3)
        assert u[plant.input_index("Gamma_t")] == pytest.approx(u_ref, rel=1e-11)
        np.testing.assert_allclose(z[:3], ref.x_pred, rtol=1e-11, atol=1e-14)


def test_packed_longitudinal_compensator_drives_the_wheel(sched):
    """With the longitudinal LQG packed in, Gamma_w is that compensator's output alone and
    Gamma_t is unchanged."""
    lon = ctl.longitudinal_lqg(design_longitudinal(P, SPEC.longitudinal), T)
    plant = plants.make_plant("full", P, 2.0)
    y = plant.initial_state({"theta": 0.03, "theta_dot": 0.1, "phi": 0.02})
    y[plant.index("Omega")] = 2.5
    both, z = _one_step(
        ScheduledLQG.scheduled(SPEC, sched, longitudinal=lon), plant, y, np.zeros(3), 0.0
    )
    alone, _ = _one_step(ScheduledLQG.scheduled(SPEC, sched), plant, y, np.zeros(3), 0.0)
    bl = lon.bind(plant)
    nz, nv = len(lon.state_names), len(lon.input_names)
    u = np.zeros(plant.m)
    zl = np.zeros(nz)
    ctl.lti_accumulate(zl, np.empty(nv), np.empty(nz), y, np.array([2.0]), bl.constants, u)
    iw, it = plant.input_index("Gamma_w"), plant.input_index("Gamma_t")
    assert both[iw] == pytest.approx(u[iw], rel=1e-12) and both[iw] != 0.0
    assert both[it] == alone[it]
    np.testing.assert_allclose(z[len(STATE_NAMES) : len(STATE_NAMES) + nz], zl, rtol=1e-12)


def test_ramp_scheduled_holds_fixed_falls_on_the_full_plant(ramp_runs):
    """The commanded wheel speed ramps from 2 to 16 rad/s with +-0.5 rad heading steps:
    the scheduled controller completes the run, the 2 rad/s design falls once the speed
    is well past its design point."""
    rs, o_s = ramp_runs["scheduled"]
    rf, o_f = ramp_runs["fixed"]
    assert o_s.held and rs.completed and not rs.events
    assert o_s.max_roll < 0.3
    assert o_s.final_speed == pytest.approx(16.0, abs=0.5)
    # the scheduled loop tracks the last heading command
    assert rs.state("psi")[-1] == pytest.approx(-0.5, abs=0.1)
    assert not o_f.held and rf.fell
    assert o_f.fall_kind in ("fall_roll", "fall_pitch")
    assert 10.0 < o_f.fall_time < 30.0
    assert o_f.onset_speed > 5.0  # it fails at speed, not at its design point
    assert o_f.onset_time < o_f.fall_time and o_f.max_roll > 0.4
    # before it falls it already steers badly: the heading settles far from the command
    assert o_s.heading_error < 0.1
    assert o_f.heading_error > 3.0 * o_s.heading_error


def test_ramp_on_the_thesis_plant():
    runs = RS.compare_ramp(P, SPEC, plant="thesis")
    assert runs["scheduled"][1].held
    assert not runs["fixed"][1].held


def test_ramp_figure(ramp_runs):
    import matplotlib.pyplot as plt

    fig = plot_ramp(ramp_runs, plant="full")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(t.startswith("scheduled: held") for t in texts)
    assert any("fell (fall_" in t for t in texts)
    plt.close(fig)


def test_scenario_registered_and_cli_writes_files(tmp_path, capsys):
    sc = scenarios.get("schedule-ramp")
    assert sc.plants == ("full", "thesis")
    assert {o.name for o in sc.options} >= {"gains", "top_ratio", "ramp_time"}
    out = tmp_path / "ramp"
    # a fall: exit status 1
    assert (
        main(
            ["simulate", "schedule-ramp", "--plant", "full", "--gains", "fixed", "--out", str(out)]
        )
        == 1
    )
    cap = capsys.readouterr()
    assert cap.err.startswith("FELL: ")
    rep = json.loads(cap.out)
    assert rep["status"].startswith("stopped: fall_")
    for f in ("schedule-ramp.png", "data.csv", "data.nc", "events.json"):
        assert (out / f).is_file()
    ev = json.loads((out / "events.json").read_text())
    assert any(e["kind"].startswith("fall_") for e in ev["events"])


def test_scenario_rerun_from_metadata():
    r = scenarios.run("schedule-ramp", P, SPEC, duration=3.0, options={"gains": "scheduled"})
    again = scenarios.rerun(r.metadata)
    np.testing.assert_array_equal(r.states, again.states)


def test_bad_input(sched):
    with pytest.raises(SimulationError, match="gains"):
        scenarios.run("schedule-ramp", P, SPEC, duration=1.0, options={"gains": "bogus"})
    with pytest.raises(SimulationError, match="plants"):
        scenarios.run("schedule-ramp", P, SPEC, plant="linear", duration=1.0)
    with pytest.raises(SimulationError, match="ramp_time"):
        SS.RampSettings(ramp_time=0.0)
    with pytest.raises(SimulationError, match="heading_step"):
        SS.RampSettings(heading_step=math.inf)
    g = S.ScheduledGains.from_design(S.design_point(P, 2.0, SPEC))
    with pytest.raises(DesignError, match="exactly one"):
        ScheduledLQG(heading_gain=K_PSI, sample_period=T, gains=g, schedule=sched)
    with pytest.raises(DesignError, match="sample period"):
        ScheduledLQG(heading_gain=K_PSI, sample_period=0.02, schedule=sched)
    with pytest.raises(SimulationError, match="measures .phi_dot."):
        ScheduledLQG.fixed(P, SPEC).bind(plants.linear_longitudinal(P))
