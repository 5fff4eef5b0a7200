"""The implemented (sampled-data) closed loop, unicyclist.design.sampled.

Closed forms for scalar loops, the continuous limit, and agreement with the simulator
(an independent implementation of the same loop): a loop judged unstable falls, one
judged stable does not (thesis 3.12, 4.10: the compensators run at T = 0.01 s).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from unicyclist.design.lateral import design_lateral
from unicyclist.design.longitudinal import design_longitudinal
from unicyclist.design.sampled import sampled_closed_loop
from unicyclist.errors import DesignError

from .robots import hobby_robot


def _scalar(a: float, b: float, k: float):
    plant = control.ss([[a]], [[b]], [[1.0]], [[0.0]], states=["x"], inputs=["u"], outputs=["x"])
    comp = control.ss(
        np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-k]], inputs=["x"], outputs=["u"]
    )
    return plant, comp


@given(
    a=st.floats(-5, 5).filter(lambda v: abs(v) > 1e-3),
    b=st.floats(0.1, 3),
    k=st.floats(0, 50),
    T=st.floats(1e-3, 0.2),
)
def test_scalar_static_feedback_closed_form(a, b, k, T):
    """x' = a x + b u, u[k] = -k x[k] held: x[k+1] = (e^{aT} - k b (e^{aT} - 1)/a) x[k]."""
    plant, comp = _scalar(a, b, k)
    loop = sampled_closed_loop(plant, comp, T)
    z = math.exp(a * T) - k * b * (math.exp(a * T) - 1) / a
    assert loop.eigenvalues.size == 1
    assert loop.eigenvalues[0].real == pytest.approx(z, rel=1e-9, abs=1e-12)
    assert loop.stable == (abs(z) < 1)


def test_fast_pole_unstable_when_sampled():
    """u = -k x on x' = 0 with k b = 230 /s: continuous pole -230, at T = 0.01 s the
    held loop has z = 1 - 2.3 = -1.3, outside the unit circle."""
    plant, comp = _scalar(1e-9, 1.0, 230.0)
    loop = sampled_closed_loop(plant, comp, 0.01)
    assert loop.eigenvalues[0].real == pytest.approx(-1.3, rel=1e-6)
    assert not loop.stable
    assert sampled_closed_loop(plant, comp, 0.001).stable


def test_motor_lag_closed_form():
    """With a lag a' = (u - a)/tau on x' = b a, u = -k x: the transition matrix of the
    augmented plant, checked against a fine Euler-free product of exact steps."""
    b, k, tau, T = 2.0, 3.0, 0.05, 0.01
    plant, comp = _scalar(0.0, b, k)
    loop = sampled_closed_loop(plant, comp, T, time_constants={"u": tau})
    import scipy.linalg

    Aa = np.array([[0.0, b], [0.0, -1 / tau]])
    Ba = np.array([[0.0], [1 / tau]])
    E = scipy.linalg.expm(np.block([[Aa, Ba], [np.zeros((1, 3))]]) * T)
    Phi, Gam = E[:2, :2], E[:2, 2:]
    M = Phi + Gam @ np.array([[-k, 0.0]])
    expect = np.sort_complex(np.linalg.eigvals(M))
    np.testing.assert_allclose(np.sort_complex(loop.eigenvalues), expect, rtol=1e-10)
    assert loop.state_names == ("x", "lag_u")


def test_approaches_the_continuous_loop_as_T_shrinks(thesis, spec):
    """The sample-and-hold shifts each pole by O(T): the error shrinks with T."""
    d = design_lateral(thesis, spec.lateral)
    cont = np.sort_complex(d.closed_loop_poles)

    def err(T: float) -> float:
        loop = sampled_closed_loop(d.plant, d.compensator, T)
        disc = np.sort_complex(loop.equivalent_poles)
        return float(np.max(np.abs(disc - cont) / np.abs(cont)))

    e3, e4 = err(1e-3), err(1e-4)
    assert e4 < 1e-2 and e4 < e3 / 5


def test_bad_arguments(thesis, spec):
    d = design_lateral(thesis, spec.lateral)
    with pytest.raises(DesignError, match="sample period"):
        sampled_closed_loop(d.plant, d.compensator, 0.0)
    with pytest.raises(DesignError, match="time constant"):
        sampled_closed_loop(d.plant, d.compensator, 0.01, time_constants={"Gamma_t": -1.0})


@pytest.mark.parametrize("robot", ["thesis", "hobby"])
def test_verdict_agrees_with_the_simulator(robot, thesis, spec):
    """The simulator runs the lateral LQG on the linear plant at T = 0.01 s: it falls
    exactly when the sampled-data verdict says unstable (the hobby robot: a continuous
    loop that is stable, a sampled one that is not)."""
    from unicyclist.sim import scenarios

    p = thesis if robot == "thesis" else hobby_robot()
    d = design_lateral(p, spec.lateral)
    loop = sampled_closed_loop(d.plant, d.compensator, spec.sample_period)
    assert d.stable, "both robots are stable as continuous loops"
    result = scenarios.run("fig-4.8.2.5", p, spec, plant="linear", duration=5.0)
    assert loop.stable == (robot == "thesis")
    assert result.fell == (not loop.stable)
    if not loop.stable:
        # growth per sample of the roll before the fall: the spectral radius
        phi = np.abs(result.state("phi"))
        k = np.flatnonzero(phi > 1e-6)
        ratio = np.exp(np.mean(np.diff(np.log(phi[k[0] : -1]))[-3:]))
        assert ratio == pytest.approx(loop.spectral_radius, rel=0.15)


def test_longitudinal_thesis_stable_with_motor_lags(thesis, spec):
    d = design_longitudinal(thesis, spec.longitudinal)
    loop = sampled_closed_loop(
        d.plant, d.compensator, spec.sample_period, time_constants={"Gamma_w": 0.019}
    )
    assert loop.stable and "lag_Gamma_w" in loop.state_names
