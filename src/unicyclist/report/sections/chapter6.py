"""Report section: chapter 6, the pulse-width-modulated bang-bang controller with online
friction estimation, under stick-slip yaw friction."""

from __future__ import annotations

import html
import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from unicyclist.design.bangbang import BangBangSettings, yaw_inertia
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.report.build import ReportContext, Section
from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.scenarios import bangbang as SB
from unicyclist.sim.sensors import sensor_preset
from unicyclist.studies import bangbang as BS
from unicyclist.verify import chapter6 as V

__all__ = ["build"]

_LETTERS = "abcdefghij"
_PANEL_TEXT = {
    "psi": (r"heading $\psi$, command $\psi_c$", "rad"),
    "phi_dot_hat": (r"estimated roll rate $\hat{\dot\phi}$", "rad/s"),
    "phi_hat": (r"estimated roll $\hat\phi$", "rad"),
    "psi_dot_hat": (r"estimated yaw rate $\hat{\dot\psi}$", "rad/s"),
    "phi_dot": (r"roll rate $\dot\phi$", "rad/s"),
    "phi": (r"roll $\phi$", "rad"),
    "psi_dot": (r"yaw rate $\dot\psi$", "rad/s"),
    "eta_dot": (r"turntable rate $\dot\eta$", "rad/s"),
    "Gamma_t": (r"turntable motor torque $\Gamma_t$", "N m"),
    "friction_estimate": ("friction estimate, friction torque $F$", "N m"),
}


def _fig_661(r: SimulationResult, title: str) -> Any:
    fig, axes = plt.subplots(5, 2, figsize=(11, 12.5), sharex=True)
    t = r.time
    for ax, names, letter in zip(axes.ravel(), SB.PANELS, _LETTERS, strict=True):
        head = names[0]
        text, unit = _PANEL_TEXT[head]
        if head == "psi":
            ax.plot(t, r.estimate("psi_c"), color="0.5", lw=1.0, label=r"$\psi_c$")
            ax.plot(t, r.state("psi"), lw=1.2, label=r"$\psi$")
        elif head.endswith("_hat"):
            ax.plot(t, r.state(head[:-4]), color="0.6", lw=2.0, label="true")
            ax.plot(t, r.estimate(head), lw=1.0, label="estimate")
        elif head == "friction_estimate":
            ax.plot(t, -r.friction_torque, color="0.6", lw=0.8, label="$-F$ acting")
            ax.plot(t, r.estimate(head), lw=1.5, label="estimate")
        elif head == "Gamma_t":
            ax.plot(t, r.torque("Gamma_t"), lw=0.8)
        else:
            ax.plot(t, r.state(head), lw=1.0)
        ax.set_title(f"6.6.1{letter}: {text}", fontsize=9)
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _fig_contrast(runs: dict[str, SimulationResult], fr: YawFriction, n_t: float) -> Any:
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    brk = fr.stiction / n_t
    for j, (label, r) in enumerate(runs.items()):
        a = axes[:, j]
        a[0].plot(
            r.time,
            np.full_like(r.time, float(r.metadata.get("heading_step", 1.0)))
            if "psi_c" not in r.estimate_names
            else r.estimate("psi_c"),
            color="0.5",
            lw=1.0,
            label=r"$\psi_c$",
        )
        a[0].plot(r.time, r.state("psi"), lw=1.2, label=r"$\psi$")
        a[0].set_ylabel("heading (rad)")
        a[0].legend(fontsize=7)
        a[1].plot(r.time, r.state("psi_dot"), lw=1.0)
        a[1].set_ylabel(r"yaw rate $\dot\psi$ (rad/s)")
        a[2].plot(r.time, r.torque("Gamma_t"), lw=0.8, label=r"$\Gamma_t$")
        for s in (1, -1):
            a[2].axhline(
                s * brk, color="r", ls=":", lw=1.0, label="breakaway / $n_t$" if s == 1 else None
            )
        a[2].set_ylabel(r"turntable motor torque (N m)")
        a[2].legend(fontsize=7, loc="lower right")
        a[2].set_xlabel("time t (s)")
        name = "linear heading loop of 4.8.2" if label == "linear" else "bang-bang (chapter 6)"
        a[0].set_title(name, fontsize=9)
        for ax in a:
            ax.grid(alpha=0.3)
    for row in axes[:2]:
        lo = min(ax.get_ylim()[0] for ax in row)
        hi = max(ax.get_ylim()[1] for ax in row)
        for ax in row:
            ax.set_ylim(lo, hi)
    fig.suptitle(
        "Figure 4.8.2.5c against chapter 6: heading step under Coulomb yaw friction "
        f"(kinematic {fr.kinematic:g} N m, stiction {fr.stiction:g} N m at the contact)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _fig_sweep(rows: list[BS.SweepRow], frictions: list[float], dtcs: list[float]) -> Any:
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for dtc in dtcs:
        sub = [r for r in rows if r.hold_interval == dtc]
        F = np.array([r.friction for r in sub])
        ok = np.array([not r.fell for r in sub])
        for ax, key in zip(
            axes,
            ("heading_error", "limit_cycle_amplitude", "friction_estimate_error"),
            strict=True,
        ):
            v = np.array([getattr(r, key) for r in sub])
            if key == "friction_estimate_error":
                v = np.abs(v)
            (ln,) = ax.plot(F[ok], v[ok], "o-", ms=3, label=rf"$\Delta t_c$ = {dtc:g} s")
            if (~ok).any():
                ax.plot(F[~ok], np.full((~ok).sum(), np.nan), "x")
                top = ax.get_ylim()[1] if ax.lines else 1.0
                ax.plot(F[~ok], np.full((~ok).sum(), top), "x", color=ln.get_color(), ms=7)
    labels = (
        "mean heading error (rad)",
        "limit-cycle amplitude (rad)",
        "|friction estimate error| (relative)",
    )
    for ax, lab in zip(axes, labels, strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("kinematic friction at the contact (N m)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    fig.suptitle(
        "Chapter 6: unknown friction levels and hold intervals (x: the robot fell)", fontsize=10
    )
    fig.tight_layout()
    return fig


def _fig_map(m: BS.FrictionMap) -> Any:
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1.3, 1]})
    ax = axes[0]
    err = np.where(m.fell, np.nan, np.maximum(m.final_heading_error, 1e-3))
    im = ax.pcolormesh(
        m.hold_intervals,
        m.frictions,
        err,
        shading="nearest",
        norm=LogNorm(1e-3, 10.0),
        cmap="viridis",
    )
    fi, dj = np.nonzero(m.fell)
    ax.plot(m.hold_intervals[dj], m.frictions[fi], "rx", ms=7, label="fell")
    ax.set_yscale("log")
    ax.set_xlabel(r"hold interval $\Delta t_c$ (s)")
    ax.set_ylabel("kinematic friction at the contact (N m)")
    ax.set_title("bang-bang: final |heading error| after a 1 rad step", fontsize=9)
    fig.colorbar(im, ax=ax, label="final |heading error| (rad)")
    if len(fi):
        ax.legend(fontsize=7, loc="upper left")
    ax = axes[1]
    j = int(np.argmin(np.abs(m.hold_intervals - 0.05)))
    ax.plot(
        m.frictions,
        np.maximum(m.linear_final_heading_error, 1e-4),
        "o-",
        ms=3,
        label="linear heading loop (4.8.2)",
    )
    ax.plot(
        m.frictions,
        np.maximum(m.final_heading_error[:, j], 1e-4),
        "s-",
        ms=3,
        label=rf"bang-bang, $\Delta t_c$ = {m.hold_intervals[j]:.2g} s",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("kinematic friction at the contact (N m)")
    ax.set_ylabel("final |heading error| (rad)")
    ax.set_title("1 rad heading step: linear loop against bang-bang", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.suptitle(
        "Chapter 6: where the bang-bang loop works (simulator batch runs, linear "
        f"plant, stiction {STICTION_RATIO:g} x kinematic)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _fig_limit_cycle(rows: list[BS.LimitCycleRow]) -> Any:
    fig, axes = plt.subplots(1, 3, figsize=(13, 5.0))
    amps = sorted({r.amplitude for r in rows})
    for A in amps:
        sub = [r for r in rows if r.amplitude == A]
        F = [r.friction for r in sub]
        for ax, pk, mk, tk in (
            (axes[0], "predicted_rate", "measured_rate", "train_rate"),
            (
                axes[1],
                "predicted_heading_amplitude",
                "measured_heading_amplitude",
                "train_heading_amplitude",
            ),
            (axes[2], "predicted_frequency", "measured_frequency", "train_frequency"),
        ):
            (ln,) = ax.plot(
                F,
                [getattr(r, mk) for r in sub],
                "o-",
                ms=4,
                label=rf"closed loop, $\Gamma_f$ = {A:g} N m",
            )
            ax.plot(
                F,
                [getattr(r, tk) for r in sub],
                "^",
                ms=6,
                mfc="none",
                color=ln.get_color(),
                label=rf"open-loop pulse train, $\Gamma_f$ = {A:g}",
            )
            ax.plot(
                F,
                [getattr(r, pk) for r in sub],
                "--",
                color=ln.get_color(),
                label=rf"6.6.1 predicted, $\Gamma_f$ = {A:g} N m",
            )
    axes[2].plot(
        [rows[0].friction, rows[-1].friction],
        [rows[0].predicted_alternating_frequency] * 2,
        ":",
        color="k",
        label=r"$1 / (2 \Delta t_c)$",
    )
    axes[0].set_ylabel("|yaw rate| before a pulse (rad/s)")
    axes[1].set_ylabel("heading limit-cycle amplitude (rad)")
    axes[1].set_yscale("log")
    axes[2].set_ylabel("limit-cycle frequency (Hz)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("kinematic friction at the contact (N m)")
        ax.grid(alpha=0.3, which="both")
    h0, l0 = axes[0].get_legend_handles_labels()
    h2, l2 = axes[2].get_legend_handles_labels()
    fig.legend(
        h0 + h2[-1:],
        l0 + l2[-1:],
        loc="lower center",
        ncol=4,
        fontsize=7,
        frameon=False,
        bbox_to_anchor=(0.5, -0.01),
    )
    fig.suptitle(
        "6.6.1: limit cycle, impulse-balance prediction against simulation "
        r"(heading held, $\Delta t_c$ = 0.05 s)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.subplots_adjust(bottom=0.24)
    return fig


def _fmt(v: float, nd: int = 3) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "-"
    return f"{v:.{nd}g}"


def build(ctx: ReportContext) -> Section:
    p, spec = ctx.params, ctx.spec
    quick = ctx.quick
    s = BangBangSettings(sample_period=spec.sample_period)
    plant = "linear" if quick else "full"
    fr = YawFriction.from_ratio(SB.DEFAULT_KINEMATIC, SB.DEFAULT_STICTION_RATIO)
    sec = Section(
        id="chapter6",
        title="Chapter 6: pulse-width-modulated bang-bang controller, friction estimation",
        intro=(
            "The discrete lateral LQG controller (gains scheduled on the measured wheel speed) "
            "computes a turntable torque each hold interval; the actuator block delivers the "
            "same impulse as a pulse of fixed amplitude, quantised to whole samples (the "
            "undelivered remainder carried to the next interval), measures the friction from "
            "the yaw-rate slope while the torque is zero and stretches the pulse to make up "
            f"for it. Simulations run on the {plant} plant with stick-slip yaw friction "
            f"(stiction {SB.DEFAULT_STICTION_RATIO:g} times the kinematic level) that the "
            "controller does not know in advance (its estimate starts at zero)."
        ),
    )
    m = _step_and_contrast(ctx, sec, plant, fr, s)
    ev = V.evidence(p, spec, quick=quick)
    _sweep(ctx, sec, ev, s)
    _limit_cycle(ctx, sec, ev.limit_cycles)
    sec.blocks.append(_estimator_table(p, spec, s, quick))
    sec.blocks.append(_implementation_notes(p, spec, s))
    sec.comparisons.extend(V.comparisons(p, spec, quick=quick, evidence_=ev))
    sec.blocks.append(_measured_table(p, fr, m))
    return sec


def _step_and_contrast(
    ctx: ReportContext, sec: Section, plant: str, fr: YawFriction, s: BangBangSettings
) -> dict[str, Any]:
    """Figure 6.6.1 and the contrast with the linear loop; returns what they measured."""
    p, spec, quick = ctx.params, ctx.spec, ctx.quick
    dur = 4.0 if quick else 10.0
    r = SB.run_bang_bang(p, spec, plant=plant, friction=fr, duration=dur)
    sec.figures.append(
        ctx.savefig(
            _fig_661(
                r,
                f"Figure 6.6.1 a-j: gain-scheduled bang-bang controller, 1 rad heading "
                f"step, {plant} plant, kinematic friction {fr.kinematic:g} N m",
            ),
            "fig-6.6.1",
            "Figure 6.6.1 a-j: heading step with the bang-bang controller",
            f"Pulses of {s.amplitude:g} N m (motor) within hold intervals of "
            f"{s.hold_interval:g} s at T = {s.sample_period:g} s. The heading moves in discrete "
            "increments; the friction estimate (j) settles on the kinematic level within a "
            "few intervals (the deceleration the linear model already predicts, viscous "
            "friction and roll coupling, is subtracted; the thesis's lumped estimate "
            "includes it, hence its steps in figure 6.6.1j).",
        )
    )
    sel = r.time >= r.time[-1] - min(3.0, 0.3 * dur)
    est = float(np.mean(r.estimate("friction_estimate")[sel]))
    rn = SB.run_bang_bang(
        p, spec, plant=plant, friction=fr, duration=dur, sensors=sensor_preset("thesis", p), seed=11
    )
    est_noisy = float(np.mean(rn.estimate("friction_estimate")[sel[: rn.time.size]]))
    err_noisy = float(np.mean(np.abs(1.0 - rn.state("psi")[sel[: rn.time.size]])))
    # ---- contrast with the linear loop
    runs = BS.contrast(p, spec, plant=plant, friction=fr, duration=dur + 5.0)
    sec.figures.append(
        ctx.savefig(
            _fig_contrast(runs, fr, p.n_t),
            "bang-bang-contrast",
            "The linear heading loop stalls under friction; the bang-bang loop does not",
            "Left: the complete lateral LQG controller of 4.8.2 (figure 4.8.2.5c). Its motor "
            "torque stays below breakaway / n_t, the wheel never breaks free and the heading "
            "does not move. Right: the bang-bang controller, same plant and friction.",
        )
    )
    lin_err = abs(1.0 - float(runs["linear"].state("psi")[-1]))
    bb_err = abs(1.0 - float(runs["bang-bang"].state("psi")[-1]))
    return {
        "est": est,
        "est_noisy": est_noisy,
        "err_noisy": err_noisy,
        "noisy_fell": rn.fell,
        "lin_err": lin_err,
        "bb_err": bb_err,
        "lin_torque": float(np.max(np.abs(runs["linear"].torque("Gamma_t")))),
    }


def _sweep(ctx: ReportContext, sec: Section, ev: Any, s: BangBangSettings) -> None:
    """The friction and hold-interval sweep (figure and table) and the batch map."""
    p, spec, quick = ctx.params, ctx.spec, ctx.quick
    frictions, dtcs, rows = ev.frictions, ev.hold_intervals, ev.sweep
    sec.figures.append(
        ctx.savefig(
            _fig_sweep(rows, frictions, dtcs),
            "bang-bang-sweep",
            "Unknown friction and hold interval: heading error, limit cycle, estimate error",
            "Linear lateral plant with stick-slip friction, 1 rad heading step, fixed gains; "
            "measured over the last 3 s of 10 s. Estimate error relative to the kinematic "
            "level.",
        )
    )
    trs = "".join(
        f"<tr><td>{r_.friction:g}</td><td>{r_.hold_interval:g}</td>"
        f"<td>{'yes' if r_.fell else 'no'}</td><td>{_fmt(r_.heading_error)}</td>"
        f"<td>{_fmt(r_.limit_cycle_amplitude)}</td><td>{_fmt(r_.friction_estimate)}</td>"
        f"<td>{_fmt(r_.friction_estimate_error)}</td><td>{r_.stuck_fraction:.2f}</td></tr>"
        for r_ in rows
    )
    sec.blocks.append(
        "<h3>Friction and hold-interval sweep</h3><table><tr><th>kinematic friction (N m)</th>"
        "<th>Delta t_c (s)</th><th>fell</th><th>mean |heading error| (rad)</th>"
        "<th>limit-cycle amplitude (rad)</th><th>friction estimate (N m)</th>"
        "<th>estimate error (relative)</th><th>stuck fraction</th></tr>" + trs + "</table>"
    )
    # "no degradation": no fall and a mean heading error below 0.2 rad at every friction
    # level up to 2 N m
    fm = BS.friction_map(
        p,
        spec,
        np.geomspace(0.01, 30.0, 8 if quick else 25),
        np.arange(0.02, 0.2001, 0.06 if quick else 0.01),
        duration=6.0 if quick else 10.0,
    )
    sec.figures.append(
        ctx.savefig(
            _fig_map(fm),
            "bang-bang-map",
            "Friction level by hold interval: final heading error and falls (batch runs)",
            "Summary-only batch runs of the simulator (final state after 10 s). The pulses "
            f"exert n_t Gamma_f = {p.n_t * s.amplitude:g} N m at the frame: with stiction "
            f"{SB.DEFAULT_STICTION_RATIO:g} times the kinematic level the wheel cannot break "
            f"free beyond a kinematic level of {p.n_t * s.amplitude / SB.DEFAULT_STICTION_RATIO:.3g} "
            "N m. Right: the linear heading loop's error reaches the whole step once its "
            "torques stay below breakaway.",
        )
    )


def _limit_cycle(ctx: ReportContext, sec: Section, lc: Any) -> None:
    """6.6.1: the predicted limit cycle against the pulse train and the closed loop."""
    sec.figures.append(
        ctx.savefig(
            _fig_limit_cycle(lc),
            "bang-bang-limit-cycle",
            "6.6.1: limit cycle predicted from the impulse balance against simulation",
            "Heading held at zero after a small roll error, linear plant, fixed gains, "
            "measured over the last 4 s. Prediction: one-sample pulses reversing the yaw "
            "rate every interval (6.6.1.1 with psi_dot_2 = -psi_dot_1).",
        )
    )
    lrows = "".join(
        f"<tr><td>{x.amplitude:g}</td><td>{x.friction:g}</td>"
        f"<td>{x.predicted_frequency:g} / {x.predicted_alternating_frequency:g}</td>"
        f"<td>{x.train_frequency:.3g}</td><td>{x.measured_frequency:.3g}</td>"
        f"<td>{x.predicted_rate:.3g}</td><td>{x.train_rate:.3g}</td>"
        f"<td>{x.measured_rate:.3g}</td><td>{x.predicted_heading_amplitude:.3g}</td>"
        f"<td>{x.train_heading_amplitude:.3g}</td>"
        f"<td>{x.measured_heading_amplitude:.3g}</td><td>{x.pulse_fraction:.2f}</td>"
        f"<td>{x.typical_width:g}</td></tr>"
        for x in lc
    )
    sec.blocks.append(
        "<h3>Limit cycle (6.6.1): predicted, open-loop pulse train, closed loop</h3>"
        "<table><tr><th>Gamma_f (N m)</th><th>friction (N m)</th>"
        "<th>predicted frequency 1/Dt_c / 1/(2 Dt_c) (Hz)</th><th>train (Hz)</th>"
        "<th>closed loop (Hz)</th><th>predicted |yaw rate| before pulse (rad/s)</th>"
        "<th>train</th><th>closed loop</th><th>predicted heading amplitude (rad)</th>"
        "<th>train</th><th>closed loop</th><th>closed loop: intervals with a pulse</th>"
        "<th>pulse width (s)</th></tr>" + lrows + "</table>"
        "<p>"
        + html.escape(
            "The open-loop train (one-sample pulses of alternating sign every interval, "
            "started on the predicted cycle, stick-slip friction) is the cycle the impulse "
            "balance describes, and it reproduces the predicted yaw rate and heading "
            "amplitude to a few percent while friction lets the yaw motion slide through "
            "the interval. Its yaw rate reverses every interval, so its period is "
            "2 Delta t_c: it oscillates at 1 / (2 Delta t_c); 1 / Delta t_c is the rate of "
            "the pulses. In closed loop the linear controller asks for a pulse only in some "
            "intervals (the fraction above), so the oscillation is slower and its heading "
            "amplitude several times larger; a pulse meets the yaw motion at rest, near the "
            "predicted b or near 2b, depending on the case: there is no single "
            "per-interval cycle."
        )
        + "</p>"
    )


def _estimator_table(p: Parameters, spec: DesignSpec, s: BangBangSettings, quick: bool) -> str:
    """The friction estimate with the model's deceleration subtracted against lumped."""
    est_rows = []
    for Fk in [0.01, 0.1, 1.0] if quick else [0.01, 0.03, 0.1, 0.3, 1.0, 3.0]:
        vals = []
        for sub in (True, False):
            rr = SB.run_bang_bang(
                p,
                spec,
                plant="linear",
                friction=YawFriction.from_ratio(Fk, STICTION_RATIO),
                settings=s.with_(subtract_model=sub),
                duration=6.0,
                gains="fixed",
            )
            vals.append(float(np.mean(rr.estimate("friction_estimate")[rr.time >= 3.0])))
        est_rows.append(f"<tr><td>{Fk:g}</td><td>{vals[0]:.4g}</td><td>{vals[1]:.4g}</td></tr>")
    return (
        "<h3>Friction estimate: model deceleration subtracted against lumped (6.5)</h3>"
        "<table><tr><th>kinematic friction (N m)</th><th>estimate, model subtracted "
        "(default)</th><th>estimate, lumped as in the thesis</th></tr>"
        + "".join(est_rows)
        + "</table><p>"
        + html.escape(
            "Linear plant, fixed gains, 1 rad heading step, mean over 3-6 s. The lumped "
            "estimate also holds the viscous friction f_psi |psi_dot| and the roll coupling "
            "that the linear model (and so the Kalman filter) already contains; at low "
            "friction levels these dominate it."
        )
        + "</p>"
    )


def _implementation_notes(p: Parameters, spec: DesignSpec, s: BangBangSettings) -> str:
    """Units, signs and the quantisation of the pulse."""
    dead = s.amplitude * s.sample_period / (2 * s.hold_interval)
    return (
        "<h3>Implementation notes</h3><p>"
        + html.escape(
            "Units and signs of 6.5: Gamma_c and Gamma_f are motor torques and the friction "
            "estimate is a torque at the contact, so the pulse is stretched by "
            f"F / n_t (n_t = {p.n_t:g}) in the direction of the yaw rate expected over the "
            "interval; the estimate is kept as a non-negative level "
            "F = -I3 (d psi_dot/dt) sign(psi_dot), fitted by least squares over the "
            "zero-torque samples, and the Kalman filter's time update is given the torque "
            "actually applied plus the estimated friction (A.14 makes the contact torque "
            "act on the lateral states as the turntable torque does, divided by n_t). "
            "Quantisation: rounding each pulse to the nearest sample alone leaves a dead "
            f"band |Gamma_c| < Gamma_f T / (2 Delta t_c) = {dead:.3g} N m, wider than the "
            f"heading loop's command for a 1 rad error (|K_psi| = {abs(spec.lateral.heading_gain):g} "
            "N m/rad): with it the robot never turns. The controller therefore carries "
            "the undelivered impulse to the next interval (quantisation='carry'); "
            "'nearest' and 'ceil' (at least one sample) are available for comparison."
        )
        + "</p>"
    )


def _measured_table(p: Parameters, fr: YawFriction, m: dict[str, Any]) -> str:
    """What the figures measured, as an HTML table."""
    return (
        "<h3>Measured</h3><table><tr><th>quantity</th><th>value</th></tr>"
        f"<tr><td>yaw inertia I3 = I3_W + I3_F (kg m^2)</td><td>{yaw_inertia(p):g}</td></tr>"
        f"<tr><td>friction estimate at the end of figure 6.6.1 (N m; true kinematic "
        f"{fr.kinematic:g})</td><td>{m['est']:.4g}</td></tr>"
        f"<tr><td>the same with the chapter 2 sensor noise (seed 11); mean |heading "
        f"error| over the last seconds (rad)</td><td>{m['est_noisy']:.4g}; {m['err_noisy']:.3g}"
        f"{' (fell)' if m['noisy_fell'] else ''}</td></tr>"
        f"<tr><td>final heading error, linear loop of 4.8.2 (rad)</td><td>{m['lin_err']:.3g}</td></tr>"
        f"<tr><td>final heading error, bang-bang (rad)</td><td>{m['bb_err']:.3g}</td></tr>"
        f"<tr><td>largest linear-loop motor torque (N m) against breakaway / n_t</td>"
        f"<td>{m['lin_torque']:.3g} &lt; "
        f"{fr.stiction / p.n_t:.3g}</td></tr></table>"
    )
