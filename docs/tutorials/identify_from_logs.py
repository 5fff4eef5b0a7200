# %% [markdown]
# # Identifying a robot from its logs
#
# A controller is only as good as the model it was designed on. This tutorial records a
# log the way a real robot would (the simulator plays the robot: full nonlinear plant,
# stick-slip yaw friction, the sensor noise of thesis chapter 2), then fits a robot to it
# from a deliberately wrong starting guess with `unicyclist identify`, and reads what the
# log could and could not determine.
#
# It takes about two minutes; `UNICYCLIST_TUTORIAL_FULL=1` records 60 s instead of 30 s.

# %%
import os
import shlex
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from unicyclist.params import FIELD_NAMES, dumps, preset

FULL = os.environ.get("UNICYCLIST_TUTORIAL_FULL") == "1"
work = Path(tempfile.mkdtemp(prefix="unicyclist-tutorial-"))


def sh(command: str, ok: tuple[int, ...] = (0,)) -> str:
    """Run a unicyclist command (as ``python -m unicyclist``) in the work folder."""
    argv = shlex.split(command)
    assert argv[0] == "unicyclist"
    done = subprocess.run(
        [sys.executable, "-m", "unicyclist", *argv[1:]], cwd=work, capture_output=True, text=True
    )
    print(f"$ {command}\n{done.stdout[-3000:]}{done.stderr[-3000:]}")
    assert done.returncode in ok, f"exit status {done.returncode}"
    return done.stdout


# %% [markdown]
# ## 1. A ride designed to be informative
#
# The `excite` scenario rides multisine torques on both motors at two wheel speeds in
# turn, with heading turns and holds so that the yaw friction both sticks and slips. Its
# `data.csv` holds the columns a robot's logger would write: `time`, the applied torques
# `Gamma_w`, `Gamma_t` and the measurements `*_meas` (beside the true states, which the
# fit does not read).

# %%
duration = 60 if FULL else 30
sh(f"unicyclist simulate excite --sensors thesis --seed 1 --duration {duration} --out excite")
log = pd.read_csv(work / "excite" / "data.csv")
print([c for c in log.columns if c.endswith("_meas") or c.startswith("Gamma")])

# %%
fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
ax[0].plot(log["time"], log["Gamma_w"], label="Gamma_w")
ax[0].plot(log["time"], log["Gamma_t"], label="Gamma_t")
ax[0].set_ylabel("motor torque, N m")
ax[0].legend()
ax[1].plot(log["time"], log["psi_dot_meas"], lw=0.6)
ax[1].set_ylabel("measured yaw rate, rad/s")
ax[1].set_xlabel("time, s")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 2. A wrong guess, and the fit
#
# The guess has the turntable 20 % too heavy, its spin inertia 20 % too small, its mast
# 10 % too short and the viscous yaw friction 50 % too large. `identify` fits the model
# through an extended Kalman filter on the full nonlinear equations (a prediction-error
# method) and writes an ordinary parameter file with a `[friction]` table.

# %%
truth = preset("thesis")
guess = truth.replace(m_t=truth.m_t * 1.2, I3_T=truth.I3_T * 0.8, l_t=truth.l_t * 0.9,
                      f_psi=truth.f_psi * 1.5)  # fmt: skip
(work / "guess.toml").write_text(dumps(guess), encoding="utf-8")
sh("unicyclist identify excite/data.csv --params guess.toml --out fitted.toml --report id")

# %% [markdown]
# ## 3. What the log determines
#
# A turntable unicycle's sensors see combinations of masses, lengths and inertias, not
# each of them (the linear model of thesis A.14 depends on a few lumped coefficients). The
# fitted file says, parameter by parameter, whether the log determined it (with its
# standard error and 95 % interval) or not; an undetermined parameter moves only along
# the combinations the log does determine.

# %%
text = (work / "fitted.toml").read_text()
fitted = tomllib.loads(text)["parameters"]
rows = []
for line in text.splitlines():
    name = line.split("=")[0].strip()
    if name in FIELD_NAMES:
        status = line.split(";", 1)[1].strip() if ";" in line else ""
        rows.append({
            "parameter": name,
            "truth": getattr(truth, name),
            "guess": getattr(guess, name),
            "fitted": fitted[name],
            "status": status.split(" (")[0].split(",")[0],
        })  # fmt: skip
table = pd.DataFrame(rows).set_index("parameter")
print(table.to_string(float_format=lambda v: f"{v:.4g}"))

# %% [markdown]
# The report folder `id/` holds the residuals, the prediction on the held-out part of the
# log, the identifiability analysis (singular values of the Jacobian) and the designs
# before and after. A parameter the log cannot determine — the wheel's spin inertia is the
# usual one — can be measured on the bench and given to the fit with
# `--measured I2_W=VALUE:REL`.
