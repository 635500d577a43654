r"""Heel strike in a recorded gait cycle, from the joint angles alone (leg knowledge).

A gait cycle runs from one heel strike to the next (0 % to 100 %). A motion-capture
record of joint angles need not start there, and carries no foot contact. The heel
strike is found by matching the cycle against the normative curves
(:func:`~mbcdr_pin.plan.gait.normative_gait_angles`, whose phase 0 is heel strike): the
circular shift :math:`\varphi` of the recorded hip, knee and ankle angles that
maximises their mean Pearson correlation with the normative ones,

.. math:: \varphi^* = \arg\max_\varphi \frac13 \sum_{j \in \{hip, knee, ankle\}}
          \mathrm{corr}\big(\theta_j(t_0 + (s + \varphi) P),\ \bar\theta_j(s)\big),

on 200 phases s. The correlation ignores the curves' offsets and scales, so a patient's
smaller range or a calibration offset does not move the estimate; the shape of the
cycle (the knee's swing peak, the hip's single wave) fixes it. On the normative curves
themselves the shift is recovered to one phase step (0.5 %).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np

from .gait import normative_gait_angles

__all__ = ["PHASES", "heel_strike_offset"]

#: Phases per cycle of the template match.
PHASES: Final = 200


def heel_strike_offset(t: np.ndarray, theta: np.ndarray, period: float,
                       role_index: Sequence[int]) -> tuple[float, float]:
    """Where heel strike falls in one cycle.

    Args:
        t: times (K,) [s] of one cycle, from t[0] to t[0] + period (or a little less).
        theta: joint samples (K, n) [rad].
        period: the cycle's duration [s].
        role_index: the columns of hip, knee and ankle.

    Returns:
        ``(offset, correlation)``: the time from ``t[0]`` to heel strike, in
        ``[0, period)`` [s], and the mean correlation there [-].
    """
    s = np.arange(PHASES) / PHASES
    tau = t[0] + s * period
    rec = np.stack([np.interp(tau, t, theta[:, i]) for i in role_index], axis=1)
    ref = normative_gait_angles(s)
    rec = rec - rec.mean(axis=0)
    ref = ref - ref.mean(axis=0)
    rn = np.linalg.norm(rec, axis=0)
    fn = np.linalg.norm(ref, axis=0)
    rec = rec / np.where(rn > 0, rn, 1.0)
    ref = ref / fn
    # circular cross-correlation: c[j] = sum_k rec[(k + j) mod N] ref[k], per joint
    c = np.real(np.fft.ifft(np.fft.fft(rec, axis=0) * np.conj(np.fft.fft(ref, axis=0)),
                            axis=0)).mean(axis=1)
    j = int(np.argmax(c))
    return float(j / PHASES * period), float(c[j])
