"""Winch-space controllers: one base class, one module per controller.

* :class:`Controller` (``base.py``): the interface and the shared feedforward (tension
  QP, stretch compensation, winch model).
* :class:`SlidingModeController` (``smc.py``): the paper's SMC, corrected.
* :class:`PDController` (``pd.py``): the PD baseline.
* ``gains.py``: the gain containers and the default gains computed from the model.
* ``variants/``: each controller's declaration (:data:`~mbcdr_pin.variants.CONTROLLERS`):
  its name, keys and build. They import nothing heavy, so the names below are loaded on
  first use (``mbcdr --help`` reads the declarations without Pinocchio).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "Controller": "base",
    "PDController": "pd",
    "PDGains": "gains",
    "SMCGains": "gains",
    "SlidingModeController": "smc",
    "default_pd_gains": "gains",
    "default_smc_gains": "gains",
    "model_gains": "gains",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)
