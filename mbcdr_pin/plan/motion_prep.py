r"""Preparing recorded joint samples into a :class:`~mbcdr_pin.plan.joint_trajectory.
JointTrajectory`: cycle, closure, filter, range of motion, speed, resampling.

:func:`prepare_motion` runs the steps in this order, on the mapped samples
(:mod:`~mbcdr_pin.plan.motion_map`), and says what it did (:class:`Preparation`: one
note per step that changed something, and a JSON-ready record for the provenance):

1. **Uniform sampling.** Samples whose steps vary by more than 0.1 % are first
   interpolated (cubic spline) onto their median step, with a note.
2. **The cycle.** ``cycle: [t0, t1]`` takes that window (its ends interpolated). ``auto``
   (the default) and ``all`` look for a repeated cycle (:func:`detect_period`): the
   first peak of the joints' mean autocorrelation (each joint centred and scaled to unit
   variance) beyond its first zero crossing that reaches 90 % of the highest, which must
   exceed :data:`PERIOD_MIN_CORRELATION`, within 60 % of the record (about two cycles
   are needed); then refined to the lag, near it, at which the record differs least
   from itself shifted (the mean squared difference, to a fraction of a sample). ``auto``
   keeps one cycle: where ``align`` puts it (the leg: heel strike,
   :mod:`~mbcdr_pin.plan.gait_events`), else the window of one period whose ends differ
   least. ``all`` keeps every whole cycle from there. A record with no repeated cycle is
   taken whole.
3. **Closure.** The window is a cycle when each joint's end differs from its start by at
   most :data:`CLOSURE_FRACTION` of the joint's range in the window plus
   :data:`CLOSURE_ABS` (rad or m). Then the difference is blended out over the last
   :data:`BLEND_FRACTION` of the window,

   .. math:: \theta(t) \leftarrow \theta(t) - \sigma\!\left(\frac{t - t_b}{t_1 - t_b}
             \right) (\theta(t_1) - \theta(t_0)), \qquad
             \sigma(u) = 10u^3 - 15u^4 + 6u^5 \text{ on } [0, 1],

   (:math:`t_b = t_1 - 0.2 (t_1 - t_0)`; σ has zero first and second derivatives at both
   ends, so the blend is C² inside the cycle), and one line says by how much. A window
   that is not a cycle is refused when ``cycle`` names it, and is otherwise played once,
   from rest to rest, with a note.
4. **Filter.** A second-order Butterworth low-pass run forward and backward
   (``scipy.signal.filtfilt``): zero phase, fourth-order roll-off, gain 1/2 (-6 dB) at
   the cutoff, :data:`DEFAULT_CUTOFF_HZ` by default (Winter 2009, the usual cutoff for
   gait kinematics). A closed cycle is filtered as a periodic signal (three copies,
   the middle one kept), so the wrap stays smooth; an open motion with odd padding. The
   cutoff must be below the Nyquist frequency.
5. **Range of motion.** Samples beyond the joint limits are reported (joint, time,
   value, limit, how many). ``refuse`` (the default) raises;
   ``clip`` sets them to the limit and blends the neighbourhood of each clipped stretch
   into a Gaussian-smoothed copy (σ = 1 / (2π f_c), f_c the cutoff, 6 Hz without a
   filter): a non-negative kernel keeps every value inside the limits, and the motion
   reaches the limit without a corner.
6. **Start.** A closed cycle taken whole is turned (circularly) to start where ``align``
   puts it, when that is more than 5 % of the cycle from the record's start.
7. **Speed.** ``speed`` F maps the time t to t0 + (t - t0) / F, so that
   :math:`\dot\theta` scales by F and :math:`\ddot\theta` by F².
8. **Resampling** (``resample_dt``, the control period): the samples are the prepared
   curve (its periodic or not-a-knot cubic spline) at a uniform step of at most
   ``resample_dt``, a whole number of steps per cycle.

The result is a periodic :class:`JointTrajectory` for a cycle, else a clamped one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, filtfilt

from ..exceptions import TrajectoryError
from .joint_trajectory import JointTrajectory, check_joint_limits

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["BLEND_FRACTION", "CLOSURE_ABS", "CLOSURE_FRACTION", "DEFAULT_CUTOFF_HZ",
           "FILTER_ORDER", "PERIOD_MIN_CORRELATION", "Align", "Preparation", "PrepSettings",
           "RangeViolation", "close_cycle", "detect_period", "lowpass", "prepare_motion",
           "range_violations", "smoothstep", "time_scaled"]

#: Default low-pass cutoff [Hz] of recorded motions.
DEFAULT_CUTOFF_HZ: Final = 6.0
#: Order of the Butterworth filter applied forward and backward [-].
FILTER_ORDER: Final = 2
#: A window is a cycle when every joint's ends differ by at most this fraction of its
#: range in the window ...
CLOSURE_FRACTION: Final = 0.1
#: ... plus this much [rad or m].
CLOSURE_ABS: Final = 1e-3
#: The closing difference is blended out over this last fraction of the cycle [-].
BLEND_FRACTION: Final = 0.2
#: Ends that differ by at most this [rad or m] are closed without a note.
EXACT_CLOSURE: Final = 1e-9
#: The autocorrelation peak that makes a repeated cycle [-].
PERIOD_MIN_CORRELATION: Final = 0.5
#: A whole closed cycle is turned to ``align``'s start beyond this fraction of it [-].
ALIGN_MIN_FRACTION: Final = 0.05
_JITTER: Final = 1e-3

#: ``align(t, theta, period) -> (offset [s], how)``: where a cycle should start.
Align = Callable[[np.ndarray, np.ndarray, float], tuple[float, str]]


@dataclass(frozen=True)
class PrepSettings:
    """How to prepare (the merged ``task:`` keys and flags; see the module docs).

    Attributes:
        filter_hz: low-pass cutoff [Hz], or ``None`` for no filter.
        cycle: ``auto``, ``all`` or ``(t0, t1)`` [s] in the record's time.
        speed: time scale F [-].
        out_of_range: ``refuse`` or ``clip``.
        resample_dt: the largest step of the prepared samples [s], or ``None`` to keep
            the record's samples as the knots.
    """

    filter_hz: float | None = DEFAULT_CUTOFF_HZ
    cycle: str | tuple[float, float] = "auto"
    speed: float = 1.0
    out_of_range: str = "refuse"
    resample_dt: float | None = 1e-3


@dataclass(frozen=True)
class RangeViolation:
    """The samples of one joint beyond one of its limits (times in the record's time)."""

    joint: str
    side: str  # "lower" or "upper"
    limit: float
    count: int
    first_t: float
    last_t: float
    worst: float
    worst_t: float
    revolute: bool

    def text(self) -> str:
        def v(x: float) -> str:
            return f"{math.degrees(x):.2f} deg" if self.revolute else f"{x:.4g} m"
        return (f"{self.joint} {v(self.worst)} at t = {self.worst_t:.3f} s beyond its "
                f"{self.side} limit {v(self.limit)} ({self.count} samples, t = "
                f"{self.first_t:.3f}-{self.last_t:.3f} s)")


@dataclass(frozen=True)
class Preparation:
    """A prepared motion: the trajectory, the notes, and what was done.

    Attributes:
        trajectory: the joint trajectory (its own times, from the window's start).
        notes: one line per step that changed something.
        info: JSON-ready record of every step (for ``summary.json``).
        cycles: whole cycles in one period of the trajectory (``cycle: all``: several).
        periodic: whether the motion is a closed cycle.
    """

    trajectory: JointTrajectory
    notes: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)
    cycles: int = 1
    periodic: bool = True


def smoothstep(u: np.ndarray) -> np.ndarray:
    r""":math:`\sigma(u) = 10u^3 - 15u^4 + 6u^5` on [0, 1], 0 before and 1 after."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def time_scaled(traj: JointTrajectory, speed: float) -> JointTrajectory:
    r"""The same motion ``speed`` times as fast: knots at :math:`t_0 + (t - t_0)/F`.

    A cubic spline through time-scaled knots is the time-scaled spline (its boundary
    conditions scale with it), so :math:`\theta_F(t) = \theta(t_0 + F(t - t_0))`,
    :math:`\dot\theta_F = F\dot\theta`, :math:`\ddot\theta_F = F^2\ddot\theta` exactly.
    """
    if not (math.isfinite(speed) and speed > 0.0):
        raise TrajectoryError(f"the speed factor must be > 0, got {speed!r}")
    if speed == 1.0:
        return traj
    t = traj.t0 + (traj.t - traj.t0) / speed
    return JointTrajectory(t, traj.theta, periodic=traj.periodic, joint_names=traj.joint_names,
                           bc_type="clamped" if traj.periodic else traj.bc_type)


# --------------------------------------------------------------------------------------
# The steps
# --------------------------------------------------------------------------------------
def _uniform(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) <= _JITTER * h:
        return t, x, False
    n = int(math.floor((t[-1] - t[0]) / h + 1e-9)) + 1
    tu = t[0] + np.arange(n) * h
    return tu, CubicSpline(t, x, axis=0, bc_type="not-a-knot")(tu), True


def detect_period(t: np.ndarray, x: np.ndarray) -> tuple[float, float] | None:
    """The period [s] of a repeated cycle in uniform samples, and its correlation.

    The first peak of the mean autocorrelation of the centred, unit-variance columns
    (the unbiased estimate) beyond its first zero crossing, within 60 % of the record,
    that reaches 90 % of the highest peak there (so that twice the period does not win);
    then, within 10 % of that lag, the lag of the least mean squared difference between
    the record and itself shifted, refined by a parabola (it is zero at the period of a
    periodic record, where the correlation's peak is biased by the partial cycles of the
    overlap). ``None`` when no peak exceeds :data:`PERIOD_MIN_CORRELATION`.
    """
    K = t.size
    xc = x - x.mean(axis=0)
    sd = xc.std(axis=0)
    keep = sd > 1e-9 * max(1.0, float(np.max(np.abs(x))))
    if K < 8 or not np.any(keep):
        return None
    z = xc[:, keep] / sd[keep]
    nfft = 1 << int(math.ceil(math.log2(2 * K)))
    f = np.fft.rfft(z, nfft, axis=0)
    ac = np.fft.irfft(f * np.conj(f), nfft, axis=0)[:K].mean(axis=1)
    ac = ac / (K - np.arange(K)) / (ac[0] / K)
    neg = np.flatnonzero(ac < 0.0)
    if neg.size == 0:
        return None
    lo, hi = int(neg[0]), int(0.6 * K)
    if hi <= lo + 1:
        return None
    seg = ac[lo:hi + 1]
    top = float(np.max(seg))
    if top < PERIOD_MIN_CORRELATION:
        return None
    # the first local maximum nearly as high as the highest (not a multiple of the period)
    peaks = [k for k in range(1, seg.size - 1)
             if seg[k] >= seg[k - 1] and seg[k] >= seg[k + 1] and seg[k] >= 0.9 * top]
    if not peaks:
        return None
    j = lo + peaks[0]
    r = float(ac[j])
    # refine: the lag near the peak where the record differs least from itself shifted
    # (the mean squared difference is 0 at the period of a periodic record, whatever the
    # overlap, where the correlation's peak is biased by its partial cycles)
    w = max(2, int(0.1 * j))
    lags = np.arange(max(1, j - w), min(K - 2, j + w) + 1)
    d = np.array([np.mean((z[lag:] - z[:-lag]) ** 2) for lag in lags])
    i = int(np.argmin(d))
    shift = 0.0
    if 0 < i < d.size - 1:
        den = d[i - 1] - 2.0 * d[i] + d[i + 1]
        shift = 0.5 * (d[i - 1] - d[i + 1]) / den if den > 0 else 0.0
    return float((lags[i] + shift) * (t[1] - t[0])), r


def _fmt_gap(names: Sequence[str], revolute: Sequence[bool], gap: np.ndarray) -> str:
    return ", ".join(f"{n} {math.degrees(g):.2f} deg" if r else f"{n} {g * 1e3:.2f} mm"
                     for n, r, g in zip(names, revolute, gap, strict=True))


def close_cycle(t: np.ndarray, x: np.ndarray,
                blend: float = BLEND_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """Blend the end of the window into its start (module docs, step 3).

    Returns the closed samples (the last equal to the first) and the gap removed
    (the last minus the first, per joint).
    """
    gap = x[-1] - x[0]
    tb = t[-1] - blend * (t[-1] - t[0])
    w = smoothstep((t - tb) / (t[-1] - tb))
    out = x - w[:, None] * gap[None, :]
    out[-1] = out[0]
    return out, gap


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, periodic: bool) -> np.ndarray:
    """The zero-phase Butterworth low-pass of the module docs (step 4) along axis 0.

    ``periodic``: ``x`` is one closed cycle whose last sample repeats the first.
    """
    nyquist = 0.5 / dt
    if not cutoff_hz < nyquist:
        raise TrajectoryError(f"the filter cutoff {cutoff_hz:g} Hz is not below the "
                              f"Nyquist frequency of the samples ({nyquist:g} Hz at "
                              f"{1.0 / dt:g} Hz): lower --filter-hz or use --no-filter")
    b, a = butter(FILTER_ORDER, cutoff_hz / nyquist)
    if periodic:
        one = x[:-1]
        y = filtfilt(b, a, np.concatenate([one, one, one], axis=0), axis=0, padtype=None)
        mid = y[one.shape[0]: 2 * one.shape[0]]
        return np.vstack([mid, mid[:1]])
    padlen = 3 * max(len(a), len(b))
    if x.shape[0] <= padlen:
        raise TrajectoryError(f"{x.shape[0]} samples are too few to filter (more than "
                              f"{padlen} are needed): use --no-filter")
    return filtfilt(b, a, x, axis=0)


def range_violations(robot: CableRobot, t: np.ndarray, x: np.ndarray) -> list[RangeViolation]:
    """The samples beyond the joint limits, per joint and side (times as given)."""
    out = []
    for i, name in enumerate(robot.joint_names):
        for side, limit, bad in (("lower", robot.lower[i], x[:, i] < robot.lower[i] - 1e-12),
                                 ("upper", robot.upper[i], x[:, i] > robot.upper[i] + 1e-12)):
            k = np.flatnonzero(bad)
            if k.size == 0:
                continue
            w = k[np.argmax(np.abs(x[k, i] - limit))]
            out.append(RangeViolation(name, side, float(limit), int(k.size), float(t[k[0]]),
                                      float(t[k[-1]]), float(x[w, i]), float(t[w]),
                                      robot.joint_kinds[i] != "prismatic"))
    return out


def _gaussian_smooth(x: np.ndarray, sigma_samples: float, periodic: bool) -> np.ndarray:
    half = int(math.ceil(4.0 * sigma_samples))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma_samples) ** 2)
    k /= k.sum()
    if periodic:
        one = x[:-1]
        reps = int(math.ceil(half / max(one.shape[0], 1))) + 1
        ext = np.concatenate([one] * (2 * reps + 1), axis=0)
        y = np.stack([np.convolve(ext[:, i], k, mode="same") for i in range(x.shape[1])],
                     axis=1)
        mid = y[reps * one.shape[0]:(reps + 1) * one.shape[0]]
        return np.vstack([mid, mid[:1]])
    pad = np.concatenate([np.repeat(x[:1], half, 0), x, np.repeat(x[-1:], half, 0)])
    y = np.stack([np.convolve(pad[:, i], k, mode="same") for i in range(x.shape[1])], axis=1)
    return y[half:half + x.shape[0]]


def _clip_smooth(robot: CableRobot, x: np.ndarray, dt: float, cutoff_hz: float,
                 periodic: bool) -> np.ndarray:
    """Clip to the limits, then blend each clipped stretch into a smoothed copy."""
    c = np.clip(x, robot.lower, robot.upper)
    sigma = 1.0 / (2.0 * math.pi * cutoff_hz) / dt
    smooth = _gaussian_smooth(c, sigma, periodic)
    clipped = (c != x).astype(float)
    # weight 1 within about 3 sigma of a clipped sample (where a single clipped sample's
    # smoothed indicator is above a quarter of its peak), falling smoothly to 0 beyond
    s2 = 2.0 * sigma
    j = np.arange(-int(math.ceil(4.0 * s2)), int(math.ceil(4.0 * s2)) + 1)
    peak = 1.0 / float(np.sum(np.exp(-0.5 * (j / s2) ** 2)))
    reach = _gaussian_smooth(clipped, s2, periodic)
    w = smoothstep(np.clip(4.0 * reach / peak, 0.0, 1.0))
    out = (1.0 - w) * c + w * smooth
    return np.clip(out, robot.lower, robot.upper)  # rounding only


def _resample(t: np.ndarray, x: np.ndarray, periodic: bool,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    span = float(t[-1] - t[0])
    n = max(int(math.ceil(span / dt - 1e-9)), 3 if periodic else 1)
    tn = t[0] + np.arange(n + 1) * (span / n)
    tn[-1] = t[-1]
    spline = CubicSpline(t, x, axis=0, bc_type="periodic" if periodic else "not-a-knot")
    xn = spline(tn)
    if periodic:
        xn[-1] = xn[0]
    return tn, xn


# --------------------------------------------------------------------------------------
def prepare_motion(robot: CableRobot, t: np.ndarray, theta: np.ndarray,
                   settings: PrepSettings = PrepSettings(), *, align: Align | None = None,
                   file: str | Path | None = None) -> Preparation:
    """Prepare joint samples into a trajectory (the module docs' steps).

    Args:
        robot: the robot (joint names, kinds and limits).
        t: times (K,) [s], strictly increasing, in the record's time.
        theta: joint samples (K, n) [rad or m], the robot's joint order.
        settings: what to do.
        align: where a cycle should start (the leg: heel strike); ``None``: the
            generic rules.
        file: the record, for messages.

    Raises:
        TrajectoryError: a window outside the record, a named window that is not a
            cycle, samples beyond the joint limits with ``refuse``, a cutoff above the
            Nyquist frequency, a spline that leaves the limits.
    """
    names = list(robot.joint_names)
    revolute = [k != "prismatic" for k in robot.joint_kinds]
    notes: list[str] = []
    info: dict[str, Any] = {"samples": int(t.size), "rate_hz": float(1.0 / np.median(
        np.diff(t)))}
    filtering = settings.filter_hz is not None
    # knots: a planned motion (no filter, no resampling, no cycle asked): its samples are
    # the spline's knots, the record is the cycle, nothing is interpolated or turned
    knots = not filtering and settings.resample_dt is None and settings.cycle == "auto"
    # 1. uniform samples (the filter and the period search need them)
    tu, xu, moved = (t, theta, False) if knots else _uniform(t, theta)
    if moved:
        notes.append(f"the samples are not evenly spaced: interpolated onto their median "
                     f"step {tu[1] - tu[0]:.4g} s")
    info["uniform"] = not moved
    # 2. the cycle
    t0, t1, how, cycles = (float(t[0]), float(t[-1]), "whole record", 1) if knots else \
        _window(tu, xu, settings.cycle, align, file)
    info["cycle"] = {"t0_s": t0, "t1_s": t1, "how": how, "cycles": cycles}
    if how != "whole record":
        notes.append(f"cycle: t = {t0:.3f}-{t1:.3f} s of the record ({how})")
    tw, xw = _cut(tu, xu, t0, t1, uniform=not knots)
    # 3. closure
    gap = xw[-1] - xw[0]
    tol = CLOSURE_FRACTION * np.ptp(xw, axis=0) + CLOSURE_ABS
    periodic = bool(np.all(np.abs(gap) <= tol)) and tw.size >= 4
    if periodic and float(np.max(np.abs(gap))) > EXACT_CLOSURE:
        xw, _ = close_cycle(tw, xw)
        blend_s = BLEND_FRACTION * (tw[-1] - tw[0])
        notes.append(f"closure: the cycle's ends differ by {_fmt_gap(names, revolute, gap)}; "
                     f"blended into its start over its last {BLEND_FRACTION:.0%} "
                     f"({blend_s:.3f} s)")
        info["closure"] = {"blended": True, "gap": dict(zip(names, gap.tolist())),
                           "window_s": blend_s, "blend": "quintic smoothstep"}
    elif periodic:
        xw[-1] = xw[0]
        info["closure"] = {"blended": False, "gap": dict(zip(names, gap.tolist()))}
    else:
        worst = int(np.argmax(np.abs(gap) / tol))
        why = (f"its ends differ by {_fmt_gap(names, revolute, gap)} ({names[worst]}: more "
               f"than {CLOSURE_FRACTION:.0%} of its range in the window)")
        if isinstance(settings.cycle, tuple):
            raise TrajectoryError(f"the window t = {t0:g}-{t1:g} s is not a cycle: {why}",
                                  file=file)
        notes.append(f"the motion is not a cycle: {why}; it is played once, from rest to "
                     "rest (zero velocity at both ends), then held")
        info["closure"] = {"periodic": False, "gap": dict(zip(names, gap.tolist()))}
    info["periodic"] = periodic
    # 4. filter
    dt = float(tw[1] - tw[0])
    if filtering:
        assert settings.filter_hz is not None
        xw = lowpass(xw, dt, settings.filter_hz, periodic)
        info["filter"] = {"type": "butterworth low-pass, zero phase (scipy.signal.filtfilt)",
                          "order": FILTER_ORDER, "passes": 2, "cutoff_hz": settings.filter_hz,
                          "periodic": periodic}
    else:
        info["filter"] = None
    # 5. range of motion
    bad = range_violations(robot, tw, xw)
    info["out_of_range"] = {"mode": settings.out_of_range,
                            "violations": [v.text() for v in bad]}
    if bad:
        listing = "; ".join(v.text() for v in bad)
        if settings.out_of_range != "clip":
            raise TrajectoryError(f"samples outside the joint limits (the patient's range "
                                  f"of motion): {listing}; add --out-of-range clip to clip "
                                  "them", file=file, time=bad[0].worst_t)
        xw = _clip_smooth(robot, xw, dt, settings.filter_hz or DEFAULT_CUTOFF_HZ, periodic)
        notes.append(f"clipped to the joint limits: {listing}")
    # 6. start of a whole closed cycle
    if periodic and align is not None and how == "whole record" and not knots:
        offset, text = align(tw, xw, float(tw[-1] - tw[0]))
        span = float(tw[-1] - tw[0])
        if min(offset, span - offset) > ALIGN_MIN_FRACTION * span:
            k = int(round(offset / dt)) % (tw.size - 1)
            xw = np.vstack([xw[k:-1], xw[:k], xw[k:k + 1]])
            notes.append(f"the cycle starts at {text} (t = {tw[0] + k * dt:.3f} s of the "
                         "record): turned to start there")
            info["cycle"]["start_s"] = float(tw[0] + k * dt)
            info["cycle"]["how"] += f"; turned to start at {text}"
    # 7. speed
    F = float(settings.speed)
    ts = tw[0] + (tw - tw[0]) / F
    info["speed"] = F
    if F != 1.0:
        notes.append(f"speed x{F:g}: one cycle takes {(ts[-1] - ts[0]):.3f} s instead of "
                     f"{(tw[-1] - tw[0]):.3f} s")
    # 8. resampling
    if settings.resample_dt is not None:
        ts, xw = _resample(ts, xw, periodic, settings.resample_dt)
        info["resampled_dt_s"] = float(ts[1] - ts[0])
    traj = JointTrajectory(ts, xw, periodic=periodic, joint_names=robot.joint_names)
    check_joint_limits(robot, traj, file=file)
    return Preparation(trajectory=traj, notes=tuple(notes), info=info, cycles=cycles,
                       periodic=periodic)


def _cut(t: np.ndarray, x: np.ndarray, t0: float, t1: float,
         uniform: bool) -> tuple[np.ndarray, np.ndarray]:
    """The samples of [t0, t1]: as they are when the window is the record, else the
    record's spline on a uniform grid of about the record's step from t0 to t1."""
    if t0 <= t[0] + 1e-12 and t1 >= t[-1] - 1e-12:
        return t.copy(), x.copy()
    h = float(np.median(np.diff(t)))
    if not uniform:
        inside = (t > t0 + 1e-9) & (t < t1 - 1e-9)
        tt = np.concatenate([[t0], t[inside], [t1]])
    else:
        n = max(int(round((t1 - t0) / h)), 3)
        tt = np.linspace(t0, t1, n + 1)
    return tt, CubicSpline(t, x, axis=0, bc_type="not-a-knot")(tt)


def _window(t: np.ndarray, x: np.ndarray, cycle: str | tuple[float, float],
            align: Align | None, file: str | Path | None) -> tuple[float, float, str, int]:
    """The window ``(t0, t1)``, how it was found, and the cycles it holds."""
    if isinstance(cycle, tuple):
        a, b = cycle
        if a < t[0] - 1e-9 or b > t[-1] + 1e-9:
            raise TrajectoryError(f"the cycle t = {a:g}-{b:g} s is not inside the record "
                                  f"(t = {t[0]:g}-{t[-1]:g} s)", file=file)
        if np.count_nonzero((t >= a) & (t <= b)) < 4:
            raise TrajectoryError(f"the cycle t = {a:g}-{b:g} s holds fewer than 4 samples",
                                  file=file)
        return float(a), float(b), "given by cycle", 1
    found = detect_period(t, x)
    if found is None:
        return float(t[0]), float(t[-1]), "whole record", 1
    period, r = found
    dt = float(t[1] - t[0])
    L = int(round(period / dt))
    how = f"period {period:.3f} s by autocorrelation (peak {r:.2f})"
    start = None
    if align is not None:
        k0 = 0
        offset, text = align(t[k0:k0 + L + 1], x[k0:k0 + L + 1], period)
        start = t[0] + offset
        if start + period > t[-1] + 1e-9:  # no whole cycle after it: the one before
            start -= period
        if start < t[0] - 1e-9:
            start = float(t[0])
            how += f", starting at the record's start (too short to start at {text})"
        else:
            how += f", starting at {text}"
    else:
        gaps = [float(np.sum(((x[k + L] - x[k]) / np.maximum(np.ptp(x, axis=0), 1e-12)) ** 2))
                for k in range(0, t.size - L)]
        start = float(t[int(np.argmin(gaps))])
        how += ", starting where one period's ends differ least"
    whole = int(math.floor((t[-1] - start) / period + 1e-6))
    if whole < 1:
        start, whole = float(t[0]), 1
    if cycle == "all":
        return start, min(start + whole * period, float(t[-1])), how + f", {whole} cycles", \
            whole
    return start, start + period, how, 1
