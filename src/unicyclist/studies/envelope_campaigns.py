"""Campaign specs of the riding envelopes E1 and E2 (:mod:`unicyclist.sim.rides`) for
any robot, run by ``unicyclist campaign`` like any other spec.

An envelope gives forward speeds (m/s) and friction at the reference robot's scale;
:func:`envelope_spec` turns it into the ``[vary]`` table of one robot: wheel speeds
``speed / r_w``, kinematic friction times ``M g r_w / (49.3 kg g 0.2 m)``
(:func:`unicyclist.sim.rides.friction_scale`), initial roll and pitch within the
envelope's attitude, a heading step at 2 s, the chapter 2 sensor noise, the 2.2.1 motor
lags and the motors' peak torques (and, when asked, top speeds) as limits; and its
success criteria (settled heading
error and speed error over the last 3 s).
"""

from __future__ import annotations

import math

from unicyclist.params import FIELD_NAMES, MotorLimits, Parameters
from unicyclist.sim.rides import Envelope, friction_scale

__all__ = ["PARAMETER_ERROR_FIXED", "envelope_spec"]

PARAMETER_ERROR_FIXED = ("g", "n_w", "n_t")
"""Parameters a parameter-error campaign leaves exact (gravity and the gear ratios)."""


def envelope_spec(
    env: Envelope,
    params: Parameters,
    motors: MotorLimits,
    *,
    controller: str,
    params_source: str,
    design_source: str = "thesis",
    runs: int = 1000,
    seed: int = 1,
    chunk: int = 100,
    duration: float | None = None,
    top_speeds: bool = False,
    computation_delay: float = 0.0,
) -> str:
    """The campaign spec (TOML text) riding envelope ``env`` on robot ``params``.

    Parameters
    ----------
    env
        The envelope (:data:`unicyclist.sim.rides.E1`, ``E2``, or another).
    params
        The robot, nominal (what ``params_source`` names).
    motors
        Its motor limits: the peak torques limit the simulated motors.
    controller
        A riding controller's name (``robust``, ``scheduled``, ...).
    params_source, design_source
        The spec's ``params`` and ``design`` values (a preset, a file relative to the
        spec, or ``"design"``).
    runs, seed, chunk
        As in any campaign spec.
    duration
        Ride length, s (default: the envelope's).
    top_speeds
        Also enforce the motors' top speeds, where ``motors`` gives them, as their
        torque-speed lines (the spec's ``actuators.speed_limits``). The spec states the
        limits, so a campaign reruns as written.
    computation_delay
        Seconds from each sample to its command's arrival at the motors (the spec's
        ``computation_delay``).

    Returns
    -------
    str
        A spec that :func:`unicyclist.studies.campaign.spec.loads_campaign` accepts.

    References
    ----------
    Thesis 2.2.1 (motor lags), 2.3 (sensor noise), 6.2 (yaw friction).
    """
    s = friction_scale(params)
    w_lo, w_hi = (v / params.r_w for v in env.speed)
    f_lo, f_hi = (v * s for v in env.friction)
    att = math.degrees(env.attitude)
    T = env.duration if duration is None else duration
    if env.step_time != 2.0:
        raise ValueError(f"envelope step_time = {env.step_time!r} s: campaigns step at 2 s")
    lines = [
        "[campaign]",
        'scenario = "ride"',
        f'controller = "{controller}"',
        'plant = "full"',
        f'params = "{params_source}"',
        f'design = "{design_source}"',
        f"runs = {runs}",
        f"seed = {seed}",
        f"duration = {float(T)!r}",
        'sensors = "thesis"',
        f'actuators = {{ preset = "thesis", limits = {{ Gamma_w = {motors.wheel_peak!r}, '
        f"Gamma_t = {motors.turntable_peak!r} }}{_speed_limits(motors) if top_speeds else ''} }}",
        f"chunk = {chunk}",
        f"computation_delay = {float(computation_delay)!r}",
        "",
        "[vary]",
        f"wheel_speed = {{ uniform = [{w_lo!r}, {w_hi!r}] }}",
        f"friction = {{ uniform = [{f_lo!r}, {f_hi!r}] }}",
        f"stiction_ratio = {{ values = [{float(env.stiction_ratio)!r}] }}",
        f"roll0_deg = {{ uniform = [{-att!r}, {att!r}] }}",
        f"pitch0_deg = {{ uniform = [{-att!r}, {att!r}] }}",
        f"heading_step = {{ values = [{float(env.heading_step)!r}] }}",
    ]
    if env.parameter_error > 0:
        e = env.parameter_error
        for k in FIELD_NAMES:
            if k not in PARAMETER_ERROR_FIXED:
                v = float(getattr(params, k))
                lines.append(f'"params.{k}" = {{ uniform = [{v * (1 - e)!r}, {v * (1 + e)!r}] }}')
    lines += [
        "",
        "[success]",
        f"heading_error = {float(env.heading_tolerance)!r}",
        f"speed_error = {float(env.speed_tolerance)!r}",
        f"speed_error_relative = {float(env.speed_fraction)!r}",
        f"settle_time = {float(env.settle_window)!r}",
    ]
    return "\n".join(lines) + "\n"


def _speed_limits(motors: MotorLimits) -> str:
    """The motors' finite top speeds as a campaign ``speed_limits`` entry ('' if none)."""
    top = {"Gamma_w": motors.wheel_speed_max, "Gamma_t": motors.turntable_speed_max}
    given = ", ".join(f"{k} = {v!r}" for k, v in top.items() if math.isfinite(v))
    return f", speed_limits = {{ {given} }}" if given else ""
