"""Median time per call of the model's kinematics and dynamics on the default leg.

Prints one JSON object. Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_us  # noqa: E402

from mbcdr_pin import CableRobot  # noqa: E402
from mbcdr_pin.resources import default_cables  # noqa: E402


def main() -> None:
    robot = CableRobot.from_files(None, default_cables())
    rng = np.random.default_rng(0)
    theta = robot.lower + (robot.upper - robot.lower) * rng.random(robot.n_dof)
    dtheta = rng.uniform(-2, 2, robot.n_dof)
    model, data = robot.model, robot.data
    result = {
        "robot": "default leg (3 DOF, 4 cables)",
        "kinematics_lengths_jacobian_us": median_us(lambda: robot.update(theta)),
        "full_pass_lengths_jacobian_M_N_us": median_us(lambda: robot.update(theta, dtheta)),
        "mass_matrix_us": median_us(lambda: robot.mass_matrix(theta)),
        "nonlinear_effects_us": median_us(lambda: robot.nonlinear_effects(theta, dtheta)),
        "pinocchio_computeJointJacobians_us": median_us(
            lambda: pin.computeJointJacobians(model, data, theta)),
        "pinocchio_computeAllTerms_us": median_us(
            lambda: pin.computeAllTerms(model, data, theta, dtheta)),
        "pinocchio_aba_us": median_us(lambda: pin.aba(model, data, theta, dtheta, dtheta)),
        "target_full_pass_us": 10.0,
    }
    print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                      for k, v in result.items()}, indent=1))


if __name__ == "__main__":
    main()
