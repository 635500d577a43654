"""The paper's figures from a :class:`~mbcdr_pin.sim.result.Result`, as PNG files.

:func:`write_figures` writes, with SI units, legends and the joint and cable names of
``result.meta``:

============================  ===========================================================
``fig3_end_effector_path.png`` the end effector's path (only with ``end_effector:``),
                              desired against actual, in its plane of largest motion
``fig4_tensions.png``         cable tensions, planned (T_d) and actual (T), with t_min, t_max
``fig5_torques.png``          motor torques
``fig6_winch_tracking.png``   winch angles, desired against actual, one panel per winch
``fig7_winch_errors.png``     winch-angle errors e = q_meas - q_d
``joint_tracking.png``        joint angles against their references (not in the paper)
``joint_errors.png``          joint-angle errors theta - theta_d (not in the paper)
``controller_comparison.png`` with ``compare``: error norms and torques of two controllers
============================  ===========================================================

On every time axis, a run with a fault (:mod:`~mbcdr_pin.viz.fault_marks`) shades the
fault window, from the first fault applied to the supervisor's stop (or to the end of the
run), and draws the supervisor's trip as a dashed vertical line, both in the legend.

Only the plotted lines are downsampled (:func:`downsample_minmax`, at most
:data:`MAX_POINTS` points per line, keeping every bucket's minimum and maximum so that
spikes stay visible); the saved data is untouched. Figures are drawn with Matplotlib's
object API on the Agg canvas: no pyplot state, no display needed.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..exceptions import ResultError
from ..files import atomic_path
from ..sim.result import Result
from ..sim.run_meta import RunMeta
from .fault_marks import fault_marks
from .figure_pool import Pending, figures_written, fork_start, save_png
from .fixed_layout import FixedMargins, fixed_titles

#: Most points drawn per line.
MAX_POINTS = 2000
DPI = 120
FIGURE_NAMES = ("fig3_end_effector_path", "fig4_tensions", "fig5_torques", "fig6_winch_tracking",
                "fig7_winch_errors", "joint_tracking", "joint_errors")
COMPARISON_NAME = "controller_comparison"
_PLANNED = {"linestyle": "--", "linewidth": 1.2}
_ACTUAL = {"linestyle": "-", "linewidth": 1.0}
#: The fault window (shaded) and the supervisor's trip (a vertical line).
_FAULT_SPAN: dict[str, Any] = {"color": "#8e44ad", "alpha": 0.13, "linewidth": 0}
_TRIP_LINE: dict[str, Any] = {"color": "k", "linestyle": "--", "linewidth": 1.0}


def downsample_minmax(x: np.ndarray, y: np.ndarray,
                      max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` points of the line (x, y) that keep its extremes.

    The samples are cut into ``(max_points - 2) // 2`` consecutive buckets; each bucket
    keeps its minimum and its maximum (in their original order), and the first and last
    samples are kept. A spike of a single sample therefore survives. Lines that are short
    enough are returned unchanged.

    Args:
        x: abscissae (N,), e.g. time [s].
        y: ordinates (N,).
        max_points: the most points returned (at least 4).
    """
    x = np.asarray(x)
    y = np.asarray(y)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x and y must be 1-D of the same length, got {x.shape}, {y.shape}")
    n = y.size
    if n <= max_points:
        return x, y
    n_buckets = max(1, (max(max_points, 4) - 2) // 2)
    size = -(-n // n_buckets)  # ceil
    padded = np.empty(n_buckets * size, dtype=float)
    padded[:n] = y
    padded[n:] = y[-1]
    blocks = padded.reshape(n_buckets, size)
    offsets = np.arange(n_buckets) * size
    i_min = np.argmin(blocks, axis=1) + offsets
    i_max = np.argmax(blocks, axis=1) + offsets
    keep = np.unique(np.concatenate([[0, n - 1], np.minimum(i_min, n - 1),
                                     np.minimum(i_max, n - 1)]))
    return x[keep], y[keep]


def _line(ax: Axes, x: np.ndarray, y: np.ndarray, **kwargs: Any) -> None:
    xs, ys = downsample_minmax(x, y)
    ax.plot(xs, ys, **kwargs)


def _names(names: Sequence[str], count: int, prefix: str) -> list[str]:
    names = list(names)
    return names if len(names) == count else [f"{prefix}{i + 1}" for i in range(count)]


def _per_cable(value: object, m: int) -> np.ndarray | None:
    if value is None:
        return None
    try:
        return np.broadcast_to(np.asarray(value, dtype=float), (m,))
    except ValueError:
        return None


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n == 1 else 2
    return -(-n // cols), cols


def _panels(n: int, title: str, *, height: float = 2.6) -> tuple[Figure, list[Axes]]:
    rows, cols = _grid(n)
    fig = Figure(figsize=(10.0, 1.2 + height * rows), layout=FixedMargins())
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig, axes[:n]


def _finish_time_axes(axes: Sequence[Axes], ylabel: str) -> None:
    rows = max(1, len(axes))
    for i, ax in enumerate(axes):
        ax.grid(True, alpha=0.3)
        ax.set_ylabel(ylabel)
        if i >= rows - 2 or rows <= 2:
            ax.set_xlabel("time t [s]")


def _mark_faults(axes: Sequence[Axes], result: Result | None) -> None:
    """Shade the fault window of ``result`` and draw its supervisor's trip on each of
    ``axes`` (time axes [s]), labelled for the legend; nothing for a run without."""
    if result is None:
        return
    marks = fault_marks(result, states=False)
    window = marks.window(float(np.asarray(result.arrays["t"])[-1]))
    for ax in axes:
        if window is not None:
            until = f"to the stop at {marks.stop_s:.3f} s" if marks.stop_s is not None \
                else "to the end (no stop)"
            ax.axvspan(*window, label="fault: " + ", ".join(f.label for f in marks.faults)
                       + f", {until}", **_FAULT_SPAN)
        if marks.trip_s is not None:
            ax.axvline(marks.trip_s, label=f"supervisor trip at {marks.trip_s:.3f} s",
                       **_TRIP_LINE)


def _label(meta: RunMeta, fallback: str) -> str:
    return str(meta.controller_name or fallback)


# --------------------------------------------------------------------------------------
# The figures. Each takes the Result and returns a Figure (or raises KeyError for a
# missing array).
# --------------------------------------------------------------------------------------
def fig_end_effector_path(result: Result) -> Figure:
    """Fig. 3: the end effector's path, desired against actual, projected on the two
    world axes along which the desired path spreads most (x-z for the shipped leg)."""
    a, meta = result.arrays, result.meta
    p, pd = a["ee"], a["ee_d"]
    ref = pd if np.all(np.isfinite(pd)) else p
    i, j = sorted(np.argsort(np.ptp(ref, axis=0))[-2:])
    axes_names = "xyz"
    fig = Figure(figsize=(7.0, 5.5), layout=FixedMargins())
    ax = fig.subplots()
    for arr, label, color, style in ((p, "actual", "C3", _ACTUAL),
                                     (pd, "desired", "C0", _PLANNED)):
        _line(ax, arr[:, i], arr[:, j], label=label, color=color, **style)
    ax.plot(p[0, i], p[0, j], "o", color="k", markersize=4, label="start")
    ax.set_xlabel(f"{axes_names[i]} [m]")
    ax.set_ylabel(f"{axes_names[j]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(f"Path of the end effector '{meta.end_effector or 'ee'}'")
    return fig


def fig_tensions(result: Result) -> Figure:
    """Fig. 4: tensions per cable, planned (T_d) and actual (T), with the bounds."""
    a, meta = result.arrays, result.meta
    t, T = a["t"], a["T"]
    m = T.shape[1]
    names = _names(meta.cable_names, m, "cable ")
    t_min = _per_cable(meta.t_min, m)
    t_max = _per_cable(meta.t_max, m)
    infeasible = np.asarray(a["status"]) != 0 if "status" in a else None
    fig, axes = _panels(m, "Cable tensions: planned (tension QP) and actual (plant)")
    for j, ax in enumerate(axes):
        if "T_d" in a:
            _line(ax, t, a["T_d"][:, j], label="planned $T_d$", color="C0", **_PLANNED)
        _line(ax, t, T[:, j], label="actual $T$", color="C3", **_ACTUAL)
        if t_min is not None:
            ax.axhline(t_min[j], color="0.3", linestyle=":", linewidth=1.0,
                       label=f"$t_{{min}}$ = {t_min[j]:g} N")
        if t_max is not None:
            ax.axhline(t_max[j], color="0.3", linestyle="-.", linewidth=1.0,
                       label=f"$t_{{max}}$ = {t_max[j]:g} N")
        if infeasible is not None and infeasible.any():
            ax.fill_between(t, 0, 1, where=infeasible, transform=ax.get_xaxis_transform(),
                            color="C1", alpha=0.15, linewidth=0, label="QP infeasible")
        ax.set_title(names[j])
    _mark_faults(axes, result)
    _finish_time_axes(axes, "tension [N]")
    axes[0].legend(loc="best", fontsize="small")
    return fig


def fig_torques(result: Result) -> Figure:
    """Fig. 5: motor torques (after saturation)."""
    a, meta = result.arrays, result.meta
    tau = a["tau"]
    names = _names(meta.cable_names, tau.shape[1], "winch ")
    fig = Figure(figsize=(10.0, 4.5), layout=FixedMargins())
    ax = fig.subplots()
    for j in range(tau.shape[1]):
        _line(ax, a["t"], tau[:, j], label=names[j], **_ACTUAL)
    limit = meta.torque_max
    if limit is not None:
        for v in np.unique(np.atleast_1d(np.asarray(limit, dtype=float))):
            ax.axhline(v, color="0.3", linestyle=":", linewidth=1.0)
            ax.axhline(-v, color="0.3", linestyle=":", linewidth=1.0)
    _mark_faults([ax], result)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"motor torque $\tau$ [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(ncols=min(4, tau.shape[1]), fontsize="small")
    ax.set_title("Winch motor torques")
    return fig


def _tracking(t: np.ndarray, actual: np.ndarray, desired: np.ndarray, names: list[str],
              title: str, ylabel: str, symbol: str, result: Result | None = None) -> Figure:
    """One panel per column: ``desired`` (dashed) against ``actual`` (and the faults of
    ``result``)."""
    fig, axes = _panels(actual.shape[1], title)
    for i, ax in enumerate(axes):
        _line(ax, t, desired[:, i], label=f"desired ${symbol}_d$", color="C0", **_PLANNED)
        _line(ax, t, actual[:, i], label=f"actual ${symbol}$", color="C3", **_ACTUAL)
        ax.set_title(names[i])
    _mark_faults(axes, result)
    _finish_time_axes(axes, ylabel)
    axes[0].legend(fontsize="small")
    return fig


def fig_winch_tracking(result: Result) -> Figure:
    """Fig. 6: winch angles, desired (q_d) against actual (q), one panel per winch."""
    a, meta = result.arrays, result.meta
    names = _names(meta.cable_names, a["q"].shape[1], "winch ")
    return _tracking(a["t"], a["q"], a["q_d"], names, "Winch-angle tracking",
                     "winch angle [rad]", "q", result)


def _winch_errors(a: Mapping[str, np.ndarray]) -> np.ndarray:
    if "e" in a:
        return a["e"]
    return a["q_meas" if "q_meas" in a else "q"] - a["q_d"]


def _errors(t: np.ndarray, err: np.ndarray, names: list[str], ylabel: str,
            title: str, result: Result | None = None) -> Figure:
    """All columns of ``err`` on one axis, with the zero line (and the faults of
    ``result``)."""
    fig = Figure(figsize=(10.0, 4.5), layout=FixedMargins())
    ax = fig.subplots()
    for i in range(err.shape[1]):
        _line(ax, t, err[:, i], label=names[i], **_ACTUAL)
    ax.axhline(0.0, color="0.3", linewidth=0.8)
    _mark_faults([ax], result)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(ncols=min(4, err.shape[1]), fontsize="small")
    ax.set_title(title)
    return fig


def fig_winch_errors(result: Result) -> Figure:
    """Fig. 7: winch-angle errors e = q_meas - q_d."""
    a, meta = result.arrays, result.meta
    e = _winch_errors(a)
    names = _names(meta.cable_names, e.shape[1], "winch ")
    return _errors(a["t"], e, names, r"winch-angle error $e = q - q_d$ [rad]",
                   "Winch-angle errors", result)


def fig_joint_tracking(result: Result) -> Figure:
    """Joint angles against their references, one panel per joint."""
    a, meta = result.arrays, result.meta
    names = _names(meta.joint_names, a["theta"].shape[1], "joint ")
    return _tracking(a["t"], a["theta"], a["theta_d"], names, "Joint tracking",
                     "joint angle [rad]", r"\theta", result)


def fig_joint_errors(result: Result) -> Figure:
    """Joint-angle errors theta - theta_d."""
    a, meta = result.arrays, result.meta
    err = a["theta"] - a["theta_d"]
    names = _names(meta.joint_names, err.shape[1], "joint ")
    return _errors(a["t"], err, names, r"joint error $\theta - \theta_d$ [rad]",
                   "Joint-angle errors", result)


def fig_controller_comparison(result: Result, compare: Result) -> Figure:
    r"""Two controllers on one task: :math:`\|\theta - \theta_d\|` and :math:`\|\tau\|`."""
    fig = Figure(figsize=(10.0, 7.0), layout=FixedMargins())
    ax_err, ax_tau = fig.subplots(2, 1, sharex=True)
    labels = [_label(result.meta, "controller A"), _label(compare.meta, "controller B")]
    if labels[0] == labels[1]:
        labels = [f"{labels[0]} (1)", f"{labels[1]} (2)"]
    for res, label, color in ((result, labels[0], "C3"), (compare, labels[1], "C0")):
        a = res.arrays
        t = a["t"]
        err = np.linalg.norm(a["theta"] - a["theta_d"], axis=1)
        rms = float(np.sqrt(np.mean(err**2)))
        _line(ax_err, t, err, color=color, label=f"{label} (RMS {rms:.3g} rad)", **_ACTUAL)
        tau = np.linalg.norm(a["tau"], axis=1)
        _line(ax_tau, t, tau, color=color, label=f"{label} (peak {tau.max():.3g} N m)",
              **_ACTUAL)
    ax_err.set_ylabel(r"$\|\theta - \theta_d\|$ [rad]")
    ax_err.set_title("Joint tracking error norm")
    ax_tau.set_ylabel(r"$\|\tau\|$ [N m]")
    ax_tau.set_xlabel("time t [s]")
    ax_tau.set_title("Motor torque norm")
    _mark_faults([ax_err, ax_tau], result)
    for ax in (ax_err, ax_tau):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("Controller comparison")
    return fig


_FIGURES: dict[str, Callable[[Result], Figure]] = {
    "fig3_end_effector_path": fig_end_effector_path,
    "fig4_tensions": fig_tensions,
    "fig5_torques": fig_torques,
    "fig6_winch_tracking": fig_winch_tracking,
    "fig7_winch_errors": fig_winch_errors,
    "joint_tracking": fig_joint_tracking,
    "joint_errors": fig_joint_errors,
}


def write_figures(result: Result | str | Path, out_dir: str | Path, *,
                  compare: Result | str | Path | None = None,
                  workers: int | None = None) -> list[Path]:
    """Write the figures of ``result`` as PNG files in ``out_dir`` (created).

    Args:
        result: a Result, or the path of a saved one.
        out_dir: the folder, for example ``out/figures``.
        compare: another controller's Result on the same task (e.g. the PD baseline);
            adds ``controller_comparison.png``.
        workers: processes that draw the figures (default: the CPUs available; 1 draws
            them here; :func:`~mbcdr_pin.viz.figure_pool.fork_map`).

    Returns:
        The files written, in the order of :data:`FIGURE_NAMES` (then the comparison).
        A figure whose arrays the Result lacks is skipped with a warning.
    """
    return start_figures(result, out_dir, compare=compare, workers=workers).wait()


def start_figures(result: Result | str | Path, out_dir: str | Path, *,
                  compare: Result | str | Path | None = None,
                  workers: int | None = None) -> PendingFigures:
    """:func:`write_figures`, started: forked workers draw while the caller goes on (with
    the playback, say); :meth:`PendingFigures.wait` draws what is left, in this process
    too, and returns the files."""
    funcs, order = figure_jobs([(result, out_dir, compare)])
    return PendingFigures(fork_start(funcs, workers=workers), order)


def figure_jobs(sets: Sequence[tuple[Result | str | Path, str | Path,
                                     Result | str | Path | None]]
                ) -> tuple[list[Callable[[], Any]], list[int]]:
    """The figures of one or more runs, as functions without arguments that each write
    one PNG and return its path (or why it was skipped), the figures with most panels
    first (:mod:`~mbcdr_pin.viz.figure_pool` shares them over processes in this order),
    and each one's place in the order of :func:`write_figures` (run by run).

    Args:
        sets: (result, folder, compare) per run: a Result or the path of a saved one,
            the folder of its figures (created), and another controller's Result on the
            same task or None. The same sets give the same functions in every process
            (:class:`~mbcdr_pin.viz.figure_pool.WarmWorkers` builds them from paths).
    """
    drawn: list[tuple[int, Callable[[], Any]]] = []
    for result, out_dir, compare in sets:
        res = result if isinstance(result, Result) else Result.load(result)
        other = compare if compare is None or isinstance(compare, Result) else \
            Result.load(compare)
        if "t" not in res.arrays:
            raise ResultError("the figures need the time array 't'")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        jobs: list[tuple[str, Callable[[], Figure]]] = [
            (name, functools.partial(f, res)) for name, f in _FIGURES.items()]
        if other is not None:
            jobs.append((COMPARISON_NAME, functools.partial(fig_controller_comparison, res,
                                                            other)))
        if "ee" not in res.arrays:  # no end effector set: no path figure
            jobs = [(name, make) for name, make in jobs if name != "fig3_end_effector_path"]
        task_meta = res.meta.task
        if isinstance(task_meta, Mapping) and task_meta.get("gait_roles"):
            from .gait_figures import GAIT_CYCLE_NAME, fig_gait_cycle  # the clinical view

            jobs.append((GAIT_CYCLE_NAME, functools.partial(fig_gait_cycle, res)))
        if "tau_patient" in res.arrays:
            from .patient_figures import PATIENT_CYCLE_NAME, fig_patient_cycle

            jobs.append((PATIENT_CYCLE_NAME, functools.partial(fig_patient_cycle, res)))
        tag = run_title(res.meta)
        drawn += [(_PANELS.get(name, 2), functools.partial(_draw, name, make, out, tag))
                  for name, make in jobs]
    # the figures with most panels first (a stable sort keeps each run's order)
    order = sorted(range(len(drawn)), key=lambda i: -drawn[i][0])
    return [drawn[i][1] for i in order], order


#: the panels of the figures that have more than two, for the order they are drawn in
_PANELS = {"fig4_tensions": 4, "fig6_winch_tracking": 4, "joint_tracking": 3}


def _draw(name: str, make: Callable[[], Figure], out: Path, tag: str) -> Path | str:
    """One figure written: its path, or why it was skipped."""
    try:
        with fixed_titles():
            fig = make()
    except KeyError as exc:
        return f"{name}.png skipped: the result has no array {exc}"
    _title_with_run(fig, tag)
    path = out / f"{name}.png"
    with atomic_path(path, suffix=".png") as tmp:
        save_png(fig, tmp, DPI)          # savefig's pixels, one draw fewer
    return path


def warm_up() -> None:
    """What a warm figure worker does before its job (:class:`~mbcdr_pin.viz.
    figure_pool.WarmWorkers`): the figures' imports, and one tiny figure drawn so that
    the fonts are loaded."""
    from . import gait_figures  # noqa: F401 - the import is the point

    fig = Figure(figsize=(0.5, 0.5))
    fig.text(0.5, 0.5, "0.5 [N] $T_d$")
    save_png(fig, os.devnull, 10)


class PendingFigures:
    """Figures being drawn (:func:`start_figures`)."""

    def __init__(self, pending: Pending[Path | str], order: list[int]) -> None:
        self._pending = pending
        self._order = order

    def wait(self) -> list[Path]:
        """The files written, in the order of :func:`write_figures`; a skipped figure is
        a warning."""
        return figures_written(self._pending.wait(), self._order)


def _title_with_run(fig: Figure, tag: str) -> None:
    """Put the run's line under the figure's title (the figure's own title, or the one
    axis's title when the figure has none), so that every title names the run."""
    if not tag:
        return
    sup = fig.get_suptitle()
    if sup:
        fig.suptitle(f"{sup}\n{tag}")
        return
    visible = [ax for ax in fig.axes if ax.get_visible()]
    if len(visible) == 1 and visible[0].get_title():
        visible[0].set_title(f"{visible[0].get_title()}\n{tag}", fontsize="medium")
    else:
        fig.suptitle(tag, fontsize="medium")


def run_title(meta: RunMeta) -> str:
    """One line naming the run: scenario, controller, model (URDF) and task source."""
    ctrl = meta.controller_name
    task: Mapping[str, Any] = meta.task if isinstance(meta.task, Mapping) else {}
    urdf = Path(str(meta.urdf)).name if meta.urdf else None
    source = Path(str(task.get("source"))).name if task.get("kind") == "trajectory" \
        else task.get("kind")
    if source and task.get("speed") not in (None, 1.0):
        source = f"{source} at speed x{float(task['speed']):g}"
    parts = [f"scenario {meta.run or meta.scenario}" if meta.scenario
             else None, f"controller {ctrl}" if ctrl else None,
             f"{'patient' if task.get('gait_roles') else 'model'} {urdf}" if urdf else None,
             f"task {source}" if task else None]
    return " | ".join(p for p in parts if p)
