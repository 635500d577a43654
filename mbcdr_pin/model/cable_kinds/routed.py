"""The routed cable: from the winch exit through guides on the links to the attachment.

The cable file's ``route:`` lists the guides in order from the winch
(``docs/routing.md``); the length and the row of J_c are the segment sums of
:class:`~mbcdr_pin.model.cable_kinds.base.Cable` (eqs. R1, R2). The checks here refuse
what would make a segment's direction undefined: two consecutive points at one place on
one body, and a segment of zero length at the home posture.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...config import CableConfig
from ...exceptions import ConfigError
from .base import Cable, register

__all__ = ["MIN_SEGMENT", "RoutedCable"]

#: The shortest segment accepted at the home posture [m].
MIN_SEGMENT = 1e-6


@register
class RoutedCable(Cable):
    """A cable with ``route:`` (:class:`~mbcdr_pin.model.cable_kinds.base.Cable`)."""

    kind = "routed"

    @classmethod
    def accepts(cls, cfg: CableConfig) -> bool:
        return bool(cfg.route)

    def check(self, home_points: np.ndarray, file: str | Path | None = None) -> None:
        """Refuse two consecutive points at one place on one body, and a segment shorter
        than :data:`MIN_SEGMENT` at home (``home_points``: :meth:`world_points` at home).

        Raises:
            ConfigError: naming the later point's key.
        """
        for k in range(self.n_points - 1):
            a, b = self.points[k], self.points[k + 1]
            if a.joint == b.joint and a.frame is not None and b.frame is not None and \
                    float(np.linalg.norm(a.local - b.local)) < MIN_SEGMENT:
                raise ConfigError(f"at the same place on '{b.link}' as the point before it: "
                                  "move one of them or drop one", file=file, key=b.key,
                                  value=b.link)
            s = float(np.linalg.norm(home_points[k] - home_points[k + 1]))
            if s < MIN_SEGMENT:
                raise ConfigError(f"the segment to this point has length {s:.3g} m at home "
                                  f"(at least {MIN_SEGMENT:g} m)", file=file, key=b.key,
                                  value=b.link)
