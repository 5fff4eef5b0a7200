"""Station keeping on the robot's own computer: the learned policy, judged by campaign and by cost.

1. **Holds** (``unicyclist campaign``, scenario ``station-keeping``, controller
   ``policy``: the policy that ships for the thesis robot, run compiled in the engine):
   ``--runs`` holds of ``--duration`` s on the full plant with the chapter 2 sensor noise,
   the 2.2.1 motor lags, the policy's torque limits, stick-slip yaw friction drawn
   uniformly in 0-2 N m kinematic (stiction 1.5 times it), every mass and inertia of the
   plant drawn uniformly and independently within +-10 % of the robot's (a draw that is
   not a physical body, an inertia above the sum of the other two, is the campaign's
   ``invalid`` and not held: the thesis's wheel and turntable are thin discs, I1 + I2 =
   I3 to the digits given, so about three draws in four are), initial roll and pitch uniform
   within +-2 deg, and a computation delay of ``--delay`` s (default 1 ms). Success: no
   fall and the contact point within 0.1 m of where the hold began, throughout.
2. **Cost of one step in C**: the policy's compiled step translated to C99
   (:mod:`unicyclist.export.translate`, the translator of the firmware export), compiled
   with ``gcc -O2`` and timed over 1e5 calls that each run the network (the worst case:
   the policy calls it every fifth sample on the thesis robot and holds in between);
   median of 100 batches of 1000 calls, in ns per call.
3. **Cost on a Cortex-M4F**: the network call's instructions (float build) counted under
   QEMU (:func:`m4_measure`), or a documented count from its multiply-adds and tanh
   (:func:`m4_count`) without the tools.
4. **Missions** (scenario ``mission``, controller ``policy``: the mission supervisor of
   the thesis robot, :mod:`unicyclist.controllers.mission`): ``--mission-runs`` missions
   (hold 10 s, three legs of 10 s at a wheel speed drawn in E2's 0.5-20 rad/s with the
   heading changing by 0.5 rad and back, stop, hold 10 s) under the holds' conditions.
   Success: no fall, the heading within 0.05 rad of its command at the end of each leg
   after a change, back at rest in time, and every hold within 0.2 m.
5. **Riding E2** (scenario ``ride``, controller ``mission``, which rides as the robust
   controller does): ``--e2-runs`` 20 s rides of envelope E2 (W 0.5-20 rad/s, friction
   0-10 N m at stiction 1.5x, |roll0|, |pitch0| <= 5 deg, 0.5 rad heading step at 2 s;
   :data:`unicyclist.sim.rides.E2`) with the motors' peak torques and top speeds, the
   masses and inertias within +-10 % and the computation delay. Success as the envelope
   campaigns judge it (``benchmarks/robust.py``).

Run ``nice -n 10 python benchmarks/station.py [--runs 9000] [--duration 60] [--delay
0.001] [--mission-runs 9000] [--e2-runs 9000] [--workers 2] [--out DIR]``; it writes the
campaign folders (an existing one resumes), ``results.json``, ``station.png`` and
``missions.png`` into ``--out`` (default ``build/benchmarks/station``) and ends with one
line of JSON holding ``hold_success``, ``hold_ci``, ``max_drift_m``, ``mission_success``,
``mission_ci``, ``e2_success``, ``e2_ci`` (null where a part ran no runs), ``step_ns_c``,
``m4_instructions``, ``runs`` (holds) and ``computation_delay_s``. Every rate is over the
draws that are physical bodies.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
ERROR = 0.10
"""Relative error of each mass and inertia between the policy's robot and the plant."""


def hold_spec(runs: int, duration: float, delay: float, seed: int) -> str:
    """The campaign spec of the holds (TOML text)."""
    from unicyclist.params import preset
    from unicyclist.studies.station_policy import MASSES_AND_INERTIAS

    p = preset("thesis")
    vary = "\n".join(
        f'"params.{n}" = {{ uniform = [{getattr(p, n) * (1 - ERROR)!r}, '
        f"{getattr(p, n) * (1 + ERROR)!r}] }}"
        for n in MASSES_AND_INERTIAS
    )
    return f"""[campaign]
scenario = "station-keeping"
controller = "policy"
runs = {runs}
seed = {seed}
duration = {duration}
chunk = 100
sensors = "thesis"
actuators = "thesis"
computation_delay = {delay}
[vary]
friction = {{ uniform = [0.0, 2.0] }}
stiction_ratio = {{ values = [1.5] }}
roll0_deg = {{ uniform = [-2.0, 2.0] }}
pitch0_deg = {{ uniform = [-2.0, 2.0] }}
{vary}
[success]
drift = 0.1
"""


def _masses_and_inertias(params: Any) -> str:
    """``[vary]`` lines drawing every mass and inertia within +-ERROR of ``params``'s."""
    from unicyclist.studies.station_policy import MASSES_AND_INERTIAS

    return "\n".join(
        f'"params.{n}" = {{ uniform = [{getattr(params, n) * (1 - ERROR)!r}, '
        f"{getattr(params, n) * (1 + ERROR)!r}] }}"
        for n in MASSES_AND_INERTIAS
    )


def mission_spec(runs: int, delay: float, seed: int) -> str:
    """The campaign spec of the missions (module docstring, 4.)."""
    from unicyclist.params import preset

    return f"""[campaign]
scenario = "mission"
controller = "policy"
runs = {runs}
seed = {seed}
duration = 10.0
chunk = 100
sensors = "thesis"
actuators = "thesis"
computation_delay = {delay}
[vary]
wheel_speed = {{ uniform = [0.5, 20.0] }}
heading_step = {{ values = [0.5] }}
friction = {{ uniform = [0.0, 2.0] }}
stiction_ratio = {{ values = [1.5] }}
roll0_deg = {{ uniform = [-2.0, 2.0] }}
pitch0_deg = {{ uniform = [-2.0, 2.0] }}
{_masses_and_inertias(preset("thesis"))}
[success]
heading_error = 0.05
drift = 0.2
"""


def e2_spec(runs: int, delay: float, seed: int) -> str:
    """The campaign spec of the E2 rides (module docstring, 5.)."""
    from unicyclist.params import motor_preset, preset
    from unicyclist.sim.rides import E2
    from unicyclist.studies.envelope_campaigns import envelope_spec

    p = preset("thesis")
    text = envelope_spec(
        E2, p, motor_preset("thesis"), controller="mission", params_source="thesis",
        runs=runs, seed=seed, chunk=250, top_speeds=True, computation_delay=delay,
    )  # fmt: skip
    return text.replace("[vary]\n", "[vary]\n" + _masses_and_inertias(p) + "\n", 1)


def c_step_ns(policy: Any, work: Path, precision: str = "double") -> dict[str, Any]:
    """Median ns per network call of the policy's step translated to C, gcc -O2."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return {"step_ns_c": None, "why": "no gcc"}
    entry, text, nz = _policy_c(policy, precision)
    real = "double" if precision == "double" else "float"
    src = f"""#include <math.h>
#include <stdio.h>
#include <time.h>
#include <stdlib.h>
typedef {real} uc_real;
{text}
static double now(void) {{ struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e9 + ts.tv_nsec; }}
static int cmp(const void *a, const void *b) {{ double x = *(const double *)a,
  y = *(const double *)b; return (x > y) - (x < y); }}
int main(void) {{
  uc_real z[{nz}] = {{0}}, y[12] = {{0}}, u[3];
  double t[100], sink = 0.0;
  for (int r = 0; r < 100; ++r) {{
    double t0 = now();
    for (int i = 0; i < 1000; ++i) {{
      y[1] = (uc_real)(0.001 * (i % 7)); y[4] = (uc_real)(0.0005 * (i % 11));
      {entry}(0, z, y, u);
      sink += u[0];
    }}
    t[r] = (now() - t0) / 1000.0;
  }}
  qsort(t, 100, sizeof t[0], cmp);
  printf("%.1f %g\\n", t[50], sink);
  return 0;
}}
"""
    d = work / f"policy_{precision}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "bench.c").write_text(src, encoding="utf-8")
    exe = d / "bench"
    subprocess.run(
        [
            gcc,
            "-std=c99",
            "-O2",
            "-D_POSIX_C_SOURCE=199309L",
            str(d / "bench.c"),
            "-o",
            str(exe),
            "-lm",
        ],
        check=True,
    )
    text = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    size = subprocess.run(["size", str(exe)], capture_output=True, text=True).stdout
    return {"step_ns_c": float(text.split()[0]), "precision": precision, "size": size.strip()}


def _policy_c(policy: Any, precision: str) -> tuple[str, str, int]:
    """The policy's step in C with the network run at every call (the worst case)."""
    from unicyclist.export.policy import policy_c
    from unicyclist.params import preset
    from unicyclist.sim.plants import nonlinear_plant

    return policy_c(policy, nonlinear_plant("full", preset("thesis")), precision, every_call=True)


M4_MAIN = """#include <stdint.h>
#include <math.h>
#include "uc_hal.h"
{text}
static char *put(char *p, uint32_t v) {{
  char b[12]; int n = 0;
  do {{ b[n++] = (char)('0' + v % 10u); v /= 10u; }} while (v);
  *p++ = ' ';
  while (n) *p++ = b[--n];
  return p;
}}
static uc_real z[{nz}], y[12], u[3];
int main(void) {{
  uint32_t d[64];
  char line[96];
  hal_init();
  for (int r = 0; r < 64; ++r) {{
    y[1] = (uc_real)(0.001f * (float)(r % 7)); y[4] = (uc_real)(0.0005f * (float)(r % 11));
    uint64_t t0 = hal_ticks();
    {entry}(0, z, y, u);
    d[r] = (uint32_t)(hal_ticks() - t0);
  }}
  uint32_t lo = d[1], hi = d[1];
  for (int r = 1; r < 64; ++r) {{ if (d[r] < lo) lo = d[r]; if (d[r] > hi) hi = d[r]; }}
  char *p = line;
  p[0] = 'U'; p[1] = 'C'; p[2] = 'M'; p[3] = '4'; p += 4;
  p = put(put(put(p, lo), hi), d[32]);
  *p = 0;
  hal_log(line);
  for (;;) {{ }}
}}
"""


def m4_measure(policy: Any, work: Path) -> dict[str, Any] | None:
    """Instructions of one network call of the float build on QEMU's Cortex-M4F
    (mps2-an386, ``-icount shift=0``: one instruction per ns of virtual time; SysTick on
    the 25 MHz core clock, so a count is a multiple of 40 instructions), with the
    firmware program's startup code, port and linker script; None without the tools."""
    from importlib import resources

    from unicyclist.export.cortex_m4 import TEMPLATE_FILES

    cc, qemu = shutil.which("arm-none-eabi-gcc"), shutil.which("qemu-system-arm")
    if cc is None or qemu is None:
        return None
    d = work / "m4"
    d.mkdir(parents=True, exist_ok=True)
    tpl = resources.files("unicyclist.export") / "templates" / "cortex_m4"
    for name in TEMPLATE_FILES:
        if name.endswith((".ld", ".h")) or name in ("startup_cortex_m4.c", "port_mps2_an386.c"):
            (d / name).write_text(tpl.joinpath(name).read_text(encoding="utf-8"), encoding="utf-8")
    (d / "unicyclist_controller.h").write_text(
        "typedef float uc_real;\ntypedef struct { float v[8]; } uc_inputs;\n", encoding="utf-8"
    )
    entry, text, nz = _policy_c(policy, "float")
    (d / "main.c").write_text(M4_MAIN.format(text=text, nz=nz, entry=entry), encoding="utf-8")
    arch = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
    elf = d / "policy.elf"
    built = subprocess.run(
        [cc, "-std=c99", *arch, "-O2", "-ffp-contract=off", "-ffunction-sections",
         "-fdata-sections", "-T", "mps2_an386.ld", "-nostartfiles", "--specs=nano.specs",
         "--specs=nosys.specs", "-Wl,--gc-sections", "main.c", "startup_cortex_m4.c",
         "port_mps2_an386.c", "-lm", "-o", str(elf)],
        cwd=d, capture_output=True, text=True,
    )  # fmt: skip
    if built.returncode != 0:
        raise RuntimeError(f"arm-none-eabi-gcc failed:\n{built.stderr}")
    size = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True)
    cmd = [qemu, "-machine", "mps2-an386", "-cpu", "cortex-m4", "-display", "none",
           "-monitor", "none", "-icount", "shift=0,align=off", "-kernel", str(elf),
           "-serial", "null", "-serial", "stdio"]  # fmt: skip
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        line = ""
        t0 = time.time()
        while "UCM4" not in line and time.time() - t0 < 60:
            line = p.stdout.readline() if p.stdout else ""
    finally:
        p.kill()
        p.wait()
    parts = line.split()
    if len(parts) < 4:
        return None
    lo, hi, mid = (40 * int(v) for v in parts[1:4])
    fields = size.stdout.split("\n")[1].split() if size.returncode == 0 else []
    return {
        "m4_instructions": hi,
        "m4_instructions_min": lo,
        "m4_instructions_mid_run": mid,
        "elf_text_bytes": int(fields[0]) if fields else None,
        "elf_bss_bytes": int(fields[2]) if fields else None,
    }


def m4_count(policy: Any) -> dict[str, Any]:
    """A documented instruction count of one network call on a Cortex-M4F (float).

    Per multiply-add of a layer's inner loop: two loads (a weight from flash, an
    activation), one fused multiply-add (``vfma.f32``), the index update and the
    compare-and-branch, 5 instructions. Per tanh: newlib's ``tanhf`` takes one ``expm1f``
    and a division, about 60 instructions. Per unit: a bias load and a store, 6 with the
    loop. The dead reckoning (``sinf``, ``cosf``: about 50 each) and the input scaling and
    clipping add about 200. Flash and RAM follow from the layouts: constants in flash
    (float), the state and scratch in RAM.
    """
    cost = policy.cost()
    h1, h2 = policy.hidden
    units = h1 + h2 + 2
    count = 5 * cost["multiply_adds"] + 60 * cost["tanh"] + 6 * units + 2 * 50 + 200
    return {
        "m4_instructions": int(count),
        "basis": "documented count (m4_count): 5 per multiply-add, 60 per tanhf, 6 per "
        "unit, 100 for sinf and cosf, 200 for the inputs",
        "flash_bytes_constants": 4 * cost["constants"],
        "ram_bytes_state": 4 * (5 + h1 + h2),
    }


def figure(rows: Any, path: Path, s: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    drift = np.asarray(rows["max_drift"], float)
    fric = np.asarray(rows["friction"], float)
    ok = np.asarray([o == "ok" for o in rows["outcome"]])
    fell = np.asarray([o.startswith("fall") or o == "nonfinite" for o in rows["outcome"]])
    a.hist(drift[~fell], bins=40, color="C0")
    a.axvline(0.1, color="C3", lw=1, label="0.1 m")
    a.set(xlabel="largest drift of the contact point (m)", ylabel="holds")
    a.set_title(
        f"{s['runs']} holds of {s['duration_s']:g} s: {100 * s['hold_success']:.1f} % within "
        f"0.1 m ({int(fell.sum())} fell)",
        fontsize=9,
    )
    a.legend()
    b.scatter(fric[ok], drift[ok], s=4, color="C0", label="within 0.1 m")
    b.scatter(fric[~ok & ~fell], drift[~ok & ~fell], s=8, color="C1", label="drifted")
    b.scatter(fric[fell], np.full(fell.sum(), 0.0), s=12, marker="x", color="C3", label="fell")
    b.set(xlabel="kinematic yaw friction (N m)", ylabel="largest drift (m)")
    b.set_title("drift against the friction the policy does not know", fontsize=9)
    b.legend(fontsize=8)
    for x in (a, b):
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9000,
                    help="holds drawn (about 1 in 4.4 is a physical body and is held)")  # fmt: skip
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--delay", type=float, default=0.001, help="computation delay, s")
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks" / "station")
    ap.add_argument("--policy", type=Path, default=None,
                    help="a policy file for the thesis robot (default: the one that ships)")  # fmt: skip
    ap.add_argument("--mission-runs", type=int, default=9000, help="missions drawn")
    ap.add_argument("--e2-runs", type=int, default=9000, help="E2 rides drawn")
    a = ap.parse_args()
    out: Path = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    from unicyclist.controllers.policy import policy_for
    from unicyclist.params import preset

    policy = policy_for(preset("thesis"), a.policy)
    t0 = time.perf_counter()
    s: dict[str, Any] = {"mission_success": None, "e2_success": None}
    if a.runs > 0:
        s.update(holds(a, out))
        s["hold_seconds"] = round(time.perf_counter() - t0, 1)
    if a.mission_runs > 0:
        t1 = time.perf_counter()
        s.update(missions(a, out))
        s["mission_seconds"] = round(time.perf_counter() - t1, 1)
    if a.e2_runs > 0:
        t1 = time.perf_counter()
        s.update(e2(a, out))
        s["e2_seconds"] = round(time.perf_counter() - t1, 1)
    with tempfile.TemporaryDirectory() as tmp:
        cd = c_step_ns(policy, Path(tmp), "double")
        cf = c_step_ns(policy, Path(tmp), "float")
        m4 = m4_measure(policy, Path(tmp))
    est = m4_count(policy)
    s.update({
        "step_ns_c": cd["step_ns_c"],
        "step_ns_c_float": cf["step_ns_c"],
        "m4_instructions": (m4 or est)["m4_instructions"],
        "m4_measured": m4,
        "m4_documented_count": est,
        "computation_delay_s": a.delay,
        "policy": policy.summary(),
    })  # fmt: skip
    (out / "results.json").write_text(json.dumps(s, indent=1), encoding="utf-8")
    keep = ("hold_success", "hold_ci", "max_drift_m", "mission_success", "mission_ci",
            "mission_runs", "mission_causes", "e2_success", "e2_ci", "e2_runs", "e2_causes",
            "step_ns_c", "step_ns_c_float", "m4_instructions", "runs", "computation_delay_s",
            "falls", "drifted", "drawn", "hold_seconds", "mission_seconds",
            "e2_seconds")  # fmt: skip
    print(json.dumps({k: s.get(k) for k in keep}))


def _campaign(a: Any, out: Path, name: str, text: str) -> Any:
    """Run the campaign of spec ``text`` in ``out/name`` on a local Dask cluster; its
    rows that were ridden (physical draws)."""
    from unicyclist.studies.campaign import CampaignStore, dask_client, run_campaign
    from unicyclist.studies.campaign_spec import loads_campaign

    spec_path = out / f"{name}.toml"
    spec_path.write_text(text, encoding="utf-8")
    spec = loads_campaign(text, source=str(spec_path), base=out)
    with dask_client(workers=a.workers) as client:
        run_campaign(spec, out / name, client=client, progress=False)
    rows = CampaignStore(out / name).read()
    return rows[rows["outcome"] != "invalid"].reset_index(drop=True), len(rows)


def _rate(rows: Any, prefix: str, drawn: int) -> dict[str, Any]:
    from unicyclist.studies.campaign.summary import wilson

    n = len(rows)
    k = int((rows["outcome"] == "ok").sum())
    lo, hi = wilson(k, n)
    causes = {str(o): int(v) for o, v in rows["outcome"].value_counts().items()}
    return {
        f"{prefix}_success": k / n if n else math.nan,
        f"{prefix}_ci": [lo, hi],
        f"{prefix}_runs": n,
        f"{prefix}_drawn": drawn,
        f"{prefix}_causes": causes,
    }


def missions(a: Any, out: Path) -> dict[str, Any]:
    """The campaign of missions (module docstring, 4.) and its figure."""
    rows, drawn = _campaign(a, out, "missions", mission_spec(a.mission_runs, a.delay, a.seed))
    s = _rate(rows, "mission", drawn)
    mission_figure(rows, out / "missions.png", s)
    return s


def e2(a: Any, out: Path) -> dict[str, Any]:
    """The campaign of E2 rides (module docstring, 5.)."""
    rows, drawn = _campaign(a, out, "e2", e2_spec(a.e2_runs, a.delay, a.seed + 1))
    s = _rate(rows, "e2", drawn)
    low = rows["wheel_speed"] < 2.0
    s["e2_success_below_2_rad_s"] = float((rows["outcome"][low] == "ok").mean())
    s["e2_success_from_2_rad_s"] = float((rows["outcome"][~low] == "ok").mean())
    return s


def mission_figure(rows: Any, path: Path, s: dict[str, Any]) -> None:
    """Missions that succeed against the wheel speed and the friction, by outcome."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    W = np.asarray(rows["wheel_speed"], float)
    fric = np.asarray(rows["friction"], float)
    out = np.asarray(rows["outcome"])
    edges = np.linspace(0.5, 20.0, 14)
    mid = 0.5 * (edges[1:] + edges[:-1])
    for name, color in (("ok", "C0"), ("tracking", "C1"), ("drift", "C2")):
        share = [np.mean(out[(W >= lo) & (W < hi)] == name) for lo, hi in itertools.pairwise(edges)]
        a.plot(mid, share, "o-", color=color, label=name, ms=3)
    fell = np.array([o.startswith("fall") or o == "nonfinite" for o in out])
    share = [np.mean(fell[(W >= lo) & (W < hi)]) for lo, hi in itertools.pairwise(edges)]
    a.plot(mid, share, "x-", color="C3", label="fell")
    a.set(xlabel="commanded wheel speed W (rad/s)", ylabel="share of missions", ylim=(0, 1))
    a.set_title(f"{s['mission_runs']} missions: {100 * s['mission_success']:.1f} % succeed",
                fontsize=9)  # fmt: skip
    a.legend(fontsize=8)
    for name, color, m in (("ok", "C0", "."), ("tracking", "C1", "o"), ("drift", "C2", "s")):
        k = out == name
        b.scatter(W[k], fric[k], s=6 if name == "ok" else 12, color=color, marker=m, label=name)
    b.scatter(W[fell], fric[fell], s=16, color="C3", marker="x", label="fell")
    b.set(xlabel="commanded wheel speed W (rad/s)", ylabel="kinematic yaw friction (N m)")
    b.set_title("outcome of each mission", fontsize=9)
    b.legend(fontsize=8)
    for x in (a, b):
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def holds(a: Any, out: Path) -> dict[str, Any]:
    """The campaign of holds (module docstring, 1.) and its figure."""
    from unicyclist.studies.campaign import CampaignStore, dask_client, run_campaign
    from unicyclist.studies.campaign.summary import wilson
    from unicyclist.studies.campaign_spec import loads_campaign

    spec_path = out / "holds.toml"
    text = hold_spec(a.runs, a.duration, a.delay, a.seed)
    if a.policy is not None:
        text = text.replace('controller = "policy"', f'controller = "policy:{a.policy.resolve()}"')
    spec_path.write_text(text, encoding="utf-8")
    spec = loads_campaign(text, source=str(spec_path), base=out)
    with dask_client(workers=a.workers) as client:
        run_campaign(spec, out / "holds", client=client, progress=False)
    rows = CampaignStore(out / "holds").read()
    drawn = len(rows)
    rows = rows[rows["outcome"] != "invalid"].reset_index(drop=True)  # not a physical body
    outcomes = list(rows["outcome"])
    n = len(outcomes)
    k = sum(o == "ok" for o in outcomes)
    lo, hi = wilson(k, n)
    held = [d for d, o in zip(rows["max_drift"], outcomes, strict=True) if o in ("ok", "drift")]
    s = {
        "hold_success": k / n,
        "hold_ci": [lo, hi],
        "max_drift_m": float(max(held)) if held else math.nan,
        "median_drift_m": float(np.median(held)) if held else math.nan,
        "falls": sum(o.startswith("fall") or o == "nonfinite" for o in outcomes),
        "drifted": sum(o == "drift" for o in outcomes),
        "runs": n,
        "drawn": drawn,
        "duration_s": a.duration,
    }
    figure(rows, out / "station.png", s)
    return s


if __name__ == "__main__":
    main()
