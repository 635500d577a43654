r"""The clinical view of a gait run: joint angles in degrees over the gait cycle (leg).

Drawn by :func:`~mbcdr_pin.viz.plots.write_figures` as ``gait_cycle.png`` when the task
is a gait cycle of a leg whose cable file sets the roles (``meta.task["gait_roles"]``:
the normative gait, or a recorded cycle). One panel per role (hip, knee, ankle), the
angle [deg] against the percentage of the gait cycle (0 % at the cycle's start: heel
strike for the normative gait and for a recorded cycle found automatically):

* the normative band: the built-in mean curve (:func:`~mbcdr_pin.plan.gait.
  normative_gait_angles`) ± :data:`~mbcdr_pin.plan.gait_data.GAIT_BAND_SD_DEG`;
* the reference :math:`\theta_d` over one cycle;
* the actual :math:`\theta` of every cycle the run played, one line each.

Signs are clinical: flexion and dorsiflexion positive.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

import numpy as np
from matplotlib.figure import Figure

from ..config.leg_roles import LEG_ROLES
from ..exceptions import ResultError
from ..plan.gait import normative_gait_angles
from ..plan.gait_data import GAIT_BAND_SD_DEG
from ..sim.result import Result
from .fixed_layout import FixedMargins

__all__ = ["GAIT_CYCLE_NAME", "cycle_phase", "fig_gait_cycle"]

#: File stem of the figure.
GAIT_CYCLE_NAME: Final = "gait_cycle"
_ROLE_TITLE: Final = {"hip": "hip flexion (+) / extension (-)",
                      "knee": "knee flexion (+) / extension (-)",
                      "ankle": "ankle dorsiflexion (+) / plantarflexion (-)"}


def cycle_phase(t: np.ndarray, stride: float) -> tuple[np.ndarray, np.ndarray]:
    """The percentage of the gait cycle [0, 100) and the cycle index of each time."""
    k = np.floor(t / stride + 1e-9)
    return 100.0 * (t / stride - k), k.astype(int)


def fig_gait_cycle(result: Result) -> Figure:
    """Joint angles [deg] against % of the gait cycle, with the normative band."""
    a, meta = result.arrays, result.meta
    task: Mapping[str, Any] = meta.task if isinstance(meta.task, Mapping) else {}
    roles = task.get("gait_roles") or {}
    names = list(meta.joint_names)
    if any(r not in roles or roles[r] not in names for r in LEG_ROLES):
        raise ResultError("the gait-cycle figure needs the roles hip, knee and ankle of "
                          "driven joints in the result's task")
    span = float(task.get("span_s") or meta.period or 0.0)
    stride = span / max(1, int(task.get("cycles") or 1))
    if not stride > 0.0:
        raise ResultError("the gait-cycle figure needs the task's period")
    t, theta, theta_d = a["t"], a["theta"], a["theta_d"]
    pct, idx = cycle_phase(t - t[0], stride)
    s = np.linspace(0.0, 1.0, 201)
    norm = np.degrees(normative_gait_angles(s))
    fig = Figure(figsize=(8.0, 9.0), layout=FixedMargins())
    axes = fig.subplots(3, 1, sharex=True)
    first = idx == 0
    for j, (role, ax) in enumerate(zip(LEG_ROLES, axes, strict=True)):
        i = names.index(roles[role])
        sd = GAIT_BAND_SD_DEG[role]
        band = ax.fill_between(100.0 * s, norm[:, j] - sd, norm[:, j] + sd, color="0.85",
                               linewidth=0, label=f"normative ± {sd:g} deg")
        ax.plot(100.0 * s, norm[:, j], color="0.45", linestyle=":", linewidth=1.2,
                label="normative mean")
        ax.plot(pct[first], np.degrees(theta_d[first, i]), color="C0", linestyle="--",
                linewidth=1.4, label=r"reference $\theta_d$", zorder=3)
        for c in np.unique(idx):
            sel = idx == c
            if np.count_nonzero(sel) < 2:
                continue
            ax.plot(pct[sel], np.degrees(theta[sel, i]), color="C3", linewidth=0.9,
                    alpha=0.8, label=r"actual $\theta$" if c == idx[0] else None)
        ax.set_title(f"{_ROLE_TITLE[role]}: joint {roles[role]}")
        ax.set_ylabel("angle [deg]")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, 100.0)
        # every panel names its own band's width; the first one also the lines
        ax.legend(handles=None if j == 0 else [band], fontsize="small", loc="best")
    axes[-1].set_xlabel(f"gait cycle [%] (one cycle = {stride:.3f} s)")
    fig.suptitle("Joint angles over the gait cycle")
    return fig
