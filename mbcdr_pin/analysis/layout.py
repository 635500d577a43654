r"""Cable layout design: where to put the winches and the cuffs so that the gait is
tensionable with a margin.

The **tension margin** of a sample is the largest :math:`\delta` such that some tensions
with :math:`t_{\min} + \delta \le T \le t_{\max} - \delta` produce the sample's joint
torques, :math:`W T = U` (eqs. 16, 19, 20). It does not depend on the QP's objective:
it is how far the bounds could be tightened before the sample becomes infeasible, and it
is negative when the sample is infeasible. For one degree of redundancy (m − n = 1),
:math:`T = T_p + \lambda \nu` and the margin is the maximum over :math:`\lambda` of a
concave piecewise-linear function, found exactly at the crossing of two of its lines.

:func:`design_layout` searches anchors (relative to the first joint's frame) and attachment
points (fractions along segments, or fixed frames; the leg's patterns are in
:mod:`~mbcdr_pin.analysis.leg_layout`) for the largest
worst-case margin over a reference cycle, subject to: no cable-limb interference, every
anchor away from the limb's swept volume and the trunk, and above the floor. The search is
seeded and deterministic: random sampling, then Nelder-Mead refinement of the best
candidates, with the margin computed for the whole cycle at once (vectorised).
``demos/design_layout.py`` runs it and writes ``cables.yaml``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from ..model.robot import CableRobot
from ..plan.reference import Reference
from ..tension import tension_margins
from .geometry import INTERFERENCE_TOL, Capsule, floor_height, limb_capsules, up_direction


@dataclass(frozen=True)
class Site:
    """A place where a cable can attach: a link and how the point is chosen.

    ``kind`` is ``"along"`` (a fraction along the segment, on its front (+x of the link
    frame) or back (-x) surface) or ``"point"`` (a fixed point in the link frame, such as
    the origin of a marker frame).
    """

    name: str
    link: str
    kind: str
    side: float = 0.0  # +1 front, -1 back (kind "along")
    along_range: tuple[float, float] = (0.2, 0.85)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)  # kind "point"


@dataclass
class _Kinematics:
    """Per-sample link placements and masked joint Jacobians along a reference."""

    R: dict[str, np.ndarray]  # link -> (K, 3, 3)
    p: dict[str, np.ndarray]  # link -> (K, 3)
    J: dict[str, np.ndarray]  # link -> (K, 6, n), columns of non-supporting joints zero
    distal: dict[str, np.ndarray]  # link -> distal point in the link frame
    radius: dict[str, float]  # link -> capsule radius
    joint: dict[str, int]
    capsules: list[Capsule]
    cap_world: list[tuple[np.ndarray, np.ndarray]]  # (K, 3) endpoints per capsule


def _kinematics(robot: CableRobot, reference: Reference, links: Sequence[str]) -> _Kinematics:
    model, data = robot.model, robot.model.createData()  # this analysis's own data
    K = reference.t.size
    caps = limb_capsules(robot)
    R, p, J, distal, radius, joint = {}, {}, {}, {}, {}, {}
    fids = {ln: model.getFrameId(ln) for ln in links}
    for ln, fid in fids.items():
        R[ln] = np.zeros((K, 3, 3))
        p[ln] = np.zeros((K, 3))
        J[ln] = np.zeros((K, 6, robot.n_dof))
        fr = model.frames[fid]
        joint[ln] = int(fr.parentJoint)
        try:
            distal[ln] = robot.distal_point(ln)
        except Exception:
            distal[ln] = np.zeros(3)
        own = [c.radius for c in caps if c.joint == fr.parentJoint]
        radius[ln] = max(own) if own else 0.0
    mask = {}
    for ln in links:
        msk = np.zeros(robot.n_dof)
        for k in model.supports[joint[ln]]:
            if k > 0:
                msk[model.joints[k].idx_v] = 1.0
        mask[ln] = msk
    cap_world = [(np.zeros((K, 3)), np.zeros((K, 3))) for _ in caps]
    for k in range(K):
        pin.computeJointJacobians(model, data, reference.theta[k])
        pin.updateFramePlacements(model, data)
        for ln, fid in fids.items():
            M = data.oMf[fid]
            R[ln][k] = M.rotation
            p[ln][k] = M.translation
            J[ln][k] = data.J.reshape(6, -1) * mask[ln]  # eigenpy: 1-D when n = 1
        for i, c in enumerate(caps):
            Mi = data.oMi[c.joint]
            cap_world[i][0][k] = Mi.act(c.p0)
            cap_world[i][1][k] = Mi.act(c.p1)
    return _Kinematics(R=R, p=p, J=J, distal=distal, radius=radius, joint=joint,
                       capsules=caps, cap_world=cap_world)


# --------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LayoutBounds:
    """Where winches may go, relative to the origin frame, in the plane of motion [m]."""

    x: tuple[float, float] = (-1.2, 1.2)
    z: tuple[float, float] = (-0.95, 0.9)  # bounded below by the floor too
    floor_clearance: float = 0.05  # anchors at least this high above the floor [m]
    limb_clearance: float = 0.10  # anchors at least this far from any limb surface [m]
    trunk_half_depth: float = 0.25  # above the origin, |x| must exceed this (the trunk) [m]
    cuff: float = 0.01  # cuff thickness: attachment points sit this far outside the skin


@dataclass
class LayoutResult:
    """The best layout found, and the numbers behind it."""

    sites: tuple[Site, ...]
    anchors: np.ndarray  # (m, 3) relative to the origin frame [m]
    along: np.ndarray  # (m,) fraction along the segment (NaN for frame sites)
    worst_margin: float  # [N]
    mean_margin: float  # [N]
    interference: int  # (cable, sample) pairs that interfere
    attachments: list[dict] = field(default_factory=list)  # for cables.yaml
    evaluations: int = 0


class LayoutSearch:
    """Evaluates candidate layouts on a fixed reference (vectorised over the cycle)."""

    def __init__(self, robot: CableRobot, reference: Reference, sites: Sequence[Site], *,
                 origin_frame: str | None = None, bounds: LayoutBounds = LayoutBounds(),
                 standoff: dict[str, float] | None = None) -> None:
        origin_frame = robot.joint_names[0] if origin_frame is None else origin_frame
        self.robot = robot
        self.ref = reference
        self.sites = tuple(sites)
        self.bounds = bounds
        self.kin = _kinematics(robot, reference, sorted({s.link for s in sites}))
        self.origin = robot.frame_position(origin_frame, robot.home)
        # The plane's directions: up against gravity, forward where the first joint
        # moves the last one; anchors are (forward, up) offsets from the origin frame.
        self.up = up_direction(robot)
        bent = robot.home.copy()
        bent[0] += 0.1
        last = robot.joint_names[-1]
        fwd = robot.frame_position(last, bent) - robot.frame_position(last, robot.home)
        fwd -= (fwd @ self.up) * self.up
        self.forward = fwd / np.linalg.norm(fwd)
        floor = floor_height(robot, self.kin.capsules)
        self.floor = -np.inf if floor is None else floor
        self.m = len(self.sites)
        self.t_min, self.t_max = robot.t_min[:self.m], robot.t_max[:self.m]
        self.evaluations = 0
        # distance of "along" attachments from the segment axis: the limb's radius plus
        # the cuff, or a common value shared by several patients
        self.standoff = standoff if standoff is not None else {
            ln: r + bounds.cuff for ln, r in self.kin.radius.items()}

    # points ---------------------------------------------------------------------------
    def attachment_local(self, site: Site, along: float) -> np.ndarray:
        if site.kind == "point":
            return np.asarray(site.point, float)
        r = self.standoff[site.link]
        return along * self.kin.distal[site.link] + np.array([site.side * r, 0.0, 0.0])

    def attachment_spec(self, site: Site, along: float) -> dict:
        if site.kind == "point":
            return {"link": site.link, "point": [float(v) for v in site.point]}
        r = self.standoff[site.link]
        return {"link": site.link, "along": float(along),
                "offset": [float(site.side * r), 0.0, 0.0]}

    # evaluation -----------------------------------------------------------------------
    def evaluate(self, anchors_rel: np.ndarray, along: np.ndarray) -> tuple[float, float, int]:
        """(worst margin, mean margin, interference count) of a candidate."""
        self.evaluations += 1
        K, n = self.ref.t.size, self.robot.n_dof
        W = np.zeros((K, n, self.m))
        hits = 0
        caps = self.kin.capsules
        for j, site in enumerate(self.sites):
            A = self.origin + anchors_rel[j]
            b = self.attachment_local(site, along[j])
            B = np.einsum("kab,b->ka", self.kin.R[site.link], b) + self.kin.p[site.link]
            D = A - B
            rho = np.linalg.norm(D, axis=1)
            u = D / rho[:, None]
            L = np.concatenate([u, np.cross(B, u)], axis=1)  # (K, 6)
            W[:, :, j] = np.einsum("ka,kan->kn", L, self.kin.J[site.link])
            own = self.kin.joint[site.link]
            for c, (w0, w1) in zip(caps, self.kin.cap_world):
                start = B + c.radius * u if c.joint == own else B  # as in check.interference
                d = _segment_distances(start, np.broadcast_to(A, B.shape), w0, w1)
                hits += int(np.sum(d < c.radius - INTERFERENCE_TOL))
        margins = tension_margins(W, self.ref.U, self.t_min, self.t_max)
        return float(np.min(margins)), float(np.mean(margins)), hits

    def anchor_violation(self, anchors_rel: np.ndarray) -> float:
        """How far [m] the anchors are from the allowed region (0 when allowed)."""
        bd = self.bounds
        v = 0.0
        for a in anchors_rel:
            x, z = a @ self.forward, a @ self.up
            v += max(0.0, bd.x[0] - x) + max(0.0, x - bd.x[1])
            zmin = max(bd.z[0], self.floor - self.origin @ self.up + bd.floor_clearance)
            v += max(0.0, zmin - z) + max(0.0, z - bd.z[1])
            if z > -0.1:  # beside the trunk and pelvis
                v += max(0.0, bd.trunk_half_depth - abs(x))
            A = self.origin + a
            for c, (w0, w1) in zip(self.kin.capsules, self.kin.cap_world):
                d = np.min(_segment_distances(np.broadcast_to(A, w0.shape),
                                             np.broadcast_to(A, w0.shape), w0, w1))
                v += max(0.0, c.radius + bd.limb_clearance - d)
        return v


class MultiSearch:
    """One layout evaluated on several patients: the worst over all of them counts."""

    def __init__(self, cases: Sequence[tuple[CableRobot, Reference]], sites: Sequence[Site],
                 *, origin_frame: str | None = None,
                 bounds: LayoutBounds = LayoutBounds()) -> None:
        first = [LayoutSearch(r, ref, sites, origin_frame=origin_frame, bounds=bounds)
                 for r, ref in cases]
        # one absolute standoff for every patient: the largest limb radius plus the cuff
        standoff = {ln: max(s.kin.radius[ln] for s in first) + bounds.cuff
                    for ln in first[0].kin.radius}
        for s in first:
            s.standoff = standoff
        self.searches = first
        self.sites = first[0].sites
        self.m = first[0].m
        self.bounds = bounds

    @property
    def evaluations(self) -> int:
        return sum(s.evaluations for s in self.searches)

    def evaluate(self, anchors_rel: np.ndarray, along: np.ndarray) -> tuple[float, float, int]:
        vals = [s.evaluate(anchors_rel, along) for s in self.searches]
        return (min(v[0] for v in vals), min(v[1] for v in vals), sum(v[2] for v in vals))

    def anchor_violation(self, anchors_rel: np.ndarray) -> float:
        return sum(s.anchor_violation(anchors_rel) for s in self.searches)

    def score(self, anchors_rel: np.ndarray, along: np.ndarray) -> float:
        """To maximise: the worst margin, a little of the mean, minus penalties."""
        worst, mean, hits = self.evaluate(anchors_rel, along)
        pen = 200.0 * self.anchor_violation(anchors_rel) + 5.0 * hits
        if not np.isfinite(worst):
            worst = -1e3
        return worst + 0.05 * mean - pen

    def attachment_spec(self, site: Site, along: float) -> dict:
        return self.searches[0].attachment_spec(site, along)

    @property
    def forward(self) -> np.ndarray:
        return self.searches[0].forward

    @property
    def up(self) -> np.ndarray:
        return self.searches[0].up


def design_layout(robot: CableRobot, reference: Reference, *,
                  patients: Sequence[tuple[CableRobot, Reference]] = (),
                  patterns: Sequence[Sequence[Site]] | None = None,
                  bounds: LayoutBounds = LayoutBounds(), samples: int = 1500,
                  refine: int = 3, seed: int = 0, origin_frame: str | None = None,
                  progress: bool = False) -> LayoutResult:
    """Search the layout with the largest worst-case tension margin over the reference.

    Args:
        robot: the robot (its cables' bounds are used; its anchors are not).
        reference: the cycle to make tensionable (its U and theta are used).
        patients: more (robot, reference) pairs that the same layout must serve (other
            patients); the worst margin over all of them is maximised, and the cuffs'
            standoff from the limb axis is the largest limb radius plus the cuff.
        patterns: the attachment site patterns to try (default :func:`default_sites`).
        bounds: where anchors may go.
        samples: random candidates per pattern.
        refine: how many of the best candidates Nelder-Mead refines.
        seed: the random seed (the search is deterministic for a given seed).
    """
    rng = np.random.default_rng(seed)
    origin_frame = robot.joint_names[0] if origin_frame is None else origin_frame
    if patterns is None:
        from .leg_layout import default_sites

        patterns = default_sites()
    patterns = list(patterns)
    best: list[tuple[float, int, np.ndarray]] = []
    searches = []
    cases = [(robot, reference), *patients]
    for ip, sites in enumerate(patterns):
        search = MultiSearch(cases, sites, origin_frame=origin_frame, bounds=bounds)
        searches.append(search)
        m = search.m
        for _ in range(samples):
            x = _random_candidate(rng, search, m)
            best.append((search.score(*_unpack(x, search)), ip, x))
        if progress:
            print(f"  pattern {ip + 1}/{len(patterns)} "
                  f"({', '.join(s.name for s in sites)}): best so far "
                  f"{max(b[0] for b in best):.2f}", flush=True)
    best.sort(key=lambda b: -b[0])
    results = []
    for _, ip, x in best[:refine]:
        search = searches[ip]

        def neg(v: np.ndarray, search: MultiSearch = search) -> float:
            return -search.score(*_unpack(v, search))

        res = minimize(neg, x, method="Nelder-Mead",
                       options={"maxfev": 1500, "xatol": 1e-4, "fatol": 1e-3})
        results.append((-res.fun, ip, res.x))
    results.sort(key=lambda r: -r[0])
    _, ip, x = results[0]
    search = searches[ip]
    anchors, along = _unpack(x, search)
    worst, mean, hits = search.evaluate(anchors, along)
    return LayoutResult(
        sites=search.sites, anchors=anchors, along=along, worst_margin=worst,
        mean_margin=mean, interference=hits,
        attachments=[search.attachment_spec(s, a) for s, a in zip(search.sites, along)],
        evaluations=sum(s.evaluations for s in searches))


def _random_candidate(rng: np.random.Generator, search: MultiSearch, m: int) -> np.ndarray:
    """Anchors drawn uniformly in the allowed region (rejection sampling, per anchor)."""
    bd = search.bounds
    zlo = max([bd.z[0]] + [s.floor - s.origin @ s.up + bd.floor_clearance
                           for s in search.searches])
    ax, az = np.zeros(m), np.zeros(m)
    for j in range(m):
        for _ in range(200):
            x, z = rng.uniform(*bd.x), rng.uniform(zlo, bd.z[1])
            if search.anchor_violation((x * search.forward + z * search.up)[None, :]) == 0.0:
                break
        ax[j], az[j] = x, z
    al = np.array([rng.uniform(*s.along_range) for s in search.sites])
    return np.concatenate([ax, az, al])


def _unpack(x: np.ndarray, search: MultiSearch) -> tuple[np.ndarray, np.ndarray]:
    m = search.m
    anchors = np.outer(x[:m], search.forward) + np.outer(x[m:2 * m], search.up)
    along = np.array([np.clip(a, *s.along_range) if s.kind == "along" else np.nan
                      for a, s in zip(x[2 * m:], search.sites)])
    return anchors, along


def _segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                      q1: np.ndarray) -> np.ndarray:
    """Smallest distances between segments [p0, p1] and [q0, q1], broadcast (..., 3).

    The batched form of :func:`~mbcdr_pin.analysis.geometry.segment_distance` (coal), for
    the search's thousands of candidates; a test checks the two agree.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    b = np.sum(d1 * d2, -1)
    a_s = np.maximum(a, 1e-18)
    e_s = np.maximum(e, 1e-18)
    den = a * e - b * b
    s = np.where(den > 1e-18, np.clip((b * f - c * e) / np.maximum(den, 1e-18), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0, 1), np.where(t > 1, np.clip((b - c) / a_s, 0, 1),
                                                          s))
    t = np.clip(t, 0, 1)
    s = np.where(a <= 1e-18, 0.0, s)
    t = np.where(a <= 1e-18, np.clip(f / e_s, 0, 1), t)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.linalg.norm(diff, axis=-1)
