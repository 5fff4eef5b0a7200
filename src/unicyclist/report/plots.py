"""Plotting helpers shared by the report sections: Bode plots, root loci, s-plane maps.

Each returns a matplotlib Figure with labelled axes (quantity and unit); the caller
titles it with the thesis figure it reproduces and saves it.
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from unicyclist import analysis

__all__ = ["bode", "magnitude", "pole_zero_map", "root_locus", "step"]


def _omega(lo: float, hi: float) -> np.ndarray:
    return np.logspace(np.log10(lo), np.log10(hi), 600)


def bode(
    systems: Sequence[control.LTI],
    labels: Sequence[str],
    title: str,
    *,
    lo: float = 1e-2,
    hi: float = 1e2,
    phase_offset_deg: float = 0.0,
    mark_crossover: bool = False,
) -> Figure:
    """Magnitude (dB) and phase (deg) against frequency (rad/s)."""
    w = _omega(lo, hi)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for sys, lab in zip(systems, labels, strict=True):
        fr = analysis.frequency_response(sys, w)
        ax1.semilogx(w, fr.magnitude_db, label=lab)
        ax2.semilogx(w, fr.phase_deg + phase_offset_deg, label=lab)
        if mark_crossover:
            wc = analysis.crossover_frequency(sys, lo, hi)
            if np.isfinite(wc):
                ax1.axvline(wc, color="grey", ls=":", lw=1)
                ax1.annotate(
                    f"crossover {wc:.2f} rad/s",
                    (wc, 0),
                    textcoords="offset points",
                    xytext=(5, 8),
                    fontsize=8,
                )
    ax1.axhline(0, color="k", lw=0.6)
    ax1.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)" + (f", shifted {phase_offset_deg:+g}" if phase_offset_deg else ""))
    ax2.set_xlabel("frequency (rad/s)")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    ax1.set_title(title)
    fig.tight_layout()
    return fig


def magnitude(
    systems: Sequence[control.LTI],
    labels: Sequence[str],
    title: str,
    *,
    lo: float = 1e-2,
    hi: float = 1e2,
    hline_db: float | None = None,
) -> Figure:
    """Magnitude only (dB) against frequency (rad/s)."""
    w = _omega(lo, hi)
    fig, ax = plt.subplots(figsize=(7, 4))
    for sys, lab in zip(systems, labels, strict=True):
        ax.semilogx(w, analysis.frequency_response(sys, w).magnitude_db, label=lab)
    if hline_db is not None:
        ax.axhline(hline_db, color="grey", ls=":", lw=1)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("magnitude (dB)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def root_locus(
    sys: control.StateSpace,
    gains: ArrayLike,
    title: str,
    *,
    marks: Sequence[tuple[float, str]] = (),
    xlim: tuple[float, float] | None = None,
    ylim: tuple[float, float] | None = None,
) -> Figure:
    """Closed-loop poles of u = k (r - y) as k runs over ``gains``; open-loop poles (x),
    zeros (o) and the poles at the marked gains."""
    ks = np.asarray(gains, float)
    locus = analysis.root_locus(sys, ks)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    for j in range(locus.shape[1]):
        ax.plot(locus[:, j].real, locus[:, j].imag, lw=1.2)
    ol = np.linalg.eigvals(np.asarray(sys.A))
    z = analysis.transmission_zeros(sys)
    ax.plot(ol.real, ol.imag, "kx", ms=8, label="open-loop poles")
    if z.size:
        ax.plot(z.real, z.imag, "ko", mfc="none", ms=8, label="zeros")
    for k, lab in marks:
        p = analysis.root_locus(sys, [k])[0]
        ax.plot(p.real, p.imag, "s", ms=6, label=lab)
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    if xlim:
        ax.set_xlim(*xlim)
    if ylim:
        ax.set_ylim(*ylim)
    ax.set_xlabel("real part (rad/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def pole_zero_map(groups: Sequence[tuple[ArrayLike, str, str]], title: str) -> Figure:
    """s-plane plot of several sets of roots: (values, marker, label)."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for vals, marker, lab in groups:
        v = np.asarray(vals, complex)
        ax.plot(v.real, v.imag, marker, ms=9, mfc="none", mew=1.6, label=lab)
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("real part (rad/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def step(sys: control.LTI, title: str, *, duration: float, ylabel: str, label: str = "") -> Figure:
    """Unit step response of a SISO system (linear, exact)."""
    t = np.linspace(0, duration, 1000)
    resp = control.step_response(sys, t)
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(resp.time, np.squeeze(resp.outputs), label=label or None)
    ax.axhline(1.0, color="grey", ls=":", lw=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    return fig
