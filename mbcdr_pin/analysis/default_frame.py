"""The default design frames: what ``mbcdr design`` may move without ``--frame``.

:func:`default_frame` gives a leg (a cable file with ``roles:``) the leg's frame
(:func:`~mbcdr_pin.analysis.leg_frame.leg_frame`), and any other model the generic frame
(:func:`generic_frame`).
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
import pinocchio as pin

from ..config.frame import AnchorRail, AttachmentRange, CableFrame, DesignFrame
from ..exceptions import ModelError
from ..model.robot import CableRobot
from ..plan.reference import Reference
from .geometry import limb_capsules

__all__ = ["GENERIC_ALONG", "GENERIC_ANCHOR_CLEARANCE", "GENERIC_BOX_MARGIN",
           "GENERIC_MIN_MARGIN", "default_frame", "generic_frame"]


# --------------------------------------------------------------------------------------
#: The generic default frame: anchors in the motion's bounding box enlarged by this
#: fraction of its largest side on every side (at least :data:`GENERIC_MIN_MARGIN`).
GENERIC_BOX_MARGIN: Final = 0.5
GENERIC_MIN_MARGIN: Final = 0.2  # [m]
#: The generic default frame's cuffs: ``along`` within this range of each cable's link.
GENERIC_ALONG: Final = (0.1, 0.9)
#: The generic default frame's anchor clearance from the limbs' swept volume [m].
GENERIC_ANCHOR_CLEARANCE: Final = 0.05


def default_frame(robot: CableRobot, reference: Reference) -> DesignFrame:
    """The frame used without ``--frame``.

    A cable file with ``roles:`` (the leg presets) gets the leg's frame
    (:func:`~mbcdr_pin.analysis.leg_frame.leg_frame`, the search space of the first
    release's layout search). Any other model gets the generic frame
    (:func:`generic_frame`).
    """
    if robot.config.roles:
        from .leg_frame import leg_frame

        frame = leg_frame(robot)
        if frame is not None:
            return frame
    return generic_frame(robot, reference)


def generic_frame(robot: CableRobot, reference: Reference) -> DesignFrame:
    """The generic default frame of any model.

    * **Anchors**: each in a box around the chain, world axes: the bounding box of the
      limbs (capsule ends, else link origins) over the motion, enlarged on every side by
      :data:`GENERIC_BOX_MARGIN` of its largest side (at least
      :data:`GENERIC_MIN_MARGIN`), widened to hold the base anchor. When every driven
      joint's axis is along one world axis (a planar chain), the anchors keep their base
      coordinate along it (the box is flat there). An anchor ``relative_to`` a frame
      keeps that frame.
    * **Attachments**: ``along`` each cable's own link within :data:`GENERIC_ALONG`
      (widened to hold the base cuff), at the base cuff's offset from the segment axis;
      a ``point`` cuff is taken as along plus offset when it projects onto its segment
      (else it stays fixed).
    * **Limits**: cables 2 cm apart, anchors :data:`GENERIC_ANCHOR_CLEARANCE` from the
      limbs' swept volume, cond(W) ≤ 100, no keep-out boxes.
    """
    data = robot.model.createData()
    pts = []
    caps = limb_capsules(robot)
    for th in reference.theta:
        pin.framesForwardKinematics(robot.model, data, th)
        if caps:
            for c in caps:
                Mi = data.oMi[c.joint]
                pts += [Mi.act(c.p0), Mi.act(c.p1)]
        else:
            pts += [data.oMi[i].translation.copy() for i in range(robot.model.njoints)]
            pts += [data.oMf[f].translation.copy() for f in range(robot.model.nframes)]
    pts_arr = np.array(pts)
    lo, hi = pts_arr.min(axis=0), pts_arr.max(axis=0)
    grow = max(GENERIC_BOX_MARGIN * float(np.max(hi - lo)), GENERIC_MIN_MARGIN)
    lo, hi = lo - grow, hi + grow
    flat = _planar_axis(robot)
    d0 = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d0, robot.home)
    cables = []
    for cab in robot.config.cables:
        rel = cab.anchor.relative_to
        o = d0.oMf[robot.model.getFrameId(rel)].translation.copy() if rel else np.zeros(3)
        base = np.asarray(cab.anchor.point, float)
        blo = np.minimum(lo - o, base)
        bhi = np.maximum(hi - o, base)
        if flat is not None:
            blo[flat] = bhi[flat] = base[flat]
        rail = AnchorRail("box", blo, bhi, rel)
        att = _generic_attachment(robot, cab)
        cables.append(CableFrame(cab.name, rail, att))
    return DesignFrame(cables=tuple(cables), anchor_clearance=GENERIC_ANCHOR_CLEARANCE,
                       source="the generic default frame (anchors in a box around the "
                       "motion, cuffs along each cable's link)")


def _generic_attachment(robot: CableRobot, cab: Any) -> AttachmentRange | None:
    a = cab.attachment
    try:
        d = robot.distal_point(a.link)
    except ModelError:
        return None  # fixed
    if a.point is not None:
        p = np.asarray(a.point, float)
        al = float(p @ d / (d @ d))
        if not 0.0 <= al <= 1.0:
            return None
        off = p - al * d
    else:
        al, off = float(a.along), np.asarray(a.offset, float)
    return AttachmentRange("along", off, off.copy(), min(GENERIC_ALONG[0], al),
                           max(GENERIC_ALONG[1], al), link=a.link)


def _planar_axis(robot: CableRobot) -> int | None:
    """The world axis along which every driven joint turns or across which it slides,
    when there is one (a planar chain), else None."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, robot.home)
    J = data.J.reshape(6, -1)
    normals = []
    for k in range(robot.n_dof):
        w, v = J[3:, k], J[:3, k]
        if np.linalg.norm(w) > 1e-9:
            normals.append(w / np.linalg.norm(w))
        elif np.linalg.norm(v) > 1e-9:
            normals.append(None)  # a slider: any axis across it
    axis = None
    for ax in range(3):
        e = np.zeros(3)
        e[ax] = 1.0
        ok = True
        for k, nrm in enumerate(normals):
            if nrm is None:
                if abs(J[:3, k] @ e) > 1e-9 * np.linalg.norm(J[:3, k]):
                    ok = False
            elif abs(abs(nrm @ e) - 1.0) > 1e-9:
                ok = False
        if ok and normals:
            axis = ax
            break
    return axis
