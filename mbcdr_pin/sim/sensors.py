r"""The winch encoders: the only measurement the controller sees (as in the paper).

An :class:`Encoder` turns the true winch angles into what the controller gets:

1. **Noise**: additive Gaussian noise of standard deviation ``noise_std`` [rad], drawn
   from a seeded ``numpy.random.Generator`` (reproducible runs).
2. **Quantisation**: with ``resolution`` counts per revolution, the reading is the
   nearest multiple of :math:`\Delta = 2\pi / \text{resolution}` (the noise is added
   before quantising: it is electrical noise on the read head, and it dithers the
   quantiser). ``resolution=None`` is an ideal encoder.
3. **Rate estimate**: :math:`\dot q` is *not* taken from the plant. It is the backward
   difference of the readings, through a first-order low-pass filter of cutoff
   :math:`f_c` (``cutoff_hz``), discretised exactly for a constant sample time:

   .. math::
       v_k = \frac{q^{meas}_k - q^{meas}_{k-1}}{\Delta t}, \qquad
       \hat{\dot q}_k = \hat{\dot q}_{k-1} + \alpha\,(v_k - \hat{\dot q}_{k-1}), \qquad
       \alpha = 1 - e^{-2\pi f_c \Delta t}.

   The default :math:`f_c` = 250 Hz adds a lag of about :math:`1/(2\pi f_c)` = 0.64 ms
   to the half-sample lag of the difference. That is small next to the 25 ms time
   constant of the sliding surface (λ = 40 1/s). ``cutoff_hz=None`` uses the raw
   difference. With a quantised encoder, one count over one tick is a rate step of
   :math:`\Delta/\Delta t` (1.5 rad/s at 4096 counts and 1 kHz), so the noise scenario
   uses a lower cutoff (``scenarios.py``).

   The lag would bias the error rate by :math:`\ddot q_d\,t_{lag}` if the controller
   compared the estimate with the exact :math:`\dot q_d`, which leaves a winch error of
   that over λ on the sliding surface. The controllers therefore pass q_d through the
   same :class:`RateFilter`
   (:meth:`~mbcdr_pin.control.base.Controller.match_rate_filter`), which removes that bias
   (``tests/test_control.py`` checks the matched filter).

The estimator is initialised by :meth:`Encoder.reset` with the first reading and a
rate the *caller* declares (the known initial condition of the run, by default zero).
It never reads the plant's state after that.
"""

from __future__ import annotations

import math

import numpy as np

from ..estimation.rate_filter import RateFilter
from ..exceptions import ConfigError
from . import sensor_kernel

__all__ = ["DEFAULT_CUTOFF_HZ", "Encoder", "LoadCell", "RateFilter"]

#: Default cutoff of the rate filter [Hz].
DEFAULT_CUTOFF_HZ = 250.0


class Encoder:
    """m winch encoders with quantisation, noise and a filtered rate estimate.

    Args:
        m: number of winches.
        resolution: counts per revolution (> 0), or ``None`` for an ideal encoder.
        noise_std: standard deviation of the additive Gaussian noise [rad] (>= 0).
        cutoff_hz: cutoff of the first-order rate filter [Hz] (> 0), or ``None`` for
            the raw backward difference.
        seed: seed of the noise generator.

    Attributes:
        q_meas: the last reading (m,) [rad] (a buffer).
        dq_est: the last rate estimate (m,) [rad/s] (a buffer).
    """

    def __init__(self, m: int, *, resolution: int | None = None, noise_std: float = 0.0,
                 cutoff_hz: float | None = DEFAULT_CUTOFF_HZ, seed: int = 0) -> None:
        if resolution is not None and (isinstance(resolution, bool) or
                                       not isinstance(resolution, (int, np.integer))
                                       or resolution <= 0):
            raise ConfigError("encoder resolution must be a positive integer of counts per "
                              "revolution, or None", key="simulation.encoder.resolution",
                              value=resolution)
        if not (isinstance(noise_std, (int, float)) and math.isfinite(noise_std)
                and noise_std >= 0):
            raise ConfigError("must be a number >= 0 [rad]",
                              key="simulation.encoder.noise_std", value=noise_std)
        if cutoff_hz is not None and not (isinstance(cutoff_hz, (int, float))
                                          and math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ConfigError("must be > 0 [Hz], or None", key="simulation.encoder.cutoff_hz",
                              value=cutoff_hz)
        self.m = int(m)
        self.resolution = None if resolution is None else int(resolution)
        self.step = None if resolution is None else 2.0 * math.pi / int(resolution)
        self.noise_std = float(noise_std)
        self.cutoff_hz = None if cutoff_hz is None else float(cutoff_hz)
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self.q_meas = np.zeros(self.m)
        self._ideal_read = self.step is None and self.noise_std == 0.0
        self._kernel: tuple | None = None
        self._noise = np.zeros(self.m)
        self.filter: RateFilter | None = None
        self.dq_est = np.zeros(self.m)
        self._first = True
        self._frozen: np.ndarray | None = None     # channels holding their last reading
        self._held = np.zeros(self.m)
        self._offset: np.ndarray | None = None     # a glitch: counts lost or gained

    # -- faults (mbcdr_pin.sim.faults) ----------------------------------------------------
    def freeze(self, j: int) -> None:
        """Channel j reports its last reading from now on (a frozen count)."""
        if self._frozen is None:
            self._frozen = np.zeros(self.m, dtype=bool)
        self._frozen[j] = True
        self._held[j] = self.q_meas[j]
        self._ideal_read = False

    def glitch(self, j: int, size: float) -> None:
        """Channel j's reading jumps by ``size`` [rad] from now on (counts lost or gained,
        as an electrical glitch does to an incremental encoder)."""
        if self._offset is None:
            self._offset = np.zeros(self.m)
        self._offset[j] += float(size)
        self._ideal_read = False

    @property
    def ideal(self) -> bool:
        """No quantisation and no noise (the rate is still estimated)."""
        return self.step is None and self.noise_std == 0.0

    def describe(self) -> dict:
        """JSON-ready parameters."""
        return {"resolution": self.resolution, "noise_std": self.noise_std,
                "cutoff_hz": self.cutoff_hz, "seed": self.seed}

    def _read(self, q_true: np.ndarray, out: np.ndarray) -> None:
        if self._ideal_read:
            np.copyto(out, q_true)
            return
        if self.noise_std > 0.0:
            self._rng.standard_normal(out=self._noise)
            np.multiply(self._noise, self.noise_std, out=self._noise)
            np.add(q_true, self._noise, out=out)
        else:
            np.copyto(out, q_true)
        if self._offset is not None:
            np.add(out, self._offset, out=out)
        if self.step is not None:
            np.divide(out, self.step, out=out)
            np.rint(out, out=out)
            np.multiply(out, self.step, out=out)
        if self._frozen is not None:
            np.copyto(out, self._held, where=self._frozen)

    def reset(self, q_true: np.ndarray, dt: float, dq0: np.ndarray | None = None) -> None:
        """Start a run: first reading, the sample time [s], and the declared initial rate.

        Args:
            q_true: the winch angles at the start [rad].
            dt: the sample time of :meth:`measure` [s] (the controller period).
            dq0: the rate the estimator starts from [rad/s] (the run's known initial
                condition; default zero).
        """
        if not dt > 0:
            raise ConfigError("the sample time must be > 0 [s]", key="dt_control", value=dt)
        self._rng = np.random.default_rng(self.seed)
        self._frozen, self._offset = None, None
        self._ideal_read = self.step is None and self.noise_std == 0.0
        self.filter = RateFilter(self.m, dt, self.cutoff_hz)
        self.dq_est = self.filter.rate
        self._read(q_true, self.q_meas)
        self.filter.reset(self.q_meas, dq0)
        self._first = True
        k = sensor_kernel.compiled()
        f = self.filter
        self._kernel = None if k is None else \
            (k["encoder_update"], f._prev, f.rate, f._v, f._inv_dt, float(f.alpha))

    def measure(self, q_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample: the reading and the rate estimate (buffers, overwritten).

        The first call after :meth:`reset` returns the reset reading and rate.
        """
        if self.filter is None:
            raise ConfigError("call reset() before measure()", key="encoder")
        if self._first:
            self._first = False
            return self.q_meas, self.dq_est
        kernel = self._kernel
        if kernel is not None:                   # sensor_kernel: the same operations
            ideal = self._ideal_read
            if not ideal:
                self._read(q_true, self.q_meas)
            update, prev, rate, v, inv_dt, alpha = kernel
            update(q_true, ideal, self.q_meas, prev, rate, v, inv_dt, alpha)
            return self.q_meas, rate
        self._read(q_true, self.q_meas)
        return self.q_meas, self.filter.update(self.q_meas)


class LoadCell:
    r"""m load cells, one per cable, beside the encoders: what the controller sees of T.

    A reading is the true tension through the cell's bandwidth (a first-order low-pass
    of cutoff :math:`f_c`, discretised exactly for the sample time:
    :math:`y_k = y_{k-1} + \alpha (T_k - y_{k-1})`, :math:`\alpha = 1 -
    e^{-2\pi f_c \Delta t}`), plus a constant bias and Gaussian noise, quantised to the
    cell's resolution. ``cutoff_hz=None`` is an infinitely fast cell, ``resolution=None``
    an unquantised one; the defaults are an ideal cell.

    Args:
        m: number of cables.
        noise_std: standard deviation of the noise [N] (>= 0).
        bias: a constant offset [N], one number or one per cable.
        cutoff_hz: bandwidth [Hz] (> 0) or None.
        resolution: the reading's step [N] (> 0) or None.
        seed: seed of the noise generator.
    """

    def __init__(self, m: int, *, noise_std: float = 0.0, bias: float | np.ndarray = 0.0,
                 cutoff_hz: float | None = None, resolution: float | None = None,
                 seed: int = 0) -> None:
        if not (math.isfinite(noise_std) and noise_std >= 0.0):
            raise ConfigError("must be a number >= 0 [N]", key="simulation.load_cell.noise_std",
                              value=noise_std)
        b = np.broadcast_to(np.asarray(bias, dtype=float), (m,)).copy()
        if not np.all(np.isfinite(b)):
            raise ConfigError("must be finite [N]", key="simulation.load_cell.bias", value=bias)
        if cutoff_hz is not None and not (math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ConfigError("must be > 0 [Hz], or None",
                              key="simulation.load_cell.cutoff_hz", value=cutoff_hz)
        if resolution is not None and not (math.isfinite(resolution) and resolution > 0):
            raise ConfigError("must be > 0 [N], or None",
                              key="simulation.load_cell.resolution", value=resolution)
        self.m = int(m)
        self.noise_std = float(noise_std)
        self.bias = b
        self._bias0 = b.copy()
        self.cutoff_hz = None if cutoff_hz is None else float(cutoff_hz)
        self.resolution = None if resolution is None else float(resolution)
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._alpha = 1.0
        self._y = np.zeros(self.m)          # the filtered tension
        self.T_meas = np.zeros(self.m)      # the last reading (a buffer)
        self._noise = np.zeros(self.m)
        self._ideal = self.noise_std == 0.0 and not np.any(b) and self.resolution is None
        self._has_bias = bool(np.any(b))
        self._kernel = None                 # sensor_kernel's, from the first reset()

    def describe(self) -> dict:
        """JSON-ready parameters."""
        return {"noise_std": self.noise_std, "bias": self.bias.tolist(),
                "cutoff_hz": self.cutoff_hz, "resolution": self.resolution, "seed": self.seed}

    def add_bias(self, j: int, bias: float) -> None:
        """Cell j reads ``bias`` [N] more from now on (a drifting or damaged cell)."""
        self.bias[j] += float(bias)
        self._has_bias = bool(np.any(self.bias))
        self._ideal = False

    def reset(self, T_true: np.ndarray, dt: float) -> np.ndarray:
        """Start a run at the sample time ``dt`` [s]: the filter starts settled on T_true."""
        if not dt > 0:
            raise ConfigError("the sample time must be > 0 [s]", key="dt_control", value=dt)
        np.copyto(self.bias, self._bias0)
        self._has_bias = bool(np.any(self.bias))
        self._ideal = self.noise_std == 0.0 and not self._has_bias and self.resolution is None
        self._rng = np.random.default_rng(self.seed)
        self._alpha = 1.0 if self.cutoff_hz is None else \
            1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
        np.copyto(self._y, T_true)
        k = sensor_kernel.compiled()
        self._kernel = None if k is None else k["load_cell_update"]
        return self._output()

    def measure(self, T_true: np.ndarray) -> np.ndarray:
        """One sample (a buffer, overwritten by the next call) [N]."""
        y = self._y
        if self._ideal and self._kernel is not None:   # sensor_kernel: the same operations
            self._kernel(T_true, y, self.T_meas, self._alpha)
            return self.T_meas
        if self._alpha == 1.0:
            np.copyto(y, T_true)
        else:
            np.subtract(T_true, y, out=self._noise)
            np.multiply(self._noise, self._alpha, out=self._noise)
            np.add(y, self._noise, out=y)
        return self._output()

    def _output(self) -> np.ndarray:
        out = self.T_meas
        if self._ideal:
            np.copyto(out, self._y)
            return out
        np.copyto(out, self._y)
        if self._has_bias:
            np.add(out, self.bias, out=out)
        if self.noise_std > 0.0:
            self._rng.standard_normal(out=self._noise)
            np.multiply(self._noise, self.noise_std, out=self._noise)
            np.add(out, self._noise, out=out)
        if self.resolution is not None:
            np.divide(out, self.resolution, out=out)
            np.rint(out, out=out)
            np.multiply(out, self.resolution, out=out)
        return out
