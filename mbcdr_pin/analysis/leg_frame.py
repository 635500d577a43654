"""The leg's default design frame: the search space of the first release's layout search.

Used by :func:`~mbcdr_pin.analysis.design.default_frame` when the cable file sets
``roles:`` (the leg presets). In the plane of the gait, from the hip joint's centre at
home (forward: where hip flexion moves the foot; up: against gravity):

* every anchor in the box forward ∈ [-1.2, 1.2] m, up ∈ [-0.95, 0.9] m, at the base
  anchor's lateral offset from the hip (0 for the shipped layout: in the leg's plane);
* outside the trunk: no anchor with |forward| < 0.25 m above 0.1 m below the hip (a
  keep-out box), at least 0.10 m from every limb surface over the motion, and 0.05 m
  above the floor (where ``floor:`` is set);
* cuffs ``along`` the thigh or shank within [0.2, 0.85] of the segment, on the base
  cuff's side (front or back, the sign of its offset), on the skin: the offset's length
  is the segment's radius (its collision capsule's) plus a 1 cm cuff, so that the frame
  scales with the patient;
* the foot's ``point`` cuffs (the heel and the toe frames) fixed.

Which links and sides carry the cuffs is the base layout's (the first release searched
ten such patterns and kept thigh back, shank front, toe and heel, the shipped layout);
a frame file can name other links.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from ..config.frame import AnchorRail, AttachmentRange, CableFrame, DesignFrame, KeepOut
from ..model.robot import CableRobot
from .geometry import limb_capsules, up_direction

__all__ = ["leg_frame"]

#: Where anchors may go, from the hip at home: forward and up ranges [m].
FORWARD: Final = (-1.2, 1.2)
UP: Final = (-0.95, 0.9)
#: The trunk: no anchor with |forward| below this above TRUNK_BELOW_HIP [m].
TRUNK_HALF_DEPTH: Final = 0.25
TRUNK_BELOW_HIP: Final = 0.1
#: Cuffs along the thigh and shank, as fractions of the segment.
ALONG: Final = (0.2, 0.85)
#: Cuff thickness: the cuff's cable point sits this far outside the skin [m].
CUFF: Final = 0.01
#: Anchors at least this far from every limb surface over the motion [m].
LIMB_CLEARANCE: Final = 0.10
#: Anchors at least this high above the floor [m].
FLOOR_CLEARANCE: Final = 0.05
#: A large extent for the keep-out box's open sides [m].
_FAR: Final = 5.0


def leg_frame(robot: CableRobot) -> DesignFrame | None:
    """The leg's default frame (see the module docstring), or ``None`` when the cable
    file has no hip role or the gait's plane is not along the world axes."""
    hip = robot.config.roles.get("hip")
    if hip is None:
        return None
    up = up_direction(robot)
    bent = robot.home.copy()
    bent[list(robot.joint_names).index(hip)] += 0.1
    last = robot.joint_names[-1]
    fwd = robot.frame_position(last, bent) - robot.frame_position(last, robot.home)
    fwd -= (fwd @ up) * up
    if np.linalg.norm(fwd) < 1e-9 or np.linalg.norm(up) < 1e-9:
        return None
    fwd /= np.linalg.norm(fwd)
    i_f, i_u = int(np.argmax(np.abs(fwd))), int(np.argmax(np.abs(up)))
    if abs(abs(fwd[i_f]) - 1.0) > 1e-6 or abs(abs(up[i_u]) - 1.0) > 1e-6 or i_f == i_u:
        return None
    i_l = 3 - i_f - i_u
    s_f, s_u = float(np.sign(fwd[i_f])), float(np.sign(up[i_u]))

    def box(f: tuple[float, float], u: tuple[float, float],
            lateral: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.zeros(3), np.zeros(3)
        lo[i_f], hi[i_f] = sorted((s_f * f[0], s_f * f[1]))
        lo[i_u], hi[i_u] = sorted((s_u * u[0], s_u * u[1]))
        lo[i_l], hi[i_l] = lateral
        return lo, hi

    radius: dict[int, float] = {}
    for c in limb_capsules(robot):
        radius[c.joint] = max(radius.get(c.joint, 0.0), c.radius)
    model = robot.model
    cables = []
    for cab in robot.config.cables:
        lat = float(cab.anchor.point[i_l]) if cab.anchor.relative_to == hip else 0.0
        lo, hi = box(FORWARD, UP, (lat, lat))
        rail = AnchorRail("box", lo, hi, hip)
        att = None
        a = cab.attachment
        if a.along is not None:
            jid = int(model.frames[model.getFrameId(a.link)].parentJoint)
            off = np.asarray(a.offset, float)
            norm = float(np.linalg.norm(off))
            if norm > 0.0 and jid in radius:
                off = off / norm * (radius[jid] + CUFF)
            att = AttachmentRange("along", off, off.copy(), ALONG[0], ALONG[1], link=a.link)
        cables.append(CableFrame(cab.name, rail, att))
    k_lo, k_hi = box((-TRUNK_HALF_DEPTH, TRUNK_HALF_DEPTH), (-TRUNK_BELOW_HIP, _FAR),
                     (-_FAR, _FAR))
    return DesignFrame(
        cables=tuple(cables), keep_out=(KeepOut(k_lo, k_hi, hip),),
        anchor_clearance=LIMB_CLEARANCE, floor_clearance=FLOOR_CLEARANCE,
        source="the leg's default frame (anchors from the hip: forward -1.2..1.2 m, up "
        "-0.95..0.9 m, out of the trunk; thigh and shank cuffs along 0.2..0.85; heel and "
        "toe fixed)")
