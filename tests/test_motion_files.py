"""Recorded motions: the readers (.mot, .sto, CSV with units, C3D), maps and signs."""

from __future__ import annotations

import builtins
import math

import numpy as np
import pytest
from motion_fixtures import opensim_gait, write_c3d, write_mot, write_unit_csv
from problems import generic_robot

from mbcdr_pin import ConfigError, TrajectoryError
from mbcdr_pin.config.sections import MotionOptions
from mbcdr_pin.plan.gait import normative_gait_angles
from mbcdr_pin.plan.gait_models import builtin_map, guess_builtin_map
from mbcdr_pin.plan.motion_files import read_motion, read_opensim, read_unit_csv, split_unit
from mbcdr_pin.plan.motion_map import map_motion, parse_map_entries, parse_map_text
from mbcdr_pin.plan.task import task_trajectory

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def pendulum():
    return generic_robot("pendulum_3c")


def _swing(t: np.ndarray, period: float = 1.0) -> np.ndarray:
    return 0.2 + 0.3 * np.sin(2.0 * np.pi * t / period)  # [rad], inside +-1 rad


# --------------------------------------------------------------------------- readers
@pytest.mark.parametrize("suffix", [".mot", ".sto"])
def test_opensim_in_degrees_is_read_as_written_and_mapped_to_radians(tmp_path, pendulum,
                                                                     suffix):
    t = np.arange(51) / 50.0
    deg = np.degrees(_swing(t))
    path = write_mot(tmp_path / f"swing{suffix}", t, {"other": t * 7.0, "swing": deg})
    table = read_motion(path)
    assert table.format == "opensim" and table.names == ("other", "swing")
    assert table.units == ("deg", "deg")
    np.testing.assert_array_equal(table.t, t)
    np.testing.assert_allclose(table.values[:, 1], deg, rtol=0, atol=1e-12)
    cmap = parse_map_entries({"swing": "swing"}, pendulum.joint_names)
    theta, _ = map_motion(table, cmap, pendulum)
    np.testing.assert_allclose(theta[:, 0], deg * math.pi / 180.0, rtol=0, atol=1e-14)


def test_opensim_in_radians_is_not_converted(tmp_path, pendulum):
    t = np.arange(26) / 25.0
    path = write_mot(tmp_path / "rad.mot", t, {"swing": _swing(t)}, in_degrees=False)
    table = read_opensim(path)
    assert table.units == ("rad",)
    theta, _ = map_motion(table, parse_map_entries({"swing": "-swing"}, ["swing"]), pendulum)
    np.testing.assert_allclose(theta[:, 0], -_swing(t), rtol=0, atol=1e-15)


def test_opensim_header_errors_name_the_file(tmp_path):
    t = np.arange(5) / 10.0
    no_end = write_mot(tmp_path / "noend.mot", t, {"a": t}, endheader=False)
    with pytest.raises(TrajectoryError, match="endheader") as exc:
        read_opensim(no_end)
    assert "noend.mot" in str(exc.value)
    no_unit = write_mot(tmp_path / "nounit.mot", t, {"a": t}, in_degrees=None)
    with pytest.raises(TrajectoryError, match="inDegrees"):
        read_opensim(no_unit)
    bad = tmp_path / "bad.mot"
    bad.write_text("x\ninDegrees=yes\nendheader\ntime\ta\n0\t1\n0.1\tfoo\n")
    with pytest.raises(TrajectoryError, match="foo") as exc:
        read_opensim(bad)
    assert exc.value.row == 2


def test_csv_units_convert_by_the_joint_kind(tmp_path):
    robot = generic_robot("prismatic_revolute")
    slider, hinge = robot.joint_names
    assert robot.joint_kinds == ("prismatic", "revolute")
    t = np.linspace(0.0, 1.0, 11)
    mm = 20.0 * np.sin(2 * np.pi * t)
    deg = 10.0 * np.cos(2 * np.pi * t)
    path = write_unit_csv(tmp_path / "units.csv", t, {f"{slider}[mm]": mm,
                                                      f"{hinge}[deg]": deg, "noise[V]": t})
    with pytest.raises(TrajectoryError, match="unknown unit 'V'"):
        read_unit_csv(path)
    path = write_unit_csv(tmp_path / "units.csv", t, {f"{slider}[mm]": mm,
                                                      f"{hinge}[deg]": deg, "x": t})
    table = read_unit_csv(path)
    assert table.units == ("mm", "deg", None)
    cmap = parse_map_entries({slider: slider, hinge: hinge}, robot.joint_names)
    theta, _ = map_motion(table, cmap, robot)
    np.testing.assert_allclose(theta[:, 0], mm / 1000.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(theta[:, 1], deg * DEG, rtol=0, atol=1e-15)
    # a unit that does not fit the joint
    wrong = parse_map_entries({slider: hinge}, robot.joint_names)
    with pytest.raises(TrajectoryError, match="not a unit of a prismatic joint"):
        map_motion(table, wrong, robot)
    assert split_unit("t [s]") == ("t", "s") and split_unit("hip") == ("hip", None)


def test_csv_time_must_be_seconds(tmp_path):
    t = np.arange(4) * 0.1
    path = write_unit_csv(tmp_path / "ms.csv", t, {"swing[rad]": t}, time_header="t[ms]")
    with pytest.raises(TrajectoryError, match="seconds"):
        read_unit_csv(path)


def test_map_text_and_its_errors():
    assert parse_map_text("hip=hip_flexion_r,knee=-knee_angle_r") == {
        "hip": "hip_flexion_r", "knee": "-knee_angle_r"}
    assert parse_map_text(" gait2392 ") == "gait2392"
    for bad in ("hip=", "=x", "hip=a,hip=b", "hip=a,,knee=b", "a,b"):
        with pytest.raises(ConfigError):
            parse_map_text(bad)
    with pytest.raises(ConfigError, match="not a driven joint"):
        parse_map_entries({"elbow": "x"}, ["hip", "knee"])


def test_missing_column_lists_the_files_columns(tmp_path, pendulum):
    t = np.arange(5) / 10.0
    table = read_opensim(write_mot(tmp_path / "a.mot", t, {"alpha": t, "beta": t}))
    with pytest.raises(TrajectoryError, match="no column 'gamma'.*alpha, beta"):
        map_motion(table, parse_map_entries({"swing": "gamma"}, ["swing"]), pendulum)


# --------------------------------------------------------------------------- signs
def test_knee_flexion_is_positive_in_our_convention(tmp_path, leg):
    """OpenSim's gait2392 knee angle is negative in flexion; ours is positive."""
    t, cols = opensim_gait(period=1.2, rate=100.0)
    table = read_opensim(write_mot(tmp_path / "g.mot", t, cols))
    found = guess_builtin_map(table, "right", leg.config.roles)
    assert found is not None
    cmap, note = found
    assert cmap.describe() == {"hip": "hip_flexion_r", "knee": "-knee_angle_r",
                               "ankle": "ankle_angle_r"}
    assert "gait2392" in note
    theta, _ = map_motion(table, cmap, leg)
    knee = leg.joint_names.index("knee")
    expected = normative_gait_angles(t / 1.2)
    np.testing.assert_allclose(theta[:, knee], expected[:, 1], atol=1e-12)
    assert theta[:, knee].max() > 55 * DEG  # the swing peak: flexion, positive
    # Rajagopal's knee is positive in flexion: the same columns, another sign
    cols["knee_angle_r"] = -cols["knee_angle_r"]
    table = read_opensim(write_mot(tmp_path / "raj.mot", t, cols))
    cmap, note = guess_builtin_map(table, "right", leg.config.roles)
    assert cmap.name == "rajagopal (right)" and "Rajagopal" in note
    theta, _ = map_motion(table, cmap, leg)
    np.testing.assert_allclose(theta[:, knee], expected[:, 1], atol=1e-12)


def test_side_picks_the_left_columns(leg):
    cmap = builtin_map("gait2354", "left", leg.config.roles)
    assert cmap.describe() == {"hip": "hip_flexion_l", "knee": "-knee_angle_l",
                               "ankle": "ankle_angle_l"}
    assert builtin_map("plugingait", "left", leg.config.roles).describe()["knee"] == \
        "LKneeAngles.x"
    with pytest.raises(ConfigError, match="unknown map"):
        builtin_map("gait9999", "right", leg.config.roles)
    with pytest.raises(ConfigError, match="roles"):
        builtin_map("gait2392", "right", {})


def test_task_reads_a_mot_on_the_leg_without_options(tmp_path, leg):
    t, cols = opensim_gait(period=1.2, rate=50.0)
    path = write_mot(tmp_path / "walk.mot", t, cols)
    task = task_trajectory(leg, path)
    assert task.trajectory.periodic and task.span == pytest.approx(1.2)
    assert task.gait_roles == {"hip": "hip", "knee": "knee", "ankle": "ankle"}
    assert task.preparation["map"]["knee"] == "-knee_angle_r"
    assert task.preparation["filter"]["cutoff_hz"] == 6.0
    assert any("gait2392" in n for n in task.notes)
    theta, _, _ = task.trajectory.evaluate(np.linspace(0, 1.2, 7)[:-1])
    ref = normative_gait_angles(np.linspace(0, 1, 7)[:-1])
    # 6 Hz zero-phase filter on a 1.2 s cycle: within a degree of the data
    assert np.max(np.abs(theta - ref)) < 1.0 * DEG
    # the left side, half a cycle later, is turned to start at heel strike
    left = task_trajectory(leg, path, motion=MotionOptions(side="left"))
    assert any("heel strike" in n for n in left.notes)
    th_l, _, _ = left.trajectory.evaluate(np.linspace(0, 1.2, 7)[:-1])
    assert np.max(np.abs(th_l - ref)) < 2.0 * DEG


# --------------------------------------------------------------------------- C3D
def test_c3d_joint_angles_written_with_ezc3d_are_read(tmp_path, leg):
    pytest.importorskip("ezc3d")
    rate = 100.0
    t = np.arange(121) / rate
    ang = np.degrees(normative_gait_angles(t / 1.2))
    pts = {f"R{j}Angles": np.stack([ang[:, i], 2.0 + 0 * t, -3.0 + 0 * t], axis=1)
           for i, j in enumerate(("Hip", "Knee", "Ankle"))}
    pts["LASI"] = np.tile([100.0, 200.0, 900.0], (t.size, 1))
    path = write_c3d(tmp_path / "walk.c3d", rate, pts, angles=list(pts)[:3])
    table = read_motion(path)
    assert table.format == "c3d"
    assert "RKneeAngles.x" in table.names and "LASI.z" in table.names
    k = table.names.index("RKneeAngles.x")
    assert table.units[k] == "deg" and table.units[table.names.index("LASI.z")] == "mm"
    np.testing.assert_allclose(table.values[:, k], ang[:, 1], atol=1e-4)  # float32 file
    np.testing.assert_allclose(table.t, t, atol=1e-12)
    task = task_trajectory(leg, path, motion=MotionOptions(map="plugingait"))
    assert task.preparation["format"] == "c3d" and task.trajectory.periodic
    th, _, _ = task.trajectory.evaluate(np.array([0.3, 0.85]))
    ref = normative_gait_angles(np.array([0.3, 0.85]) / 1.2)
    assert np.max(np.abs(th - ref)) < 1.0 * DEG


def test_c3d_without_ezc3d_says_how_to_install(tmp_path, leg, monkeypatch):
    path = tmp_path / "x.c3d"
    path.write_bytes(b"\x02P" + bytes(510))
    real = builtins.__import__

    def no_ezc3d(name, *args, **kwargs):
        if name == "ezc3d":
            raise ImportError("No module named 'ezc3d'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ezc3d)
    with pytest.raises(TrajectoryError, match=r"pip install 'mbcdr-pin\[c3d\]'") as exc:
        task_trajectory(leg, path)
    assert "\n" not in str(exc.value) and "x.c3d" in str(exc.value)


def test_c3d_on_a_non_leg_model(tmp_path, pendulum):
    pytest.importorskip("ezc3d")
    t = np.arange(101) / 100.0
    deg = np.degrees(_swing(t))
    path = write_c3d(tmp_path / "pend.c3d", 100.0,
                     {"Swing": np.stack([deg, 0 * t, 0 * t], axis=1)}, angles=["Swing"])
    task = task_trajectory(pendulum, path, motion=MotionOptions(map={"swing": "Swing.x"},
                                                                filter_hz=False))
    assert task.trajectory.periodic and task.span == pytest.approx(1.0)
    th, _, _ = task.trajectory.evaluate(t[:-1])
    np.testing.assert_allclose(th[:, 0], _swing(t[:-1]), atol=1e-5)  # float32 in the file
