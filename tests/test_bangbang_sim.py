"""The bang-bang controller in the sampled-data simulator (chapter 6): closed loops under
stick-slip friction, the contrast with the linear heading loop, sweeps, the scenario and
its command line."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from unicyclist.cli import main
from unicyclist.controllers import bangbang as bb
from unicyclist.design.bangbang import BangBangSettings, predict_limit_cycle
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import DesignError
from unicyclist.params import preset
from unicyclist.sim import scenarios
from unicyclist.sim.actuators import ActuatorConfig
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.scenarios import bangbang as SB
from unicyclist.sim.sensors import sensor_preset
from unicyclist.studies import bangbang as BS

P = preset("thesis")
SPEC = thesis_spec()


def test_signature_is_the_engines():
    from unicyclist.sim.engine import CONTROLLER_SIG

    assert bb.CONTROLLER_SIG == CONTROLLER_SIG


def test_scenario_is_registered():
    sc = scenarios.get("fig-6.6.1")
    assert sc.title.startswith("Figure 6.6.1")
    assert len(sc.panels) == 10  # figure 6.6.1 a to j
    assert {o.name for o in sc.options} >= {"hold_interval", "amplitude"}


def _final(r, name, window=2.0):
    sel = r.time >= r.time[-1] - window
    return r.state(name)[sel] if name in r.state_names else r.estimate(name)[sel]


def test_heading_step_under_stick_slip_friction():
    """Linear lateral plant, 2 N m kinematic friction (3 N m stiction) unknown to the
    controller: it learns the level and brings the heading to the command."""
    fr = YawFriction.from_ratio(2.0, 1.5)
    r = SB.run_bang_bang(P, SPEC, plant="linear", friction=fr, duration=10.0)
    assert not r.fell
    est = _final(r, "friction_estimate")
    assert np.mean(est) == pytest.approx(2.0, rel=0.02)
    assert np.mean(np.abs(1.0 - _final(r, "psi"))) < 0.1
    # pulses of the fixed amplitude, nothing in between
    u = r.torque("Gamma_t")
    assert set(np.round(np.unique(np.abs(u)), 12)) <= {0.0, 1.0}


def test_linear_loop_stalls_where_bang_bang_does_not():
    """4.8.2.5c: the linear loop's torques stay below breakaway and the heading stalls."""
    runs = BS.contrast(P, SPEC, plant="linear", duration=8.0)
    lin, bbr = runs["linear"], runs["bang-bang"]
    fr = YawFriction.from_ratio(SB.DEFAULT_KINEMATIC, SB.DEFAULT_STICTION_RATIO)
    assert np.max(np.abs(lin.torque("Gamma_t"))) * P.n_t < fr.stiction
    assert np.all(lin.friction_mode == 1)  # stuck throughout
    assert abs(lin.state("psi")[-1]) < 1e-9
    assert abs(1.0 - bbr.state("psi")[-1]) < 0.15


def test_noisy_gyros():
    """Chapter 2 sensor noise (seeded): the least-squares slope and the smoothing keep the
    estimate within a few percent."""
    fr = YawFriction.from_ratio(2.0, 1.5)
    r = SB.run_bang_bang(
        P,
        SPEC,
        plant="linear",
        friction=fr,
        duration=10.0,
        sensors=sensor_preset("thesis", P),
        seed=7,
    )
    assert not r.fell
    assert np.mean(_final(r, "friction_estimate")) == pytest.approx(2.0, rel=0.1)


def test_nonlinear_plant():
    fr = YawFriction.from_ratio(1.0, 1.5)
    r = SB.run_bang_bang(P, SPEC, plant="full", friction=fr, duration=4.0)
    assert not r.fell
    assert np.mean(_final(r, "friction_estimate", 1.0)) == pytest.approx(1.0, rel=0.05)
    assert np.max(np.abs(r.state("theta"))) < 0.05
    assert r.state("psi")[-1] > 0.5


def test_amplitude_must_stay_below_the_motor_limit():
    with pytest.raises(DesignError, match="turntable motor limit"):
        SB.build_simulation(
            P, SPEC, plant="linear", actuators=ActuatorConfig(limits={"Gamma_t": 0.8})
        )


def test_sweep_rows():
    rows = BS.sweep(P, SPEC, [0.1, 1.0], [0.05], duration=6.0)
    assert [(r.friction, r.hold_interval) for r in rows] == [(0.1, 0.05), (1.0, 0.05)]
    assert not any(r.fell for r in rows)
    assert abs(rows[1].friction_estimate_error) < 0.05
    assert all(r.heading_error < 0.2 for r in rows)


def test_closed_loop_limit_cycle_is_made_of_one_sample_pulses():
    """Holding the heading, the closed loop settles into a cycle of one-sample pulses (the
    smallest impulse there is) with a heading swing of a few hundredths of a radian."""
    (row,) = BS.limit_cycle_table(P, SPEC, [1.0], [0.05])
    pred = predict_limit_cycle(P, BangBangSettings(), 0.05)
    assert row.predicted_rate == pytest.approx(pred.rate_before_pulse)
    assert row.typical_width == pytest.approx(0.01)
    assert 0.0 < row.pulse_fraction < 1.0
    assert pred.heading_amplitude < row.measured_heading_amplitude < 0.2
    assert row.train_rate == pytest.approx(pred.rate_before_pulse, rel=0.03)


def test_cli_runs_the_scenario(tmp_path, capsys):
    out = tmp_path / "bb"
    rc = main(
        [
            "simulate",
            "fig-6.6.1",
            "--plant",
            "linear",
            "--duration",
            "3",
            "--friction",
            "1.0",
            "--stiction-ratio",
            "1.5",
            "--hold-interval",
            "0.1",
            "--amplitude",
            "0.5",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["status"] == "completed"
    df = pd.read_csv(out / "data.csv")
    for col in ("time", "psi", "psi_c", "friction_estimate", "Gamma_t", "F"):
        assert col in df.columns
    assert df["psi_c"].iloc[-1] == 1.0
    assert set(np.round(np.abs(df["Gamma_t"].unique()), 12)) <= {0.0, 0.5}
    assert df["friction_estimate"].iloc[-1] > 0.5
    assert (out / "fig-6.6.1.png").stat().st_size > 10_000
    import xarray as xr

    with xr.open_dataset(out / "data.nc", engine="h5netcdf") as ds:
        meta = json.loads(ds.attrs["metadata"])
    assert meta["bang_bang"]["hold_interval"] == 0.1
    assert meta["friction"] == {"kinematic": 1.0, "stiction": 1.5}


def test_cli_bad_settings(tmp_path, capsys):
    rc = main(
        [
            "simulate",
            "fig-6.6.1",
            "--plant",
            "linear",
            "--hold-interval",
            "0.055",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 2
    assert "not a whole multiple" in capsys.readouterr().err


def test_report_section(tmp_path):
    from unicyclist.report.build import SECTIONS, build_report

    assert "chapter6" in SECTIONS
    rep = build_report(tmp_path, P, SPEC, sections=["chapter6"], quick=True)
    (sec,) = rep.sections
    assert len(sec.figures) == 5
    for f in sec.figures:
        assert (tmp_path / f.path).stat().st_size > 10_000
    verdicts = {c.id: c.verdict for c in sec.comparisons}
    for k in ("sample_period", "hold_interval", "torque_amplitude", "stiction_over_kinematic"):
        assert verdicts[f"bang_bang.{k}"] == "match"
    assert "bang_bang.limit_cycle_frequency" in verdicts


def test_friction_map_from_batch_runs():
    """Batch runs (summary only): beyond stiction > n_t Gamma_f the pulses cannot move the
    wheel; the linear loop's error grows with friction until it stalls."""
    top = 1.2 * P.n_t * 1.0 / SB.DEFAULT_STICTION_RATIO
    m = BS.friction_map(P, SPEC, [0.1, 1.0, top], [0.05, 0.1], duration=6.0)
    assert m.fell.shape == (3, 2)
    assert not m.fell[:2].any()
    assert np.all(m.final_heading_error[:2] < 0.3)
    assert np.allclose(m.final_heading_error[2], 1.0)  # stuck: no pulse breaks free
    assert m.linear_final_heading_error[1] > 0.5 > m.linear_final_heading_error[0]
    assert m.linear_final_heading_error[2] == pytest.approx(1.0)


@pytest.mark.parametrize(("amplitude", "friction"), [(0.25, 0.02), (1.0, 0.5), (1.0, 2.0)])
def test_open_loop_pulse_train_is_the_predicted_cycle(amplitude, friction):
    """6.6.1 driven open loop: one-sample pulses alternating every interval reproduce the
    impulse balance (yaw rate before a pulse, heading amplitude) and oscillate at
    1 / (2 Delta t_c)."""
    s = BangBangSettings(amplitude=amplitude)
    m = BS.pulse_train(P, s, friction)
    pred = predict_limit_cycle(P, s, friction)
    assert m.frequency == pytest.approx(pred.frequency_alternating, rel=0.02)
    assert m.rate_before_pulse == pytest.approx(pred.rate_before_pulse, rel=0.03)
    assert m.heading_amplitude == pytest.approx(pred.heading_amplitude, rel=0.1)
    assert m.pulse_fraction == 1.0
    assert m.typical_width == pytest.approx(s.sample_period)


@pytest.mark.parametrize("friction", [0.01, 0.2, 2.0])
def test_estimate_without_the_modelled_deceleration(friction):
    """With the model's unforced deceleration subtracted, the estimate is the kinematic
    level; the thesis's lumped estimate adds viscous friction and roll coupling, which
    dominate at low levels."""
    fr = YawFriction.from_ratio(friction, 1.5)

    def estimate(sub: bool) -> float:
        r = SB.run_bang_bang(
            P,
            SPEC,
            plant="linear",
            friction=fr,
            duration=8.0,
            gains="fixed",
            settings=BangBangSettings(subtract_model=sub),
        )
        assert not r.fell
        return float(np.mean(r.estimate("friction_estimate")[r.time >= 5.0]))

    assert estimate(True) == pytest.approx(friction, rel=0.05)
    if friction == 0.01:
        assert estimate(False) > 2 * friction
