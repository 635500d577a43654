r"""``residual``: the forward kinematics' residual (the length mismatch no posture
explains, :math:`Z^T(\rho(\hat\theta^-) - \rho^\star)` with Z a basis of the null space of
W) exceeds ``residual``: an encoder or a load cell disagrees with the others. A robot with
as many cables as joints has none.

The estimator's noise model sets a floor: with Z orthonormal and :math:`Z^T J_c = 0`,
the residual's covariance is :math:`Z^T\Sigma_\rho Z` whatever the posture's, at most
:math:`\sigma_\rho^2` per direction (:mod:`mbcdr_pin.estimation.noise`); the limit is
at least :data:`~mbcdr_pin.safety.settings.RESIDUAL_SIGMAS` of :math:`\sigma_\rho`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec
from ..settings import RESIDUAL_SIGMAS


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    p = ctx.p
    if not p:
        return []
    s = ctx.settings
    res = np.full(p, max(s.residual, RESIDUAL_SIGMAS * s.length_std))
    ch = tuple(f"null direction {i}" for i in range(p))
    return [MonitorBlock({"r": -np.ones(p)}, res, ch), MonitorBlock({"r": np.ones(p)}, res, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    return f"forward-kinematics residual {z['r'][ch]:.3g} m (limit " \
           f"{max(s.residual, RESIDUAL_SIGMAS * s.length_std):g} m): an encoder or a " \
           "load cell disagrees"


MONITOR = MONITORS.register(MonitorSpec(
    name="residual", help="the forward kinematics' residual exceeds its limit", rows=rows,
    detail=detail, order=5))
