"""The cable file, validated: ``load_config(path)`` gives a frozen :class:`RobotConfig`.

No physics here, and nothing heavy: NumPy and PyYAML only.
"""

from .schema import (
    AnchorSpec,
    AttachmentSpec,
    CableConfig,
    RobotConfig,
    WinchConfig,
    drum_rate,
    load_config,
    parse_config,
)
from .validators import Reader, check_mapping
from .yamlio import load_yaml

__all__ = [
    "AnchorSpec",
    "AttachmentSpec",
    "CableConfig",
    "Reader",
    "RobotConfig",
    "WinchConfig",
    "check_mapping",
    "drum_rate",
    "load_config",
    "load_yaml",
    "parse_config",
]
