"""A layout of a patient's own, for the sweep (``mbcdr sweep --design``).

For a patient who fails with the shared layout, :func:`design_patient` writes the
patient's URDF and a designed cable file into the sweep's ``designs/`` folder
(``<sex>_<height>m_<mass>kg.urdf`` and ``.yaml``), designed in the default frame (the
leg's, from the shared layout: :func:`~mbcdr_pin.studies.layout_design.design_file`,
seeded with the shared layout), and runs the patient's row again with it (the check and
the closed loop, :func:`~mbcdr_pin.studies.patient_sweep.run_patient`). The returned
columns say whether the patient is now served, or why not.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from ..exceptions import MbcdrError

if TYPE_CHECKING:
    from .patients import Patient

__all__ = ["DESIGN_COLUMNS", "DESIGN_TIME", "design_patient", "design_stem"]

#: The sweep's columns that this module fills.
DESIGN_COLUMNS: Final = ("designed_margin_n", "design_seconds", "designed_layout",
                         "designed_passed", "design_note")
#: The default time limit of one patient's design [s].
DESIGN_TIME: Final = 60.0


def design_stem(patient: Patient) -> str:
    """The file name (without suffix) of a patient's designed layout."""
    return f"{patient.sex}_{patient.height:.2f}m_{patient.mass:g}kg"


def design_patient(patient: Patient, cables: str | None, duration: float | None,
                   folder: str | Path, time_limit: float = DESIGN_TIME,
                   seed: int = 0, *,
                   run_row: Callable[[Patient, str, float | None], dict[str, Any]]
                   ) -> dict[str, Any]:
    """Design a layout for one patient, save it, and run the patient's row with it
    (``run_row(patient, cables, duration)``: the sweep's
    :func:`~mbcdr_pin.studies.patient_sweep.run_patient`).

    Returns the :data:`DESIGN_COLUMNS` (never raises on bad physics: a failure is a note).
    """
    from ..analysis.design import SearchSettings
    from ..config.resources import default_cables
    from ..model.patient import make_patient_urdf
    from ..model.robot import CableRobot
    from ..plan.task import task_trajectory
    from .layout_design import design_file

    t0 = time.perf_counter()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = design_stem(patient)
    out: dict[str, Any] = {"designed_passed": False}
    try:
        urdf = folder / f"{stem}.urdf"
        make_patient_urdf(patient.height, patient.mass, patient.sex, patient.side, path=urdf)
        base = Path(cables) if cables else default_cables()
        robot = CableRobot.from_files(urdf, base)
        task = task_trajectory(robot)
        outcome = design_file(robot, task, folder / f"{stem}.yaml", template=base,
                              search=SearchSettings(seed=seed, time_limit=time_limit))
        out["designed_margin_n"] = round(outcome.margin, 3)
        out["designed_layout"] = str(outcome.path)
        out["design_seconds"] = round(time.perf_counter() - t0, 1)
        if not outcome.feasible:
            out["design_note"] = outcome.message
            return out
        again = run_row(patient, str(outcome.path), duration)
        out["designed_passed"] = again["passed"] is True
        out["design_note"] = "" if out["designed_passed"] else \
            f"designed layout: {again['error']}"
    except MbcdrError as exc:
        out["design_note"] = f"design failed: {exc}"
    out.setdefault("design_seconds", round(time.perf_counter() - t0, 1))
    return out
