"""The runs of a campaign: a chunk of runs on a worker, one run again with histories.

:func:`run_chunk` is a Dask task of plain data (the task config and a run-id range): the
worker rebuilds the spec (:meth:`~unicyclist.studies.campaign.spec.CampaignSpec.from_config`)
and the simulation at nominal conditions (cached per worker process), translates each
run id with :meth:`~unicyclist.studies.campaign.spec.CampaignSpec.run` and runs the
compiled batch kernel over the chunk. :func:`rerun` translates one run id the same way
and simulates it alone, keeping its histories.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from unicyclist.studies.campaign.spec import SUPERVISED, CampaignError, CampaignSpec, Run, Success

__all__ = ["OUTCOMES", "ROW_FIELDS", "outcome_of", "rerun", "ride", "run_chunk", "sim_fields"]

OUTCOMES = ("ok", "fall_roll", "fall_pitch", "nonfinite", "tracking", "drift", "invalid")
"""Outcome of a run: rode and tracked (held in place); fell in roll or pitch (|angle| past
the loop's limit); non-finite state; stayed up but missed a tracking tolerance (a ride);
stayed up but the contact point strayed past ``success.drift`` (a hold); ``invalid``: the
drawn robot parameters describe no physical robot, or the drawn conditions no ride (an
initial tilt past 90 degrees), so the run is not ridden."""

ROW_FIELDS: tuple[str, ...] = (
    "outcome",
    "t_fall",  # s, NaN when it did not fall
    "max_abs_roll",  # rad
    "max_abs_pitch",  # rad
    "heading_error",  # rad, mean |psi_c - psi| over the last settle_time (a run that fell:
    #                   over the part of that window it reached; NaN if it fell before)
    "speed_error",  # rad/s, mean |Omega_c - Omega|, likewise
    "final_wheel_speed",  # rad/s
    "max_torque_wheel",  # N m, largest |Gamma_w command|
    "max_torque_turntable",  # N m, largest |Gamma_t command|
    "saturated_fraction",  # of samples with a command at its limit
    "stuck_fraction",  # of samples with the yaw friction stuck
    "stick_slip_events",  # friction mode changes
    "max_drift",  # m, a hold's largest distance of the contact point from its start
    #               (NaN for a ride)
)
"""Columns of the dataset after ``run_id``, ``seed`` and the varied quantities."""


def unridden_rows(n: int) -> dict[str, Any]:
    """The :data:`ROW_FIELDS` columns of ``n`` runs not ridden (yet): ``invalid`` and NaN
    (the start of a chunk of holds or missions, each run filling its row)."""
    return {"outcome": ["invalid"] * n, **{k: np.full(n, np.nan) for k in ROW_FIELDS[1:]}}


STATUS = {0: "ok", 10: "fall_pitch", 11: "fall_roll", 12: "nonfinite"}
"""Outcome of the engine's end status codes (``status`` of its summary)."""


def _base_rider(controller: str) -> str:
    """The riding controller a ride is built with: compiled firmware (``c:DIR``) replaces
    a fixed-gain LQG's place in the loop, reading the same references."""
    return "fixed" if controller.startswith("c:") else controller


def ride(
    spec: CampaignSpec, robot: Any, conditions: Any, *, friction: Any = None, seed: int = 0
) -> Any:
    """The simulation of one ride of the campaign (firmware in the loop for ``c:DIR``)."""
    from unicyclist.sim.scenarios.ride import build_ride

    sim = build_ride(
        robot,
        spec.design,
        conditions,
        controller=_base_rider(spec.controller),
        plant=spec.plant,
        duration=spec.duration,
        friction=friction,
        sensors=spec.sensors,
        actuators=spec.actuators,
        settings=spec.settings(),
        seed=seed,
        speeds=spec.speeds(),
        design_params=spec.params,
    )
    if not spec.controller.startswith("c:"):
        return sim
    from unicyclist.export.compiled import with_c_controller

    return with_c_controller(sim, spec.controller)


# ------------------------------------------------------------------ worker side

_WORKER_SIMS: dict[str, Any] = {}


def _worker_spec(config: dict[str, Any]) -> tuple[CampaignSpec, Any]:
    """The spec and its simulation at nominal conditions, built once per worker process."""
    key = config["key"]
    cached = _WORKER_SIMS.get(key)
    if cached is None:
        from unicyclist.sim.scenarios.ride import RideConditions

        spec = CampaignSpec.from_config(config)
        W = spec.design.lateral.wheel_speed
        sim = ride(spec, spec.params, RideConditions(wheel_speed=W))
        _WORKER_SIMS.clear()
        cached = _WORKER_SIMS[key] = (spec, sim)
    return cached


def sim_fields() -> tuple[str, ...]:
    from unicyclist.sim.engine import SUMMARY_FIELDS

    return SUMMARY_FIELDS


def run_chunk(config: dict[str, Any], lo: int, hi: int, threads: int = 1) -> dict[str, Any]:
    """Run campaign runs ``lo`` to ``hi - 1`` (a Dask task: plain data in and out).

    Parameters
    ----------
    config
        :meth:`CampaignSpec.task_config`.
    lo, hi
        Run-id range.
    threads
        numba threads of the batch kernel (1 in a Dask worker: the workers are the
        parallelism).

    Returns
    -------
    dict
        Column name to list or array, one entry per run, in run-id order.
    """
    import numba

    from unicyclist.sim import batch
    from unicyclist.sim.scenarios.ride import ride_initial_state, ride_references

    numba.set_num_threads(min(threads, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1))))
    if config["scenario"] != "ride":
        from unicyclist.studies.campaign.holds import hold_rows
        from unicyclist.studies.campaign.missions import mission_rows

        spec = CampaignSpec.from_config(config)
        runs = [spec.run(i) for i in range(lo, hi)]
        rows = mission_rows if spec.scenario in SUPERVISED else hold_rows
        return {**_identity_columns(spec, runs, lo, hi), **rows(spec, runs)}
    spec, sim = _worker_spec(config)
    runs = [spec.run(i) for i in range(lo, hi)]
    cols: dict[str, Any] = _identity_columns(spec, runs, lo, hi)
    valid = np.array([r.valid for r in runs], dtype=bool)
    out = np.full((len(runs), len(sim_fields())), np.nan)
    idx = np.flatnonzero(valid)
    if idx.size:
        T = sim.settings.sample_period
        ok = [runs[i] for i in idx]
        X0 = np.array([ride_initial_state(sim.plant, r.conditions) for r in ok])
        R = np.array(
            [
                ride_references(sim.controller.reference_names, r.conditions, sim.n_steps, T)
                for r in ok
            ]
        )
        b = batch.run_batch(
            sim,
            kinematic=np.array([r.kinematic for r in ok]),
            stiction=np.array([r.stiction for r in ok]),
            seeds=cols["seed"][idx],
            params=[r.robot for r in ok if r.robot is not None] if spec.varies_robot else None,
            initial=X0,
            references=R,
            progress=False,
        )
        out[idx] = b.summary
    cols.update(_rows(out, runs, spec.success, sim))
    return cols


def _identity_columns(spec: CampaignSpec, runs: list[Run], lo: int, hi: int) -> dict[str, Any]:
    """``run_id``, ``seed`` and the drawn values of the runs ``lo..hi-1``."""
    cols: dict[str, Any] = {
        "run_id": np.arange(lo, hi, dtype=np.int64),
        "seed": np.array([r.seed for r in runs], dtype=np.int64),
    }
    for k in spec.varied:
        cols[k] = np.array([r.values[k] for r in runs], dtype=float)
    return cols


def _outcomes(status: Any, missed: Any, runs: list[Run]) -> list[str]:
    outcome = []
    for i, r in enumerate(runs):
        if not r.valid:
            outcome.append("invalid")
        elif status[i] != 0:
            outcome.append(STATUS.get(int(status[i]), "nonfinite"))
        else:
            outcome.append("tracking" if missed[i] else "ok")
    return outcome


def _rows(out: Any, runs: list[Run], success: Success, sim: Any) -> dict[str, Any]:
    f = {name: out[:, i] for i, name in enumerate(sim_fields())}
    status = np.nan_to_num(f["status"], nan=-1).astype(int)
    he = f["settled_heading_error"]
    se = f["settled_speed_error"]
    final = np.array([r.conditions.final_speed if r.conditions else np.nan for r in runs])
    missed = ~(he <= success.heading_error) | ~(se <= success.speed_tolerance(final))
    fell = status > 0
    names = sim.plant.input_names

    def cmd(name: str) -> Any:
        j = names.index(name) if name in names else -1
        return f[f"max_abs_command_{j}"] if j in (0, 1) else np.full(status.size, np.nan)

    return {
        "outcome": _outcomes(status, missed, runs),
        "t_fall": np.where(fell, f["t_end"], np.nan),
        "max_abs_roll": f["max_abs_roll"],
        "max_abs_pitch": f["max_abs_pitch"],
        "heading_error": he,
        "speed_error": se,
        "final_wheel_speed": f["final_wheel_speed"],
        "max_torque_wheel": cmd("Gamma_w"),
        "max_torque_turntable": cmd("Gamma_t"),
        "saturated_fraction": f["saturated_fraction"],
        "stuck_fraction": f["stuck_fraction"],
        "stick_slip_events": f["stick_slip_events"],
        "max_drift": np.full(status.size, np.nan),
    }


# ------------------------------------------------------------------ one run again


def rerun(spec: CampaignSpec, run_id: int) -> Any:
    """Run one campaign run again with full histories.

    Returns
    -------
    SimulationResult
        With the run's conditions, robot, friction and noise seed
        (:meth:`CampaignSpec.run`); its summary is the one the campaign recorded.

    Raises
    ------
    CampaignError
        For a run id outside the campaign, or a run whose drawn robot is not physical.
    """
    from unicyclist.sim.loop import simulate

    if (
        isinstance(run_id, bool)
        or not isinstance(run_id, int | np.integer)
        or not (0 <= run_id < spec.runs)
    ):
        raise CampaignError(f"--rerun {run_id!r}: expected a run id in 0..{spec.runs - 1}")
    r = spec.run(int(run_id))
    if not r.valid:
        raise CampaignError(f"run {run_id} is not ridden: {r.problem}")
    if spec.scenario in SUPERVISED:
        from unicyclist.studies.campaign.missions import mission_result

        return mission_result(spec, r)
    if spec.scenario != "ride":
        from unicyclist.studies.campaign.holds import hold_result

        return hold_result(spec, r)
    sim = ride(spec, r.robot, r.conditions, friction=r.friction(), seed=r.seed)
    sim.metadata["campaign_run"] = {"run_id": r.run_id, "values": r.values, "campaign": spec.key}
    return simulate(sim)


def outcome_of(summary: dict[str, float], success: Success, final_speed: float) -> str:
    """The outcome of one run from its summary metrics (as the campaign classifies it)."""
    status = int(summary["status"])
    if status != 0:
        return STATUS.get(status, "nonfinite")
    he, se = summary["settled_heading_error"], summary["settled_speed_error"]
    if he <= success.heading_error and se <= float(success.speed_tolerance(final_speed)):
        return "ok"
    return "tracking"
