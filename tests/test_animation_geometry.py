"""The drawn robot against the model's kinematics and the simulated state.

References: thesis appendix 1 (A.1-A.3: frames, yaw-roll-pitch order, contact point) and
appendix 3 (the thesis's robot); the rigid-body moments of a uniform cylinder and box.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from sympy.physics import mechanics as me

from tests.strategies import robots
from unicyclist.animation.geometry import (
    BODIES,
    body_lines,
    body_meshes,
    dimensions,
    frame_roll_pitch,
    poses,
)
from unicyclist.animation.timeline import timeline
from unicyclist.errors import UnicyclistError
from unicyclist.sim import scenarios


def _sympy_frames():
    """The frames of the Kane derivation (A.1-A.3), built independently with sympy."""
    th, ph, ps, et, ch = sp.symbols("theta phi psi eta chi")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (ps, N.z))
    W = A.orientnew("W", "Axis", (ph, A.x))
    Wb = W.orientnew("Wb", "Axis", (ch, W.y))
    F = W.orientnew("F", "Axis", (th, W.y))
    T = F.orientnew("T", "Axis", (et, F.z))
    # columns: each body's axes in ground coordinates
    mats = [sp.lambdify((th, ph, ps, et, ch), N.dcm(B), "numpy") for B in (Wb, F, T, A)]
    return mats


def test_rotations_match_the_kane_frames(thesis):
    mats = _sympy_frames()
    rng = np.random.default_rng(7)
    q = rng.uniform(-3.0, 3.0, size=(20, 5))  # theta, phi, psi, eta, chi
    P = poses(
        thesis,
        theta=q[:, 0],
        phi=q[:, 1],
        psi=q[:, 2],
        eta=q[:, 3],
        chi=q[:, 4],
        x=rng.normal(size=20),
        y=rng.normal(size=20),
    )
    for i in range(20):
        ref = [np.array(m(*q[i]), float) for m in mats]
        for b in range(3):
            np.testing.assert_allclose(P.rotation[i, b], ref[b], atol=1e-13)
        np.testing.assert_allclose(P.heading[i], ref[3], atol=1e-13)


def test_bodies_sit_where_the_model_puts_them(thesis):
    # A.3: the axle is r_w along W.z from the contact point, the turntable l_t along F.z
    th, ph, ps = 0.3, -0.2, 1.1
    P = poses(thesis, theta=th, phi=ph, psi=ps, chi=0.4, eta=2.0, x=1.5, y=-0.5)
    Wz = np.array([math.sin(ps) * math.sin(ph), -math.cos(ps) * math.sin(ph), math.cos(ph)])
    axle = np.array([1.5, -0.5, 0.0]) + thesis.r_w * Wz
    np.testing.assert_allclose(P.origin[0, BODIES.index("wheel")], axle, atol=1e-15)
    Fz = P.rotation[0, BODIES.index("frame"), :, 2]
    np.testing.assert_allclose(P.origin[0, BODIES.index("turntable")], axle + thesis.l_t * Fz)
    assert P.origin[0, 0, 2] == pytest.approx(thesis.r_w * math.cos(ph), abs=1e-15)


def test_lowest_point_of_the_tilted_wheel_is_the_contact_point(thesis):
    P = poses(thesis, theta=0.1, phi=0.35, psi=-0.7, chi=1.3, eta=0.0, x=0.2, y=0.9)
    a = np.linspace(0, 2 * math.pi, 200001)
    rim = thesis.r_w * np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], 1)
    world = P.place("wheel", rim)[0]
    low = world[np.argmin(world[:, 2])]
    assert abs(low[2]) < 1e-11  # touches the ground ...
    np.testing.assert_allclose(low[:2], [0.2, 0.9], atol=1e-5)  # ... at C (rim sampled 6 um apart)


def test_thesis_dimensions(thesis):
    d = dimensions(thesis)
    assert d.wheel_radius == 0.2
    assert d.turntable_radius == pytest.approx(math.sqrt(2 * 0.6 / 24.0))  # uniform disc
    assert d.mast == 0.8 and d.frame_com == 0.45
    a, b, c = d.frame_box
    m = thesis.m_f
    # the uniform box has the frame's principal moments
    assert m * (b * b + c * c) / 12 == pytest.approx(thesis.I1_F)
    assert m * (a * a + c * c) / 12 == pytest.approx(thesis.I2_F)
    assert m * (a * a + b * b) / 12 == pytest.approx(thesis.I3_F)


@given(robots())
def test_dimensions_of_any_robot_are_drawable(robot):
    d = dimensions(robot)
    vals = [
        d.wheel_radius,
        d.wheel_width,
        *d.frame_box,
        d.turntable_radius,
        d.turntable_thickness,
        d.height,
    ]
    assert all(math.isfinite(v) and v >= 0 for v in vals)
    assert d.wheel_width > 0 and d.turntable_thickness > 0 and d.height > d.wheel_radius
    for m in body_meshes(d).values():
        assert np.all(np.isfinite(m.vertices)) and m.faces.max() < len(m.vertices)
        assert len(m.colours) == len(m.faces)
    for ln in body_lines(d).values():
        assert np.isfinite(ln.points).any()


def test_bad_states_are_refused(thesis):
    with pytest.raises(UnicyclistError, match="phi has shape"):
        poses(thesis, theta=[0, 0], phi=[0], psi=[0, 0], chi=[0, 0], eta=[0, 0], x=[0, 0], y=[0, 0])
    with pytest.raises(UnicyclistError, match="x holds a non-finite"):
        poses(thesis, theta=0, phi=0, psi=0, chi=0, eta=0, x=math.nan, y=0)


@pytest.fixture(scope="module")
def ride(thesis, spec):
    """Riding the full nonlinear model through the turn (5 s)."""
    return scenarios.run("ride-turn", thesis, spec, plant="full", duration=5.0)


def test_drawn_robot_follows_the_simulated_state(ride):
    # 25 frames/s on a 100 Hz run: every frame is a sample instant
    tl = timeline(ride, fps=25)
    idx = np.searchsorted(ride.time, tl.time)
    np.testing.assert_allclose(ride.time[idx], tl.time, atol=1e-12)
    C = tl.poses.contact
    np.testing.assert_allclose(C[:, 0], ride.state("x")[idx], atol=1e-9, rtol=0)
    np.testing.assert_allclose(C[:, 1], ride.state("y")[idx], atol=1e-9, rtol=0)
    assert np.all(C[:, 2] == 0)
    roll, pitch, heading = frame_roll_pitch(tl.poses)
    np.testing.assert_allclose(roll, ride.state("phi")[idx], atol=1e-9, rtol=0)
    np.testing.assert_allclose(pitch, ride.state("theta")[idx], atol=1e-9, rtol=0)
    dpsi = np.angle(np.exp(1j * (heading - ride.state("psi")[idx])))
    np.testing.assert_allclose(dpsi, 0.0, atol=1e-9)
    assert np.ptp(ride.state("phi")) > 0.01 and np.ptp(ride.state("psi")) > 0.5  # it moved
    assert np.ptp(ride.state("theta")) > 1e-3
