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

Where the cable file sets ``floor:``, the report also lists the anchors below the floor,
which matters when one layout with anchors relative to the hip serves a shorter patient.

A sample passes when it is feasible and free of interference; :attr:`CheckReport.ok`
is true when every sample passes and no anchor is below the floor.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.robot import CableRobot
from ..plan.reference import Reference
from ..tension import TensionSolver, force_closure, tension_margins
from .geometry import Capsule, anchors_below_floor, interference, limb_geometry

__all__ = ["FEASIBILITY_TOL", "CheckReport", "check_reference"]

#: A sample whose tension margin is above -this [N] is feasible (round-off).
FEASIBILITY_TOL = 1e-9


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
            "interference_checked": self.geometry_note is None,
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
            "interference       " + (f"{s['interference_samples']} samples"
                                     if self.geometry_note is None else
                                     f"NOT CHECKED: {self.geometry_note}"),
            "anchors            " + ("no floor set" if not self.has_floor else
                                     "above the floor" if not self.below_floor else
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
    return CheckReport(t=reference.t.copy(), feasible=feasible, margin=margin,
                       force_closure=closure, condition=cond, interference=tuple(hits),
                       tensions=tensions, residual=residual, cable_names=robot.cable_names,
                       below_floor=anchors_below_floor(robot, capsules),
                       has_floor=robot.config.floor is not None,
                       geometry_note=geometry_note,
                       theta=np.array(reference.theta, dtype=float),
                       joint_names=robot.joint_names)
