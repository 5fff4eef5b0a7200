"""Firmware export: time per C step, code and state size, agreement with Python.

For every riding controller of the export (thesis robot, double precision): generate
the firmware with its test vectors, compile it with the strict flags, check the harness
against the vectors, time ``uc_step`` over the vector inputs in a C loop, and measure
the object's code size on the host and, where ``arm-none-eabi-gcc`` exists, for a
Cortex-M4F (-Os). Targets: a step within 2 us on the host, the state within 1 KiB, code
within 32 KiB.

Where ``arm-none-eabi-gcc`` and ``qemu-system-arm`` exist, each controller is also
exported as the float Cortex-M4F program (``--target cortex-m4f``), run under QEMU's
mps2-an386 with instruction counting (``-icount shift=0``: one instruction is one ns of
virtual time) on a 2 s ``ride`` in the loop, and the instructions of each ``uc_step``
are reported as ``m4_instructions`` (median, max over the ride). The firmware times its
step with SysTick on the 25 MHz core clock, so a count is a multiple of 40 instructions
(the resolution) and includes any SysTick interrupt taken during the step.

    PYTHONPATH=src python benchmarks/firmware.py [--repeat N] [--no-m4]

Ends with one line of JSON: step_ns, text_bytes, text_bytes_cortex_m4, state_bytes,
max_abs_torque_diff and m4_instructions (the worst controller for each), then per
controller.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from unicyclist.design.spec import thesis_spec
from unicyclist.export import riding
from unicyclist.export.compiled import (
    STRICT_FLAGS,
    c_compiler,
    compile_firmware,
    cross_compile,
    host_sizes,
    run_harness,
)
from unicyclist.export.generate import build_firmware, write_firmware
from unicyclist.params import preset

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "unicyclist_controller.h"

int main(int argc, char **argv)
{
    long n = 0, cap = 1 << 16, k, rep, repeat = atol(argv[1]);
    double *buf = malloc(sizeof(double) * 11 * cap);
    char line[4096];
    struct timespec a, b;
    uc_state s;
    uc_outputs o;
    volatile double sink = 0;
    (void)argc;
    if (!fgets(line, sizeof line, stdin)) return 2;
    while (n < cap && fgets(line, sizeof line, stdin)) {
        char *p = line;
        int j;
        for (j = 0; j < 11; ++j) { buf[11 * n + j] = strtod(p, &p); ++p; }
        ++n;
    }
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (rep = 0; rep < repeat; ++rep) {
        uc_init(&s);
        for (k = 0; k < n; ++k) {
            const double *r = buf + 11 * k;
            uc_inputs in = {r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10]};
            sink += uc_step(&s, r[0], &in, &o);
            sink += o.Gamma_t;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.3f %lu\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / (double)(n * repeat),
           (unsigned long)sizeof(uc_state));
    free(buf);
    return 0;
}
"""


def measure(name: str, work: Path, repeat: int) -> dict[str, object]:
    p, spec = preset("thesis"), thesis_spec()
    fw = build_firmware(p, spec, name, torque_limits=(10.0, 5.0))
    d = work / name
    write_firmware(fw, d)
    exe = compile_firmware(d, d / "harness")
    text = (d / "test_vectors.csv").read_text()
    ref = np.loadtxt(d / "test_vectors.csv", delimiter=",", skiprows=1)
    got = run_harness(exe, text)
    diff = float(np.max(np.abs(got[:, :2] - ref[:, -3:-1])))
    (d / "bench.c").write_text(BENCH_C)
    cc = c_compiler()
    assert cc is not None
    subprocess.run([cc, *STRICT_FLAGS, "-I", str(d), str(d / "bench.c"),
                    str(d / "unicyclist_controller.c"), "-lm", "-o", str(d / "bench")],
                   check=True)  # fmt: skip
    out = subprocess.run([str(d / "bench"), str(repeat)], input=text, capture_output=True,
                         text=True, check=True).stdout.split()  # fmt: skip
    obj = d / "controller.o"
    subprocess.run([cc, *STRICT_FLAGS, "-c", str(d / "unicyclist_controller.c"), "-o",
                    str(obj)], check=True)  # fmt: skip
    host = host_sizes(obj)
    arm = cross_compile(d)
    return {
        "step_ns": float(out[0]),
        "state_bytes": int(out[1]),
        "text_bytes": host.get("text"),
        "rodata_bytes": host.get("rodata"),
        "text_bytes_cortex_m4": None if arm is None else arm["text"],
        "rodata_bytes_cortex_m4": None if arm is None else arm["rodata"],
        "max_abs_torque_diff": diff,
        "samples": int(ref.shape[0]),
    }


INSTRUCTIONS_PER_TICK = 40
"""-icount shift=0 gives 1 ns of virtual time per instruction; SysTick counts at 25 MHz."""


def m4_instructions(name: str, work: Path, duration: float = 2.0) -> dict[str, object] | None:
    """Instructions per ``uc_step`` of the float Cortex-M4F build under QEMU -icount."""
    from unicyclist.export import cortex_m4
    from unicyclist.hil.link import Channel, QemuLink, qemu_available
    from unicyclist.hil.loop import ride
    from unicyclist.sim import scenarios

    if cortex_m4.arm_toolchain() or qemu_available():
        return None
    p, spec = preset("thesis"), thesis_spec()
    fw = build_firmware(p, spec, name, precision="float", torque_limits=(10.0, 5.0))
    d = work / f"{name}-m4"
    cortex_m4.write_project(fw, d)
    elf = cortex_m4.build(d)
    sim = scenarios.build(riding.get(name).scenario, p, spec, plant="full",
                          duration=duration, seed=1, options={"controller": name})  # fmt: skip
    with QemuLink(elf, icount=0) as q:
        res, stats = ride(sim, Channel(q), deadline_ms=20000, reply_timeout=30.0)
    tk = stats.get("step_ticks") or {}
    return {
        "median": None if not tk else tk["median"] * INSTRUCTIONS_PER_TICK,
        "max": None if not tk else tk["max"] * INSTRUCTIONS_PER_TICK,
        "resolution": INSTRUCTIONS_PER_TICK,
        "samples": stats["host"]["commands"].get("ok", 0),
        "ride": "completed" if res.stop_event is None else res.stop_event.kind,
        "elf_text_bytes": cortex_m4.elf_sizes(elf).get("text"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=200, help="passes over the test vectors")
    ap.add_argument("--no-m4", action="store_true", help="skip the QEMU instruction counts")
    args = ap.parse_args()
    if c_compiler() is None:
        print(json.dumps({"skipped": "no C compiler"}))
        return
    per: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in riding.names():
            per[name] = measure(name, Path(tmp), args.repeat)
            per[name]["m4_instructions"] = None if args.no_m4 else m4_instructions(name, Path(tmp))
            print(name, per[name], flush=True)

    def worst(key: str) -> object:
        vals = [v[key] for v in per.values() if v[key] is not None]
        return max(vals) if vals else None  # type: ignore[type-var]

    print(json.dumps({
        "step_ns": worst("step_ns"),
        "text_bytes": worst("text_bytes"),
        "text_bytes_cortex_m4": worst("text_bytes_cortex_m4"),
        "state_bytes": worst("state_bytes"),
        "max_abs_torque_diff": worst("max_abs_torque_diff"),
        "m4_instructions": _worst_m4(per),
        "controllers": per,
    }))  # fmt: skip


def _worst_m4(per: dict[str, dict[str, object]]) -> dict[str, object] | None:
    counts = [v["m4_instructions"] for v in per.values() if v.get("m4_instructions")]
    if not counts:
        return None
    return {k: max(c[k] for c in counts if c[k] is not None)  # type: ignore[index]
            for k in ("median", "max")}  # fmt: skip


if __name__ == "__main__":
    main()
