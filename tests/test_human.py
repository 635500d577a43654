"""Any human URDF reduced to its leg: example-robot-data's full-body human."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROOT

from mbcdr_pin import CableRobot, ConfigError

HUMAN_CABLES = ROOT / "urdf" / "human_left_leg.yaml"


@pytest.fixture(scope="module")
def human() -> CableRobot:
    return CableRobot.from_files(None, HUMAN_CABLES)


def test_reduced_mass_matrix_is_the_full_sub_block(human, rng):
    full = human.full_model
    fdata = full.createData()
    idx = [full.joints[full.getJointId(nm)].idx_v for nm in human.joint_names]
    for _ in range(10):
        theta = human.lower + (human.upper - human.lower) * rng.random(3)
        q_full = human.q_ref_full.copy()
        for nm, th in zip(human.joint_names, theta):
            q_full[full.joints[full.getJointId(nm)].idx_q] = th
        M_full = pin.crba(full, fdata, q_full)
        M_full = np.triu(M_full) + np.triu(M_full, 1).T
        np.testing.assert_allclose(human.mass_matrix(theta), M_full[np.ix_(idx, idx)],
                                   atol=1e-9)


def test_human_gravity_is_along_minus_y(human):
    np.testing.assert_allclose(human.model.gravity.linear, [0.0, -9.81, 0.0])
    # The leg hangs along -y: flexing the hip by 0.4 rad lifts the leg's centre of mass,
    # so the gravity torque to hold it grows by about m g d sin(0.4) (m ~ 13.7 kg, d ~ 0.3 m)
    dN = human.gravity_torque(np.array([0.4, 0.0, 0.0]))[0] - human.gravity_torque(np.zeros(3))[0]
    assert 10.0 < dN < 25.0


def test_human_signs_follow_clinical_convention(human):
    zero = np.zeros(3)
    ankle0 = human.frame_position("left_ankle_Z", zero)
    assert human.frame_position("left_ankle_Z", np.array([0.3, 0, 0]))[0] > ankle0[0] + 0.1
    knee = human.frame_position("left_knee_Z", zero)
    flexed = human.frame_position("left_ankle_Z", np.array([0.0, 0.3, 0.0]))
    assert flexed[0] < knee[0] - 0.1


def test_unknown_joint_in_joints_is_one_line(tmp_path):
    text = HUMAN_CABLES.read_text().replace("left_knee_Z,", "left_knee_Q,")
    bad = tmp_path / "human.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError) as info:
        CableRobot.from_files(None, bad)
    msg = str(info.value)
    assert "joints[1]" in msg and "left_knee_Q" in msg and "\n" not in msg


@pytest.mark.slow
def test_human_layout_is_tensionable_and_closes_the_loop(human):
    from mbcdr_pin.analysis.tensionability import check_reference
    from mbcdr_pin.plan.reference import build_reference
    from mbcdr_pin.plan.task import task_trajectory
    from mbcdr_pin.report.metrics import summarize
    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import run_scenario

    task = task_trajectory(human)  # the cable file's task: the gait (roles set)
    assert task.kind == "gait"
    traj = task.trajectory
    report = check_reference(human, build_reference(human, traj,
                                                    np.arange(0.0, traj.period, 0.02)))
    assert report.ok, report.table()
    assert report.margin.min() >= 5.0
    (run,) = run_scenario(human, merge_options(human, "nominal", {"duration": 0.5}), task=task)
    summary = summarize(run.result)
    assert summary["slack_events"] == 0
    assert summary["rms_error_theta_rad"] < 1e-3
