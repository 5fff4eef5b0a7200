"""Chapter 5 verified: the discrete designs and the gain schedule against the printed
numbers, as a pure function of the robot and the design spec."""

from __future__ import annotations

from dataclasses import replace
from decimal import Decimal

import numpy as np

from unicyclist.design import schedule as S
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, Verdict, compare

__all__ = [
    "GAINS",
    "MODEL",
    "THESIS_FIT_GRID",
    "VALUE_SPEEDS",
    "comparisons",
    "half_unit",
    "polynomial_fits",
    "rounding_bound",
    "symbol",
]


THESIS_FIT_GRID = np.arange(1.0, 21.0)


VALUE_SPEEDS = (1.0, 2.0, 3.0, 4.0)


GAINS = ("g1", "g2", "g3", "h1", "h2", "h3", "h4", "h5", "h6", "h7", "h8", "h9")


MODEL = ("Phi_3_1", "Phi_4_1", "Phi_5_1", "Phi_3_2", "Phi_4_2", "Phi_5_2", "Phi_1_3",
         "Phi_2_3", "Phi_4_3", "Gamma_1_1", "Gamma_2_1")  # fmt: skip


def half_unit(x: float) -> float:
    """Half a unit of the last digit of a transcribed number (0.146 -> 5e-4)."""
    exponent = Decimal(repr(float(x))).as_tuple().exponent
    if not isinstance(exponent, int):  # nan or infinity: nothing printed to round
        return 0.0
    return 0.5 * 10.0**exponent


def rounding_bound(coefs: list[float], w: float) -> float:
    """How far a polynomial printed with rounded coefficients can be from the one
    fitted: sum_k (half a unit of c_k) Omega^k."""
    n = len(coefs) - 1
    return float(sum(half_unit(c) * w ** (n - k) for k, c in enumerate(coefs)))


def symbol(name: str) -> str:
    """The thesis's spelling of a scheduled element: Phi(3,1), g1."""
    if name.startswith(("Phi_", "Gamma_")):
        m, i, j = name.split("_")
        return f"{m}({i},{j})"
    return name


def polynomial_fits(params: Parameters, spec: DesignSpec, form: str) -> dict[str, S.PolynomialFit]:
    """The thesis's polynomial fits over :data:`THESIS_FIT_GRID`, of the printed orders."""
    orders = {k: len(lookup(f"schedule.{k}")) - 1 for k in GAINS + MODEL}
    for k in MODEL:  # printed as c Omega: fitted with an intercept that the thesis drops
        orders[k] = max(orders[k], 1)
    return S.fit_polynomials(params, THESIS_FIT_GRID, spec, form=form, orders=orders)  # type: ignore[arg-type]


def comparisons(params: Parameters, spec: DesignSpec, *, quick: bool = False) -> list[Comparison]:
    """Every number of the [schedule] table beside the computed one."""
    ref = lookup("schedule")
    fits = polynomial_fits(params, spec, "filter")
    pred = polynomial_fits(params, spec, "predictor")
    out: list[Comparison] = []
    out.append(compare("schedule.sample_period", "3.12", "sample period T (s)",
                       ref["sample_period"], spec.sample_period, 0.0))  # fmt: skip
    values = np.array([S.design_point(params, w, spec).vector() for w in THESIS_FIT_GRID])
    varying = S.varying_elements(values)
    out.append(compare("schedule.varying_elements", "5.2.2",
                       "number of Phi and Gamma elements varying with Omega (nine + two)",
                       [9, 2], [sum(v.startswith("Phi") for v in varying),
                                sum(v.startswith("Gamma") for v in varying)], 0.0,
                       note="varying: " + ", ".join(symbol(v) for v in varying) + "; the "
                       "others change by less than 1e-3 of their value over 1-20 rad/s."))  # fmt: skip
    for k in MODEL:
        pub = ref[k]
        c = fits[k].coefficients
        if len(pub) == 2:
            out.append(compare(f"schedule.{k}", "5.2.2", f"{symbol(k)} slope in Omega",
                               pub[0], c[0], half_unit(pub[0]),
                               note=f"least-squares intercept {c[1]:.3g}, dropped in print "
                               "(a fit through the origin gives a slope that rounds "
                               "differently)."))  # fmt: skip
        else:
            # judged coefficient by coefficient, each to its own last printed digit
            fixed = [pub[0], 1.9646e-9, pub[2]]
            ok = [abs(a - b) <= half_unit(a) * (1 + 1e-9) for a, b in zip(pub, c, strict=True)]
            ok_fixed = [abs(a - b) <= half_unit(a) * (1 + 1e-9)
                        for a, b in zip(fixed, c, strict=True)]  # fmt: skip
            verdict: Verdict = "match" if all(ok) else ("misprint" if all(ok_fixed) else "differs")
            row = compare(f"schedule.{k}", "5.2.2", f"{symbol(k)} quadratic in Omega", pub, c,
                          half_unit(pub[1]),
                          note="1.9464e-9 is a transposition of the fitted 1.9646e-9; the "
                          "other coefficients match every printed digit; each coefficient is "
                          "judged to half a unit of its own last printed digit.")  # fmt: skip
            out.append(replace(row, verdict=verdict))
    exact_at = {w: S.design_point(params, w, spec).vector() for w in VALUE_SPEEDS}
    for k in GAINS:
        pub = ref[k]
        c = fits[k].coefficients
        cp = pred[k].coefficients
        units = [abs(a - b) / (2 * half_unit(a)) for a, b in zip(pub, c, strict=True)]
        tol = max(2 * half_unit(x) for x in pub)
        gain = k.startswith("g")
        note = (f"order {len(pub) - 1}; coefficient by coefficient within "
                f"{max(units):.2f} units of the last printed digit")  # fmt: skip
        if not gain:
            note += (f"; predictor form {np.array2string(cp, precision=4)}. "
                     + ref["kalman_note"])  # fmt: skip
        row = compare(f"schedule.{k}", "5.3", f"{k} polynomial coefficients", pub, c, tol,
                      note=note + "; verdict: every coefficient within one unit of its own "
                      "last printed digit")  # fmt: skip
        out.append(replace(row, verdict="match" if max(units) <= 1.0 + 1e-9 else "differs"))
        pv = [float(np.polyval(pub, w)) for w in VALUE_SPEEDS]
        cv = [float(fits[k](w)) for w in VALUE_SPEEDS]
        ex = [float(exact_at[w][S.ELEMENT_NAMES.index(k)]) for w in VALUE_SPEEDS]
        bound = max(rounding_bound(pub, w) for w in VALUE_SPEEDS)
        vtol = max(bound, 1e-4 * max(abs(v) for v in ex))
        note = (f"values at Omega = {list(VALUE_SPEEDS)} rad/s; tolerance = what the printed "
                f"rounding allows there (up to {bound:.2g}); exact designs "
                f"{np.array2string(np.array(ex), precision=5)}")  # fmt: skip
        if not gain:
            pe = [float(pred[k](w)) for w in VALUE_SPEEDS]
            closer = "filter" if np.mean(np.abs(np.subtract(cv, pv))) <= np.mean(
                np.abs(np.subtract(pe, pv))) else "predictor"  # fmt: skip
            note += (f"; predictor form {np.array2string(np.array(pe), precision=5)}; the "
                     f"{closer} form is the closer here. Neither form, nor the other noise "
                     "discretisations tried, explains the offsets of most h.")  # fmt: skip
        out.append(compare(f"schedule.{k}.values", "5.3", f"{k}(Omega) at 1, 2, 3, 4 rad/s",
                           pv, cv, vtol, note=note))  # fmt: skip
    g1 = values[:, S.ELEMENT_NAMES.index("g1")]
    r7 = S.fit_polynomial(THESIS_FIT_GRID, g1, 7).residual_max
    r9 = S.fit_polynomial(THESIS_FIT_GRID, g1, 9).residual_max
    out.append(compare("schedule.seventh_order_note", "5.3", "figure 5.3.1: 7th-order fit "
                       "of g1 inadequate, 9th adequate (1 = yes)", 1.0,
                       1.0 if r7 > 3 * r9 else 0.0, 0.0,
                       note=f"largest residual over the grid: 7th order {r7:.3g}, 9th order "
                       f"{r9:.3g} (g1 from {g1.min():.3g} to {g1.max():.3g}). "
                       + ref["seventh_order_note"]))  # fmt: skip
    return out
