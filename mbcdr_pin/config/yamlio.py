"""Reading YAML: YAML 1.2 numbers, errors that name the file and the line."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..exceptions import ConfigError


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats: ``5e4`` and ``1.0e-3`` are numbers.

    (PyYAML follows YAML 1.1, where ``5.0e4`` without an exponent sign is a string.)
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def load_yaml(path: str | Path) -> Any:
    """Read a YAML file with YAML 1.2 number rules; errors name the file and line."""
    path = Path(path)
    try:
        return yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 (SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"not valid YAML{where}", file=path) from exc
