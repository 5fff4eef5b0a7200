"""Station-keeping scenarios on the full plant: hold at rest, and stop-and-hold from riding.

Both run the :class:`unicyclist.controllers.station.StationKeeper` (EKF + nonlinear MPC)
in the Python-level loop of :mod:`unicyclist.sim.station`, on the full nonlinear plant
with the chapter 2 sensor noise, the motor lags of 2.2.1, torque limits and stick-slip
yaw friction (6.2):

``station-keeping``
    From rest, upright but for a seeded pitch and roll error (each uniform in
    ``+-initial_deg``), hold the robot for ``duration`` s. Success: no fall and the
    contact point always within ``radius`` of its start.
``stop-and-hold``
    Riding at ``speed`` (rad/s) from the start, decelerate to rest, hold the contact
    point, accelerate back to ``speed``. Success: no fall, the contact point within
    ``radius`` of where the hold began throughout the hold, and the wheel speed back
    within 25 % of ``speed`` at the end.

:data:`STATION_PRESETS` holds the torque limits and friction levels of the thesis's
robot. Chapter 2 gives no torque constants, so the limits are taken from two statements
of the thesis: the turntable pulses of 6.6 use 1 N m of motor torque, and 3.1 says the
actuators cannot recover errors beyond about ten degrees without saturating (the wheel
motor torque that holds the thesis robot at ten degrees of pitch is about 4 N m). The
friction levels are the chapter 6 scenarios' (2 N m kinematic, stiction 1.5 times it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from unicyclist.controllers.nmpc import MPCSettings
from unicyclist.controllers.station import StationKeeper, hold_here, stop_and_hold_plan
from unicyclist.errors import SimulationError
from unicyclist.mechanics.models import NONLINEAR_STATES
from unicyclist.params import MotorLimits, Parameters, motor_limits
from unicyclist.params import preset as thesis_preset
from unicyclist.sim.actuators import ActuatorConfig, actuator_preset
from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.loop import LoopSettings
from unicyclist.sim.results import SimulationResult
from unicyclist.sim.sensors import SensorConfig, sensor_preset
from unicyclist.sim.station import StationRun, run_compiled_loop, run_python_loop

if TYPE_CHECKING:
    from unicyclist.controllers.policy import StationPolicy

__all__ = [
    "COMPILE_FROM",
    "STATION_PRESETS",
    "STATION_SCENARIOS",
    "StationOutcome",
    "StationSetup",
    "check_options",
    "compile_choice",
    "compile_notice",
    "execute",
    "plot_station_run",
    "result_figure",
    "run_station_scenario",
    "station_figure",
    "station_keeping",
    "station_policy",
    "station_setup",
    "stop_and_hold",
    "verdict",
]

STATION_PRESETS: dict[str, dict[str, float]] = {
    "thesis": {
        "Gamma_w_limit": 4.0,
        "Gamma_t_limit": 1.0,
        "kinematic_friction": 2.0,
        "stiction_ratio": STICTION_RATIO,
    },
}
"""Torque limits (N m, motor side) and yaw friction (N m at the contact) per robot."""

_I = {n: i for i, n in enumerate(NONLINEAR_STATES)}

STATION_SCENARIOS: dict[str, tuple[str, float]] = {
    "station-keeping": ("Station keeping at rest (nonlinear MPC)", 60.0),
    "stop-and-hold": ("Stop and hold from riding, then ride off (nonlinear MPC)", 22.0),
}
"""Title and default duration (s) of each scenario."""

STOP_AND_HOLD_PHASES = {"ride": 3.0, "decelerate": 3.0, "accelerate": 3.0, "ride_off": 3.0}
"""Default phase lengths of ``stop-and-hold``, s; the hold fills the rest of the run."""


@dataclass(frozen=True)
class StationSetup:
    """Plant-side conditions of a station-keeping run."""

    params: Parameters
    sensors: SensorConfig
    actuators: ActuatorConfig
    friction: YawFriction
    settings: LoopSettings

    @property
    def limits(self) -> dict[str, float]:
        return dict(self.actuators.limits)


def station_setup(
    params: Parameters,
    preset: str = "thesis",
    *,
    noise: bool = True,
    sample_period: float = 0.01,
    motors: MotorLimits | None = None,
    friction: YawFriction | None = None,
) -> StationSetup:
    """Sensors (chapter 2), motor lags (2.2.1), the preset's limits and friction.

    Parameters
    ----------
    params
        The robot.
    preset
        A name of :data:`STATION_PRESETS`, or ``"robot"``: the peak torques of
        ``motors`` (default :func:`unicyclist.params.default_motor_limits`, the thesis
        robot's scaled to this one) and ``friction`` (default the presets' 2 N m scaled
        by ``M g r_w``, as the default motor limits are, stiction 1.5 times it).
    noise
        The chapter 2 sensor noise (else ideal sensors).
    sample_period
        Of the loop, s.
    motors, friction
        For ``preset="robot"``; ``friction`` also overrides a named preset's.

    Raises
    ------
    SimulationError
        On an unknown preset.
    """
    if preset == "robot":
        m = motor_limits(params, motors)
        lim = {"Gamma_w": m.wheel_peak, "Gamma_t": m.turntable_peak}
        ref = thesis_preset("thesis")
        d = STATION_PRESETS["thesis"]
        scale = (params.total_mass * params.g * params.r_w) / (ref.total_mass * ref.g * ref.r_w)
        fr = YawFriction.from_ratio(d["kinematic_friction"] * scale, d["stiction_ratio"])
    else:
        try:
            d = STATION_PRESETS[preset]
        except KeyError:
            raise SimulationError(
                f"unknown station preset {preset!r}; available: robot, {', '.join(STATION_PRESETS)}"
            ) from None
        lim = {"Gamma_w": d["Gamma_w_limit"], "Gamma_t": d["Gamma_t_limit"]}
        fr = YawFriction.from_ratio(d["kinematic_friction"], d["stiction_ratio"])
    return StationSetup(
        params=params,
        sensors=sensor_preset("thesis", params) if noise else SensorConfig(),
        actuators=actuator_preset("thesis", limits=lim),
        friction=friction if friction is not None else fr,
        settings=LoopSettings(sample_period=sample_period),
    )


@dataclass
class StationOutcome:
    """Verdict and measures of one scenario run."""

    success: bool
    fell: bool
    hold_time: float
    """Time held upright (to the end, or to the fall), s."""
    max_drift: float
    """Largest distance of the contact point from its reference point, m."""
    solve_ms_median: float
    solve_ms_p95: float
    cold_starts: int
    run: StationRun
    max_position_error: float = math.nan
    """Largest distance between the dead-reckoned and the true contact point, m."""
    saturated_fraction: float = math.nan
    """Fraction of samples with a motor command at its limit."""

    def to_dict(self) -> dict[str, Any]:
        """The verdict and measures as plain Python values (JSON writes them as they are;
        a measure that could not be taken, such as the solve times of a run that fell at
        once, is NaN)."""
        return {
            "success": bool(self.success),
            "fell": bool(self.fell),
            "hold_time": float(self.hold_time),
            "max_drift": float(self.max_drift),
            "solve_ms_median": float(self.solve_ms_median),
            "solve_ms_p95": float(self.solve_ms_p95),
            "cold_starts": int(self.cold_starts),
            "max_position_error": float(self.max_position_error),
            "saturated_fraction": float(self.saturated_fraction),
        }


def _estimation(run: StationRun, limits: dict[str, float]) -> tuple[float, float]:
    est = np.asarray(run.info.get("estimates", np.zeros((0, 12))), float)
    k = min(est.shape[0], run.states.shape[0])
    err = math.nan
    if k:
        d = est[:k, [_I["x"], _I["y"]]] - run.states[:k, [_I["x"], _I["y"]]]
        err = float(np.hypot(d[:, 0], d[:, 1]).max())
    lim = np.array([limits["Gamma_w"], limits["Gamma_t"]])
    sat = float(np.mean(np.any(np.abs(run.commands) >= 0.999 * lim, axis=1)))
    return err, sat


def _timing(run: StationRun) -> tuple[float, float, int]:
    s = np.asarray(run.info.get("solve_seconds", []), float)
    cold = int(run.info.get("cold_starts", 0))
    warm = s[1:] if s.size > 1 else s
    if warm.size == 0:
        return math.nan, math.nan, cold
    return float(1e3 * np.median(warm)), float(1e3 * np.percentile(warm, 95)), cold


def station_keeping(
    setup: StationSetup,
    seed: int,
    *,
    duration: float = 60.0,
    initial_deg: float = 1.0,
    radius: float = 0.5,
    method: str = "rti",
    mpc: MPCSettings | None = None,
    x0: Any = None,
    model: Parameters | None = None,
    model_friction: float | None = None,
    policy: StationPolicy | None = None,
) -> StationOutcome:
    """One seeded station-keeping run (see the module docstring).

    Parameters
    ----------
    setup
        Plant-side conditions (:func:`station_setup`).
    seed
        Seeds the initial pitch and roll and the sensor noise.
    duration
        Run length, s.
    initial_deg
        Bound of the uniform initial pitch and roll errors, degrees.
    radius
        Largest allowed distance of the contact point from its start, m.
    method, mpc
        Of :class:`unicyclist.controllers.station.StationKeeper`.
    x0
        The initial state (12 entries), instead of the seeded pitch and roll.
    model, model_friction
        The robot and kinematic yaw friction the controller is made for (default: the
        plant's, ``setup.params`` and ``setup.friction``): a campaign rides a drawn plant
        with the nominal robot's controller.
    policy
        A learned station policy (:class:`unicyclist.controllers.policy.StationPolicy`,
        made for ``model``) to hold with instead of the MPC: it runs compiled, in the
        compiled engine (:func:`unicyclist.sim.station.run_compiled_loop`), and knows
        nothing of the friction.
    """
    if x0 is None:
        rng = np.random.default_rng(seed)
        x0 = np.zeros(len(NONLINEAR_STATES))
        x0[_I["theta"]] = math.radians(rng.uniform(-initial_deg, initial_deg))
        x0[_I["phi"]] = math.radians(rng.uniform(-initial_deg, initial_deg))
    if policy is not None:
        policy.check_robot(model or setup.params)
        return _outcome(
            run_compiled_loop(
                setup.params,
                policy,
                duration,
                x0,
                **_plant_side(setup, seed),
            ),
            setup,
            radius,
        )
    ctrl = StationKeeper(
        model or setup.params,
        setup.limits,
        setup.sensors,
        setup.settings.sample_period,
        kinematic_friction=setup.friction.kinematic if model_friction is None else model_friction,
        mpc=mpc,
        method=method,
        plan=hold_here(),
    )
    known = np.zeros_like(x0)  # the controller starts believing it is upright
    run = run_python_loop(
        setup.params,
        ctrl,
        duration,
        x0,
        **_plant_side(setup, seed),
        controller_initial=known,
    )
    return _outcome(run, setup, radius)


def _plant_side(setup: StationSetup, seed: int) -> dict[str, Any]:
    """The loop's keywords of a hold's plant side: friction, sensors, motors, settings and
    the noise seed."""
    return {
        "friction": setup.friction,
        "sensors": setup.sensors,
        "actuators": setup.actuators,
        "settings": setup.settings,
        "seed": seed,
    }


def _outcome(run: StationRun, setup: StationSetup, radius: float) -> StationOutcome:
    """The verdict and measures of a hold."""
    drift = float(run.drift().max())
    med, p95, cold = _timing(run)
    err, sat = _estimation(run, setup.limits)
    return StationOutcome(
        max_position_error=err,
        saturated_fraction=sat,
        success=bool((not run.fell) and drift <= radius),
        fell=bool(run.fell),
        hold_time=run.t_end,
        max_drift=drift,
        solve_ms_median=med,
        solve_ms_p95=p95,
        cold_starts=cold,
        run=run,
    )


def stop_and_hold(
    setup: StationSetup,
    seed: int,
    *,
    speed: float = 1.0,
    ride: float = 3.0,
    decelerate: float = 3.0,
    hold: float = 10.0,
    accelerate: float = 3.0,
    ride_off: float = 3.0,
    radius: float = 0.5,
    method: str = "rti",
    mpc: MPCSettings | None = None,
) -> StationOutcome:
    """One seeded stop-and-hold run: ride, stop, hold, ride off (module docstring)."""
    if not (math.isfinite(speed) and speed != 0.0):
        raise SimulationError(f"stop-and-hold speed = {speed!r} rad/s must be finite, nonzero")
    plan = stop_and_hold_plan(speed, ride, decelerate, hold, accelerate)
    duration = ride + decelerate + hold + accelerate + ride_off
    x0 = np.zeros(len(NONLINEAR_STATES))
    x0[_I["Omega"]] = speed
    ctrl = StationKeeper(
        setup.params,
        setup.limits,
        setup.sensors,
        setup.settings.sample_period,
        kinematic_friction=setup.friction.kinematic,
        mpc=mpc,
        method=method,
        plan=plan,
    )
    run = run_python_loop(
        setup.params,
        ctrl,
        duration,
        x0,
        **_plant_side(setup, seed),
    )
    t = run.time
    t_hold = ride + decelerate
    in_hold = (t >= t_hold) & (t < t_hold + hold)
    drift = 0.0
    if np.any(in_hold):
        X = run.states
        k0 = int(np.argmax(in_hold))
        d = np.hypot(X[in_hold, _I["x"]] - X[k0, _I["x"]], X[in_hold, _I["y"]] - X[k0, _I["y"]])
        drift = float(d.max())
    final_ok = (not run.fell) and abs(run.states[-1, _I["Omega"]] - speed) <= 0.25 * abs(speed)
    med, p95, cold = _timing(run)
    err, sat = _estimation(run, setup.limits)
    return StationOutcome(
        max_position_error=err,
        saturated_fraction=sat,
        success=bool(final_ok and drift <= radius),
        fell=bool(run.fell),
        hold_time=run.t_end,
        max_drift=drift,
        solve_ms_median=med,
        solve_ms_p95=p95,
        cold_starts=cold,
        run=run,
    )


def plot_station_run(outcome: StationOutcome, path: Any, title: str) -> None:
    """:func:`station_figure` written to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = station_figure(outcome, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def station_figure(outcome: StationOutcome, title: str) -> Any:
    """Four panels of one run: pitch and roll, wheel and yaw rates, motor commands, and the
    contact point's path on the ground (a matplotlib figure)."""
    r = outcome.run
    verdict = "held" if outcome.success else ("fell" if outcome.fell else "drifted")
    return _figure(
        r.states, r.time, r.commands, title, f"{verdict}, max drift {outcome.max_drift:.2f} m"
    )


def _figure(X: Any, t: Any, commands: Any, title: str, verdict: str) -> Any:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    a = ax[0, 0]
    a.plot(t, np.degrees(X[:, _I["theta"]]), label="pitch theta")
    a.plot(t, np.degrees(X[:, _I["phi"]]), label="roll phi")
    a.set(xlabel="time (s)", ylabel="angle (deg)", title="Pitch and roll")
    a.legend()
    a = ax[0, 1]
    a.plot(t, X[:, _I["Omega"]], label="wheel Omega")
    a.plot(t, X[:, _I["psi_dot"]], label="yaw rate psi_dot")
    a.plot(t, X[:, _I["eta_dot"]], label="turntable eta_dot", lw=0.8)
    a.set(xlabel="time (s)", ylabel="rate (rad/s)", title="Wheel, yaw and turntable rates")
    a.legend()
    a = ax[1, 0]
    a.step(t, commands[:, 0], where="post", label="Gamma_w")
    a.step(t, commands[:, 1], where="post", label="Gamma_t")
    a.set(xlabel="time (s)", ylabel="motor torque (N m)", title="Commands (held 0.05 s)")
    a.legend()
    a = ax[1, 1]
    a.plot(X[:, _I["x"]], X[:, _I["y"]], lw=0.8)
    a.plot(X[0, _I["x"]], X[0, _I["y"]], "go", label="start")
    a.plot(X[-1, _I["x"]], X[-1, _I["y"]], "rs", label="end")
    a.set(xlabel="x (m)", ylabel="y (m)", title="Contact point on the ground")
    a.set_aspect("equal", adjustable="datalim")
    a.legend()
    fig.suptitle(f"{title}: {verdict}")
    return fig


def run_station_scenario(
    name: str,
    params: Parameters,
    *,
    seed: int,
    duration: float | None = None,
    friction: YawFriction | None = None,
    preset: str = "thesis",
    mpc: MPCSettings | None = None,
    phases: dict[str, float] | None = None,
    motors: MotorLimits | None = None,
    compiled: bool | str = False,
    setup: StationSetup | None = None,
    options: dict[str, Any] | None = None,
) -> tuple[StationOutcome, SimulationResult]:
    """Run ``station-keeping`` or ``stop-and-hold`` and return the verdict and the run as a
    :class:`~unicyclist.sim.results.SimulationResult` (for files and animations).

    Parameters
    ----------
    name
        One of :data:`STATION_SCENARIOS`.
    params
        The robot.
    seed
        Seed of the initial errors and the sensor noise.
    duration
        Run length, s (default the scenario's). For ``stop-and-hold`` the hold lasts what
        the other phases (:data:`STOP_AND_HOLD_PHASES`, 12 s) leave.
    friction
        Yaw friction (default the preset's).
    preset, motors
        Torque limits and friction: a name of :data:`STATION_PRESETS`, or ``"robot"``
        with the robot's ``motors`` (see :func:`station_setup`).
    mpc
        Settings of the predictive controller (default
        :meth:`~unicyclist.controllers.nmpc.MPCSettings.for_robot` with ``compiled``).
    phases
        ``stop-and-hold`` only: lengths (s) of ``ride``, ``decelerate``, ``accelerate``
        and ``ride_off`` (default :data:`STOP_AND_HOLD_PHASES`).
    compiled
        Evaluate the predictive controller's and the filter's model as C compiled with the
        system compiler (``True``), only from an already cached library (``"cached"``), or in
        CasADi's virtual machine (``False``); used when ``mpc`` is not given.
    setup
        The plant-side conditions whole (sensors, motors, friction, loop), as a rerun
        recorded them; default :func:`station_setup` of ``preset``, ``motors`` and
        ``friction`` with the chapter 2 sensor noise.
    options
        ``station-keeping``: ``initial_deg``, ``radius`` and ``controller`` (``nmpc``,
        ``policy`` or ``policy:FILE``: :func:`station_policy`); ``stop-and-hold``:
        ``speed``, ``radius`` and the phases (as ``phases``, which override them).

    Returns
    -------
    tuple
        ``(StationOutcome, SimulationResult)``.

    Raises
    ------
    SimulationError
        On an unknown scenario or option, a duration or an option that is not a positive
        number, or a duration too short for the phases of ``stop-and-hold``.
    """
    if name not in STATION_SCENARIOS:
        raise SimulationError(
            f"unknown station scenario {name!r}; available: {', '.join(STATION_SCENARIOS)}"
        )
    title, default = STATION_SCENARIOS[name]
    T = float(default if duration is None else duration)
    if not (math.isfinite(T) and T > 0):
        raise SimulationError(f"{name} duration = {_num(duration)} s must be positive")
    keeping = name == "station-keeping"
    kw: dict[str, Any] = (
        _keeping_options(options or {})
        if keeping
        else _stop_options(T, {**(options or {}), **(phases or {})})
    )
    if setup is None:
        setup = station_setup(params, preset, motors=motors, friction=friction)
    if mpc is None:
        mpc = MPCSettings.for_robot(params, setup.settings.sample_period, compiled=compiled)
    policy = station_policy(params, str(kw["controller"])) if keeping else None
    if keeping:
        out = station_keeping(
            setup,
            seed,
            duration=T,
            mpc=mpc,
            initial_deg=kw["initial_deg"],
            radius=kw["radius"],
            policy=policy,
        )
    else:
        out = stop_and_hold(setup, seed, mpc=mpc, **kw)
    from unicyclist.controllers.station import MEASURED_STATES

    scenario = {"name": name, "title": title, "plant": "full", "options": kw, "preset": preset}
    meta = _metadata(out, setup, scenario, T, seed, params, policy)
    return out, out.run.to_result(meta, MEASURED_STATES)


def _metadata(
    out: StationOutcome,
    setup: StationSetup,
    scenario: dict[str, Any],
    duration: float,
    seed: int,
    params: Parameters,
    policy: StationPolicy | None,
) -> dict[str, Any]:
    """What a station scenario's result records (enough to rerun it)."""
    from unicyclist.design.spec import thesis_spec

    return {
        "plant": {
            "kind": "full",
            "description": "full nonlinear model with motor lags",
            "wheel_speed": 0.0,
            "states": list(NONLINEAR_STATES),
            "inputs": ["Gamma_w", "Gamma_t", "F"],
        },
        "controller": policy.summary()
        if policy is not None
        else "station keeper: EKF on the full model + nonlinear MPC (real-time Gauss-Newton)",
        "duration": duration,
        "initial_state": dict(zip(NONLINEAR_STATES, out.run.states[0].tolist(), strict=True)),
        "friction": setup.friction.to_dict(),
        "sensors": setup.sensors.to_dict(),
        "actuators": setup.actuators.to_dict(),
        "settings": setup.settings.to_dict(),
        "seed": seed,
        "scenario": scenario,
        "parameters": params.to_dict(),
        # no design enters these runs; recorded so that generic readers find one
        "design_spec": thesis_spec().to_dict(),
        "outcome": out.to_dict(),
    }


def check_options(name: str, duration: float | None, options: dict[str, Any]) -> None:
    """Refuse a duration or options of station scenario ``name`` before any work.

    Raises
    ------
    SimulationError
        As :func:`run_station_scenario` would.
    """
    T = float(STATION_SCENARIOS[name][1] if duration is None else duration)
    if not (math.isfinite(T) and T > 0):
        raise SimulationError(f"{name} duration = {_num(duration)} s must be positive")
    opts = {k: v for k, v in options.items() if k not in ("preset", "hold")}
    if name == "station-keeping":
        _keeping_options(opts)
    else:
        _stop_options(T, opts)


def _num(v: Any) -> str:
    """A number as plain text (``7``, not ``np.float64(7.0)``)."""
    return f"{float(v):g}" if isinstance(v, int | float | np.number) else repr(v)


def _positive(where: str, key: str, v: Any, unit: str, *, zero: bool = False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise SimulationError(f"{where} {key} = {v!r} must be a number ({unit})") from None
    if not (math.isfinite(x) and (x >= 0 if zero else x > 0)):
        need = "zero or positive" if zero else "positive"
        raise SimulationError(f"{where} {key} = {_num(v)} {unit} must be {need}")
    return x


def _keeping_options(options: dict[str, Any]) -> dict[str, Any]:
    known: dict[str, Any] = {"initial_deg": 1.0, "radius": 0.5, "controller": "nmpc"}
    extra = sorted(set(options) - set(known) - {"preset"})
    if extra:
        raise SimulationError(
            f"station-keeping option {extra[0]!r}: expected one of {', '.join(known)}"
        )
    kw = {**known, **{k: v for k, v in options.items() if k in known}}
    ctl = kw["controller"]
    if not isinstance(ctl, str) or not (
        ctl in ("nmpc", "policy") or (ctl.startswith("policy:") and len(ctl) > 7)
    ):
        raise SimulationError(
            f"station-keeping controller = {ctl!r}: expected nmpc, policy (the one that "
            "ships for the robot) or policy:FILE"
        )
    return {
        "initial_deg": _positive(
            "station-keeping", "initial_deg", kw["initial_deg"], "deg", zero=True
        ),
        "radius": _positive("station-keeping", "radius", kw["radius"], "m"),
        "controller": ctl,
    }


def station_policy(params: Parameters, controller: str) -> StationPolicy | None:
    """The learned policy a station ``controller`` option names (None for ``nmpc``):
    ``policy``, the one that ships for the robot, or ``policy:FILE``; checked to be made
    for ``params``."""
    if not controller.startswith("policy"):
        return None
    from pathlib import Path

    from unicyclist.controllers.policy import policy_for

    return policy_for(params, Path(controller[7:]) if ":" in controller else None)


def _stop_options(T: float, options: dict[str, Any]) -> dict[str, float]:
    ph = dict(STOP_AND_HOLD_PHASES)
    kw: dict[str, float] = {"speed": 1.0, "radius": 0.5}
    for k, v in options.items():
        if k == "preset":
            continue
        if k not in ph and k not in kw:
            raise SimulationError(f"stop-and-hold phase {k!r}: expected one of {', '.join(ph)}")
        if k in ph:
            ph[k] = _positive("stop-and-hold", k, v, "s", zero=k in ("ride", "ride_off"))
        elif k == "radius":
            kw[k] = _positive("stop-and-hold", k, v, "m")
        else:
            speed = float(v)
            if not (math.isfinite(speed) and speed != 0.0):
                raise SimulationError(
                    f"stop-and-hold speed = {_num(v)} rad/s must be finite, nonzero"
                )
            kw[k] = speed
    rest = sum(ph.values())
    if T <= rest:
        raise SimulationError(
            f"stop-and-hold duration = {T:g} s must exceed the {rest:g} s of riding, "
            "stopping and riding off (the hold takes the rest)"
        )
    return {**ph, "hold": T - rest, **kw}


# ------------------------------------------------------------ on the scenario track

COMPILE_FROM = 30.0
"""Runs at least this long (s) compile the MPC's model to C when it is not cached."""


def compile_choice(duration: float) -> bool | str:
    """``True`` (compile the MPC's model to C if not cached: about a minute, once per
    robot) for runs of :data:`COMPILE_FROM` s or more when there is a system compiler, else
    ``"cached"`` (a cached library if there is one, else the interpreted model)."""
    from unicyclist.mechanics.casadi_codegen import system_compiler

    return True if duration >= COMPILE_FROM and system_compiler() is not None else "cached"


def execute(name: str, ctx: Any) -> SimulationResult:
    """Run station scenario ``name`` from a :class:`~unicyclist.sim.scenarios.ScenarioContext`.

    The torque limits and friction are the thesis robot's (:data:`STATION_PRESETS`) unless
    the context carries the robot's own motors (:attr:`ScenarioContext.motors`, from a
    parameter file), then :func:`station_setup`'s ``"robot"``; the option ``preset``
    (``auto`` by default) names one outright, and is recorded resolved. Sensors, motors,
    friction and loop settings given in the context (a rerun's recorded ones, or
    ``--sensors``, ``--friction``) replace the preset's.
    """
    from dataclasses import replace

    from unicyclist.seeds import resolve_seed
    from unicyclist.sim.scenarios.registry import with_delay

    preset = str(ctx.options.get("preset", "auto"))
    if preset == "auto":
        preset = "robot" if ctx.motors is not None else "thesis"
    ctx.options["preset"] = preset  # recorded resolved: a rerun uses the same
    setup = station_setup(
        ctx.params,
        preset,
        motors=ctx.motors,
        friction=ctx.friction,
        sample_period=ctx.settings.sample_period if ctx.settings else 0.01,
    )
    given = {
        k: v
        for k, v in (
            ("sensors", ctx.sensors),
            ("actuators", ctx.actuators),
            ("settings", ctx.settings),
        )
        if v is not None
    }
    setup = replace(setup, **given)
    setup = replace(setup, settings=with_delay(setup.settings, ctx.computation_delay))
    # the hold is what the other phases leave of the duration (a recording lists it)
    opts = {k: v for k, v in ctx.options.items() if k not in ("preset", "hold")}
    _, result = run_station_scenario(
        name,
        ctx.params,
        seed=resolve_seed(ctx.seed),
        duration=ctx.duration,
        preset=preset,
        compiled=compile_choice(ctx.duration),
        setup=setup,
        options=opts,
    )
    return result


def compile_notice(duration: float) -> str | None:
    """What a command says before a run that compiles the MPC's model."""
    if compile_choice(duration) is True:
        return (
            "unicyclist: the MPC's model is compiled to C if not yet cached (about a "
            "minute, once per robot)"
        )
    return None


def verdict(result: SimulationResult) -> tuple[dict[str, Any], str | None]:
    """The measures printed for a run, and how it failed when it did not fall."""
    o = result.metadata.get("outcome", {})
    opts = result.metadata.get("scenario", {}).get("options", {})

    def rounded(v: Any, n: int) -> float | None:
        return round(float(v), n) if isinstance(v, int | float) and math.isfinite(v) else None

    fields = {
        "success": bool(o.get("success", False)),
        "max_drift_m": rounded(o.get("max_drift"), 4),
        "solve_ms_median": rounded(o.get("solve_ms_median"), 2),
    }
    if o.get("success", False) or o.get("fell", False):
        return fields, None
    radius = float(opts.get("radius", 0.5))
    drift = float(o.get("max_drift", math.nan))
    if not drift <= radius:
        return fields, (
            f"FAILED: the contact point drifted {drift:.2f} m from its hold point "
            f"(more than {radius:g} m)"
        )
    speed = float(opts.get("speed", 0.0))
    return fields, (
        f"FAILED: the wheel speed did not return to within 25 % of {speed:g} rad/s after the hold"
    )


def result_figure(scenario: Any, runs: dict[str, SimulationResult]) -> Any:
    """The four panels of :func:`station_figure` drawn from a result (its states, commands
    and recorded outcome)."""
    import matplotlib

    matplotlib.use("Agg")
    r = next(iter(runs.values()))
    o = r.metadata.get("outcome", {})
    verdict = "held" if o.get("success") else ("fell" if o.get("fell") else "drifted")
    return _figure(
        r.states,
        r.time,
        r.commands[:, :2],
        scenario.title,
        f"{verdict}, max drift {float(o.get('max_drift', math.nan)):.2f} m",
    )
