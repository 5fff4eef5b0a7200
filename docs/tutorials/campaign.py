# %% [markdown]
# # A Monte Carlo campaign on a local Dask cluster
#
# One ride says little about a controller; a campaign rides it many times over a range
# of conditions (wheel speeds, friction levels, initial tilts, a robot parameter off its
# nominal value) and counts the successes. This tutorial:
#
# 1. writes the example campaign spec and shrinks it to a size that runs in a minute;
# 2. runs it on a local Dask cluster of two worker processes;
# 3. reads what the campaign folder holds: the summary, the per-run table, the report;
# 4. tabulates success by condition;
# 5. reruns one run with its full histories.
#
# Run it as a notebook, or as a plain script: `python docs/tutorials/campaign.py`. The
# default campaign is a handful of short rides; `UNICYCLIST_TUTORIAL_FULL=1` runs 200
# rides of 20 s (a few minutes on a laptop; the example's 2000 rides are a job for a
# cluster: `--scheduler ADDRESS` sends the runs to a running Dask scheduler).

# %%
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

FULL = os.environ.get("UNICYCLIST_TUTORIAL_FULL") == "1"
work = Path(tempfile.mkdtemp(prefix="unicyclist-tutorial-"))


def sh(command: str) -> str:
    """Run a unicyclist command in the work folder, show what it printed, fail loudly.

    It runs as ``python -m unicyclist`` with this notebook's Python, which is what the
    ``unicyclist`` command of the same installation runs."""
    argv = shlex.split(command)
    assert argv[0] == "unicyclist"
    done = subprocess.run(
        [sys.executable, "-m", "unicyclist", *argv[1:]], cwd=work, capture_output=True, text=True
    )
    print(f"$ {command}\n{done.stdout[-1500:]}{done.stderr[-1500:]}")
    assert done.returncode == 0, f"exit status {done.returncode}"
    return done.stdout


# %% [markdown]
# ## 1. The spec
#
# A campaign is described by one TOML file: what is ridden (`[campaign]`: scenario,
# controller, plant, robot, design, sensors, motors, number of runs, the master seed, the
# duration), what varies from run to run (`[vary]`: a uniform range, a list of values or
# a normal distribution per condition, and robot parameters relative to their nominal
# values) and what counts as success (`[success]`). `--example` prints a commented one.

# %%
example = sh("unicyclist campaign --example")

# %% [markdown]
# We shrink it: fewer and shorter runs, and the friction drawn from two levels instead
# of a range, so that the success table below has one row per level. Each run's
# randomness comes from the master seed and its run number alone, so the same spec
# gives the same runs whatever the cluster. `chunk` runs make one task, committed to the
# folder at once; a campaign interrupted and started again resumes from the chunks it
# has.

# %%
runs, duration, chunk = (200, 20.0, 25) if FULL else (8, 8.0, 2)
edits = {
    r"^runs = \d+": f"runs = {runs}",
    r"^duration = [\d.]+": f"duration = {duration}",
    r"^chunk = \d+": f"chunk = {chunk}",
    r"^friction = \{.*?\}": "friction = { values = [0.0, 5.0] }",
}
spec = example
for pattern, new in edits.items():
    spec, n = re.subn(pattern, new, spec, count=1, flags=re.MULTILINE)
    assert n == 1, f"the example spec has no line matching {pattern}"
(work / "spec.toml").write_text(spec, encoding="utf-8")
print(
    "\n".join(
        line for line in spec.splitlines() if re.match(r"(runs|duration|chunk|friction) ", line)
    )
)

# %% [markdown]
# ## 2. The run
#
# `--workers 2` starts a local Dask cluster of two worker processes on the loopback
# interface (the default is one per core); each worker compiles the simulator once,
# which is most of the time of a small campaign. The command prints the summary as JSON
# when it is done (shortened here) and writes it to `summary.json`.

# %%
sh("unicyclist campaign spec.toml --out camp --workers 2 --no-progress")
summary = json.loads((work / "camp" / "summary.json").read_text())
print("success:", summary["success"])
print("failure causes:", summary["failure_causes"])

# %% [markdown]
# ## 3. What the folder holds
#
# - `spec.toml`: the spec as run (a resumed campaign checks it is the same);
# - `campaign.json`: the campaign's identity and settings;
# - `runs.parquet/`: one row per run (its drawn conditions, its outcome and its
#   measures), written chunk by chunk as parquet parts;
# - `summary.json`: the success rate with its 95 % Wilson interval, the failure causes,
#   and the success rate in bands of every varied condition;
# - `index.html`: the same as a report page with figures.

# %%
print(sorted(p.name for p in (work / "camp").iterdir()))
table = pd.read_parquet(work / "camp" / "runs.parquet").sort_values("run_id")
print(table.columns.tolist())
table[["run_id", "wheel_speed", "friction", "roll0_deg", "outcome", "heading_error"]]

# %% [markdown]
# `outcome` is `ok` for a success, else why the run failed: `fall_roll` or
# `fall_pitch`, `tracking` (upright but outside the `[success]` limits on heading or
# wheel-speed error over the last `settle_time`), `nonfinite` or `invalid`.
#
# ## 4. Success by condition
#
# The rides here are short: what the heading step at 2 s leaves before the last
# `settle_time` seconds is little, and under high friction the robust controller turns
# in small hops, so expect `tracking` failures there at the default size.
#
# From the per-run table, success by friction level, and by wheel speed in two bands.
# `summary.json` holds the same per condition, in bands, with Wilson intervals.

# %%
table["ok"] = table["outcome"] == "ok"
table["speed band"] = pd.cut(table["wheel_speed"], [0.5, 10.0, 20.0])
by_friction = table.groupby("friction")["ok"].agg(runs="size", successes="sum", rate="mean")
by_speed = table.groupby("speed band", observed=False)["ok"].agg(
    runs="size", successes="sum", rate="mean"
)
print(by_friction, "\n")
print(by_speed, "\n")
for band in summary["bands"]["friction"]:
    print(f"summary.json, friction {band['lo']:g} N m: {band['ok']}/{band['runs']}, "
          f"95 % interval {band['wilson95'][0]:.2f}-{band['wilson95'][1]:.2f}")  # fmt: skip

# %%
fig, ax = plt.subplots(figsize=(6, 3.5))
for ok, group in table.groupby("ok"):
    ax.scatter(group["wheel_speed"], group["heading_error"], label="ok" if ok else "failed")
ax.axhline(0.1, color="k", lw=0.8, ls="--")
ax.set_xlabel("commanded wheel speed, rad/s")
ax.set_ylabel("mean heading error, rad")
ax.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 5. One run again, with its histories
#
# The table keeps measures, not histories. `--rerun I` rides run `I` again from its
# recorded seed and conditions and writes a full result folder (`data.csv`, `data.nc`,
# `events.json`, a figure) into `camp/rerun-I/`; `unicyclist animate` animates it.

# %%
worst = int(table.sort_values("heading_error").iloc[-1]["run_id"])
sh(f"unicyclist campaign spec.toml --out camp --rerun {worst}")
rerun = work / "camp" / f"rerun-{worst}"
print(sorted(p.name for p in rerun.iterdir()))
ride = pd.read_csv(rerun / "data.csv")
fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
ax[0].plot(ride["time"], ride["psi"], label="heading")
ax[0].plot(ride["time"], ride["heading_reference"], label="controller's heading reference")
ax[0].set_ylabel("rad")
ax[0].legend()
ax[1].plot(ride["time"], ride["Gamma_t"], label="turntable torque")
ax[1].plot(ride["time"], ride["F"], label="yaw friction at the contact")
ax[1].set_ylabel("N m")
ax[1].set_xlabel("time, s")
ax[1].legend()
fig.suptitle(f"Run {worst} again, with its histories")
fig.tight_layout()
plt.show()

# %% [markdown]
# From here: `benchmarks/campaign.py` measures campaign throughput, and the same spec
# runs unchanged on a remote Dask cluster with `--scheduler ADDRESS` (TLS is required
# off this machine unless `--insecure`).
