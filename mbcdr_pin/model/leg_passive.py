r"""The leg's passive elastic joint moments (Riener and Edrich 1999), on the model's joints.

The cable file's ``roles`` name the joints that play hip, knee and ankle; with them, every
role's moment of :mod:`~mbcdr_pin.model.leg_passive_data` becomes exponential terms of
:class:`~mbcdr_pin.model.passive.PassiveJoints` in the model's clinical angles θ [rad]
(flexion and dorsiflexion positive). With the paper's angle of role X,
:math:`\varphi_X = \sigma_X \tfrac{180}{\pi}\theta_X` [deg], and its moment
:math:`M_X` positive along :math:`\varphi_X`,

.. math:: \tau_X = \sigma_X\, \lambda\, M_X(\varphi_H, \varphi_K, \varphi_A)

(σ: :data:`~mbcdr_pin.model.leg_passive_data.SIGN`, λ: ``leg_scale``, 1 by default: the
published moments, not scaled with the patient; ``docs/passive_joints.md`` says why). A
role the cable file does not name contributes no moment, and its angle is taken at the
paper's zero in the other roles' terms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from . import leg_passive_data as data

__all__ = ["leg_passive_terms"]


def leg_passive_terms(roles: Mapping[str, str], joints: Sequence[str], scale: float = 1.0
                      ) -> tuple[np.ndarray, np.ndarray]:
    r"""The leg's passive moments as exponential terms on the model's joints.

    Args:
        roles: leg role -> driven joint (the cable file's ``roles``).
        joints: the driven joints, in the model's order (n of them).
        scale: the factor λ on every moment [-].

    Returns:
        ``(terms (E, 3 + n), bias (n,))``: each row of ``terms`` is ``[joint index,
        amplitude a [N m], c0 [-], slopes (n,) [1/rad]]`` for the term
        :math:`a\exp(c_0 + c\cdot\theta)`; ``bias`` the constant moments [N m].
    """
    n = len(joints)
    index = {role: joints.index(j) for role, j in roles.items() if role in data.JOINTS}
    deg = 180.0 / math.pi
    rows = []
    bias = np.zeros(n)
    for role, terms in data.TERMS.items():
        if role not in index:
            continue
        i = index[role]
        sigma = data.SIGN[role]
        for s, c0, *slopes in terms:
            row = np.zeros(3 + n)
            row[0] = i
            row[1] = sigma * scale * s
            row[2] = c0
            for other, c in zip(data.JOINTS, slopes, strict=True):
                if other in index:
                    row[3 + index[other]] += c * data.SIGN[other] * deg
            rows.append(row)
        bias[i] += sigma * scale * data.CONSTANT[role]
    terms_arr = np.array(rows, dtype=float).reshape(len(rows), 3 + n)
    return terms_arr, bias
