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
* **cable-limb interference** (:func:`~mbcdr_pin.analysis.geometry.interference`).
* **cable-cable clearance** (:func:`~mbcdr_pin.analysis.geometry.cable_clearances`): the
  distance between every pair of straight cables less their radii (``cable.diameter``);
  a pair *touches* at a sample where it is negative, or where the two cables passed
  through each other since the sample before.

Where the cable file sets ``floor:``, the report also lists the anchors below the floor,
which matters when one layout with anchors relative to the hip serves a shorter patient.

A sample passes when it is feasible, free of interference and no two cables touch;
:attr:`CheckReport.ok` is true when every sample passes and no anchor is below the floor.
:meth:`CheckReport.causes` names what fails: the cable and the link, or the two cables,
with the first time and the number of samples. The worst sample's tensions are the ones
that give it its margin (:func:`~mbcdr_pin.tension.margins.margin_tensions`), not the
QP's (whose objective is another).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.robot import CableRobot
from ..plan.reference import Reference
from ..tension import TensionSolver, force_closure, tension_margins
from ..tension.margins import margin_tensions
from .geometry import (
    Capsule,
    Clearances,
    anchors_below_floor,
    cable_clearances,
    cable_segments,
    interference,
    limb_geometry,
    routed_clearances,
)

__all__ = ["FEASIBILITY_TOL", "CheckReport", "Contact", "Interference", "check_reference"]

#: A sample whose tension margin is above -this [N] is feasible (round-off).
FEASIBILITY_TOL = 1e-9


@dataclass(frozen=True)
class Interference:
    """A cable that runs through a limb: where, first when, and for how many samples."""

    cable: str
    link: str  # the link that carries the capsule (its geometry's name when unknown)
    first_t: float  # [s]
    samples: int

    def words(self) -> str:
        return (f"cable {self.cable} runs through {self.link} at t = {self.first_t:.3f} s "
                f"({self.samples} samples)")


@dataclass(frozen=True)
class Contact:
    """Two cables that touch or cross: first when, for how many samples, how close."""

    cables: tuple[str, str]
    first_t: float  # [s]
    samples: int
    clearance: float  # the smallest clearance over the task [m] (negative: overlap)
    crossed: int  # samples at which they had passed through each other

    def words(self) -> str:
        how = "touch" if self.clearance < 0.0 else "cross"
        extra = f", cross between samples {self.crossed} times" if self.crossed else ""
        return (f"cables {self.cables[0]} and {self.cables[1]} {how} at t = "
                f"{self.first_t:.3f} s ({self.samples} samples, clearance down to "
                f"{1e3 * self.clearance:.1f} mm{extra})")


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
    has_floor: bool = False  # whether the cable file sets a floor
    theta: np.ndarray | None = None  # (K, n) joint angles of the samples [rad]
    geometry_note: str | None = None  # why interference could not be checked
    joint_names: tuple[str, ...] = ()
    clearances: Clearances | None = None  # cable-cable clearances (K, pairs)
    links: dict[str, str] | None = None  # capsule name -> its link
    worst_tensions: np.ndarray | None = None  # the worst sample's margin tensions (m,) [N]

    @property
    def contact(self) -> np.ndarray:
        """(K,) whether two cables touch (or crossed since the sample before)."""
        if self.clearances is None or not self.clearances.pairs:
            return np.zeros(self.t.size, dtype=bool)
        return np.asarray(self.clearances.contact.any(axis=1), dtype=bool)

    @property
    def passes(self) -> np.ndarray:
        return self.feasible & np.array([not h for h in self.interference], dtype=bool) \
            & ~self.contact

    def interferences(self) -> list[Interference]:
        """Each interfering (cable, link) pair, by first time."""
        first: dict[tuple[str, str], list[int]] = {}
        links = self.links or {}
        for k, hits in enumerate(self.interference):
            for key in {(cab, links.get(cap, cap)) for cab, cap in hits}:
                first.setdefault(key, [k, 0])
                first[key][1] += 1
        out = [Interference(c, ln, float(self.t[k]), n) for (c, ln), (k, n) in first.items()]
        return sorted(out, key=lambda e: (e.first_t, e.cable, e.link))

    def contacts(self) -> list[Contact]:
        """Each pair of cables that touches or crosses, by first time."""
        cl = self.clearances
        if cl is None:
            return []
        out = []
        for c, (i, j) in enumerate(cl.pairs):
            hit = cl.contact[:, c]
            if not hit.any():
                continue
            k = int(np.argmax(hit))
            out.append(Contact((self.cable_names[i], self.cable_names[j]), float(self.t[k]),
                               int(hit.sum()), float(np.min(cl.clearance[:, c])),
                               int(cl.crossed[:, c].sum())))
        return sorted(out, key=lambda e: (e.first_t, e.cables))

    def closest(self) -> tuple[tuple[str, str], float, float] | None:
        """The closest pair of cables, its smallest clearance [m] and when [s]; ``None``
        with fewer than two cables checked."""
        cl = self.clearances
        if cl is None or not cl.pairs or np.all(cl.exempt):
            return None
        k, c = np.unravel_index(int(np.argmin(cl.clearance)), cl.clearance.shape)
        i, j = cl.pairs[c]
        return ((self.cable_names[i], self.cable_names[j]), float(cl.clearance[k, c]),
                float(self.t[k]))

    def causes(self) -> list[str]:
        """Why the check fails, one phrase each (empty when it passes)."""
        out = []
        if not self.feasible.all():
            w = self.worst
            out.append(f"not tensionable: {int(np.sum(self.feasible))}/{self.t.size} samples "
                       f"feasible, worst margin {float(self.margin[w]):.2f} N at t = "
                       f"{float(self.t[w]):.3f} s")
        out += [c.words() for c in self.contacts()]
        out += [i.words() for i in self.interferences()]
        if self.below_floor:
            out.append(f"anchors below the floor: {', '.join(self.below_floor)}")
        return out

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
        worst_T = self.tensions[w] if self.worst_tensions is None else self.worst_tensions
        close = self.closest()
        return {
            "samples": int(self.t.size),
            "feasible_samples": int(np.sum(self.feasible)),
            "force_closure_samples": int(np.sum(self.force_closure)),
            "interference_samples": int(n_int),
            "interference_checked": self.geometry_note is None,
            "interference": [{"cable": e.cable, "link": e.link, "first_t_s": e.first_t,
                              "samples": e.samples} for e in self.interferences()],
            "contact_samples": int(np.sum(self.contact)),
            "contacts": [{"cables": list(e.cables), "first_t_s": e.first_t,
                          "samples": e.samples, "min_clearance_m": e.clearance,
                          "crossed_samples": e.crossed} for e in self.contacts()],
            "min_clearance_m": None if close is None else close[1],
            "min_clearance_cables": None if close is None else list(close[0]),
            "min_clearance_t_s": None if close is None else close[2],
            "anchors_below_floor": list(self.below_floor),
            "ok": self.ok,
            "worst_margin_n": float(np.min(self.margin)),
            "max_condition": float(np.max(self.condition)),
            "worst_t_s": float(self.t[w]),
            "worst_tensions_n": [float(x) for x in worst_T],
            "worst_feasible": bool(self.feasible[w]),
            "worst_residual_nm": float(self.residual[w]),
            "causes": self.causes(),
        }

    def to_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        cl = self.clearances
        checked = [] if cl is None else [c for c in range(len(cl.pairs)) if not cl.exempt[c]]
        samples = [{"t": float(self.t[k]), "feasible": bool(self.feasible[k]),
                    "margin_n": float(self.margin[k]),
                    "force_closure": bool(self.force_closure[k]),
                    "condition": float(self.condition[k]),
                    "interference": [list(p) for p in self.interference[k]],
                    "min_clearance_m": (float(np.min(cl.clearance[k, checked]))
                                        if cl is not None and checked else None),
                    "contact": bool(self.contact[k]),
                    "tensions_n": [float(x) for x in self.tensions[k]],
                    "residual_nm": float(self.residual[k])} for k in range(self.t.size)]
        path.write_text(json.dumps({"cables": list(self.cable_names),
                                    "summary": self.summary(), "samples": samples}, indent=1))
        return path

    def table(self) -> str:
        """A short human-readable summary and the worst sample."""
        s = self.summary()
        inter = self.interferences()
        contacts = self.contacts()
        close = self.closest()
        if close is None:
            clearance = "fewer than two cables to compare"
        else:
            clearance = (f"min {1e3 * close[1]:.1f} mm ({close[0][0]} and {close[0][1]} at "
                         f"t = {close[2]:.3f} s; centre lines less the cables' radii)")
        lines = [
            f"samples            {s['samples']}",
            f"feasible           {s['feasible_samples']}/{s['samples']}",
            f"force closure      {s['force_closure_samples']}/{s['samples']}",
            "interference       " + (f"{s['interference_samples']} samples"
                                     if self.geometry_note is None else
                                     f"NOT CHECKED: {self.geometry_note}"),
            *[f"  {e.words()}" for e in inter],
            f"cable clearance    {clearance}",
            f"cables touching    {s['contact_samples']} samples",
            *[f"  {e.words()}" for e in contacts],
            "anchors            " + ("no floor set" if not self.has_floor else
                                     "above the floor" if not self.below_floor else
                                     "BELOW THE FLOOR: " + ", ".join(self.below_floor)),
            f"worst margin       {s['worst_margin_n']:.2f} N"
            + ("" if s["worst_margin_n"] >= 0 else " (negative: infeasible)"),
            f"max cond(W)        {s['max_condition']:.1f}",
            f"worst sample       t = {s['worst_t_s']:.3f} s, T = "
            + ", ".join(f"{n}={x:.1f}" for n, x in zip(self.cable_names,
                                                       s["worst_tensions_n"])) + " N"
            + (" (the tensions of the margin)" if s["worst_feasible"] else
               f" (infeasible, residual {s['worst_residual_nm']:.3g} N m)"),
            "result             " + ("FEASIBLE" if self.ok else
                                     "NOT FEASIBLE: " + "; ".join(self.causes())),
        ]
        return "\n".join(lines)


def check_reference(robot: CableRobot, reference: Reference, *,
                    capsules: list[Capsule] | None = None,
                    solver: TensionSolver | None = None) -> CheckReport:
    """Tensionability of every sample of ``reference`` (see the module docstring)."""
    if solver is None:
        solver = TensionSolver(robot.n_dof, robot.n_cables, robot.t_min, robot.t_max,
                               method="auto")
    geometry_note = None
    if capsules is None:
        capsules, geometry_note = limb_geometry(robot)
    own = robot.clone()  # this analysis's own Pinocchio Data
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
        hits.append(tuple(interference(own, reference.theta[k], capsules)))
    if own.routed:
        clear = routed_clearances(own, reference.theta)
    else:
        A, B = cable_segments(own, reference.theta)
        clear = cable_clearances(A, B, np.array([c.diameter for c in robot.config.cables]))
    w = int(np.argmin(margin))
    worst_T = None
    if feasible[w]:
        worst_T = margin_tensions(reference.W[w], reference.U[w], robot.t_min, robot.t_max)[0]
    return CheckReport(t=reference.t.copy(), feasible=feasible, margin=margin,
                       force_closure=closure, condition=cond, interference=tuple(hits),
                       tensions=tensions, residual=residual, cable_names=robot.cable_names,
                       below_floor=anchors_below_floor(robot, capsules),
                       has_floor=robot.config.floor is not None,
                       geometry_note=geometry_note,
                       theta=np.array(reference.theta, dtype=float),
                       joint_names=robot.joint_names, clearances=clear,
                       links={c.name: c.link or c.name for c in capsules},
                       worst_tensions=worst_T)
