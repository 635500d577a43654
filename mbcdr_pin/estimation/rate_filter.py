r"""The filtered backward difference: the encoders' rate estimate, and the controllers'
matched filter on their reference (so that the error rate is not biased by the lag)."""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import ConfigError

__all__ = ["RateFilter", "filtered_rates", "settle_ticks"]


class RateFilter:
    r"""Filtered backward difference of a sampled signal (the encoders' rate estimate).

    :math:`\hat v_k = \hat v_{k-1} + \alpha ((x_k - x_{k-1})/\Delta t - \hat v_{k-1})`,
    :math:`\alpha = 1 - e^{-2\pi f_c \Delta t}` (:math:`\alpha = 1` without a cutoff).

    The controllers run one on their reference q_d, with the encoders' settings, so that
    the error rate they use, :math:`\hat{\dot q} - \hat{\dot q}_d`, is the same filter
    applied to :math:`\dot e`: the filter's lag then delays :math:`\dot e` but does not
    bias it (an unmatched filter leaves an error of about :math:`\ddot q_d\,t_{lag} /
    \lambda` on the sliding surface).

    Args:
        m: size of the signal.
        dt: sample time [s].
        cutoff_hz: cutoff [Hz] or None.
    """

    def __init__(self, m: int, dt: float, cutoff_hz: float | None) -> None:
        if not dt > 0:
            raise ConfigError("the sample time must be > 0 [s]", key="dt_control", value=dt)
        self.m = int(m)
        self.dt = float(dt)
        self.cutoff_hz = None if cutoff_hz is None else float(cutoff_hz)
        self.alpha = 1.0 if cutoff_hz is None else \
            1.0 - math.exp(-2.0 * math.pi * float(cutoff_hz) * self.dt)
        self._inv_dt = 1.0 / self.dt
        self.rate = np.zeros(self.m)
        self._prev = np.zeros(self.m)
        self._v = np.zeros(self.m)

    def reset(self, x0: np.ndarray, rate0: np.ndarray | None = None) -> None:
        """Start from the sample x0 and the rate rate0 (default zero)."""
        np.copyto(self._prev, x0)
        if rate0 is None:
            self.rate[:] = 0.0
        else:
            np.copyto(self.rate, rate0)

    def update(self, x: np.ndarray) -> np.ndarray:
        """Take the next sample; returns the rate estimate (a buffer)."""
        v = self._v
        np.subtract(x, self._prev, out=v)
        np.multiply(v, self._inv_dt, out=v)                 # backward difference
        np.copyto(self._prev, x)
        np.subtract(v, self.rate, out=v)
        np.multiply(v, self.alpha, out=v)
        np.add(self.rate, v, out=self.rate)                 # first-order low-pass
        return self.rate


def filtered_rates(x: np.ndarray, rate0: np.ndarray, alpha: float, dt: float,
                   out: np.ndarray) -> np.ndarray:
    r"""What :class:`RateFilter` would output along the samples x (K, m), starting from
    the rate rate0 at sample 0: :math:`\hat v_k = (1 - \alpha)\hat v_{k-1} +
    \alpha (x_k - x_{k-1})/\Delta t`, vectorised (``scipy.signal.lfilter``). Writes
    ``out`` (K, m) and returns it."""
    from scipy.signal import lfilter

    out[0] = rate0
    if x.shape[0] > 1:
        v = np.diff(x, axis=0) / dt
        out[1:] = lfilter([alpha], [1.0, alpha - 1.0], v, axis=0,
                          zi=((1.0 - alpha) * out[0])[None, :])[0]
    return out


def settle_ticks(alpha: float) -> int:
    r"""Samples after which the filter has forgotten its start: :math:`(1-\alpha)^L <
    2^{-60}`, so two runs of it from different rates agree to below 2^-60 of their
    difference (1 without a cutoff, :math:`\alpha = 1`)."""
    if alpha >= 1.0:
        return 1
    return int(math.ceil(60.0 * math.log(2.0) / -math.log1p(-alpha))) + 1
