"""The runs of a ``mission`` or ``stop-and-hold`` campaign, on the full plant.

Each run rides the drawn robot (its parameters, yaw friction, initial roll and pitch, the
spec's sensors, motor lags and limits and computation delay) through the mission of
:mod:`unicyclist.sim.scenarios.mission` (hold ``duration`` seconds, three legs of 10 s at
the drawn ``wheel_speed`` with the heading changing by the drawn ``heading_step`` and
back, stop, hold again) with the mission supervisor made for the **nominal** robot (the
spec's ``params``): its robust riding design and the station policy that ships for it or
``policy:FILE``. Each run runs whole in the compiled engine. A ``stop-and-hold`` run is the
end of a mission with the same supervisor: it starts rolling at the drawn wheel speed,
rides one leg, stops and holds ``duration`` seconds.

Outcomes: ``ok``; ``fall_roll``, ``fall_pitch``, ``nonfinite``; ``tracking`` when the
heading at the end of a leg after a change missed its command by more than
``success.heading_error`` or the robot did not come to rest and hold in time; ``drift``
when a hold's contact point strayed past ``success.drift``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from unicyclist.studies.campaign.spec import CampaignSpec, Run

__all__ = ["mission_plan", "mission_result", "mission_rows", "run_length", "supervisor"]

LEG = 10.0
"""Seconds of each of a campaign mission's three legs."""

_SUPERVISORS: dict[str, Any] = {}


def supervisor(spec: CampaignSpec) -> Any:
    """The mission supervisor of the spec's nominal robot, built once per process (per
    campaign: its key covers the robot, the design and the policy file's bytes)."""
    from pathlib import Path

    from unicyclist.controllers.policy import policy_for
    from unicyclist.sim.scenarios.mission import mission_supervisor

    T = float(spec.design.sample_period)
    key = spec.key
    if key not in _SUPERVISORS:
        c = spec.controller
        policy = policy_for(spec.params, Path(c[7:]) if ":" in c else None)
        design = spec.design.robust
        if design is not None and design.params != spec.params:
            design = None
        _SUPERVISORS.clear()
        _SUPERVISORS[key] = mission_supervisor(
            spec.params, design=design, policy=policy, sample_period=T
        )
    return _SUPERVISORS[key]


def mission_plan(spec: CampaignSpec, run: Run) -> Any:
    """The :class:`~unicyclist.sim.scenarios.mission.MissionPlan` of one valid run."""
    from unicyclist.sim.scenarios.mission import MissionPlan

    assert run.conditions is not None
    return MissionPlan(
        wheel_speed=run.conditions.wheel_speed,
        heading_step=run.conditions.heading_step,
        hold=spec.duration,
        leg=LEG,
        heading_tolerance=spec.success.heading_error,
        hold_radius=spec.success.drift,
        rolling=spec.scenario == "stop-and-hold",
    )


def run_length(spec: CampaignSpec) -> float:
    """The longest mission of the campaign (its fastest commanded speed), s."""
    from unicyclist.sim.scenarios.mission import MissionPlan

    lo, hi = spec.speeds()
    W = max(abs(lo), abs(hi)) or 1.0
    sup = supervisor(spec)
    rolling = spec.scenario == "stop-and-hold"
    plan = MissionPlan(wheel_speed=W, hold=spec.duration, leg=LEG, rolling=rolling)
    return float(plan.duration(sup))


def _ride(spec: CampaignSpec, run: Run) -> tuple[Any, Any]:
    """One mission: its result (full histories) and its judged outcome."""
    from dataclasses import replace

    from unicyclist.sim import plants
    from unicyclist.sim.loop import prepare, simulate
    from unicyclist.sim.scenarios.mission import judge_mission, mission_references

    assert run.robot is not None and run.conditions is not None
    sup = supervisor(spec)
    plan = mission_plan(spec, run)
    x0 = {
        "phi": math.radians(run.conditions.roll0_deg),
        "theta": math.radians(run.conditions.pitch0_deg),
    }
    limits = {
        "Gamma_w": float(spec.actuators.limits.get("Gamma_w", sup.riding.design.motors.wheel_peak)),
        "Gamma_t": float(
            spec.actuators.limits.get("Gamma_t", sup.riding.design.motors.turntable_peak)
        ),
    }
    sim = prepare(
        plants.make_plant("full", run.robot, plan.wheel_speed if plan.rolling else 0.0),
        sup,
        plan.duration(sup),
        initial=x0,
        references=mission_references(plan),
        friction=run.friction(),
        sensors=spec.sensors,
        actuators=replace(spec.actuators, limits=limits),
        settings=spec.settings(),
        seed=run.seed,
        metadata={"mission": plan.to_dict(), "supervisor": sup.to_dict()},
    )
    res = simulate(sim)
    return res, judge_mission(res, plan)


def outcome(res: Any, judged: Any) -> str:
    """A mission's outcome as the campaign classifies it (:data:`~unicyclist.studies.
    campaign.runs.OUTCOMES`)."""
    from unicyclist.studies.campaign.runs import STATUS

    if judged.fell:
        return STATUS.get(int(res.summary["status"]), "nonfinite")
    if judged.success:
        return "ok"
    return "drift" if "drifted" in judged.reason else "tracking"


def mission_rows(spec: CampaignSpec, runs: list[Run]) -> dict[str, Any]:
    """The dataset columns (:data:`~unicyclist.studies.campaign.runs.ROW_FIELDS`) of
    ``runs``, each ridden in turn; an invalid run gets ``invalid`` and NaN.

    ``heading_error`` is the largest heading error at the end of a leg after a change,
    ``speed_error`` the largest |Omega_c - Omega| over the last second of the last leg,
    ``max_drift`` the largest drift of any hold."""
    from unicyclist.studies.campaign.runs import unridden_rows

    cols = unridden_rows(len(runs))
    for i, r in enumerate(runs):
        if not r.valid:
            continue
        res, o = _ride(spec, r)
        s = res.summary
        d = o.to_dict()
        cols["outcome"][i] = outcome(res, o)
        cols["t_fall"][i] = o.t_end if o.fell else math.nan
        cols["max_abs_roll"][i] = float(np.nanmax(np.abs(res.state("phi"))))
        cols["max_abs_pitch"][i] = float(np.nanmax(np.abs(res.state("theta"))))
        cols["heading_error"][i] = _num(d["max_heading_error"])
        cols["speed_error"][i] = _leg_speed_error(res, mission_plan(spec, r))
        cols["final_wheel_speed"][i] = float(res.state("Omega")[-1])
        cols["max_torque_wheel"][i] = float(np.abs(res.torque("Gamma_w", commanded=True)).max())
        cols["max_torque_turntable"][i] = float(np.abs(res.torque("Gamma_t", commanded=True)).max())
        cols["saturated_fraction"][i] = float(s.get("saturated_fraction", math.nan))
        cols["stuck_fraction"][i] = float(np.mean(res.friction_mode == 1))
        cols["stick_slip_events"][i] = float(s.get("stick_slip_events", math.nan))
        cols["max_drift"][i] = _num(d["max_hold_drift"])
    return cols


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def _leg_speed_error(res: Any, plan: Any) -> float:
    """Mean |W - Omega| over the last second of the last leg, rad/s."""
    t = res.time
    m = (t >= plan.ride_end - 1.0) & (t < plan.ride_end)
    if not m.any():
        return math.nan
    return float(np.mean(np.abs(plan.wheel_speed - res.state("Omega")[m])))


def mission_result(spec: CampaignSpec, run: Run) -> Any:
    """One mission again with its histories, as a
    :class:`~unicyclist.sim.results.SimulationResult` whose metadata records the run
    (``campaign_run``, with its ``outcome``)."""
    res, o = _ride(spec, run)
    res.metadata["outcome"] = o.to_dict()
    res.metadata["campaign_run"] = {
        "run_id": run.run_id,
        "values": run.values,
        "campaign": spec.key,
        "outcome": outcome(res, o),
    }
    return res
