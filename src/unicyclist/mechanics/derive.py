"""Symbolic equations of motion of the turntable unicycle by Kane's method (appendix 1).

Three rigid bodies roll on a horizontal plane: the wheel, the frame pivoting on the wheel
axle, and the turntable spinning on the frame's vertical axis. The derivation uses
:mod:`sympy.physics.mechanics` (:class:`~sympy.physics.mechanics.KanesMethod`) with the
rolling-without-slip contact as two nonholonomic velocity constraints.

Frames and angles (the thesis's conventions, A.1-A.3):

- ``N`` ground (x, y horizontal, z up); ``A`` yawed by ``psi`` about ``N.z``;
- ``W`` the axle frame, rolled by ``phi`` about the forward axis ``A.x``: ``W.x`` forward
  (axis 1), ``W.y`` the wheel's spin axis (axis 2), ``W.z`` along the wheel's radius to the
  centre (axis 3). A positive roll tilts the top towards ``-A.y`` (the right);
- the wheel's own frame ``Wb``, turned by ``chi`` about ``W.y``; ``Omega = chi_dot`` is the
  wheel's spin rate relative to the (non-pitching) axle frame;
- ``F`` the frame, pitched by ``theta`` about ``W.y`` (a positive pitch leans forward);
  its centre of mass is ``r_f`` along ``F.z`` from the axle;
- ``T`` the turntable, turned by ``eta`` about ``F.z``; its centre of mass is ``l_t`` along
  ``F.z`` from the axle.

Coordinates ``q = (theta, phi, psi, eta, chi, x, y)``, ``(x, y)`` the contact point on the
ground. Independent speeds ``(Omega, theta_dot, phi_dot, psi_dot, eta_dot)``; the
dependent speeds ``x_dot, y_dot`` follow from the two rolling constraints (A.3).

Loads (A.10-A.12): gravity; the wheel motor torque ``n_w Gamma_w`` about the axle on the
wheel and its reaction on the frame; the turntable motor torque ``n_t Gamma_t`` about
``F.z`` on the frame and its reaction on the turntable (so that a positive ``Gamma_t``
drives ``eta_dot`` negative, as the sign of A.14's B matrix states); the yaw torque ``F``
and the viscous yaw friction ``-f_psi psi_dot`` about the vertical, on the wheel at the
contact.

Two variants:

- ``exact=True``: each body's inertia is fixed in its own frame (the physically exact
  rigid bodies; the wheel's inertia turns with ``chi`` and the turntable's with ``eta``);
- ``exact=False``: the thesis's A.8, the wheel's inertia dyadic written in the axle frame
  ``W`` and the turntable's in the frame ``F``. This is exact for an axisymmetric wheel
  (``I1_W = I3_W``) and turntable (``I1_T = I2_T``) and makes the equations independent
  of ``chi`` and ``eta``.

The results are the reduced equations ``M(q) u_dot = f(q, u, inputs)`` in the independent
speeds, with the dependent speeds substituted, plus the kinematics, the energy and the
raw constraint expressions. :func:`thesis_equations` expands them to first order in every
perturbation except the yaw rate (A.12).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import sympy as sp
from sympy.physics import mechanics as me

from unicyclist.params import FIELD_NAMES

__all__ = [
    "Equations",
    "SymbolicLinearForm",
    "derive",
    "linear_form",
    "param_symbols",
    "thesis_equations",
]


def param_symbols() -> dict[str, sp.Symbol]:
    """One positive real symbol per :data:`unicyclist.params.FIELD_NAMES` entry."""
    return {k: sp.Symbol(k, real=True, positive=(k != "f_psi")) for k in FIELD_NAMES}


@dataclass
class Equations:
    """The reduced equations of motion ``M u_dot = f`` and what the numeric code needs.

    All expressions are in plain symbols: coordinates ``theta, phi, psi, eta, chi, x, y``,
    speeds ``Omega, theta_dot, phi_dot, psi_dot, eta_dot``, inputs ``Gamma_w, Gamma_t, F``
    and the parameter symbols of :func:`param_symbols`.
    """

    coords: list[sp.Symbol]
    speeds: list[sp.Symbol]
    inputs: list[sp.Symbol]
    params: dict[str, sp.Symbol]
    mass: sp.Matrix
    """5x5 mass matrix in the independent speeds."""
    forcing: sp.Matrix
    """Right-hand side f of M u_dot = f."""
    kinematics: dict[sp.Symbol, sp.Expr]
    """Coordinate rates as functions of coordinates and speeds (x_dot, y_dot by rolling)."""
    energy: sp.Expr
    """Kinetic plus gravitational potential energy (zero at the contact height)."""
    constraints: sp.Matrix
    """Velocity of the wheel's contact material point (components along the heading
    ``A.x`` and across it ``A.y``), in terms of coordinates, speeds and the contact
    point's ground velocity ``x_dot, y_dot`` (zero when rolling)."""
    x_dot: sp.Symbol
    y_dot: sp.Symbol
    seconds: float
    """Wall time of the derivation."""


def derive(exact: bool = True) -> Equations:
    """Derive the equations of motion by Kane's method (see the module docstring)."""
    t0 = time.perf_counter()
    ps = param_symbols()
    P = sp.Symbol  # short alias
    g, r = ps["g"], ps["r_w"]
    theta, phi, psi, eta, chi, x, y = me.dynamicsymbols("theta phi psi eta chi x y")
    w_O, w_th, w_ph, w_ps, w_et, u_x, u_y = me.dynamicsymbols(
        "Omega theta_dot phi_dot psi_dot eta_dot x_dot y_dot"
    )
    Gw, Gt, Fy = P("Gamma_w", real=True), P("Gamma_t", real=True), P("F", real=True)
    q_ind = [theta, phi, psi, eta, chi, x, y]
    u_ind = [w_O, w_th, w_ph, w_ps, w_et]
    u_dep = [u_x, u_y]
    # A.3: u are the coordinate rates (Omega = chi_dot)
    kd = [
        theta.diff() - w_th,
        phi.diff() - w_ph,
        psi.diff() - w_ps,
        eta.diff() - w_et,
        chi.diff() - w_O,
        # contact-point velocity u_x A.x + u_y A.y in the yawed frame (keeps psi out)
        x.diff() - (u_x * sp.cos(psi) - u_y * sp.sin(psi)),
        y.diff() - (u_x * sp.sin(psi) + u_y * sp.cos(psi)),
    ]

    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (psi, N.z))
    W = A.orientnew("W", "Axis", (phi, A.x))
    Wb = W.orientnew("Wb", "Axis", (chi, W.y))
    Fr = W.orientnew("Fr", "Axis", (theta, W.y))
    T = Fr.orientnew("T", "Axis", (eta, Fr.z))
    A.set_ang_vel(N, w_ps * N.z)
    W.set_ang_vel(A, w_ph * A.x)
    Wb.set_ang_vel(W, w_O * W.y)
    Fr.set_ang_vel(W, w_th * W.y)
    T.set_ang_vel(Fr, w_et * Fr.z)

    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", x * N.x + y * N.y)  # contact point on the ground
    C.set_vel(N, u_x * A.x + u_y * A.y)
    Wo = C.locatenew("Wo", r * W.z)  # wheel centre (on the axle)
    Wo.v2pt_theory(C, N, W)  # C is the geometric contact point; W carries the radius
    Fo = Wo.locatenew("Fo", ps["r_f"] * Fr.z)
    Fo.v2pt_theory(Wo, N, Fr)
    To = Wo.locatenew("To", ps["l_t"] * Fr.z)
    To.v2pt_theory(Wo, N, Fr)
    # the wheel's material point at the contact: rolling without slip (nonholonomic)
    Pc = Wo.locatenew("Pc", -r * W.z)
    Pc.v2pt_theory(Wo, N, Wb)
    vc = Pc.vel(N)
    constraints = [vc.dot(A.x), vc.dot(A.y)]

    if exact:
        Iw = me.inertia(Wb, ps["I1_W"], ps["I2_W"], ps["I3_W"])
        It = me.inertia(T, ps["I1_T"], ps["I2_T"], ps["I3_T"])
    else:  # A.8: rotor inertias written in their carriers' axes
        Iw = me.inertia(W, ps["I1_W"], ps["I2_W"], ps["I3_W"])
        It = me.inertia(Fr, ps["I1_T"], ps["I2_T"], ps["I3_T"])
    If = me.inertia(Fr, ps["I1_F"], ps["I2_F"], ps["I3_F"])
    wheel = me.RigidBody("wheel", Wo, Wb, ps["m_w"], (Iw, Wo))
    frame = me.RigidBody("frame", Fo, Fr, ps["m_f"], (If, Fo))
    table = me.RigidBody("turntable", To, T, ps["m_t"], (It, To))
    bodies = [wheel, frame, table]

    tw = ps["n_w"] * Gw  # A.10: geared wheel motor torque
    tt = ps["n_t"] * Gt  # geared turntable motor torque
    loads = [
        (Wo, -ps["m_w"] * g * N.z),
        (Fo, -ps["m_f"] * g * N.z),
        (To, -ps["m_t"] * g * N.z),
        (Wb, tw * W.y + (Fy - ps["f_psi"] * w_ps) * N.z),  # motor; yaw torque at contact
        (Fr, -tw * W.y + tt * Fr.z),
        (T, -tt * Fr.z),
    ]
    kane = me.KanesMethod(
        N,
        q_ind=q_ind,
        u_ind=u_ind,
        u_dependent=u_dep,
        kd_eqs=kd,
        velocity_constraints=constraints,
    )
    kane.kanes_equations(bodies, loads)

    Mr, fr, dep = _reduced_dynamics(kane, constraints, q_ind, u_ind, u_dep)
    return _assemble(
        DerivedModel(ps, q_ind, u_ind, u_dep, [Gw, Gt, Fy], bodies, constraints, dep, Mr, fr),
        N,
        (O, Wo, Fo, To),
        t0,
    )


class DerivedModel(NamedTuple):
    """What Kane's method leaves for assembly: symbols, bodies and reduced dynamics."""

    ps: dict[str, sp.Symbol]
    q_ind: list[Any]
    u_ind: list[Any]
    u_dep: list[Any]
    inputs: list[sp.Symbol]
    bodies: list[Any]
    constraints: list[Any]
    dep: dict[Any, Any]
    Mr: sp.Matrix
    fr: sp.Matrix


def _reduced_dynamics(
    kane: Any, constraints: list[Any], q_ind: list[Any], u_ind: list[Any], u_dep: list[Any]
) -> tuple[sp.Matrix, sp.Matrix, dict[Any, Any]]:
    """Eliminate the dependent speeds: mass matrix and forcing in the independent rates."""
    w_O, w_th, w_ph, w_ps, w_et = u_ind
    u_x, u_y = u_dep
    # dependent speeds from the constraints, and their rates
    sol = sp.solve(constraints, u_dep, dict=True)[0]
    dep = {u_x: sp.simplify(sol[u_x]), u_y: sp.simplify(sol[u_y])}
    qd_sub = {
        qi.diff(me.dynamicsymbols._t): rate
        for qi, rate in zip(q_ind[:5], [w_th, w_ph, w_ps, w_et, w_O], strict=True)
    }

    tt = me.dynamicsymbols._t
    dep_dot = {u.diff(tt): sp.expand(dep[u].diff(tt).subs(qd_sub)) for u in u_dep}

    n = len(u_ind)
    MM = kane.mass_matrix[:n, :]  # dynamic rows; columns: u_ind then u_dep rates
    ff = kane.forcing[:n, :]
    ud_ind = [u.diff() for u in u_ind]
    # substitute u_dep = a(q, u) and u_dep_dot = b + B u_ind_dot into the dynamic rows
    Mr = sp.zeros(n, n)
    fr = sp.zeros(n, 1)
    for i in range(n):
        row = MM[i, :n]
        rhs = ff[i]
        for k, ud in enumerate(u_dep):
            cdep = MM[i, n + k]
            if cdep == 0:
                continue
            e = dep_dot[ud.diff()]
            for j in range(n):
                row[j] += cdep * e.coeff(ud_ind[j])
            rest = e.subs({ui: 0 for ui in ud_ind})
            rhs -= cdep * rest
        for j in range(n):
            Mr[i, j] = row[j]
        fr[i] = rhs.subs(dep)

    return Mr, fr, dep


def _assemble(m: DerivedModel, N: Any, points: tuple[Any, ...], t0: float) -> Equations:
    """Plain symbols, energy and kinematics of the reduced model, as :class:`Equations`."""
    P = sp.Symbol
    ps, q_ind, u_ind, dep, bodies, constraints = (
        m.ps,
        m.q_ind,
        m.u_ind,
        m.dep,
        m.bodies,
        m.constraints,
    )
    theta, phi, psi, eta, chi, x, y = q_ind
    w_O, w_th, w_ph, w_ps, w_et = u_ind
    u_x, u_y = m.u_dep
    O, Wo, Fo, To = points
    g = ps["g"]
    Mr, fr = m.Mr, m.fr
    Gw, Gt, Fy = m.inputs
    # plain symbols for code generation
    plain = {
        theta: P("theta"),
        phi: P("phi"),
        psi: P("psi"),
        eta: P("eta"),
        chi: P("chi"),
        x: P("x"),
        y: P("y"),
        w_O: P("Omega"),
        w_th: P("theta_dot"),
        w_ph: P("phi_dot"),
        w_ps: P("psi_dot"),
        w_et: P("eta_dot"),
    }

    def to_plain(e: sp.Expr) -> sp.Expr:
        return me.msubs(e, plain)

    ke = sum((b.kinetic_energy(N) for b in bodies), sp.Integer(0))
    ke = ke.subs(dep)
    pe = g * (
        ps["m_w"] * Wo.pos_from(O).dot(N.z)
        + ps["m_f"] * Fo.pos_from(O).dot(N.z)
        + ps["m_t"] * To.pos_from(O).dot(N.z)
    )
    kin = {
        P("theta"): P("theta_dot"),
        P("phi"): P("phi_dot"),
        P("psi"): P("psi_dot"),
        P("eta"): P("eta_dot"),
        P("chi"): P("Omega"),
        P("x"): to_plain(dep[u_x] * sp.cos(psi) - dep[u_y] * sp.sin(psi)),
        P("y"): to_plain(dep[u_x] * sp.sin(psi) + dep[u_y] * sp.cos(psi)),
    }
    return Equations(
        coords=[plain[qq] for qq in q_ind],
        speeds=[plain[uu] for uu in u_ind],
        inputs=[Gw, Gt, Fy],
        params=ps,
        mass=to_plain(Mr),
        forcing=to_plain(fr),
        kinematics=kin,
        energy=to_plain(ke + pe),
        constraints=to_plain(
            sp.Matrix(constraints).subs(
                {
                    u_x: P("x_dot") * sp.cos(psi) + P("y_dot") * sp.sin(psi),
                    u_y: -P("x_dot") * sp.sin(psi) + P("y_dot") * sp.cos(psi),
                }
            )
        ),
        x_dot=P("x_dot"),
        y_dot=P("y_dot"),
        seconds=time.perf_counter() - t0,
    )


def thesis_equations(eq: Equations) -> Equations:
    """First-order expansion in every perturbation except the yaw rate (thesis A.12).

    The small quantities are pitch and roll angles and rates, the wheel and turntable
    rates' departures from the reference rates ``Omega_o`` and ``eta_dot_o``, their
    accelerations, and the three inputs. The yaw rate and its acceleration, the heading
    and the reference rates are of order one. Each equation ``M u_dot - f = 0`` is written
    with ``theta -> e theta`` and so on, and kept to first order in ``e``.
    """
    t0 = time.perf_counter()
    e = sp.Symbol("epsilon")
    S = sp.Symbol
    Oo, Eo = S("Omega_o"), S("eta_dot_o")
    small = {
        S("theta"): e * S("theta"),
        S("phi"): e * S("phi"),
        S("theta_dot"): e * S("theta_dot"),
        S("phi_dot"): e * S("phi_dot"),
        S("Omega"): Oo + e * (S("Omega") - Oo),
        S("eta_dot"): Eo + e * (S("eta_dot") - Eo),
    }
    for v in eq.inputs:
        small[v] = e * v
    # accelerations of the independent speeds; the yaw acceleration is of order one
    acc = [S(f"{s.name}_ddot") for s in eq.speeds]
    acc_scale = [e if s.name != "psi_dot" else sp.Integer(1) for s in eq.speeds]
    n = len(eq.speeds)
    M = sp.zeros(n, n)
    f = sp.zeros(n, 1)
    for i in range(n):
        res = (
            sum((eq.mass[i, j] * acc_scale[j] * acc[j] for j in range(n)), sp.Integer(0))
            - eq.forcing[i]
        )
        res = res.subs(small, simultaneous=True)
        first = res.subs(e, 0) + sp.diff(res, e).subs(e, 0)
        first = sp.expand(first)
        for j in range(n):
            M[i, j] = first.coeff(acc[j])
        f[i] = -first.subs({a: 0 for a in acc})
    kin = dict(eq.kinematics)
    return Equations(
        coords=eq.coords,
        speeds=eq.speeds,
        inputs=eq.inputs,
        params=eq.params,
        mass=M,
        forcing=f,
        kinematics=kin,
        energy=eq.energy,
        constraints=eq.constraints,
        x_dot=eq.x_dot,
        y_dot=eq.y_dot,
        seconds=time.perf_counter() - t0,
    )


@dataclass
class SymbolicLinearForm:
    """A.14's ``M x' + K x + B1 u = 0`` derived symbolically (states of A.14)."""

    M: sp.Matrix
    K: sp.Matrix
    B1: sp.Matrix
    states: list[sp.Symbol]
    inputs: list[sp.Symbol]


def linear_form(eq: Equations) -> SymbolicLinearForm:
    """Linearise ``M u_dot = f`` about upright rolling at ``Omega_o``, ``eta_dot_o``.

    The rows are the Kane equations of the five speeds (``Fr + Fr* = 0``, so that
    ``M = -M_kane``, ``K`` and ``B1`` the derivatives of the forcing) and the two
    kinematic rows, with A.14's signs (``theta' - theta_dot = 0``,
    ``-phi' + phi_dot = 0``).
    """
    S = sp.Symbol
    names = ["Omega", "theta_dot", "theta", "phi_dot", "phi", "psi_dot", "eta_dot"]
    xs = [S(n) for n in names]
    point = {c: 0 for c in eq.coords}
    point.update({s: 0 for s in eq.speeds})
    point[S("Omega")] = S("Omega_o")
    point[S("eta_dot")] = S("eta_dot_o")
    point.update({v: 0 for v in eq.inputs})
    speed_names = [s.name for s in eq.speeds]
    M = sp.zeros(7, 7)
    K = sp.zeros(7, 7)
    B1 = sp.zeros(7, 3)
    for i, n in enumerate(names):
        if n in speed_names:
            r = speed_names.index(n)
            for j, m in enumerate(names):
                if m in speed_names:
                    M[i, j] = sp.factor(-eq.mass[r, speed_names.index(m)].subs(point))
                K[i, j] = sp.factor(sp.diff(eq.forcing[r], xs[j]).subs(point))
            for j, v in enumerate(eq.inputs):
                B1[i, j] = sp.factor(sp.diff(eq.forcing[r], v).subs(point))
    i_th, i_ph = names.index("theta"), names.index("phi")
    M[i_th, i_th], K[i_th, names.index("theta_dot")] = 1, -1
    M[i_ph, i_ph], K[i_ph, names.index("phi_dot")] = -1, 1
    return SymbolicLinearForm(M=M, K=K, B1=B1, states=xs, inputs=list(eq.inputs))
