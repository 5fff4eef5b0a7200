"""Benchmark of the Kane derivation and the generated right-hand sides.

Run: ``python benchmarks/mechanics.py`` (add ``--quick`` for fewer repetitions).
Reports the symbolic derivation and code-generation times, numba compile times, and the
time per right-hand-side evaluation of each model: a single state called from Python
(jitted function, and the numpy wrapper ``model.rhs``), and vectorised over a batch of
states (``model.rhs_batch``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 3 if args.quick else 7

    from unicyclist.mechanics import codegen, derive

    t0 = time.perf_counter()
    derive.derive(exact=True)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    carrier = derive.derive(exact=False)
    t_carrier = time.perf_counter() - t0
    t0 = time.perf_counter()
    derive.thesis_equations(carrier)
    t_expand = time.perf_counter() - t0
    t0 = time.perf_counter()
    codegen.generate()
    t_gen = time.perf_counter() - t0
    print("derivation (sympy)")
    print(f"  full model, Kane + constraint elimination     {t_full:8.2f} s")
    print(f"  carrier-axes model (A.8), Kane                {t_carrier:8.2f} s")
    print(f"  first-order expansion to A.12                 {t_expand:8.2f} s")
    print(f"  whole code generation (both models, cse)      {t_gen:8.2f} s")

    from unicyclist.mechanics import full_model, linearise, thesis_model
    from unicyclist.params import preset

    p = preset("thesis")
    rng = np.random.default_rng(0)
    print("right-hand side, per evaluation")
    for model in (full_model(), thesis_model()):
        pv = model.param_vector(p)
        x = model.upright(5.0, 2.0) + 0.1 * rng.normal(size=model.n_states)
        u = np.array([0.1, -0.05, 0.0])
        out = np.empty(model.n_states)
        t0 = time.perf_counter()
        model.jit_rhs(x, u, pv, out)  # compile (or load the cache)
        t_compile = time.perf_counter() - t0
        n = 20_000

        def single(model=model, x=x, u=u, pv=pv, out=out, n=n):
            f = model.jit_rhs
            for _ in range(n):
                f(x, u, pv, out)

        def wrapped(model=model, x=x, u=u):
            for _ in range(2000):
                model.rhs(x, u, p)

        k = 100_000
        X = model.upright(5.0, 2.0) + 0.1 * rng.normal(size=(k, model.n_states))
        U = np.zeros((k, 3))
        model.rhs_batch(X[:2], U[:2], p)  # compile

        def batch(model=model, X=X, U=U):
            model.rhs_batch(X, U, p)

        def jac(model=model):
            linearise(model, p, 5.0, 2.0)

        t_single = _best(single, repeat) / n
        t_wrap = _best(wrapped, repeat) / 2000
        t_batch = _best(batch, repeat) / k
        t_jac = _best(jac, repeat)
        print(f"  {model.name:6s} model ({model.n_states} states)")
        print(f"    first call (numba compile or cache load)    {t_compile * 1e3:8.1f} ms")
        print(f"    jit_rhs, one state from Python              {t_single * 1e6:8.2f} us")
        print(f"    model.rhs (numpy wrapper)                   {t_wrap * 1e6:8.2f} us")
        print(f"    rhs_batch, per state ({k} states)       {t_batch * 1e9:8.1f} ns")
        print(f"    linearise (complex step, 10 evaluations)    {t_jac * 1e3:8.2f} ms")


if __name__ == "__main__":
    main()
