r"""Tensionability along a trajectory (section 3.1 of the paper): ``mbcdr check``.

For each sample of a reference, with :math:`U = M\ddot\theta_d + N` (eq. 12) and
:math:`W = J_c^T` (eq. 16):

* **feasible** and **margin**: the tension margin (:func:`~mbcdr_pin.tension.tension_margins`)
  is the largest :math:`\delta` such that tensions inside
  :math:`[t_{\min} + \delta, t_{\max} - \delta]` produce U; the sample is feasible when it
  is not negative. It is decided exactly, never from a QP status. The report also holds
  the QP's tensions (eq. 20, corrected) and, when infeasible, the least violation
  :math:`\|W T - U\|` of the closest admissible tensions.
* **force closure**: the null space of W holds a strictly positive vector, so that
  internal tension can be raised at will (the tensionability condition).
* **condition number** of W.
* **cable-limb interference**: a cable segment :math:`A_j B_j` passing through a limb.
  Limbs are capsules built from the URDF's collision geometry (a cylinder is a capsule
  of the same radius and length; a box or a mesh becomes the capsule along its longest
  axis whose radius is its smallest half extent). The cable's own attachment point does
  not count: on its own link, only the part of the cable farther than one capsule radius
  from its attachment is tested (a cable that leaves the limb's surface outward never
  meets its limb again, the capsule being convex; one that runs through its own limb
  does).

The report also lists the anchors below the floor (:func:`floor_height`: 5 cm below the
limb's lowest point at home, z = 0 for generated patients), which matters when one layout
with anchors relative to the hip serves a shorter patient.

A sample passes when it is feasible and free of interference; :attr:`CheckReport.ok`
is true when every sample passes and no anchor is below the floor.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .model import CableRobot
from .resources import package_dirs
from .tension import TensionSolver, force_closure, tension_margins
from .trajectory import Reference

#: A sample whose tension margin is above -this [N] is feasible (round-off).
FEASIBILITY_TOL = 1e-9

#: Geometry closer than this to a capsule's surface does not count as inside [m].
INTERFERENCE_TOL = 1e-3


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
    geometry when it has none, as example-robot-data's human)."""
    full = robot.full_model
    geom = None
    for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL):
        try:
            geom = pin.buildGeomFromUrdf(full, str(robot.urdf_path), kind,
                                         package_dirs=package_dirs())
        except Exception:  # geometry that coal cannot read: try the next kind
            geom = None
        if geom is not None and len(geom.geometryObjects):
            break
    if geom is None or not len(geom.geometryObjects):
        return []
    if robot.locked_ids:
        _, geom = pin.buildReducedModel(full, geom, robot.locked_ids, robot.q_ref_full)
    caps = []
    for obj in geom.geometryObjects:
        cap = _capsule_of(obj)
        if cap is not None and cap.radius > 0.0:
            caps.append(cap)
    return caps


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                      q1: np.ndarray) -> np.ndarray:
    """Smallest distances between segments [p0, p1] and [q0, q1], broadcast (..., 3)."""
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



#: The floor lies this far below the limb's lowest point at the home posture [m] (the
#: patient generator puts the heel 5 cm above z = 0 with the leg straight).
FLOOR_CLEARANCE = 0.05


def up_direction(robot: CableRobot) -> np.ndarray:
    """The unit vector against gravity."""
    g = np.asarray(robot.model.gravity.linear, float)
    return -g / np.linalg.norm(g)


def floor_height(robot: CableRobot, capsules: list[Capsule]) -> float:
    """Height of the floor along :func:`up_direction` [m]: :data:`FLOOR_CLEARANCE` below
    the lowest limb surface at the home posture (z = 0 for generated patients)."""
    up = up_direction(robot)
    pin.framesForwardKinematics(robot.model, robot.data, robot.home)
    oMi = robot.data.oMi
    if not capsules:
        return float(robot.data.oMf[robot.model.nframes - 1].translation @ up) - 1.0
    low = min(min(oMi[c.joint].act(c.p0) @ up, oMi[c.joint].act(c.p1) @ up) - c.radius
              for c in capsules)
    return float(low - FLOOR_CLEARANCE)


def anchors_below_floor(robot: CableRobot, capsules: list[Capsule]) -> tuple[str, ...]:
    """The cables whose winch exit point A_j is below the floor."""
    floor = floor_height(robot, capsules)
    up = up_direction(robot)
    return tuple(nm for nm, a in zip(robot.cable_names, robot.anchors) if a @ up < floor)


def interference(robot: CableRobot, theta: np.ndarray,
                 capsules: list[Capsule]) -> list[tuple[str, str]]:
    """The (cable, capsule) pairs that interfere at ``theta``."""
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
            if float(segment_distances(start, A, w0, w1)) < cap.radius - INTERFERENCE_TOL:
                hits.append((name, cap.name))
    return hits


@dataclass(frozen=True)
class CheckReport:
    """Per-sample results of :func:`check_reference` (arrays of K samples)."""

    t: np.ndarray
    feasible: np.ndarray  # bool
    margin: np.ndarray  # tension margin [N] (negative: infeasible)
    force_closure: np.ndarray  # bool
    condition: np.ndarray  # cond(W)
    interference: tuple[tuple[tuple[str, str], ...], ...]
    tensions: np.ndarray  # (K, m) [N]
    residual: np.ndarray  # least violation of W T = U when infeasible [N m]
    cable_names: tuple[str, ...]
    below_floor: tuple[str, ...] = ()  # cables whose anchor is below the floor

    @property
    def passes(self) -> np.ndarray:
        return self.feasible & np.array([not h for h in self.interference], dtype=bool)

    @property
    def ok(self) -> bool:
        return bool(np.all(self.passes)) and not self.below_floor

    @property
    def worst(self) -> int:
        """Index of the worst sample: the smallest margin (infeasible ones first)."""
        return int(np.argmin(self.margin))

    def summary(self) -> dict:
        w = self.worst
        n_int = sum(1 for h in self.interference if h)
        return {
            "samples": int(self.t.size),
            "feasible_samples": int(np.sum(self.feasible)),
            "force_closure_samples": int(np.sum(self.force_closure)),
            "interference_samples": int(n_int),
            "anchors_below_floor": list(self.below_floor),
            "ok": self.ok,
            "worst_margin_n": float(np.min(self.margin)),
            "max_condition": float(np.max(self.condition)),
            "worst_t_s": float(self.t[w]),
            "worst_tensions_n": [float(x) for x in self.tensions[w]],
            "worst_feasible": bool(self.feasible[w]),
            "worst_residual_nm": float(self.residual[w]),
        }

    def to_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        samples = [{"t": float(self.t[k]), "feasible": bool(self.feasible[k]),
                    "margin_n": float(self.margin[k]),
                    "force_closure": bool(self.force_closure[k]),
                    "condition": float(self.condition[k]),
                    "interference": [list(p) for p in self.interference[k]],
                    "tensions_n": [float(x) for x in self.tensions[k]],
                    "residual_nm": float(self.residual[k])} for k in range(self.t.size)]
        path.write_text(json.dumps({"cables": list(self.cable_names),
                                    "summary": self.summary(), "samples": samples}, indent=1))
        return path

    def table(self) -> str:
        """A short human-readable summary and the worst sample."""
        s = self.summary()
        lines = [
            f"samples            {s['samples']}",
            f"feasible           {s['feasible_samples']}/{s['samples']}",
            f"force closure      {s['force_closure_samples']}/{s['samples']}",
            f"interference       {s['interference_samples']} samples",
            "anchors            " + ("above the floor" if not self.below_floor else
                                     "BELOW THE FLOOR: " + ", ".join(self.below_floor)),
            f"worst margin       {s['worst_margin_n']:.2f} N"
            + ("" if s["worst_margin_n"] >= 0 else " (negative: infeasible)"),
            f"max cond(W)        {s['max_condition']:.1f}",
            f"worst sample       t = {s['worst_t_s']:.3f} s, T = "
            + ", ".join(f"{n}={x:.1f}" for n, x in zip(self.cable_names,
                                                       s["worst_tensions_n"])) + " N"
            + ("" if s["worst_feasible"] else
               f" (infeasible, residual {s['worst_residual_nm']:.3g} N m)"),
            "result             " + ("FEASIBLE" if self.ok else "NOT FEASIBLE"),
        ]
        return "\n".join(lines)


def check_reference(robot: CableRobot, reference: Reference, *,
                    capsules: list[Capsule] | None = None,
                    solver: TensionSolver | None = None) -> CheckReport:
    """Tensionability of every sample of ``reference`` (see the module docstring)."""
    if solver is None:
        solver = TensionSolver(robot.n_dof, robot.n_cables, robot.t_min, robot.t_max,
                               method="auto")
    if capsules is None:
        capsules = limb_capsules(robot)
    K = reference.t.size
    # The tension margin decides feasibility exactly (closed form for m - n = 1).
    margin = tension_margins(reference.W, reference.U, robot.t_min, robot.t_max)
    feasible = margin >= -FEASIBILITY_TOL
    closure = np.zeros(K, dtype=bool)
    cond = np.zeros(K)
    residual = np.zeros(K)
    tensions = np.zeros((K, robot.n_cables))
    hits = []
    for k in range(K):
        W, U = reference.W[k], reference.U[k]
        res = solver.solve(W, U)
        residual[k] = res.residual
        tensions[k] = res.T
        closure[k] = force_closure(W)[0]
        cond[k] = np.linalg.cond(W)
        hits.append(tuple(interference(robot, reference.theta[k], capsules)))
    return CheckReport(t=reference.t.copy(), feasible=feasible, margin=margin,
                       force_closure=closure, condition=cond, interference=tuple(hits),
                       tensions=tensions, residual=residual, cable_names=robot.cable_names,
                       below_floor=anchors_below_floor(robot, capsules))
