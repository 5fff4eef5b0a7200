"""The linear compensators of :mod:`unicyclist.controllers.lti` against independently
computed values: the zero-order-hold discretisation of 3.12.1 in closed form, the loops of
3.5.2, 3.6, 3.7, 4.7.2.1 and 4.8.1 built from hand-chosen gains, the compiled step against
a numpy loop ``u = C z + D v, z <- Phi z + Gamma v``, and every binding and combining rule."""

from __future__ import annotations

import math
from types import SimpleNamespace

import control
import numpy as np
import pytest
import scipy.linalg

from unicyclist.controllers import lti
from unicyclist.errors import ControllerError
from unicyclist.sim import loop, plants

T = 0.01


def _lc(
    nz: int, inputs: tuple[str, ...], outputs: tuple[str, ...], seed: int = 3, name: str = "k"
) -> lti.LinearController:
    rng = np.random.default_rng(seed)
    nv, nw = len(inputs), len(outputs)
    return lti.LinearController(
        name=name,
        Phi=rng.uniform(-0.9, 0.9, (nz, nz)),
        Gamma=rng.uniform(-1, 1, (nz, nv)),
        C=rng.uniform(-1, 1, (nw, nz)),
        D=rng.uniform(-1, 1, (nw, nv)),
        input_names=inputs,
        output_names=outputs,
        state_names=tuple(f"z{i}" for i in range(nz)),
        sample_period=T,
    )


_STILL = plants.linear_plant(
    np.zeros((3, 3)), np.zeros((3, 3)), ("a", "b", "c"), ("u1", "u2", "u3")
)
_X0 = {"a": 0.3, "b": -0.2, "c": 0.5}


# ----------------------------------------------------------------- the compiled step


@pytest.mark.parametrize(("nz", "inputs"), [(2, ("c", "ref_c", "a")), (3, ("ref_c",))])
def test_compiled_step_is_the_numpy_recursion(nz, inputs):
    """Inputs gathered by name from references and plant states in any order, outputs
    scattered to their own plant inputs (u2 undriven stays zero), state carried over;
    more inputs than states and fewer (the scratch space after the state)."""
    k = _lc(nz, inputs, ("u3", "u1"))
    r = loop.simulate(loop.prepare(_STILL, k, 5 * T, initial=_X0, references={"ref_c": 0.7}))
    v = np.array([{**_X0, "ref_c": 0.7}[s] for s in inputs])
    z = np.zeros(nz)
    u_expect, z_expect = [], []
    for _ in range(6):
        z_expect.append(z.copy())
        u_expect.append(k.C @ z + k.D @ v)
        z = k.Phi @ z + k.Gamma @ v
    u_expect_a, z_expect_a = np.array(u_expect), np.array(z_expect)
    np.testing.assert_allclose(r.torque("u3", commanded=True), u_expect_a[:, 0], atol=1e-14)
    np.testing.assert_allclose(r.torque("u1", commanded=True), u_expect_a[:, 1], atol=1e-14)
    np.testing.assert_array_equal(r.torque("u2", commanded=True), 0.0)
    for i in range(nz):
        np.testing.assert_allclose(r.estimate(f"z{i}"), z_expect_a[:, i], atol=1e-14)


def test_accumulate_adds_into_the_commands():
    """lti_accumulate (shared with the packed compensators) adds C z + D v to what the
    command vector already holds and advances the state."""
    k = _lc(2, ("b", "ref_c"), ("u2",), seed=5)
    b = k.bind(_STILL)
    z = np.array([0.4, -0.1])
    y = np.array([0.3, -0.2, 0.5])
    r = np.array([0.9])
    u = np.array([1.0, 2.0, 3.0])
    fn = getattr(lti.lti_accumulate, "py_func", lti.lti_accumulate)
    fn(z, np.empty(2), np.empty(2), y, r, b.constants, u)
    v = np.array([-0.2, 0.9])
    w = k.C @ np.array([0.4, -0.1]) + k.D @ v
    np.testing.assert_allclose(u, [1.0, 2.0 + w[0], 3.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(z, k.Phi @ np.array([0.4, -0.1]) + k.Gamma @ v, atol=1e-14)


def test_bind_layout_and_initial_state():
    k = _lc(2, ("c", "ref_c", "a"), ("u3", "u1"))
    b = k.bind(_STILL)
    assert b.reference_names == ("ref_c",)
    assert b.state_names == ("z0", "z1")
    np.testing.assert_array_equal(b.initial_state, np.zeros(2 + 3 + 2))
    c = b.constants
    np.testing.assert_array_equal(c[:3], [2, 3, 2])
    # gather into [r, y]: c is state 2 -> 1 + 2; ref_c -> 0; a -> 1 + 0; scatter u3 -> 2, u1 -> 0
    np.testing.assert_array_equal(c[-5:], [3, 0, 1, 2, 0])
    assert c.size == 3 + 4 + 6 + 4 + 6 + 5
    assert b.step is lti.lti_step


def test_bind_rules():
    with pytest.raises(ControllerError, match="reads 'd'"):
        _lc(1, ("a", "d"), ("u1",)).bind(_STILL)
    with pytest.raises(ControllerError, match="drives 'u4'"):
        _lc(1, ("a",), ("u4",)).bind(_STILL)
    _lc(1, ("a", "d_c"), ("u1",)).bind(_STILL)  # a reference


# ----------------------------------------------------------------- discretisation


def test_from_continuous_first_order_closed_form():
    """x' = -a x + b1 v1 + b2 v2, w = c x + d v: Phi = exp(-a T),
    Gamma = b (1 - exp(-a T)) / a (3.12.1); C and D unchanged."""
    a, Ts = 3.0, 0.05
    sys = control.ss(
        [[-a]],
        [[2.0, -0.5]],
        [[1.5]],
        [[0.25, 4.0]],
        states=["x"],
        inputs=["v1", "v2_c"],
        outputs=["w"],
        name="first",
    )
    k = lti.LinearController.from_continuous(sys, Ts)
    e = math.exp(-a * Ts)
    np.testing.assert_allclose(k.Phi, [[e]], rtol=1e-13)
    np.testing.assert_allclose(k.Gamma, [[2.0 * (1 - e) / a, -0.5 * (1 - e) / a]], rtol=1e-12)
    np.testing.assert_array_equal(k.C, [[1.5]])
    np.testing.assert_array_equal(k.D, [[0.25, 4.0]])
    assert (k.input_names, k.output_names, k.state_names) == (("v1", "v2_c"), ("w",), ("x",))
    assert k.name == "first" and k.sample_period == Ts
    assert lti.LinearController.from_continuous(sys, Ts, name="other").name == "other"


def test_from_continuous_static_gain():
    sys = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((1, 0)),
        [[1.0, -2.0]],
        inputs=["v1", "v2"],
        outputs=["w"],
        name="static",
    )
    k = lti.LinearController.from_continuous(sys, T)
    assert k.Phi.shape == (0, 0) and k.Gamma.shape == (0, 2) and k.C.shape == (1, 0)
    assert k.state_names == ()
    np.testing.assert_array_equal(k.D, [[1.0, -2.0]])


@pytest.mark.parametrize("bad", [0.0, -0.01, float("nan")])
def test_from_continuous_needs_a_positive_period(bad):
    sys = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(ControllerError, match="must be positive"):
        lti.LinearController.from_continuous(sys, bad)


# ----------------------------------------------------------------- combining


def test_combine_is_block_diagonal():
    k1 = _lc(1, ("a",), ("u1",), seed=1, name="one")
    k2 = _lc(2, ("b", "c"), ("u2", "u3"), seed=2, name="two")
    k = lti.combine(k1, k2)
    assert k.name == "one+two"
    assert lti.combine(k1, k2, name="both").name == "both"
    Z = np.zeros
    np.testing.assert_array_equal(k.Phi, np.block([[k1.Phi, Z((1, 2))], [Z((2, 1)), k2.Phi]]))
    np.testing.assert_array_equal(k.Gamma, np.block([[k1.Gamma, Z((1, 2))], [Z((2, 1)), k2.Gamma]]))
    np.testing.assert_array_equal(k.C, np.block([[k1.C, Z((1, 2))], [Z((2, 1)), k2.C]]))
    np.testing.assert_array_equal(k.D, np.block([[k1.D, Z((1, 2))], [Z((2, 1)), k2.D]]))
    assert k.input_names == ("a", "b", "c") and k.output_names == ("u1", "u2", "u3")
    assert k.state_names == ("z0", "z0", "z1") and k.sample_period == T


def test_combine_rules():
    k1 = _lc(1, ("a",), ("u1",))
    with pytest.raises(ControllerError, match="at least one"):
        lti.combine()
    other_T = lti.LinearController(**{**k1.__dict__, "sample_period": T + 1e-12})
    with pytest.raises(ControllerError, match="share one sample period"):
        lti.combine(k1, other_T.__class__(**{**other_T.__dict__, "output_names": ("u2",)}))
    with pytest.raises(ControllerError, match="same input twice"):
        lti.combine(k1, _lc(1, ("b",), ("u1",)))
    assert lti.combine(k1).output_names == ("u1",)


def test_zero_controller_commands_nothing():
    k = lti.zero_controller(["u1", "u3"], T)
    assert k.output_names == ("u1", "u3") and k.input_names == () and k.state_names == ()
    assert k.Phi.shape == (0, 0) and k.Gamma.shape == (0, 0)  # no state, no input
    assert k.C.shape == (2, 0) and k.D.shape == (2, 0) and k.sample_period == T
    r = loop.simulate(loop.prepare(_STILL, k, 3 * T, initial=_X0))
    np.testing.assert_array_equal(r.commands, 0.0)


# ----------------------------------------------------------------- the thesis's loops


def _design(**kw):
    return SimpleNamespace(**kw)


def test_state_feedback_laws():
    """Gamma_w = -g [theta_dot, theta] (3.5.2) and Gamma_t = -G [phi_dot, phi, psi_dot]
    (4.7.2.1): a static gain, D = -g."""
    lon = lti.longitudinal_lqr(_design(lqr=SimpleNamespace(gain=np.array([[2.0, 3.0]]))), T)
    np.testing.assert_array_equal(lon.D, [[-2.0, -3.0]])
    assert lon.input_names == ("theta_dot", "theta") and lon.output_names == ("Gamma_w",)
    assert lon.Phi.shape == (0, 0) and lon.Gamma.shape == (0, 2) and lon.C.shape == (1, 0)
    assert lon.name == "longitudinal_lqr" and lon.sample_period == T
    lat = lti.lateral_lqr(_design(lqr=SimpleNamespace(gain=np.array([1.0, -4.0, 0.5]))), T)
    np.testing.assert_array_equal(lat.D, [[-1.0, 4.0, -0.5]])
    assert lat.input_names == ("phi_dot", "phi", "psi_dot") and lat.output_names == ("Gamma_t",)


def test_lqr_with_lag_outer_loop_closed_form():
    """3.6: Gamma_w = K0 K1(s) (Omega_c - Omega) - g x with the lag K1 = c / (s + p) + d:
    x_c' = -p x_c + K0 (Omega_c - Omega), Gamma_w = c x_c + d K0 (Omega_c - Omega) - g x."""
    p, cc, d, k0 = 0.5, 0.8, 1.2, -0.3
    lag = control.ss([[-p]], [[1.0]], [[cc]], [[d]])
    design = _design(lag=lag, outer_gain=k0, lqr=SimpleNamespace(gain=np.array([[2.0, 3.0]])))
    k = lti.longitudinal_lqr_outer(design, T)
    e = math.exp(-p * T)
    np.testing.assert_allclose(k.Phi, [[e]], rtol=1e-13)
    np.testing.assert_allclose(
        k.Gamma, [[k0 * (1 - e) / p, -k0 * (1 - e) / p, 0.0, 0.0]], rtol=1e-12, atol=1e-300
    )
    np.testing.assert_allclose(k.C, [[cc]])
    np.testing.assert_allclose(k.D, [[d * k0, -d * k0, -2.0, -3.0]], rtol=1e-15)
    assert k.input_names == ("Omega_c", "Omega", "theta_dot", "theta")
    assert k.output_names == ("Gamma_w",) and k.state_names == ("x_c",)


@pytest.mark.parametrize(
    ("build", "states", "output"),
    [
        (lti.longitudinal_lqg_inner, ("theta_dot", "theta"), "Gamma_w"),
        (lti.lateral_lqg_inner, ("phi_dot", "phi", "psi_dot"), "Gamma_t"),
    ],
)
def test_observer_based_regulator(build, states, output):
    """3.7, 4.8.1: u = -g x_hat, x_hat' = (A - B g - H) x_hat + H y, discretised with
    Phi = expm(Ak T), Gamma = Ak^-1 (Phi - I) H (Ak invertible here)."""
    n = len(states)
    rng = np.random.default_rng(11)
    A = rng.uniform(-2, 2, (n, n))
    B = rng.uniform(-1, 1, (n, 1))
    g = rng.uniform(-1, 1, (1, n))
    H = rng.uniform(0.5, 2, (n, n)) + 3 * np.eye(n)
    reduced = control.ss(A, B, np.eye(n), np.zeros((n, 1)), states=list(states))
    k = build(
        _design(reduced_plant=reduced, lqr=SimpleNamespace(gain=g), kalman=SimpleNamespace(gain=H)),
        T,
    )
    Ak = A - B @ g - H
    Phi = scipy.linalg.expm(Ak * T)
    np.testing.assert_allclose(k.Phi, Phi, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(
        k.Gamma, np.linalg.solve(Ak, (Phi - np.eye(n)) @ H), rtol=1e-9, atol=1e-13
    )
    np.testing.assert_allclose(k.C, -g)
    np.testing.assert_array_equal(k.D, np.zeros((1, n)))
    assert k.input_names == states and k.output_names == (output,)
    assert k.state_names == tuple(f"{s}_hat" for s in states)


def test_complete_compensators_keep_the_design_and_are_named():
    comp = control.ss(
        [[-1.0]],
        [[1.0, 0.0]],
        [[2.0]],
        [[0.0, 0.5]],
        states=["q"],
        inputs=["Omega_c", "theta"],
        outputs=["Gamma_w"],
        name="x",
    )
    k = lti.longitudinal_lqg(_design(compensator=comp), T)
    assert k.name == "longitudinal_lqg"
    np.testing.assert_allclose(k.Phi, [[math.exp(-T)]], rtol=1e-13)
    assert lti.lateral_lqg(_design(compensator=comp), T).name == "lateral_lqg"


# ----------------------------------------------------------------- packing and records


def test_pack_behind_appends_state_and_references():
    z0 = np.array([1.0, 2.0])
    same = lti.pack_behind(None, _STILL, z0, ("s1", "s2"), ("psi_c",))
    assert same[0] is z0 and same[1:] == (("s1", "s2"), ("psi_c",))
    k = _lc(2, ("a", "Omega_c"), ("u1",))
    z, names, refs = lti.pack_behind(k, _STILL, z0, ("s1", "s2"), ("psi_c",))
    np.testing.assert_array_equal(z, [1.0, 2.0] + [0.0] * 6)
    assert names == ("s1", "s2", "z0", "z1") and refs == ("psi_c", "Omega_c")


def test_to_dict_records_the_matrices():
    k = _lc(1, ("a",), ("u1",))
    d = k.to_dict()
    assert d["name"] == "k" and d["sample_period"] == T
    assert (d["inputs"], d["outputs"], d["states"]) == (["a"], ["u1"], ["z0"])
    for key in ("Phi", "Gamma", "C", "D"):
        assert d[key] == getattr(k, key).tolist()
    assert k.bind(_STILL).description == d
