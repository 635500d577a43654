"""mbcdr-pin: multi-body cable-driven robots from URDF, with Pinocchio and ProxSuite."""

from .config import RobotConfig, load_config
from .exceptions import (
    ConfigError,
    InfeasibleError,
    MbcdrError,
    ModelError,
    TrajectoryError,
)
from .model import CableRobot, CableState
from .winch import WinchModel

__version__ = "0.1.0"

__all__ = [
    "CableRobot",
    "CableState",
    "ConfigError",
    "InfeasibleError",
    "MbcdrError",
    "ModelError",
    "RobotConfig",
    "TrajectoryError",
    "WinchModel",
    "load_config",
]
