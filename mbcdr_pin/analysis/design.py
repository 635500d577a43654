r"""Layout design: where the winches and the cuffs go, within a frame, for one motion.

**The search space** is a :class:`~mbcdr_pin.config.frame.DesignFrame`: each cable's
anchor on its rail (a point, a segment or a box, world axes, from a frame's origin at
home), its attachment in its range (``along`` a segment plus an offset box, or a point
box, in the link frame) and a routed cable's guides (fixed as the cable file has them,
or in a range of the same forms on their own link). Every free coordinate is one
parameter in [0, 1]; fixed items have none. Anchors are on their rails by construction.

**One evaluation** takes P candidates at once and the motion's K samples at once
(:meth:`DesignProblem.evaluate`): the link placements and masked joint Jacobians along the
motion are computed once (:class:`DesignProblem` holds only arrays), and for every
candidate and sample the attachment points :math:`B = R_k b + p_k`, the unit vectors
:math:`u = (A - B)/\rho`, and :math:`W_{:,j} = J_k^T (u, B \times u)` (eqs. 13-17) are
array operations; a routed cable (docs/routing.md) runs through the points
:math:`p_0 = A, p_1 \dots p_G, p_{G+1} = B`, its length the sum of its segments (eq. R1)
and its column :math:`\sum_k J_{p_{k+1}}^T \hat u_k - J_{p_k}^T \hat u_k` (eq. R2), each
point's term :math:`J^T (\hat u, p \times \hat u)` on its link's Jacobian J, and it is
tested against the limbs and the other cables segment by segment; the margins come from
:func:`~mbcdr_pin.tension.margins.tension_margins` over all P × K samples, and the
distances from :func:`~mbcdr_pin.analysis.geometry.segment_distances` (batched).

**The objective** is the worst-case tension margin over the samples (the largest δ
such that tensions within [t_min + δ, t_max − δ] produce U, eq. 20). **The constraints**,
each a violation ≥ 0 that is zero when met:

===================  ====================================================================
``interference``     a cable closer to a limb capsule's axis than its radius (less
                     :data:`~mbcdr_pin.analysis.geometry.INTERFERENCE_TOL`; on its own
                     link only beyond one radius from its cuff, as ``mbcdr check``); the
                     mean over samples of the summed depths [m]
``crossing``         two cables whose clearance (the centre lines' distance less the
                     cables' radii, ``cable.diameter``, as ``mbcdr check``) is below
                     ``cable_clearance`` (cables that share a fixed anchor or a fixed
                     cuff are exempt); the mean over samples of the summed shortfalls [m]
``anchor_clearance`` an anchor closer than ``anchor_clearance`` to a limb surface at any
                     sample (its swept volume) [m]
``floor``            an anchor lower than ``floor_clearance`` above the floor, where the
                     cable file sets ``floor:`` [m]
``keep_out``         an anchor inside a keep-out box (its depth) [m]
``condition``        cond(W) above ``cond_max`` (mean of log(cond / cond_max), × 0.1 m)
===================  ====================================================================

**Fault-tolerant** (``fault_tolerant``, m − n ≥ 2): the *single-fault margin* of a
candidate is, for every cable j removed in turn, the tension margin of the m − 1 others
(within their own bounds) producing both the task's joint torques U and the limb's
weight at rest G(θ) (the supervisor's test for a hold,
:meth:`~mbcdr_pin.safety.reactions.StopController.can_hold`), at every sample: the
worst over j, the samples and the two wrenches (:func:`single_fault_margins`). The
objective becomes the smaller of the worst-case margin and the single-fault margin, and
a feasible layout needs a single-fault margin of at least
:data:`~mbcdr_pin.tension.margins.HOLD_MARGIN`. Like the margin, it ranks the candidates
that meet the constraints above and never trades against them, and it counts only once
the motion is tensionable (margin ≥ 0): a candidate with a negative margin ranks below
every tensionable one, by its margin.

The search is **feasibility first** (Deb's rule as a penalty): a candidate that meets
every constraint scores its negated margin; any other scores a constant above every
feasible score plus its total violation, so a feasible candidate always wins and, among
infeasible ones, the least violation. The optimiser is SciPy's
``differential_evolution`` (seeded, vectorised: the population is one evaluation; with
``workers > 1`` the population is split into that many chunks, each evaluated
vectorised in its own process), started from the base layout's place in the frame
unless ``start=False``. A run stops at its time limit or when the population has
converged. The optimum sits on its active constraints, so while searching every capsule
radius and both clearances are widened by ``inflate`` (2 mm), and cond_max lowered by
2 %, to keep the motion between the design's samples clear too; the result's figures
are taken on finer verification samples (every 0.01 s, as ``mbcdr check``) without it,
and a layout that fails there is searched again over both sample sets, from the last
population. The result is the best, on the verification samples, of the search's
layouts and the base layout (a feasible base layout is never made worse). The default frames are
in :mod:`~mbcdr_pin.analysis.default_frame`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
import pinocchio as pin

from ..config.frame import AnchorRail, AttachmentRange, DesignFrame, KeepOut
from ..config.schema import AttachmentSpec
from ..exceptions import ConfigError, ModelError
from ..model.robot import CableRobot
from ..plan.reference import Reference
from ..tension import tension_margins
from ..tension.margins import HOLD_MARGIN
from .default_frame import default_frame, generic_frame
from .geometry import (
    INTERFERENCE_TOL,
    floor_height,
    limb_capsules,
    segment_distances,
    up_direction,
)

__all__ = ["CONSTRAINTS", "DesignProblem", "DesignResult", "Evaluation",
           "SearchSettings", "default_frame", "design_layout", "generic_frame",
           "single_fault_margins"]

#: The constraints, in the order they are reported.
CONSTRAINTS: Final = ("interference", "crossing", "anchor_clearance", "floor", "keep_out",
                      "condition")
#: Weight of the condition-number violation against the lengths [m per unit of log].
_COND_WEIGHT: Final = 0.1
#: While searching with a safety margin, cond_max is lowered by this fraction.
_COND_MARGIN: Final = 0.02
#: Margins below this [N] are clipped in the score (a rank-deficient sample is -inf).
_MARGIN_FLOOR: Final = -1e4


@dataclass(frozen=True)
class Evaluation:
    """Worst-case margins and constraint violations of P candidates."""

    margin: np.ndarray  # (P,) worst-case tension margin [N]
    violations: dict[str, np.ndarray]  # constraint -> (P,) violation (0: met)
    detail: dict[str, Any] | None = None  # per-sample arrays (``evaluate(detail=True)``)
    fault_margin: np.ndarray | None = None  # (P,) single-fault margin [N] (fault-tolerant)

    @property
    def objective(self) -> np.ndarray:
        """The margin the search maximises [N]: the worst-case margin, or with the
        single-fault margin the smaller of the two."""
        if self.fault_margin is None:
            return self.margin
        return np.minimum(self.margin, self.fault_margin)

    @property
    def total(self) -> np.ndarray:
        return sum((v for v in self.violations.values()), np.zeros_like(self.margin))

    def score(self) -> np.ndarray:
        """To minimise: -margin when feasible, else a constant above that plus the
        violation. With the single-fault margin: -min(margin, single-fault margin) when
        the motion is tensionable (margin >= 0), above that -margin, above both the
        violation (the layout must work before it can survive a fault)."""
        def clip(a: np.ndarray) -> np.ndarray:
            return np.clip(np.nan_to_num(a, nan=_MARGIN_FLOOR, neginf=_MARGIN_FLOOR),
                           _MARGIN_FLOOR, None)

        v = self.total
        if self.fault_margin is None:
            return np.where(v > 0.0, -_MARGIN_FLOOR + 1.0 + 100.0 * v, -clip(self.margin))
        margin = clip(self.margin)
        tiered = np.where(margin >= 0.0, -clip(self.objective), -_MARGIN_FLOOR - margin)
        return np.where(v > 0.0, -3.0 * _MARGIN_FLOOR + 1.0 + 100.0 * v, tiered)


@dataclass
class _Guide:
    """One guide of a routed cable in the search: its link, its range, its parameters."""

    link: str
    joint: int  # the Pinocchio joint that carries the link (0: fixed in the world)
    range: AttachmentRange
    slice: slice
    free: bool  # the frame gives its range (else fixed where the base file has it)


@dataclass
class _Cable:
    """One cable's place in the search: its rail, its attachment range, its guides (a
    routed cable's, from the winch), its parameters."""

    name: str
    link: str
    joint: int  # the Pinocchio joint that carries the link
    rail: AnchorRail
    attach: AttachmentRange
    anchor_slice: slice
    attach_slice: slice
    guides: tuple[_Guide, ...] = ()

    @property
    def joints(self) -> tuple[int, ...]:
        """The joints that carry the cable's points, from the winch exit (0) to B."""
        return (0, *(g.joint for g in self.guides), self.joint)


@dataclass
class DesignResult:
    """The layout found, how it was found, and how good it is.

    ``anchors`` are relative to each rail's ``relative_to`` frame (world when none);
    ``attachments`` are the cable file's ``attachment`` entries; ``routes`` holds, per
    cable, ``None`` for a straight cable, else its ``route`` entries (``None`` for a guide
    the frame keeps where the base file has it).
    """

    x: np.ndarray
    names: tuple[str, ...]
    anchors: np.ndarray  # (m, 3) [m]
    anchor_frames: tuple[str | None, ...]
    attachments: list[dict[str, Any]]
    margin: float  # worst-case tension margin on the design samples [N]
    violations: dict[str, float]
    feasible: bool
    binding: str  # the binding constraint, in words ("" when feasible)
    evaluations: int
    seconds: float
    seed: int
    generations: int
    samples: int
    stopped: str  # why the search stopped
    parameters: int
    start_margin: float | None = None  # the base layout's margin, when it is in the frame
    details: dict[str, Any] = field(default_factory=dict)
    fault_margin: float | None = None  # the single-fault margin (fault-tolerant) [N]
    routes: tuple[list[dict[str, Any] | None] | None, ...] = ()

    def anchor_entry(self, j: int) -> Any:
        """Cable j's ``anchor`` entry of the cable file."""
        point = [round(float(v), 6) + 0.0 for v in self.anchors[j]]
        rel = self.anchor_frames[j]
        return point if rel is None else {"relative_to": rel, "point": point}


class DesignProblem:
    """The design of one layout on one or more (robot, reference) cases (vectorised).

    With several cases (patients of one frame), samples of every case are evaluated
    together and the worst counts; the cases must share joints, cables and links.

    Args:
        cases: (robot, reference) pairs; the first robot's cables and bounds are used.
        frame: what may move.
        inflate: added to every capsule's radius, to the cable clearance and to the anchor
            clearance [m] (and, when > 0, cond_max lowered by 2 %): a safety margin for the
            samples between the design's samples (the optimum sits on its active
            constraints).
        fault_tolerant: add the single-fault margin to the objective and to what a
            feasible layout needs (module docs); needs m − n ≥ 2.
    """

    def __init__(self, cases: Sequence[tuple[CableRobot, Reference]], frame: DesignFrame,
                 *, inflate: float = 0.0, fault_tolerant: bool = False) -> None:
        if not cases:
            raise ModelError("a design needs at least one (robot, reference) case")
        robot = cases[0][0]
        self.frame = frame
        self.names = robot.cable_names
        self.m, self.n = robot.n_cables, robot.n_dof
        self.t_min = np.asarray(robot.t_min, float)
        self.t_max = np.asarray(robot.t_max, float)
        #: the cables' radii [m]: a pair's clearance is its distance less both
        self.cable_radius = 0.5 * np.array([c.diameter for c in robot.config.cables])
        self.inflate = float(inflate)
        self.fault_tolerant = bool(fault_tolerant)
        if self.fault_tolerant and self.m - self.n < 2:
            raise ModelError(f"a fault-tolerant design needs m - n >= 2 (m = {self.m} cables, "
                             f"n = {self.n} joints): after a break m - 1 = {self.m - 1} "
                             "cables cannot keep force closure")
        # with a safety margin, cond_max is lowered too (2 %): it is active at optima
        self._cond_factor = 1.0 - _COND_MARGIN if self.inflate > 0.0 else 1.0
        model = robot.model
        frame.check_names(self.names, [f.name for f in model.frames],
                          [f.name for f in model.frames])
        frame.check_routes({cab.name: [g.link for g in cab.route]
                            for cab in robot.config.cables})
        cables: list[_Cable] = []
        offset = 0
        var_names: list[str] = []
        for cab in robot.config.cables:
            cf = frame.cable(cab.name)
            rail = cf.anchor if cf.anchor is not None else AnchorRail(
                "point", np.asarray(cab.anchor.point, float),
                np.asarray(cab.anchor.point, float), cab.anchor.relative_to)
            att = cf.attachment if cf.attachment is not None else _base_attachment(cab)
            link = att.link if att.link is not None else cab.attachment.link
            if not model.existFrame(link):
                raise ConfigError("unknown link or frame", file=frame.file,
                                  key=f"cables[{cab.name}].attachment.link", value=link)
            jid = int(model.frames[model.getFrameId(link)].parentJoint)
            if jid == 0:
                raise ConfigError("no driven joint moves this link", file=frame.file,
                                  key=f"cables[{cab.name}].attachment.link", value=link)
            na, nb = rail.n_params, att.n_params
            a_sl, b_sl = slice(offset, offset + na), slice(offset + na, offset + na + nb)
            offset += na + nb
            axes = "xyz"
            var_names += [f"{cab.name}.anchor" + ("" if rail.kind == "segment"
                                                  else f".{axes[a]}") for a in rail.free_axes]
            if att.moves_along:
                var_names.append(f"{cab.name}.along")
            var_names += [f"{cab.name}.{'offset' if att.kind == 'along' else 'point'}."
                          f"{axes[a]}" for a in att.free_axes]
            guides = []
            for k, spec in enumerate(cab.route):  # a routed cable's guides, from the winch
                g_range = cf.route[k] if cf.route is not None else None
                rng = g_range if g_range is not None else _fixed_range(spec)
                g_jid = int(model.frames[model.getFrameId(spec.link)].parentJoint)
                g_sl = slice(offset, offset + rng.n_params)
                offset += rng.n_params
                g_name = f"{cab.name}.route[{k}]"
                if rng.moves_along:
                    var_names.append(f"{g_name}.along")
                var_names += [f"{g_name}.{'offset' if rng.kind == 'along' else 'point'}."
                              f"{axes[a]}" for a in rng.free_axes]
                guides.append(_Guide(spec.link, g_jid, rng, g_sl, g_range is not None))
            cables.append(_Cable(cab.name, link, jid, rail, att, a_sl, b_sl, tuple(guides)))
        self.cables = cables
        self.dim = offset
        self.var_names = tuple(var_names)
        self._exempt = _exempt_pairs(cables)
        #: cables no parameter of the frame moves (anchor, cuff and guides fixed): with a
        #: safety margin (inflate > 0) their interference and their distance to another
        #: fixed cable are the same for every candidate, and a violation there, by the
        #: margin alone, would rank every candidate alike and stop the search; the
        #: final evaluation (no margin) judges them (:func:`design_layout`)
        self._fixed = {j for j, c in enumerate(cables)
                       if c.rail.n_params == 0 and c.attach.n_params == 0
                       and all(g.range.n_params == 0 for g in c.guides)} \
            if self.inflate > 0.0 else set()
        #: the cables whose anchors the anchor clearance judges (with the margin, not
        #: those on a fixed point: their clearance is the same for every candidate)
        self._anchor_cols = np.array([j for j, c in enumerate(cables)
                                      if self.inflate == 0.0 or c.rail.n_params > 0],
                                     dtype=int)
        self._precompute(cases)

    # ----------------------------------------------------------------------------------
    def _precompute(self, cases: Sequence[tuple[CableRobot, Reference]]) -> None:
        links = sorted({c.link for c in self.cables}
                       | {g.link for c in self.cables for g in c.guides})
        rel_names = sorted({c.rail.relative_to for c in self.cables if c.rail.relative_to}
                           | {k.relative_to for k in self.frame.keep_out if k.relative_to})
        R: dict[str, list[np.ndarray]] = {ln: [] for ln in links}
        p: dict[str, list[np.ndarray]] = {ln: [] for ln in links}
        J: dict[str, list[np.ndarray]] = {ln: [] for ln in links}
        distal: dict[str, list[np.ndarray]] = {ln: [] for ln in links}
        origin: dict[str, list[np.ndarray]] = {nm: [] for nm in rel_names}
        w0s, w1s, floors, U, G, t, case_of = [], [], [], [], [], [], []
        radii: np.ndarray | None = None
        cap_joints: np.ndarray | None = None
        self.capsule_names: tuple[str, ...] = ()
        self.up = up_direction(cases[0][0])
        for ic, (robot, ref) in enumerate(cases):
            if robot.cable_names != self.names or robot.n_dof != self.n:
                raise ModelError("every case of a design needs the same joints and cables")
            model = robot.model
            data = model.createData()  # this analysis's own data
            K = ref.t.size
            caps = limb_capsules(robot)
            r_c = np.array([c.radius for c in caps])
            j_c = np.array([c.joint for c in caps], dtype=int)
            if radii is None:
                radii, cap_joints = r_c, j_c
                self.capsule_names = tuple(c.name for c in caps)
            elif r_c.shape != radii.shape:
                raise ModelError("every case of a design needs the same limb geometry")
            else:
                radii = np.maximum(radii, r_c)  # a common radius: the largest
            fids = {ln: model.getFrameId(ln) for ln in links}
            masks = {}
            for ln, fid in fids.items():
                jid = model.frames[fid].parentJoint
                msk = np.zeros(self.n)
                for k in model.supports[jid]:
                    if k > 0:
                        msk[model.joints[k].idx_v] = 1.0
                masks[ln] = msk
                try:
                    d = robot.distal_point(ln)
                except ModelError:
                    d = np.full(3, np.nan)  # no 'along' on this link (checked below)
                distal[ln].append(np.broadcast_to(d, (K, 3)))
                R[ln].append(np.zeros((K, 3, 3)))
                p[ln].append(np.zeros((K, 3)))
                J[ln].append(np.zeros((K, 6, self.n)))
            w0 = np.zeros((K, len(caps), 3))
            w1 = np.zeros((K, len(caps), 3))
            for k in range(K):
                pin.computeJointJacobians(model, data, ref.theta[k])
                pin.updateFramePlacements(model, data)
                Jk = data.J.reshape(6, -1)  # eigenpy: 1-D when n = 1
                for ln, fid in fids.items():
                    M = data.oMf[fid]
                    R[ln][-1][k] = M.rotation
                    p[ln][-1][k] = M.translation
                    J[ln][-1][k] = Jk * masks[ln]
                for i, c in enumerate(caps):
                    Mi = data.oMi[c.joint]
                    w0[k, i] = Mi.act(c.p0)
                    w1[k, i] = Mi.act(c.p1)
            w0s.append(w0)
            w1s.append(w1)
            d0 = model.createData()
            pin.framesForwardKinematics(model, d0, robot.home)
            for nm in rel_names:
                if not model.existFrame(nm):
                    raise ConfigError("unknown frame or joint of the robot",
                                      file=self.frame.file, key="relative_to", value=nm)
                origin[nm].append(np.broadcast_to(
                    d0.oMf[model.getFrameId(nm)].translation.copy(), (K, 3)))
            fl = floor_height(robot, caps)
            floors.append(np.full(K, np.nan if fl is None else fl))
            U.append(np.asarray(ref.U, float))
            # the limb's weight at rest at each sample: what the supervisor's hold needs
            G.append(np.array([robot.gravity_torque(th) for th in ref.theta]).reshape(K,
                                                                                 self.n))
            t.append(np.asarray(ref.t, float))
            case_of.append(np.full(K, ic))
        self.R = {ln: np.concatenate(v) for ln, v in R.items()}
        self.p = {ln: np.concatenate(v) for ln, v in p.items()}
        self.J = {ln: np.concatenate(v) for ln, v in J.items()}
        self.distal = {ln: np.concatenate(v) for ln, v in distal.items()}
        self.origin = {nm: np.concatenate(v) for nm, v in origin.items()}
        self.w0 = np.concatenate(w0s)
        self.w1 = np.concatenate(w1s)
        # each capsule's axis swept over every sample: a box (C, 3), for the broad phase
        self.cap_lo = np.minimum(self.w0, self.w1).min(axis=0)
        self.cap_hi = np.maximum(self.w0, self.w1).max(axis=0)
        self.radius = np.zeros(0) if radii is None else radii
        self.cap_joint = np.zeros(0, dtype=int) if cap_joints is None else cap_joints
        self.floor = np.concatenate(floors)
        self.U = np.concatenate(U)
        self.G = np.concatenate(G)
        self.t = np.concatenate(t)
        self.case = np.concatenate(case_of)
        self.K = self.t.size
        for cab in self.cables:
            if cab.attach.kind == "along" and np.isnan(self.distal[cab.link]).any():
                raise ConfigError("'along' needs a link with a distal joint or frame",
                                  file=self.frame.file,
                                  key=f"cables[{cab.name}].attachment.link", value=cab.link)
            for k, g in enumerate(cab.guides):
                if g.range.kind == "along" and np.isnan(self.distal[g.link]).any():
                    raise ConfigError(f"'along' needs a link with a distal joint or frame "
                                      f"(the guide is on {g.link}): give 'point'",
                                      file=self.frame.file,
                                      key=f"cables[{cab.name}].route[{k}].along",
                                      value=g.link)

    # ----------------------------------------------------------------------------------
    def decode(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                             np.ndarray]:
        """Parameters X (P, dim) in [0, 1] to (anchors relative to their rails' frames
        (P, m, 3), along (P, m) (NaN for points), offsets or points (P, m, 3) [m],
        world anchors (P, K or 1, m, 3))."""
        X = np.atleast_2d(np.asarray(X, float))
        P = X.shape[0]
        rel = np.zeros((P, self.m, 3))
        along = np.full((P, self.m), np.nan)
        local = np.zeros((P, self.m, 3))
        world = np.zeros((P, self.K if self.origin else 1, self.m, 3))
        for j, c in enumerate(self.cables):
            rel[:, j] = c.rail.point(X[:, c.anchor_slice])
            along[:, j], local[:, j] = _range_values(c.attach, X[:, c.attach_slice])
            o = self.origin[c.rail.relative_to] if c.rail.relative_to else np.zeros((1, 3))
            world[:, :, j] = rel[:, None, j] + o[None, :]
        return rel, along, local, world

    def decode_guides(self, X: np.ndarray) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """Each cable's guides (from the winch) of the candidates X (P, dim): per guide,
        along (P,) (NaN for a point) and its offset or point (P, 3) in its link's frame
        [m] (an empty list for a straight cable)."""
        X = np.atleast_2d(np.asarray(X, float))
        return [[_range_values(g.range, X[:, g.slice]) for g in c.guides]
                for c in self.cables]

    def _on_link(self, link: str, along: np.ndarray, local: np.ndarray) -> np.ndarray:
        """Points of a link in the world at every sample (P, K, 3) [m]: ``along`` (P,)
        (NaN for a point) times the link's segment plus ``local`` (P, 3) [m], link frame."""
        if not np.isnan(along[0]):
            b = along[:, None, None] * self.distal[link][None] + local[:, None]
            return np.einsum("kab,pkb->pka", self.R[link], b) + self.p[link]
        return np.einsum("kab,pb->pka", self.R[link], local) + self.p[link]

    def _points(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                              np.ndarray, dict[int, np.ndarray]]:
        """World anchors A and attachments B (P, K, m, 3), W (P, K, n, m), the cable
        lengths (P, K, m) [m], and each routed cable's points from its anchor through its
        guides to B (P, K, G + 2, 3), by cable."""
        _, along, local, world = self.decode(X)
        P = local.shape[0]
        A = np.broadcast_to(world, (P, self.K, self.m, 3))
        B = np.empty((P, self.K, self.m, 3))
        W = np.empty((P, self.K, self.n, self.m))
        rho = np.empty((P, self.K, self.m))
        routes: dict[int, np.ndarray] = {}
        guides = self.decode_guides(X) if self.routed else None
        for j, c in enumerate(self.cables):
            if c.attach.kind == "along":
                b = along[:, None, j, None] * self.distal[c.link][None] + local[:, None, j]
                B[:, :, j] = np.einsum("kab,pkb->pka", self.R[c.link], b) + self.p[c.link]
            else:
                B[:, :, j] = np.einsum("kab,pb->pka", self.R[c.link], local[:, j]) \
                    + self.p[c.link]
            if c.guides:
                assert guides is not None
                pts = np.empty((P, self.K, len(c.guides) + 2, 3))
                pts[:, :, 0], pts[:, :, -1] = A[:, :, j], B[:, :, j]
                for k, (g, (g_al, g_loc)) in enumerate(zip(c.guides, guides[j], strict=True)):
                    pts[:, :, k + 1] = self._on_link(g.link, g_al, g_loc)
                routes[j] = pts
                rho[:, :, j], W[:, :, :, j] = self._routed_column(c, pts)
                continue
            D = A[:, :, j] - B[:, :, j]
            s = np.linalg.norm(D, axis=-1, keepdims=True)
            rho[:, :, j] = s[..., 0]  # eq. (2)
            u = D / s
            L = np.concatenate([u, np.cross(B[:, :, j], u)], axis=-1)  # (P, K, 6)
            W[:, :, :, j] = np.einsum("pka,kan->pkn", L, self.J[c.link])  # eqs. (13)-(17)
        return A, B, W, rho, routes

    def _routed_column(self, c: _Cable, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""A routed cable's length (P, K) [m] (eq. R1 of docs/routing.md) and its column
        of W (P, K, n) (eq. R2): per segment k from :math:`p_k` (toward the winch) to
        :math:`p_{k+1}`, :math:`\hat u_k^T (J_{p_{k+1}} - J_{p_k})`, a point's
        :math:`J_p^T \hat u` being :math:`J^T (\hat u, p \times \hat u)` with its link's
        world Jacobian J; a segment whose two points ride on one body adds nothing."""
        D = pts[:, :, :-1] - pts[:, :, 1:]  # (P, K, S, 3)
        s = np.linalg.norm(D, axis=-1)
        col = np.zeros((*pts.shape[:2], self.n))
        joints = c.joints
        links = (None, *(g.link for g in c.guides), c.link)
        for k in range(len(joints) - 1):
            if joints[k] == joints[k + 1]:
                continue  # both points on one body: the segment keeps its length
            u = D[:, :, k] / s[:, :, k, None]
            for i, sign in ((k + 1, 1.0), (k, -1.0)):
                link = links[i]
                if link is None or joints[i] == 0:
                    continue  # the winch exit, or a point fixed in the world
                L = np.concatenate([u, np.cross(pts[:, :, i], u)], axis=-1)
                col += sign * np.einsum("pka,kan->pkn", L, self.J[link])
        return s.sum(axis=-1), col

    @property
    def routed(self) -> bool:
        """Whether any cable runs over guides (docs/routing.md)."""
        return any(c.guides for c in self.cables)

    def cable_geometry(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cable lengths rho (P, K, m) [m] (eqs. 2, R1) and W = J_c^T (P, K, n, m)
        [m/rad] (eqs. 16, 17, R2) of candidates X (P, dim) at the design's samples."""
        _, _, W, rho, _ = self._points(X)
        return rho, W

    def evaluate(self, X: np.ndarray, *, detail: bool = False) -> Evaluation:
        """Worst-case margins and violations of the candidates X (P, dim) in [0, 1].

        With ``detail``, :attr:`Evaluation.detail` holds the per-sample arrays (margins
        (P, K), cond(W), the depths per cable and capsule, per pair of cables, the world
        anchors), for :meth:`explain`."""
        A, B, W, _, routes = self._points(X)
        P, K, m = B.shape[0], self.K, self.m
        Wf = W.reshape(P * K, self.n, m)
        margins = tension_margins(Wf, np.broadcast_to(self.U, (P, K, self.n)).reshape(
            P * K, self.n), self.t_min, self.t_max).reshape(P, K)
        viol: dict[str, np.ndarray] = {}
        # cable-limb interference
        tol = INTERFERENCE_TOL
        hit = np.zeros((P, K))
        per_pair = np.zeros((P, K, m, len(self.radius))) if detail else None
        for j, c in enumerate(self.cables):
            if j in self._fixed:
                continue
            if c.guides:
                self._routed_interference(c, routes[j], hit,
                                          None if per_pair is None else per_pair[:, :, j])
                continue
            Bj, Aj = B[:, :, j], A[:, :, j]
            D = Aj - Bj
            u = D / np.linalg.norm(D, axis=-1, keepdims=True)
            # broad phase: the cable's box swept over the samples, per candidate
            c_lo = np.minimum(Bj, Aj).min(axis=1)
            c_hi = np.maximum(Bj, Aj).max(axis=1)
            for i, r in enumerate(self.radius):
                reach = r + self.inflate
                near = np.all((c_lo <= self.cap_hi[i] + reach)
                              & (c_hi >= self.cap_lo[i] - reach), axis=1)  # (P,)
                if not near.any():
                    continue  # no candidate's cable comes near this capsule
                rows = np.flatnonzero(near)
                Bn, An = Bj[rows], Aj[rows]
                start = Bn + r * u[rows] if self.cap_joint[i] == c.joint else Bn
                d = segment_distances(start, An, self.w0[:, i], self.w1[:, i])
                depth = np.maximum(0.0, r + self.inflate - tol - d)
                hit[rows] += depth
                if per_pair is not None:
                    per_pair[rows, :, j, i] = depth
        viol["interference"] = hit.mean(axis=1)
        # cable-cable crossing
        clear = self.frame.cable_clearance + self.inflate if self.frame.cable_clearance > 0 \
            else 0.0
        cross = np.zeros((P, K))
        per_cross = {}
        for i in range(m):
            for j in range(i + 1, m):
                if (i, j) in self._exempt or clear <= 0.0 or {i, j} <= self._fixed:
                    continue
                if i in routes or j in routes:
                    d = self._routed_distance(routes.get(i), routes.get(j), A, B, i, j)
                else:
                    d = segment_distances(B[:, :, i], A[:, :, i], B[:, :, j], A[:, :, j])
                d = d - self.cable_radius[i] - self.cable_radius[j]
                depth = np.maximum(0.0, clear - d)
                cross += depth
                if detail:
                    per_cross[(i, j)] = depth
        viol["crossing"] = cross.mean(axis=1)
        # anchors: away from the limbs' swept volume, above the floor, out of keep-outs
        ac = self.frame.anchor_clearance + self.inflate
        near = np.zeros(P)
        Ac = A[:, :, self._anchor_cols]
        for i, r in enumerate(self.radius):
            reach = r + ac
            close = np.all((Ac <= self.cap_hi[i] + reach) & (Ac >= self.cap_lo[i] - reach),
                           axis=-1).any(axis=(1, 2))  # broad phase, per candidate
            if not close.any():
                continue
            rows = np.flatnonzero(close)
            d = _point_segment(Ac[rows], self.w0[None, :, None, i], self.w1[None, :, None, i])
            near[rows] += np.maximum(0.0, reach - d).max(axis=1).sum(axis=-1)
        viol["anchor_clearance"] = near
        if np.all(np.isnan(self.floor)):
            viol["floor"] = np.zeros(P)
        else:
            h = A @ self.up  # (P, K, m)
            lack = self.floor[None, :, None] + self.frame.floor_clearance - h
            viol["floor"] = np.nan_to_num(np.maximum(0.0, lack), nan=0.0).max(axis=1).sum(-1)
        keep = np.zeros(P)
        for box in self.frame.keep_out:
            o = self.origin[box.relative_to] if box.relative_to else np.zeros((1, 3))
            keep += _box_depth(A - o[None, :, None], box).max(axis=1).sum(axis=-1)
        viol["keep_out"] = keep
        # condition number of W from the eigenvalues of W W^T
        ev = np.linalg.eigvalsh(W @ W.transpose(0, 1, 3, 2))
        cond = np.sqrt(np.maximum(ev[..., -1], 0.0) / np.maximum(ev[..., 0], 1e-300))
        viol["condition"] = _COND_WEIGHT * np.maximum(
            0.0, np.log(cond / (self.frame.cond_max * self._cond_factor))).mean(axis=1)
        fault = None
        per_fault = None
        if self.fault_tolerant:
            per_fault = single_fault_margins(W, self.U, self.G, self.t_min, self.t_max)
            fault = per_fault.min(axis=(1, 2, 3))
        return Evaluation(margin=margins.min(axis=1), violations=viol, detail={
            "margin": margins, "cond": cond, "interference": per_pair,
            "crossing": per_cross, "anchors": A, "fault": per_fault} if detail else None,
            fault_margin=fault)

    def _routed_interference(self, c: _Cable, pts: np.ndarray, hit: np.ndarray,
                             per_pair: np.ndarray | None) -> None:
        """A routed cable's depths in the limbs, segment by segment, added to ``hit`` (P, K)
        and ``per_pair`` (P, K, C), as ``mbcdr check`` tests it (docs/routing.md): at a
        guide or the attachment on a capsule's own body the segment starts one capsule
        radius from that point; a segment between two points of one body is not tested
        against that body; a segment of zero length crosses nothing."""
        tol = INTERFERENCE_TOL
        joints = c.joints
        for k in range(len(joints) - 1):
            a, b = pts[:, :, k], pts[:, :, k + 1]  # a toward the winch
            D = a - b
            s = np.linalg.norm(D, axis=-1, keepdims=True)
            met = s[..., 0] == 0.0
            u = np.divide(D, s, out=np.zeros_like(D), where=s > 0.0)
            c_lo = np.minimum(a, b).min(axis=1)  # broad phase: the segment's swept box
            c_hi = np.maximum(a, b).max(axis=1)
            for i, r in enumerate(self.radius):
                cj = int(self.cap_joint[i])
                if joints[k] == joints[k + 1] == cj:
                    continue  # along its own cuff by design
                reach = r + self.inflate
                near = np.all((c_lo <= self.cap_hi[i] + reach)
                              & (c_hi >= self.cap_lo[i] - reach), axis=1)
                if not near.any():
                    continue
                rows = np.flatnonzero(near)
                start = b[rows] + r * u[rows] if cj == joints[k + 1] else b[rows]
                end = a[rows] - r * u[rows] if k > 0 and cj == joints[k] else a[rows]
                d = segment_distances(start, end, self.w0[:, i], self.w1[:, i])
                depth = np.where(met[rows], 0.0, np.maximum(0.0, r + self.inflate - tol - d))
                hit[rows] += depth
                if per_pair is not None:
                    per_pair[rows, :, i] += depth

    @staticmethod
    def _routed_distance(pi: np.ndarray | None, pj: np.ndarray | None, A: np.ndarray,
                         B: np.ndarray, i: int, j: int) -> np.ndarray:
        """The distance (P, K) [m] between cables i and j, one of them routed: the
        smallest over every segment of one and every segment of the other (as
        :func:`~mbcdr_pin.analysis.geometry.routed_clearances`)."""
        Pi = pi if pi is not None else np.stack([A[:, :, i], B[:, :, i]], axis=2)
        Pj = pj if pj is not None else np.stack([A[:, :, j], B[:, :, j]], axis=2)
        d = np.full(Pi.shape[:2], np.inf)
        for a in range(Pi.shape[2] - 1):
            for b in range(Pj.shape[2] - 1):
                np.minimum(d, segment_distances(Pi[:, :, a], Pi[:, :, a + 1], Pj[:, :, b],
                                                Pj[:, :, b + 1]), out=d)
        return d

    def score(self, X: np.ndarray) -> np.ndarray:
        """The objective to minimise, for candidates X (P, dim)."""
        return self.evaluate(X).score()

    # ----------------------------------------------------------------------------------
    def start(self, robot: CableRobot) -> np.ndarray:
        """The base layout's parameters: each anchor's and cuff's nearest place in the
        frame."""
        x = np.zeros(self.dim)
        for c, cab in zip(self.cables, robot.config.cables, strict=True):
            base = np.asarray(cab.anchor.point, float)
            if cab.anchor.relative_to != c.rail.relative_to:
                base = robot.anchors[list(robot.cable_names).index(c.name)] - (
                    self.origin[c.rail.relative_to][0] if c.rail.relative_to else 0.0)
            x[c.anchor_slice] = c.rail.parameters_of(base)
            x[c.attach_slice] = _range_start(c.attach, cab.attachment,
                                             self.distal[c.link][0])
            for g, spec in zip(c.guides, cab.route, strict=True):
                x[g.slice] = _range_start(g.range, spec, self.distal[g.link][0])
        return x

    def explain(self, x: np.ndarray) -> tuple[str, dict[str, Any]]:
        """The binding constraint of candidate x in words, and its figures."""
        ev = self.evaluate(x[None, :], detail=True)
        v = ev.detail
        assert v is not None
        figures: dict[str, Any] = {k: float(ev.violations[k][0]) for k in CONSTRAINTS}
        margin = v["margin"][0]
        k = int(np.argmin(margin))
        figures["worst_margin_n"] = float(margin[k])
        figures["worst_t_s"] = float(self.t[k])
        figures["max_condition"] = float(np.max(v["cond"][0]))
        if v["fault"] is not None:
            figures.update(self._fault_figures(v["fault"][0]))
        active = {c: figures[c] for c in CONSTRAINTS if figures[c] > 0.0}
        if not active:
            if margin[k] < 0.0:
                return (f"tension margin (worst {margin[k]:.2f} N at t = {self.t[k]:.3f} s: "
                        "the motion is not tensionable within the bounds)"), figures
            if v["fault"] is not None and figures["fault_margin_n"] < HOLD_MARGIN:
                return self._words("single_fault", v, figures), figures
            return "", figures
        worst = max(active, key=lambda c: active[c])
        return self._words(worst, v, figures), figures

    def _fault_figures(self, per: np.ndarray) -> dict[str, Any]:
        """The single-fault margin's figures from its (m, K, 2) array: the worst, the cable
        removed, the sample and which wrench (the task's or the weight at rest)."""
        j, k, w = (int(a) for a in np.unravel_index(
            int(np.argmin(np.nan_to_num(per, nan=-np.inf))), per.shape))
        worst = np.nan_to_num(per, nan=-np.inf).min(axis=1)  # (m, 2)
        return {"fault_margin_n": float(per[j, k, w]), "fault_cable": self.names[j],
                "fault_t_s": float(self.t[k]),
                "fault_wrench": ("the task's joint torques", "the weight at rest")[w],
                "fault_per_cable": {nm: {"task_n": float(worst[i, 0]),
                                         "rest_n": float(worst[i, 1])}
                                    for i, nm in enumerate(self.names)}}

    def _words(self, what: str, v: dict[str, Any], figures: dict[str, Any]) -> str:
        if what == "single_fault":
            return (f"single fault (without cable {figures['fault_cable']} the other "
                    f"{self.m - 1} cables hold {figures['fault_wrench']} at t = "
                    f"{figures['fault_t_s']:.3f} s with a margin of "
                    f"{figures['fault_margin_n']:.2f} N, below {HOLD_MARGIN:g} N)")
        if what == "interference":
            per = v["interference"][0]  # (K, m, C)
            j, i = (int(a) for a in np.unravel_index(np.argmax(per.sum(axis=0)),
                                                     per.shape[1:]))
            n_s = int(np.sum(per[:, j, i] > 0))
            return (f"cable-limb interference (cable {self.names[j]} and "
                    f"{self.capsule_names[i]}, {n_s} samples, up to "
                    f"{1e3 * per[:, j, i].max():.1f} mm deep)")
        if what == "crossing":
            pairs = v["crossing"]
            (i, j), depth = max(pairs.items(), key=lambda kv: float(kv[1][0].sum()))
            n_s = int(np.sum(depth[0] > 0))
            k = int(np.argmax(depth[0] > 0))
            return (f"cable-cable clearance (cables {self.names[i]} and {self.names[j]} "
                    f"closer than {1e3 * self.frame.cable_clearance:.0f} mm at t = "
                    f"{self.t[k]:.3f} s, {n_s} samples)")
        if what == "condition":
            return (f"condition number (cond(W) up to {figures['max_condition']:.3g} > "
                    f"{self.frame.cond_max:g})")
        A = v["anchors"][0]  # (K, m, 3)
        if what == "floor":
            low = self.floor[:, None] + self.frame.floor_clearance - A @ self.up
            jf = int(np.argmax(np.nan_to_num(low, nan=-np.inf).max(axis=0)))
            return (f"floor (the anchor of {self.names[jf]} is "
                    f"{1e3 * float(np.nanmax(low[:, jf])):.0f} mm too low)")
        if what == "keep_out":
            return f"keep-out box (an anchor is {1e3 * figures['keep_out']:.0f} mm inside)"
        return (f"anchor clearance (an anchor is {1e3 * figures['anchor_clearance']:.0f} mm "
                f"too close to the limb's swept volume)")

    def layout(self, x: np.ndarray) -> tuple[np.ndarray, list[dict[str, Any]]]:
        """Anchors (relative to their rails' frames) and attachment entries of x."""
        rel, along, local, _ = self.decode(x[None, :])
        entries = [_range_entry(c.link, float(along[0, j]) if c.attach.kind == "along"
                                else np.nan, local[0, j])
                   for j, c in enumerate(self.cables)]
        return rel[0], entries

    def routes(self, x: np.ndarray) -> tuple[list[dict[str, Any] | None] | None, ...]:
        """Each cable's ``route`` entries of x: ``None`` for a straight cable; for a
        routed one a list, ``None`` where the frame keeps the guide as the base file has
        it."""
        guides = self.decode_guides(x[None, :])
        return tuple(None if not c.guides else [
            _range_entry(g.link, float(al[0]), vec[0]) if g.free else None
            for g, (al, vec) in zip(c.guides, guides[j], strict=True)]
            for j, c in enumerate(self.cables))


def single_fault_margins(W: np.ndarray, U: np.ndarray, G: np.ndarray, t_min: np.ndarray,
                         t_max: np.ndarray) -> np.ndarray:
    r"""The tension margins after each single cable is lost (P, m, K, 2) [N].

    Entry (p, j, k, 0) is the margin of candidate p's sample k without cable j (its
    column of W left out, the others within their own bounds) producing the task's
    joint torques :math:`U_k`; entry (p, j, k, 1) producing the limb's weight at rest,
    :math:`G(\theta_k)`, which is the supervisor's test for a hold
    (:meth:`~mbcdr_pin.safety.reactions.StopController.can_hold`).

    Args:
        W: structure matrices (P, K, n, m).
        U: the task's joint torques (K, n) [N m].
        G: the gravity torques at the samples (K, n) [N m].
        t_min, t_max: the cables' bounds (m,) [N].
    """
    P, K, n, m = W.shape
    t_min = np.broadcast_to(np.asarray(t_min, float), (m,))
    t_max = np.broadcast_to(np.asarray(t_max, float), (m,))
    UG = np.concatenate([np.broadcast_to(U, (P, K, n)), np.broadcast_to(G, (P, K, n))],
                        axis=1).reshape(P * 2 * K, n)
    out = np.empty((P, m, K, 2))
    for j in range(m):
        keep = np.delete(np.arange(m), j)
        Wj = W[..., keep]
        Wj = np.concatenate([Wj, Wj], axis=1).reshape(P * 2 * K, n, m - 1)
        mj = tension_margins(Wj, UG, t_min[keep], t_max[keep]).reshape(P, 2, K)
        out[:, j] = mj.transpose(0, 2, 1)
    return out


def _base_attachment(cab: Any) -> AttachmentRange:
    return _fixed_range(cab.attachment)


def _fixed_range(a: AttachmentSpec) -> AttachmentRange:
    """A cable file's point on a link (an attachment or a guide) as a range that does not
    move."""
    if a.point is not None:
        p = np.asarray(a.point, float)
        return AttachmentRange("point", p, p.copy(), link=a.link)
    assert a.along is not None  # the cable file has 'point' or 'along'
    off = np.asarray(a.offset, float)
    return AttachmentRange("along", off, off.copy(), a.along, a.along, link=a.link)


def _range_values(a: AttachmentRange, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The place in the range ``a`` of parameters xs (P, n_params) in [0, 1]: along (P,)
    (NaN for a point range) and the offset or point (P, 3) [m], link frame."""
    P = xs.shape[0]
    along = np.full(P, np.nan)
    i0 = 0
    if a.moves_along:
        along[:] = a.along_lo + xs[:, 0] * (a.along_hi - a.along_lo)
        i0 = 1
    elif a.kind == "along":
        along[:] = a.along_lo
    vec = np.broadcast_to(a.lo, (P, 3)).copy()
    for i, ax in enumerate(a.free_axes):
        vec[:, ax] = a.lo[ax] + xs[:, i0 + i] * (a.hi[ax] - a.lo[ax])
    return along, vec


def _range_start(a: AttachmentRange, spec: AttachmentSpec, distal: np.ndarray) -> list[float]:
    """The parameters in [0, 1] of the range ``a``'s place nearest to the cable file's
    point ``spec`` (a point on an 'along' range is projected onto the link's segment,
    ``distal`` its far end in the link frame)."""
    xs = []
    if a.kind == "along":
        b_al = spec.along
        off = spec.offset
        if b_al is None:  # a point on an 'along' range: project
            pt = np.asarray(spec.point, float)
            b_al = float(np.clip(pt @ distal / (distal @ distal), 0.0, 1.0))
            off = pt - b_al * distal
        if a.moves_along:
            xs.append(np.clip((b_al - a.along_lo) / (a.along_hi - a.along_lo), 0, 1))
        vec = np.asarray(off, float)
    else:
        pnt = spec.point
        vec = np.asarray(pnt, float) if pnt is not None else (
            spec.along * distal + spec.offset)
    for ax in a.free_axes:
        xs.append(np.clip((vec[ax] - a.lo[ax]) / (a.hi[ax] - a.lo[ax]), 0, 1))
    return [float(v) for v in xs]


def _range_entry(link: str, along: float, vec: np.ndarray) -> dict[str, Any]:
    """A cable file's ``{link, along, offset}`` or ``{link, point}`` entry (6 decimals)."""
    v = [round(float(x), 6) + 0.0 for x in vec]
    if np.isnan(along):
        return {"link": link, "point": v}
    return {"link": link, "along": round(float(along), 6), "offset": v}


def _exempt_pairs(cables: Sequence[_Cable]) -> set[tuple[int, int]]:
    """Pairs of cables that share a fixed anchor or a fixed cuff: they meet by design."""
    out = set()
    for i, ci in enumerate(cables):
        for j in range(i + 1, len(cables)):
            cj = cables[j]
            same_anchor = (ci.rail.kind == cj.rail.kind == "point"
                           and ci.rail.relative_to == cj.rail.relative_to
                           and np.allclose(ci.rail.lo, cj.rail.lo, atol=1e-9))
            ai, aj = ci.attach, cj.attach
            same_cuff = (ci.link == cj.link and ai.n_params == aj.n_params == 0
                         and ai.kind == aj.kind and abs(ai.along_lo - aj.along_lo) < 1e-12
                         and np.allclose(ai.lo, aj.lo, atol=1e-9))
            if same_anchor or same_cuff:
                out.add((i, j))
    return out


def _point_segment(a: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances from points a to segments [q0, q1], broadcast (..., 3)."""
    d = q1 - q0
    s = np.clip(np.sum((a - q0) * d, -1) / np.maximum(np.sum(d * d, -1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(a - (q0 + s[..., None] * d), axis=-1)


def _box_depth(a: np.ndarray, box: KeepOut) -> np.ndarray:
    """How deep points a (..., 3) are inside the box (0 outside) [m]."""
    depth = np.minimum(a - box.lo, box.hi - a).min(axis=-1)
    return np.maximum(0.0, depth)


# --------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------
class _ChunkMap:
    """A map-like for ``differential_evolution(workers=...)`` that evaluates the
    population in ``n`` vectorised chunks, one per worker process."""

    def __init__(self, problem: DesignProblem, n: int, state: dict[str, Any]) -> None:
        self.n = n
        self.state = state
        self.pool = ProcessPoolExecutor(n, initializer=_init_worker, initargs=(problem,))

    def __call__(self, func: Callable[[np.ndarray], float],
                 iterable: Iterable[np.ndarray]) -> list[float]:
        X = np.array(list(iterable))
        self.state["nfev"] += len(X)
        chunks = np.array_split(X, min(self.n, len(X)))
        out = list(self.pool.map(_score_chunk, chunks))
        return [float(v) for v in np.concatenate(out)]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


_WORKER_PROBLEM: DesignProblem | None = None


def _init_worker(problem: DesignProblem) -> None:
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = problem


def _score_chunk(X: np.ndarray) -> np.ndarray:
    assert _WORKER_PROBLEM is not None
    return _WORKER_PROBLEM.score(X)


@dataclass(frozen=True)
class SearchSettings:
    """How :func:`design_layout` searches (SciPy's differential evolution).

    Attributes:
        seed: the optimiser's seed: the search is deterministic for a given seed (when
            the time limit is not reached).
        time_limit: the search stops after this wall time [s].
        maxiter: at most this many generations.
        popsize: population size per parameter (SciPy's ``popsize``).
        workers: processes that share each generation (1: vectorised in this process).
        start: put the base layout's place in the frame into the first population.
        inflate: added to the capsules' radii and to the cable and anchor clearances [m]
            while searching (room for the samples between the design's samples; the
            optimum sits on its active constraints).
        tol: SciPy's relative convergence tolerance of the population's scores.
        progress: called after each generation with (generation, best margin, feasible).
    """

    seed: int = 0
    time_limit: float = 60.0
    maxiter: int = 10_000
    popsize: int = 10
    workers: int = 1
    start: bool = True
    inflate: float = 0.002
    tol: float = 1e-4
    progress: Callable[[int, float, bool], None] | None = None


def design_layout(robot: CableRobot, reference: Reference,
                  frame: DesignFrame | None = None, *,
                  cases: Sequence[tuple[CableRobot, Reference]] = (),
                  verify: Reference | None = None,
                  search: SearchSettings | None = None,
                  fault_tolerant: bool = False) -> DesignResult:
    """Search the frame for the layout with the largest worst-case tension margin.

    Args:
        robot: the robot (its cables' bounds, links and base layout).
        reference: the motion's samples to design for (its theta and U).
        frame: what may move (default :func:`default_frame`).
        cases: more (robot, reference) pairs the same layout must serve (other
            patients); the worst over all counts.
        verify: finer samples of the motion (for example every 0.01 s, as ``mbcdr
            check``): the result's figures are taken there, without ``inflate``; when the
            layout found fails there, the search goes on over both sample sets, from it.
        search: how the search runs (:class:`SearchSettings`; default its defaults).
        fault_tolerant: add the single-fault margin to the objective and to what a
            feasible layout needs (module docs; m − n ≥ 2).

    Returns:
        the :class:`DesignResult` of the best candidate.
    """
    t0 = time.perf_counter()
    cfg = search if search is not None else SearchSettings()
    seed, time_limit, maxiter, popsize = cfg.seed, cfg.time_limit, cfg.maxiter, cfg.popsize
    workers, start, inflate, tol, progress = cfg.workers, cfg.start, cfg.inflate, cfg.tol, \
        cfg.progress
    if frame is None:
        frame = default_frame(robot, reference)
    others = list(cases)
    ft = bool(fault_tolerant)
    problem = DesignProblem([(robot, reference), *others], frame, inflate=inflate,
                            fault_tolerant=ft)
    x_start = problem.start(robot) if start and problem.dim else None
    start_margin = None
    if start:
        start_margin = float(problem.evaluate(problem.start(robot)[None, :]).margin[0])
    found = []
    state: dict[str, Any] = {"gen": 0, "nfev": 0}
    x, stopped, population = _search(problem, x_start, seed, t0 + time_limit, maxiter,
                                     popsize, workers, tol, progress, state)
    # the final figures without the search's safety margin: on the verification samples,
    # or on the design's own (the cables no parameter moves are judged only there)
    final = DesignProblem([(robot, reference), *others], frame, inflate=0.0,
                          fault_tolerant=ft) if verify is None and inflate > 0.0 else problem
    if verify is not None:
        final = DesignProblem([(robot, verify), *others], frame, inflate=0.0,
                              fault_tolerant=ft)
        on_fine, on_design = final.evaluate(x[None, :]), problem.evaluate(x[None, :])
        if problem.dim and ((_feasible(on_design) and not _feasible(on_fine))
                            or (_usable(on_design) and not _usable(on_fine))):
            # feasible (or, fault-tolerant, usable) on the design's samples only: go on
            # over both sets, from the last population (x in it, and the base layout)
            found.append(x)
            both = DesignProblem([(robot, reference), (robot, verify), *others], frame,
                                 inflate=2.0 * inflate, fault_tolerant=ft)
            init = population
            if init is not None and x_start is not None:
                init = np.vstack([init[:-1], x_start[None, :]])
            x, again, _ = _search(both, x, seed + 1, max(t0 + time_limit,
                                                  time.perf_counter() + 0.25 * time_limit),
                                  maxiter, popsize, workers, tol, progress, state,
                                  init=init)
            what = "feasible" if _feasible(on_design) else "usable"
            stopped += f"; {what} on the design samples only, refined on both ({again})"
    # the best of what was found, and of the base layout, by the final samples' score
    pool = [x, *found, *([x_start] if x_start is not None else [])]
    x = pool[int(np.argmin(final.evaluate(np.array(pool)).score()))]
    ev = final.evaluate(x[None, :])
    binding, figures = final.explain(x)
    anchors, entries = final.layout(x)
    violations = {k: float(ev.violations[k][0]) for k in CONSTRAINTS}
    margin = float(ev.margin[0])
    return DesignResult(
        x=x, names=final.names, anchors=anchors,
        anchor_frames=tuple(c.rail.relative_to for c in final.cables),
        attachments=entries, routes=final.routes(x), margin=margin, violations=violations,
        feasible=_feasible(ev), binding=binding, evaluations=int(state["nfev"]),
        seconds=time.perf_counter() - t0, seed=seed, generations=int(state["gen"]),
        samples=final.K, stopped=stopped, parameters=final.dim,
        start_margin=start_margin, details=figures,
        fault_margin=None if ev.fault_margin is None else float(ev.fault_margin[0]))


def _usable(ev: Evaluation) -> bool:
    """Every constraint met and the motion tensionable (the single-fault margin aside)."""
    return bool(ev.total[0] <= 0.0 and ev.margin[0] >= 0.0)


def _feasible(ev: Evaluation) -> bool:
    return bool(ev.total[0] <= 0.0 and ev.margin[0] >= 0.0 and (
        ev.fault_margin is None or ev.fault_margin[0] >= HOLD_MARGIN))


#: The offsets of the scores' tiers (:meth:`Evaluation.score`): a tensionable layout's
#: score is below the first; a layout that is not tensionable (with the single-fault
#: margin) or that violates a constraint scores from the next ones up.
_TIERS: Final = (-_MARGIN_FLOOR, -3.0 * _MARGIN_FLOOR + 1.0)


def _converged(energies: np.ndarray, tol: float) -> bool:
    """The population's scores have converged: all in one tier of :meth:`Evaluation.score`
    (all feasible, or all violating a constraint, ...), with a spread of at most ``tol``
    relative to their mean within that tier. SciPy's own test (std <= tol |mean|) reads
    the penalty's offset as part of the score: a population that violates a constraint
    everywhere, by violations of a millimetre, has scores of 1e4 spread by 0.1 and
    "converged" after one generation."""
    E = energies[np.isfinite(energies)]
    if E.size < 2:
        return False
    tier = np.searchsorted(np.asarray(_TIERS), E, side="right")
    if np.any(tier != tier[0]):
        return False
    base = 0.0 if tier[0] == 0 else float(_TIERS[tier[0] - 1])
    shifted = E - base
    return bool(np.std(shifted) <= tol * abs(float(np.mean(shifted))) + 1e-12)


def _search(problem: DesignProblem, x0: np.ndarray | None, seed: int, deadline: float,
            maxiter: int, popsize: int, workers: int, tol: float,
            progress: Callable[[int, float, bool], None] | None,
            state: dict[str, Any], init: np.ndarray | None = None
            ) -> tuple[np.ndarray, str, np.ndarray | None]:
    """SciPy's differential evolution on ``problem`` until ``deadline`` (perf_counter):
    the best parameters, why it stopped, and the last population."""
    from scipy.optimize import differential_evolution

    if problem.dim == 0:
        state["nfev"] += 1
        return np.zeros(0), "nothing to move: every item of the frame is fixed", None

    def objective(X: np.ndarray) -> np.ndarray | float:
        if X.ndim == 1:
            state["nfev"] += 1
            return float(problem.score(X[None, :])[0])
        state["nfev"] += X.shape[1]
        return problem.score(X.T)  # vectorised: X is (dim, S)

    def callback(intermediate_result: Any) -> bool:
        state["gen"] += 1
        if progress is not None:
            f = float(intermediate_result.fun)
            progress(state["gen"], -f, f <= -_MARGIN_FLOOR)
        if time.perf_counter() > deadline:
            why["stopped"] = "time limit"
            return True
        if _converged(np.asarray(intermediate_result.population_energies, float), tol):
            why["stopped"] = "converged"
            return True
        return False

    gen0 = state["gen"]
    why = {"stopped": "converged"}
    chunk = _ChunkMap(problem, workers, state) if workers > 1 else None
    try:
        res = differential_evolution(
            objective, [(0.0, 1.0)] * problem.dim, strategy="best1bin", maxiter=maxiter,
            popsize=popsize, tol=0.0, atol=0.0, mutation=(0.5, 1.0), recombination=0.7,
            rng=np.random.default_rng(seed), callback=callback, polish=False,
            init="latinhypercube" if init is None else init, x0=x0, updating="deferred",
            vectorized=chunk is None, workers=chunk if chunk is not None else 1)
    finally:
        if chunk is not None:
            chunk.close()
    if state["gen"] - gen0 >= maxiter and why["stopped"] == "converged":
        why["stopped"] = f"maxiter ({maxiter})"
    return np.asarray(res.x, float), why["stopped"], getattr(res, "population", None)
