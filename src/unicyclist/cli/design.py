"""``unicyclist design``: the longitudinal and lateral designs of chapters 3 and 4.

Each loop is judged twice: as the continuous loop of the design, and as the loop that
runs, the compensator discretised at the sample period with a zero-order hold and the
motor lags where asked (:func:`unicyclist.design.sampled.sampled_closed_loop`). A loop
is STABLE only when both are; otherwise ``UNSTABLE: ...`` goes to standard error and
the exit status is 1.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from unicyclist.cli.checks import finite_arg
from unicyclist.cli.common import add_params_option, pairs, params_from, print_json, spec_from
from unicyclist.errors import CommandLineError

if TYPE_CHECKING:
    from unicyclist.design.lateral import LateralDesign
    from unicyclist.design.longitudinal import LongitudinalDesign

__all__ = ["check_options", "design_summary", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "design",
        help="design the longitudinal and lateral controllers and print them",
        description="Design the chapter 3 and 4 controllers for a robot and print the "
        "models, gains and closed-loop poles, and whether every loop is stable.",
    )
    add_params_option(p)
    p.add_argument("--design", metavar="FILE", help="design choices as TOML (default: thesis)")
    p.add_argument(
        "--wheel-speed",
        type=finite_arg,
        metavar="W",
        help="lateral design wheel speed Omega_o, rad/s (default: the design file's, 2.0)",
    )
    p.add_argument(
        "--actuators",
        choices=("ideal", "thesis"),
        default=None,
        help="motors in the implemented loop: ideal (no lag) or thesis (the 2.2.1 "
        "mechanical time constants); default: ideal (--auto always designs with the "
        "thesis lags)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.add_argument(
        "--auto",
        action="store_true",
        help="design the robust riding controller for this robot from its dynamics and "
        "motor limits (the parameter file's [motors] table, or a stated default)",
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        help="with --auto: write the design file here (.toml; its folder is made; an "
        "existing file is replaced only if an earlier 'design --auto' wrote it, or with "
        "--force)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="with --auto --out: replace a file that 'design --auto' did not write",
    )
    p.add_argument(
        "--sample-period",
        metavar="T",
        help="with --auto: controller sample period in s, or 'auto' (default 0.01); at "
        "least 0.005 / the robot's pitch instability (rad/s)",
    )
    p.add_argument(
        "--station-policy",
        action="store_true",
        help="with --auto --out: also train the learned station-keeping policy for this "
        "robot (DAgger imitation of the MPC on Dask: minutes), check it on held-out holds "
        "and write it beside the design file as STEM.station-policy.json; exit 1 when it "
        "does not hold",
    )
    p.set_defaults(func=run)


_AUTO_ONLY = (
    ("out", "--out"),
    ("sample_period", "--sample-period"),
    ("force", "--force"),
    ("station_policy", "--station-policy"),
)
_NOT_AUTO = (("wheel_speed", "--wheel-speed"), ("actuators", "--actuators"), ("design", "--design"))


def check_options(args: argparse.Namespace) -> None:
    """Refuse options that the chosen mode would ignore (before any work)."""
    given = [flag for key, flag in _AUTO_ONLY if getattr(args, key, None) not in (None, False)]
    if given and not getattr(args, "auto", False):
        raise CommandLineError(
            f"{given[0]} applies only to 'design --auto' (designing the robust controller); "
            "add --auto, or leave it out"
        )
    if getattr(args, "auto", False):
        wrong = [flag for key, flag in _NOT_AUTO if getattr(args, key, None) is not None]
        if wrong:
            raise CommandLineError(
                f"{wrong[0]} does not apply to 'design --auto', which designs from the "
                "robot (--params) with the thesis motor lags; leave it out"
            )


def _long(d: LongitudinalDesign) -> dict[str, Any]:
    import numpy as np

    return {
        "A": np.asarray(d.plant.A).tolist(),
        "B": np.asarray(d.plant.B).tolist(),
        "open_loop_eigenvalues": pairs(np.linalg.eigvals(np.asarray(d.plant.A))),
        "lqr": {"gain": d.lqr.gain.tolist(), "poles": pairs(d.lqr.poles)},
        "kalman": {"gain": d.kalman.gain.tolist(), "poles": pairs(d.kalman.poles)},
        "outer_loop": {
            "gain": d.outer_gain,
            "closed_loop_poles": pairs(d.outer_loop_poles),
            "closed_loop_poles_with_filter": pairs(d.closed_loop_poles),
        },
        "continuous_stable": d.stable,
    }


def _lat(d: LateralDesign) -> dict[str, Any]:
    import numpy as np

    lat_A = np.asarray(d.plant.A)[:4, :4]
    return {
        "wheel_speed": d.wheel_speed,
        "A": lat_A.tolist(),
        "B": np.asarray(d.plant.B)[:4].tolist(),
        "open_loop_eigenvalues": pairs(np.linalg.eigvals(lat_A)),
        "lqr": {"gain": d.lqr.gain.tolist(), "poles": pairs(d.lqr.poles)},
        "kalman": {"gain": d.kalman.gain.tolist(), "poles": pairs(d.kalman.poles)},
        "heading_loop": {
            "gain": d.heading_gain,
            "closed_loop_poles": pairs(d.heading_loop_poles),
            "closed_loop_poles_with_filter": pairs(d.closed_loop_poles),
        },
        "continuous_stable": d.stable,
    }


def _implemented(d: Any, T: float, taus: dict[str, float]) -> dict[str, Any]:
    from unicyclist.design.sampled import sampled_closed_loop

    loop = sampled_closed_loop(d.plant, d.compensator, T, time_constants=taus)
    return {
        "sample_period": loop.sample_period,
        "motor_time_constants": loop.time_constants,
        "spectral_radius": loop.spectral_radius,
        "eigenvalues": pairs(loop.eigenvalues),
        "equivalent_poles": pairs(loop.equivalent_poles),
        "stable": loop.stable,
    }


def design_summary(args: argparse.Namespace) -> dict[str, Any]:
    from unicyclist.design.lateral import design_lateral
    from unicyclist.design.longitudinal import design_longitudinal
    from unicyclist.mechanics.models import check_operating_point

    params, spec = params_from(args), spec_from(args)
    if args.wheel_speed is not None:
        check_operating_point(args.wheel_speed)
        spec = spec.with_wheel_speed(args.wheel_speed)
    lon = design_longitudinal(params, spec.longitudinal)
    lat = design_lateral(params, spec.lateral)
    taus: dict[str, float] = {}
    if getattr(args, "actuators", None) not in (None, "ideal"):
        from unicyclist.sim.actuators import actuator_preset

        taus = dict(actuator_preset(args.actuators).time_constants)
    out = {"longitudinal": _long(lon), "lateral": _lat(lat)}
    for key, d in (("longitudinal", lon), ("lateral", lat)):
        out[key]["implemented"] = _implemented(d, spec.sample_period, taus)
        out[key]["stable"] = bool(d.stable and out[key]["implemented"]["stable"])
    return out


def _fmt_c(z: list[float]) -> str:
    re, im = z
    return f"{re:.4g}" if abs(im) < 1e-9 else f"{re:.4g}{im:+.4g}j"


def _rows(m: list[list[float]]) -> str:
    return "\n".join("    [" + "  ".join(f"{v:10.4g}" for v in row) + " ]" for row in m)


def run(args: argparse.Namespace) -> int:
    check_options(args)
    if getattr(args, "auto", False):
        from unicyclist.cli.design_auto import run_auto

        return run_auto(args)
    spec = spec_from(args)
    if spec.robust is not None:
        from unicyclist.cli.design_auto import run_design_file

        for key, flag in (("wheel_speed", "--wheel-speed"), ("actuators", "--actuators")):
            if getattr(args, key, None) is not None:
                raise CommandLineError(
                    f"{flag} does not apply to a design file of 'design --auto' "
                    f"({args.design}): its gains and motor lags are stored in it"
                )
        return run_design_file(args, spec.robust)
    out = design_summary(args)
    if args.json:
        print_json(out)
    else:
        for name, key in (
            ("Longitudinal (chapter 3)", "outer_loop"),
            ("Lateral (chapter 4)", "heading_loop"),
        ):
            d = out[name.split()[0].lower()]
            title = (
                name if key == "outer_loop" else f"{name} at Omega_o = {d['wheel_speed']:g} rad/s"
            )
            print(title)
            print("  A =\n" + _rows(d["A"]))
            print("  B =\n" + _rows(d["B"]))
            print(
                "  open-loop eigenvalues: "
                + ", ".join(_fmt_c(z) for z in d["open_loop_eigenvalues"])
            )
            print("  LQR gain:    " + _rows(d["lqr"]["gain"]).strip())
            print("  LQR poles:   " + ", ".join(_fmt_c(z) for z in d["lqr"]["poles"]))
            print("  Kalman gain =\n" + _rows(d["kalman"]["gain"]))
            print("  Kalman poles: " + ", ".join(_fmt_c(z) for z in d["kalman"]["poles"]))
            print(f"  outer gain:  {d[key]['gain']:g}")
            print(
                "  closed-loop poles: " + ", ".join(_fmt_c(z) for z in d[key]["closed_loop_poles"])
            )
            im = d["implemented"]
            how = f"T = {im['sample_period']:g} s, zero-order hold"
            if im["motor_time_constants"]:
                how += ", motor lags " + ", ".join(
                    f"{k} {v:g} s" for k, v in im["motor_time_constants"].items()
                )
            print("  continuous loop:  " + ("STABLE" if d["continuous_stable"] else "UNSTABLE"))
            print(
                f"  implemented loop ({how}): "
                + ("STABLE" if im["stable"] else "UNSTABLE")
                + f", spectral radius {im['spectral_radius']:.4g}"
            )
            print(
                "  STABLE"
                if d["stable"]
                else "  *** UNSTABLE: this closed loop is unstable; "
                "do not use these gains on this robot ***"
            )
            print()
    unstable = [k for k in ("longitudinal", "lateral") if not out[k]["stable"]]
    if unstable:
        import sys

        parts = []
        for k in unstable:
            cont = out[k]["continuous_stable"]
            im = out[k]["implemented"]
            if not cont:
                parts.append(f"the {k} loop is unstable even as a continuous loop")
            else:
                parts.append(
                    f"the {k} loop is stable only as a continuous loop: as implemented at "
                    f"T = {im['sample_period']:g} s its spectral radius is "
                    f"{im['spectral_radius']:.3g} > 1"
                )
        print("UNSTABLE: " + "; ".join(parts), file=sys.stderr)
        return 1
    return 0
