r"""Geometry of a layout: the limbs as capsules, cable-limb interference, the floor.

* **Capsules** from the URDF's collision geometry (its visual geometry when it has none):
  a cylinder is a capsule of the same radius and length; a box or a mesh becomes the
  capsule along its longest axis whose radius is its smallest half extent.
* **Interference**: a cable segment :math:`A_j B_j` closer to a capsule's axis than its
  radius. Distances come from coal (installed with Pinocchio): each segment is a
  zero-radius ``coal.Capsule``. The cable's own attachment point does not count: on its
  own link, only the part of the cable farther than one capsule radius from its
  attachment is tested (a cable that leaves the limb's surface outward never meets its
  limb again, the capsule being convex; one that runs through its own limb does).
* **Floor**: only where the cable file sets ``floor:`` (a height along the up direction,
  or ``auto``: :data:`~mbcdr_pin.config.sections.FLOOR_CLEARANCE` below the lowest limb
  surface at home).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..config.resources import package_dirs
from ..config.sections import FLOOR_CLEARANCE
from ..model.robot import CableRobot

__all__ = ["INTERFERENCE_TOL", "Capsule", "anchors_below_floor", "floor_height",
           "interference", "limb_capsules", "limb_geometry", "segment_distance",
           "segment_distances", "up_direction"]

#: Geometry closer than this to a capsule's surface does not count as inside [m].
INTERFERENCE_TOL = 1e-3

_EZ = np.array([0.0, 0.0, 1.0])
_REQUEST = coal.DistanceRequest()


@dataclass(frozen=True)
class Capsule:
    """A limb as a capsule: axis from ``p0`` to ``p1`` in its joint's frame [m]."""

    name: str
    joint: int
    p0: np.ndarray
    p1: np.ndarray
    radius: float


def _capsule_of(obj: pin.GeometryObject) -> Capsule | None:
    geom = obj.geometry
    kind = type(geom).__name__
    if kind in ("Cylinder", "Capsule"):
        half = np.array([0.0, 0.0, float(geom.halfLength)])
        radius, centre, axis_local = float(geom.radius), np.zeros(3), half
    else:
        if kind == "Box":
            half_sides = np.asarray(geom.halfSide, float)
            centre = np.zeros(3)
        elif hasattr(geom, "aabb_local"):
            geom.computeLocalAABB()
            box = geom.aabb_local
            lo, hi = np.asarray(box.min_, float), np.asarray(box.max_, float)
            half_sides, centre = (hi - lo) / 2.0, (hi + lo) / 2.0
        else:
            return None
        if kind == "Sphere":
            return None
        k = int(np.argmax(half_sides))
        radius = float(np.min(np.delete(half_sides, k)))
        axis_local = np.zeros(3)
        axis_local[k] = half_sides[k] - radius  # caps end at the box's faces
    M = obj.placement
    p0 = M.act(centre - axis_local)
    p1 = M.act(centre + axis_local)
    return Capsule(name=obj.name, joint=int(obj.parentJoint), p0=p0, p1=p1, radius=radius)


def limb_capsules(robot: CableRobot) -> list[Capsule]:
    """Capsules of the robot's links from the URDF's collision geometry (its visual
    geometry when it has none, as example-robot-data's human); ``[]`` when the URDF has
    no usable geometry (see :func:`limb_geometry` for why)."""
    return limb_geometry(robot)[0]


def limb_geometry(robot: CableRobot) -> tuple[list[Capsule], str | None]:
    """The capsules of :func:`limb_capsules`, and why there are none (or ``None``)."""
    full = robot.full_model
    geom = None
    why = "the URDF has no collision or visual geometry"
    for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL):
        try:
            geom = pin.buildGeomFromUrdf(full, str(robot.urdf_path), kind,
                                         package_dirs=package_dirs())
        except Exception as exc:  # noqa: BLE001 - geometry coal cannot read: the next kind
            geom = None
            why = f"its geometry cannot be read ({' '.join(str(exc).split())[:100]})"
        if geom is not None and len(geom.geometryObjects):
            break
    if geom is None or not len(geom.geometryObjects):
        return [], why
    if robot.locked_ids:
        _, geom = pin.buildReducedModel(full, geom, robot.locked_ids, robot.q_ref_full)
    caps = []
    for obj in geom.geometryObjects:
        cap = _capsule_of(obj)
        if cap is not None and cap.radius > 0.0:
            caps.append(cap)
    return caps, None if caps else "no link geometry makes a capsule (spheres only?)"


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                     q1: np.ndarray) -> float:
    """The smallest distance between the segments [p0, p1] and [q0, q1] [m], by coal."""
    return float(coal.distance(*_segment(p0, p1), *_segment(q0, q1), _REQUEST,
                               coal.DistanceResult()))


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                      q1: np.ndarray) -> np.ndarray:
    """Smallest distances between segments [p0, p1] and [q0, q1], broadcast (..., 3) [m].

    The batched form of :func:`segment_distance` (coal), for the design's thousands of
    candidates and samples at once (the closest points of the two lines, clamped to the
    segments, then re-projected; degenerate segments are points); a test checks the two
    agree.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = _dot(d1, d1), _dot(d2, d2)
    b, c, f = _dot(d1, d2), _dot(d1, r), _dot(d2, r)
    a, b, c, e, f = np.broadcast_arrays(a, b, c, e, f)
    a_s = np.maximum(a, 1e-18)
    e_s = np.maximum(e, 1e-18)
    den = a * e - b * b
    # the closest points of the two lines (s = 0 for parallel ones), then clamped
    s = np.where(den > 1e-18, np.clip((b * f - c * e) / np.maximum(den, 1e-18), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0, 1), np.where(t > 1, np.clip((b - c) / a_s, 0, 1),
                                                          s))
    t = np.clip(t, 0, 1)
    point_q = e <= 1e-18  # [q0, q1] is a point: the closest point of [p0, p1] to it
    if point_q.any():
        s = np.where(point_q, np.clip(-c / a_s, 0, 1), s)
        t = np.where(point_q, 0.0, t)
    point_p = a <= 1e-18  # [p0, p1] is a point
    if point_p.any():
        s = np.where(point_p, 0.0, s)
        t = np.where(point_p, np.clip(f / e_s, 0, 1), t)
    diff = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt(_dot(diff, diff))


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", x, y)


def _segment(p0: np.ndarray, p1: np.ndarray) -> tuple[coal.Capsule, coal.Transform3s]:
    """A segment as a zero-radius coal capsule (its axis is z) and its placement."""
    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.linalg.norm(d))
    R = np.eye(3) if length < 1e-12 else \
        pin.Quaternion.FromTwoVectors(_EZ, d / length).toRotationMatrix()
    return coal.Capsule(0.0, length), coal.Transform3s(R, 0.5 * (np.asarray(p0, float) + p1))


def up_direction(robot: CableRobot) -> np.ndarray:
    """The unit vector against gravity (zeros in zero gravity)."""
    g = np.asarray(robot.model.gravity.linear, float)
    norm = float(np.linalg.norm(g))
    return -g / norm if norm > 0.0 else np.zeros(3)


def floor_height(robot: CableRobot, capsules: list[Capsule]) -> float | None:
    """Height of the floor along :func:`up_direction` [m], or ``None`` without ``floor:``.

    ``floor: auto`` is :data:`FLOOR_CLEARANCE` below the lowest limb surface at home (z =
    0 for generated patients); a number is the height itself.
    """
    floor = robot.config.floor
    if floor is None:
        return None
    if floor != "auto":
        return float(floor)
    up = up_direction(robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.home)
    if not capsules:
        return float(min(data.oMf[f].translation @ up for f in range(robot.model.nframes))
                     - FLOOR_CLEARANCE)
    low = min(min(data.oMi[c.joint].act(c.p0) @ up, data.oMi[c.joint].act(c.p1) @ up)
              - c.radius for c in capsules)
    return float(low - FLOOR_CLEARANCE)


def anchors_below_floor(robot: CableRobot, capsules: list[Capsule]) -> tuple[str, ...]:
    """The cables whose winch exit point A_j is below the floor (none without a floor)."""
    floor = floor_height(robot, capsules)
    if floor is None:
        return ()
    up = up_direction(robot)
    return tuple(nm for nm, a in zip(robot.cable_names, robot.anchors, strict=True)
                 if a @ up < floor)


def interference(robot: CableRobot, theta: np.ndarray,
                 capsules: list[Capsule]) -> list[tuple[str, str]]:
    """The (cable, capsule) pairs that interfere at ``theta``.

    ``robot`` runs one kinematics pass: give the analysis's own clone.
    """
    st = robot.update(theta)
    B = st.B.copy()
    oMi = robot.data.oMi
    world = [(c, oMi[c.joint].act(c.p0), oMi[c.joint].act(c.p1)) for c in capsules]
    hits = []
    for j, name in enumerate(robot.cable_names):
        A = robot.anchors[j]
        u = (A - B[j]) / np.linalg.norm(A - B[j])
        own = int(robot.cable_joints[j])
        for cap, w0, w1 in world:
            # on its own link, the cable starts one capsule radius away from B_j
            start = B[j] + cap.radius * u if cap.joint == own else B[j]
            if segment_distance(start, A, w0, w1) < cap.radius - INTERFERENCE_TOL:
                hits.append((name, cap.name))
    return hits
