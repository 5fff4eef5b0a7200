# %% [markdown]
# # Holding still: station keeping at rest
#
# Riding is the easy case for this robot: a spinning wheel steadies roll by itself. This
# tutorial is about the hard one, standing in one place with the wheel at rest:
#
# 1. why no linear controller can hold roll at zero wheel speed (the lateral model's
#    poles at rest and while riding);
# 2. the nonlinear MPC station keeper (an EKF plus a model-predictive controller on the
#    exact model) from the Python API, on the full plant with noise, motor lags, limits
#    and stick-slip yaw friction: its drift, its solve times, the contact point's path;
# 3. the same run from the command line, and the `outcome.json` it writes.
#
# Run it as a notebook, or as a plain script: `python docs/tutorials/station_keeping.py`.
# By default the hold lasts a few seconds (the MPC solves a nonlinear program every
# sample in Python, so a second of hold costs several seconds of computing); set
# `UNICYCLIST_TUTORIAL_FULL=1` for the 60 s hold of the scenario's definition.

# %%
import json
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from unicyclist import analysis, linear
from unicyclist.controllers.nmpc import MPCSettings
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import preset
from unicyclist.sim.scenarios.station import compile_choice, station_keeping, station_setup

FULL = os.environ.get("UNICYCLIST_TUTORIAL_FULL") == "1"
HOLD = 60.0 if FULL else 3.0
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
    print(f"$ {command}\n{done.stdout}{done.stderr}")
    assert done.returncode == 0, f"exit status {done.returncode}"
    return done.stdout


# %% [markdown]
# ## 1. Why a linear controller cannot hold roll at rest
#
# Linearised about upright riding at wheel speed W, the lateral model (roll, yaw and
# turntable; thesis A.14) couples roll to yaw only through terms proportional to W: the
# gyroscopic moment of the spinning wheel and the yaw the rolling contact imposes. At
# W = 0 those terms vanish, the turntable can only turn the robot about its vertical
# axis, and roll is an inverted pendulum that no input of the linear model reaches.
# The poles show it: at rest there is an unstable real pole that stays put whatever the
# feedback (it is uncontrollable); at a riding speed the roll and yaw modes are coupled
# and the pair can be placed.

# %%
robot = preset("thesis")
for W in (0.0, 10.0):
    lat = linear.lateral(robot, W)
    A, B = np.asarray(lat.A), np.asarray(lat.B)
    poles = analysis.eigenstructure(lat).values
    unstable = float(np.max(poles.real))
    # Hautus test: the unstable pole is controllable iff [A - p I, B] has full row rank
    pbh = np.linalg.matrix_rank(np.hstack([A - unstable * np.eye(len(A)), B]), tol=1e-9)
    print(f"lateral poles at W = {W:4.0f} rad/s:", np.round(poles, 3))
    print(f"  the unstable pole {unstable:.3f} is "
          f"{'controllable' if pbh == len(A) else 'uncontrollable'} (Hautus rank {pbh} of {len(A)})")  # fmt: skip

# %% [markdown]
# A controller that holds the robot at rest must therefore use what the linear model
# leaves out. The station keeper plans over the exact nonlinear model: it rolls the
# wheel a little back and forth and turns the turntable so that the nonlinear couplings
# (turning while moving, the turntable's reaction on a tilted body) produce the roll
# moment it needs, and it keeps the contact point near where it started.
#
# ## 2. The station keeper from Python
#
# `station_setup` gathers the plant-side conditions (chapter 2 sensor noise, the motor
# lags of 2.2.1, the thesis robot's torque limits, 2 N m of kinematic yaw friction with
# stiction 1.5 times that); `station_keeping` starts from rest with a seeded pitch and
# roll error of up to a degree each and holds the robot for `duration` seconds. The run
# succeeds if the robot does not fall and the contact point stays within `radius`
# (0.5 m) of its start.
#
# The MPC's model can be compiled to C with the system compiler (about a minute, once per
# robot, then cached). The command line does so for runs of 30 s or more, and so does
# this tutorial through `compile_choice`: the short default hold uses a cached library
# if there is one, else the interpreted CasADi model, whose solves are much slower.

# %%
setup = station_setup(robot)
mpc = MPCSettings(compiled=compile_choice(HOLD))
out = station_keeping(setup, seed=0, duration=HOLD, mpc=mpc)
print(json.dumps(out.to_dict(), indent=1))

# %% [markdown]
# `max_drift` is the largest distance of the contact point from where it started;
# `max_position_error` how far the EKF's dead-reckoned contact point strayed from the
# true one; `solve_ms_median` and `solve_ms_p95` the time each sample's MPC iteration
# took (the first, cold, solve excluded; the MPC replans every few samples and the
# filter runs every sample). They are wall-clock times on this machine and depend on
# its load and on whether the model was compiled.
#
# The run's histories are in `out.run`: the plant states at each sample in the full
# model's order (`NONLINEAR_STATES`), the commanded and applied torques, and what the
# sensors read.

# %%
run = out.run
i = {n: k for k, n in enumerate(NONLINEAR_STATES)}
x, y = run.states[:, i["x"]], run.states[:, i["y"]]
fig, ax = plt.subplots(1, 3, figsize=(11, 3.4))
ax[0].plot(1e3 * (x - x[0]), 1e3 * (y - y[0]))
ax[0].plot(0, 0, "k+")
ax[0].set_xlabel("x, mm")
ax[0].set_ylabel("y, mm")
ax[0].set_title("contact point")
ax[0].axis("equal")
ax[1].plot(run.time, np.degrees(run.states[:, i["phi"]]), label="roll")
ax[1].plot(run.time, np.degrees(run.states[:, i["theta"]]), label="pitch")
ax[1].set_xlabel("time, s")
ax[1].set_ylabel("deg")
ax[1].legend()
ax[2].plot(run.time, run.commands[:, 0], label="wheel")
ax[2].plot(run.time, run.commands[:, 1], label="turntable")
ax[2].set_xlabel("time, s")
ax[2].set_ylabel("motor torque, N m")
ax[2].legend()
fig.suptitle(f"Station keeping, {HOLD:g} s, full plant with noise and friction")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 3. The same from the command line
#
# `unicyclist simulate station-keeping` runs the same scenario and writes the usual
# result folder (`data.csv`, `data.nc`, `events.json`, a figure) plus `outcome.json`
# with the measures above. `--seed` fixes the initial error and the noise; without it a
# seed is drawn and recorded so the run can be repeated. `unicyclist animate hold` turns
# the folder into a 3-D animation.

# %%
sh(f"unicyclist simulate station-keeping --seed 0 --duration {HOLD:g} --out hold")
print(sorted(p.name for p in (work / "hold").iterdir()))
outcome = json.loads((work / "hold" / "outcome.json").read_text())
print(json.dumps(outcome, indent=1))

# %% [markdown]
# The command and the Python call run the same scenario with the same seed, so their
# drift agrees (the solve times differ from run to run: they are wall-clock times).
# `benchmarks/station_nmpc.py` repeats the hold over many seeds and reports the success count
# with its Wilson interval.
