"""Find the shipped data (``urdf/``, ``cables.yaml``) and example-robot-data's files.

The shipped data lives at the repository root. A wheel carries a copy under
``mbcdr_pin/_data`` (see ``pyproject.toml``), so both an editable install and a normal
install find it. example-robot-data ships no Python module: its files are located from
the installed distribution's file list, never from a hard-coded path.
"""

from __future__ import annotations

import importlib.metadata
from functools import lru_cache
from pathlib import Path

from ..exceptions import ConfigError

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the mbcdr_pin package
ERD_PREFIX = "example-robot-data:"


def data_dir() -> Path:
    """Directory that holds ``cables.yaml`` and ``urdf/`` [installed or in the repo]."""
    installed = _PACKAGE_DIR / "_data"
    if (installed / "cables.yaml").is_file():
        return installed
    return _PACKAGE_DIR.parent


def data_path(name: str) -> Path:
    """Path of a shipped data file, for example ``"urdf/lower_limb.urdf"``."""
    path = data_dir() / name
    if not path.exists():
        raise ConfigError("shipped data file not found", file=path)
    return path


def default_cables() -> Path:
    """The default cable layout, ``cables.yaml``."""
    return data_path("cables.yaml")


def default_urdf() -> Path:
    """The default patient, ``urdf/lower_limb.urdf``."""
    return data_path("urdf/lower_limb.urdf")


@lru_cache(maxsize=1)
def example_robot_data_dir() -> Path:
    """The ``robots`` directory of the installed example-robot-data distribution."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ConfigError("example-robot-data is not installed; run: pip install "
                          "example-robot-data") from exc
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("robots")
            if i > 0 and parts[i - 1] == "example-robot-data":
                return Path(str(dist.locate_file(Path(*parts[: i + 1])))).resolve()
    raise ConfigError("example-robot-data is installed but ships no robots/ directory")


def example_robot_data_path(relative: str) -> Path:
    """A file of example-robot-data, for example ``"human_description/robots/human.urdf"``."""
    path = example_robot_data_dir() / relative
    if not path.exists():
        raise ConfigError("no such file in example-robot-data", file=path)
    return path


def resolve_robot_path(spec: str, base: Path) -> Path:
    """Resolve a ``robot:`` entry: relative to ``base`` or ``example-robot-data:<path>``."""
    if spec.startswith(ERD_PREFIX):
        return example_robot_data_path(spec[len(ERD_PREFIX):])
    path = Path(spec)
    return path if path.is_absolute() else (base / path)


def package_dirs() -> list[str]:
    """Directories against which ``package://`` mesh paths are resolved.

    example-robot-data's URDFs name meshes ``package://example-robot-data/robots/...``;
    the directory that holds ``example-robot-data`` resolves them.
    """
    try:
        return [str(example_robot_data_dir().parent.parent)]
    except ConfigError:
        return []
