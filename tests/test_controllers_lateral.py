"""The constant vector and the recorded state of the scheduled lateral LQG
(:mod:`unicyclist.controllers.lateral`, chapters 4.8 and 5.3) against the layout its
module documents, on plants whose states come in an unusual order, and the wheel speed
the gains are looked up at on linear and nonlinear plants."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from unicyclist.controllers import lateral as L
from unicyclist.controllers import lti
from unicyclist.design import schedule as S
from unicyclist.design.spec import thesis_spec
from unicyclist.errors import ControllerError
from unicyclist.params import preset

P = preset("thesis")
SPEC = thesis_spec()
T = SPEC.sample_period


def _plant(kind: str, states: tuple[str, ...], wheel_speed: float = 2.0):
    return SimpleNamespace(
        kind=kind,
        state_names=states,
        input_names=("F", "Gamma_w", "Gamma_t"),
        wheel_speed=wheel_speed,
    )


# Omega neither first nor last; the lateral states out of their usual order
_STATES = ("psi", "theta", "Omega", "psi_dot", "phi", "theta_dot", "phi_dot")


@pytest.fixture(scope="module")
def gains():
    return S.ScheduledGains.from_design(S.design_point(P, 2.0, SPEC))


def _header(plant, gains, **kw):
    kw = {
        "heading_gain": -0.3,
        "kalman_form": "filter",
        "gains": gains,
        "schedule": None,
        "longitudinal": None,
        **kw,
    }
    return L.lateral_header(plant, "test", **kw)


def test_header_layout(gains):
    h, parts = _header(_plant("full", _STATES), gains)
    i = _STATES.index
    assert h.size == L.HEADER
    assert h[L.C_KPSI] == -0.3
    assert [h[L.C_IPD], h[L.C_IPHI], h[L.C_IYAW], h[L.C_IPSI], h[L.C_IOM]] == [
        i("phi_dot"),
        i("phi"),
        i("psi_dot"),
        i("psi"),
        i("Omega"),
    ]
    assert h[L.C_OMOFF] == 0.0  # a nonlinear plant measures the total wheel speed
    assert h[L.C_IGT] == 2 and h[L.C_NU] == 3
    assert h[L.C_SCHED] == 0.0 and h[L.C_FORM] == 0.0
    assert h[L.C_LONG] == -1.0  # nothing packed behind
    assert len(parts) == 2 and parts[0] is h
    np.testing.assert_array_equal(parts[1], L.gain_vector(gains))
    hp, _ = _header(_plant("full", _STATES), gains, kalman_form="predictor")
    assert hp[L.C_FORM] == 1.0


def test_header_of_a_linear_plant_and_of_one_without_omega(gains):
    h, _ = _header(_plant("linear", _STATES, 3.5), gains)
    assert h[L.C_IOM] == _STATES.index("Omega") and h[L.C_OMOFF] == 3.5  # a perturbation
    no_om = tuple(s for s in _STATES if s != "Omega")
    h, _ = _header(_plant("full", no_om, 3.5), gains)
    assert h[L.C_IOM] == -1.0 and h[L.C_OMOFF] == 3.5


def test_header_with_a_packed_compensator(gains):
    lon = lti.LinearController(
        name="lon",
        Phi=np.eye(2) * 0.5,
        Gamma=np.ones((2, 2)),
        C=np.ones((1, 2)),
        D=np.ones((1, 2)),
        input_names=("theta", "Omega_c"),
        output_names=("Gamma_w",),
        state_names=("q1", "q2"),
        sample_period=T,
    )
    plant = _plant("full", _STATES)
    h, parts = _header(plant, gains, longitudinal=lon)
    assert h[L.C_LONG] == L.HEADER + L.NG
    assert h[L.C_LONG_NZ] == 2 + 2 + 2 and h[L.C_LONG_NR] == 1
    np.testing.assert_array_equal(parts[2], lon.bind(plant).constants)


def test_scheduled_header_holds_log_knots_then_coefficients():
    sch = S.build_schedule(P, SPEC, lo=1.0, hi=8.0, points=5, check=False)
    h, parts = _header(_plant("full", _STATES), None, schedule=sch)
    assert h[L.C_SCHED] == 1.0 and h[L.C_NK] == 5
    np.testing.assert_allclose(parts[1][:5], np.log(sch.knots), rtol=1e-15)
    assert parts[1].size == 5 + 4 * 4 * L.NG


@pytest.mark.parametrize(("kind", "offset"), [("full", 0.0), ("linear", 2.0)])
def test_kernel_reads_the_wheel_speed_and_records_its_state(gains, kind, offset):
    """The gains are looked up at the measured Omega (plus the operating speed on a linear
    plant); the step records the heading command, the torque and that speed (5.3)."""
    sch = S.build_schedule(P, SPEC, lo=1.0, hi=8.0, points=5, check=False)
    plant = _plant(kind, _STATES, 2.0)
    c = L.ScheduledLQG.scheduled(SPEC, sch).constants(plant)
    y = np.array([0.1, 0.0, 3.0, 0.02, 0.05, 0.0, -0.1])  # Omega = 3 at index 2
    w = L.measured_wheel_speed(c, y)
    assert w == 3.0 + offset
    z = np.zeros(L.NS)
    u = np.zeros(3)
    L.scheduled_lqg_kernel(0.0, z, y, np.array([0.7]), c, u)
    assert z[L.STATE_NAMES.index("psi_c")] == 0.7
    assert z[L.STATE_NAMES.index("Gamma_c")] == u[2] != 0.0
    assert z[L.STATE_NAMES.index("schedule_speed")] == w
    assert u[0] == 0.0 and u[1] == 0.0  # F and Gamma_w not driven
    # the torque is the control law at the gains of the schedule at w (4.8.2)
    g = sch(w)
    xh = g.kalman_gain @ (np.array([-0.1, 0.05, 0.02]))  # x_hat[0|-1] = 0, filter form
    expect = -(g.lqr_gain @ xh)[0] + SPEC.lateral.heading_gain * (0.7 - 0.1)
    assert u[2] == pytest.approx(expect, rel=1e-9)


def test_bind_starts_at_the_operating_point(gains):
    """Before the first sample the recorded lookup speed is the plant's operating wheel
    speed; the packed compensator's state and reference follow the lateral ones."""
    lon = lti.LinearController(
        name="lon",
        Phi=np.eye(1),
        Gamma=np.ones((1, 1)),
        C=np.ones((1, 1)),
        D=np.ones((1, 1)),
        input_names=("Omega_c",),
        output_names=("Gamma_w",),
        state_names=("q",),
        sample_period=T,
    )
    c = L.ScheduledLQG(heading_gain=-0.3, sample_period=T, gains=gains, longitudinal=lon)
    b = c.bind(_plant("full", _STATES, 4.5))
    expect = np.zeros(L.NS + 3)
    expect[L.STATE_NAMES.index("schedule_speed")] = 4.5
    np.testing.assert_array_equal(b.initial_state, expect)
    assert b.state_names == (*L.STATE_NAMES, "q")
    assert b.reference_names == ("psi_c", "Omega_c")
    assert b.step is L.scheduled_lqg_step


def test_kernel_without_references_holds_a_zero_heading_command(gains):
    plant = _plant("full", _STATES, 2.0)
    c = L.ScheduledLQG(heading_gain=-0.3, sample_period=T, gains=gains).constants(plant)
    y = np.array([0.1, 0.0, 3.0, 0.02, 0.05, 0.0, -0.1])
    out = []
    for r in (np.empty(0), np.zeros(1)):
        z, u = np.zeros(L.NS), np.zeros(3)
        L.scheduled_lqg_kernel(0.0, z, y, r, c, u)
        out.append((z, u))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])
    assert out[0][0][L.STATE_NAMES.index("psi_c")] == 0.0


def test_to_dict_records_gains_knots_and_the_packed_compensator(gains):
    lon = lti.zero_controller(["Gamma_w"], T)
    fixed = L.ScheduledLQG(
        heading_gain=-0.3,
        sample_period=T,
        gains=gains,
        longitudinal=lon,
        name="f",
        metadata={"gains": "fixed"},
    ).to_dict()
    assert fixed["name"] == "f" and fixed["heading_gain"] == -0.3 and fixed["gains"] == "fixed"
    assert fixed["kalman_form"] == gains.kalman_form
    assert fixed["lqr_gain"] == gains.lqr_gain.tolist()
    assert fixed["kalman_gain"] == gains.kalman_gain.tolist()
    assert fixed["longitudinal"] == lon.to_dict() and "knots" not in fixed
    sch = S.build_schedule(P, SPEC, lo=1.0, hi=8.0, points=5, check=False)
    d = L.ScheduledLQG.scheduled(SPEC, sch).to_dict()
    assert d["knots"] == sch.knots.tolist() and d["domain"] == list(sch.domain)
    assert "lqr_gain" not in d and "longitudinal" not in d


def test_sample_periods_must_agree(gains):
    lon = lti.zero_controller(["Gamma_w"], T + 1e-3)
    with pytest.raises(ControllerError, match="longitudinal sample period"):
        L.ScheduledLQG(heading_gain=-0.3, sample_period=T, gains=gains, longitudinal=lon)
    sch = S.build_schedule(P, SPEC, lo=1.0, hi=8.0, points=5, check=False)
    with pytest.raises(ControllerError, match="gain schedule sample period"):
        L.ScheduledLQG(heading_gain=-0.3, sample_period=T + 1e-3, schedule=sch)
    with pytest.raises(ControllerError, match="exactly one"):
        L.ScheduledLQG(heading_gain=-0.3, sample_period=T)


@pytest.mark.parametrize("form", ["filter", "predictor"])
def test_pieces_touch_only_their_own_elements(gains, form):
    """The compiled pieces read and write exactly the three reduced states and the NG
    gains: given views into buffers whose next element is NaN, the results are those of
    the unpadded call and the NaN after each view is still there (numba does not check
    bounds, so a loop one element too long would read or overwrite it)."""
    g0 = S.ScheduledGains.from_design(S.design_point(P, 2.0, SPEC, form=form))
    c = L.ScheduledLQG(heading_gain=-0.3, sample_period=T, gains=g0).constants(
        _plant("full", _STATES)
    )

    def pad(a):
        b = np.full(np.size(a) + 1, np.nan)
        b[:-1] = a
        return b

    gv = L.gain_vector(g0)
    xp, yr = np.array([0.01, -0.02, 0.03]), np.array([0.05, 0.01, -0.04])
    inn, xh, xn = np.empty(3), np.empty(3), np.empty(3)
    L.kalman_correct(c, gv, xp, yr, inn, xh)
    u = L.lqg_command(c, gv, xh, 0.4, 0.1)
    L.kalman_predict(c, gv, xh, inn, u, xn)
    bg, bxp, byr = pad(gv), pad(xp), pad(yr)
    binn, bxh, bxn = pad(np.zeros(3)), pad(np.zeros(3)), pad(np.zeros(3))
    L.kalman_correct(c, bg[:-1], bxp[:-1], byr[:-1], binn[:-1], bxh[:-1])
    ub = L.lqg_command(c, bg[:-1], bxh[:-1], 0.4, 0.1)
    L.kalman_predict(c, bg[:-1], bxh[:-1], binn[:-1], ub, bxn[:-1])
    assert ub == u
    for full, short in ((binn, inn), (bxh, xh), (bxn, xn)):
        np.testing.assert_array_equal(full[:-1], short)
        assert np.isnan(full[-1])
    for buf in (bg, bxp, byr):
        assert np.isnan(buf[-1])
