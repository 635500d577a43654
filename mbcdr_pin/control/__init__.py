"""Winch-space controllers: one base class, one module per controller.

* :class:`Controller` (``base.py``): the interface and the shared feedforward (tension
  QP, stretch compensation, winch model).
* :class:`SlidingModeController` (``smc.py``): the paper's SMC, corrected.
* :class:`PDController` (``pd.py``): the PD baseline.
* ``gains.py``: the gain containers and the default gains computed from the model.
"""

from .base import Controller
from .gains import PDGains, SMCGains, default_pd_gains, default_smc_gains, model_gains
from .pd import PDController
from .smc import SlidingModeController

__all__ = [
    "Controller",
    "PDController",
    "PDGains",
    "SMCGains",
    "SlidingModeController",
    "default_pd_gains",
    "default_smc_gains",
    "model_gains",
]
