# %% [markdown]
# # Your robot, from parameters to firmware
#
# This tutorial takes a robot that is not the thesis's — the small `hobby` preset, a
# desk-sized unicycle of 2.5 kg — through the whole path a builder follows:
#
# 1. write its parameters to a file and look at its open-loop dynamics;
# 2. design the robust riding controller for it (`unicyclist design --auto`);
# 3. ride it on the full nonlinear plant with stick-slip yaw friction and sensor noise;
# 4. export the controller as C99 firmware and ride the compiled C in the simulator.
#
# Every step is one command or a few lines of Python. Run it as a notebook, or as a plain
# script: `python docs/tutorials/own_robot.py`. It takes about a minute; set
# `UNICYCLIST_TUTORIAL_FULL=1` for a longer ride.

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
import pandas as pd

from unicyclist import analysis, linear
from unicyclist.params import dumps, preset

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
    print(f"$ {command}\n{done.stdout}{done.stderr}")
    assert done.returncode == 0, f"exit status {done.returncode}"
    return done.stdout


# %% [markdown]
# ## 1. The robot
#
# A robot is a set of 19 physical parameters (masses, lengths, inertias, gear ratios,
# viscous yaw friction, gravity). A parameter file is TOML; every key is checked when it
# is read (an unknown key, a wrong type or a non-physical value is refused in one line).

# %%
robot = preset("hobby")
(work / "robot.toml").write_text(dumps(robot), encoding="utf-8")
print((work / "robot.toml").read_text()[:400], "...")

# %% [markdown]
# Pitch is an inverted pendulum: its linear model (thesis section 3.2) has one unstable
# real pole. Roll couples to yaw only through the wheel's spin, so the lateral model's
# roll poles depend on the wheel speed (section 4.4): fast enough, the spinning wheel
# steadies roll by itself.

# %%
lon = linear.longitudinal(robot)
print("pitch poles:", np.round(analysis.eigenstructure(lon).values, 2))
for W in (5.0, 50.0, 150.0):
    poles = analysis.eigenstructure(linear.lateral(robot, W)).values
    print(f"lateral poles at {W:5.0f} rad/s:", np.round(poles, 2))

# %% [markdown]
# ## 2. The riding controller, designed for this robot
#
# `design --auto` designs discrete LQ state feedback with integral action on heading and
# wheel speed from the robot's own dynamics and motor limits, schedules the lateral gains
# over the wheel speed, and prints the margins of the loop as it will run (sampled, with
# the motor lags). A robot it cannot ride is refused with exit status 1 and the reason.

# %%
out = sh("unicyclist design --auto --params robot.toml --out design.toml")

# %% [markdown]
# ## 3. A ride on the full plant
#
# The `ride` scenario rides the design on the full nonlinear model with stick-slip yaw
# friction unknown to the controller, the sensor noise of thesis chapter 2 and the motors'
# lags and limits. The result folder holds the histories (`data.csv`, `data.nc`), the
# events and a figure; `unicyclist animate` turns it into a 3-D animation.

# %%
duration = 20.0 if FULL else 6.0
sh(
    "unicyclist simulate ride --design design.toml --sensors thesis --friction 0.005 "
    f"--seed 1 --duration {duration:g} --out ride"
)
run = pd.read_csv(work / "ride" / "data.csv")
events = json.loads((work / "ride" / "events.json").read_text())
print("completed:", events["completed"], "| stopped by:", events["stopped_by"])

# %%
fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
ax[0].plot(run["time"], np.degrees(run["phi"]), label="roll")
ax[0].plot(run["time"], np.degrees(run["theta"]), label="pitch")
ax[0].set_ylabel("deg")
ax[0].legend()
ax[1].plot(run["time"], run["Omega"])
ax[1].set_ylabel("wheel speed, rad/s")
ax[2].plot(run["time"], run["psi"])
ax[2].set_ylabel("heading, rad")
ax[2].set_xlabel("time, s")
fig.suptitle("The hobby robot riding its own design (full plant, noise, friction)")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 4. Firmware
#
# `export firmware` translates the compiled controller step into dependency-free C99,
# wraps it in the firmware step (sensor checks, torque limits, a status word), compiles
# it with the system compiler and checks it against the Python step on test vectors.
# The compiled C can then ride in the simulator in place of the Python controller.

# %%
sh("unicyclist export firmware --design design.toml --out firmware")
manifest = json.loads((work / "firmware" / "manifest.json").read_text())
print(sorted(p.name for p in (work / "firmware").iterdir()))
print({k: manifest[k] for k in list(manifest)[:6]})

# %%
sh(
    "unicyclist simulate ride --design design.toml --controller c:firmware "
    f"--sensors thesis --friction 0.005 --seed 1 --duration {duration:g} --out ride-c"
)
c_run = pd.read_csv(work / "ride-c" / "data.csv")
print(
    "largest heading difference, C against Python:",
    float(np.max(np.abs(c_run["psi"] - run["psi"]))),
    "rad",
)

# %% [markdown]
# The C firmware, in double precision, rides the same ride as the Python controller to
# rounding. From here, `docs/firmware.md` takes the firmware onto a board.
