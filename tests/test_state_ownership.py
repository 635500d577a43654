"""Each role owns its state: no query of the robot can change the plant's trajectory.

The plant works on its own clone of the robot (its own Pinocchio Data and buffers), and
the robot's plain API runs on a private clone of its own. Two plants are stepped side by
side; between every ``step()`` and ``observe()`` of one of them, every public query of
the robot (and of the plant's robot), a reference build, a tensionability check and a
controller tick run. The two trajectories must agree bit for bit.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from conftest import ROOT

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.control import SlidingModeController
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.sim.plant import Plant

#: Public methods that build or copy robots rather than query one.
CONSTRUCTORS = {"from_files", "from_config", "clone", "scaled", "with_passive_known"}


def _queries(robot: CableRobot, theta: np.ndarray, dtheta: np.ndarray) -> dict:
    """Every public query of ``robot``, each with valid arguments."""
    n = robot.n_dof
    frame = robot.joint_names[-1]
    return {
        "update": lambda: robot.update(theta, dtheta),
        "update_lengths": lambda: robot.update_lengths(theta),
        "cable_lengths": lambda: robot.cable_lengths(theta),
        "cable_jacobian": lambda: robot.cable_jacobian(theta),
        "structure_matrix": lambda: robot.structure_matrix(theta),
        "attachment_points": lambda: robot.attachment_points(theta),
        "cable_points": lambda: robot.cable_points(theta),
        "guide_points": lambda: robot.guide_points(theta),
        "cable_directions": lambda: robot.cable_directions(theta),
        "mass_matrix": lambda: robot.mass_matrix(theta),
        "nonlinear_effects": lambda: robot.nonlinear_effects(theta, dtheta),
        "gravity_torque": lambda: robot.gravity_torque(theta),
        "inverse_dynamics": lambda: robot.inverse_dynamics(theta, dtheta, np.ones(n)),
        "forward_dynamics": lambda: robot.forward_dynamics(theta, dtheta, np.ones(n)),
        "cable_rates": lambda: robot.cable_rates(theta, dtheta),
        "jacobian_derivative_times_velocity":
            lambda: robot.jacobian_derivative_times_velocity(theta, dtheta),
        "jdot_dtheta": lambda: robot.jdot_dtheta(theta, dtheta),
        "frame_position": lambda: robot.frame_position(frame, theta),
        "frame_jacobian": lambda: robot.frame_jacobian(frame, theta),
        "distal_point": lambda: robot.distal_point(robot.config.cables[0].attachment.link),
        "link_masses": lambda: robot.link_masses(),
        "summary": lambda: robot.summary(),
        "passive_torque": lambda: robot.passive_torque(theta, dtheta),
    }


def test_every_public_query_is_exercised(leg):
    public = {name for name, _ in inspect.getmembers(CableRobot, callable)
              if not name.startswith("_")} - CONSTRUCTORS
    covered = set(_queries(leg, leg.home, np.zeros(leg.n_dof)))
    assert public == covered, f"add the new queries to this test: {sorted(public ^ covered)}"


@pytest.mark.parametrize("cables", [default_cables(), ROOT / "tests" / "models" / "arm2_6c.yaml",
                                    ROOT / "tests" / "models" / "arm2_routed.yaml"],
                         ids=["leg", "arm2_6c", "arm2_routed"])
def test_queries_between_step_and_observe_change_nothing(cables):
    robot = CableRobot.from_files(None, cables)
    task = task_trajectory(robot)
    ref = build_reference(robot, task.trajectory, np.arange(40) * 1e-3)
    ctrl = SlidingModeController(robot, ref)
    # the quiet plant is built from a robot of its own that nobody else touches
    quiet, busy = Plant(CableRobot.from_files(None, cables)), Plant(robot)
    q0, dq0, _ = ctrl.desired(0)
    x0 = quiet.pack(ref.theta[0] + 0.01, ref.dtheta[0], q0, dq0)  # off the reference
    tau = -robot.winch.r * ctrl.desired(0)[2]
    for p in (quiet, busy):
        p.reset(x0)
        p.set_torque(tau)
    rng = np.random.default_rng(7)
    for k in range(40):
        quiet.step()
        busy.step()
        theta = robot.lower + (robot.upper - robot.lower) * rng.random(robot.n_dof)
        dtheta = rng.normal(size=robot.n_dof)
        for plants_own, who in ((False, robot), (True, busy.robot)):
            for name, query in _queries(who, theta, dtheta).items():
                if plants_own and name in ("update", "update_lengths", "jdot_dtheta"):
                    continue  # the plant's own hot path: only the plant calls it
                query()
        build_reference(robot, task.trajectory, np.array([0.1 * k]))
        ctrl.tick(min(k, 39), 1e-3 * k, q0, dq0)
        if k % 10 == 0:
            check_reference(robot, build_reference(robot, task.trajectory, np.array([0.2])))
        a, b = quiet.observe(), busy.observe()
        for x, y in zip(a, b, strict=True):
            if x is None:
                assert y is None
            else:
                np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(quiet.x, busy.x)
