"""The passive elastic joint moments of the human leg: the published coefficients only.

Riener R, Edrich T (1999) Identification of passive elastic joint moments in the lower
extremities. J Biomech 32(5):539-544 (``docs/passive_joints.md``). In the paper's own
angles and signs (degrees; hip flexion, knee flexion and ankle *plantar*flexion positive;
each moment positive in the direction of its angle), every moment is

.. math:: M = \\sum_t s_t \\exp(c_{0,t} + c_{H,t}\\varphi_H + c_{K,t}\\varphi_K
          + c_{A,t}\\varphi_A) + d \\quad [N m]

:data:`TERMS` holds, per joint, the terms ``(s, c0, cH, cK, cA)`` [-, -, 1/deg, 1/deg,
1/deg] and :data:`CONSTANT` the constant d [N m]. :mod:`mbcdr_pin.model.leg_passive`
maps them to the model's joints and signs.
"""

from __future__ import annotations

from typing import Final

#: The paper's joints, proximal to distal (the leg roles).
JOINTS: Final = ("hip", "knee", "ankle")

#: Terms (s, c0, c_hip, c_knee, c_ankle) per joint, in the paper's angles [deg].
TERMS: Final = {
    "hip": ((1.0, 1.4655, -0.0750, -0.0034, 0.0),
            (-1.0, 1.3403, 0.0305, -0.0226, 0.0)),
    "knee": ((1.0, 1.800, 0.0217, -0.0352, -0.0460),
             (-1.0, -3.971, -0.0128, 0.0495, -0.0004),
             (1.0, 2.220, 0.0, -0.150, 0.0)),
    "ankle": ((1.0, 2.1016, 0.0, -0.0176, -0.0843),
              (-1.0, -7.9763, 0.0, 0.0008, 0.1949)),
}

#: The constant d of each moment [N m].
CONSTANT: Final = {"hip": 8.072, "knee": -4.820, "ankle": -1.792}

#: The paper's sign of each angle against the clinical one the model uses (flexion and
#: dorsiflexion positive): the paper's ankle angle is positive in plantarflexion.
SIGN: Final = {"hip": 1.0, "knee": 1.0, "ankle": -1.0}
