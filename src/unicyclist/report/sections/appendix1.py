"""Report section: appendix 1, the equations of motion by Kane's method.

Shows the linearised equations derived symbolically from the Kane equations (sympy),
compares them with the printed A.13/A.14 (every misprint of the reference notes with what
the derivation gives), checks the nonlinear model's energy conservation, the classic
rolling disc, and the roll critical speed of the lateral model (cf. figure 4.5.1).
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from unicyclist import states
from unicyclist.mechanics import derive, full_model, linearise, thesis_model
from unicyclist.report.build import Figure, ReportContext, Section
from unicyclist.report.mathml import equations
from unicyclist.verify.appendix1 import DiscCheck, disc_check
from unicyclist.verify.appendix1 import comparisons as verify_comparisons
from unicyclist.verify.model_checks import (
    energy_run,
    large_motion,
    roll_critical_speed,
    roll_growth,
)

__all__ = ["build"]

_S = sp.Symbol


def _display() -> dict[sp.Symbol, sp.Symbol]:
    """Plain symbols -> TeX-named symbols for printing."""
    out: dict[sp.Symbol, sp.Symbol] = {}
    ps = derive.param_symbols()
    for k, s in ps.items():
        if k[0] == "I":
            out[s] = _S(f"I^{{{k[3]}}}_{{{k[1]}}}")
        elif k == "f_psi":
            out[s] = _S(r"f_{\psi}")
        else:
            out[s] = _S(k)
    out[_S("Omega_o")] = _S(r"\Omega_o")
    out[_S("eta_dot_o")] = _S(r"\dot{\eta}_o")
    return out


_STATE_TEX = {
    "Omega": (r"\Omega", r"\dot{\Omega}"),
    "theta_dot": (r"\dot{\theta}", r"\ddot{\theta}"),
    "theta": (r"\theta", r"\dot{\theta}"),
    "phi_dot": (r"\dot{\phi}", r"\ddot{\phi}"),
    "phi": (r"\phi", r"\dot{\phi}"),
    "psi_dot": (r"\dot{\psi}", r"\ddot{\psi}"),
    "eta_dot": (r"\dot{\eta}", r"\ddot{\eta}"),
}
_INPUT_TEX = {"Gamma_w": r"\Gamma_w", "Gamma_t": r"\Gamma_t", "F": "F"}
_ROW_NAME = {0: r"\Omega", 1: r"\dot{\theta}", 3: r"\dot{\phi}", 5: r"\dot{\psi}", 6: r"\dot{\eta}"}


def _equations(lf: derive.SymbolicLinearForm, disp: dict[sp.Symbol, sp.Symbol]) -> list[str]:
    """The five linearised Kane equations (A.13 form) as TeX strings."""
    names = [s.name for s in lf.states]
    x = [_S(_STATE_TEX[n][0]) for n in names]
    xd = [_S(_STATE_TEX[n][1]) for n in names]
    u = [_S(_INPUT_TEX[v.name]) for v in lf.inputs]
    out = []
    for i in _ROW_NAME:
        e = sum((lf.M[i, j] * xd[j] + lf.K[i, j] * x[j] for j in range(7)), sp.Integer(0))
        e += sum((lf.B1[i, j] * u[j] for j in range(3)), sp.Integer(0))
        e = sp.collect(sp.expand(e.xreplace(disp)), xd + x + u)
        out.append(sp.latex(e, order="none") + " = 0")
    return out


def _equation_figure(ctx: ReportContext, eqs: list[str]) -> Figure:
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13.5, 0.62 * len(eqs) + 0.3))
    for k, (row, tex) in enumerate(zip(_ROW_NAME.values(), eqs, strict=True)):
        y = 1 - (k + 0.5) / len(eqs)
        fig.text(0.005, y, f"${row}$:", fontsize=10, va="center")
        fig.text(0.04, y, f"${tex}$", fontsize=9.5, va="center")
    return ctx.savefig(
        fig,
        "appendix1_equations",
        "A.13 re-derived: the linearised Kane equations",
        "One equation per generalized speed, derived with sympy.physics.mechanics from the "
        "nonlinear Kane equations (rolling constraints as nonholonomic constraints) and "
        "linearised about upright rolling at wheel speed Omega_o with the turntable at "
        "eta_dot_o. Rendered with matplotlib mathtext.",
    )


def _printed_a14(p: dict[str, sp.Symbol]) -> dict[tuple[str, int, int], sp.Expr]:
    """The nonzero entries of A.14 as printed (transcribed formulas)."""
    mw, mf, mt, rw, rf, lt, g = (p[k] for k in ("m_w", "m_f", "m_t", "r_w", "r_f", "l_t", "g"))
    Oo, Eo, psid = _S("Omega_o"), _S("eta_dot_o"), _S("psi_dot")
    return {
        ("M", 0, 0): -((mw + mf + mt) * rw**2 + p["I2_W"]),
        ("M", 0, 1): -(mf * rf + mt * lt) * rw,
        ("M", 1, 0): -(mf * rf + mt * lt) * rw,
        ("M", 1, 1): -(mf * rf**2 + mt * lt**2 + p["I2_T"] + p["I2_F"]),
        ("M", 2, 2): sp.Integer(1),
        ("M", 3, 3): -(mw * rw**2 + mf * (rw + rf) ** 2 + p["I1_W"])
        - (mt * (rw + lt) ** 2 + p["I1_F"] + p["I1_T"]),
        ("M", 4, 4): sp.Integer(-1),
        ("M", 5, 5): -(p["I3_W"] + p["I3_F"] + p["I3_T"]),
        ("M", 5, 6): -p["I3_T"],
        ("M", 6, 5): -p["I3_T"],
        ("M", 6, 6): -p["I3_T"],
        ("K", 1, 2): (mf * rf + mt * lt) * g,
        ("K", 2, 1): sp.Integer(-1),
        ("K", 1, 3): p["I3_T"] * Eo,
        ("K", 3, 1): -p["I3_T"] * Eo,
        ("K", 3, 4): (mw * rw + mf * rf) * g + (mf * rw + mt * (rw + lt)) * g,
        ("K", 3, 5): rw * (mw * rw + mf * (rw + rf)) * Oo + (rw * mt * (rw + lt) + p["I2_W"]) * Oo,
        ("K", 4, 3): sp.Integer(1),
        ("K", 5, 3): -p["I2_W"] * Oo,
        ("K", 5, 5): -p["f_psi"] * psid,  # printed "-f psi_dot"
        ("B1", 0, 0): p["n_w"],
        ("B1", 1, 0): -p["n_w"],
        ("B1", 5, 2): sp.Integer(1),
        ("B1", 6, 1): -p["n_t"],
    }


def _a14_table(
    lf: derive.SymbolicLinearForm, disp: dict[sp.Symbol, sp.Symbol]
) -> tuple[str, list[tuple[str, int, int]]]:
    """HTML table: every entry of M, K, B1 as printed and as derived; the differing ones."""
    printed = _printed_a14(derive.param_symbols())
    mats = {"M": lf.M, "K": lf.K, "B1": lf.B1}
    keys = set(printed)
    for name, mat in mats.items():
        for i in range(mat.rows):
            for j in range(mat.cols):
                if mat[i, j] != 0:
                    keys.add((name, i, j))
    rows = []
    differ = []
    for key in sorted(keys, key=lambda k: ("M", "K", "B1").index(k[0]) * 100 + k[1] * 10 + k[2]):
        name, i, j = key
        d = mats[name][i, j]
        pr = printed.get(key, sp.Integer(0))
        same = sp.simplify(d - pr) == 0
        if not same:
            differ.append(key)
        rows.append(
            f"<tr class='{'match' if same else 'misprint'}'><td>{name}({i + 1},{j + 1})</td>"
            f"<td><code>{html.escape(sp.latex(pr.xreplace(disp)))}</code></td>"
            f"<td><code>{html.escape(sp.latex(d.xreplace(disp)))}</code></td>"
            f"<td>{'same' if same else 'DIFFERS'}</td></tr>"
        )
    table = (
        "<h3>A.14 entry by entry: printed and derived (TeX)</h3>"
        "<table><tr><th>entry</th><th>printed A.14</th><th>derived (Kane, sympy)</th>"
        "<th>symbolic difference</th></tr>" + "".join(rows) + "</table>"
    )
    return table, differ


def _energy_figure(ctx: ReportContext) -> tuple[Figure, float]:
    import matplotlib.pyplot as plt

    p = ctx.params.replace(f_psi=0.0)
    model = full_model()
    run = energy_run(model, p, large_motion(model), duration=10.0, n=201 if ctx.quick else 1001)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.plot(run.t, (run.energy - run.energy[0]) / abs(run.energy[0]))
    a1.set_ylabel("(E - E0) / E0")
    a1.set_title("Appendix 1: energy of the fully nonlinear model, no torques or friction")
    a1.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    i = model.state_names.index
    for n, lab in (("theta", "pitch theta"), ("phi", "roll phi"), ("psi", "yaw psi")):
        a2.plot(run.t, run.states[:, i(n)], label=lab)
    a2.set_xlabel("time t (s)")
    a2.set_ylabel("angle (rad)")
    a2.legend()
    fig.tight_layout()
    f = ctx.savefig(
        fig,
        "appendix1_energy",
        "Energy conservation of the Kane model",
        f"Thesis robot without yaw friction, released from upright rolling at "
        f"Omega = 8 rad/s, eta_dot = 5 rad/s with pitch 0.4 rad, roll 0.3 rad, pitch rate "
        f"0.6, roll rate -0.5 and yaw rate 1.5 rad/s; DOP853, rtol = atol = 1e-12. "
        f"Largest relative energy drift {run.relative_drift:.1e}.",
    )
    return f, run.relative_drift


def _disc(ctx: ReportContext, c: DiscCheck) -> tuple[Figure, str]:
    import matplotlib.pyplot as plt

    m, r, Wc = c.mass, c.radius, c.critical_speed
    A, C = m * r**2 / 4, m * r**2 / 2
    Wf = np.linspace(0, 2 * Wc, 200)
    s2_exact = (m * ctx.params.g * r - C * (C + m * r**2) * Wf**2 / A) / (A + m * r**2)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(Wf, s2_exact, "-", label="closed form (thin disc)")
    ax.plot(c.spin_rates, c.roll_mode, "o", label="full Kane model, linearised")
    ax.axhline(0, color="k", lw=0.6)
    ax.axvline(Wc, color="C3", ls="--", label=f"sqrt(g / 3r) = {Wc:.4f} rad/s")
    ax.set_xlabel("wheel spin rate Omega (rad/s)")
    ax.set_ylabel("roll mode s^2 (1/s^2)")
    ax.set_title("Rolling disc (Routh; McDonald 2000): roll stability vs spin")
    ax.legend()
    fig.tight_layout()
    f = ctx.savefig(
        fig,
        "appendix1_disc",
        "The classic rolling disc through the Kane model",
        f"Thin uniform disc, m = {m} kg, r = {r} m; frame and turntable reduced to 1e-9 of "
        "the wheel's mass and inertia. Positive s^2: a real unstable root (falling); "
        "negative: neutral oscillation. The model's crossing is at the analytic speed.",
    )
    Wn, fall, fall_exact = c.critical_speed_model, c.fall_rate_model, c.fall_rate
    table = (
        "<h3>Rolling disc</h3><table><tr><th>quantity</th><th>closed form</th>"
        "<th>Kane model</th><th>relative difference</th></tr>"
        f"<tr><td>neutral-stability spin rate Omega_c = sqrt(A m g r / (C (C + m r^2))) "
        f"(rad/s)</td><td>{Wc:.8f}</td><td>{Wn:.8f}</td><td>{abs(Wn / Wc - 1):.1e}</td></tr>"
        f"<tr><td>static fall rate sqrt(4 g / (5 r)) (1/s)</td><td>{fall_exact:.8f}</td>"
        f"<td>{fall:.8f}</td><td>{abs(fall / fall_exact - 1):.1e}</td></tr></table>"
    )
    return f, table


def _critical(ctx: ReportContext) -> tuple[Figure, str]:
    import matplotlib.pyplot as plt

    p = ctx.params
    Wc = roll_critical_speed(p)
    full, th = full_model(), thesis_model()
    Wn = brentq(lambda W: roll_growth(full, p, W), 0.2 * Wc, 3 * Wc, xtol=1e-12)
    Wt = brentq(lambda W: roll_growth(th, p, W), 0.2 * Wc, 3 * Wc, xtol=1e-12)
    lat = states.index(states.FULL_STATES, *states.LATERAL_STATES)
    Ws = np.linspace(0.0, 1.6 * Wc, 25 if ctx.quick else 121)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for fpsi, mark, lab in ((0.0, "o", "f_psi = 0"), (p.f_psi, ".", f"f_psi = {p.f_psi:g}")):
        pts = []
        for W in Ws:
            A, _ = linearise(full, p.replace(f_psi=fpsi), float(W), 0.0)
            pts.append(np.linalg.eigvals(A[np.ix_(lat, lat)]))
        ev = np.array(pts)
        a1.plot(ev.real.ravel(), ev.imag.ravel(), mark, ms=3, label=lab)
    a1.set_xlabel("real part (1/s)")
    a1.set_ylabel("imaginary part (rad/s)")
    a1.set_title(f"Lateral open-loop poles, Omega_o = 0 to {Ws[-1]:.0f} rad/s (cf. fig. 4.5.1)")
    a1.legend()
    s2 = [roll_growth(full, p, float(W)) for W in Ws]
    a2.plot(Ws, s2, label="full Kane model, linearised (f_psi = 0)")
    a2.axhline(0, color="k", lw=0.6)
    a2.axvline(Wc, color="C3", ls="--", label=f"closed form Omega_c = {Wc:.3f} rad/s")
    a2.set_xlabel("wheel speed Omega_o (rad/s)")
    a2.set_ylabel("roll mode s^2 (1/s^2)")
    a2.set_title("Roll instability vanishes at the closed-form speed")
    a2.legend()
    fig.tight_layout()
    f = ctx.savefig(
        fig,
        "appendix1_roll_critical",
        "Roll critical speed of the lateral model (4.2, 4.5)",
        "Left: eigenvalues of the lateral block of the full model's linearisation as the "
        "wheel speed rises (free turntable), with and without yaw friction; the roll pair "
        "meets at the origin and leaves along the imaginary axis. Right: s^2 of the roll "
        "pair; it crosses zero at Omega_c^2 = -a12 Omega^2 / (a13 a31) from the lateral "
        "coefficients.",
    )
    # with friction the roll mode keeps a slow real root above Omega_c
    A, _ = linearise(full, p, 1.2 * Wc, 0.0)
    slow = float(np.linalg.eigvals(A[np.ix_(lat, lat)]).real.max())
    A, _ = linearise(full, p, 0.0, 0.0)
    standstill = float(np.linalg.eigvals(A[np.ix_(lat, lat)]).real.max())
    G = (p.m_w * p.r_w + p.m_f * (p.r_w + p.r_f) + p.m_t * (p.r_w + p.l_t)) * p.g
    table = (
        "<h3>Roll critical speed</h3><p>With the turntable free and no yaw friction the "
        "lateral model is phi'' = a12 phi + a13 psi', psi'' = a31 phi', so the roll modes "
        "are s^2 = a12 + a13 a31 with a13, a31 proportional to the wheel speed. They become "
        "neutral at Omega_c^2 = -a12 Omega^2 / (a13 a31) = K_phi (I3_W + I3_F) / (I2_W k), "
        "K_phi the roll gravity stiffness and k Omega_o the yaw-rate moment of A.14 "
        "(K22(1,2), K22(1,3)); for a bare disc this is Routh's speed above.</p>"
        "<table><tr><th>quantity</th><th>value</th></tr>"
        f"<tr><td>closed form Omega_c (rad/s)</td><td>{Wc:.6f}</td></tr>"
        f"<tr><td>forward speed r_w Omega_c (m/s)</td><td>{p.r_w * Wc:.4f}</td></tr>"
        f"<tr><td>crossing of the full Kane model's linearisation (rad/s)</td>"
        f"<td>{Wn:.6f}</td></tr>"
        f"<tr><td>crossing of the thesis (A.12) model's linearisation (rad/s)</td>"
        f"<td>{Wt:.6f}</td></tr>"
        f"<tr><td>roll gravity stiffness K_phi (N m/rad)</td><td>{G:.4f}</td></tr>"
        f"<tr><td>largest real part at 1.2 Omega_c with f_psi = {p.f_psi:g} (1/s)</td>"
        f"<td>{slow:.3e}</td></tr></table>"
        "<p>With yaw friction the constant term of the characteristic polynomial, "
        "-K_phi f_psi, stays negative, so a real unstable root remains above Omega_c "
        f"({slow:.3g} 1/s at 1.2 Omega_c against {standstill:.3g} 1/s at standstill), "
        "shrinking roughly as K_phi f_psi / (Omega^2 I2_W k - K_phi (I3_W + I3_F)): "
        "friction turns the neutral gyroscopic stabilisation into a slow divergence.</p>"
    )
    return f, table


def _thesis_tex(th: derive.Equations, disp: dict[sp.Symbol, sp.Symbol]) -> str:
    """The derived A.12 equations (first order except in yaw rate) as TeX source."""
    acc = {s.name: _S(_STATE_TEX[s.name][1]) for s in th.speeds}
    sub = {_S(n): _S(_STATE_TEX[n][0]) for n in ("theta_dot", "theta", "phi_dot", "phi", "psi_dot")}
    # the thesis writes Omega and eta_dot for the perturbations about the reference rates
    sub[_S("Omega")] = _S(r"\Omega_o") + _S(r"\Omega")
    sub[_S("eta_dot")] = _S(r"\dot{\eta}_o") + _S(r"\dot{\eta}")
    sub.update({v: _S(_INPUT_TEX[v.name]) for v in th.inputs})
    sub.update(disp)
    lines = []
    names = [s.name for s in th.speeds]
    for i, n in enumerate(names):
        e = -sum((th.mass[i, j] * acc[names[j]] for j in range(len(names))), sp.Integer(0))
        e = sp.expand((e + th.forcing[i]).xreplace(sub))
        e = sp.collect(e, [*acc.values(), _S(r"\dot{\psi}")])
        lines.append((f"generalized speed {n}", sp.latex(e, order="none") + " = 0"))
    return (
        "<h3>Derived A.12: first order in every perturbation except the yaw rate</h3>"
        "<p>Omega and eta_dot here are the perturbations about Omega_o and eta_dot_o, as "
        "in the thesis. The derivation has two first-order terms that the printed A.12 "
        "lacks (the print was not checked term by term beyond these): in the yaw equation -(m_f r_f + m_t l_t) r_w Omega_o theta psi_dot (the "
        "centripetal force on the pitched-forward frame and turntable acting with the "
        "lever arm of the pitch offset), and in the wheel equation -f_psi phi psi_dot (the "
        "yaw friction torque acts on the wheel about the vertical, which has a component "
        "along the leaning axle).</p>" + equations(lines)
    )


def _tex_block(lf: derive.SymbolicLinearForm, disp: dict[sp.Symbol, sp.Symbol]) -> str:
    parts = []
    for name, mat in (("M", lf.M), ("K", lf.K), ("B_1", lf.B1)):
        parts.append(("", f"{name} = " + sp.latex(mat.xreplace(disp), mat_delim="[")))
    return (
        "<h3>Derived A.14 matrices</h3><p>M x' + K x + B_1 u = 0 with "
        "x = [Omega, theta_dot, theta, phi_dot, phi, psi_dot, eta_dot], "
        "u = [Gamma_w, Gamma_t, F].</p>" + equations(parts)
    )


def _intro(stats: dict[str, Any]) -> str:
    return (
        "<p>The equations of motion are derived in the project with "
        "<code>sympy.physics.mechanics.KanesMethod</code>: wheel, frame and turntable as "
        "rigid bodies, the wheel rolling without slip (two nonholonomic velocity "
        "constraints), coordinates theta, phi, psi, eta, chi (wheel angle) and the contact "
        "point x, y, independent speeds Omega (wheel spin relative to the axle frame), "
        "theta_dot, phi_dot, psi_dot, eta_dot. Two models are generated as numba code "
        "(<code>python -m unicyclist.mechanics.codegen</code>): the fully nonlinear model "
        "with exact rigid bodies, and the thesis's A.12, first order in every perturbation "
        "except the yaw rate, with the rotor inertias in their carriers' axes as A.8 "
        "writes them. Both linearise to A.14 (corrected) to rounding error for any robot "
        "with an axisymmetric wheel and turntable (the A.12 model for any robot). "
        f"Derivation time here: full model {stats['full']:.1f} s, A.12 model "
        f"{stats['thesis']:.1f} s, symbolic linearisation {stats['linear']:.1f} s.</p>"
        "<p>Conventions: positive roll leans to the right of the heading, positive pitch "
        "leans the frame forward, positive yaw turns left; Gamma_t drives the frame "
        "positively and the turntable negatively (A.14's B). The yaw torque F and the "
        "friction -f_psi psi_dot act on the wheel about the vertical; note that the "
        "thesis's friction law uses psi_dot, not the wheel's spin about the contact "
        "normal psi_dot + Omega sin(phi), so in a leaning roll it can do positive work.</p>"
    )


def build(ctx: ReportContext) -> Section:
    """The appendix 1 section."""
    import time

    t0 = time.perf_counter()
    full_eq = derive.derive(exact=True)
    t1 = time.perf_counter()
    carrier = derive.derive(exact=False)
    th = derive.thesis_equations(carrier)
    t2 = time.perf_counter()
    lf = derive.linear_form(carrier)
    t3 = time.perf_counter()
    del full_eq
    disp = _display()
    eqs = _equations(lf, disp)
    figures = [_equation_figure(ctx, eqs)]
    table, differ = _a14_table(lf, disp)
    ef, drift = _energy_figure(ctx)
    figures.append(ef)
    disc = disc_check(ctx.params, quick=ctx.quick)
    df, disc_table = _disc(ctx, disc)
    figures.append(df)
    comparisons = verify_comparisons(
        ctx.params, ctx.spec, quick=ctx.quick, linear_form=lf, disc=disc
    )
    cf, crit_table = _critical(ctx)
    figures.append(cf)
    differ_txt = ", ".join(f"{k[0]}({k[1] + 1},{k[2] + 1})" for k in differ) or "none"
    blocks = [
        _tex_block(lf, disp),
        _thesis_tex(th, disp),
        table,
        f"<p>Entries of the printed A.14 that differ from the derivation: {differ_txt} "
        "(the printed '-f psi_dot' is a coefficient written with its variable).</p>",
        f"<p>Energy drift of the nonlinear model over 10 s: {drift:.2e} (relative).</p>",
        disc_table,
        crit_table,
    ]
    return Section(
        id="appendix1",
        title="Appendix 1: equations of motion by Kane's method",
        intro=_intro({"full": t1 - t0, "thesis": t2 - t1, "linear": t3 - t2}),
        comparisons=comparisons,
        figures=figures,
        blocks=blocks,
    )
