"""What the MuJoCo benchmarks share to write an MJCF from a Pinocchio model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def vec(v) -> str:
    """The numbers of ``v`` as MJCF writes a vector (full precision, space-separated)."""
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def joint_axis(model: pin.Model, i: int) -> tuple[str, np.ndarray]:
    """('hinge' | 'slide', axis in the joint frame) of 1-DOF joint i: its motion subspace."""
    data = model.createData()
    J = pin.computeJointJacobian(model, data, pin.neutral(model), i)[:, model.joints[i].idx_v]
    lin, ang = J[:3], J[3:]
    if np.linalg.norm(ang) > 0.5:
        return "hinge", ang / np.linalg.norm(ang)
    return "slide", lin / np.linalg.norm(lin)
