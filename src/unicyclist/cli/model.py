"""``unicyclist model``: the linearised equations of motion at an operating point.

Prints A and B of x' = A x + B u in the seven A.14 perturbation states and three
inputs, from the printed-and-corrected linear model (``--model linear``) or from the
linearisation of one of the Kane-derived nonlinear models (``full``, ``thesis``), so that
the three can be put side by side.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from unicyclist.cli.common import add_params_option, pairs, params_from, print_json

if TYPE_CHECKING:
    import numpy as np

    from unicyclist.params import Parameters

__all__ = ["MODELS", "matrix_table", "model_summary", "register", "run"]

MODELS: tuple[str, ...] = ("full", "thesis", "linear")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "model",
        help="print the linearised equations of motion at an operating point",
        description="Print A and B of the linear model in the seven A.14 states "
        "(Omega, theta_dot, theta, phi_dot, phi, psi_dot, eta_dot) and three inputs "
        "(Gamma_w, Gamma_t, F) at upright rolling, with the eigenvalues of A. "
        "'linear' is A.14 itself; 'full' and 'thesis' linearise the Kane-derived "
        "nonlinear model and the thesis's A.12 model.",
    )
    add_params_option(p)
    p.add_argument(
        "--model",
        choices=MODELS,
        default="full",
        help="which model to linearise (default: full)",
    )
    p.add_argument(
        "--wheel-speed",
        type=float,
        default=0.0,
        metavar="W",
        help="wheel speed Omega_o of the operating point, rad/s (default 0)",
    )
    p.add_argument(
        "--turntable-speed",
        type=float,
        default=0.0,
        metavar="E",
        help="turntable speed eta_dot_o relative to the frame, rad/s (default 0)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def linear_matrices(
    model: str, params: Parameters, wheel_speed: float, turntable_speed: float
) -> tuple[np.ndarray, np.ndarray]:
    """A, B of ``model`` ("full", "thesis" or "linear") at the operating point."""
    import numpy as np

    from unicyclist import linear
    from unicyclist.mechanics.models import check_operating_point

    check_operating_point(wheel_speed, turntable_speed)
    if model == "linear":
        sys = linear.full(params, wheel_speed, turntable_speed)
        return np.asarray(sys.A), np.asarray(sys.B)
    from unicyclist.mechanics import full_model, linearise, thesis_model

    m = full_model() if model == "full" else thesis_model()
    A, B = linearise(m, params, wheel_speed, turntable_speed)
    return A, B


def model_summary(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from unicyclist import states

    params = params_from(args)
    A, B = linear_matrices(args.model, params, args.wheel_speed, args.turntable_speed)
    return {
        "model": args.model,
        "wheel_speed": float(args.wheel_speed),
        "turntable_speed": float(args.turntable_speed),
        "states": list(states.FULL_STATES),
        "inputs": list(states.FULL_INPUTS),
        "A": A.tolist(),
        "B": B.tolist(),
        "eigenvalues": pairs(np.linalg.eigvals(A)),
    }


def _fmt_c(z: list[float]) -> str:
    re, im = z
    return f"{re:.5g}" if abs(im) < 1e-12 else f"{re:.5g}{im:+.5g}j"


def matrix_table(
    states_: list[str], inputs: list[str], A: list[list[float]], B: list[list[float]]
) -> list[str]:
    """Lines of the ``A | B`` table; every column as wide as its widest entry, and at
    least two spaces between columns, whatever the size of the numbers."""
    cells_a = [[f"{v:.5g}" for v in row] for row in A]
    cells_b = [[f"{v:.5g}" for v in row] for row in B]

    def widths(head: list[str], cells: list[list[str]]) -> list[int]:
        return [max([len(h)] + [len(r[j]) for r in cells]) + 2 for j, h in enumerate(head)]

    wa, wb = widths(states_, cells_a), widths(inputs, cells_b)
    label = max(len(s) for s in states_) + 2
    head = " " * label + "".join(f"{s:>{w}}" for s, w in zip(states_, wa, strict=True))
    head += "  |" + "".join(f"{s:>{w}}" for s, w in zip(inputs, wb, strict=True))
    lines = [head]
    for name, ra, rb in zip(states_, cells_a, cells_b, strict=True):
        line = f"{name + chr(39):>{label}}" + "".join(
            f"{c:>{w}}" for c, w in zip(ra, wa, strict=True)
        )
        line += "  |" + "".join(f"{c:>{w}}" for c, w in zip(rb, wb, strict=True))
        lines.append(line)
    return lines


def run(args: argparse.Namespace) -> int:
    out = model_summary(args)
    if args.json:
        print_json(out)
        return 0
    names = {"full": "fully nonlinear model", "thesis": "thesis A.12 model", "linear": "A.14"}
    print(
        f"Linearisation of the {names[out['model']]} at Omega_o = {out['wheel_speed']:g} rad/s, "
        f"eta_dot_o = {out['turntable_speed']:g} rad/s  (x' = A x + B u)"
    )
    for line in matrix_table(out["states"], out["inputs"], out["A"], out["B"]):
        print(line)
    print("eigenvalues of A: " + ", ".join(_fmt_c(z) for z in out["eigenvalues"]))
    return 0
