"""Nonlinear model predictive control of the unicycle at rest (station keeping).

At zero wheel speed the linear model of A.14 loses every roll coupling (they are all
proportional to the wheel speed), so no linear controller can hold roll. The fully
nonlinear model keeps a second-order path: rolling the wheel while the frame yaws
accelerates the contact point sideways, under the falling mass (a cyclist's track
stand). :class:`StationMPC` looks for such manoeuvres online: at each call it solves a
finite-horizon optimal control problem on the exact rigid-body model of
:func:`unicyclist.mechanics.casadi_model.full_rhs_casadi`, by direct multiple shooting
with IPOPT, and returns the first command.

Problem (one solve)::

    min   sum_k  |x_k+1 - x_ref|_Q^2 dt + |u_k|_R^2 dt  +  |x_N - x_ref|_{Q_N}^2
    s.t.  x_0 = x_hat,   x_k+1 = RK4(f, x_k, u_k, dt)  (``substeps`` per interval),
          |Gamma_w| <= limit_w,  |Gamma_t| <= limit_t,  |theta|, |phi| <= angle bound,

``u = (Gamma_w, Gamma_t)`` motor torques held over each interval ``dt``, ``f`` the full
model with the yaw friction of the plant: viscous ``f_psi`` exactly, the Coulomb level
smoothed as ``-F_k tanh(psi_dot / eps)`` (the optimiser needs a smooth model; stiction is
not modelled). The reference ``x_ref`` holds the wheel speed (zero when holding) and the
contact point; heading, wheel and turntable angles are free. Each solve is warm-started
from the previous solution shifted by one interval.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from unicyclist.errors import ControllerError
from unicyclist.mechanics.casadi_codegen import compiled as compiled_function
from unicyclist.mechanics.casadi_model import full_rhs_casadi
from unicyclist.mechanics.models import NONLINEAR_STATES, param_vector
from unicyclist.params import Parameters

__all__ = ["MPCSettings", "MPCSolution", "StationMPC", "discrete_step"]

Array = NDArray[np.float64]

_I = {n: i for i, n in enumerate(NONLINEAR_STATES)}


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, weights and solver settings of :class:`StationMPC`."""

    intervals: int = 30
    """Number of control intervals N of the horizon."""
    interval: float = 0.05
    """Length dt of one control interval, s (the horizon is N dt)."""
    substeps: int = 2
    """Runge-Kutta steps per interval in the prediction."""
    friction_smoothing: float = 0.05
    """eps of the smoothed Coulomb friction -F_k tanh(psi_dot / eps), rad/s."""
    angle_bound: float = math.radians(40.0)
    """Bound on |theta| and |phi| along the prediction, rad."""
    state_weights: dict[str, float] = field(
        default_factory=lambda: {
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
    )
    """Q: diagonal weights per state name (absent: 0)."""
    input_weight: float = 0.01
    """R: weight of each motor torque, per (N m)^2."""
    terminal_factor: float = 100.0
    """Q_N = terminal_factor Q."""
    max_iter: int = 100
    """Iterations of a solve to convergence (IPOPT, or Gauss-Newton for a first plan)."""
    rti_iterations: int = 4
    """Most Gauss-Newton steps per real-time call (more only while the torque correction
    exceeds ``rti_tolerance``)."""
    rti_tolerance: float = 0.05
    """Largest torque correction (N m) at which a real-time call stops iterating."""
    rti_damping: float = 0.7
    """Fraction of each Gauss-Newton step taken. Full steps alternate between two plans
    here (roll answers the torques only at second order, which the Gauss-Newton model
    of the cost misses); damped steps converge to an optimum of the exact problem."""
    tol: float = 1e-5
    """IPOPT convergence tolerance."""
    compiled: bool | str = False
    """Compile the real-time iteration's linearisation and the filter's step to C with the
    system's C compiler (:mod:`unicyclist.mechanics.casadi_codegen`): several times
    faster per step; the first compile per robot takes about a minute, then the library
    is reused from the cache. ``"cached"``: use a library already in the cache, else
    interpret."""

    @classmethod
    def for_robot(cls, params: Parameters, sample_period: float, **kw: Any) -> MPCSettings:
        """Settings whose interval suits the robot: a fifth of its pendulum time
        ``sqrt(h / g)`` (``h`` the height of the frame's and turntable's centre of mass
        above the axle), rounded to whole sample periods (0.05 s for the thesis robot).
        A smaller robot falls faster and needs a finer plan; the horizon keeps its
        number of intervals. ``kw`` sets any other field.

        Raises
        ------
        ControllerError
            If the sample period is not positive.
        """
        if not (math.isfinite(sample_period) and sample_period > 0):
            raise ControllerError(f"sample period = {sample_period!r} s must be positive")
        h = (params.m_f * params.r_f + params.m_t * params.l_t) / (params.m_f + params.m_t)
        tau = math.sqrt(max(h, 1e-6) / params.g)
        k = max(1, round(tau / 5.0 / sample_period))
        kw.setdefault("interval", k * sample_period)
        return cls(**kw)

    def __post_init__(self) -> None:
        if not (isinstance(self.intervals, int) and self.intervals >= 1):
            raise ControllerError(f"MPC intervals = {self.intervals!r} must be a positive integer")
        if self.compiled not in (True, False, "cached"):
            raise ControllerError(
                f"MPC compiled = {self.compiled!r}: expected true, false or 'cached'"
            )
        if not (isinstance(self.rti_damping, int | float) and 0 < self.rti_damping <= 1):
            raise ControllerError(f"MPC rti_damping = {self.rti_damping!r} must be in (0, 1]")
        if not (isinstance(self.rti_iterations, int) and self.rti_iterations >= 1):
            raise ControllerError(
                f"MPC rti_iterations = {self.rti_iterations!r} must be a positive integer"
            )
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ControllerError(f"MPC max_iter = {self.max_iter!r} must be a positive integer")
        for k in (
            "interval",
            "friction_smoothing",
            "angle_bound",
            "terminal_factor",
            "rti_tolerance",
            "tol",
        ):
            v = getattr(self, k)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ControllerError(f"MPC {k} = {v!r} must be a positive number")
        w = self.input_weight
        if not (isinstance(w, int | float) and math.isfinite(w) and w >= 0):
            raise ControllerError(f"MPC input_weight = {w!r} must be a number >= 0")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ControllerError(f"MPC substeps = {self.substeps!r} must be a positive integer")
        for k, v in self.state_weights.items():
            if k not in _I:
                raise ControllerError(f"MPC state weight {k!r} is not one of {NONLINEAR_STATES}")
            if not (math.isfinite(v) and v >= 0):
                raise ControllerError(f"MPC state weight {k!r} = {v!r} must be >= 0")


@dataclass
class MPCSolution:
    """The result of one solve."""

    command: Array
    """First motor torques (Gamma_w, Gamma_t), N m."""
    states: Array
    """Predicted states (N + 1, 12)."""
    inputs: Array
    """Planned torques (N, 2)."""
    seconds: float
    """Wall time of the solve."""
    success: bool
    status: str
    iterations: int


def _limits(limits: dict[str, float]) -> Array:
    lim = []
    for k in ("Gamma_w", "Gamma_t"):
        v = limits.get(k)
        if v is None or not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ControllerError(f"MPC needs a positive finite torque limit for {k}, got {v!r}")
        lim.append(float(v))
    return np.array(lim)


def _friction(psi_dot: Any, kinematic: float, eps: float) -> Any:
    return -kinematic * ca.tanh(psi_dot / eps)


def discrete_step(
    params: Parameters, h: float, substeps: int, kinematic: float = 0.0, eps: float = 0.05
) -> Any:
    """CasADi function ``F(x, u) -> x+``: the full model over ``h`` seconds, RK4.

    ``u`` holds the two motor torques; the yaw torque at the contact is the smoothed
    Coulomb friction of level ``kinematic`` (N m).
    """
    f = full_rhs_casadi()
    p = param_vector(params)
    x = ca.SX.sym("x", len(NONLINEAR_STATES))
    u = ca.SX.sym("u", 2)

    def rhs(xx: Any) -> Any:
        uf = ca.vertcat(u, _friction(xx[_I["psi_dot"]], kinematic, eps))
        return f(xx, uf, p)

    s = h / substeps
    xs = x
    for _ in range(substeps):
        k1 = rhs(xs)
        k2 = rhs(xs + s / 2 * k1)
        k3 = rhs(xs + s / 2 * k2)
        k4 = rhs(xs + s * k3)
        xs = xs + s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("step", [x, u], [xs], ["x", "u"], ["x_next"])


class StationMPC:
    """Full-state nonlinear MPC on the exact model (see the module docstring).

    Parameters
    ----------
    params
        The robot.
    limits
        Motor torque limits ``{"Gamma_w": ..., "Gamma_t": ...}``, N m (motor side).
    kinematic_friction
        Coulomb yaw friction level known to the controller, N m at the contact.
    settings
        Horizon, weights and solver settings.

    Raises
    ------
    ControllerError
        If a limit is missing or not positive.

    References
    ----------
    Thesis chapter 7 (station keeping named as the open problem), appendix 1 (the model).
    """

    def __init__(
        self,
        params: Parameters,
        limits: dict[str, float],
        kinematic_friction: float = 0.0,
        settings: MPCSettings | None = None,
    ) -> None:
        s = settings or MPCSettings()
        self.settings = s
        self.params = params
        self.limits = _limits(limits)
        n, N = len(NONLINEAR_STATES), s.intervals
        self.n, self.N = n, N
        F = discrete_step(params, s.interval, s.substeps, kinematic_friction, s.friction_smoothing)
        self.step_function = F
        q = np.zeros(n)
        for k, v in s.state_weights.items():
            q[_I[k]] = v
        X = ca.MX.sym("X", n, N + 1)
        U = ca.MX.sym("U", 2, N)
        P = ca.MX.sym("P", n + n + 1)  # x_hat, x_ref, position weight scale
        x0, xr = P[:n], P[n : 2 * n]
        qw: Any = ca.MX(q)
        for k in ("x", "y"):
            qw[_I[k]] = q[_I[k]] * P[2 * n]
        Fm = F.map(N)
        gaps = Fm(X[:, :N], U) - X[:, 1:]
        dX = X[:, 1:] - ca.repmat(xr, 1, N)
        J = s.interval * (ca.sum2(ca.mtimes(qw.T, dX**2)) + s.input_weight * ca.sumsqr(U))
        dN = X[:, N] - xr
        J += s.terminal_factor * ca.dot(qw * dN, dN)
        g = ca.vertcat(X[:, 0] - x0, ca.vec(gaps))
        w = ca.vertcat(ca.vec(X), ca.vec(U))
        nlp: Any = {"x": w, "f": J, "g": g, "p": P}
        opts: Any = {
            "print_time": False,
            "expand": False,
            "ipopt": {
                "print_level": 0,
                "max_iter": s.max_iter,
                "tol": s.tol,
                "acceptable_tol": 1e-3,
                "acceptable_iter": 5,
                "warm_start_init_point": "yes",
                "mu_init": 1e-3,
                "sb": "yes",
            },
        }
        self._solver = ca.nlpsol("station_mpc", "ipopt", nlp, opts)
        big = 1e20
        lbx = np.full((n, N + 1), -big)
        ubx = np.full((n, N + 1), big)
        for k in ("theta", "phi"):
            lbx[_I[k], 1:] = -s.angle_bound
            ubx[_I[k], 1:] = s.angle_bound
        lbu = np.tile(-self.limits[:, None], (1, N))
        ubu = np.tile(self.limits[:, None], (1, N))
        self._lbw = np.concatenate([lbx.ravel(order="F"), lbu.ravel(order="F")])
        self._ubw = np.concatenate([ubx.ravel(order="F"), ubu.ravel(order="F")])
        self._ng = n * (N + 1)
        self._w: Array | None = None
        self._lam_g: Array | None = None
        self._lam_x: Array | None = None

    def reset(self) -> None:
        """Forget the warm start."""
        self._w = None
        self._lam_g = None
        self._lam_x = None

    def _initial_guess(self, x0: Array) -> Array:
        n, N = self.n, self.N
        if self._w is None:
            X = np.tile(x0[:, None], (1, N + 1))
            # a small seeded torque pattern: at rest the problem is symmetric and
            # zero torques are a stationary point of the cost (roll answers torques
            # only at second order)
            rng = np.random.default_rng(0)
            U = 0.05 * self.limits[:, None] * rng.standard_normal((2, N))
        else:
            w = self._w
            X = w[: n * (N + 1)].reshape((n, N + 1), order="F")
            U = w[n * (N + 1) :].reshape((2, N), order="F")
            X = np.concatenate([X[:, 1:], X[:, -1:]], axis=1)
            U = np.concatenate([U[:, 1:], U[:, -1:]], axis=1)
            X[:, 0] = x0
        return np.concatenate([X.ravel(order="F"), U.ravel(order="F")])

    def solve(self, x_hat: Array, x_ref: Array, position_weight: float = 1.0) -> MPCSolution:
        """Solve from the estimated state ``x_hat`` towards ``x_ref`` (both 12 states).

        Only the weighted entries of ``x_ref`` matter (wheel speed, contact point, and
        zeros for the angles and rates). ``position_weight`` scales the weights of the
        contact point (0 while riding).
        """
        n, N = self.n, self.N
        x_hat = np.asarray(x_hat, float)
        w0 = self._initial_guess(x_hat)
        kw: dict[str, Any] = {}
        if self._lam_g is not None:
            kw = {"lam_g0": self._lam_g, "lam_x0": self._lam_x}
        t0 = time.perf_counter()
        r = self._solver(
            x0=w0,
            p=np.concatenate([x_hat, np.asarray(x_ref, float), [position_weight]]),
            lbx=self._lbw,
            ubx=self._ubw,
            lbg=np.zeros(self._ng),
            ubg=np.zeros(self._ng),
            **kw,
        )
        dt = time.perf_counter() - t0
        st = self._solver.stats()
        w = np.asarray(r["x"]).ravel()
        ok = bool(st["success"]) or st["return_status"] == "Solved_To_Acceptable_Level"
        X = w[: n * (N + 1)].reshape((n, N + 1), order="F")
        U = w[n * (N + 1) :].reshape((2, N), order="F")
        if np.all(np.isfinite(w)):
            self._w = w
            self._lam_g = np.asarray(r["lam_g"]).ravel()
            self._lam_x = np.asarray(r["lam_x"]).ravel()
        else:
            self.reset()
        u0 = np.clip(np.nan_to_num(U[:, 0]), -self.limits, self.limits)
        return MPCSolution(
            command=u0,
            states=X.T.copy(),
            inputs=U.T.copy(),
            seconds=dt,
            success=ok,
            status=str(st["return_status"]),
            iterations=int(st["iter_count"]),
        )


@cache
def _linearisation(
    params: Parameters,
    h: float,
    substeps: int,
    kinematic: float,
    eps: float,
    compiled: bool | str,
) -> Any:
    """``(x, u) -> (F, dF/dx, dF/du)`` of one interval; compiled once per process when
    ``compiled``."""
    F = discrete_step(params, h, substeps, kinematic, eps)
    x = ca.SX.sym("x", len(NONLINEAR_STATES))
    u = ca.SX.sym("u", 2)
    xn = F(x, u)
    fn = ca.Function("station_lin", [x, u], [xn, ca.jacobian(xn, x), ca.jacobian(xn, u)])
    return compiled_function(fn, build=compiled is True) if compiled else fn


class RealTimeMPC:
    """The same optimal control problem by Gauss-Newton iterations (real-time iteration).

    The standard real-time approximation of nonlinear MPC: instead of solving each
    problem to convergence by IPOPT, every call takes Gauss-Newton steps of the multiple
    shooting problem from the previous plan shifted by one interval. The model is
    linearised along the plan (CasADi Jacobians ``A_k``, ``B_k`` and the shooting gaps
    ``d_k = F(X_k, U_k) - X_k+1``), the state corrections are condensed onto the torque
    corrections, ``dX = G dU + c``, and the box-constrained quadratic program in the 2N
    torques is solved by DAQP (a dual active-set solver for dense problems). The cost is :class:`StationMPC`'s; its least-squares
    form makes the Gauss-Newton Hessian ``G^T Q G + R`` free of second derivatives of
    the dynamics.

    One step per call is the classical scheme. When the step is large (the largest
    torque correction above ``settings.rti_tolerance``: the plan no longer fits the
    state, as after a saturated transient) the call iterates again from the corrected
    plan, up to ``settings.rti_iterations`` steps, so the plan is not lost. The first
    plan (and any plan after a non-finite step) comes from up to ``settings.max_iter``
    Gauss-Newton iterations from a small seeded torque pattern (at rest the problem is
    symmetric and zero torques are a stationary point); only if these fail to converge
    is IPOPT (:class:`StationMPC`) called.

    Parameters are those of :class:`StationMPC`.

    References
    ----------
    M. Diehl, H. G. Bock, J. P. Schloeder, "A real-time iteration scheme for nonlinear
    optimization in optimal feedback control", SIAM J. Control Optim. 43(5), 2005.
    D. Arnström, A. Bemporad, D. Axehill, "A dual active-set solver for embedded quadratic
    programming using recursive LDL^T updates", IEEE Trans. Autom. Control 67(8), 2022.
    """

    def __init__(
        self,
        params: Parameters,
        limits: dict[str, float],
        kinematic_friction: float = 0.0,
        settings: MPCSettings | None = None,
    ) -> None:
        s = settings or MPCSettings()
        self.settings = s
        self._exact_args = (params, limits, kinematic_friction, s)
        self._exact: StationMPC | None = None
        self.limits = _limits(limits)
        n, N = len(NONLINEAR_STATES), s.intervals
        self.n, self.N = n, N
        self._lin = _linearisation(
            params,
            s.interval,
            s.substeps,
            float(kinematic_friction),
            s.friction_smoothing,
            s.compiled,
        ).map(N)
        q = np.zeros(n)
        for k, v in s.state_weights.items():
            q[_I[k]] = v
        W = np.tile(s.interval * q, (N, 1))
        W[-1] += s.terminal_factor * q
        self._W = W  # (N, n) weights of X_1 .. X_N
        self._r = s.interval * s.input_weight
        nu = 2 * N
        self._qp = ca.conic(
            "station_qp",
            "daqp",
            {"h": ca.Sparsity.dense(nu, nu), "a": ca.Sparsity(0, nu)},
            {"error_on_fail": False},
        )
        self._lim = np.tile(self.limits, N)
        self._X: Array | None = None
        self._U: Array | None = None
        self.cold_starts = 0
        self.ipopt_solves = 0
        self.iterations: list[int] = []

    @property
    def exact(self) -> StationMPC:
        """The IPOPT formulation of the same problem (built on first use)."""
        if self._exact is None:
            self._exact = StationMPC(*self._exact_args)
        return self._exact

    def reset(self) -> None:
        """Forget the plan (the next call plans from scratch)."""
        self._X = None
        self._U = None
        if self._exact is not None:
            self._exact.reset()

    def _gauss_newton(
        self, x_hat: Array, xr: Array, pw: float, Xb: Array, Ub: Array
    ) -> tuple[Array, Array, float] | None:
        """One Gauss-Newton step from the plan ``(Xb, Ub)``; the new plan and the largest
        torque correction, or None if the step is not finite."""
        n, N = self.n, self.N
        Fm, Am, Bm = self._lin(Xb[:, :N], Ub)
        Fv = np.asarray(Fm)
        A = np.asarray(Am).reshape(n, n, N, order="F").transpose(2, 0, 1)  # [A_0 .. A_N-1]
        B = np.asarray(Bm).reshape(n, 2, N, order="F").transpose(2, 0, 1)
        d = Fv - Xb[:, 1:]  # shooting gaps
        # dX_k+1 = A_k dX_k + B_k dU_k + d_k, dX_0 = x_hat - X_0  ->  dX = G dU + c
        G = np.zeros((N, n, 2 * N))
        c = np.zeros((N, n))
        G[0, :, 0:2] = B[0]
        c[0] = A[0] @ (x_hat - Xb[:, 0]) + d[:, 0]
        for k in range(1, N):
            G[k, :, : 2 * k] = A[k] @ G[k - 1, :, : 2 * k]
            G[k, :, 2 * k : 2 * k + 2] = B[k]
            c[k] = A[k] @ c[k - 1] + d[:, k]
        if not np.all(np.isfinite(G)) or not np.all(np.isfinite(c)):
            return None
        e = (Xb[:, 1:] - xr[:, None]).T + c  # (N, n) residual at dU = 0
        Wt = self._W.copy()
        Wt[:, [_I["x"], _I["y"]]] *= pw
        Gf = G.reshape(N * n, 2 * N)
        WG = Wt.reshape(-1)[:, None] * Gf
        Uf = Ub.ravel(order="F")
        H = Gf.T @ WG
        H[np.diag_indices_from(H)] += self._r
        g = WG.T @ e.reshape(-1) + self._r * Uf
        lim = self._lim
        r = self._qp(
            h=H,
            g=g,
            lbx=-lim - Uf,
            ubx=lim - Uf,
            a=np.zeros((0, 2 * N)),
            lba=np.zeros(0),
            uba=np.zeros(0),
        )
        dU = np.asarray(r["x"]).ravel()
        if not np.all(np.isfinite(dU)):
            return None
        U = np.clip(
            (Uf + dU).reshape((2, N), order="F"), -self.limits[:, None], self.limits[:, None]
        )
        dX = (Gf @ dU).reshape(N, n) + c
        X = np.concatenate([x_hat[:, None], Xb[:, 1:] + dX.T], axis=1)
        return X, U, float(np.max(np.abs(dU)))

    def _iterate(
        self, x_hat: Array, xr: Array, pw: float, Xb: Array, Ub: Array, iterations: int
    ) -> tuple[Array, Array, int, bool] | None:
        tol = self.settings.rti_tolerance
        a = self.settings.rti_damping
        X, U = Xb, Ub
        for it in range(1, iterations + 1):
            with np.errstate(over="ignore", invalid="ignore"):  # non-finite: checked
                step = self._gauss_newton(x_hat, xr, pw, X, U)
            if step is None:
                return None
            Xn, Un, du = step
            X = X + a * (Xn - X)
            X[:, 0] = x_hat
            U = U + a * (Un - U)
            if a * du <= tol:
                return X, U, it, True
        return X, U, iterations, False

    def _cold(self, x_hat: Array, x_ref: Array, position_weight: float) -> MPCSolution:
        """Plan from scratch: Gauss-Newton from a seeded torque pattern, IPOPT if that
        does not converge."""
        self.cold_starts += 1
        t0 = time.perf_counter()
        N = self.N
        rng = np.random.default_rng(0)
        U0 = 0.05 * self.limits[:, None] * rng.standard_normal((2, N))
        X0 = np.tile(x_hat[:, None], (1, N + 1))
        res = self._iterate(x_hat, x_ref, position_weight, X0, U0, self.settings.max_iter)
        if res is not None and res[3]:
            X, U, it, _ = res
            self._X, self._U = X, U
            self.iterations.append(it)
            return MPCSolution(
                command=U[:, 0].copy(),
                states=X.T.copy(),
                inputs=U.T.copy(),
                seconds=time.perf_counter() - t0,
                success=True,
                status="Gauss-Newton converged",
                iterations=it,
            )
        self.ipopt_solves += 1
        sol = self.exact.solve(x_hat, x_ref, position_weight)
        sol.seconds = time.perf_counter() - t0
        if sol.success:
            self._X = sol.states.T.copy()
            self._U = sol.inputs.T.copy()
        return sol

    def solve(self, x_hat: Array, x_ref: Array, position_weight: float = 1.0) -> MPCSolution:
        """Gauss-Newton steps from ``x_hat`` towards ``x_ref`` (both 12 states), from the
        previous plan shifted by one interval; ``position_weight`` scales the contact
        point's weights."""
        x_hat = np.asarray(x_hat, float)
        xr = np.asarray(x_ref, float)
        if self._X is None or self._U is None:
            return self._cold(x_hat, xr, position_weight)
        t0 = time.perf_counter()
        Xb = np.concatenate([self._X[:, 1:], self._X[:, -1:]], axis=1)  # shifted plan
        Ub = np.concatenate([self._U[:, 1:], self._U[:, -1:]], axis=1)
        res = self._iterate(
            x_hat, xr, position_weight, Xb, Ub, max(1, self.settings.rti_iterations)
        )
        if res is None:
            self.reset()
            return self._cold(x_hat, xr, position_weight)
        X, U, it, _ = res
        self._X, self._U = X, U
        self.iterations.append(it)
        return MPCSolution(
            command=U[:, 0].copy(),
            states=X.T.copy(),
            inputs=U.T.copy(),
            seconds=time.perf_counter() - t0,
            success=True,
            status="real-time iteration",
            iterations=it,
        )
