"""What was run: the provenance block of ``summary.json``, from the Result's metadata.

:func:`provenance` gathers, in one place, what a reader needs to reproduce a run:

==================  ==================================================================
key                 what
==================  ==================================================================
``package``         ``mbcdr-pin`` and its ``version``
``command``         the command line (``mbcdr run ...``), when run from it
``scenario``        the scenario and the run's label (``mass+20%``)
``urdf``            the URDF (the patient) and its SHA-256
``cables``          the cable file and its SHA-256
``controller``      its name, settings and ``gains`` (one value per winch)
``trajectory``      the task: kind, source, the file and its SHA-256, speed, repeat,
                    whether it is a cycle
``preparation``     what was done to the file's samples: format, map, cycle, closure,
                    ``filter`` (type, order, passes, cutoff; ``null``: none), range of
                    motion, resampling (:mod:`~mbcdr_pin.plan.motion_prep`)
``timing``          dt_control, dt_plant, integrator, duration [s]
==================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..sim.result import Result

__all__ = ["provenance"]


def _sha256(path: Any) -> str | None:
    from ..files import file_sha256

    if not path:
        return None
    try:
        return file_sha256(Path(str(path)))
    except OSError:
        return None


def provenance(result: Result, command: Sequence[str] | None = None) -> dict[str, Any]:
    """The provenance block of a run's summary (module docs), JSON-ready."""
    from .. import __version__

    meta = result.meta
    task: Mapping[str, Any] = meta.task if isinstance(meta.task, Mapping) else {}
    ctrl: Mapping[str, Any] = meta.controller if isinstance(meta.controller, Mapping) else {}
    trajectory = {k: task.get(k) for k in ("kind", "source", "file", "sha256", "speed",
                                            "repeat", "periodic", "cycles", "span_s")}
    return {
        "package": "mbcdr-pin",
        "version": __version__,
        "command": None if command is None else ["mbcdr", *map(str, command)],
        "scenario": meta.scenario,
        "run": meta.run,
        "urdf": meta.urdf,
        "urdf_sha256": _sha256(meta.urdf),
        "cables": meta.cables,
        "cables_sha256": _sha256(meta.cables),
        "controller": {k: v for k, v in ctrl.items() if k != "gains"},
        "gains": ctrl.get("gains"),
        "trajectory": trajectory,
        "preparation": task.get("preparation"),
        "timing": {"dt_control": meta.dt_control, "dt_plant": meta.dt_plant,
                   "integrator": meta.integrator, "duration": meta.duration},
    }
