"""The identification's predictor through the yaw friction's ramp: a yaw rate that
comes to rest within a sample period is integrated as finely as the ramp needs, and
the prediction errors at the true parameters of a stick-slip log are white (thesis
6.2's friction; the prediction-error method needs the optimal predictor's white
innovations: Ljung, System Identification, 7.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicyclist.params import preset
from unicyclist.sim import hybrid
from unicyclist.studies.identify import fit as idf
from unicyclist.studies.identify import predictor as pr


def _stopping_case(rate_periods: float = 0.5):
    """Thesis robot riding upright, slipping in yaw at a rate that kinematic friction
    stops ``rate_periods`` of a 10 ms period from now; no motor torque."""
    robot = preset("thesis")
    mdl, rhs = idf._model("full")
    p = mdl.param_vector(robot)
    yaw = mdl.state_names.index("psi_dot")
    T = 0.01
    x = np.asarray(mdl.upright(3.0, 0.0), dtype=float).copy()
    u = np.zeros(3)
    n = x.size
    f0, f1 = np.empty(n), np.empty(n)
    rhs(x, u, p, f0)
    u1 = u.copy()
    u1[2] = 1.0
    rhs(x, u1, p, f1)
    b = abs(f1[yaw] - f0[yaw])  # yaw acceleration per N m of contact torque
    Fk = 0.5  # N m
    veps = 0.0013  # half the chapter 2 gyro's noise, rad/s
    x[yaw] = rate_periods * T * Fk * b
    return rhs, p, x, yaw, T, Fk, veps, b


def _one_period(rhs, p, x, yaw, T, Fk, veps, n_sub):
    """The predicted state one period on (the predictor's open-loop step)."""
    N = 2
    Xf = np.tile(x, (N, 1))
    U = np.zeros((N, 3))
    hidx = np.array([yaw], dtype=np.int64)
    Y = np.zeros((N, 1))
    mode = np.full(N, pr.SLIP, dtype=np.int64)
    sgn = np.ones(N)
    P = np.empty((N, 1))
    log = pr.LogArrays(U, Y, hidx, np.ones(1), mode, sgn, np.zeros(N, dtype=np.int64))
    pr.ahead(rhs, p, Xf, log, T, n_sub, pr.contact(yaw, 2, Fk, veps), 1, 1, 0, P)
    return float(P[1, 0])


def test_a_rate_stopped_within_the_period_is_resolved():
    """Kinematic friction stops the yaw rate half-way through the period: the ramp of
    ``veps`` about zero is a viscous term of rate ``Fk b / veps`` (about 100 per s here),
    which one Runge-Kutta step of 10 ms overshoots; the predictor's substeps follow it
    to the finely integrated answer (64 substeps) within a tenth of ``veps``."""
    rhs, p, x, yaw, T, Fk, veps, b = _stopping_case()
    assert Fk * b / veps * T > 0.5  # the ramp is fast on the scale of one period
    fine = _one_period(rhs, p, x, yaw, T, Fk, veps, 64)
    got = _one_period(rhs, p, x, yaw, T, Fk, veps, 1)
    assert abs(fine) < veps  # the friction holds the rate at the ramp: near zero
    assert abs(got - fine) < 0.1 * veps
    # the step count: enough for the ramp where the rate can reach it, one elsewhere
    W = hybrid.Work(
        np.zeros((4, x.size)),
        np.zeros((4, 3)),
        *(np.zeros(k) for k in (x.size, 3, 3)),
        *(np.zeros(x.size) for _ in range(3)),
    )
    rate = -Fk * b
    ct = pr.contact(yaw, 2, Fk, veps)
    u0 = np.zeros(3)
    n_near = pr.substeps(rhs, p, ct, pr.SLIP, x, u0, T, 1, rate, W)
    assert n_near == math.ceil(Fk * b / veps * T / pr.RAMP_STEP)
    far = x.copy()
    far[yaw] = 20.0 * x[yaw]
    assert pr.substeps(rhs, p, ct, pr.SLIP, far, u0, T, 1, rate, W) == 1
    assert pr.substeps(rhs, p, ct, pr.STUCK, x, u0, T, 1, rate, W) == 1


@pytest.mark.parametrize("seed", [5, 6])
def test_prediction_errors_at_the_truth_are_white_through_stick_slip(seed):
    """A 20 s excite log of the thesis robot (full plant, stick-slip friction, chapter 2
    sensor noise): at the true parameters the yaw-rate and turntable-rate prediction
    errors while slipping are uncorrelated from one sample to the next (with single
    steps over the ramp they were correlated by about 0.15 at lags 1 to 5, through the
    stops and reversals, and the wheel's spin inertia came out tens of percent off)."""
    from unicyclist.studies.identify.synthetic import run_experiment

    robot = preset("thesis")
    exp = run_experiment(robot, seed, duration=20.0, validation_duration=1.0)
    assert not exp.fell
    log = exp.fit
    mdl, rhs = idf._model("full")
    d = idf.prepare(log, mdl)
    d.Qd = (idf._Q_STAGES[-1] * d.qscale) ** 2
    E, _ = idf.run_filter(rhs, mdl.param_vector(robot), exp.kinematic, d, mdl)
    live = (d.mode == pr.SLIP) & (d.weight > 0)
    live[: d.skip] = False
    n = int(live.sum())
    assert n > 1000
    for name in ("psi_dot", "eta_dot"):
        e = np.where(live, E[:, log.names.index(name)], 0.0)
        for lag in (1, 2, 5):
            rho = float(np.dot(e[lag:], e[:-lag]) / np.dot(e, e))
            assert abs(rho) < 3.0 / math.sqrt(n), (name, lag, rho)


# robot 2 of benchmarks/identify.py --seed 2 (a random robot of the thesis robot's size),
# whose roll critical speed came out 8.7 % off (I2_W +20 %) with single steps over the ramp
_ROBOT_2_2 = {
    "m_w": 2.2957810669329515,
    "r_w": 0.2008852778855662,
    "I1_W": 0.019056831071267023,
    "I2_W": 0.03811366214253405,
    "I3_W": 0.019056831071267023,
    "m_f": 30.79115986849731,
    "r_f": 0.41586182242020825,
    "I1_F": 1.5099859471529218,
    "I2_F": 1.688947244593268,
    "I3_F": 0.4026629192407791,
    "m_t": 27.075489014801704,
    "l_t": 0.624861439043255,
    "I1_T": 0.28378478138672686,
    "I2_T": 0.28378478138672686,
    "I3_T": 0.5675695627734537,
    "f_psi": 0.021858225414555225,
    "n_w": 14.81670774840417,
    "n_t": 41.952181157410095,
    "g": 9.81,
}


@pytest.mark.slow
def test_roll_critical_speed_of_a_random_robot_from_its_logs_alone():
    """A 60 s excite log (seed 202) of a random robot, fitted from a start off by up to
    20 %: the roll critical speed (4.5) within 5 % of the true robot's, within its
    interval, and the wheel's spin inertia within 10 %."""
    from unicyclist.params import Parameters
    from unicyclist.studies.identify import identify
    from unicyclist.studies.identify.synthetic import perturbed, run_experiment

    robot = Parameters(**_ROBOT_2_2)
    exp = run_experiment(robot, 202, duration=60.0, validation_duration=1.0)
    assert not exp.fell
    start = perturbed(robot, np.random.default_rng(202))
    res = identify([exp.fit], start, friction={"kinematic": exp.kinematic * 1.3})
    truth = idf.derived_quantities(robot.to_dict(), res.wheel_speed)["roll_critical_speed"]
    q = res.quantities["roll_critical_speed"]
    assert abs(q.value - truth) < 0.05 * truth
    assert q.interval[0] <= truth <= q.interval[1]
    assert abs(res.values["I2_W"] - robot.I2_W) < 0.1 * robot.I2_W
