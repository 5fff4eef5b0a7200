"""The computation delay: each command reaches the motors a time d after its sample.

Checked against the exact discretisation of a linear plant with a delayed input
(Franklin, Powell and Workman, *Digital Control of Dynamic Systems*, section 4.3.4:
``x[k+1] = Phi(T) x[k] + Phi(T - d) Gamma(d) u[k-1] + Gamma(T - d) u[k]``), replayed on
the commands the engine recorded, and for consistency between the engine's paths (single
runs, batches, the one-sample-at-a-time loop of the station scenarios) and the settings
that carry it (loop settings, scenarios, ``simulate``, campaign specs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.design.discrete import zoh
from unicyclist.design.spec import DesignSpec
from unicyclist.errors import SimulationError
from unicyclist.params import preset
from unicyclist.sim import scenarios
from unicyclist.sim.batch import run_batch
from unicyclist.sim.loop import LoopSettings, check_delay, simulate

T = 0.01  # the thesis design's sample period (3.12)


def _run(delay: float, plant: str = "linear", name: str = "fig-3.6.7", **kw):
    st = LoopSettings(computation_delay=delay)
    sim = scenarios.build(name, preset(), DesignSpec(), plant=plant, seed=1, settings=st, **kw)
    return sim, simulate(sim)


@pytest.mark.parametrize("delay", [0.0, 0.001, 0.0037, 0.005, T])
def test_the_linear_plant_follows_the_exact_delayed_input_discretisation(delay):
    """Replay: every recorded state follows from the one before and the two commands
    around the arrival time, through matrix exponentials (an independent path from the
    engine's Runge-Kutta substeps, or its exact steps at d = 0 and d = T)."""
    sim, r = _run(delay)
    A, B = sim.plant.matrices
    X, C = r.states, r.commands
    n = len(X) - 1
    P_T = zoh(A, B, T).Phi
    G_late = zoh(A, B, T - delay).Gamma if delay < T else np.zeros_like(B)
    if delay > 0:
        d = zoh(A, B, delay)
        G_early = (zoh(A, B, T - delay).Phi if delay < T else np.eye(len(A))) @ d.Gamma
    else:
        G_early = np.zeros_like(B)
    C_prev = np.vstack([np.zeros((1, C.shape[1])), C[:-1]])
    pred = X[:n] @ P_T.T + C_prev[:n] @ G_early.T + C[:n] @ G_late.T
    scale = np.abs(X).max(axis=0) + 1e-9
    exact = delay in (0.0, T)
    tol = 1e-9 if exact else 1e-5
    err = np.abs(pred - X[1:]) / scale
    assert err.max() < tol, (delay, err.max())


def test_without_a_lag_the_applied_torque_is_the_previous_command_until_it_arrives():
    _, r0 = _run(0.0)
    np.testing.assert_array_equal(r0.applied, r0.commands)
    _, r = _run(0.004)
    np.testing.assert_array_equal(r.applied[0], 0.0)
    np.testing.assert_array_equal(r.applied[1:], r.commands[:-1])


def test_a_vanishing_delay_tends_to_none_and_a_whole_sample_costs_damping():
    """Continuity in d, and the classic effect of a delay in a loop: the same gains
    keep less phase margin, so the response overshoots more."""
    _, r0 = _run(0.0, plant="full")
    _, r1 = _run(1e-8, plant="full")
    assert np.abs(r1.states - r0.states).max() < 1e-5
    # pitch from 10 deg (figure 3.6.8): the overshoot past upright grows with the delay
    k = r0.state_names.index("theta")
    over = [-_run(d, plant="full", name="fig-3.6.8")[1].states[:, k].min() for d in (0, T / 2, T)]
    assert over[0] < over[1] < over[2]
    assert over[2] > over[0] + 2e-3


def test_a_delay_in_a_batch_is_the_delay_of_the_single_runs():
    from unicyclist.sim.friction import YawFriction

    sim, _ = _run(0.003, plant="full", name="ride-turn", duration=3.0)
    levels = (0.0, 0.5, 1.0)
    b = run_batch(sim, kinematic=levels, stiction=[1.5 * F for F in levels], progress=False)
    compared = 0
    for i, F in enumerate(levels):
        one = simulate(sim.with_(friction=YawFriction(kinematic=F, stiction=1.5 * F)))
        for key, v in one.summary.items():
            if key in b.fields and math.isfinite(v):
                assert b.column(key)[i] == pytest.approx(v, rel=1e-9, abs=1e-12), key
                compared += 1
    assert compared > 10


@pytest.mark.parametrize(
    ("delay", "words"),
    [
        (-0.001, "from 0 to one sample period"),
        (0.02, "from 0 to one sample period (0.01 s)"),
        (math.nan, "must be a finite number"),
        (math.inf, "must be a finite number"),
        (True, "must be a finite number"),
        ("1ms", "must be a finite number"),
    ],
)
def test_a_delay_outside_the_sample_period_is_refused_by_name(delay, words):
    with pytest.raises(SimulationError, match="computation_delay") as e:
        LoopSettings(sample_period=T, computation_delay=delay)
    assert words in str(e.value)
    with pytest.raises(SimulationError, match=r"campaign\.computation_delay"):
        check_delay(delay, T, "campaign.computation_delay")


def test_a_scenario_s_own_settings_still_take_the_delay_and_a_rerun_repeats_it():
    late = LoopSettings(computation_delay=0.002)
    sim = scenarios.build("fig-3.6.7", preset(), DesignSpec(), settings=late)
    assert sim.settings.computation_delay == 0.002
    r = simulate(sim)
    assert r.metadata["settings"]["computation_delay"] == 0.002
    again = scenarios.rerun(r.metadata)
    np.testing.assert_array_equal(again.states, r.states)
    # a scenario that makes its own loop settings (bang-bang: its own sample period)
    own = scenarios.build("fig-6.6.1", preset(), DesignSpec(), settings=late)
    assert own.settings.computation_delay == 0.002


def test_the_one_sample_loop_of_the_station_scenarios_delays_too():
    """The Python loop (one engine call per sample) hands the command in force into
    each call: without motor lags the applied torque is the previous command."""
    from unicyclist.mechanics.models import NONLINEAR_STATES
    from unicyclist.sim.actuators import ActuatorConfig
    from unicyclist.sim.station import run_python_loop

    class Wobble:
        def reset(self, x0):
            self.k = 0

        def step(self, t, y):
            self.k += 1
            return np.array([0.01 * math.sin(self.k), -0.02 * math.cos(self.k)])

    x0 = np.zeros(len(NONLINEAR_STATES))
    act = ActuatorConfig(limits={"Gamma_w": 4.0, "Gamma_t": 1.0})
    runs = {
        d: run_python_loop(
            preset(),
            Wobble(),
            0.2,
            x0,
            actuators=act,
            settings=LoopSettings(sample_period=T, computation_delay=d),
        )
        for d in (0.0, 0.004)
    }
    r0, rd = runs[0.0], runs[0.004]
    np.testing.assert_array_equal(r0.commands, rd.commands)
    np.testing.assert_array_equal(r0.applied[:-1, :2], r0.commands[:-1])
    np.testing.assert_array_equal(rd.applied[1:-1, :2], rd.commands[:-2])
    assert not np.array_equal(r0.states, rd.states)


def test_simulate_takes_the_delay_and_refuses_one_past_the_sample(tmp_path):
    from tests.clihostile import cli

    r = cli("simulate", "fig-3.6.7", "--computation-delay", "0.02", "--out", str(tmp_path / "a"))
    assert r.rc == 2
    assert r.err.strip().splitlines()[-1].startswith("unicyclist: error: computation_delay")
    assert "one sample period (0.01 s)" in r.err
    r = cli("simulate", "fig-3.6.7", "--computation-delay", "-1", "--out", str(tmp_path / "b"))
    assert r.rc == 2
    r = cli("simulate", "fig-3.6.7", "--computation-delay", "0.004", "--out", str(tmp_path / "c"))
    assert r.rc == 0, r.err
    from unicyclist.sim.results import load_netcdf

    assert (
        load_netcdf(tmp_path / "c" / "data.nc").metadata["settings"]["computation_delay"] == 0.004
    )


def test_a_campaign_spec_carries_its_delay_into_every_ride():
    from unicyclist.studies.campaign.spec import CampaignError, CampaignSpec, loads_campaign

    base = '[campaign]\ncontroller = "fixed"\nruns = 4\nduration = 5.0\n'
    plain = loads_campaign(base)
    late = loads_campaign(base + "computation_delay = 0.001\n")
    assert plain.computation_delay == 0.0
    assert late.settings().computation_delay == 0.001
    assert plain.key != late.key
    assert CampaignSpec.from_config(late.task_config()).settings() == late.settings()
    assert "computation_delay = 0.001" in late.to_toml()
    for bad in ("0.5", "-0.001", "nan", '"1ms"', "true"):
        with pytest.raises(CampaignError, match=r"campaign\.computation_delay = "):
            loads_campaign(base + f"computation_delay = {bad}\n")
