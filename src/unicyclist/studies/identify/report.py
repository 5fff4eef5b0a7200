"""The identification report: one HTML page with its figures.

Sections: the fit (residuals per sensor, start against fitted), prediction on the
validation logs (measured readings against the fitted robot's predictions a fixed time
ahead), the parameter table with standard errors and 95 % intervals (undetermined
parameters marked), the derived quantities, the identifiability analysis (singular
values, the combinations along the determined directions, the correlation matrix), the
friction, and the chapter 3 and 4 designs computed for the starting and the fitted robot.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from unicyclist.design.spec import DesignSpec
from unicyclist.params import FIELD_NAMES, Parameters
from unicyclist.studies.identify.fit import Identification, Prediction, _model, run_filter

__all__ = ["write_report"]

_UNITS = {
    "Omega": "rad/s",
    "theta_dot": "rad/s",
    "theta": "rad",
    "phi_dot": "rad/s",
    "phi": "rad",
    "psi_dot": "rad/s",
    "psi": "rad",
    "eta_dot": "rad/s",
}


def _fmt(v: float, digits: int = 4) -> str:
    if v is None or not math.isfinite(v):
        return "&ndash;"
    return f"{v:.{digits}g}"


def _residual_figure(res: Identification, path: Path) -> None:
    mdl, rhs = _model(res.model)
    d = res.data[0]
    p_fit = np.array([res.values[k] for k in FIELD_NAMES])
    p_start = np.array([res.start.to_dict()[k] for k in FIELD_NAMES])
    E_fit, _ = run_filter(rhs, p_fit, res.friction["kinematic"], d, mdl)
    E_start, _ = run_filter(
        rhs, p_start, 0.0 if res.kinematic is None else res.kinematic.start, d, mdl
    )
    names = d.log.names
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 1.5 * len(names) + 1), sharex=True)
    axes = np.atleast_1d(axes)
    t = d.log.time
    for i, (ax, s) in enumerate(zip(axes, names, strict=True)):
        ax.plot(t, E_start[:, i], lw=0.5, color="0.6", label="starting values")
        ax.plot(t, E_fit[:, i], lw=0.5, color="C0", label="fitted")
        ax.set_ylabel(f"{s}\n[noise s.d.]", fontsize=8)
        lim = max(4.0, float(np.percentile(np.abs(E_fit[d.skip :, i]), 99.5)) * 1.5)
        ax.set_ylim(-lim, lim)
        ax.axvspan(t[0], t[d.skip], color="0.92")
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time, s")
    fig.suptitle(
        f"One-step prediction errors on {Path(d.log.path).name} (grey band: "
        "filter transient, not fitted)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _validation_figure(pred: Prediction, start: Prediction, path: Path) -> None:
    lg = pred.log
    names = [s for s in ("Omega", "theta", "phi", "psi_dot", "eta_dot") if s in lg.names]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 1.6 * len(names) + 1), sharex=True)
    axes = np.atleast_1d(axes)
    t = lg.time
    for ax, s in zip(axes, names, strict=True):
        i = lg.names.index(s)
        ax.plot(t, lg.measurements[:, i], lw=0.6, color="k", label="measured")
        ok = np.isfinite(start.predicted[:, i])
        ax.plot(
            t[ok],
            start.predicted[ok, i],
            ".",
            ms=2,
            color="C3",
            label=f"starting values, {start.horizon:g} s ahead",
        )
        ok = np.isfinite(pred.predicted[:, i])
        ax.plot(
            t[ok],
            pred.predicted[ok, i],
            ".",
            ms=2,
            color="C0",
            label=f"fitted, {pred.horizon:g} s ahead",
        )
        ax.set_ylabel(f"{s}, {_UNITS[s]}", fontsize=8)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time, s")
    fig.suptitle(
        f"Validation log {Path(lg.path).name}: readings predicted {pred.horizon:g} s "
        "ahead from the filtered state",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _identifiability_figure(res: Identification, path: Path) -> None:
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    k = np.arange(1, res.singular_stderr.size + 1)
    se = np.asarray(res.singular_stderr, dtype=float)
    det = se < res.tolerance
    finite = se[np.isfinite(se) & (se > 0)]
    # directions the data do not move (infinite error) drawn at the top of the axes
    top = 10.0 * max(float(finite.max()) if finite.size else 1.0, res.tolerance)
    shown = np.where(np.isfinite(se) & (se > 0), se, top)
    a1.semilogy(k[det], shown[det], "o", color="C0", label="determined")
    a1.semilogy(k[~det], shown[~det], "x", color="C3", label="undetermined")
    a1.axhline(res.tolerance, color="0.5", ls="--", lw=0.8, label="tolerance")
    a1.set_xlabel("direction (right singular vector)")
    a1.set_ylabel("relative standard error of the combination")
    a1.set_title("Identifiability: Jacobian singular directions", fontsize=10)
    a1.legend(fontsize=8)
    names = list(res.fitted)
    C = np.nan_to_num(res.correlation)
    im = a2.imshow(C, vmin=-1, vmax=1, cmap="RdBu_r")
    a2.set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    a2.set_yticks(range(len(names)), names, fontsize=7)
    a2.set_title("Correlation of the fitted parameters", fontsize=10)
    fig.colorbar(im, ax=a2, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _combination(weights: dict[str, float]) -> str:
    items = sorted(weights.items(), key=lambda kv: -abs(kv[1]))
    big = [(k, w) for k, w in items if abs(w) >= 0.1][:5]
    return " ".join(f"{w:+.2f}&nbsp;ln&nbsp;{html.escape(k)}" for k, w in big)


def _designs(params: Parameters | None, start: Parameters, spec: DesignSpec) -> str:
    from unicyclist.design.lateral import design_lateral
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.errors import UnicyclistError

    rows = []
    for label, p in (("starting values", start), ("fitted", params)):
        if p is None:
            continue
        try:
            lon = design_longitudinal(p, spec.longitudinal)
            lat = design_lateral(p, spec.lateral)
        except UnicyclistError as exc:
            rows.append(
                f"<tr><td>{label}</td><td colspan=4>design failed: "
                f"{html.escape(str(exc))}</td></tr>"
            )
            continue
        k_lon = np.asarray(lon.lqr.gain).ravel()
        k_lat = np.asarray(lat.lqr.gain).ravel()
        lp = np.max(np.real(lon.closed_loop_poles)) if hasattr(lon, "closed_loop_poles") else np.nan
        tp = np.max(np.real(lat.closed_loop_poles))
        rows.append(
            f"<tr><td>{label}</td><td>{' '.join(_fmt(v) for v in k_lon)}</td>"
            f"<td>{_fmt(lp)}</td><td>{' '.join(_fmt(v) for v in k_lat)}</td>"
            f"<td>{_fmt(tp)}</td></tr>"
        )
    # the starting design on the fitted robot: does it still balance it?
    if params is not None:
        try:
            from unicyclist.design.loops import close_loop  # noqa: F401

            lon_s = design_longitudinal(start, spec.longitudinal)
            lat_s = design_lateral(start, spec.lateral)
            A_lon = _closed(params, lon_s, "lon", spec)
            A_lat = _closed(params, lat_s, "lat", spec)
            rows.append(
                "<tr><td>starting design on the fitted robot (state feedback)</td><td></td>"
                f"<td>{_fmt(A_lon)}</td><td></td><td>{_fmt(A_lat)}</td></tr>"
            )
        except (UnicyclistError, ImportError, ValueError):
            pass
    return (
        "<table><tr><th>robot</th><th>longitudinal LQR gain (3.5)</th>"
        "<th>largest real part, closed loop, 1/s</th><th>lateral LQR gain (4.7)</th>"
        "<th>largest real part, closed loop, 1/s</th></tr>" + "".join(rows) + "</table>"
    )


def _closed(robot: Parameters, design: Any, which: str, spec: DesignSpec) -> float:
    """Largest real part of the reduced plant of ``robot`` under ``design``'s LQR gain."""
    from unicyclist import linear

    K = np.asarray(design.lqr.gain)
    if which == "lon":
        sys = linear.longitudinal_reduced(robot)
    else:
        sys = linear.lateral_reduced(robot, spec.lateral.wheel_speed)
    A = np.asarray(sys.A) - np.asarray(sys.B) @ K
    return float(np.max(np.linalg.eigvals(A).real))


def _parameter_rows(res: Identification) -> list[str]:
    """Table rows of the parameters and the friction levels."""
    prow = []
    for k in FIELD_NAMES:
        e = res.estimates[k]
        if e.fitted:
            lo, hi = e.interval
            status = (
                "determined"
                if e.determined
                else ("undetermined alone: moved only with the determined combinations")
            )
            cls = "" if e.determined else " class=undet"
        else:
            lo = hi = math.nan
            status = (
                "held fixed (known)"
                if k in ("n_w", "n_t", "g")
                else ("undetermined: starting value kept")
            )
            cls = " class=undet"
        if e.measured:
            status = "measured apart from the logs (start = measurement); " + status
        prow.append(
            f"<tr{cls}><td>{k}</td><td>{_fmt(e.start)}</td><td>{_fmt(e.value)}</td>"
            f"<td>{_fmt(e.stderr, 2)}</td><td>{_fmt(lo)} &ndash; {_fmt(hi)}</td>"
            f"<td>{status}</td></tr>"
        )
    fr = res.friction
    if res.kinematic:
        lo, hi = res.kinematic.interval
        prow.append(
            f"<tr><td>kinematic friction, N m</td><td>{_fmt(res.kinematic.start)}</td>"
            f"<td>{_fmt(fr['kinematic'])}</td><td>{_fmt(res.kinematic.stderr, 2)}</td>"
            f"<td>{_fmt(lo)} &ndash; {_fmt(hi)}</td><td>fitted (slipping samples)</td></tr>"
        )
    if res.stiction:
        s, se, n = res.stiction
        prow.append(
            f"<tr><td>stiction, N m</td><td>&ndash;</td><td>{_fmt(fr['stiction'])}</td>"
            f"<td>{_fmt(se, 2)}</td><td>{_fmt(s - 1.96 * se)} &ndash; {_fmt(s + 1.96 * se)}</td>"
            f"<td>from {n} breakaways</td></tr>"
        )
    return prow


def _quantity_rows(res: Identification) -> list[str]:
    """Table rows of the derived quantities."""
    qrow = []
    for q in res.quantities.values():
        lo, hi = q.interval
        qrow.append(
            f"<tr{'' if q.determined else ' class=undet'}><td>{html.escape(q.name)}</td>"
            f"<td>{_fmt(q.start)}</td><td>{_fmt(q.value)}</td><td>{_fmt(q.stderr, 2)}</td>"
            f"<td>{_fmt(lo)} &ndash; {_fmt(hi)}</td>"
            f"<td>{'determined' if q.determined else 'depends on undetermined combinations'}"
            "</td></tr>"
        )
    return qrow


def _combination_rows(res: Identification) -> list[str]:
    """Table rows of the singular directions."""
    crow = []
    for i, (sv, w) in enumerate(zip(res.singular_stderr, res.combinations, strict=True)):
        crow.append(
            f"<tr{'' if sv < res.tolerance else ' class=undet'}><td>{i + 1}</td>"
            f"<td>{_fmt(sv, 2)}</td><td>{_combination(w)}</td></tr>"
        )
    return crow


def _validation_rows(predictions: list[tuple[Prediction, Prediction]]) -> list[str]:
    """Table rows of the validation logs."""
    vrow = []
    for a, b in predictions:
        vrow.append(
            f"<tr><td>{html.escape(a.log.path)}</td><td>{_fmt(b.one_step_rms)}</td>"
            f"<td>{_fmt(a.one_step_rms)}</td><td>{_fmt(b.ahead_rms)}</td>"
            f"<td>{_fmt(a.ahead_rms)}</td></tr>"
        )
    return vrow


def write_report(
    res: Identification,
    predictions: list[tuple[Prediction, Prediction]],
    spec: DesignSpec,
    out: Path,
) -> list[str]:
    """Write ``index.html`` and its figures into ``out``; returns the files written.

    Parameters
    ----------
    res : Identification
        The result of :func:`unicyclist.studies.identify.identify`.
    predictions : list of (Prediction, Prediction)
        Per validation log: the fitted and the starting robot's predictions.
    spec : DesignSpec
        Design choices for the before/after designs.
    out : Path
        Folder (created).

    Returns
    -------
    list of str
        Paths written.
    """
    out.mkdir(parents=True, exist_ok=True)
    files = []
    f1 = out / "residuals.png"
    _residual_figure(res, f1)
    files.append(f1)
    f2 = out / "identifiability.png"
    _identifiability_figure(res, f2)
    files.append(f2)
    val_imgs = []
    for i, (a, b) in enumerate(predictions):
        f = out / f"validation{i + 1}.png"
        _validation_figure(a, b, f)
        files.append(f)
        val_imgs.append(f.name)

    prow = _parameter_rows(res)
    qrow = _quantity_rows(res)
    crow = _combination_rows(res)
    vrow = _validation_rows(predictions)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in res.notes)
    logs = "".join(
        f"<li>{html.escape(d.log.path)}: {d.log.time.size} samples at "
        f"{d.log.sample_period:g} s, sensors {', '.join(d.log.names)}; "
        f"{len(d.breakaways)} breakaways, {int(np.sum(d.mode == 1))} stuck samples</li>"
        for d in res.data
    )
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>Identification report</title><style>
body {{ font-family: sans-serif; max-width: 72em; margin: 2em auto; }}
table {{ border-collapse: collapse; margin: 1em 0; font-size: 90%; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: left; }}
tr.undet td {{ color: #888; }} tr.warn td {{ color: #a60; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>Identification report</h1>
<p>Model of the predictor: <b>{res.model}</b>; wheel speed of the ride
{_fmt(res.wheel_speed)} rad/s. Fitted {len(res.fitted)} of {len(res.candidates)} candidate
parameters; the logs determine {res.determined_rank} combinations to a relative standard
error below {res.tolerance:g}. RMS one-step prediction error (units of each sensor's noise):
{_fmt(res.start_residual_rms)} with the starting values, {_fmt(res.residual_rms)} fitted.
{res.nfev} filter runs, {res.seconds:.1f} s.</p>
<ul>{logs}</ul>{f"<p>Notes:</p><ul>{notes}</ul>" if notes else ""}
<h2>Fit residuals</h2><img src="residuals.png" alt="residuals">
<h2>Prediction on validation data (not used in the fit)</h2>
<table><tr><th>log</th><th>one-step RMS, start</th><th>one-step RMS, fitted</th>
<th>ahead RMS, start</th><th>ahead RMS, fitted</th></tr>{"".join(vrow)}</table>
{"".join(f'<img src="{v}" alt="validation">' for v in val_imgs)}
<h2>Parameters</h2>
<p>Standard errors: {html.escape(res.covariance_method)}. Parameters the logs do not determine on their own (grey)
stay near their starting values, under the fit's weak prior, and change only with the
combinations the logs do determine: the sensors see combinations of them.</p>
<table><tr><th>parameter</th><th>start</th><th>fitted</th><th>s.e.</th>
<th>95 % interval</th><th>status</th></tr>{"".join(prow)}</table>
<h2>What the data determine</h2>
<p>Quantities the models and designs use (A.14 coefficients at the ridden wheel speed,
pitch unstable eigenvalue of 3.2, roll critical speed of 4.5), with delta-method standard
errors. Grey: the quantity depends on combinations the logs leave undetermined.</p>
<table><tr><th>quantity</th><th>start</th><th>fitted</th><th>s.e.</th>
<th>95 % interval</th><th>status</th></tr>{"".join(qrow)}</table>
<img src="identifiability.png" alt="identifiability">
<p>Singular directions of the Jacobian of the prediction errors with respect to the
logarithms of the candidate parameters (the square root of the Fisher information):</p>
<table><tr><th>#</th><th>relative s.e.</th><th>combination (largest weights)</th></tr>
{"".join(crow)}</table>
<h2>Designs before and after</h2>
{_designs(res.params, res.start, spec)}
</body></html>
"""
    f = out / "index.html"
    f.write_text(page, encoding="utf-8")
    files.append(f)
    return [str(x) for x in files]
