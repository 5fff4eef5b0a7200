"""The runs of a ``station-keeping`` campaign: holds at rest on the full plant.

Each run holds the drawn robot (its parameters, yaw friction, initial roll and pitch, the
spec's sensors, motor lags and limits and computation delay) upright at rest for the
campaign's duration with the station-keeping controller made for the **nominal** robot
(the spec's ``params``): the MPC (``nmpc``), told the middle of the drawn friction
range, not the run's friction, or the learned station policy (``policy``, ``policy:FILE``),
which knows nothing of the friction. A hold of the MPC steps the plant sample by sample
around its Python controller, one of the policy runs whole in the compiled engine
(:func:`unicyclist.sim.scenarios.station.station_keeping`); the runs of a chunk run one
after the other on their worker.

A run succeeds when it does not fall and the contact point stays within
``success.drift`` of where the hold began; it is ``drift`` when it stays up but strays
farther.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from unicyclist.studies.campaign.spec import CampaignSpec, Run

__all__ = ["hold", "hold_result", "hold_rows", "model_friction", "outcome", "station_limits"]


def model_friction(spec: CampaignSpec) -> float:
    """The kinematic friction the controller is told: the middle of the drawn range
    (the level itself when it is not varied), N m."""
    d = spec.vary.get("friction")
    if d is None:
        return max(spec.nominal("friction"), 0.0)
    lo, hi = d.span(0.0)
    return max(0.5 * (lo + hi), 0.0)


def station_limits(spec: CampaignSpec) -> dict[str, float]:
    """The motor torque limits of the holds: the spec's, else those the learned policy
    was made for (``policy`` campaigns), else the robot's motors' peak torques
    (:func:`unicyclist.params.motor_limits`, the thesis robot's scaled)."""
    from unicyclist.params import motor_limits

    if spec.controller.startswith("policy"):
        w, t = (float(v) for v in _policy(spec).limits)
    else:
        m = motor_limits(spec.params)
        w, t = m.wheel_peak, m.turntable_peak
    return {
        "Gamma_w": float(spec.actuators.limits.get("Gamma_w", w)),
        "Gamma_t": float(spec.actuators.limits.get("Gamma_t", t)),
    }


def hold(spec: CampaignSpec, run: Run, *, compiled: bool | str | None = None) -> Any:
    """Run one hold; returns its :class:`~unicyclist.sim.scenarios.station.StationOutcome`.

    Parameters
    ----------
    spec
        The campaign.
    run
        A valid run of it (:meth:`CampaignSpec.run`).
    compiled
        Whether the MPC's model is compiled to C (default: as the ``station-keeping``
        scenario decides from the duration).
    """
    from dataclasses import replace

    from unicyclist.controllers.nmpc import MPCSettings
    from unicyclist.mechanics.models import NONLINEAR_STATES
    from unicyclist.sim.scenarios.station import StationSetup, compile_choice, station_keeping

    assert run.robot is not None and run.conditions is not None
    setup = StationSetup(
        params=run.robot,
        sensors=spec.sensors,
        actuators=replace(spec.actuators, limits=station_limits(spec)),
        friction=run.friction(),
        settings=spec.settings(),
    )
    x0 = np.zeros(len(NONLINEAR_STATES))
    x0[NONLINEAR_STATES.index("theta")] = math.radians(run.conditions.pitch0_deg)
    x0[NONLINEAR_STATES.index("phi")] = math.radians(run.conditions.roll0_deg)
    if spec.controller.startswith("policy"):
        return station_keeping(
            setup,
            run.seed,
            duration=spec.duration,
            radius=spec.success.drift,
            x0=x0,
            model=spec.params,
            policy=_policy(spec),
        )
    use = compile_choice(spec.duration) if compiled is None else compiled
    mpc = MPCSettings.for_robot(spec.params, spec.design.sample_period, compiled=use)
    return station_keeping(
        setup,
        run.seed,
        duration=spec.duration,
        radius=spec.success.drift,
        mpc=mpc,
        x0=x0,
        model=spec.params,
        model_friction=model_friction(spec),
    )


_POLICIES: dict[tuple[str, str | None], Any] = {}


def _policy(spec: CampaignSpec) -> Any:
    """The station policy a ``policy`` campaign rides, read once per worker process."""
    from pathlib import Path

    from unicyclist.controllers.policy import policy_for

    key = (spec.controller, spec.firmware)
    if key not in _POLICIES:
        c = spec.controller
        _POLICIES[key] = policy_for(spec.params, Path(c[7:]) if ":" in c else None)
    return _POLICIES[key]


def outcome(out: Any, spec: CampaignSpec) -> str:
    """A hold's outcome as the campaign classifies it (:data:`~unicyclist.studies.
    campaign.runs.OUTCOMES`)."""
    if not out.fell:
        return "ok" if out.max_drift <= spec.success.drift else "drift"
    last = out.run.states[-1]
    if not np.all(np.isfinite(last)):
        return "nonfinite"
    from unicyclist.mechanics.models import NONLINEAR_STATES

    st = spec.settings()
    phi = abs(last[NONLINEAR_STATES.index("phi")]) / st.roll_limit
    theta = abs(last[NONLINEAR_STATES.index("theta")]) / st.pitch_limit
    return "fall_roll" if phi >= theta else "fall_pitch"


def hold_rows(spec: CampaignSpec, runs: list[Run]) -> dict[str, Any]:
    """The dataset columns (:data:`~unicyclist.studies.campaign.runs.ROW_FIELDS`) of
    ``runs``, each held in turn; an invalid run gets ``invalid`` and NaN."""
    from unicyclist.mechanics.models import NONLINEAR_STATES
    from unicyclist.studies.campaign.runs import unridden_rows

    cols = unridden_rows(len(runs))
    ip, ir, iw = (NONLINEAR_STATES.index(k) for k in ("theta", "phi", "Omega"))
    for i, r in enumerate(runs):
        if not r.valid:
            continue
        out = hold(spec, r)
        X = out.run.states
        cols["outcome"][i] = outcome(out, spec)
        cols["t_fall"][i] = out.run.t_end if out.fell else math.nan
        cols["max_abs_roll"][i] = float(np.nanmax(np.abs(X[:, ir])))
        cols["max_abs_pitch"][i] = float(np.nanmax(np.abs(X[:, ip])))
        cols["final_wheel_speed"][i] = float(X[-1, iw])
        cols["max_torque_wheel"][i] = float(np.abs(out.run.commands[:, 0]).max())
        cols["max_torque_turntable"][i] = float(np.abs(out.run.commands[:, 1]).max())
        cols["saturated_fraction"][i] = out.saturated_fraction
        cols["stuck_fraction"][i] = float(np.mean(out.run.friction_mode == 1))
        cols["stick_slip_events"][i] = sum(
            e.split("@")[0] in ("stick", "breakaway", "reverse") for e in out.run.events
        )
        cols["max_drift"][i] = out.max_drift
    return cols


def hold_result(spec: CampaignSpec, run: Run) -> Any:
    """One hold again with its histories, as a
    :class:`~unicyclist.sim.results.SimulationResult` whose metadata records the run
    (``campaign_run``, with its ``outcome``) and what the station figure reads."""
    from unicyclist.controllers.station import MEASURED_STATES
    from unicyclist.mechanics.models import NONLINEAR_STATES

    out = hold(spec, run)
    meta = {
        "plant": {"kind": "full", "states": list(NONLINEAR_STATES)},
        "duration": spec.duration,
        "seed": run.seed,
        "friction": run.friction().to_dict(),
        "sensors": spec.sensors.to_dict(),
        "actuators": spec.actuators.to_dict(),
        "settings": spec.settings().to_dict(),
        "parameters": run.robot.to_dict() if run.robot is not None else {},
        "scenario": {"name": spec.scenario, "plant": "full", "options": {}},
        "outcome": out.to_dict(),
        "campaign_run": {
            "run_id": run.run_id,
            "values": run.values,
            "campaign": spec.key,
            "outcome": outcome(out, spec),
        },
    }
    return out.run.to_result(meta, MEASURED_STATES)
