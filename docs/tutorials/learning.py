# %% [markdown]
# # Learning with the Gymnasium environment
#
# `unicyclist.gym` puts the validated full plant (stick-slip yaw friction, motor limits,
# optional sensor noise) behind the interface reinforcement-learning libraries expect.
# This tutorial:
#
# 1. makes `Unicyclist-Ride-v0` and checks it with Gymnasium's own environment checker;
# 2. rides the robust riding controller as a policy through the environment's API, and
#    zero torque beside it;
# 3. trains a learned baseline: a small neural network (scikit-learn's `MLPRegressor`)
#    that imitates the robust controller, first by plain behaviour cloning, then with
#    DAgger rounds;
# 4. compares the three over the same seeded episodes.
#
# Run it as a notebook, or as a plain script: `python docs/tutorials/learning.py`. It uses
# scikit-learn (a dependency of the package). By default it trains for a few rounds on a
# few episodes, well under a minute of training; `UNICYCLIST_TUTORIAL_FULL=1` trains for
# ten rounds and evaluates over 20 episodes, which is what
# `python benchmarks/gym_learned.py --episodes 20 --rounds 10 --train-episodes 4` does.

# %%
import math
import os
import re
import warnings

import gymnasium
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from gymnasium.utils.env_checker import check_env
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

import unicyclist.gym as ug

FULL = os.environ.get("UNICYCLIST_TUTORIAL_FULL") == "1"
TRAIN_EPISODES, ROUNDS, EVAL_EPISODES = (4, 10, 20) if FULL else (3, 3, 6)

# %% [markdown]
# ## 1. The environment
#
# Importing `unicyclist.gym` registers the ids. `Unicyclist-Ride-v0` rides the thesis
# robot by default: each episode draws a wheel-speed command, a heading step at 2 s, the
# yaw friction and a small initial tilt from the campaign envelope E1, all from the seed
# given to `reset`. The observation is what the sensors read plus the two commands; the
# action is the two motor torques within the motors' peak torques. An episode lasts
# 20 s (2000 steps of 0.01 s) unless the robot falls.

# %%
env = gymnasium.make("Unicyclist-Ride-v0")
print("observation:", ug.OBSERVATION_NAMES)
print("action box:", env.action_space)
limits = env.unwrapped.robot.limits
T = env.unwrapped.robot.sample_period

# %% [markdown]
# `check_env` exercises the API (spaces, seeding, determinism, the types `step`
# returns). It warns that the observation box is unbounded and that the action box is
# not `[-1, 1]`; both are deliberate (`gymnasium.wrappers.RescaleAction` gives a unit
# box for libraries that want one). It raises if anything is wrong.

# %%
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    check_env(env.unwrapped)
print(f"check_env passed, with {len(caught)} warnings:")
for w in caught:
    print(" -", re.sub(r"\x1b\[[0-9;]*m", "", str(w.message))[:110])  # without colour codes

# %% [markdown]
# ## 2. The expert as a policy
#
# `ControllerPolicy` drives the environment with one of the simulator's riding
# controllers from nothing but the observations. It keeps the controller's state (its
# integrators, observers and friction estimate) between calls, so it is a policy with
# memory; `reset(obs)` starts it for a new episode. Here is one episode by hand:

# %%
expert = ug.ControllerPolicy(env, "robust")
obs, info = env.reset(seed=0)
expert.reset(obs)
total, done, rolls = 0.0, False, []
while not done:
    obs, reward, terminated, truncated, info = env.step(expert(obs))
    total += reward
    rolls.append(obs[ug.OBSERVATION_NAMES.index("phi")])
    done = terminated or truncated
print(f"return {total:.0f} over {len(rolls)} steps; fell: {terminated}; success: {info['success']}")

# %% [markdown]
# The reward is at most 1 per step (1 for being alive, less penalties for tilt, for
# wheel-speed and heading errors and for effort), so a perfect 20 s episode returns just
# under 2000. `success` is the envelope's test: no fall, and small mean heading and
# wheel-speed errors over the last 3 s. `evaluate` runs seeded episodes; the expert and
# zero torque over the evaluation seeds (1000 onwards, apart from the training seeds):


# %%
def zero_torque(obs):
    return np.zeros(2)


results = {
    "expert (robust)": ug.evaluate(env, expert, episodes=EVAL_EPISODES, seed=1000),
    "zero torque": ug.evaluate(env, zero_torque, episodes=EVAL_EPISODES, seed=1000),
}
for name, ev in results.items():
    print(f"{name:16s} success {ev.success_rate:.2f}, mean return {ev.mean_return:7.1f}, "
          f"falls {ev.fall_rate:.2f}")  # fmt: skip

# %% [markdown]
# ## 3. A learned baseline: behaviour cloning, then DAgger
#
# The learner maps features of the observation to the two torques. The robust controller
# has integral action on wheel speed and heading, which no function of one observation
# can reproduce, so the learner carries the two integrals itself: its features are the
# wheel-speed command, the six rate and tilt readings, the wheel-speed and (wrapped,
# clipped) heading errors and their running sums, 11 numbers. It is not given its own
# last action: imitation learners fed their previous output learn to repeat it and
# drift (what the literature calls causal confusion), and this one did.

# %%
OMEGA_C, PSI_C = ug.OBSERVATION_NAMES.index("Omega_c"), ug.OBSERVATION_NAMES.index("psi_c")


class Features:
    """The learner's features, from the observations of one episode in order."""

    def __init__(self):
        self.sums = np.zeros(2)

    def reset(self):
        self.sums[:] = 0.0

    def __call__(self, obs):
        e_psi = float(np.clip(math.remainder(obs[6] - obs[PSI_C], 2 * math.pi), -0.5, 0.5))
        err = np.array([obs[0] - obs[OMEGA_C], e_psi])
        self.sums = np.clip(self.sums + T * err, -2.0, 2.0)
        return np.concatenate([obs[OMEGA_C : OMEGA_C + 1], obs[1:6], obs[7:8], err, self.sums])


class Learner:
    """A fitted network as a policy (a numpy forward pass: cheaper than ``predict``)."""

    def __init__(self, model):
        scaler, net = model[0], model[-1]
        self.mean, self.scale = scaler.mean_, scaler.scale_
        self.layers = list(zip(net.coefs_, net.intercepts_, strict=True))
        self.features = Features()

    def reset(self, obs):
        self.features.reset()

    def __call__(self, obs):
        h = (self.features(obs) - self.mean) / self.scale
        for k, (W, b) in enumerate(self.layers):
            h = h @ W + b
            h = np.maximum(h, 0.0) if k < len(self.layers) - 1 else h
        return np.clip(h * limits, -limits, limits)


def fit(X, Y, seed=0):
    """Standardised features, a 64-64 relu network, torques in units of the peak torques."""
    net = MLPRegressor(hidden_layer_sizes=(64, 64), max_iter=60, early_stopping=True,
                       random_state=seed)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = make_pipeline(StandardScaler(), net).fit(X, Y / limits)
    return Learner(model)


# %% [markdown]
# The data: features and the expert's torques along episodes. With `learner=None` the
# expert rides; otherwise the learner rides and the expert rides along in the shadow: it
# sees the same observations and keeps its own state, and its torques, never applied,
# label the states the learner visits. That is DAgger (Ross, Gordon and Bagnell, 2011):
# plain cloning trains only on states the expert visits, and a learner that strays a
# little finds itself where it has never been taught.


# %%
def collect(learner, seeds):
    X, Y = [], []
    for s in seeds:
        obs, _ = env.reset(seed=s)
        expert.reset(obs)
        features = Features()
        if learner is not None:
            learner.reset(obs)
        done = False
        while not done:
            label = expert(obs)
            X.append(features(obs))
            Y.append(label)
            obs, _, terminated, truncated, _ = env.step(label if learner is None else learner(obs))
            done = terminated or truncated
    return np.array(X), np.array(Y)


X, Y = collect(None, range(TRAIN_EPISODES))
learner = fit(X, Y)
cloned = ug.evaluate(env, learner, episodes=EVAL_EPISODES, seed=1000, name="cloned")
print(f"behaviour cloning on {len(X)} samples: success {cloned.success_rate:.2f}, "
      f"mean return {cloned.mean_return:.1f}, falls {cloned.fall_rate:.2f}")  # fmt: skip

# %% [markdown]
# Now the DAgger rounds: each rides the current learner on new seeds, adds the labelled
# states to the data set and refits from the same initial weights. The policy kept is
# the round's best on three validation episodes (seeds 500 onwards), as DAgger
# prescribes, not simply the last.

# %%
history, best = [], (-np.inf, learner)
for k in range(1, ROUNDS + 1):
    seeds = range(k * TRAIN_EPISODES, (k + 1) * TRAIN_EPISODES)
    Xk, Yk = collect(learner, seeds)
    X, Y = np.vstack([X, Xk]), np.vstack([Y, Yk])
    learner = fit(X, Y)
    val = ug.evaluate(env, learner, episodes=3, seed=500)
    history.append({"round": k, "samples": len(X), "visited": len(Xk),
                    "validation return": val.mean_return})  # fmt: skip
    if val.mean_return > best[0]:
        best = (val.mean_return, learner)
print(pd.DataFrame(history).to_string(index=False))

# %% [markdown]
# `visited` is how many steps the learner lasted over the round's episodes: it grows as
# the learner learns to stay up.
#
# ## 4. The comparison
#
# The same evaluation seeds for every policy:

# %%
results["behaviour cloning"] = cloned
results[f"DAgger, {ROUNDS} rounds"] = ug.evaluate(env, best[1], episodes=EVAL_EPISODES, seed=1000)
rows = [
    {"policy": name, "success": ev.success_rate, "mean return": round(ev.mean_return, 1),
     "falls": ev.fall_rate}
    for name, ev in results.items()
]  # fmt: skip
print(pd.DataFrame(rows).to_string(index=False))


# %%
def roll_trace(policy, seed):
    obs, _ = env.reset(seed=seed)
    policy.reset(obs)
    phi, done = [], False
    while not done:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        phi.append(obs[ug.OBSERVATION_NAMES.index("phi")])
        done = terminated or truncated
    return T * np.arange(1, len(phi) + 1), np.degrees(phi)


fig, ax = plt.subplots(figsize=(7, 3.5))
for name, policy in (("expert", expert), ("learner", best[1])):
    ax.plot(*roll_trace(policy, 1000), label=name)
ax.set_xlabel("time, s")
ax.set_ylabel("roll reading, deg")
ax.set_title("One evaluation episode (seed 1000)")
ax.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# The imitation learner is a baseline, not a rival: it learns from a few minutes of
# simulated riding and falls where the expert does not, because the expert's friction
# compensation, yaw observer and heading hops depend on a history the learner's few
# features do not hold. The environment is the place to try better: a recurrent policy,
# more data, or reinforcement learning from the reward (any library that speaks
# Gymnasium; `gymnasium.make_vec("Unicyclist-Ride-v0", num_envs=..., vectorization_mode=
# "vector_entry_point")` steps many robots in one compiled call).
