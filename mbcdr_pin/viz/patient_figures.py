r"""The patient-cooperative view of a run with an active patient: what therapists read,
against the percentage of the task's cycle (``docs/patient.md``).

Drawn by :func:`~mbcdr_pin.viz.plots.write_figures` as ``patient_cycle.png`` when the
Result has the patient's fields (``tau_patient``, ``tau_cables``, ``theta_intent``).
Three panels, one line per joint (the mean over the run's whole cycles):

* the interaction torque, the cables' joint torque :math:`J_c^T T` [N m];
* the patient's and the robot's power, :math:`\tau_p^T\dot\theta` and
  :math:`(J_c^T T)^T\dot\theta` [W];
* the joint error against the reference and against the patient's intent [deg];
* with the path mode (``path_distance`` logged), a fourth: the end effector's distance
  to the path [mm] beside the tunnel's width, and the share of each cycle spent outside
  the tunnel.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ResultError
from ..report.metrics import tunnel_width
from ..sim.result import Result
from .fixed_layout import FixedMargins

__all__ = ["PATIENT_CYCLE_NAME", "fig_patient_cycle"]

#: File stem of the figure.
PATIENT_CYCLE_NAME: Final = "patient_cycle"
#: Points per cycle the cycles are averaged on [-].
_BINS: Final = 200


def _cycle_mean(t: np.ndarray, x: np.ndarray, period: float) -> np.ndarray:
    """x averaged over the whole cycles in :data:`_BINS` bins of the cycle (bins, ...)."""
    whole = int((t[-1] - t[0] + 1e-9) // period)
    keep = (t - t[0]) < max(whole, 1) * period - 1e-9
    phase = np.mod(t[keep] - t[0], period) / period
    b = np.minimum((phase * _BINS).astype(int), _BINS - 1)
    out = np.zeros((_BINS, *x.shape[1:]))
    count = np.bincount(b, minlength=_BINS).astype(float)
    for k in range(_BINS):
        if count[k]:
            out[k] = x[keep][b == k].mean(axis=0)
    return out


def fig_patient_cycle(result: Result) -> Figure:
    """Interaction torque, powers and errors against % of the cycle (module docs)."""
    a, meta = result.arrays, result.meta
    period = float(meta.period or 0.0)
    if not period > 0.0:
        raise ResultError("the patient-cycle figure needs the task's period")
    t = a["t"]
    dth, th = a["dtheta"], a["theta"]
    tc, tp = a["tau_cables"], a["tau_patient"]
    names = list(meta.joint_names) or [f"joint {i}" for i in range(th.shape[1])]
    pct = 100.0 * (np.arange(_BINS) + 0.5) / _BINS
    tunnel = tunnel_width(result)
    rows = 3 if tunnel is None else 4
    fig = Figure(figsize=(8.0, 3.0 * rows), layout=FixedMargins())
    axes = fig.subplots(rows, 1, sharex=True)
    ax1, ax2, ax3 = axes[:3]
    torque = _cycle_mean(t, tc, period)
    for i, name in enumerate(names):
        ax1.plot(pct, torque[:, i], color=f"C{i}", label=name)
    ax1.set_ylabel("J_c^T T [N m]")
    ax1.set_title("interaction torque (the robot's joint torque)")
    power = _cycle_mean(t, np.stack([np.sum(tp * dth, axis=1), np.sum(tc * dth, axis=1)],
                                    axis=1), period)
    ax2.plot(pct, power[:, 0], color="C3", label="patient")
    ax2.plot(pct, power[:, 1], color="C0", label="robot")
    ax2.set_ylabel("power [W]")
    ax2.set_title("the patient's and the robot's power")
    err_ref = _cycle_mean(t, np.degrees(th - a["theta_d"]), period)
    err_int = _cycle_mean(t, np.degrees(th - a["theta_intent"]), period)
    for i, name in enumerate(names):
        ax3.plot(pct, err_ref[:, i], color=f"C{i}", label=f"{name} - reference")
        ax3.plot(pct, err_int[:, i], color=f"C{i}", linestyle="--",
                 label=f"{name} - intent")
    ax3.set_ylabel("error [deg]")
    ax3.set_title("joint error against the reference (solid) and the intent (dashed)")
    if tunnel is not None:
        ax4 = axes[3]
        d = np.asarray(a["path_distance"], float)[:, 0]
        outside = (d > tunnel).astype(float)
        ax4.plot(pct, 1e3 * _cycle_mean(t, d, period), color="C0", label="distance (mean)")
        ax4.axhline(1e3 * tunnel, color="C3", linestyle="--", label="tunnel width")
        share = 100.0 * _cycle_mean(t, outside, period)
        ax4.fill_between(pct, 0.0, share * (1e3 * tunnel) / 100.0, color="C1", alpha=0.3,
                         step="mid", label="outside (share of cycles, to the width)")
        ax4.set_ylabel("distance to the path [mm]")
        ax4.set_title(f"the end effector's distance to the path: outside the tunnel "
                      f"{100.0 * float(np.mean(outside)):.1f} % of the run")
    axes[-1].set_xlabel(f"cycle [%] (one cycle = {period:.3f} s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, 100.0)
        ax.legend(fontsize="small", loc="best", ncol=2)
    fig.suptitle("Patient-cooperative measures over the cycle")
    return fig
