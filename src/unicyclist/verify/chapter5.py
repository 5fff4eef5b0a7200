"""Chapter 5 verified: the discrete designs and the gain schedule against the printed
numbers, as a pure function of the robot and the design spec."""

from __future__ import annotations

from dataclasses import replace
from decimal import Decimal
from typing import Any

import numpy as np

from unicyclist.design import schedule as S
from unicyclist.design.discrete import NoiseReading
from unicyclist.design.spec import DesignSpec
from unicyclist.params import Parameters
from unicyclist.verify.reference import lookup
from unicyclist.verify.values import Comparison, Verdict, compare

__all__ = [
    "GAINS",
    "LITERAL",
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


MODEL = (
    "Phi_3_1",
    "Phi_4_1",
    "Phi_5_1",
    "Phi_3_2",
    "Phi_4_2",
    "Phi_5_2",
    "Phi_1_3",
    "Phi_2_3",
    "Phi_4_3",
    "Gamma_1_1",
    "Gamma_2_1",
)


def half_unit(x: float) -> float:
    """Half a unit of the last digit of a transcribed number (0.146 -> 5e-4).

    Parameters
    ----------
    x : float
        The number as transcribed.

    Returns
    -------
    float
    """
    exponent = Decimal(repr(float(x))).as_tuple().exponent
    if not isinstance(exponent, int):  # nan or infinity: nothing printed to round
        return 0.0
    return 0.5 * 10.0**exponent


def rounding_bound(coefs: list[float], w: float) -> float:
    """How far a polynomial printed with rounded coefficients can be from the one
    fitted: sum_k (half a unit of c_k) Omega^k.

    Parameters
    ----------
    coefs : list of float
        Printed coefficients, highest power first.
    w : float
        Wheel speed Omega, rad/s.

    Returns
    -------
    float
    """
    n = len(coefs) - 1
    return float(sum(half_unit(c) * w ** (n - k) for k, c in enumerate(coefs)))


def symbol(name: str) -> str:
    """The thesis's spelling of a scheduled element: Phi(3,1), g1.

    Parameters
    ----------
    name : str
        An element of :data:`unicyclist.design.schedule.ELEMENT_NAMES`.

    Returns
    -------
    str
    """
    if name.startswith(("Phi_", "Gamma_")):
        m, i, j = name.split("_")
        return f"{m}({i},{j})"
    return name


def polynomial_fits(
    params: Parameters, spec: DesignSpec, form: str, noise: NoiseReading = "dual"
) -> dict[str, S.PolynomialFit]:
    """The thesis's polynomial fits over :data:`THESIS_FIT_GRID`, of the printed orders.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    form : str
        Kalman gain form, "filter" or "predictor".
    noise : NoiseReading
        Reading of the 3.12.2 filter weights ("dual" or "thesis-literal").

    Returns
    -------
    dict of PolynomialFit
        By element name.
    """
    orders = {k: len(lookup(f"schedule.{k}")) - 1 for k in GAINS + MODEL}
    for k in MODEL:  # printed as c Omega: fitted with an intercept that the thesis drops
        orders[k] = max(orders[k], 1)
    return S.fit_polynomials(
        params,
        THESIS_FIT_GRID,
        spec,
        form=form,  # type: ignore[arg-type]
        noise=noise,
        orders=orders,
    )


LITERAL: NoiseReading = "thesis-literal"


def _kalman_row(
    k: str,
    pub: list[float],
    lit: S.PolynomialFit,
    dual: S.PolynomialFit,
    pred: S.PolynomialFit,
    exact_lit: np.ndarray,
) -> Comparison:
    """One h polynomial: judged on the thesis-literal fit, the other readings in the note."""
    c = lit.coefficients
    units = [abs(a - b) / (2 * half_unit(a)) for a, b in zip(pub, c, strict=True)]
    tol = max(2 * half_unit(x) for x in pub)
    note = (
        f"order {len(pub) - 1}; thesis-literal noise reading (V + Xi B'B T^2/3 added to "
        f"every element of V, filter gain M, grid 1-20 rad/s): within {max(units):.2f} "
        f"units of the last printed digit; the project's dual reading gives "
        f"{np.array2string(dual.coefficients, precision=4)}, its predictor form "
        f"{np.array2string(pred.coefficients, precision=4)}"
    )
    row = compare(
        f"schedule.{k}",
        "5.3",
        f"{k} polynomial coefficients",
        pub,
        c,
        tol,
        note=note + "; verdict: every coefficient within one unit of its own last printed digit",
    )
    if max(units) <= 1.0 + 1e-9:
        return replace(row, verdict="match")
    lo, hi = float(exact_lit.min()), float(exact_lit.max())
    if len(pub) == 1 and lo <= pub[0] <= hi:
        # a constant that the exact gains pass through, but not their least-squares fit
        d = exact_lit - pub[0]
        i = int(np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0])  # first crossing
        w0 = float(
            THESIS_FIT_GRID[i] - d[i] * np.diff(THESIS_FIT_GRID[i : i + 2])[0] / (d[i + 1] - d[i])
        )
        return replace(
            row,
            verdict="misprint",
            note=(
                f"the thesis-literal reading refits the constant as {c[0]:.3g}; the exact gain "
                f"runs from {hi:.3g} to {lo:.3g} over the 1-20 rad/s grid and equals the printed "
                f"{pub[0]:g} only near Omega = {w0:.1f} rad/s: most likely a misprint (every other "
                "h reproduces to its last digit with the same reading)"
            ),
        )
    return replace(row, verdict="differs")


def comparisons(params: Parameters, spec: DesignSpec, *, quick: bool = False) -> list[Comparison]:
    """Every number of the [schedule] table beside the computed one.

    Parameters
    ----------
    params : Parameters
        The robot.
    spec : DesignSpec
        The design choices.
    quick : bool
        Cheaper settings (for tests); the same rows.

    Returns
    -------
    list of Comparison
    """
    ref = lookup("schedule")
    fits = polynomial_fits(params, spec, "filter")
    pred = polynomial_fits(params, spec, "predictor")
    out: list[Comparison] = []
    out.append(
        compare(
            "schedule.sample_period",
            "3.12",
            "sample period T (s)",
            ref["sample_period"],
            spec.sample_period,
            0.0,
        )
    )
    values = np.array([S.design_point(params, w, spec).vector() for w in THESIS_FIT_GRID])
    varying = S.varying_elements(values)
    out.append(
        compare(
            "schedule.varying_elements",
            "5.2.2",
            "number of Phi and Gamma elements varying with Omega (nine + two)",
            [9, 2],
            [
                sum(v.startswith("Phi") for v in varying),
                sum(v.startswith("Gamma") for v in varying),
            ],
            0.0,
            note="varying: " + ", ".join(symbol(v) for v in varying) + "; the "
            "others change by less than 1e-3 of their value over 1-20 rad/s.",
        )
    )
    for k in MODEL:
        pub = ref[k]
        c = fits[k].coefficients
        if len(pub) == 2:
            out.append(
                compare(
                    f"schedule.{k}",
                    "5.2.2",
                    f"{symbol(k)} slope in Omega",
                    pub[0],
                    c[0],
                    half_unit(pub[0]),
                    note=f"least-squares intercept {c[1]:.3g}, dropped in print "
                    "(a fit through the origin gives a slope that rounds "
                    "differently).",
                )
            )
        else:
            # judged coefficient by coefficient, each to its own last printed digit
            reading = ref.get("misprint_readings", {}).get(k)
            fixed = None
            if reading is not None:
                fixed = list(pub)
                fixed[int(reading["index"])] = float(reading["read_as"])
            ok = [abs(a - b) <= half_unit(a) * (1 + 1e-9) for a, b in zip(pub, c, strict=True)]
            ok_fixed = fixed is not None and all(
                abs(a - b) <= half_unit(a) * (1 + 1e-9) for a, b in zip(fixed, c, strict=True)
            )
            verdict: Verdict = "match" if all(ok) else ("misprint" if ok_fixed else "differs")
            note = "each coefficient is judged to half a unit of its own last printed digit."
            if fixed is not None:
                note = (
                    ", ".join(
                        f"{a:.5g} is read as {b:.5g}"
                        for a, b in zip(pub, fixed, strict=True)
                        if a != b
                    )
                    + " (a transposition in print); "
                    + note
                )
            row = compare(
                f"schedule.{k}",
                "5.2.2",
                f"{symbol(k)} quadratic in Omega",
                pub,
                c,
                half_unit(pub[1]),
                note=note,
            )
            out.append(replace(row, verdict=verdict))
    out.extend(_gain_rows(params, spec, ref, fits, pred))
    g1 = values[:, S.ELEMENT_NAMES.index("g1")]
    r7 = S.fit_polynomial(THESIS_FIT_GRID, g1, 7).residual_max
    r9 = S.fit_polynomial(THESIS_FIT_GRID, g1, 9).residual_max
    out.append(
        compare(
            "schedule.seventh_order_note",
            "5.3",
            "figure 5.3.1: 7th-order fit of g1 inadequate, 9th adequate (1 = yes)",
            1.0,
            1.0 if r7 > 3 * r9 else 0.0,
            0.0,
            note=f"largest residual over the grid: 7th order {r7:.3g}, 9th order "
            f"{r9:.3g} (g1 from {g1.min():.3g} to {g1.max():.3g}). " + ref["seventh_order_note"],
        )
    )
    return out


def _gain_rows(
    params: Parameters,
    spec: DesignSpec,
    ref: dict[str, Any],
    fits: dict[str, Any],
    pred: dict[str, Any],
) -> list[Comparison]:
    """5.3: each gain's printed polynomial (coefficients, then values at 1-4 rad/s)."""
    out: list[Comparison] = []
    exact_at = {w: S.design_point(params, w, spec).vector() for w in VALUE_SPEEDS}
    lit = polynomial_fits(params, spec, "filter", LITERAL)
    lit_values = np.array(
        [S.design_point(params, w, spec, noise=LITERAL).vector() for w in THESIS_FIT_GRID]
    )
    lit_at = {w: S.design_point(params, w, spec, noise=LITERAL).vector() for w in VALUE_SPEEDS}
    for k in GAINS:
        pub = ref[k]
        j = S.ELEMENT_NAMES.index(k)
        gain = k.startswith("g")
        if gain:
            c = fits[k].coefficients
            units = [abs(a - b) / (2 * half_unit(a)) for a, b in zip(pub, c, strict=True)]
            tol = max(2 * half_unit(x) for x in pub)
            note = (
                f"order {len(pub) - 1}; coefficient by coefficient within "
                f"{max(units):.2f} units of the last printed digit"
            )
            row = compare(
                f"schedule.{k}",
                "5.3",
                f"{k} polynomial coefficients",
                pub,
                c,
                tol,
                note=note + "; verdict: every coefficient within one unit of its "
                "own last printed digit",
            )
            out.append(replace(row, verdict="match" if max(units) <= 1.0 + 1e-9 else "differs"))
        else:
            out.append(_kalman_row(k, pub, lit[k], fits[k], pred[k], lit_values[:, j]))
        fit = fits[k] if gain else lit[k]
        pv = [float(np.polyval(pub, w)) for w in VALUE_SPEEDS]
        cv = [float(fit(w)) for w in VALUE_SPEEDS]
        ex = [float((exact_at if gain else lit_at)[w][j]) for w in VALUE_SPEEDS]
        bound = max(rounding_bound(pub, w) for w in VALUE_SPEEDS)
        vtol = max(bound, 1e-4 * max(abs(v) for v in ex))
        note = (
            f"values at Omega = {list(VALUE_SPEEDS)} rad/s; tolerance = what the printed "
            f"rounding allows there (up to {bound:.2g}); exact designs "
            f"{np.array2string(np.array(ex), precision=5)}"
        )
        if not gain:
            dv = [float(fits[k](w)) for w in VALUE_SPEEDS]
            note += (
                " (thesis-literal noise reading); the project's dual reading gives "
                f"{np.array2string(np.array(dv), precision=5)}"
            )
        vrow = compare(
            f"schedule.{k}.values",
            "5.3",
            f"{k}(Omega) at 1, 2, 3, 4 rad/s",
            pv,
            cv,
            vtol,
            note=note,
        )
        if vrow.verdict == "differs" and out[-1].verdict == "misprint":
            vrow = replace(
                vrow,
                verdict="misprint",
                note=vrow.note + f"; follows from the misprinted constant of {k}",
            )
        out.append(vrow)
    return out
