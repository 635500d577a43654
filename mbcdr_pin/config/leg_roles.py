"""The leg's joint roles, the one place the generic config names them.

A cable file switches the leg presets on with ``roles: {hip: ..., knee: ..., ankle: ...}``
(the joint that plays each role). The normative gait (``task: {type: gait}``) needs all
three; the ``convergence`` and ``disturbance`` scenarios use the paper's hip-and-knee case
when they are set (:mod:`mbcdr_pin.sim.leg_presets`).
"""

from __future__ import annotations

from typing import Final

#: The roles a cable file may map to joints, proximal to distal.
LEG_ROLES: Final = ("hip", "knee", "ankle")
