"""The tension distribution (eq. 20, corrected): W T = U inside the tension box.

* :mod:`~mbcdr_pin.tension.solver`: :class:`TensionSolver`, the one entry point;
* :mod:`~mbcdr_pin.tension.closed_form`: exact solution for m − n = 1;
* :mod:`~mbcdr_pin.tension.workspace`: the ProxSuite QP, built once, warm-started;
* :mod:`~mbcdr_pin.tension.fallback`: exact fallbacks (least violation, active set);
* :mod:`~mbcdr_pin.tension.margins`: force closure and the exact tension margin (any m − n).
"""

from .closed_form import nullspace_interval
from .fallback import closest_admissible
from .margins import force_closure, tension_margin_lp, tension_margins, vertex_margins
from .solver import METHODS, OBJECTIVES, TensionResult, TensionSolver

__all__ = [
    "METHODS",
    "OBJECTIVES",
    "TensionResult",
    "TensionSolver",
    "closest_admissible",
    "force_closure",
    "nullspace_interval",
    "tension_margin_lp",
    "tension_margins",
    "vertex_margins",
]
