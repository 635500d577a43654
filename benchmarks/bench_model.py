"""Median time per call of the model's kinematics and dynamics on the default leg.

Prints one JSON object: the leg's kinematics pass (cable lengths and Jacobian), the full
pass (plus M and N), M and N alone, the Pinocchio calls they are made of, and the full
pass on each generic model of ``tests/models`` (``full_pass_us_by_model``, with its n
and m). The robots are the shared test problems of ``tests/problems.py``.

Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
import problems  # noqa: E402
from _timing import median_us, pop_markdown, write_markdown  # noqa: E402


def _random_state(robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A configuration inside the joint limits and joint rates in [-2, 2]."""
    theta = robot.lower + (robot.upper - robot.lower) * rng.random(robot.n_dof)
    return theta, rng.uniform(-2, 2, robot.n_dof)


def main(argv: list[str] | None = None) -> None:
    markdown, _ = pop_markdown(sys.argv[1:] if argv is None else list(argv))
    robot = problems.leg_robot()
    rng = np.random.default_rng(0)
    theta, dtheta = _random_state(robot, rng)
    model, data = robot.model, robot.data
    by_model = {}
    for name in problems.MODEL_NAMES:
        other = problems.generic_robot(name)
        th, dth = _random_state(other, rng)
        us = median_us(lambda r=other, a=th, b=dth: r.update(a, b), number=1000, repeat=5)
        by_model[name] = {"n": other.n_dof, "m": other.n_cables, "us": round(us, 3)}
    result = {
        "robot": f"default leg ({robot.n_dof} DOF, {robot.n_cables} cables)",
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
        "full_pass_us_by_model": by_model,
    }
    result = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in result.items()}
    print(json.dumps(result, indent=1))
    write_markdown(markdown, result, f"benchmarks/{Path(__file__).name}")


if __name__ == "__main__":
    main()
