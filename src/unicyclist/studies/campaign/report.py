"""A campaign's page (``index.html``) and side-by-side maps of several campaigns.

:func:`write_report` writes the page of one campaign: the overall success rate, success
maps over pairs of varied quantities (:func:`success_map`), failure causes, success per
band and the worst runs, each with the command that reruns it with full histories and
the friction it rode (from :meth:`CampaignSpec.run`, as the batch and the rerun do).

:func:`success_maps` draws one panel per campaign (a riding controller, usually) of the
success rate over bins of two varied quantities, on shared axes and one colour scale, so
that controllers ridden over the same envelope can be compared at a glance.
:func:`failure_causes` counts each campaign's outcomes as shares of its runs.
"""

from __future__ import annotations

import base64
import html
import io
import math
import shlex
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from unicyclist import atomic
from unicyclist.studies.campaign.runs import OUTCOMES
from unicyclist.studies.campaign.spec import QUANTITIES, CampaignSpec

__all__ = ["failure_causes", "rerun_command", "success_map", "success_maps", "write_report"]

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
        1,
        len(names),
        figsize=(2.9 * len(names) + 1.2, 3.3),
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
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


# ------------------------------------------------------------------ one campaign's page


def _png(fig: Any) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _label(spec: CampaignSpec, name: str) -> str:
    unit = QUANTITIES.get(name, ("",))[0] if not name.startswith("params.") else ""
    return f"{name} ({unit})" if unit else name


def success_map(df: Any, spec: CampaignSpec, x: str, y: str, bins: int | None = None) -> Any:
    """Figure: success rate over bins of two varied quantities (runs per cell written in)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = (df["outcome"] == "ok").to_numpy(float)
    if bins is None:  # about ten runs per cell, 3 to 12 bins per axis
        bins = int(min(12, max(3, math.sqrt(len(df) / 10))))
    xv, yv = df[x].to_numpy(), df[y].to_numpy()

    def edges(v: Any, name: str) -> Any:
        if spec.vary[name].kind == "values":
            u = np.unique(v)
            if u.size == 1:
                return np.array([u[0] - 0.5, u[0] + 0.5])
            mids = 0.5 * (u[1:] + u[:-1])
            return np.concatenate([[2 * u[0] - mids[0]], mids, [2 * u[-1] - mids[-1]]])
        return np.linspace(np.min(v), np.max(v), bins + 1)

    ex, ey = edges(xv, x), edges(yv, y)
    n, _, _ = np.histogram2d(xv, yv, bins=[ex, ey])
    k, _, _ = np.histogram2d(xv, yv, bins=[ex, ey], weights=ok)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / n, np.nan)
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    mesh = ax.pcolormesh(ex, ey, rate.T, vmin=0.0, vmax=1.0, cmap="RdYlGn", shading="flat")
    if n.size <= 100:
        for i in range(n.shape[0]):
            for j in range(n.shape[1]):
                if n[i, j] > 0:
                    ax.text(
                        0.5 * (ex[i] + ex[i + 1]),
                        0.5 * (ey[j] + ey[j + 1]),
                        f"{int(n[i, j])}",
                        ha="center",
                        va="center",
                        fontsize=6,
                    )
    fig.colorbar(mesh, ax=ax, label="success rate")
    ax.set_xlabel(_label(spec, x))
    ax.set_ylabel(_label(spec, y))
    what = {"ride": "rides", "mission": "missions", "stop-and-hold": "stops"}.get(
        spec.scenario, "holds"
    )
    ax.set_title(f"{spec.controller}: {what} that succeed (runs per cell written in)", fontsize=9)
    return fig


def _band_row(b: dict[str, Any]) -> str:
    band = f"{b['lo']:.3g}" if b["lo"] == b["hi"] else f"{b['lo']:.3g} – {b['hi']:.3g}"
    rate = "" if b["rate"] is None else f"{b['rate']:.1%}"
    ci = "" if b["wilson95"] is None else f"{b['wilson95'][0]:.1%} – {b['wilson95'][1]:.1%}"
    return f"<tr><td>{band}</td><td>{b['runs']}</td><td>{rate}</td><td>{ci}</td></tr>"


def _worst_row(r: Any, spec: CampaignSpec, out: Path) -> str:
    run = spec.run(int(r["run_id"]))
    t = "" if math.isnan(r["t_fall"]) else f"{r['t_fall']:.2f}"
    vals = "".join(f"<td>{r[v]:.3g}</td>" for v in spec.varied)
    command = rerun_command(out, run.run_id)
    return (
        f"<tr><td>{run.run_id}</td><td>{html.escape(str(r['outcome']))}</td><td>{t}</td>"
        f"{vals}<td>{run.kinematic:.3g} / {run.stiction:.3g}</td>"
        f"<td><code>{html.escape(command)}</code></td></tr>"
    )


def _worst(df: Any, count: int = 10) -> Any:
    bad = df[df["outcome"] != "ok"].copy()
    fell = bad["t_fall"].notna()
    # then the worst tracking (a ride) or the largest drift (a hold)
    miss = bad["heading_error"].fillna(0) + bad["max_drift"].fillna(0)
    bad["_rank"] = np.where(fell, bad["t_fall"], 1e9 - miss)
    return bad.sort_values(["_rank", "run_id"]).head(count)


def rerun_command(store: Any, run_id: int) -> str:
    """The command that reruns one campaign run with full histories (``store``: a
    :class:`CampaignStore` or its folder)."""
    out = Path(getattr(store, "out", store))
    spec_path = out / "spec.toml"
    return (
        f"unicyclist campaign {shlex.quote(str(spec_path))} --out {shlex.quote(str(out))}"
        f" --rerun {int(run_id)}"
    )


def _sections(df: Any, spec: CampaignSpec, summary: dict[str, Any], out: Path) -> dict[str, str]:
    first = ["wheel_speed", "friction"]
    order = [v for v in first if v in spec.varied] + [v for v in spec.varied if v not in first]
    cont = [v for v in order if len(np.unique(df[v].to_numpy())) > 1]
    pairs = [(a, b) for i, a in enumerate(cont) for b in cont[i + 1 :]][:6]
    imgs = [
        f'<figure><img alt="success map {html.escape(a)} by {html.escape(b)}" '
        f'src="data:image/png;base64,{_png(success_map(df, spec, a, b))}"></figure>'
        for a, b in pairs
    ]
    causes = "".join(
        f"<tr><td>{html.escape(o)}</td><td>{c}</td><td>{c / max(len(df), 1):.1%}</td></tr>"
        for o, c in summary["failure_causes"].items()
        if c
    )
    band_html = []
    for name, bands in summary["bands"].items():
        cells = "".join(_band_row(b) for b in bands)
        band_html.append(
            f"<h3>{html.escape(_label(spec, name))}</h3><table><tr><th>band</th><th>runs</th>"
            f"<th>success</th><th>95 % Wilson</th></tr>{cells}</table>"
        )
    worst = "".join(_worst_row(r, spec, out) for _, r in _worst(df).iterrows())
    return {
        "maps": "".join(imgs) or "<p>(fewer than two quantities vary)</p>",
        "causes": causes,
        "bands": "".join(band_html),
        "worst": worst,
        "vhead": "".join(f"<th>{html.escape(_label(spec, v))}</th>" for v in spec.varied),
    }


def _invalid(summary: dict[str, Any]) -> str:
    """What the page says of the draws that were no physical robot (not ridden)."""
    n = int(summary.get("runs_invalid", 0))
    if not n:
        return ""
    return (
        f"; {n} drew no physical robot and were not ridden, so the success rate is over the "
        f"other {summary['success']['runs']}"
    )


def _doing(spec: CampaignSpec) -> str:
    return {
        "ride": "riding",
        "mission": "riding the whole mission on",
        "stop-and-hold": "stopping from riding and holding on",
    }.get(spec.scenario, "holding at rest on")


def _criteria(spec: CampaignSpec) -> str:
    """What a successful run is, in words."""
    s = spec.success
    if spec.scenario == "mission":
        return (
            f"no fall, the heading within {s.heading_error:g} rad of its command at the end "
            f"of each leg after a change, back at rest in time, and the contact point within "
            f"{s.drift:g} m of where each hold began"
        )
    if spec.scenario == "stop-and-hold":
        return (
            f"no fall, back at rest in time, and the contact point within {s.drift:g} m "
            "of where the hold after the stop began"
        )
    if spec.scenario != "ride":
        return f"no fall, and the contact point always within {s.drift:g} m of where the hold began"
    return (
        f"no fall, settled heading error ≤ {s.heading_error:g} rad and wheel-speed error ≤ "
        f"max({s.speed_error:g} rad/s, {s.speed_error_relative:.0%} of the commanded speed) "
        f"over the last {s.settle_time:g} s"
    )


def write_report(store: Any, spec: CampaignSpec, summary: dict[str, Any]) -> Path:
    """Write ``index.html``: overall rate, success maps, failure causes, worst cases."""
    df = store.read()
    p = _sections(df, spec, summary, store.out)
    s = summary["success"]
    ci = s["wilson95"] or [math.nan, math.nan]
    page = f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>Campaign {html.escape(spec.controller)} on the {html.escape(spec.plant)} plant</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:2px 8px;
font-size:90%}}figure{{display:inline-block;margin:.3em}}code{{font-size:85%}}</style></head><body>
<h1>Campaign: {html.escape(spec.controller)} {_doing(spec)} the {html.escape(spec.plant)} plant</h1>
<p>{summary["runs_committed"]} of {spec.runs} runs of {spec.duration:g} s (seed {spec.seed}),
each command reaching the motors {spec.computation_delay * 1e3:g} ms after its sample{_invalid(summary)}.
Success ({_criteria(spec)}):
<b>{(s["rate"] or 0):.1%}</b> (95 % Wilson interval {ci[0]:.1%} – {ci[1]:.1%}).</p>
<h2>Success maps</h2>{p["maps"]}
<h2>Failure causes</h2><table><tr><th>outcome</th><th>runs</th><th>share</th></tr>{p["causes"]}</table>
<h2>Success per band</h2>{p["bands"]}
<h2>Worst cases</h2><p>Falls first, earliest first; each command reruns the run with full
histories (figure, data.csv, data.nc).</p>
<table><tr><th>run</th><th>outcome</th><th>t_fall (s)</th>{p["vhead"]}
<th>friction ridden, kinematic / stiction (N m)</th><th>rerun</th></tr>{p["worst"]}</table>
<p>Spec as run: <code>spec.toml</code>; dataset: <code>runs.parquet/</code>; numbers:
<code>summary.json</code>.</p></body></html>
"""
    return atomic.write_text(store.out / "index.html", page)
