"""Do the 95 % intervals of ``identify`` cover the truth at their nominal rate, on short
logs as on long ones?

Run:  python benchmarks/identify_coverage.py [--durations 1,2,5,60] [--repeats 50]
                                             [--repeats-long 12] [--fit NAMES]

The thesis's robot is ridden through the ``excite`` scenario (chapter 2 sensor noise,
stick-slip friction scaled to the robot; :func:`unicyclist.studies.identify.synthetic.
run_experiment`) once per seed and log length, and the parameters of ``--fit`` (default
``I3_F,I3_T,l_t,m_t,kinematic``: those a 1 s log already determines) are identified from
starting values drawn 0-15 % off (the others at the truth, so that the model is right
and only the intervals are on trial; the friction level starts 30 % high). Per log
length and parameter it prints, over the logs whose fit reports the parameter
determined, the share whose 95 % interval holds the truth (and how many logs that is;
``--fit auto`` fits every candidate from a builder's start 0-20 % off, the command
line's default):

- ``before``: the covariance the fit used until issue 30 (a Newey-West sandwich over 1 s
  of lags with +-1.96 s.e. where the logs give fewer than four segments of 2 s, the
  plain cluster sandwich over segments of 10 s to 2 s with Student's t otherwise),
  recomputed here from the same fit;
- ``after``: the intervals ``identify`` reports now (the jackknife cluster sandwich,
  Student's t with the segments' degrees of freedom).

Both include the systematic part (the predictor shifts). Logs of ``--durations`` above
20 s get ``--repeats-long`` seeds (they cost some 20 times more each). With 50 logs a
coverage has a standard error of about 3 %. Note that the thesis robot's turntable
moments sit on the triangle inequality's edge (``I1_T + I2_T = I3_T``): a fit above it
is moved back onto it, so ``I3_T``'s coverage is flattered.

Measured when the jackknife covariance came in (issue 30; 2 shared cores, some 16 min
per run), the share before -> after:

- named fit (the default), 50 logs per length, 12 of 60 s: from 1 s logs I3_F 0.34 ->
  0.92, l_t 0.56 -> 0.94, m_t 0.62 -> 0.96, kinematic 0.40 -> 0.96; from 2 s 0.62-0.84
  -> 0.86-1.00 (kinematic the lowest, 0.86); from 5 s 0.80-0.96 -> 0.96-1.00; from 60 s
  0.92-1.00 -> 1.00;
- ``--fit auto``, 50 logs per length, 8 of 60 s: from 1 s r_w 0.64 -> 0.98, I3_T 0.52 ->
  0.90; from 5 s f_psi 0.74 -> 0.98, kinematic 0.84 -> 0.98; every other determined
  parameter 0.94-1.00 after.

Ends with one JSON line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import time

import numpy as np
import scipy.stats

from unicyclist.params import preset
from unicyclist.studies.identify import fit as idf
from unicyclist.studies.identify.synthetic import perturbed, run_experiment

Blocks = list[tuple[int, tuple[int, int]]]


def _scores(J: np.ndarray, r: np.ndarray, start: int, nt: int, ny: int) -> np.ndarray:
    Jl = J[start : start + nt * ny].reshape(nt, ny, -1)
    rl = r[start : start + nt * ny].reshape(nt, ny)
    return np.einsum("tip,ti->tp", Jl, rl)


def legacy_covariance(J: np.ndarray, r: np.ndarray, blocks: Blocks, T: float,
                      prior: np.ndarray) -> tuple[np.ndarray, float]:  # fmt: skip
    """The covariance of the fitted log-parameters and the interval quantile as the fit
    computed them before issue 30 (without the systematic part)."""
    H = J.T @ J + prior
    Hi = np.linalg.pinv(H)
    seg = max(1, round(10.0 / T))
    while sum(nt // seg for _, (nt, _) in blocks) < 4 and seg * T > 2.0:
        seg = seg * 3 // 4
    S = np.zeros_like(H)
    G = 0
    for start, (nt, ny) in blocks:
        g = _scores(J, r, start, nt, ny)
        n_seg = max(1, nt // seg)
        for i in range(n_seg):
            gs = g[i * seg : nt if i == n_seg - 1 else (i + 1) * seg].sum(axis=0)
            S += np.outer(gs, gs)
            G += 1
    if G >= 4:
        S *= G / (G - 1.0)
        return Hi @ (S + prior) @ Hi, float(scipy.stats.t.ppf(0.975, G - 1))
    lag = max(1, round(1.0 / T))  # Newey-West over 1 s of lags
    S = prior.copy()
    for start, (nt, ny) in blocks:
        g = _scores(J, r, start, nt, ny)
        S += g.T @ g
        for lg in range(1, min(lag, nt - 1) + 1):
            C = g[lg:].T @ g[:-lg]
            S += (1.0 - lg / (lag + 1.0)) * (C + C.T)
    return Hi @ S @ Hi, 1.96


def one(duration: float, seed: int, names: list[str] | None) -> dict | None:
    """One log: whether each parameter's interval holds the truth, before and after, and
    whether each rule called it determined (``names`` None: ``fit="auto"`` from a
    builder's start, :func:`.synthetic.perturbed`)."""
    robot = preset("thesis")
    exp = run_experiment(robot, 1000 + seed, duration=duration, validation_duration=0.3)
    if exp.fell:
        return None
    rng = np.random.default_rng(seed)
    if names is None:
        start = perturbed(robot, rng)
    else:
        start = robot.replace(**{
            k: getattr(robot, k) * float(rng.uniform(0.85, 1.0 if k.startswith("I3") else 1.15))
            for k in names if k != "kinematic"
        })  # fmt: skip
    t0 = time.perf_counter()
    options = {"tolerance": 0.1, "max_evaluations": 30, "workers": 1, "measured": None}
    fit = "auto" if names is None else names
    f = idf._Fit([exp.fit], start, fit, "full", {"kinematic": 1.3 * exp.kinematic}, options)
    sol = f.solve()
    ident = f.identifiability(sol)
    cv = f.covariance(ident, sol)
    fi = [f.cands.index(k) for k in f.fitted]
    old, q_old = legacy_covariance(ident.J_all[:, fi], ident.r, f.blocks(), f.T,
                                   np.diag(f.w_prior**2))  # fmt: skip
    old = old + cv.cov_model
    f.make_rigid(ident)
    est, kin, _ = f.estimates(ident, cv)
    truth = {**robot.to_dict(), "kinematic": exp.kinematic}
    out: dict = {"seconds": time.perf_counter() - t0, "before": {}, "after": {},
                 "determined_before": {}, "determined": {}, "segments": cv.segments}  # fmt: skip
    for i, k in enumerate(f.fitted):
        v = f.current[k]
        sd_old = math.sqrt(old[i, i])
        # the reported interval is value +- q * s.e., the s.e. sd_log * value
        out["before"][k] = bool(abs(v - truth[k]) <= q_old * sd_old * v)
        out["after"][k] = bool(abs(v - truth[k]) <= cv.quantile * math.sqrt(cv.cov_log[i, i]) * v)
        w = f.w_prior[i]
        out["determined_before"][k] = bool(sd_old < 0.1 and (w == 0 or sd_old * w < 0.5))
        e = kin if k == "kinematic" else est[k]
        out["determined"][k] = bool(e is not None and e.determined)
    return out


def _share(rows: list[dict], when: str, det: str, k: str) -> tuple[float, int]:
    """Share of the logs that determine ``k`` (by rule ``det``) whose interval holds the
    truth, and their number."""
    hits = [r[when][k] for r in rows if r[det].get(k)]
    return (float(np.mean(hits)) if hits else math.nan), len(hits)


def _row(rows: list[dict]) -> dict:
    keys = sorted({k for r in rows for k in r["after"]}, key=list(rows[0]["after"]).index)
    out: dict = {"logs": len(rows), "before": {}, "after": {}, "n_before": {}, "n_after": {}}
    for k in keys:
        out["before"][k], out["n_before"][k] = _share(rows, "before", "determined_before", k)
        out["after"][k], out["n_after"][k] = _share(rows, "after", "determined", k)
    out["segments"] = int(np.median([r["segments"] for r in rows]))
    out["seconds_per_fit"] = float(np.mean([r["seconds"] for r in rows]))
    return out


def _print_table(table: dict[str, dict]) -> None:
    # parameters some rule determines in at least a fifth of some length's logs
    shown: list[str] = []
    for row in table.values():
        for k in row["n_after"]:
            n = max(row["n_before"].get(k, 0), row["n_after"][k])
            if n >= 0.2 * row["logs"] and k not in shown:
                shown.append(k)
    w = max([13, *(len(k) for k in shown)])
    print("\ncoverage of the 95 % intervals reported determined: before -> after (logs)")
    print(f"{'log':>6} {'logs':>5}  " + "  ".join(f"{k:>{w + 8}}" for k in shown))
    for dur, row in table.items():
        cells = []
        for k in shown:
            b, a = row["before"].get(k, math.nan), row["after"].get(k, math.nan)
            nb, na = row["n_before"].get(k, 0), row["n_after"].get(k, 0)
            cells.append(f"{b:.2f} ({nb}) -> {a:.2f} ({na})")
        print(f"{dur + ' s':>6} {row['logs']:>5}  " + "  ".join(f"{c:>{w + 8}}" for c in cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", default="1,2,5,60")
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--repeats-long", type=int, default=12)
    ap.add_argument("--fit", default="I3_F,I3_T,l_t,m_t,kinematic", help="names, or auto")
    a = ap.parse_args()
    names = None if a.fit == "auto" else [s.strip() for s in a.fit.split(",") if s.strip()]
    table: dict[str, dict] = {}
    t_all = time.perf_counter()
    for dur in (float(s) for s in a.durations.split(",")):
        n = a.repeats if dur <= 20 else a.repeats_long
        rows = [r for r in (one(dur, seed, names) for seed in range(n)) if r is not None]
        table[f"{dur:g}"] = _row(rows)
        print(f"{dur:g} s: {len(rows)} logs", flush=True)
    _print_table(table)
    plain = json.loads(json.dumps(table).replace("NaN", "null"))  # no interval: null
    print(json.dumps({"benchmark": "identify_coverage", "fit": a.fit, "durations": plain,
                      "seconds": time.perf_counter() - t_all}, allow_nan=False))  # fmt: skip


if __name__ == "__main__":
    main()
