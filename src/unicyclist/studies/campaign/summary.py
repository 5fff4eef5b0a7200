"""A campaign's numbers: success rates with 95 % Wilson intervals, overall and per band of
each varied quantity, and the failure causes (``summary.json``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from unicyclist.studies.campaign.runs import OUTCOMES
from unicyclist.studies.campaign.spec import CampaignSpec, judged

__all__ = ["summarise", "summary_of", "wilson"]


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n ((nan, nan) for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, mid - half)
    hi = 1.0 if k == n else min(1.0, mid + half)
    return lo, hi


def _rate(ok: Any) -> dict[str, Any]:
    n = int(ok.size)
    k = int(ok.sum())
    lo, hi = wilson(k, n)
    return {
        "runs": n,
        "ok": k,
        "rate": k / n if n else None,
        "wilson95": [lo, hi] if n else None,
    }


def _bands(spec: CampaignSpec, name: str, values: Any, bins: int = 5) -> list[tuple[float, float]]:
    d = spec.vary[name]
    if d.kind == "values":
        return [(v, v) for v in sorted(set(d.args))]
    lo, hi = d.args if d.kind == "uniform" else (float(np.min(values)), float(np.max(values)))
    if hi <= lo:
        return [(lo, hi)]
    edges = np.linspace(lo, hi, bins + 1)
    return [(float(edges[i]), float(edges[i + 1])) for i in range(bins)]


def _in_band(values: Any, band: tuple[float, float], last: bool) -> Any:
    lo, hi = band
    if lo == hi:
        return values == lo
    return (values >= lo) & ((values <= hi) if last else (values < hi))


def summary_of(df: Any, spec: CampaignSpec) -> dict[str, Any]:
    """The summary of a dataset (``run_id``, ``outcome`` and the varied columns).

    The success rates count the runs that were ridden: a draw that describes no physical
    robot (outcome ``invalid``) is no failure of the controller; it is counted apart
    (``runs_invalid``, and among ``failure_causes``).
    """
    causes = {o: int((df["outcome"] == o).sum()) for o in OUTCOMES}
    valid = (df["outcome"] != "invalid").to_numpy()
    ok = (df["outcome"] == "ok").to_numpy()[valid]
    bands: dict[str, list[dict[str, Any]]] = {}
    for name in spec.varied:
        v = df[name].to_numpy()[valid]
        rows = []
        bs = _bands(spec, name, v)
        for i, b in enumerate(bs):
            m = _in_band(v, b, i == len(bs) - 1)
            rows.append({"lo": b[0], "hi": b[1], **_rate(ok[m])})
        bands[name] = rows
    return {
        "campaign": spec.key,
        "controller": spec.controller,
        "plant": spec.plant,
        "computation_delay_s": spec.computation_delay,
        "runs_planned": spec.runs,
        "runs_committed": len(df),
        "complete": len(df) == spec.runs,
        "runs_invalid": causes["invalid"],
        "success": _rate(ok),
        "failure_causes": causes,
        "bands": bands,
        "criteria": {  # what this scenario judges its runs by
            k: v for k, v in spec.success.to_dict().items() if judged(spec.scenario, k)
        },
    }


def summarise(store: Any, spec: CampaignSpec) -> dict[str, Any]:
    """Success rates (95 % Wilson intervals) overall and per band, failure causes, of
    the runs committed in ``store`` (a :class:`CampaignStore`)."""
    return summary_of(store.read(["run_id", "outcome", *spec.varied]), spec)
