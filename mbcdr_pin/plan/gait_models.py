"""The built-in maps of the gait models' coordinates to the leg's roles (leg knowledge).

``--map gait2392`` (or ``gait2354``, ``gait10dof18musc``, ``rajagopal``, ``plugingait``)
with ``--side right|left`` (default right) maps the model's hip, knee and ankle columns
(:data:`~mbcdr_pin.plan.gait_models_data.GAIT_MODEL_MAPS`) to the joints that play
those roles in the cable file (``roles:``), with the signs that make flexion and
dorsiflexion positive.

Without ``--map``, a file whose columns are not the joints' names is matched against
the built-in maps when the cable file sets the three roles: the first model whose
three columns the file has. gait2392, gait2354, gait10dof18musc and Rajagopal share
their coordinate names but not the knee's sign; they are told apart by the knee column:
its median is negative in flexion for the first three (their knee range is
[-120, 10] deg) and positive for Rajagopal's ([0, 120] deg). The choice is printed.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..config.leg_roles import LEG_ROLES
from ..exceptions import ConfigError
from .gait_models_data import (
    GAIT_MODEL_MAPS,
    OPENSIM_KNEE_NEGATIVE_MODELS,
    SIDE_LETTERS,
)
from .motion_files import MotionTable
from .motion_map import ColumnMap

__all__ = ["builtin_map", "guess_builtin_map", "model_names"]


def model_names() -> tuple[str, ...]:
    """The built-in maps' names."""
    return tuple(GAIT_MODEL_MAPS)


def _columns(model: str, side: str) -> dict[str, tuple[str, float]]:
    s = SIDE_LETTERS[side]
    return {role: (pattern.format(s=s, S=s.upper()), sign)
            for role, (pattern, sign) in GAIT_MODEL_MAPS[model].items()}


def builtin_map(model: str, side: str, roles: Mapping[str, str]) -> ColumnMap:
    """The built-in map ``model`` for ``side``, onto the joints of ``roles``.

    Raises:
        ConfigError: an unknown model, or a cable file without the three roles.
    """
    key = model.strip().lower()
    if key not in GAIT_MODEL_MAPS:
        raise ConfigError(f"unknown map (built-in maps: {', '.join(GAIT_MODEL_MAPS)}; or "
                          "joint=column,...)", key="--map", value=model)
    missing = [r for r in LEG_ROLES if r not in roles]
    if missing:
        raise ConfigError(f"the built-in map {key} needs the leg roles; the cable file's "
                          f"roles: lacks {', '.join(missing)} (or give joint=column,...)",
                          key="--map", value=model)
    cols = _columns(key, side)
    return ColumnMap(tuple((roles[r], cols[r][0], cols[r][1]) for r in LEG_ROLES),
                     name=f"{key} ({side})")


def guess_builtin_map(table: MotionTable, side: str,
                      roles: Mapping[str, str]) -> tuple[ColumnMap, str] | None:
    """The built-in map whose columns the table has, and a note; ``None`` if none fits."""
    if any(r not in roles for r in LEG_ROLES):
        return None
    for model in GAIT_MODEL_MAPS:
        cols = _columns(model, side)
        if not all(c in table.names for c, _ in cols.values()):
            continue
        if model in OPENSIM_KNEE_NEGATIVE_MODELS or model == "rajagopal":
            knee = table.values[:, table.names.index(cols["knee"][0])]
            negative = bool(np.nanmedian(knee) < 0.0)
            model = "gait2392" if negative else "rajagopal"
            how = ("its knee angle is negative in flexion: the convention of gait2392, "
                   "gait2354 and gait10dof18musc" if negative else
                   "its knee angle is positive in flexion: Rajagopal's convention")
        else:
            how = f"its columns are {model}'s"
        cmap = builtin_map(model, side, roles)
        return cmap, (f"the columns are the OpenSim gait models' names, {side} side; "
                      f"{how}: --map {model} --side {side} ({cmap.text()})"
                      if model != "plugingait" else
                      f"{how}, {side} side: --map {model} --side {side} ({cmap.text()})")
    return None
