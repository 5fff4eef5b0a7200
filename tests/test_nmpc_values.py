"""Values of the station-keeping MPC (controllers/nmpc): settings validation in every
ordering, torque limits, the smoothed friction and the discrete step against an RK4
written here on the continuous model, the IPOPT plan against the cost written out here,
one Gauss-Newton step against a bounded least-squares problem assembled here from
finite-difference Jacobians (solved by scipy), and the real-time iteration's damping,
stopping and fall-back logic against stand-in steps."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import lsq_linear

from unicyclist.controllers import nmpc
from unicyclist.controllers.nmpc import MPCSettings, MPCSolution, RealTimeMPC, StationMPC
from unicyclist.errors import ControllerError
from unicyclist.mechanics.casadi_model import full_rhs_casadi
from unicyclist.mechanics.models import NONLINEAR_STATES, param_vector
from unicyclist.params import preset

I = {n: i for i, n in enumerate(NONLINEAR_STATES)}
LIM = {"Gamma_w": 4.0, "Gamma_t": 1.0}


def _rk4(params, h, substeps, kinematic, eps):
    """x+ of ``substeps`` classical RK4 steps of the continuous model, the yaw torque at
    the contact -kinematic tanh(psi_dot / eps)."""
    f = full_rhs_casadi()
    p = param_vector(params)

    def rhs(x, u):
        fr = -kinematic * math.tanh(x[I["psi_dot"]] / eps)
        return np.asarray(f(x, [u[0], u[1], fr], p)).ravel()

    def step(x, u):
        x = np.asarray(x, float)
        s = h / substeps
        for _ in range(substeps):
            k1 = rhs(x, u)
            k2 = rhs(x + 0.5 * s * k1, u)
            k3 = rhs(x + 0.5 * s * k2, u)
            k4 = rhs(x + s * k3, u)
            x = x + s * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        return x

    return step


def _state(seed=1):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=12) * np.array([2, 0.5, 0.05, 0.5, 0.05, 0.5, 1, 3, 1, 1, 0.1, 0.1])
    x[I["psi_dot"]] = 0.1  # where tanh(psi_dot / eps) tells eps = 0.05 from others
    return x


def _weights(s: MPCSettings) -> np.ndarray:
    q = np.zeros(12)
    for k, v in s.state_weights.items():
        q[I[k]] = v
    return q


# ---------------------------------------------------------------- settings


def test_default_settings_are_the_documented_ones():
    s = MPCSettings()
    assert (s.intervals, s.interval, s.substeps, s.friction_smoothing) == (30, 0.05, 2, 0.05)
    assert s.angle_bound == math.radians(40.0)
    assert s.state_weights == {
        "Omega": 0.1,
        "theta_dot": 1.0,
        "theta": 10.0,
        "phi_dot": 1.0,
        "phi": 50.0,
        "psi_dot": 0.1,
        "eta_dot": 0.01,
        "x": 1.0,
        "y": 1.0,
    }
    assert (s.input_weight, s.terminal_factor, s.max_iter) == (0.01, 100.0, 100)
    assert (s.rti_iterations, s.rti_tolerance, s.rti_damping, s.tol) == (4, 0.05, 0.7, 1e-5)
    assert s.compiled is False


@pytest.mark.parametrize(
    ("field", "bad", "good"),
    [
        ("intervals", [0, -1, 1.5, 2.0], [1, 7]),
        ("substeps", [0, -2, 1.5, 2.0], [1, 3]),
        ("rti_iterations", [0, -1, 1.5, 2.0], [1, 5]),
        ("rti_damping", [0, 0.0, -0.5, 1.0000001, 1.5, 2, math.nan, "0.5"], [1, 1.0, 0.5, 1e-9]),
        ("compiled", ["maybe", "True", 1.5, None], [True, False, "cached"]),
        ("max_iter", [0, -1, 1.5, 2.0, "3"], [1, 300]),
        # a negative input weight would make the quadratic programs non-convex; 0 is allowed
        ("input_weight", [-1e-9, -1.0, math.inf, math.nan, "1", None], [0, 0.0, 1e-9, 2.5]),
        *[
            (k, [0, 0.0, -1.0, math.inf, -math.inf, math.nan, "1", None], [0.5, 1, 2.5])
            for k in (
                "interval",
                "friction_smoothing",
                "angle_bound",
                "terminal_factor",
                "rti_tolerance",
                "tol",
            )
        ],
    ],
)
def test_each_setting_is_checked(field, bad, good):
    for v in bad:
        with pytest.raises(ControllerError, match=f"MPC {field} = "):
            MPCSettings(**{field: v})
    for v in good:
        assert getattr(MPCSettings(**{field: v}), field) == v


def test_state_weights_are_checked():
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ControllerError, match="MPC state weight 'phi' = "):
            MPCSettings(state_weights={"x": 1.0, "phi": bad})
    with pytest.raises(ControllerError, match="'zeta' is not one of"):
        MPCSettings(state_weights={"x": 1.0, "zeta": 1.0})
    assert MPCSettings(state_weights={"phi": 0.0, "x": 0.5}).state_weights["x"] == 0.5


def test_interval_for_a_robot_by_hand():
    """A fifth of sqrt(h / g), h the height of the frame's and turntable's centre of
    mass, in whole sample periods, at least one."""
    for name in ("thesis", "hobby"):
        p = preset(name)
        h = (p.m_f * p.r_f + p.m_t * p.l_t) / (p.m_f + p.m_t)
        tau = math.sqrt(h / p.g)
        for T in (0.001, 0.0037, 0.01):
            k = max(1, round(tau / 5.0 / T))
            s = MPCSettings.for_robot(p, T, intervals=9)
            assert s.interval == pytest.approx(k * T, rel=1e-12), (name, T)
            assert s.intervals == 9
        assert MPCSettings.for_robot(p, 1.0).interval == 1.0  # never below one sample
    assert MPCSettings.for_robot(preset("thesis"), 0.01, interval=0.07).interval == 0.07
    for bad in (0.0, -0.01, math.inf, -math.inf, math.nan):
        with pytest.raises(ControllerError, match="sample period = "):
            MPCSettings.for_robot(preset("thesis"), bad)


@pytest.mark.parametrize("cls", [StationMPC, RealTimeMPC])
def test_torque_limits_are_checked(thesis, cls):
    for key in ("Gamma_w", "Gamma_t"):
        for bad in (None, 0, 0.0, -1.0, math.inf, math.nan, "4"):
            lim = dict(LIM, **{key: bad})
            with pytest.raises(ControllerError, match=f"torque limit for {key}"):
                cls(thesis, lim)
        lim = dict(LIM)
        del lim[key]
        with pytest.raises(ControllerError, match=f"torque limit for {key}"):
            cls(thesis, lim)


# ---------------------------------------------------------------- the model


def test_discrete_step_is_rk4_on_the_model_with_smoothed_friction(thesis):
    x, u = _state(), np.array([0.7, -0.4])
    for h, sub, kin, eps in ((0.05, 2, 1.2, 0.1), (0.03, 3, 0.5, 0.02), (0.05, 1, 2.0, 0.05)):
        F = nmpc.discrete_step(thesis, h, sub, kin, eps)
        got = np.asarray(F(x, u)).ravel()
        assert np.allclose(got, _rk4(thesis, h, sub, kin, eps)(x, u), rtol=0, atol=1e-12)
    # defaults: no Coulomb friction, eps = 0.05 rad/s
    got = np.asarray(nmpc.discrete_step(thesis, 0.05, 2)(x, u)).ravel()
    assert np.allclose(got, _rk4(thesis, 0.05, 2, 0.0, 1.0)(x, u), rtol=0, atol=1e-12)
    got = np.asarray(nmpc.discrete_step(thesis, 0.05, 2, 1.2)(x, u)).ravel()
    assert np.allclose(got, _rk4(thesis, 0.05, 2, 1.2, 0.05)(x, u), rtol=0, atol=1e-12)


def test_the_smoothed_friction_opposes_the_turn():
    for v in (-0.3, 0.01, 0.2):
        got = float(nmpc._friction(ca.DM(v), 1.5, 0.05))
        assert got == pytest.approx(-1.5 * math.tanh(v / 0.05), rel=1e-14)
        assert got * v < 0


# ---------------------------------------------------------------- the IPOPT plan


def _cost(step, s, q, pw, x0, xr, U):
    """The documented cost of a plan, the states simulated from x0 (single shooting)."""
    qw = q.copy()
    qw[[I["x"], I["y"]]] *= pw
    X = [x0]
    for u in U:
        X.append(step(X[-1], u))
    X = np.array(X)
    dX = X[1:] - xr
    J = s.interval * (np.sum(dX**2 * qw) + s.input_weight * np.sum(U**2))
    return J + s.terminal_factor * np.sum(qw * dX[-1] ** 2), X


def test_ipopt_plan_is_an_optimum_of_the_documented_cost(thesis, capfd):
    """From a tilted, rolling, turning state towards a wheel speed and a hold point at
    half position weight: the plan starts at the estimate, follows the model from
    interval to interval, and no torque change lowers the cost written out here."""
    s = MPCSettings(
        intervals=3,
        interval=0.05,
        substeps=1,
        friction_smoothing=0.1,
        tol=1e-10,
        max_iter=300,
        input_weight=0.05,
        terminal_factor=20.0,
    )
    m = StationMPC(thesis, LIM, 1.0, s)
    x0 = np.zeros(12)
    x0[[I["Omega"], I["theta"], I["phi"], I["psi_dot"], I["x"]]] = [0.5, 0.01, 0.02, 0.2, 0.03]
    xr = np.zeros(12)
    xr[[I["Omega"], I["x"], I["y"]]] = [0.3, 0.05, -0.02]
    sol = m.solve(x0, xr, 0.5)
    assert capfd.readouterr().out == ""  # the solver prints nothing
    assert sol.success and sol.status == "Solve_Succeeded" and sol.iterations > 0
    assert 0.0 <= sol.seconds < 60.0
    step = _rk4(thesis, 0.05, 1, 1.0, 0.1)
    assert sol.states.shape == (4, 12) and sol.inputs.shape == (3, 2)
    assert np.array_equal(sol.states[0], x0)
    for k in range(3):
        assert np.allclose(sol.states[k + 1], step(sol.states[k], sol.inputs[k]), atol=1e-8)
    assert np.array_equal(sol.command, sol.inputs[0])
    q = _weights(s)
    U = sol.inputs
    assert np.all(np.abs(U) < [4.0, 1.0])  # no limit binds here

    def grad(U, pw):
        g = np.zeros(U.shape)
        for idx in np.ndindex(U.shape):
            d = np.zeros(U.shape)
            d[idx] = 1e-5
            g[idx] = (
                _cost(step, s, q, pw, x0, xr, U + d)[0] - _cost(step, s, q, pw, x0, xr, U - d)[0]
            ) / 2e-5
        return g

    g_ref = np.max(np.abs(grad(np.zeros(U.shape), 0.5)))
    assert g_ref > 1e-3  # zero torques are far from optimal
    assert np.max(np.abs(grad(U, 0.5))) < 1e-6 * g_ref
    # the position weight defaults to 1: another optimum
    m.reset()
    full = m.solve(x0, xr)
    assert full.success and np.max(np.abs(full.inputs - U)) > 1e-4
    assert np.max(np.abs(grad(full.inputs, 1.0))) < 1e-6 * g_ref
    assert np.max(np.abs(grad(full.inputs, 0.5))) > 1e-4 * g_ref
    # warm-started from its own plan (shifted, with its multipliers): an optimum again
    again = m.solve(x0, xr)
    assert again.success and np.max(np.abs(grad(again.inputs, 1.0))) < 1e-6 * g_ref


class _FakeSolver:
    """Stands in for the IPOPT solver: records its arguments, returns a given w."""

    def __init__(self, w, status="Solve_Succeeded", success=True):
        self.w, self.status, self.success = w, status, success
        self.kw: list[dict] = []

    def __call__(self, **kw):
        self.kw.append(kw)
        n = len(kw["lbg"])
        return {
            "x": ca.DM(self.w),
            "lam_g": ca.DM(np.arange(n) + 0.5),
            "lam_x": ca.DM(np.arange(self.w.size) - 0.5),
        }

    def stats(self):
        return {"success": self.success, "return_status": self.status, "iter_count": 7}


def test_ipopt_problem_bounds_guess_and_solution_handling(thesis):
    """The bounds handed to IPOPT (torque limits, angle bounds after the first state,
    equality constraints), its parameters, the seeded first guess, the shifted warm start
    with the previous multipliers, and the plan read back from its w."""
    s = MPCSettings(intervals=2, angle_bound=0.3)
    m = StationMPC(thesis, LIM, settings=s)
    n, N = 12, 2
    X = np.arange(n * (N + 1), dtype=float).reshape((n, N + 1), order="F") / 100.0
    U = np.array([[5.0, 0.5], [-0.2, -3.0]])  # beyond the limits: the command is clipped
    w = np.concatenate([X.ravel(order="F"), U.ravel(order="F")])
    fake = _FakeSolver(w)
    m._solver = fake
    x0, xr = _state(3), np.arange(12.0) / 10
    sol = m.solve(x0, xr, 0.25)
    kw = fake.kw[0]
    assert "lam_g0" not in kw and "lam_x0" not in kw
    assert np.array_equal(np.asarray(kw["p"]).ravel(), np.concatenate([x0, xr, [0.25]]))
    assert np.array_equal(kw["lbg"], np.zeros(n * (N + 1))) and np.array_equal(kw["ubg"], kw["lbg"])
    lbx = np.full((n, N + 1), -1e20)
    lbx[[I["theta"], I["phi"]], 1:] = -0.3
    lbu = np.array([[-4.0, -4.0], [-1.0, -1.0]])
    assert np.array_equal(kw["lbx"], np.concatenate([lbx.ravel(order="F"), lbu.ravel(order="F")]))
    assert np.array_equal(kw["ubx"], -kw["lbx"])
    # the first guess: the estimate held, a small seeded torque pattern
    g0 = kw["x0"]
    assert np.array_equal(g0[: n * (N + 1)], np.tile(x0, N + 1))
    pattern = 0.05 * np.array([[4.0], [1.0]]) * np.random.default_rng(0).standard_normal((2, N))
    assert np.allclose(g0[n * (N + 1) :], pattern.ravel(order="F"), rtol=1e-15, atol=0)
    # the plan read back
    assert np.array_equal(sol.states, X.T) and np.array_equal(sol.inputs, U.T)
    assert np.array_equal(sol.command, [4.0, -0.2])
    assert sol.success and sol.status == "Solve_Succeeded" and sol.iterations == 7
    assert 0.0 <= sol.seconds < 60.0
    # the next guess: shifted by one interval, the estimate first; multipliers passed on
    x1 = _state(4)
    m.solve(x1, xr)
    kw = fake.kw[1]
    assert np.asarray(kw["p"]).ravel()[-1] == 1.0
    Xs = np.concatenate([X[:, 1:], X[:, -1:]], axis=1)
    Xs[:, 0] = x1
    Us = np.concatenate([U[:, 1:], U[:, -1:]], axis=1)
    assert np.array_equal(kw["x0"], np.concatenate([Xs.ravel(order="F"), Us.ravel(order="F")]))
    assert np.array_equal(np.asarray(kw["lam_g0"]), np.arange(n * (N + 1)) + 0.5)
    assert np.array_equal(np.asarray(kw["lam_x0"]), np.arange(w.size) - 0.5)
    # an acceptable solve succeeds, another status fails
    fake.status, fake.success = "Solved_To_Acceptable_Level", False
    assert m.solve(x1, xr).success
    fake.status = "Maximum_Iterations_Exceeded"
    assert not m.solve(x1, xr).success
    # a non-finite answer: the torque zeroed (then clipped), the warm start forgotten
    w_bad = w.copy()
    w_bad[[5, n * (N + 1)]] = np.nan  # a state and the first wheel torque
    m._solver = _FakeSolver(w_bad)
    bad = m.solve(x1, xr)
    assert np.array_equal(bad.command, [0.0, -0.2])
    m.solve(x1, xr)
    kw = m._solver.kw[1]
    assert "lam_g0" not in kw and np.array_equal(kw["x0"][: n * (N + 1)], np.tile(x1, N + 1))


def test_reset_forgets_the_warm_start(thesis):
    m = StationMPC(thesis, LIM, settings=MPCSettings(intervals=2))
    X = np.ones((12, 3))
    U = np.ones((2, 2))
    m._solver = _FakeSolver(np.concatenate([X.ravel(), U.ravel()]))
    m.solve(np.zeros(12), np.zeros(12))
    m.reset()
    m.solve(np.zeros(12), np.zeros(12))
    kw = m._solver.kw[1]
    assert "lam_g0" not in kw and "lam_x0" not in kw
    assert np.array_equal(kw["x0"][:36], np.zeros(36))


# ---------------------------------------------------------------- one Gauss-Newton step


def _jac(F, x, u, d=1e-6):
    A = np.column_stack([(F(x + e, u) - F(x - e, u)) / (2 * d) for e in np.eye(12) * d])
    B = np.column_stack([(F(x, u + e) - F(x, u - e)) / (2 * d) for e in np.eye(2) * d])
    return A, B


def test_gauss_newton_step_is_the_bounded_least_squares_step(thesis):
    """One step from a plan that does not fit the model (gaps) nor the estimate: the
    linearised dynamics (finite differences of the RK4 written here), the weighted
    residuals of the documented cost at half position weight, and the torque limits give
    a bounded linear least-squares problem in the torque corrections, solved by scipy's
    BVLS; the step's plan is that solution, clipped, and the model's linear response."""
    s = MPCSettings(
        intervals=3,
        interval=0.05,
        substeps=2,
        friction_smoothing=0.1,
        input_weight=0.02,
        terminal_factor=5.0,
    )
    lim = {"Gamma_w": 4.0, "Gamma_t": 0.05}
    r = RealTimeMPC(thesis, lim, 1.0, s)
    n, N, pw = 12, 3, 0.5
    rng = np.random.default_rng(5)
    Xb = np.column_stack([_state(6) * (1 + 0.1 * k) for k in range(N + 1)])
    Ub = np.array([[0.3, -0.2, 0.1], [0.04, -0.01, 0.02]])
    x_hat = Xb[:, 0] + 0.01 * rng.standard_normal(n)
    xr = np.zeros(n)
    xr[[I["Omega"], I["x"], I["y"]]] = [1.0, 0.1, -0.05]
    got = r._gauss_newton(x_hat, xr, pw, Xb, Ub)
    assert got is not None
    X, U, du = got
    # the problem, assembled independently
    F = _rk4(thesis, 0.05, 2, 1.0, 0.1)
    AB = [_jac(F, Xb[:, k], Ub[:, k]) for k in range(N)]
    gaps = [F(Xb[:, k], Ub[:, k]) - Xb[:, k + 1] for k in range(N)]

    def response(dx0, dU, with_gaps):
        dx, out = dx0, []
        for k in range(N):
            A, B = AB[k]
            dx = A @ dx + B @ dU[2 * k : 2 * k + 2] + (gaps[k] if with_gaps else 0.0)
            out.append(dx)
        return np.concatenate(out)

    G = np.column_stack([response(np.zeros(n), e, False) for e in np.eye(2 * N)])
    c = response(x_hat - Xb[:, 0], np.zeros(2 * N), True)
    q = _weights(s)
    q[[I["x"], I["y"]]] *= pw
    W = np.tile(s.interval * q, N)
    W[-n:] += s.terminal_factor * q
    e = (Xb[:, 1:] - xr[:, None]).ravel(order="F") + c
    rw = s.interval * s.input_weight
    Uf = Ub.ravel(order="F")
    M = np.vstack([np.sqrt(W)[:, None] * G, math.sqrt(rw) * np.eye(2 * N)])
    b = np.concatenate([-np.sqrt(W) * e, -math.sqrt(rw) * Uf])
    lims = np.tile([4.0, 0.05], N)
    ls = lsq_linear(M, b, bounds=(-lims - Uf, lims - Uf), method="bvls", tol=1e-14)
    dU = ls.x
    assert np.any(np.isclose(np.abs(Uf + dU), 0.05, atol=1e-9))  # a limit binds
    assert np.allclose(U, np.clip(Uf + dU, -lims, lims).reshape((2, N), order="F"), atol=1e-6)
    assert du == pytest.approx(np.max(np.abs(dU)), abs=1e-6)
    assert np.array_equal(X[:, 0], x_hat)
    dX = (G @ dU + c).reshape((N, n)).T
    assert np.allclose(X[:, 1:], Xb[:, 1:] + dX, atol=1e-6)
    # a plan the model cannot follow (non-finite) gives no step
    Xn = Xb.copy()
    Xn[I["phi"], 1] = np.inf
    with np.errstate(all="ignore"):
        assert r._gauss_newton(x_hat, xr, pw, Xn, Ub) is None
        x_bad = x_hat.copy()
        x_bad[I["phi"]] = np.nan
        assert r._gauss_newton(x_bad, xr, pw, Xb, Ub) is None


# ---------------------------------------------------------------- real-time logic


def _rt(thesis, **kw):
    s = MPCSettings(intervals=3, interval=0.05, substeps=1, **kw)
    return RealTimeMPC(thesis, LIM, 1.0, s)


def test_iterations_are_damped_and_stop_at_the_tolerance(thesis, monkeypatch):
    """Each iteration moves the plan a fraction ``rti_damping`` of the Gauss-Newton step
    (the first state stays the estimate) and stops once that fraction of the largest
    torque correction is at most ``rti_tolerance``."""
    r = _rt(thesis, rti_damping=0.5, rti_tolerance=0.25)
    seen, dus = [], [3.0, 1.0, 0.5, 0.1]

    def fake_step(x_hat, xr, pw, X, U):
        seen.append((X.copy(), U.copy()))
        return X + 2.0, U + 4.0, dus[len(seen) - 1]

    monkeypatch.setattr(r, "_gauss_newton", fake_step)
    x_hat = np.full(12, -7.0)
    Xb, Ub = np.zeros((12, 4)), np.zeros((2, 3))
    X, U, it, ok = r._iterate(x_hat, np.zeros(12), 1.0, Xb, Ub, 10)
    assert (it, ok) == (3, True)  # 0.5 * 0.5 = 0.25: at the tolerance
    assert np.array_equal(X[:, 0], x_hat) and np.allclose(X[:, 1:], 3.0)
    assert np.allclose(U, 6.0)
    assert np.array_equal(seen[1][0][:, 0], x_hat) and np.allclose(seen[1][0][:, 1:], 1.0)
    assert np.allclose(seen[1][1], 2.0) and np.allclose(seen[2][1], 4.0)
    seen.clear()
    X, U, it, ok = r._iterate(x_hat, np.zeros(12), 1.0, Xb, Ub, 2)
    assert (it, ok) == (2, False) and len(seen) == 2 and np.allclose(U, 4.0)
    seen.clear()
    monkeypatch.setattr(r, "_gauss_newton", lambda *a: None)
    assert r._iterate(x_hat, np.zeros(12), 1.0, Xb, Ub, 3) is None


def _sol(u, success=True):
    return MPCSolution(
        command=np.array(u, float),
        states=np.full((4, 12), 0.5),
        inputs=np.tile(u, (3, 1)).astype(float),
        seconds=-1.0,
        success=success,
        status="Solve_Succeeded" if success else "Infeasible_Problem_Detected",
        iterations=9,
    )


class _FakeExact:
    def __init__(self, sols):
        self.sols, self.calls, self.resets = list(sols), [], 0

    def solve(self, x_hat, x_ref, pw):
        self.calls.append((np.array(x_hat), np.array(x_ref), pw))
        return self.sols.pop(0)

    def reset(self):
        self.resets += 1


def test_real_time_calls_cold_start_warm_steps_and_fall_back(thesis, monkeypatch):
    """No plan: Gauss-Newton from the estimate held and the seeded torques, up to
    ``max_iter`` steps; a converged first plan is kept and its first torque returned.
    Then one call iterates from the plan shifted by one interval, up to
    ``rti_iterations`` steps; a step that is not finite plans afresh. A first plan that
    does not converge is solved by IPOPT (counted), and kept only if IPOPT succeeds."""
    r = _rt(thesis, max_iter=17, rti_iterations=1)
    calls = []
    plans = []

    def fake_iterate(x_hat, xr, pw, Xb, Ub, iterations):
        calls.append((Xb.copy(), Ub.copy(), iterations, pw))
        return plans.pop(0)

    monkeypatch.setattr(r, "_iterate", fake_iterate)
    x_hat, xr = _state(7), np.zeros(12)
    X1 = np.arange(48.0).reshape(12, 4)
    U1 = np.arange(6.0).reshape(2, 3) / 10
    plans.append((X1, U1, 5, True))
    a = r.solve(x_hat, xr, 0.5)
    Xb, Ub, its, pw = calls[0]
    assert its == 17 and pw == 0.5
    assert np.array_equal(Xb, np.tile(x_hat[:, None], (1, 4)))
    seeded = 0.05 * np.array([[4.0], [1.0]]) * np.random.default_rng(0).standard_normal((2, 3))
    assert np.allclose(Ub, seeded, rtol=1e-15, atol=0)
    assert a.success and a.status == "Gauss-Newton converged" and a.iterations == 5
    assert np.array_equal(a.command, U1[:, 0]) and np.array_equal(a.states, X1.T)
    assert np.array_equal(a.inputs, U1.T) and 0.0 <= a.seconds < 60.0
    assert r.cold_starts == 1 and r.ipopt_solves == 0 and r.iterations == [5]
    # a warm call: the plan shifted by one interval, rti_iterations steps
    X2, U2 = X1 + 1.0, U1 + 1.0
    plans.append((X2, U2, 1, False))
    b = r.solve(x_hat, xr)
    Xb, Ub, its, pw = calls[1]
    assert its == 1 and pw == 1.0
    assert np.array_equal(Xb, np.concatenate([X1[:, 1:], X1[:, 3:]], axis=1))
    assert np.array_equal(Ub, np.concatenate([U1[:, 1:], U1[:, 2:]], axis=1))
    assert b.success and b.status == "real-time iteration" and b.iterations == 1
    assert np.array_equal(b.command, U2[:, 0]) and np.array_equal(b.states, X2.T)
    assert 0.0 <= b.seconds < 60.0 and r.cold_starts == 1 and r.iterations == [5, 1]
    # the next warm call starts from the plan just made
    plans.append((X1, U1, 2, False))
    r.solve(x_hat, xr)
    assert np.array_equal(calls[2][0][:, 0], X2[:, 1])
    # a non-finite warm step: a cold start
    plans.extend([None, (X1, U1, 4, True)])
    c = r.solve(x_hat, xr)
    assert r.cold_starts == 2 and calls[4][2] == 17 and c.status == "Gauss-Newton converged"
    assert np.array_equal(calls[4][0], np.tile(x_hat[:, None], (1, 4)))
    # the cold plan does not converge: IPOPT, which fails (nothing kept), then succeeds
    exact = _FakeExact([_sol([0.1, 0.2], success=False), _sol([0.3, 0.4])])
    r._exact = exact
    r.reset()
    assert exact.resets == 1
    plans.append((X1, U1, 17, False))
    d = r.solve(x_hat, xr, 0.25)
    assert r.ipopt_solves == 1 and not d.success and 0.0 <= d.seconds < 60.0
    assert exact.calls[0][2] == 0.25 and np.array_equal(exact.calls[0][0], x_hat)
    plans.append(None)  # the next call plans from scratch again
    e = r.solve(x_hat, xr)
    assert r.cold_starts == 4 and r.ipopt_solves == 2 and e.success
    assert np.array_equal(e.command, [0.3, 0.4]) and 0.0 <= e.seconds < 60.0
    # and IPOPT's plan is the warm start of the next call
    plans.append((X1, U1, 1, False))
    r.solve(x_hat, xr)
    assert np.allclose(calls[-1][0], 0.5) and np.allclose(calls[-1][1][0], 0.3)
    assert r.cold_starts == 4
    # a non-finite warm step whose fresh plan fails too: the old plan is dropped all the
    # same (and IPOPT's warm start), so the next call plans afresh again
    exact.sols.append(_sol([0.0, 0.0], success=False))
    resets = exact.resets
    plans.extend([None, (X1, U1, 17, False)])
    f = r.solve(x_hat, xr)
    assert not f.success and exact.resets == resets + 1 and r.cold_starts == 5
    plans.append((X1, U1, 3, True))
    r.solve(x_hat, xr)
    assert r.cold_starts == 6 and calls[-1][2] == 17


def test_exact_solver_is_built_once_and_reset_with_the_plan(thesis):
    r = _rt(thesis)
    r.reset()  # nothing built yet: nothing to reset
    assert r._exact is None
    e = r.exact
    assert isinstance(e, StationMPC) and r.exact is e and e.N == 3
    e._w = np.zeros(3)
    r.reset()
    assert e._w is None


def test_a_step_with_nothing_to_minimise_changes_nothing(thesis):
    """Every weight zero: the quadratic program has a zero Hessian and gradient, which
    DAQP reports as a failure; the step is then zero, not an exception."""
    s = MPCSettings(intervals=2, interval=0.05, substeps=1, state_weights={}, input_weight=0.0)
    r = RealTimeMPC(thesis, LIM, 0.0, s)
    x = _state(8)
    Xb = np.tile(x[:, None], (1, 3))
    Ub = np.array([[0.1, 0.2], [0.0, -0.1]])
    X, U, du = r._gauss_newton(x, np.zeros(12), 1.0, Xb, Ub)
    assert du == 0.0 and np.array_equal(U, Ub) and np.array_equal(X[:, 0], x)


# ---------------------------------------------------------------- steps and compiling


def test_each_controller_uses_the_step_it_is_given(thesis):
    """StationMPC keeps the step of its settings (the friction smoothing included) and the
    real-time controller linearises the same one; both default to no Coulomb friction."""
    s = MPCSettings(intervals=2, interval=0.04, substeps=1, friction_smoothing=0.1)
    x, u = _state(2), np.array([0.3, 0.2])
    X = np.column_stack([x, 0.9 * x])
    U = np.column_stack([u, -u])
    for kin in (None, 1.3):
        args = () if kin is None else (kin,)
        ref = _rk4(thesis, 0.04, 1, kin or 0.0, 0.1)
        m = StationMPC(thesis, LIM, *args, settings=s)
        assert m.settings is s and m.params is thesis and m.n == 12 and m.N == 2
        assert np.array_equal(m.limits, [4.0, 1.0])
        assert np.allclose(np.asarray(m.step_function(x, u)).ravel(), ref(x, u), atol=1e-12)
        r = RealTimeMPC(thesis, LIM, *args, settings=s)
        assert r.settings is s and np.array_equal(r.limits, [4.0, 1.0])
        Fv = np.asarray(r._lin(X, U)[0])
        assert np.allclose(Fv[:, 0], ref(X[:, 0], U[:, 0]), atol=1e-12)
        assert np.allclose(Fv[:, 1], ref(X[:, 1], U[:, 1]), atol=1e-12)
        assert r.exact is r.exact and r.exact.settings is s
        assert np.allclose(np.asarray(r.exact.step_function(x, u)).ravel(), ref(x, u), atol=1e-12)


def test_linearisation_compiles_only_when_asked(thesis, monkeypatch):
    calls = []

    def fake(fn, build=True):
        calls.append(build)
        return fn

    monkeypatch.setattr(nmpc, "compiled_function", fake)
    # intervals no other test uses, so the cached linearisations are not reused
    RealTimeMPC(thesis, LIM, settings=MPCSettings(intervals=2, interval=0.0123))
    assert calls == []
    RealTimeMPC(thesis, LIM, settings=MPCSettings(intervals=2, interval=0.0124, compiled=True))
    assert calls == [True]
    RealTimeMPC(thesis, LIM, settings=MPCSettings(intervals=2, interval=0.0125, compiled="cached"))
    assert calls == [True, False]
