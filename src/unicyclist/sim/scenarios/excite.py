"""The scenario ``excite``: an identification experiment on a nonlinear plant.

The robot rides at two wheel speeds in turn, the lateral design speed and
``speed_ratio`` times it (default 2), ``speed_period`` seconds each (default 20) with
cosine ramps between them, so that terms that scale with the wheel speed (the
gyroscopic couplings) are seen apart from those that do not. It is balanced by the
complete longitudinal and lateral LQG controllers designed at the design speed, while
designed excitation is added to both motor torques:
two multisines with interleaved frequency lines (the wheel motor on the odd harmonics of
the base frequency, the turntable motor on the even ones), Schroeder phases (low crest
factor) and peak amplitudes set from the robot's limits. The heading command turns the
robot by ``turn`` (default 1 rad) and then holds it still, again and again. Larger
turns drive yaw rates whose gyroscopic roll moment ``Omega I2_W psi_dot`` (and the yaw
moment ``Omega I2_W phi_dot`` of the roll rate while the yaw slips) shows the wheel's
spin inertia, on which the roll critical speed rests. For the thesis's robot the Fisher
information of a 60 s log (``benchmarks/identify_information.py``) gives the critical
speed a standard error of 2.3 % with 0.6 rad turns, 1.7 % with 1 rad, 1.6 % with
1.2 rad, 1.7 % with the second speed at 2.5 times the first, 1.6 % with both; doubling
the turntable excitation only brings 1.5 %, and a wheel excitation at a 1 degree lean
topples it. Even so ``I2_W`` stays the least determined of the parameters the critical
speed rests on: the yaw moment ``Omega I2_W phi_dot`` is about a hundredth of the yaw
friction torque. Larger turns topple more of the robots the thesis's designs
ride (of 30 random robots of the thesis's size: 5 with 0.6 rad turns, 8 with 1 rad).
The holds let the yaw rate come to rest and
the yaw friction shows sticking, breakaway and slipping: the turntable excitation is
switched off (smoothly) over the last ``quiet`` share of each hold, so that the yaw
motion can come to rest and stick before the next turn breaks it free. The log it writes (``*_meas``
columns and the applied torques) is what ``unicyclist identify`` reads.

Amplitudes. Where the actuators have torque limits the peak excitation is
``excitation_fraction`` of each motor's limit; without limits it is the motor torque whose
moment balances gravity at a lean of ``excitation_lean`` degrees (default 0.5): ``(m_f r_f + m_t l_t)
g sin(lean) / n_w`` for the wheel motor, and the roll gravity moment of 4.2 over ``n_t``
for the turntable motor.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from unicyclist.errors import SimulationError
from unicyclist.params import Parameters
from unicyclist.sim.friction import STICTION_RATIO, YawFriction
from unicyclist.sim.scenarios.registry import Option, Scenario, ScenarioContext, register

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from unicyclist.sim.loop import Simulation

__all__ = ["excitation_amplitudes", "multisine"]


def multisine(
    t: NDArray[np.float64],
    period: float,
    harmonics: NDArray[np.int64],
    peak: float,
) -> NDArray[np.float64]:
    """A periodic multisine of the given harmonics of ``1 / period``, peak ``peak``.

    Equal amplitudes and Schroeder phases ``phi_k = -pi k (k - 1) / K``, scaled so that its
    largest value over one period is ``peak``.

    Parameters
    ----------
    t : array
        Times, s.
    period : float
        Base period, s (every harmonic completes whole cycles in it).
    harmonics : array of int
        Harmonic numbers of the lines.
    peak : float
        Largest absolute value over one period.

    Returns
    -------
    array
        The signal at ``t``.
    """
    import numpy as np

    if period <= 0 or harmonics.size == 0:
        raise SimulationError("multisine needs a positive period and at least one harmonic")
    K = harmonics.size
    ks = np.arange(1, K + 1)
    phases = -math.pi * ks * (ks - 1) / K
    w = 2.0 * math.pi * harmonics / period

    def raw(tt: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.sin(np.outer(tt, w) + phases).sum(axis=1)

    grid = np.linspace(0.0, period, 4096, endpoint=False)
    scale = peak / float(np.max(np.abs(raw(grid))))
    return scale * raw(np.asarray(t, dtype=float))


def excitation_amplitudes(
    params: Parameters,
    limits: dict[str, float],
    *,
    fraction: float,
    lean_deg: float,
) -> dict[str, float]:
    """Peak excitation per motor (N m, motor side), from the limits or from gravity.

    Parameters
    ----------
    params : Parameters
        The robot.
    limits : dict
        Torque limits by input name (``Gamma_w``, ``Gamma_t``); missing ones are unlimited.
    fraction : float
        Share of a motor's limit used as the peak excitation.
    lean_deg : float
        Without a limit: the lean, degrees, whose gravity moment sets the peak.

    Returns
    -------
    dict
        ``{"Gamma_w": ..., "Gamma_t": ...}``.
    """
    p = params
    lean = math.sin(math.radians(lean_deg))
    pitch_moment = (p.m_f * p.r_f + p.m_t * p.l_t) * p.g * lean  # K11 gravity term (3.2)
    roll_moment = (p.total_mass * p.r_w + p.m_f * p.r_f + p.m_t * p.l_t) * p.g * lean  # 4.2
    out = {"Gamma_w": pitch_moment / p.n_w, "Gamma_t": roll_moment / p.n_t}
    for k in out:
        if k in limits and math.isfinite(limits[k]):
            out[k] = fraction * limits[k]
    return out


def _build(ctx: ScenarioContext) -> Simulation:
    import numpy as np

    from unicyclist.controllers import lti as ctl
    from unicyclist.sim import plants
    from unicyclist.sim.loop import prepare

    T = ctx.sample_period
    W = ctx.spec.lateral.wheel_speed
    period = float(ctx.option("excitation_period", 10.0))
    f_hi = float(ctx.option("excitation_band", 4.0))
    turn = float(ctx.option("turn", 1.0))
    hold = float(ctx.option("hold", 4.0))
    fraction = float(ctx.option("excitation_fraction", 0.3))
    lean = float(ctx.option("excitation_lean", 0.5))
    for name, v in (("excitation period", period), ("excitation band", f_hi), ("hold", hold)):
        if not (math.isfinite(v) and v > 0):
            raise SimulationError(f"excite: {name} = {v!r} must be positive")
    if not (0 < fraction <= 1):
        raise SimulationError(f"excite: excitation fraction = {fraction!r}: expected 0 < f <= 1")
    if not (math.isfinite(lean) and 0 < lean < 45):
        raise SimulationError(f"excite: excitation lean = {lean!r} deg: expected 0 < lean < 45")
    n_hi = max(2, int(f_hi * period))
    if n_hi / period > 0.5 / T:
        raise SimulationError(
            f"excite: excitation band {f_hi:g} Hz is above the Nyquist frequency {0.5 / T:g} Hz"
        )
    harm = np.arange(1, n_hi + 1)
    limits = dict(ctx.actuators.limits) if ctx.actuators else {}
    amp = excitation_amplitudes(ctx.params, limits, fraction=fraction, lean_deg=lean)
    odd, even = harm[harm % 2 == 1], harm[harm % 2 == 0]

    def gw(t: Any) -> Any:
        return multisine(t, period, odd, amp["Gamma_w"])

    quiet = float(ctx.option("quiet", 0.4))
    if not (0 <= quiet < 1):
        raise SimulationError(f"excite: quiet share = {quiet!r}: expected 0 <= q < 1")
    taper = min(0.5, 0.25 * hold)

    def gate(t: Any) -> Any:
        # on over the first (1 - quiet) of each hold, cosine tapers at both ends
        if quiet == 0:
            return np.ones_like(np.asarray(t, dtype=float))
        tau = np.mod(np.asarray(t, dtype=float), hold)
        on = (1.0 - quiet) * hold
        up = np.clip(tau / taper, 0.0, 1.0)
        down = np.clip((on - tau) / taper, 0.0, 1.0)
        return np.sin(0.5 * math.pi * np.minimum(up, down)) ** 2

    def gt(t: Any) -> Any:
        return gate(t) * multisine(t, period, even, amp["Gamma_t"])

    def psi_c(t: Any) -> Any:
        # turn by +turn, hold, turn back, hold: heading steps every `hold` seconds
        k = np.floor(np.asarray(t) / hold).astype(int)
        return turn * (k % 2 == 1)

    ratio = float(ctx.option("speed_ratio", 2.0))
    dwell = float(ctx.option("speed_period", 20.0))
    if not (math.isfinite(ratio) and ratio > 0):
        raise SimulationError(f"excite: speed ratio = {ratio!r} must be positive")
    if not (math.isfinite(dwell) and dwell > 0):
        raise SimulationError(f"excite: speed period = {dwell!r} s must be positive")
    ramp = min(2.0, 0.25 * dwell)

    def omega_c(t: Any) -> Any:
        # the design speed over the first `speed_period`, `speed_ratio` times it over the
        # next, and so on, with cosine ramps over the first `ramp` s of each change
        tt = np.asarray(t, dtype=float)
        j = np.floor(tt / dwell)
        level = np.mod(j, 2.0)
        frac = np.clip((tt - j * dwell) / ramp, 0.0, 1.0)
        frac = np.where(j > 0, frac, 1.0)
        s = (1.0 - level) + (2.0 * level - 1.0) * np.sin(0.5 * math.pi * frac) ** 2
        return W * (1.0 + (ratio - 1.0) * s)

    c = ctl.combine(ctl.longitudinal_lqg(ctx.longitudinal(), T), ctl.lateral_lqg(ctx.lateral(), T))
    plant = plants.make_plant(ctx.plant, ctx.params, W)
    friction = ctx.friction
    if friction is None:
        friction = YawFriction.from_ratio(float(ctx.option("kinematic", 0.5)), STICTION_RATIO)
    return prepare(
        plant,
        c,
        ctx.duration,
        references={"psi_c": psi_c, "Omega_c": omega_c},
        feedforward={"Gamma_w": gw, "Gamma_t": gt},
        friction=friction,
        sensors=ctx.sensors,
        actuators=ctx.actuators,
        settings=ctx.loop_settings(),
        seed=ctx.seed,
        metadata={"excitation": {"peak": amp, "period": period, "band_hz": n_hi / period}},
    )


register(
    Scenario(
        "excite",
        "Identification experiment: multisine excitation on both motors at two wheel "
        "speeds, heading turns and holds (stick-slip yaw friction)",
        "riding under both LQG loops at two wheel speeds with multisine torques added; "
        "turns and holds for friction",
        60.0,
        _build,
        (("Omega",), ("theta", "phi"), ("psi", "psi_dot"), ("Gamma_w", "Gamma_t")),
        plants=("full", "thesis"),
        default_plant="full",
        group="beyond",
        options=(
            Option("turn", float, 1.0, "excite: heading change of each turn, rad"),
            Option("hold", float, 4.0, "excite: time between heading changes, s"),
            Option("excitation_period", float, 10.0, "excite: multisine period, s"),
            Option("excitation_band", float, 4.0, "excite: highest excited frequency, Hz"),
            Option(
                "excitation_fraction",
                float,
                0.3,
                "excite: peak excitation as a share of the motor torque limits",
            ),
            Option("quiet", float, 0.4, "excite: share of each hold without turntable excitation"),
            Option(
                "excitation_lean",
                float,
                0.5,
                "excite: without torque limits, peak torque = gravity moment at this lean, deg",
            ),
            Option(
                "speed_ratio",
                float,
                2.0,
                "excite: second wheel speed as a multiple of the design speed",
            ),
            Option("speed_period", float, 20.0, "excite: time at each wheel speed, s"),
            Option("kinematic", float, 0.5, "kinematic yaw friction, N m"),
        ),
        compare_linear=False,
    )
)
