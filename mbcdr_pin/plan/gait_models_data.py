"""Coordinate names of the gait models that labs export, per leg role (a data table).

Each map gives, for the leg roles ``hip``, ``knee``, ``ankle``, the column that holds the
sagittal angle and its sign in our convention (hip flexion, knee flexion and ankle
dorsiflexion positive; docs/paper_corrections.md, "Signs and units"). ``{s}`` is the
side's letter (``r`` or ``l``), ``{S}`` its capital. The logic that uses them is in
:mod:`mbcdr_pin.plan.gait_models`.

Sources, read from the models' own files (opensim-org/opensim-models, ``Models/``):

* ``gait2392``, ``gait2354``, ``gait10dof18musc``: ``knee_angle_r`` has the range
  [-120, 10] deg, negative in flexion; ``hip_flexion_r`` and ``ankle_angle_r`` are
  positive in flexion and dorsiflexion.
* ``rajagopal`` (Rajagopal et al. 2016, ``Rajagopal2016.osim``, also its OpenSense
  variant): ``knee_angle_r`` has the range [0, 120] deg, positive in flexion.
* ``plugingait``: Vicon's Plug-in Gait model outputs in a C3D, points ``RHipAngles``,
  ``RKneeAngles``, ``RAnkleAngles`` (``L...`` on the left) whose first component is the
  sagittal angle, flexion and dorsiflexion positive (Plug-in Gait Reference Guide).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

_OPENSIM_KNEE_NEGATIVE = MappingProxyType({
    "hip": ("hip_flexion_{s}", 1.0),
    "knee": ("knee_angle_{s}", -1.0),
    "ankle": ("ankle_angle_{s}", 1.0),
})

#: Built-in maps: model name -> {role: (column pattern, sign)}.
GAIT_MODEL_MAPS: Final = MappingProxyType({
    "gait2392": _OPENSIM_KNEE_NEGATIVE,
    "gait2354": _OPENSIM_KNEE_NEGATIVE,
    "gait10dof18musc": _OPENSIM_KNEE_NEGATIVE,
    "rajagopal": MappingProxyType({
        "hip": ("hip_flexion_{s}", 1.0),
        "knee": ("knee_angle_{s}", 1.0),
        "ankle": ("ankle_angle_{s}", 1.0),
    }),
    "plugingait": MappingProxyType({
        "hip": ("{S}HipAngles.x", 1.0),
        "knee": ("{S}KneeAngles.x", 1.0),
        "ankle": ("{S}AnkleAngles.x", 1.0),
    }),
})

#: The models whose coordinate names are the same; told apart by the knee's sign.
OPENSIM_KNEE_NEGATIVE_MODELS: Final = ("gait2392", "gait2354", "gait10dof18musc")
OPENSIM_KNEE_POSITIVE_MODELS: Final = ("rajagopal",)

#: Side name -> the letter of the coordinate names.
SIDE_LETTERS: Final = MappingProxyType({"right": "r", "left": "l"})
