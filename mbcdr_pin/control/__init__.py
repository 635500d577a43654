"""Winch-space controllers: one base class, one module per controller.

* :class:`Controller` (``base.py``): the interface and the shared feedforward (tension
  QP, stretch compensation, winch model).
* :class:`SlidingModeController` (``smc.py``): the paper's SMC, corrected.
* :class:`PDController` (``pd.py``): the PD baseline.
"""

from .base import Controller
from .pd import PDController, PDGains, default_pd_gains
from .smc import SlidingModeController, SMCGains, default_smc_gains

__all__ = [
    "Controller",
    "PDController",
    "PDGains",
    "SMCGains",
    "SlidingModeController",
    "default_pd_gains",
    "default_smc_gains",
]
