"""Side-by-side success maps and failure causes of several campaigns with the same draws.

:func:`success_maps` draws one panel per campaign (a riding controller, usually) of the
success rate over bins of two varied quantities, on shared axes and one colour scale, so
that controllers ridden over the same envelope can be compared at a glance.
:func:`failure_causes` counts each campaign's outcomes as shares of its runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from unicyclist.studies.campaign import OUTCOMES

__all__ = ["failure_causes", "success_maps"]

LABELS = {
    "wheel_speed": "commanded wheel speed W (rad/s)",
    "friction": "kinematic yaw friction (N m)",
    "roll0_deg": "initial roll (deg)",
    "pitch0_deg": "initial pitch (deg)",
}


def _edges(values: list[Any], bins: int) -> Any:
    lo = min(float(np.min(v)) for v in values)
    hi = max(float(np.max(v)) for v in values)
    if not hi > lo:
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, bins + 1)


def success_maps(
    frames: Mapping[str, Any],
    x: str = "wheel_speed",
    y: str = "friction",
    *,
    bins: tuple[int, int] | None = None,
    title: str = "",
) -> Any:
    """One success-rate panel per campaign, side by side on shared axes.

    Parameters
    ----------
    frames
        Panel title -> a campaign's dataset (a ``pandas.DataFrame`` with ``outcome`` and
        the columns ``x`` and ``y``; :meth:`unicyclist.studies.campaign.CampaignStore.read`).
    x, y
        The varied quantities on the axes.
    bins
        Bins along x and y (default: about ten runs per cell of the smallest campaign,
        3 to 10 per axis).
    title
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Cells without runs are blank; each panel's title gives its overall success rate.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(frames)
    if not names:
        raise ValueError("success_maps needs at least one campaign")
    n_min = min(len(frames[k]) for k in names)
    if bins is None:
        b = int(min(10, max(3, math.sqrt(n_min / 10))))
        bins = (b, b)
    ex = _edges([frames[k][x].to_numpy() for k in names], bins[0])
    ey = _edges([frames[k][y].to_numpy() for k in names], bins[1])
    fig, axes = plt.subplots(
        1, len(names), figsize=(2.9 * len(names) + 1.2, 3.3), sharey=True, squeeze=False,
        layout="constrained",
    )  # fmt: skip
    mesh = None
    for ax, name in zip(axes[0], names, strict=True):
        df = frames[name]
        ok = (df["outcome"] == "ok").to_numpy(float)
        xv, yv = df[x].to_numpy(), df[y].to_numpy()
        n, _, _ = np.histogram2d(xv, yv, bins=[ex, ey])
        k, _, _ = np.histogram2d(xv, yv, bins=[ex, ey], weights=ok)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(n > 0, k / n, np.nan)
        mesh = ax.pcolormesh(ex, ey, rate.T, vmin=0.0, vmax=1.0, cmap="RdYlGn", shading="flat")
        total = ok.mean() if ok.size else math.nan
        ax.set_title(f"{name}: {total:.1%} of {len(df)}", fontsize=9)
        ax.set_xlabel(LABELS.get(x, x), fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel(LABELS.get(y, y), fontsize=8)
    assert mesh is not None
    fig.colorbar(mesh, ax=axes[0].tolist(), label="success rate", shrink=0.9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def failure_causes(frames: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """Share of each campaign's runs per outcome (:data:`unicyclist.studies.campaign.OUTCOMES`).

    Parameters
    ----------
    frames
        Name -> a campaign's dataset with an ``outcome`` column.

    Returns
    -------
    dict
        Name -> {outcome: share of the runs, ``runs``: number of runs}.
    """
    out: dict[str, dict[str, float]] = {}
    for name, df in frames.items():
        n = len(df)
        shares = {o: float((df["outcome"] == o).sum()) / n if n else math.nan for o in OUTCOMES}
        out[name] = {**shares, "runs": float(n)}
    return out
