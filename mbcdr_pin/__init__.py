"""mbcdr-pin: multi-body cable-driven robots from URDF, with Pinocchio and ProxSuite.

The viewer (:mod:`mbcdr_pin.viz`, meshcat and matplotlib) is not imported here.
"""

from .check import CheckReport, check_reference
from .config import RobotConfig, load_config
from .control import Controller, PDController, PDGains, SlidingModeController, SMCGains
from .exceptions import (
    ConfigError,
    InfeasibleError,
    MbcdrError,
    ModelError,
    ResultError,
    TrajectoryError,
)
from .layout import design_layout
from .model import CableRobot, CableState
from .patient import make_patient_urdf
from .plant import Plant
from .result import Result
from .scenarios import SCENARIOS, run_scenario
from .sensors import Encoder
from .simulate import simulate, summarize, write_outputs
from .sweep import patient_grid, sweep
from .tension import TensionResult, TensionSolver
from .trajectory import (
    GaitSpec,
    JointTrajectory,
    Reference,
    build_reference,
    default_trajectory,
    load_trajectory,
)
from .winch import WinchModel

__version__ = "0.1.0"

__all__ = [
    "SCENARIOS",
    "CableRobot",
    "CableState",
    "CheckReport",
    "ConfigError",
    "Controller",
    "Encoder",
    "GaitSpec",
    "InfeasibleError",
    "JointTrajectory",
    "MbcdrError",
    "ModelError",
    "PDController",
    "PDGains",
    "Plant",
    "Reference",
    "Result",
    "ResultError",
    "RobotConfig",
    "SMCGains",
    "SlidingModeController",
    "TensionResult",
    "TensionSolver",
    "TrajectoryError",
    "WinchModel",
    "build_reference",
    "check_reference",
    "default_trajectory",
    "design_layout",
    "load_config",
    "load_trajectory",
    "make_patient_urdf",
    "patient_grid",
    "run_scenario",
    "simulate",
    "summarize",
    "sweep",
    "write_outputs",
]
