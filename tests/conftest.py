"""Shared fixtures: the default robot, small cable configs built in Python."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mbcdr_pin import CableRobot
from mbcdr_pin.config import parse_config
from mbcdr_pin.config.resources import default_cables

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"

WINCH = {"drum_radius": 0.025, "pitch": 0.0025, "ratio": 1.0, "inertia": 5.0e-4,
         "coulomb": 0.0, "viscous": 0.0, "torque_max": 10.0}


def cable(name: str, anchor, link: str, point, **over) -> dict:
    """A cable entry of cables.yaml as a Python dict."""
    c = {"name": name, "anchor": list(anchor), "attachment": {"link": link, "point": list(point)},
         "winch": dict(WINCH), "bounds": {"t_min": 1.0, "t_max": 300.0},
         "cable": {"stiffness": 5.0e4, "damping": 0.0}}
    c.update(over)
    return c


#: A second cable for one-joint test robots (m >= n + 1 is required): anchored above the
#: pivot, attached near it, clear of the pendulum's rod.
SPARE = cable("spare", [0.0, 0.0, 1.0], "link", [0.0, 0.0, -0.1])


def robot_from(urdf: Path, joints, cables, **top) -> CableRobot:
    raw = {"robot": str(urdf), "joints": list(joints), "cables": list(cables)}
    raw.update(top)
    return CableRobot.from_config(parse_config(raw, None))


@pytest.fixture(scope="session")
def leg() -> CableRobot:
    return CableRobot.from_files(None, default_cables())


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def random_configs(robot: CableRobot, rng: np.random.Generator, k: int) -> np.ndarray:
    """k configurations drawn uniformly inside the joint limits (1 deg inside)."""
    lo, hi = robot.lower + 0.02, robot.upper - 0.02
    return lo + (hi - lo) * rng.random((k, robot.n_dof))
