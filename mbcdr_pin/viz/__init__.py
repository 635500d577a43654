"""Show a Result: the meshcat playback (static HTML, live viewer) and the paper's figures.

Importing this package is light: meshcat and matplotlib are imported only when one of
the names below is first used.

* :func:`write_playback_html` (``mbcdr run``): one self-contained HTML file that plays
  the motion in any browser, with no server and no network.
* :func:`serve` (``mbcdr view``): the live meshcat viewer on 127.0.0.1.
* :func:`write_figures`: the PNG figures (end-effector path, tensions, torques, winch
  tracking...).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "PlaybackScene": "scene",
    "SceneRecorder": "static_html",
    "ViewerError": "live",
    "serve": "live",
    "tension_colors": "scene",
    "write_playback_html": "static_html",
    "downsample_minmax": "plots",
    "write_figures": "plots",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
