"""The workspace map as a PNG heatmap and a CSV (``mbcdr workspace``).

The heatmap shows the tension margin over the two joints (blue: feasible, red:
infeasible, on a scale centred at 0 N), the feasible boundary (margin = 0, a thick black
contour) and margin contours, and the motion's path on top (white with a black edge;
its infeasible samples, if any, as red crosses). Revolute joints are drawn in degrees,
prismatic ones in metres; the CSV keeps SI units (rad or m, N). Drawn with Matplotlib's
object API on the Agg canvas.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from ..analysis.workspace import WorkspaceMap
from ..files import atomic_path, atomic_write_text

__all__ = ["write_workspace_csv", "write_workspace_png"]

DPI = 120


def _scale(kind: str) -> tuple[float, str]:
    return (180.0 / np.pi, "deg") if kind == "revolute" else (1.0, "m")


def write_workspace_png(ws: WorkspaceMap, path: str | Path, *,
                        title: str = "", notes: Sequence[str] = ()) -> Path:
    """Write the heatmap of ``ws`` to ``path`` (PNG).

    Its title says what is mapped (the wrench-feasible workspace over the two grid
    joints), then ``title`` (what it was computed for: the model, the cables), then how
    (static or with the motion's speeds, and the other joints).
    """
    s0, u0 = _scale(ws.kinds[0])
    s1, u1 = _scale(ws.kinds[1])
    x, y = ws.axes[0] * s0, ws.axes[1] * s1
    M = ws.margin
    finite = M[np.isfinite(M)]
    top = float(finite.max()) if finite.size else 1.0
    vmax = max(top, 1.0)
    vmin = min(float(finite.min()) if finite.size else -1.0, -1.0)
    vmin = max(vmin, -vmax)  # a deep infeasible region would wash out the scale
    norm = TwoSlopeNorm(vcenter=0.0, vmin=vmin, vmax=vmax)
    shown = np.clip(np.nan_to_num(M, nan=vmin, neginf=vmin), vmin, vmax)
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(x, y, shown.T, cmap="RdBu", norm=norm, shading="nearest")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("static tension margin [N] (feasible >= 0)")
    if np.any(M >= 0) and np.any(M < 0):
        cs0 = ax.contour(x, y, shown.T, levels=[0.0], colors="black", linewidths=2.0)
        ax.clabel(cs0, fmt="0 N", fontsize=8)
    if top > 0:
        step = _nice_step(top / 5.0)
        levels = np.arange(step, top, step)
        if levels.size:
            cs = ax.contour(x, y, shown.T, levels=levels, colors="black", linewidths=0.6,
                            linestyles="dotted")
            ax.clabel(cs, fmt="%g N", fontsize=7)
    if ws.path is not None:
        px, py = ws.path[:, 0] * s0, ws.path[:, 1] * s1
        ax.plot(px, py, color="black", linewidth=3.2)
        ax.plot(px, py, color="white", linewidth=1.6, label="the motion's path")
        ax.plot(px[:1], py[:1], "o", color="white", markeredgecolor="black", markersize=6,
                label="start")
        if ws.path_margin is not None and np.any(ws.path_margin < 0):
            bad = ws.path_margin < 0
            ax.plot(px[bad], py[bad], "x", color="red", markersize=5,
                    label=f"infeasible samples ({int(bad.sum())})")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    ax.set_xlabel(f"{ws.joints[0]} [{u0}]")
    ax.set_ylabel(f"{ws.joints[1]} [{u1}]")
    others = [f"{j} = {v:g}" for j, v in ws.fixed.items()]
    if ws.along:
        others.append(f"{', '.join(ws.along)} along the motion (worst case)")
    mode = "with the motion's velocities and accelerations" if ws.speed else \
        "static (gravity only)"
    sub = f"{mode}; " + ("; ".join(others) if others else "no other joints")
    head = f"Wrench-feasible workspace over {ws.joints[0]} and {ws.joints[1]}"
    ax.set_title("\n".join(p for p in (head, title, sub) if p), fontsize=9)
    if notes:
        fig.text(0.01, 0.005, "  ".join(notes), fontsize=7, ha="left", va="bottom")
    out = Path(path)
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return out


def write_workspace_csv(ws: WorkspaceMap, path: str | Path) -> Path:
    """Write every grid point of ``ws`` (joint values in rad or m, margin in N)."""
    u = ["m" if k == "prismatic" else "rad" for k in ws.kinds]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{ws.joints[0]}[{u[0]}]", f"{ws.joints[1]}[{u[1]}]", "margin[N]",
                "feasible"])
    for a, b, m in ws.rows():
        w.writerow([f"{a:.9g}", f"{b:.9g}", f"{m:.6g}", int(m >= 0.0)])
    return atomic_write_text(path, buf.getvalue())


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, at least x/2."""
    if x <= 0:
        return 1.0
    p = 10.0 ** np.floor(np.log10(x))
    for f in (1.0, 2.0, 5.0, 10.0):
        if f * p >= x * 0.75:
            return float(f * p)
    return float(10 * p)
