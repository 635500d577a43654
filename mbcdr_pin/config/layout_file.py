"""Write a cable file: a base file's sections with new anchors and attachments.

Used by ``mbcdr design`` (and ``mbcdr sweep --design``): the written file keeps every
section of the base file (robot, gravity, joints, home, locked, the leg sections task,
floor, end_effector and roles, joints_passive, controller, simulation, scenarios) and each cable's
winch, bounds and elasticity; only ``anchor``, ``attachment`` and a routed cable's guides
(``route``, docs/routing.md) change. A comment header
says how the layout was found. Paths (``robot:``, a trajectory task's ``file:``) are
written relative to the new file's folder when they can be, so the file can be moved
with its URDF. The text is validated by :func:`~mbcdr_pin.config.schema.parse_config`
before it is written.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..files import atomic_write_text
from .schema import parse_config
from .yamlio import loads_yaml

__all__ = ["layout_text", "write_layout"]

#: Top-level sections, in the order they are written.
_ORDER = ("robot", "gravity", "joints", "home", "locked", "task", "floor", "end_effector",
          "roles", "joints_passive", "cables", "controller", "simulation", "scenarios")


class _Dumper(yaml.SafeDumper):
    """Writes every cable in full (no YAML aliases)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def _path_for(path: Path, folder: Path) -> str:
    """``path`` relative to ``folder`` when they share a folder below the root, else
    absolute."""
    path, folder = Path(path).resolve(), Path(folder).resolve()
    try:
        if Path(os.path.commonpath([path, folder])).parent != Path(path.anchor) or \
                Path(os.path.commonpath([path, folder])) == folder:
            return os.path.relpath(path, folder)
    except ValueError:  # another drive
        pass
    return str(path)


def layout_text(template: Mapping[str, Any], cables: Sequence[Mapping[str, Any]],
                header: Sequence[str], *, folder: Path, robot: Path,
                trajectory: Path | None = None) -> str:
    """The cable file's text.

    Args:
        template: the base cable file as loaded (a mapping).
        cables: per cable of the template, in its order: ``{"anchor": ..., "attachment":
            ...}`` (the new entries), and for a routed cable optionally ``"route"``: one
            entry per guide of the template's ``route``, ``None`` to keep the template's.
        header: comment lines (without ``#``).
        folder: the folder the file will be written to.
        robot: the URDF.
        trajectory: a motion file: the written file's task becomes ``{type: trajectory,
            file: ...}``.
    """
    body: dict[str, Any] = {k: template[k] for k in _ORDER if k in template}
    body["robot"] = _path_for(robot, folder)
    task = body.get("task")
    if trajectory is not None:
        body["task"] = {"type": "trajectory", "file": _path_for(trajectory, folder)}
    elif isinstance(task, Mapping) and task.get("type") == "trajectory" and "file" in task:
        raise ValueError("give the base file's trajectory as 'trajectory'")
    out = []
    for base, new in zip(template["cables"], cables, strict=True):
        entry = dict(base)
        entry["anchor"] = new["anchor"]
        entry["attachment"] = new["attachment"]
        if new.get("route") is not None:
            old_route = list(base.get("route") or ())
            if len(new["route"]) != len(old_route):
                raise ValueError(f"cable '{base.get('name')}': {len(new['route'])} guides "
                                 f"for a route of {len(old_route)}")
            entry["route"] = [g if r is None else r
                              for g, r in zip(old_route, new["route"], strict=True)]
        out.append({k: entry[k] for k in ("name", "anchor", "route", "attachment", "winch",
                                          "bounds", "cable") if k in entry})
    body["cables"] = out
    text = "".join(f"# {line}\n" if line else "#\n" for line in header)
    ordered = {key: body[key] for key in _ORDER if key in body}
    return text + yaml.dump(ordered, Dumper=_Dumper, sort_keys=False,
                            default_flow_style=None, width=100, allow_unicode=True)


def write_layout(path: str | Path, template: Mapping[str, Any],
                 cables: Sequence[Mapping[str, Any]], header: Sequence[str], *,
                 robot: Path, trajectory: Path | None = None) -> Path:
    """Validate :func:`layout_text` and write it to ``path`` atomically.

    Raises:
        ConfigError: the text is not a valid cable file (a bug: the design wrote it).
    """
    path = Path(path).resolve()
    text = layout_text(template, cables, header, folder=path.parent, robot=robot,
                       trajectory=trajectory)
    parse_config(loads_yaml(text), path, base=path.parent)
    return atomic_write_text(path, text)
