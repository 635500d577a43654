r"""The closed loop: a fixed-step plant, a sampled controller, the encoders, a Result.

:func:`simulate` runs the loop of the paper's Fig. 2. At each controller tick
:math:`t_k = k\,\Delta t_c` (default 1 kHz):

1. the encoders read the winch angles and estimate their rates
   (:class:`~mbcdr_pin.sensors.Encoder`; the controller never sees the plant's state);
2. the controller computes the motor torque from the readings and reference sample k
   (its reference rate passes through the encoders' rate filter,
   :meth:`~mbcdr_pin.control.base.Controller.match_rate_filter`);
3. the plant saturates it at ``±torque_max`` and holds it (zero-order hold) for
   :math:`\Delta t_c / \Delta t_p` plant steps (default 0.5 ms, velocity Verlet,
   :mod:`mbcdr_pin.plant`);
4. the tick is recorded: the state, the plant's exact tensions, the attachment points
   and the foot at :math:`t_k`, with what the controller computed from them.

:func:`summarize` reduces a :class:`~mbcdr_pin.result.Result` to the flat numbers of
``summary.json``. :func:`write_outputs` writes ``result.npz``, ``result.csv`` and
``summary.json`` to a directory.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .control.base import Controller
from .exceptions import ConfigError
from .model import CableRobot
from .plant import Plant
from .result import Result
from .sensors import Encoder

__all__ = ["CONVERGENCE_TOL", "SLACK_TENSION", "SUMMARY_KEYS", "simulate", "summarize",
           "write_outputs"]

#: Threshold of the convergence time: ``max_j |q_j - q_d,j|`` below it [rad].
CONVERGENCE_TOL = 1e-3

#: A tick counts as a slack event when any actual tension is below this [N].
SLACK_TENSION = 1.0

#: The keys of :func:`summarize`, in order.
SUMMARY_KEYS = (
    "convergence_time_s", "rms_error_q_rad", "max_error_q_rad", "rms_error_theta_rad",
    "max_error_theta_rad", "foot_rms_error_m", "tension_min_n", "tension_max_n",
    "slack_events", "slack_events_after_convergence", "infeasible_ticks", "torque_max_nm",
    "chattering_nm_per_s", "controller_tick_us_median", "realtime_factor",
)


def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                          np.floating)):
        raise ConfigError("expected a number [s]", key=key, value=value)
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError("must be > 0 [s]", key=key, value=value)
    return v


def simulate(robot: CableRobot, reference: Any, controller: Controller, plant: Plant, *,
             duration: float, dt_control: float = 1e-3, dt_plant: float | None = None,
             x0: np.ndarray | None = None, encoder: Encoder | None = None,
             progress: bool = False, meta: Mapping[str, Any] | None = None) -> Result:
    r"""Run the closed loop for ``duration`` seconds and record every controller tick.

    Args:
        robot: the controller's robot (names, bounds, anchors and files for the metadata).
        reference: the reference sampled at the ticks, ``reference.t[k] = k dt_control``,
            with at least ``round(duration / dt_control) + 1`` samples.
        controller: the controller (reset before the run).
        plant: the plant (its step is set to ``dt_plant`` when given).
        duration: simulated time [s] (> 0). Ticks at 0, dt_control, ..., duration.
        dt_control: controller period [s] (default 1 ms).
        dt_plant: plant step [s] (default: the plant's, 0.5 ms); dt_control must be an
            integer multiple of it.
        x0: initial state ``[theta, dtheta, q, dq]`` (default: on the reference, the
            winches at the controller's compensated q_d(0), dq_d(0)).
        encoder: the encoders (default: ideal, rate filter at its default cutoff). They
            start from the first reading and x0's winch rates, the run's declared
            initial condition.
        progress: show a tqdm progress bar on stderr.
        meta: extra metadata (scenario name, ...) merged into ``Result.meta``.

    Returns:
        A :class:`~mbcdr_pin.result.Result` with every field of
        :data:`~mbcdr_pin.result.FIELDS` at the K ticks, and ``meta`` with the names,
        bounds, anchors, files, controller description, steps, the controller tick's
        median time (``controller_tick_us_median``) and ``realtime_factor``.
    """
    duration = _positive(duration, "duration")
    dt_control = _positive(dt_control, "dt_control")
    if dt_plant is not None:
        plant.dt = _positive(dt_plant, "dt_plant")
    ratio = dt_control / plant.dt
    nsub = int(round(ratio))
    if nsub < 1 or abs(ratio - nsub) > 1e-6 * ratio:
        raise ConfigError(f"dt_control ({dt_control:g} s) must be an integer multiple of "
                          f"dt_plant ({plant.dt:g} s)", key="dt_plant", value=plant.dt)
    K = int(round(duration / dt_control)) + 1
    n, m = robot.n_dof, robot.n_cables
    if plant.n != n or plant.m != m or controller.m != m:
        raise ConfigError("robot, plant and controller disagree on n and m", key="plant")
    t_ref = np.asarray(reference.t, dtype=float)
    if t_ref.size < K:
        raise ConfigError(f"the reference has {t_ref.size} samples, the run needs {K} "
                          f"({duration:g} s at {dt_control:g} s)", key="reference",
                          value=t_ref.size)
    ticks = t_ref[0] + dt_control * np.arange(K)
    if not np.allclose(t_ref[:K], ticks, rtol=0.0, atol=1e-9 + 1e-12 * duration):
        raise ConfigError("the reference must be sampled at the controller ticks "
                          "(t[k] = t[0] + k dt_control)", key="reference")
    if controller.n_ticks < K:
        raise ConfigError("the controller's reference is shorter than the run",
                          key="reference", value=controller.n_ticks)

    if x0 is None:
        q0, dq0, _ = controller.desired(0)
        x0 = plant.pack(reference.theta[0], reference.dtheta[0], q0, dq0)
    x0 = np.asarray(x0, dtype=float)
    encoder = encoder if encoder is not None else Encoder(m)
    if encoder.m != m:
        raise ConfigError(f"the encoder has {encoder.m} channels, the robot {m} cables",
                          key="encoder")

    # Recording: one row per tick, one concatenate per tick.
    npz = 2 * (n + m)
    cols = {"z": npz, "q_meas": m, "tau": m, "T": m, "T_d": m, "s": m, "e": m, "q_d": m,
            "dq_d": m, "foot": 3, "attach": 3 * m}
    offsets = {}
    o = 0
    for name, w in cols.items():
        offsets[name] = (o, o + w)
        o += w
    rec = np.empty((K, o))
    status = np.zeros(K, dtype=np.int8)
    tick_ns = np.empty(K, dtype=np.int64)

    controller.match_rate_filter(dt_control, encoder.cutoff_hz)
    controller.reset()
    plant.reset(x0, t0=float(ticks[0]))
    encoder.reset(plant.q, dt_control, dq0=x0[2 * n + m:])
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=K, file=sys.stderr, unit="tick", desc="simulate",
                   mininterval=0.25)
    clock = time.perf_counter_ns
    tick = controller.tick
    measure = encoder.measure
    set_torque = plant.set_torque
    observe = plant.observe
    step = plant.step
    z = plant.z
    wall0 = time.perf_counter()
    for k in range(K):
        t = float(ticks[k])
        q_meas, dq_est = measure(plant.q)
        c0 = clock()
        tau = tick(k, t, q_meas, dq_est)
        tick_ns[k] = clock() - c0
        tau_sat = set_torque(tau)
        T, B, foot = observe()
        np.concatenate((z, q_meas, tau_sat, T, controller.T_d, controller.s, controller.e,
                        controller.q_d, controller.dq_d, foot, B.reshape(-1)), out=rec[k])
        status[k] = controller.status
        if k + 1 < K:
            for _ in range(nsub):
                step()
        if bar is not None and k % 100 == 99:
            bar.update(100)
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.update(K - bar.n)
        bar.close()

    def col(name: str) -> np.ndarray:
        a, b = offsets[name]
        return rec[:, a:b].copy()

    zz = rec[:, offsets["z"][0]:offsets["z"][1]]
    arrays = {
        "t": ticks - ticks[0],
        "theta": zz[:, :n].copy(),
        "dtheta": zz[:, n + m:2 * n + m].copy(),
        "theta_d": np.array(reference.theta[:K], dtype=float),
        "q": zz[:, n:n + m].copy(),
        "dq": zz[:, 2 * n + m:].copy(),
        "q_d": col("q_d"),
        "dq_d": col("dq_d"),
        "q_meas": col("q_meas"),
        "tau": col("tau"),
        "T": col("T"),
        "T_d": col("T_d"),
        "s": col("s"),
        "e": col("e"),
        "foot": col("foot"),
        "foot_d": (np.array(reference.foot[:K], dtype=float) if hasattr(reference, "foot")
                   else np.full((K, 3), np.nan)),
        "attach": col("attach").reshape(K, m, 3),
        "status": status,
    }
    sim_time = float(ticks[-1] - ticks[0]) + dt_control
    info: dict[str, Any] = {
        "scenario": None,
        "joint_names": list(robot.joint_names),
        "cable_names": list(robot.cable_names),
        "t_min": np.asarray(robot.t_min).tolist(),
        "t_max": np.asarray(robot.t_max).tolist(),
        "anchors": np.asarray(robot.anchors).tolist(),
        "urdf": str(robot.urdf_path),
        "cables": None if robot.config.file is None else str(robot.config.file),
        "controller": controller.describe(),
        "dt_control": dt_control,
        "dt_plant": plant.dt,
        "integrator": plant.integrator,
        "duration": duration,
        "encoder": encoder.describe(),
        "x0": x0.tolist(),
        "controller_tick_us_median": float(np.median(tick_ns)) / 1e3,
        "wall_time_s": wall,
        "realtime_factor": sim_time / wall if wall > 0 else float("inf"),
        "convergence_tol_rad": CONVERGENCE_TOL,
        "slack_tension_n": SLACK_TENSION,
    }
    if meta:
        info.update(meta)
    return Result(arrays=arrays, meta=info)


# --------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------
def _json_number(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def convergence_index(err_inf: np.ndarray, tol: float = CONVERGENCE_TOL) -> int | None:
    """First sample from which ``err_inf`` stays below ``tol``; None if the last is not."""
    above = np.flatnonzero(err_inf >= tol)
    if above.size == 0:
        return 0
    if above[-1] == err_inf.size - 1:
        return None
    return int(above[-1] + 1)


def summarize(result: Result) -> dict[str, float | int | None]:
    r"""Flat, JSON-ready numbers of one run (keys :data:`SUMMARY_KEYS`).

    The errors are true-state errors (``q - q_d`` from the plant's winch angles,
    ``theta - theta_d``), not the encoders' view (``Result.e``), so that quantisation
    and noise do not hide or fake convergence.

    * ``convergence_time_s``: the first tick time after which
      :math:`\max_j |q_j - q_{d,j}|` stays below :data:`CONVERGENCE_TOL` (1e-3 rad) to the
      end of the run; ``0.0`` if it always was; ``null`` (None) if the last tick is still
      above: the run did not converge.
    * ``rms_error_q_rad``, ``max_error_q_rad``, ``rms_error_theta_rad``,
      ``max_error_theta_rad``, ``foot_rms_error_m`` (Euclidean foot distance): over the
      ticks after convergence; over the whole run when it did not converge. RMS over
      ticks and winches (joints).
    * ``tension_min_n``, ``tension_max_n``: actual plant tensions, whole run.
    * ``slack_events``: ticks with any actual tension below :data:`SLACK_TENSION` (1 N);
      ``slack_events_after_convergence``: the same after convergence (the whole run if
      it did not converge).
    * ``infeasible_ticks``: ticks whose tension QP was infeasible.
    * ``torque_max_nm``: max :math:`|\tau|` after saturation.
    * ``chattering_nm_per_s``: total variation of the torque per second,
      :math:`\sum_k \sum_j |\tau_{k+1,j} - \tau_{k,j}| / (t_{K-1} - t_0)`.
    * ``controller_tick_us_median``, ``realtime_factor``: from the run's metadata.
    """
    a = result.arrays
    t = a["t"]
    eq = a["q"] - a["q_d"]
    err_inf = np.max(np.abs(eq), axis=1)
    tol = float(result.meta.get("convergence_tol_rad", CONVERGENCE_TOL))
    i0 = convergence_index(err_inf, tol)
    conv = None if i0 is None else float(t[i0] - t[0])
    sl = slice(0 if i0 is None else i0, None)
    eth = a["theta"][sl] - a["theta_d"][sl]
    efoot = np.linalg.norm(a["foot"][sl] - a["foot_d"][sl], axis=1)
    T = a["T"]
    slack = np.any(T < float(result.meta.get("slack_tension_n", SLACK_TENSION)), axis=1)
    tau = a["tau"]
    span = float(t[-1] - t[0])
    chat = float(np.sum(np.abs(np.diff(tau, axis=0)))) / span if span > 0 else 0.0

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")

    def amax(x: np.ndarray) -> float:
        return float(np.max(np.abs(x))) if x.size else float("nan")

    out: dict[str, float | int | None] = {
        "convergence_time_s": conv,
        "rms_error_q_rad": rms(eq[sl]),
        "max_error_q_rad": amax(eq[sl]),
        "rms_error_theta_rad": rms(eth),
        "max_error_theta_rad": amax(eth),
        "foot_rms_error_m": rms(efoot),
        "tension_min_n": float(T.min()),
        "tension_max_n": float(T.max()),
        "slack_events": int(np.count_nonzero(slack)),
        "slack_events_after_convergence": int(np.count_nonzero(slack[sl])),
        "infeasible_ticks": int(np.count_nonzero(a["status"])),
        "torque_max_nm": amax(tau),
        "chattering_nm_per_s": chat,
        "controller_tick_us_median": float(result.meta.get("controller_tick_us_median",
                                                           float("nan"))),
        "realtime_factor": float(result.meta.get("realtime_factor", float("nan"))),
    }
    return {k: (v if isinstance(v, int) or v is None else _json_number(v))
            for k, v in out.items()}


def write_outputs(out_dir: str | Path, result: Result,
                  summary: Mapping[str, Any] | None = None) -> dict[str, Path]:
    """Write ``result.npz``, ``result.csv`` and ``summary.json`` into ``out_dir``.

    Args:
        out_dir: the directory (created if needed).
        result: the run.
        summary: its summary (default: :func:`summarize` of the result). Written with
            ``allow_nan=False``: NaN and infinity are written as null.

    Returns:
        The paths written, by kind (``npz``, ``csv``, ``summary``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = dict(summarize(result) if summary is None else summary)
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in summary.items()}
    paths = {"npz": result.save(out / "result.npz"), "csv": result.to_csv(out / "result.csv")}
    p = out / "summary.json"
    p.write_text(json.dumps(clean, indent=1, allow_nan=False) + "\n")
    paths["summary"] = p
    return paths
