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
* **Cable-cable clearance** (:func:`cable_clearances`): for every pair of straight cables
  :math:`A_iB_i`, :math:`A_jB_j`, the distance between the two segments (closed form,
  :func:`segment_distances`) less their radii, :math:`(d_i + d_j)/2` (``cable.diameter``
  in the cable file); a negative clearance is a contact. Between two samples the cables
  may pass through each other unseen: where the closest points of the two lines lie inside
  both segments at both samples and the lines' signed distance changes sign, the pair is
  counted as crossed. Cables that share an end point (a common cuff) meet by design and
  are exempt. ``docs/clearance.md`` describes the check and its default diameter.
  A routed cable (``docs/routing.md``) is checked segment by segment
  (:func:`routed_clearances`), and against the limbs with its guides excluded on their own
  link.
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
from ..model.cable_kinds import Cable
from ..model.robot import CableRobot

__all__ = ["INTERFERENCE_TOL", "SHARED_POINT_TOL", "Capsule", "Clearances",
           "anchors_below_floor", "cable_clearances", "cable_segments", "floor_height",
           "interference", "limb_capsules", "limb_geometry", "routed_clearances",
           "segment_distance",
           "segment_distances", "shared_end_pairs", "up_direction"]

#: Geometry closer than this to a capsule's surface does not count as inside [m].
INTERFERENCE_TOL = 1e-3
#: Two cables whose anchors or attachments are closer than this share that point [m].
SHARED_POINT_TOL = 1e-6
#: Lines closer than this [m] have no sign of their distance (coplanar cables).
_SIGN_TOL = 1e-9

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
    link: str = ""  # the link (frame) that carries the geometry


def _capsule_of(obj: pin.GeometryObject, link: str = "") -> Capsule | None:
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
    return Capsule(name=obj.name, joint=int(obj.parentJoint), p0=p0, p1=p1, radius=radius,
                   link=link)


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
    frames = robot.model.frames
    for obj in geom.geometryObjects:
        fid = int(obj.parentFrame)
        link = frames[fid].name if 0 <= fid < len(frames) else ""
        cap = _capsule_of(obj, link)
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
    hits: list[tuple[str, str]] = []
    for j, name in enumerate(robot.cable_names):
        if robot.cables[j].n_points > 2:
            hits.extend((name, cap) for cap in _routed_hits(robot.cables[j], robot.data,
                                                            world))
            continue
        A = robot.anchors[j]
        u = (A - B[j]) / np.linalg.norm(A - B[j])
        own = int(robot.cable_joints[j])
        for cap, w0, w1 in world:
            # on its own link, the cable starts one capsule radius away from B_j
            start = B[j] + cap.radius * u if cap.joint == own else B[j]
            if segment_distance(start, A, w0, w1) < cap.radius - INTERFERENCE_TOL:
                hits.append((name, cap.name))
    return hits


def _routed_hits(cable: Cable, data: pin.Data, world: list) -> list[str]:
    """The capsules a routed cable runs through, segment by segment (docs/routing.md): at
    a guide or the attachment on the capsule's own body, the segment starts one capsule
    radius away from that point; a segment between two points of one body runs along its
    cuff by design and is not tested against that body."""
    P = cable.world_points(data)
    out: list[str] = []
    for k in range(cable.n_points - 1):
        pa, pb = cable.points[k], cable.points[k + 1]
        a, b = P[k], P[k + 1]
        length = float(np.linalg.norm(a - b))
        if length == 0.0:           # two points met (away from home): nothing to cross
            continue
        u = (a - b) / length
        for cap, w0, w1 in world:
            if cap.name in out or (pa.joint == pb.joint == cap.joint):
                continue
            start = b + cap.radius * u if pb.frame is not None and cap.joint == pb.joint \
                else b
            end = a - cap.radius * u if pa.frame is not None and cap.joint == pa.joint \
                else a
            if segment_distance(start, end, w0, w1) < cap.radius - INTERFERENCE_TOL:
                out.append(cap.name)
    return out


def routed_clearances(robot: CableRobot, theta: np.ndarray) -> Clearances:
    """:func:`cable_clearances` for a robot with routed cables: every segment of a cable
    against every segment of another (:func:`cable_clearances` on the segments), the
    pair's clearance the smallest of its segments', crossed when any two of them
    crossed; the pairs that share an anchor or attachment are exempt as for straight
    cables. ``robot`` runs one kinematics pass per sample: give the analysis's own clone.
    """
    theta = np.atleast_2d(np.asarray(theta, float))
    K, m = len(theta), robot.n_cables
    owner = [j for j, c in enumerate(robot.cables) for _ in range(c.n_points - 1)]
    S = len(owner)
    A = np.zeros((K, S, 3))
    B = np.zeros((K, S, 3))
    ends = np.zeros((K, m, 2, 3))
    for i, th in enumerate(theta):
        pin.framesForwardKinematics(robot.model, robot.data, th)
        s = 0
        for j, cab in enumerate(robot.cables):
            P = cab.world_points(robot.data)
            ends[i, j, 0], ends[i, j, 1] = P[0], P[-1]
            n_seg = cab.n_points - 1
            A[i, s:s + n_seg], B[i, s:s + n_seg] = P[:-1], P[1:]
            s += n_seg
    cable_exempt = shared_end_pairs(ends[:, :, 0], ends[:, :, 1])
    seg_exempt = {(a, b) for a in range(S) for b in range(a + 1, S)
                  if owner[a] == owner[b] or (owner[a], owner[b]) in cable_exempt}
    diameter = np.array([robot.config.cables[j].diameter for j in owner])
    seg = cable_clearances(A, B, diameter, seg_exempt)
    pairs = tuple((i, j) for i in range(m) for j in range(i + 1, m))
    clear = np.full((K, len(pairs)), np.inf)
    crossed = np.zeros((K, len(pairs)), dtype=bool)
    for c, (a, b) in enumerate(seg.pairs):
        if seg.exempt[c]:
            continue
        p = pairs.index((owner[a], owner[b]))
        np.minimum(clear[:, p], seg.clearance[:, c], out=clear[:, p])
        crossed[:, p] |= seg.crossed[:, c]
    skip = np.array([p in cable_exempt for p in pairs], dtype=bool)
    return Clearances(pairs=pairs, clearance=clear, crossed=crossed, exempt=skip)


# --------------------------------------------------------------------------------------
# Cable-cable clearance
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Clearances:
    """Cable-cable clearances of K samples, for every pair of cables (:func:`cable_clearances`).

    Attributes:
        pairs: the P pairs (i, j), i < j, of cable indices, in order.
        clearance: (K, P) the distance between the two cables' centre lines less their
            radii [m]; negative: they touch or overlap. ``+inf`` for exempt pairs.
        crossed: (K, P) the cables passed through each other between sample k − 1 and k
            (False at k = 0).
        exempt: (P,) the pair shares an anchor or an attachment (meets by design).
    """

    pairs: tuple[tuple[int, int], ...]
    clearance: np.ndarray
    crossed: np.ndarray
    exempt: np.ndarray

    @property
    def contact(self) -> np.ndarray:
        """(K, P) the pair touches at sample k or crossed since the sample before."""
        return (self.clearance < 0.0) | self.crossed


def cable_segments(robot: CableRobot, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World anchors A (K, m, 3) and attachments B (K, m, 3) of the straight cables at the
    postures theta (K, n) [m]. ``robot`` runs one kinematics pass per sample: give the
    analysis's own clone."""
    theta = np.atleast_2d(np.asarray(theta, float))
    B = np.array([robot.update(th).B for th in theta]).reshape(len(theta), robot.n_cables, 3)
    A = np.broadcast_to(np.asarray(robot.anchors, float), B.shape)
    return A, B


def shared_end_pairs(A: np.ndarray, B: np.ndarray,
                     tol: float = SHARED_POINT_TOL) -> set[tuple[int, int]]:
    """The pairs (i, j) of cables whose anchors or attachments coincide at every sample
    (A, B: (K, m, 3))."""
    m = A.shape[1]
    out = set()
    for i in range(m):
        for j in range(i + 1, m):
            same_a = np.all(np.linalg.norm(A[:, i] - A[:, j], axis=-1) < tol)
            same_b = np.all(np.linalg.norm(B[:, i] - B[:, j], axis=-1) < tol)
            if same_a or same_b:
                out.add((i, j))
    return out


def cable_clearances(A: np.ndarray, B: np.ndarray, diameter: np.ndarray,
                     exempt: set[tuple[int, int]] | None = None) -> Clearances:
    r"""The clearance of every pair of straight cables :math:`A_j B_j` at K samples.

    Args:
        A, B: the cables' end points (K, m, 3) [m], samples in time order.
        diameter: the cables' diameters (m,) [m].
        exempt: pairs (i, j), i < j, not checked (default :func:`shared_end_pairs`).

    The clearance is :math:`\min_{s,t} \|P_i(s) - P_j(t)\| - (d_i + d_j)/2`, the
    distance by :func:`segment_distances` (exact). A pair is *crossed* at sample k when the
    closest points of the two infinite lines lie inside both segments at samples k − 1
    and k and the lines' signed distance
    :math:`(P_j - P_i)\cdot(e_i\times e_j)/\|e_i\times e_j\|` changes sign (the cables passed
    through each other between the samples).
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    K, m, _ = B.shape
    diameter = np.broadcast_to(np.asarray(diameter, float), (m,))
    if exempt is None:
        exempt = shared_end_pairs(A, B)
    pairs = tuple((i, j) for i in range(m) for j in range(i + 1, m))
    P = len(pairs)
    clear = np.full((K, P), np.inf)
    crossed = np.zeros((K, P), dtype=bool)
    skip = np.array([p in exempt for p in pairs], dtype=bool)
    for c, (i, j) in enumerate(pairs):
        if skip[c]:
            continue
        d = segment_distances(B[:, i], A[:, i], B[:, j], A[:, j])
        clear[:, c] = d - 0.5 * (diameter[i] + diameter[j])
        side, inside = _line_side(B[:, i], A[:, i], B[:, j], A[:, j])
        if K > 1:
            flip = (side[1:] * side[:-1] < 0) & inside[1:] & inside[:-1]
            crossed[1:, c] = flip
    return Clearances(pairs=pairs, clearance=clear, crossed=crossed, exempt=skip)


def _line_side(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
               q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sign of the lines' signed distance (-1, 0, 1) and whether the closest points
    of the two lines are inside both segments, per row (..., 3)."""
    d1, d2, r = p1 - p0, q1 - q0, q0 - p0
    n = np.cross(d1, d2)
    nn = np.sqrt(_dot(n, n))
    a, e, b = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2)
    den = a * e - b * b
    ok = nn > 1e-12 * np.sqrt(np.maximum(a * e, 1e-300))  # not parallel
    with np.errstate(divide="ignore", invalid="ignore"):
        signed = np.where(ok, _dot(r, n) / np.where(ok, nn, 1.0), 0.0)
        c, f = _dot(d1, -r), _dot(d2, -r)
        s = np.where(ok, (b * f - c * e) / np.where(ok, den, 1.0), -1.0)
        t = np.where(ok, (a * f - b * c) / np.where(ok, den, 1.0), -1.0)
    side = np.where(np.abs(signed) > _SIGN_TOL, np.sign(signed), 0.0)
    inside = ok & (s >= 0.0) & (s <= 1.0) & (t >= 0.0) & (t <= 1.0)
    return side, inside
