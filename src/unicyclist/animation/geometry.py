"""Where the robot's bodies are: drawn shapes from the parameters, poses from the state.

Pure numpy, no drawing: the HTML page and the videos both place these shapes with these
poses, and the tests check the poses against the simulated state.

Frames and angles follow the equations of motion (thesis appendix 1, A.1-A.3, and
:mod:`unicyclist.mechanics.derive`): the heading frame ``A`` is the ground frame ``N``
turned by the yaw ``psi`` about the vertical; the axle frame ``W`` is ``A`` rolled by
``phi`` about the heading ``A.x`` (a positive roll tilts the top towards ``-A.y``); the
wheel turns by ``chi`` about the axle ``W.y``; the frame ``F`` is ``W`` pitched by
``theta`` about ``W.y`` (a positive pitch leans forward); the turntable ``T`` is ``F``
turned by ``eta`` about ``F.z``. In rotation matrices (columns: a body's axes in ground
coordinates)::

    R_A = Rz(psi)   R_W = R_A Rx(phi)   R_wheel = R_W Ry(chi)
    R_F = R_W Ry(theta)   R_T = R_F Rz(eta)

The contact point is ``C = (x, y, 0)``, the axle ``O = C + r_w W.z``; the frame and the
turntable hang on the axle: the turntable's centre is ``O + l_t F.z``.

Drawn shapes (:class:`Dimensions`, from :class:`~unicyclist.params.Parameters` only):

- wheel: a disc of radius ``r_w``; its width is that of a uniform cylinder of the
  wheel's mass and inertias where one exists (``h^2 = 12 I1_W / m_w - 3 r_w^2``), and
  never under 0.12 ``r_w`` so that it stays visible; four spokes and a red mark on the rim
  show its rotation ``chi``;
- frame: the mast from the axle to the turntable (length ``l_t``) and the fork across the
  wheel, plus a translucent box: the uniform box of the frame's mass and principal inertias
  (sides ``a^2 = 6 (I2 + I3 - I1) / m`` along ``F.x``, ``b^2 = 6 (I1 + I3 - I2) / m`` along
  ``F.y``, ``c^2 = 6 (I1 + I2 - I3) / m`` along ``F.z``, real for every rigid body),
  centred on the frame's centre of mass ``r_f`` above the axle;
- turntable: the uniform disc with the turntable's mass and spin inertia, radius
  ``sqrt(2 I3_T / m_t)``, thickness from its transverse inertia
  (``h^2 = 6 (I1_T + I2_T) / m_t - 3 R^2``, at least 0.08 ``R``); a red sector shows
  its rotation ``eta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unicyclist.errors import AnimationError
from unicyclist.params import Parameters

__all__ = [
    "BODIES",
    "Dimensions",
    "Lines",
    "Mesh",
    "Poses",
    "body_lines",
    "body_meshes",
    "dimensions",
    "frame_roll_pitch",
    "poses",
    "rot_x",
    "rot_y",
    "rot_z",
]

Array = NDArray[np.float64]

BODIES: tuple[str, ...] = ("wheel", "frame", "turntable")
"""The three bodies, in the order of :attr:`Poses.rotation`."""


@dataclass(frozen=True)
class Dimensions:
    """Sizes of the drawn bodies, m (see the module docstring for where they come from)."""

    wheel_radius: float
    wheel_width: float
    frame_box: tuple[float, float, float]
    """Sides of the frame's inertia-equivalent uniform box along F.x, F.y, F.z."""
    frame_com: float
    """Height of the frame's centre of mass above the axle (r_f)."""
    mast: float
    """Length of the frame from the axle to the turntable's centre (l_t)."""
    turntable_radius: float
    turntable_thickness: float

    @property
    def height(self) -> float:
        """Upright height of the drawing's top above the ground."""
        top = max(self.mast + self.turntable_thickness / 2, self.frame_com + self.frame_box[2] / 2)
        return self.wheel_radius + top


def _uniform_box(i1: float, i2: float, i3: float, m: float) -> tuple[float, float, float]:
    """Sides of the uniform box with principal moments i1, i2, i3 and mass m."""
    a2 = 6.0 * (i2 + i3 - i1) / m
    b2 = 6.0 * (i1 + i3 - i2) / m
    c2 = 6.0 * (i1 + i2 - i3) / m
    return tuple(math.sqrt(max(v, 0.0)) for v in (a2, b2, c2))  # type: ignore[return-value]


def dimensions(params: Parameters) -> Dimensions:
    """The drawn sizes of wheel, frame and turntable for a robot.

    Parameters
    ----------
    params : Parameters
        The robot (thesis appendix 3 for the thesis's robot).

    Returns
    -------
    Dimensions
        Wheel radius and width, the frame's box, centre of mass and mast length, the
        turntable's radius and thickness (rules in the module docstring).

    Raises
    ------
    UnicyclistError
        If ``params`` is not a :class:`~unicyclist.params.Parameters`.
    """
    if not isinstance(params, Parameters):
        raise AnimationError(f"params must be a Parameters value, got {type(params).__name__}")
    r = params.r_w
    h_w2 = 12.0 * params.I1_W / params.m_w - 3.0 * r * r
    width = max(math.sqrt(max(h_w2, 0.0)), 0.12 * r)
    box = _uniform_box(params.I1_F, params.I2_F, params.I3_F, params.m_f)
    R = math.sqrt(2.0 * params.I3_T / params.m_t)
    h_t2 = 6.0 * (params.I1_T + params.I2_T) / params.m_t - 3.0 * R * R
    thick = max(math.sqrt(max(h_t2, 0.0)), 0.08 * R)
    return Dimensions(
        wheel_radius=r,
        wheel_width=width,
        frame_box=box,
        frame_com=params.r_f,
        mast=params.l_t,
        turntable_radius=R,
        turntable_thickness=thick,
    )


# ----------------------------------------------------------------------------- rotations


def rot_x(a: ArrayLike) -> Array:
    """Rotation matrices about x by angles ``a`` (shape (..., 3, 3))."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


def rot_y(a: ArrayLike) -> Array:
    """Rotation matrices about y by angles ``a``."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def rot_z(a: ArrayLike) -> Array:
    """Rotation matrices about z by angles ``a``."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


# ----------------------------------------------------------------------------- poses


@dataclass(frozen=True)
class Poses:
    """Poses of the three bodies at k instants (ground coordinates, m)."""

    rotation: Array
    """(k, 3, 3, 3): for each instant and body (:data:`BODIES` order), the rotation whose
    columns are the body's axes; the wheel's turns with chi, the turntable's with eta."""
    origin: Array
    """(k, 3, 3): each body's origin: the axle for wheel and frame, the turntable's centre."""
    contact: Array
    """(k, 3): the wheel's contact point on the ground, (x, y, 0)."""
    heading: Array
    """(k, 3, 3): the heading frame A (yaw only), for the view that turns with the robot."""

    def __len__(self) -> int:
        return int(self.contact.shape[0])

    def place(self, body: str, vertices: ArrayLike) -> Array:
        """Body-frame ``vertices`` (n, 3) in ground coordinates at every instant (k, n, 3)."""
        b = BODIES.index(body)
        v = np.asarray(vertices, float)
        return np.einsum("kij,nj->kni", self.rotation[:, b], v) + self.origin[:, b, None, :]


def poses(
    params: Parameters,
    *,
    theta: ArrayLike,
    phi: ArrayLike,
    psi: ArrayLike,
    chi: ArrayLike,
    eta: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
) -> Poses:
    """Poses of wheel, frame and turntable from the state (angles in rad, positions in m).

    Parameters
    ----------
    params : Parameters
        The robot: its wheel radius ``r_w`` and turntable height ``l_t`` place the bodies.
    theta, phi, psi : array_like
        Pitch, roll and yaw (heading), the thesis's order yaw-roll-pitch (A.1-A.3).
    chi, eta : array_like
        Wheel angle about the axle and turntable angle about the frame's axis.
    x, y : array_like
        The contact point on the ground.

    Returns
    -------
    Poses
        Rotations and origins of each body at each instant, the contact points and the
        heading frame.

    Raises
    ------
    UnicyclistError
        If the arrays differ in length or hold a non-finite value.
    """
    arrs = [np.atleast_1d(np.asarray(v, float)) for v in (theta, phi, psi, chi, eta, x, y)]
    k = arrs[0].shape
    names = ("theta", "phi", "psi", "chi", "eta", "x", "y")
    for name, a in zip(names, arrs, strict=True):
        if a.shape != k or a.ndim != 1:
            raise AnimationError(f"{name} has shape {a.shape}; every state needs shape {k}")
        if not np.all(np.isfinite(a)):
            raise AnimationError(f"{name} holds a non-finite value; cannot place the robot")
    th, ph, ps, ch, et, xx, yy = arrs
    RA = rot_z(ps)
    RW = RA @ rot_x(ph)
    Rwheel = RW @ rot_y(ch)
    RF = RW @ rot_y(th)
    RT = RF @ rot_z(et)
    C = np.stack([xx, yy, np.zeros_like(xx)], -1)
    axle = C + params.r_w * RW[:, :, 2]
    top = axle + params.l_t * RF[:, :, 2]
    return Poses(
        rotation=np.stack([Rwheel, RF, RT], 1),
        origin=np.stack([axle, axle, top], 1),
        contact=C,
        heading=RA,
    )


def frame_roll_pitch(poses_: Poses) -> tuple[Array, Array, Array]:
    """Roll, pitch and heading read back from the frame's drawn axis ``F.z`` and ``F.x``.

    ``F.z`` in heading coordinates is ``(sin theta, -sin phi cos theta, cos phi cos theta)``
    and the heading is the angle of ``A.x`` from ground ``x``.
    """
    RF = poses_.rotation[:, 1]
    RA = poses_.heading
    z_A = np.einsum("kji,kj->ki", RA, RF[:, :, 2])
    pitch = np.arcsin(np.clip(z_A[:, 0], -1.0, 1.0))
    roll = np.arctan2(-z_A[:, 1], z_A[:, 2])
    heading = np.arctan2(RA[:, 1, 0], RA[:, 0, 0])
    return roll, pitch, heading


# ----------------------------------------------------------------------------- meshes


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in a body's own frame, with a colour per triangle."""

    vertices: Array
    """(n, 3) in the body frame, m."""
    faces: NDArray[np.int64]
    """(m, 3) vertex indices."""
    colours: tuple[str, ...]
    """One CSS colour per face."""
    opacity: float = 1.0


@dataclass(frozen=True)
class Lines:
    """Polylines in a body's frame: (n, 3) points, rows of NaN separate the pieces."""

    points: Array
    colour: str
    width: float


def _cylinder(
    radius: float, half: float, axis: int, n: int, colour: str, mark: str | None, mark_span: int
) -> Mesh:
    """A closed cylinder about body axis ``axis`` (1 = y, 2 = z), ``n`` sides; the faces of
    the first ``mark_span`` sides (rim and both caps) coloured ``mark``."""
    ang = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    u, w = radius * np.cos(ang), radius * np.sin(ang)
    rings = []
    for s in (-half, half):
        if axis == 1:  # wheel: circle in the x-z plane, axis y
            rings.append(np.stack([u, np.full(n, s), w], 1))
        else:  # turntable: circle in the x-y plane, axis z
            rings.append(np.stack([u, w, np.full(n, s)], 1))
    centres = np.array(
        [[0.0, -half, 0.0], [0.0, half, 0.0]]
        if axis == 1
        else [[0.0, 0.0, -half], [0.0, 0.0, half]]
    )
    verts = np.vstack([rings[0], rings[1], centres])
    c0, c1 = 2 * n, 2 * n + 1
    faces, cols = [], []
    for i in range(n):
        j = (i + 1) % n
        col = mark if (mark is not None and i < mark_span) else colour
        faces += [(i, j, n + i), (j, n + j, n + i), (c0, j, i), (c1, n + i, n + j)]
        cols += [col] * 4
    return Mesh(vertices=verts, faces=np.array(faces, dtype=np.int64), colours=tuple(cols))


def _box(
    sides: tuple[float, float, float],
    centre: tuple[float, float, float],
    colour: str,
    opacity: float,
) -> Mesh:
    a, b, c = (s / 2 for s in sides)
    cx, cy, cz = centre
    v = np.array(
        [
            [cx + sx * a, cy + sy * b, cz + sz * c]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for sz in (-1, 1)
        ]
    )
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f for q in quads for f in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    return Mesh(
        vertices=v,
        faces=np.array(faces, dtype=np.int64),
        colours=(colour,) * len(faces),
        opacity=opacity,
    )


WHEEL_COLOUR = "#3a3a3a"
FRAME_COLOUR = "#4a78b5"
TURNTABLE_COLOUR = "#c9a227"
MARK_COLOUR = "#d62728"


def body_meshes(dims: Dimensions, *, sides: int = 24) -> dict[str, Mesh]:
    """The solid shapes of each body in its own frame (see the module docstring).

    ``"wheel"`` (origin at the axle, spin axis y, with a red rim segment), ``"frame_box"``
    (translucent, origin at the axle; placed with the frame's pose) and ``"turntable"``
    (origin at its centre, spin axis z, with a red sector).
    """
    r, hw = dims.wheel_radius, dims.wheel_width / 2
    span = max(1, sides // 12)
    wheel = _cylinder(r, hw, 1, sides, WHEEL_COLOUR, MARK_COLOUR, span)
    box = _box(dims.frame_box, (0.0, 0.0, dims.frame_com), FRAME_COLOUR, 0.22)
    table = _cylinder(
        dims.turntable_radius,
        dims.turntable_thickness / 2,
        2,
        sides,
        TURNTABLE_COLOUR,
        MARK_COLOUR,
        max(2, sides // 8),
    )
    return {"wheel": wheel, "frame_box": box, "turntable": table}


def body_lines(dims: Dimensions) -> dict[str, Lines]:
    """Line drawings: wheel spokes (wheel frame) and the frame's mast and fork (frame)."""
    r, hw = dims.wheel_radius, dims.wheel_width / 2
    nan = np.full(3, np.nan)
    spokes = []
    for k in range(4):
        a = k * math.pi / 2
        for s in (-1.02 * hw, 1.02 * hw):
            spokes += [[0.0, s, 0.0], [0.95 * r * math.cos(a), s, 0.95 * r * math.sin(a)], nan]
    fy = hw + 0.25 * r
    fork = min(1.15 * r, dims.mast)  # the fork's crown, where the mast starts
    mast = [
        [0.0, -fy, 0.0],
        [0.0, fy, 0.0],
        nan,  # axle across the fork
        [0.0, -fy, 0.0],
        [0.0, -fy, fork],
        [0.0, fy, fork],
        [0.0, fy, 0.0],
        nan,
        [0.0, 0.0, fork],
        [0.0, 0.0, dims.mast],
        nan,  # mast to the turntable
    ]
    return {
        "spokes": Lines(points=np.array(spokes, float), colour="#e8e8e8", width=3.0),
        "frame": Lines(points=np.array(mast, float), colour=FRAME_COLOUR, width=6.0),
    }
