"""Generate the firmware of a riding controller: C99 sources, host harness, test vectors.

:func:`build_firmware` binds a riding controller (:mod:`unicyclist.export.riding`) to
the full nonlinear plant of a robot and packs it inside the firmware step of
:mod:`unicyclist.export.runtime`. :func:`c_sources` translates that step, with the
controller's own compiled step inside it, into C (:mod:`unicyclist.export.translate`):
the gain tables and matrices become one ``const`` table printed with full precision,
all memory lives in a caller-owned state struct, and only ``math.h``, ``stdint.h`` and
``stddef.h`` are used. :func:`write_firmware` writes the folder: header and source,
``harness.c`` (CSV on stdin, torques on stdout), ``test_vectors.csv`` from a closed-loop
run of the Python firmware step on the full plant, ``manifest.json`` and a README.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unicyclist.design.spec import DesignSpec
from unicyclist.errors import ExportError
from unicyclist.export import riding, runtime
from unicyclist.export.translate import (
    DynArray,
    DynScalar,
    StaticArray,
    Translator,
    c_literal,
    helpers_for,
    python_function,
)
from unicyclist.layout import Field, Layout
from unicyclist.params import MotorLimits, Parameters

__all__ = [
    "DEFAULT_RANGES",
    "Firmware",
    "build_firmware",
    "c_sources",
    "closed_loop_run",
    "closed_loop_vectors",
    "write_firmware",
]

PRECISIONS = ("double", "float")
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "Omega": (-400.0, 400.0),
    "theta_dot": (-50.0, 50.0),
    "theta": (-math.pi / 2, math.pi / 2),
    "phi_dot": (-50.0, 50.0),
    "phi": (-math.pi / 2, math.pi / 2),
    "psi_dot": (-50.0, 50.0),
    "psi": (-1.0e4, 1.0e4),
    "eta_dot": (-1000.0, 1000.0),
    "Omega_c": (-400.0, 400.0),
    "psi_c": (-1.0e4, 1.0e4),
    "time": runtime.DEFAULT_TIME_RANGE,
}
"""Valid range of each input channel (rad, rad/s) and of the time argument (s): a
measurement outside it is clamped and flagged, a time outside it (or not finite) is
replaced by the last one plus a sample period and flagged. Angles beyond +-90 degrees of
pitch or roll mean the robot lies on the ground; the rates are far beyond any a balancing
robot reaches."""

FILES = (
    "unicyclist_controller.h",
    "unicyclist_controller.c",
    "harness.c",
    "test_vectors.csv",
    "manifest.json",
    "README.md",
)
INPUT_COLUMNS = ("time", *tuple(f"{n}_meas" for n in runtime.MEASUREMENTS), *runtime.COMMANDS)
OUTPUT_COLUMNS = ("Gamma_w", "Gamma_t", "status")


@dataclass(frozen=True)
class Firmware:
    """One riding controller packed for the firmware step, before translation."""

    controller: str
    params: Parameters
    spec: DesignSpec
    plant: Any
    bound: Any = field(repr=False)
    """The controller bound to ``plant`` (:class:`unicyclist.controllers.interface.BoundController`)."""
    constants: NDArray[np.float64] = field(repr=False)
    """The firmware step's constants (:func:`unicyclist.export.runtime.pack_constants`)."""
    initial_state: NDArray[np.float64] = field(repr=False)
    precision: str
    torque_limits: tuple[float, float]
    ranges: dict[str, tuple[float, float]]
    schedule: tuple[float, float] | None
    torque_limit_basis: str = "given"
    """Where ``torque_limits`` come from (the motors' peak torques, or given)."""
    exercise: dict[str, Any] | None = field(default=None, repr=False, compare=False)
    """What the test-vector run rides instead of :func:`closed_loop_run`'s ride, for a
    controller whose branches a ride does not reach (its ``exercise(W)``: references,
    duration, initial state)."""

    @property
    def sample_period(self) -> float:
        return float(self.spec.sample_period)

    @property
    def kernel(self) -> Any:
        """The controller's compiled step (a numba cfunc)."""
        return self.bound.step


def default_torque_limits(
    params: Parameters, motors: MotorLimits | None = None
) -> tuple[tuple[float, float], str]:
    """The firmware's default motor torque limits: the peak torques of the robot's
    motors (wheel, turntable), and where they come from.

    Parameters
    ----------
    params : Parameters
        The robot.
    motors : MotorLimits, optional
        Its ``[motors]`` table. Without one: the thesis robot's motors (chapter 2.2.1,
        :data:`unicyclist.params.MOTOR_BASIS`) for the thesis preset, otherwise the
        scaled default of :func:`unicyclist.params.default_motor_limits`.

    Returns
    -------
    tuple
        ``((Gamma_w, Gamma_t), basis)``: N m at the motor shafts, and a sentence.
    """
    from unicyclist.params import default_motor_limits, motor_preset, preset

    if motors is None:
        motors = (
            motor_preset("thesis") if params == preset("thesis") else default_motor_limits(params)
        )
    basis = f"peak torques of the motors ({motors.basis})"
    return (motors.wheel_peak, motors.turntable_peak), basis


def _limits(
    params: Parameters, torque_limits: tuple[float, float] | None, motors: MotorLimits | None
) -> tuple[tuple[float, float], str]:
    if torque_limits is None:
        torque_limits, basis = default_torque_limits(params, motors)
    else:
        basis = "given (--torque-limit)"
    out = []
    for name, v in zip(runtime.OUTPUTS, torque_limits, strict=True):
        if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
            raise ExportError(f"torque limit for {name} = {v!r} N m must be positive")
        out.append(float(v))
    return (out[0], out[1]), basis


def build_firmware(
    params: Parameters,
    spec: DesignSpec,
    controller: str = "bangbang",
    *,
    precision: str = "double",
    sample_period: float | None = None,
    torque_limits: tuple[float, float] | None = None,
    ranges: dict[str, tuple[float, float]] | None = None,
    plant: str = "full",
    motors: MotorLimits | None = None,
) -> Firmware:
    """Bind the riding controller ``controller`` to the ``plant`` model of ``params``.

    Parameters
    ----------
    params, spec : Parameters, DesignSpec
        The robot and its design choices.
    controller : str
        A name of :mod:`unicyclist.export.riding` (``lqg``, ``fixed``,
        ``scheduled``, ``bangbang``).
    precision : {"double", "float"}
        The C type of every real.
    sample_period : float, optional
        T, s (default the spec's).
    torque_limits : (float, float), optional
        Motor torque limits of Gamma_w and Gamma_t, N m (default: the peak torques of
        the robot's motors, :func:`default_torque_limits`).
    ranges : dict, optional
        Valid range per input channel, updating :data:`DEFAULT_RANGES`.
    plant : {"full", "thesis"}
        The nonlinear model whose state layout the controller is bound to.
    motors : MotorLimits, optional
        The robot's motor limits (its parameter file's ``[motors]`` table), for the
        default torque limits.

    Raises
    ------
    ExportError
        A bad option (named, with the value and what was expected).
    """
    from unicyclist.sim import plants

    if precision not in PRECISIONS:
        raise ExportError(f"precision = {precision!r} must be one of {', '.join(PRECISIONS)}")
    if sample_period is not None:
        if isinstance(sample_period, bool) or not (
            isinstance(sample_period, int | float)
            and math.isfinite(sample_period)
            and sample_period > 0
        ):
            raise ExportError(f"sample period = {sample_period!r} s must be positive")
        spec = replace(spec, sample_period=float(sample_period))
    rc = riding.get(controller)
    rng = dict(DEFAULT_RANGES)
    for k, v in (ranges or {}).items():
        if k not in rng:
            raise ExportError(
                f"range for {k!r}: not an input channel; expected one of {', '.join(rng)}"
            )
        lo, hi = (float(x) for x in v)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ExportError(f"range for {k} = {v!r} must be two finite numbers lo < hi")
        rng[k] = (lo, hi)
    if plant not in ("full", "thesis"):
        raise ExportError(f"plant = {plant!r} must be 'full' or 'thesis' (nonlinear)")
    W = spec.lateral.wheel_speed
    pl = plants.make_plant(plant, params, W)
    ctrl = rc.build(params, spec, pl)
    bound = ctrl.bind(pl)
    sched = getattr(ctrl, "schedule", None)
    domain = None if sched is None else (float(sched.domain[0]), float(sched.domain[1]))
    limits, limit_basis = _limits(params, torque_limits, motors)
    hold = np.zeros(runtime.NCH)
    hold[runtime.CHANNELS.index("Omega")] = W
    hold[runtime.CHANNELS.index("Omega_c")] = W
    c, z0 = runtime.pack_constants(
        lower=np.array([rng[n][0] for n in runtime.CHANNELS]),
        upper=np.array([rng[n][1] for n in runtime.CHANNELS]),
        torque_limits=limits,
        schedule=domain,
        state_names=pl.state_names,
        reference_names=tuple(bound.reference_names),
        input_names=pl.input_names,
        controller_constants=bound.constants,
        controller_state=bound.initial_state,
        hold=hold,
        sample_period=float(spec.sample_period),
        time_range=rng["time"],
    )
    return Firmware(
        controller=controller,
        params=params,
        spec=spec,
        plant=pl,
        bound=bound,
        constants=c,
        initial_state=z0,
        precision=precision,
        torque_limits=limits,
        ranges=rng,
        schedule=domain,
        torque_limit_basis=limit_basis,
        exercise=ctrl.exercise(W) if hasattr(ctrl, "exercise") else None,
    )


# ------------------------------------------------------------------ C text


def _table(name: str, values: NDArray[np.float64], precision: str) -> str:
    items = [c_literal(float(v), precision) for v in values]
    rows = [", ".join(items[i : i + 4]) for i in range(0, len(items), 4)]
    body = ",\n    ".join(rows)
    return f"static const uc_real {name}[{max(len(items), 1)}] = {{\n    {body or '0'}\n}};"


def _define_status() -> str:
    lines = []
    for name, bit in runtime.STATUS_BITS.items():
        lines.append(f"#define UC_STATUS_{name.upper()} (1UL << {bit})")
    return "\n".join(lines)


def c_sources(fw: Firmware) -> dict[str, str]:
    """Translate ``fw`` into C.

    Parameters
    ----------
    fw : Firmware
        From :func:`build_firmware`.

    Returns
    -------
    dict
        File name -> text of ``unicyclist_controller.h``, ``unicyclist_controller.c`` and
        ``harness.c``.

    Raises
    ------
    unicyclist.export.translate.TranslationError
        The controller's step uses Python the translation does not support.
    """
    tr = Translator(fw.precision)
    entry, _ = tr.function(
        runtime.firmware_step,
        [
            DynScalar("t", "real"),
            DynArray("inp", runtime.NCH),
            DynArray("out", 2),
            DynArray("z", fw.initial_state.size),
            StaticArray(fw.constants, 0, "UC_C"),
            python_function(fw.kernel),
        ],
    )
    funcs = "\n\n".join(tr.program.functions)
    return {
        "unicyclist_controller.h": _c_header(fw),
        "unicyclist_controller.c": _c_source(fw, tr, entry, funcs),
        "harness.c": _harness(),
    }


def _c_header(fw: Firmware) -> str:
    """The text of ``unicyclist_controller.h``."""
    nz = fw.initial_state.size
    T = fw.sample_period
    lo, hi = fw.schedule if fw.schedule is not None else (None, None)
    p = fw.precision
    fields = "\n".join(
        f"    uc_real {n}; /* {d}; valid {fw.ranges[n][0]:.17g} .. {fw.ranges[n][1]:.17g} */"
        for n, d in zip(runtime.CHANNELS, _CHANNEL_DOCS, strict=True)
    )
    sched_doc = (
        f"{lo:.17g} .. {hi:.17g} rad/s (outside: the end gains, UC_STATUS_OUTSIDE_SCHEDULE)"
        if lo is not None
        else "not scheduled (gains fixed)"
    )
    lim = ", ".join(
        f"{n} {v:.17g} N m" for n, v in zip(runtime.OUTPUTS, fw.torque_limits, strict=True)
    )
    t_lo, t_hi = fw.ranges["time"]
    z_defines = state_layout(fw).c_defines("UC_Z")
    return f"""\
/* unicyclist_controller.h: the {fw.controller} riding controller of a robotic unicycle.

   Generated by unicyclist (unicyclist export firmware) from the controller's compiled
   step; do not edit: generate again.

   Call uc_init once, then uc_step once per sample period UC_SAMPLE_PERIOD with the
   measurements and commands of that sample; apply the two returned motor torques at
   once and hold them until the next sample (zero-order hold).

   Units: rad, rad/s, s, N m (motor torques, before the gears). Omega is the absolute
   wheel speed. Heading psi is not wrapped: unwrap the sensor's angle.
   Sample period: {T:.17g} s.
   Gain schedule (wheel speed): {sched_doc}.
   Motor torque limits: {lim}.
   Status: bit set = that condition this sample (UC_STATUS_* below); 0 = all good.
   A non-finite input is replaced by the channel's last good value, a finite input
   outside its valid range (below) is clamped; a time t that is not finite or lies
   outside {t_lo:.17g} .. {t_hi:.17g} s is replaced by the last one plus
   UC_SAMPLE_PERIOD (UC_STATUS_INVALID_TIME). A controller that gives a non-finite
   torque or state is restarted (UC_STATUS_CONTROLLER_FAULT, zero torques). The
   torques are always finite and within the limits, and the state stays finite.

   Reentrant: all memory is in the caller's uc_state; no heap, no global mutable state.
   Precision: {p}. */
#ifndef UNICYCLIST_CONTROLLER_H
#define UNICYCLIST_CONTROLLER_H

#include <stddef.h>
#include <stdint.h>

typedef {p} uc_real;

#define UC_SAMPLE_PERIOD {c_literal(T, p)}
#define UC_NUM_STATE {nz}
#define UC_NUM_INPUTS {runtime.NCH}

/* The measurements and commands of one sample. */
typedef struct {{
{fields}
}} uc_inputs;

/* The motor torque commands, N m. */
typedef struct {{
    uc_real Gamma_w; /* wheel motor */
    uc_real Gamma_t; /* turntable motor */
}} uc_outputs;

/* The controller's memory (estimates, held commands, last good measurements). */
typedef struct {{
    uc_real z[UC_NUM_STATE];
}} uc_state;

/* Where each quantity is in uc_state.z (read it for logging; do not write it). */
{z_defines}
{_define_status()}

/* Set the state to the upright operating point (call before the first uc_step). */
void uc_init(uc_state *state);

/* One sample at time t (s since uc_init, t = k UC_SAMPLE_PERIOD): reads in, writes the
   torques to out (always finite, within the limits), returns the status bits. */
uint32_t uc_step(uc_state *state, uc_real t, const uc_inputs *in, uc_outputs *out);

#endif /* UNICYCLIST_CONTROLLER_H */
"""


def _c_source(fw: Firmware, tr: Translator, entry: str, funcs: str) -> str:
    """The text of ``unicyclist_controller.c``."""
    helpers = "\n".join(helpers_for(funcs))
    m = "" if fw.precision == "double" else "f"
    p = fw.precision
    c_defines = runtime.CONSTANTS.c_defines("UC_C")
    origins = "\n".join(f"     {o}" for o in dict.fromkeys(tr.program.origins))
    return f"""\
/* unicyclist_controller.c: the {fw.controller} riding controller (see the header).

   Translated from these Python functions (numba steps), specialised for this robot's
   constants:
{origins}
*/
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unicyclist_controller.h"

#define UC_FLOOR floor{m}
#define UC_CEIL ceil{m}
#define UC_FMOD fmod{m}

/* The firmware constants: channel ranges, torque limits, layout, initial state, then
   the controller's gains, models and schedule tables. Offsets of the header: */
{c_defines}
{_table("UC_C", fw.constants, p)}

{helpers}

{funcs}

void uc_init(uc_state *state)
{{
    size_t i;
    for (i = 0; i < UC_NUM_STATE; ++i) {{
        state->z[i] = UC_C[UC_C_SIZE + i];
    }}
}}

uint32_t uc_step(uc_state *state, uc_real t, const uc_inputs *in, uc_outputs *out)
{{
    uc_real inp[UC_NUM_INPUTS];
    uc_real tq[2];
    long status;
{chr(10).join(f"    inp[{k}] = in->{n};" for k, n in enumerate(runtime.CHANNELS))}
    status = {entry}(t, inp, tq, state->z);
    out->Gamma_w = tq[0];
    out->Gamma_t = tq[1];
    return (uint32_t)status;
}}
"""


_CHANNEL_DOCS = (
    "wheel speed (absolute), rad/s",
    "pitch rate, rad/s",
    "pitch, rad",
    "roll rate, rad/s",
    "roll, rad",
    "yaw (heading) rate, rad/s",
    "heading, rad",
    "turntable speed relative to the frame, rad/s",
    "commanded wheel speed, rad/s",
    "commanded heading, rad",
)


def _harness() -> str:
    cols = ",".join(INPUT_COLUMNS)
    return f"""\
/* harness.c: runs the controller on CSV from stdin, one line per sample:
       {cols}
   and writes Gamma_w,Gamma_t,status per line to stdout (%.17g).
   Build:  cc -std=c99 -O2 harness.c unicyclist_controller.c -lm -o harness
   Compiled with -DUC_HARNESS_LIBRARY it is instead a library for hosts (uc_host_step). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "unicyclist_controller.h"

size_t uc_host_state_size(void) {{ return sizeof(uc_state); }}

void uc_host_init(void *state) {{ uc_init((uc_state *)state); }}

/* One sample from doubles: in = the {runtime.NCH} inputs (uc_inputs order), out =
   Gamma_w, Gamma_t, status. */
void uc_host_step(void *state, double t, const double *in, double *out)
{{
    uc_inputs u;
    uc_outputs o;
    uint32_t s;
{chr(10).join(f"    u.{n} = (uc_real)in[{k}];" for k, n in enumerate(runtime.CHANNELS))}
    s = uc_step((uc_state *)state, (uc_real)t, &u, &o);
    out[0] = (double)o.Gamma_w;
    out[1] = (double)o.Gamma_t;
    out[2] = (double)s;
}}

#ifndef UC_HARNESS_LIBRARY
int main(void)
{{
    static const char header[] = "{cols}";
    char line[4096];
    uc_state state;
    double in[{runtime.NCH}], out[3], t;
    unsigned long n = 0;
    if (!fgets(line, sizeof line, stdin)) {{
        fprintf(stderr, "harness: no input\\n");
        return 2;
    }}
    line[strcspn(line, "\\r\\n")] = '\\0';
    if (strncmp(line, header, sizeof header - 1) != 0) {{
        fprintf(stderr, "harness: the header must start with %s\\n", header);
        return 2;
    }}
    uc_init(&state);
    printf("Gamma_w,Gamma_t,status\\n");
    while (fgets(line, sizeof line, stdin)) {{
        char *p = line, *end;
        int k;
        ++n;
        if (line[0] == '\\n' || line[0] == '\\0') {{
            continue;
        }}
        t = strtod(p, &end);
        for (k = 0; k < {runtime.NCH}; ++k) {{
            if (*end != ',') {{
                fprintf(stderr, "harness: line %lu has fewer than {len(INPUT_COLUMNS)} columns\\n", n + 1);
                return 2;
            }}
            p = end + 1;
            in[k] = strtod(p, &end);
        }}
        uc_host_step(&state, t, in, out);
        printf("%.17g,%.17g,%lu\\n", out[0], out[1], (unsigned long)out[2]);
    }}
    return 0;
}}
#endif
"""


# ------------------------------------------------------------------ test vectors


def closed_loop_vectors(fw: Firmware, **kw: Any) -> NDArray[np.float64]:
    """The test vectors of :func:`closed_loop_run` (keywords passed on): one row per
    sample, ``INPUT_COLUMNS`` (what the firmware read) then ``OUTPUT_COLUMNS`` (what it
    answered)."""
    return vectors_from(closed_loop_run(fw, **kw), fw.sample_period)


def closed_loop_run(fw: Firmware, *, duration: float = 12.0, seed: int = 1) -> Any:
    """A closed-loop run of the Python firmware step on ``fw.plant``, for test vectors.

    Heading step of 1 rad at 1 s, wheel-speed step to 1.5 times the design speed at
    half time, Coulomb yaw friction of 0.5 N m (stiction 0.75 N m, 6.2) at the thesis
    robot's scale (times ``M g r_w`` over the thesis robot's,
    :func:`unicyclist.sim.rides.friction_scale`), the chapter 2 sensor noise (2.3, seeded).
    A controller with an ``exercise`` (``fw.exercise``: the mission supervisor's short
    mission from rest, through every mode and back) rides that instead, for its duration.

    Parameters
    ----------
    fw : Firmware
        From :func:`build_firmware`.
    duration : float
        Simulated time, s.
    seed : int
        Seed of the sensor noise.

    Returns
    -------
    SimulationResult
        The run; its estimates start with the firmware's record of each sample
        (:func:`vectors_from`).
    """
    from unicyclist.sim.friction import STICTION_RATIO, YawFriction
    from unicyclist.sim.loop import LoopSettings, prepare, simulate
    from unicyclist.sim.rides import friction_scale
    from unicyclist.sim.sensors import sensor_preset

    W = fw.spec.lateral.wheel_speed
    bound = python_bound(fw)
    half = 0.5 * duration
    refs = {
        "psi_c": lambda t: 1.0 * (t >= 1.0),
        "Omega_c": lambda t: W + 0.5 * W * (t >= half),
    }
    initial = None
    if fw.exercise is not None:
        refs, duration, initial = (fw.exercise[k] for k in ("references", "duration", "initial"))
    sim = prepare(
        fw.plant,
        bound,
        duration,
        initial=initial,
        references=refs,
        friction=YawFriction.from_ratio(0.5 * friction_scale(fw.params), STICTION_RATIO),
        sensors=sensor_preset("thesis", fw.params),
        settings=LoopSettings(sample_period=fw.sample_period),
        seed=seed,
    )
    return simulate(sim)


def vectors_from(res: Any, T: float) -> NDArray[np.float64]:
    """Test-vector rows from a run of a firmware controller (its record in the state)."""
    Z = np.asarray(res.estimates)
    k = np.arange(Z.shape[0] - 1)
    rec = Z[1:, : runtime.NREC]  # the record after sample k is the state before k + 1
    return np.column_stack([k * T, rec])


def python_bound(fw: Firmware, reference_names: tuple[str, ...] | None = None) -> Any:
    """The Python firmware step as a controller for the engine, on ``fw.plant``."""
    from unicyclist.controllers.interface import BoundController

    refs = tuple(reference_names or ("Omega_c", "psi_c"))
    a = runtime.adapter_constants(fw.plant.state_names, refs, fw.plant.input_names)
    return BoundController(
        name=f"firmware:{fw.controller}",
        step=_python_step(fw.kernel),
        constants=np.ascontiguousarray(np.concatenate([a, fw.constants])),
        initial_state=np.concatenate([np.zeros(runtime.NREC), fw.initial_state]),
        state_names=runtime.RECORD + state_names(fw),
        reference_names=refs,
        description={"name": fw.controller, "type": "firmware step (Python)"},
    )


def state_names(fw: Firmware) -> tuple[str, ...]:
    """Names of the firmware state's leading entries: the last good value of each
    channel and the last time (:data:`unicyclist.export.runtime.STATE`), then the
    controller's own states."""
    return runtime.STATE.names + tuple(fw.bound.state_names)


def state_layout(fw: Firmware) -> Layout:
    """The firmware state ``uc_state.z`` as a layout: :data:`unicyclist.export.runtime.
    STATE`, the controller's declared state layout (where it has one), a field per
    further named state (a packed compensator's) and its scratch space."""
    own = fw.bound.state_layout
    fields = list(runtime.STATE.fields) + (list(own.fields) if own is not None else [])
    names = tuple(fw.bound.state_names)[own.size if own is not None else 0 :]
    taken = {f.name.upper() for f in fields}
    for n in names:
        ident = re.sub(r"\W", "_", n)
        ident = ident if ident[:1].isalpha() else f"s_{ident}"
        while ident.upper() in taken:
            ident += "_"
        taken.add(ident.upper())
        fields.append(Field(ident, doc=f"state {n} of the packed controller"))
    lay = Layout("firmware_state", fields)
    rest = fw.initial_state.size - lay.size
    if rest > 0:
        lay = lay.extend("firmware_state", [Field("SCRATCH", rest, doc="scratch space")])
    return lay


_STEPS: dict[int, Any] = {}


def _python_step(kernel: Any) -> Any:
    if id(kernel) not in _STEPS:
        _STEPS[id(kernel)] = (kernel, runtime.python_firmware_step(kernel))
    return _STEPS[id(kernel)][1]


def _format(v: float) -> str:
    return f"{v:.17g}"


def write_vectors(path: Path, rows: NDArray[np.float64]) -> None:
    lines = [",".join(INPUT_COLUMNS + OUTPUT_COLUMNS)]
    for r in rows:
        vals = [_format(v) for v in r[:-1]] + [str(int(r[-1]))]
        lines.append(",".join(vals))
    _atomic_write(path, "\n".join(lines) + "\n")


def _atomic_write(path: Path, text: str) -> None:
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


# ------------------------------------------------------------------ the folder


def _readme(fw: Firmware, manifest: dict[str, Any]) -> str:
    T = fw.sample_period
    hz = 1.0 / T
    return f"""\
# Firmware: {fw.controller} riding controller

Generated by `unicyclist export firmware` for the robot `{manifest["robot"]["source"]}`
({fw.precision} precision, sample period {T:g} s = {hz:g} Hz). Do not edit the C files:
generate them again from the design.

| file | what |
|---|---|
| `unicyclist_controller.h`, `unicyclist_controller.c` | the controller: C99, no heap, reentrant |
| `harness.c` | host program: CSV on stdin, `Gamma_w,Gamma_t,status` on stdout |
| `test_vectors.csv` | inputs and the Python controller's torques from a closed-loop run |
| `manifest.json` | robot, design, controller, precision, schedule range, sizes |

Motor torque limits (the torques are clipped there and the status flags it): wheel
{fw.torque_limits[0]:.6g} N m, turntable {fw.torque_limits[1]:.6g} N m, at the motor
shafts; {fw.torque_limit_basis}.

## Build and check on a host

    cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 harness.c unicyclist_controller.c -lm -o harness
    ./harness < test_vectors.csv > out.csv

`out.csv` must equal the last three columns of `test_vectors.csv` (within 1e-9 N m in
double precision). For a Cortex-M4F:

    arm-none-eabi-gcc -std=c99 -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -c unicyclist_controller.c

A Cortex-M4F has a single-precision FPU only: double precision runs there in software,
several times slower; generate with `--precision float` for such a target and check the
result with `unicyclist simulate SCENARIO --plant full --controller c:DIR`.

## Main loop on a microcontroller ({hz:g} Hz)

```c
#include "unicyclist_controller.h"

static uc_state state;

void control_init(void) {{ uc_init(&state); }}

/* called by a timer interrupt every UC_SAMPLE_PERIOD seconds */
void control_tick(void)
{{
    static uint32_t k = 0;
    uc_inputs in;
    uc_outputs out;
    uint32_t status;
    in.Omega = read_wheel_speed();        /* rad/s, absolute */
    in.theta_dot = read_pitch_rate();     /* rad/s */
    in.theta = read_pitch();              /* rad */
    in.phi_dot = read_roll_rate();
    in.phi = read_roll();
    in.psi_dot = read_yaw_rate();
    in.psi = read_heading_unwrapped();    /* rad, not wrapped to +-pi */
    in.eta_dot = read_turntable_speed();  /* relative to the frame */
    in.Omega_c = command_wheel_speed();
    in.psi_c = command_heading();
    status = uc_step(&state, (uc_real)k * UC_SAMPLE_PERIOD, &in, &out);
    set_wheel_motor_torque(out.Gamma_w);     /* N m, motor side */
    set_turntable_motor_torque(out.Gamma_t);
    if (status != 0) {{
        log_status(status);                   /* UC_STATUS_* bits */
    }}
    ++k;
}}
```

Sensor faults: a NaN or infinite input is replaced by the channel's last good value, a
finite input outside its valid range (see `manifest.json`) is clamped; a time argument
that is not finite or outside its valid range is replaced by the last time plus one
sample period; each sets its status bit. A controller whose torque or state stops being
finite is restarted (zero torques that sample). The torques are always finite and within
the motor limits.
"""


def write_firmware(fw: Firmware, out: str | Path, *, vectors: bool = True) -> dict[str, Any]:
    """Write the firmware folder.

    Parameters
    ----------
    fw : Firmware
        From :func:`build_firmware`.
    out : path
        The folder (created if needed); each file is written atomically.
    vectors : bool
        Run the closed loop and write ``test_vectors.csv`` (:func:`closed_loop_vectors`).

    Returns
    -------
    dict
        The manifest, as written to ``manifest.json``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    src = c_sources(fw)
    for name, text in src.items():
        _atomic_write(out / name, text)
    nrows = 0
    run: dict[str, Any] | None = None
    if vectors:
        res = closed_loop_run(fw)
        rows = vectors_from(res, fw.sample_period)
        write_vectors(out / "test_vectors.csv", rows)
        nrows = rows.shape[0]
        stop = res.stop_event
        run = {
            "status": "completed"
            if stop is None
            else f"stopped: {stop.kind} at t = {stop.time:.3f} s",
            "fell": stop is not None,
            "events": len(res.events),
            "max_abs_pitch": res.summary["max_abs_pitch"],
            "max_abs_roll": res.summary["max_abs_roll"],
        }
    real = 8 if fw.precision == "double" else 4
    manifest: dict[str, Any] = {
        "robot": {
            "source": getattr(fw.params, "source", "parameters"),
            "parameters": fw.params.to_dict(),
        },
        "design": fw.spec.to_dict(),
        "controller": fw.controller,
        "controller_description": _jsonable(fw.bound.description),
        "plant_states": list(fw.plant.state_names),
        "state_names": list(state_names(fw)),
        "precision": fw.precision,
        "sample_period": fw.sample_period,
        "schedule_range": list(fw.schedule) if fw.schedule is not None else None,
        "torque_limits": dict(
            zip(runtime.OUTPUTS, [_num(v) for v in fw.torque_limits], strict=True)
        ),
        "torque_limit_basis": fw.torque_limit_basis,
        "input_ranges": {k: list(v) for k, v in fw.ranges.items()},
        "inputs": list(INPUT_COLUMNS),
        "outputs": list(OUTPUT_COLUMNS),
        "status_bits": dict(runtime.STATUS_BITS),
        "sizes": {
            "state_reals": int(fw.initial_state.size),
            "state_bytes": int(fw.initial_state.size * real),
            "constant_reals": int(fw.constants.size),
            "constant_bytes": int(fw.constants.size * real),
        },
        "test_vectors": nrows,
        "test_vector_run": run,
        "sha256": {k: hashlib.sha256(v.encode()).hexdigest() for k, v in src.items()},
    }
    _atomic_write(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    _atomic_write(out / "README.md", _readme(fw, manifest))
    return manifest


def _num(v: float) -> float | None:
    return None if math.isinf(v) else float(v)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def replay(fw: Firmware, rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """The Python firmware step on rows of ``INPUT_COLUMNS`` (time first), from its
    initial state: rows of Gamma_w, Gamma_t, status."""
    rows = np.ascontiguousarray(np.atleast_2d(rows), dtype=float)
    out = np.zeros((rows.shape[0], 3))
    z = fw.initial_state.copy()
    inputs = np.ascontiguousarray(rows[:, 1 : 1 + runtime.NCH])
    runtime.replay(fw.kernel, np.ascontiguousarray(rows[:, 0]), inputs, fw.constants, z, out)
    return out
