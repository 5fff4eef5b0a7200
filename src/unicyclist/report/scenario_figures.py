"""Figures of simulation results: one panel per group of quantities, plants overlaid."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from unicyclist import states as st
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.scenarios import Scenario
from unicyclist.sim.scenarios.schedule_ramp import RampSettings
from unicyclist.studies.schedule_ramp import RampOutcome, describe_outcome

__all__ = ["plot_ramp", "plot_scenario", "quantity", "unit_of"]

_LABELS = {
    "Omega": r"$\Omega$",
    "theta_dot": r"$\dot\theta$",
    "theta": r"$\theta$",
    "phi_dot": r"$\dot\phi$",
    "phi": r"$\phi$",
    "psi_dot": r"$\dot\psi$",
    "psi": r"$\psi$",
    "eta_dot": r"$\dot\eta$",
    "Gamma_w": r"$\Gamma_w$",
    "Gamma_t": r"$\Gamma_t$",
    "Gamma": r"$\Gamma$",
    "F": "$F$",
    "tau": r"$\tau$",
    "x": "$x$",
    "y": "$y$",
}
_EXTRA_UNITS = {"Gamma": "N m", "tau": "N m", "ramp": "N m/s"}
_STYLES = ("-", "--", ":", "-.")


def unit_of(name: str) -> str:
    base = name.removesuffix("_hat").removesuffix("_cmd")
    return st.UNITS.get(base, _EXTRA_UNITS.get(base, ""))


def label_of(name: str) -> str:
    if name.endswith("_hat"):
        base = _LABELS.get(name[:-4], name[:-4])
        return r"$\hat{" + base.strip("$") + "}$"
    if name.endswith("_cmd"):
        return _LABELS.get(name[:-4], name[:-4]) + " command"
    return _LABELS.get(name, name)


def quantity(result: SimulationResult, name: str) -> np.ndarray | None:
    """A named quantity of a result (state, estimate, torque, command), None if absent."""
    if name in result.state_names:
        return result.state(name)
    if name in result.estimate_names:
        return result.estimate(name)
    if name in result.input_names:
        return result.torque(name)
    if name.endswith("_cmd") and name[:-4] in result.input_names:
        return result.torque(name[:-4], commanded=True)
    return None


def _path_is_tall(results: Mapping[str, SimulationResult]) -> bool:
    """Whether the ground paths together extend further in y than in x."""
    xs = [r.state("x") for r in results.values() if "x" in r.state_names]
    ys = [r.state("y") for r in results.values() if "y" in r.state_names]
    x, y = np.concatenate(xs), np.concatenate(ys)
    return bool(np.ptp(y[np.isfinite(y)]) > np.ptp(x[np.isfinite(x)]))


def plot_scenario(scenario: Scenario, results: Mapping[str, SimulationResult]) -> Figure:
    """The scenario's panels with every result overlaid (legend: plant label)."""
    # a panel none of the results can fill is left out rather than drawn empty
    panels = [
        names
        for names in scenario.panels
        if any(quantity(res, q) is not None for q in names for res in results.values())
    ]
    has_path = scenario.ground_path and any(
        "x" in res.state_names and "y" in res.state_names for res in results.values()
    )
    tall = has_path and _path_is_tall(results)
    if tall:  # the path to the right of the time panels, over their whole height
        nrow = max(1, int(np.ceil(len(panels) / 2)))
        fig = plt.figure(figsize=(6.2 * 2 + 4.2, 2.6 * nrow + 0.6))
        gs = fig.add_gridspec(nrow, 3, width_ratios=(1, 1, 0.68))
        m = len(panels)
        flat = [
            fig.add_subplot(gs[i // 2, :2] if (i == m - 1 and m % 2) else gs[i // 2, i % 2])
            for i in range(m)
        ]
        flat.append(fig.add_subplot(gs[:, 2]))
    else:  # two columns; a wide path (or the last of an odd count) takes a whole row
        n = len(panels) + (1 if has_path else 0)
        ncol = 2 if n > 2 else 1
        nrow = int(np.ceil(n / ncol))
        fig = plt.figure(figsize=(6.2 * ncol, 2.6 * nrow + 0.6))
        gs = fig.add_gridspec(nrow, ncol)
        flat = [
            fig.add_subplot(
                gs[i // ncol, :] if (i == n - 1 and n % ncol) else gs[i // ncol, i % ncol]
            )
            for i in range(n)
        ]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, names in zip(flat, panels, strict=False):
        units: list[str] = []
        for qi, q in enumerate(names):
            u = unit_of(q)
            if u and u not in units:
                units.append(u)
            for ri, res in enumerate(results.values()):
                v = quantity(res, q)
                if v is None:
                    continue
                ax.plot(
                    res.time,
                    v,
                    _STYLES[ri % len(_STYLES)],
                    color=colours[qi % 10],
                    label=label_of(q) if ri == 0 else None,
                    lw=1.4,
                )
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(
            ", ".join(label_of(q) for q in names) + (f" ({', '.join(units)})" if units else "")
        )
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7, loc="best")
        for res in results.values():
            for e in res.events:
                if e.stops_run:
                    ax.axvline(e.time, color="red", lw=0.8, ls=":")
    if has_path:
        ax = flat[len(panels)]
        for ri, (label, res) in enumerate(results.items()):
            if "x" in res.state_names:
                ax.plot(res.state("x"), res.state("y"), _STYLES[ri % 4], label=label)
                ax.plot(res.state("x")[0], res.state("y")[0], "ko", ms=4)
        ax.set_xlabel("ground position x (m)")
        ax.set_ylabel("ground position y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("ground path of the contact point", fontsize=9)
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle(scenario.title, fontsize=10)
    fig.tight_layout()
    if len(results) > 1:
        from matplotlib.lines import Line2D

        handles = [
            Line2D([], [], color="k", ls=_STYLES[i % len(_STYLES)], label=f"{k} plant")
            for i, k in enumerate(results)
        ]
        fig.legend(
            handles=handles,
            loc="lower center",
            ncol=len(handles),
            fontsize=8,
            bbox_to_anchor=(0.5, -0.02),
            frameon=False,
        )
        fig.subplots_adjust(bottom=0.08 + 0.1 / nrow)
    return fig


def plot_ramp(
    runs: dict[str, tuple[SimulationResult, RampOutcome]], *, plant: str, title: str = ""
) -> Figure:
    """Wheel speed, heading, roll and pitch of both runs; each legend says held or fell."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    styles = {"scheduled": "b-", "fixed": "r--"}
    for g, (r, o) in runs.items():
        W0 = r.metadata.get("controller", {}).get("design_wheel_speed")
        lab = "scheduled" if g == "scheduled" else f"fixed ({W0:g} rad/s design)"
        lab += ": " + describe_outcome(o)
        st = styles.get(g, "k-")
        axes[0].plot(r.time, r.state("Omega"), st, lw=1.2, label=lab)
        axes[1].plot(r.time, r.state("psi"), st, lw=1.2, label=lab)
        axes[2].plot(r.time, r.state("phi"), st, lw=1.2, label=lab)
        axes[3].plot(r.time, r.state("theta"), st, lw=1.2, label=lab)
        for e in r.events:
            if e.stops_run:
                for a in axes:
                    a.axvline(e.time, color="r", lw=0.8, ls=":")
                axes[2].annotate(
                    e.kind.replace("_", " "),
                    (e.time, 0.0),
                    fontsize=8,
                    color="r",
                    xytext=(-40, 20),
                    textcoords="offset points",
                )
    r0 = runs["scheduled"][0] if "scheduled" in runs else next(iter(runs.values()))[0]
    ramp = RampSettings(**r0.metadata["ramp"])
    W = float(r0.metadata["plant"]["wheel_speed"])
    axes[0].plot(r0.time, ramp.wheel_speed(W)(r0.time), "k:", lw=1.0, label="command")
    axes[1].plot(r0.time, ramp.heading()(r0.time), "k:", lw=1.0, label="command")
    axes[0].set_ylabel(r"wheel speed $\Omega$ (rad/s)")
    axes[1].set_ylabel(r"heading $\psi$ (rad)")
    axes[2].set_ylabel(r"roll $\phi$ (rad)")
    axes[3].set_ylabel(r"pitch $\theta$ (rad)")
    axes[3].set_xlabel("time t (s)")
    top = ramp.top_ratio * W
    axes[0].set_ylim(0.0, 1.6 * top)
    axes[1].set_ylim(-2.0 * abs(ramp.heading_step) - 0.1, 2.0 * abs(ramp.heading_step) + 0.1)
    axes[2].set_ylim(-0.8, 0.8)
    axes[3].set_ylim(-0.8, 0.8)
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle(
        title
        or f"Wheel-speed ramp {W:g} to {top:g} rad/s with heading steps, "
        f"scheduled against fixed lateral gains ({plant} nonlinear plant)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
