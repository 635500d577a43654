"""``mbcdr check`` and ``mbcdr run`` on recorded gait files (README, "Your own gait data").

The real file (OpenSim's "normal gait", ``../shared/data/gait/normal.mot``) is used when it
exists; every other test writes its own files.
"""

from __future__ import annotations

import hashlib
import json
import re

import numpy as np
import pytest
from conftest import ROOT
from motion_fixtures import NORMAL_MOT, opensim_gait, write_mot
from problems import MODELS

from mbcdr_pin import CableRobot
from mbcdr_pin.cli import main
from mbcdr_pin.config.sections import MotionOptions
from mbcdr_pin.plan.task import task_trajectory

needs_normal = pytest.mark.skipif(not NORMAL_MOT.is_file(),
                                  reason=f"{NORMAL_MOT} is not there")
LEG_CABLES = ("thigh_back", "shank_front", "toe", "heel")


def run_cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A generated OpenSim file: the normative gait, 1.2 s, 50 Hz, both legs."""
    t, cols = opensim_gait(period=1.2, rate=50.0)
    return write_mot(tmp_path_factory.mktemp("gait") / "walk.mot", t, cols)


@needs_normal
def test_check_on_normal_mot_needs_no_option(capsys):
    code, out, err = run_cli(capsys, "check", "--trajectory", NORMAL_MOT)
    assert code == 0, err
    assert "gait2392" in out and "-knee_angle_r" in out
    assert re.search(r"closure: .* ankle 1\.\d+ deg; blended", out)
    assert "result             FEASIBLE" in out
    m = re.search(r"margin per cycle   1: (-?[\d.]+) N \(t = ([\d.]+) s\)", out)
    assert m and float(m.group(1)) > 0.0
    assert "worst posture" in out and "hip " in out and " deg" in out
    assert any(c in out.split("limiting cables")[1].splitlines()[0] for c in LEG_CABLES)
    assert "tensionable at --speed 1" in out


@pytest.mark.slow
@needs_normal
def test_run_on_normal_mot_tracks_without_slack(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_cli(capsys, "run", "--trajectory", NORMAL_MOT, "--no-playback",
                                "--csv", "--quiet", "--out", out)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["slack_events"] == 0 and s["infeasible_ticks"] == 0 and not s["diverged"]
    assert s["rms_error_theta_rad"] < 1e-3
    p = s["provenance"]
    assert p["trajectory"]["sha256"] == hashlib.sha256(NORMAL_MOT.read_bytes()).hexdigest()
    assert p["preparation"]["filter"]["cutoff_hz"] == 6.0
    assert p["preparation"]["closure"]["blended"] is True
    assert p["command"][:3] == ["mbcdr", "run", "--trajectory"]
    assert p["version"] and p["scenario"] == "nominal" and p["urdf"].endswith(".urdf")
    assert p["cables"].endswith("cables.yaml") and len(p["gains"]["lambda"]) == 4
    assert (out / "figures" / "gait_cycle.png").stat().st_size > 20_000
    header = (out / "result.csv").read_text().splitlines()[0]
    assert "theta_knee[rad]" in header and "T_heel[N]" in header


@pytest.mark.slow
def test_check_reports_the_largest_feasible_speed(walk, capsys):
    code, out, err = run_cli(capsys, "check", "--trajectory", walk, "--speed", "3")
    assert code == 1
    m = re.search(r"the largest feasible --speed is ([\d.]+)", out)
    assert m, out
    best = float(m.group(1))
    assert 0.1 < best < 3.0
    safe = float(re.search(r"--speed ([\d.]+) keeps a margin", out).group(1))
    assert safe < best
    line = err.strip()
    assert "\n" not in line and "--speed" in line
    assert any(f"cable {c}" in line for c in LEG_CABLES), line
    code, out, err = run_cli(capsys, "check", "--trajectory", walk, "--speed", str(best))
    assert code == 0, err
    code, out, err = run_cli(capsys, "check", "--trajectory", walk, "--speed", str(safe))
    assert code == 0, err
    margin = float(re.search(r"worst margin\s+(-?[\d.]+) N", out).group(1))
    assert margin >= 0.05 * (300.0 - 10.0) - 0.01  # SAFE_FRACTION of the tension range


def test_generated_file_checks_without_options(walk, capsys):
    code, out, err = run_cli(capsys, "check", "--trajectory", walk)
    assert code == 0, err
    assert "gait2392" in out and "columns not used: pelvis_tilt" in out


@pytest.mark.slow
def test_repeat_sets_the_cycles_a_run_plays(walk, tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", "--trajectory", walk, "--repeat", "2",
                             "--speed", "0.8", "--no-playback", "--no-figures", "--quiet",
                             "--out", tmp_path / "o")
    assert code == 0, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["provenance"]["timing"]["duration"] == pytest.approx(2 * 1.2 / 0.8)
    assert s["provenance"]["trajectory"]["repeat"] == 2
    assert s["provenance"]["trajectory"]["speed"] == 0.8
    assert s["slack_events"] == 0


def test_cable_file_keys_and_the_command_line_override(walk, tmp_path):
    text = (ROOT / "cables.yaml").read_text()
    text = text.replace("robot: urdf/lower_limb.urdf", f"robot: {ROOT / 'urdf/lower_limb.urdf'}")
    text = text.replace("task: {type: gait, period: 2.5}",
                        f"task: {{type: trajectory, file: {walk}, speed: 0.5, filter_hz: 4,"
                        " map: gait2392, side: right, out_of_range: clip}")
    cables = tmp_path / "cables.yaml"
    cables.write_text(text)
    robot = CableRobot.from_files(None, cables)
    task = task_trajectory(robot)
    assert task.speed == 0.5 and task.span == pytest.approx(2.4)
    assert task.preparation["filter"]["cutoff_hz"] == 4.0
    assert task.preparation["out_of_range"]["mode"] == "clip"
    over = task_trajectory(robot, motion=MotionOptions(speed=0.8, filter_hz=False))
    assert over.speed == 0.8 and over.preparation["filter"] is None
    assert over.preparation["map_name"] == "gait2392 (right)"  # the file's keys stay


@pytest.mark.parametrize(("args", "words"), [
    (["check", "--map", "hip=x"], ("--map", "trajectory file")),
    (["check", "--cycle", "2,1"], ("--cycle",)),
    (["check", "--trajectory", "WALK", "--side", "left", "--map", "hip=hip_flexion_l"],
     ("--side", "built-in")),
    (["check", "--trajectory", "WALK", "--cycle", "0.2,0.5"], ("not a cycle",)),
    (["check", "--trajectory", "WALK", "--map", "gait9999"], ("unknown map",)),
    (["check", "--trajectory", "WALK", "--filter-hz", "40"], ("Nyquist",)),
    (["check", "--trajectory", "WALK", "--filter-hz", "5", "--no-filter"], ("--no-filter",)),
])
def test_bad_preparation_requests_exit_2_with_one_line(walk, capsys, args, words):
    code, out, err = run_cli(capsys, *[walk if a == "WALK" else a for a in args])
    assert code == 2, (out, err)
    line = err.strip()
    assert "\n" not in line
    for w in words:
        assert w in line, line


@pytest.mark.slow
def test_a_recorded_file_on_a_non_leg_model(tmp_path, capsys):
    """The pendulum of tests/models: its own column names, a sign and degrees."""
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    angle = -np.degrees(0.2 + 0.3 * np.sin(2 * np.pi * t))  # recorded with the other sign
    path = write_mot(tmp_path / "pendulum.mot", t, {"angle": angle, "spare": 0 * t})
    cables = MODELS / "pendulum_3c.yaml"
    code, out, err = run_cli(capsys, "check", "--cables", cables, "--trajectory", path)
    assert code == 2 and "missing swing" in err and "--map" in err
    code, out, err = run_cli(capsys, "check", "--cables", cables, "--trajectory", path,
                             "--map", "swing=-angle")
    assert code == 0, err
    assert re.search(r"period (0\.99\d|1\.00\d) s by autocorrelation", out)
    assert "FEASIBLE" in out
    code, out, err = run_cli(capsys, "run", "--cables", cables, "--trajectory", path, "--map",
                             "swing=-angle", "--repeat", "2", "--no-playback", "--quiet",
                             "--out", tmp_path / "o")
    assert code == 0, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["slack_events"] == 0 and s["rms_error_theta_rad"] < 1e-3
    assert s["provenance"]["preparation"]["map"] == {"swing": "-angle"}
    assert not (tmp_path / "o" / "figures" / "gait_cycle.png").exists()  # not a leg


@pytest.mark.slow
def test_a_nearly_closed_joint_csv_is_closed_with_a_line(leg, tmp_path, capsys):
    """The issue's case: the default gait as a joint CSV, its last knee value moved by
    1e-4 rad, was taken as an open motion (forced to rest at both ends) and failed."""
    from mbcdr_pin.plan.gait import gait_trajectory
    from mbcdr_pin.plan.trajectory_io import save_joint_csv

    path = save_joint_csv(tmp_path / "gait.csv", gait_trajectory(leg))
    code, out, err = run_cli(capsys, "check", "--trajectory", path)
    assert code == 0 and "note: closure" not in out  # closed exactly: nothing to say
    exact = float(re.search(r"worst margin\s+(-?[\d.]+) N", out).group(1))
    lines = path.read_text().splitlines()
    last = lines[-1].split(",")
    last[2] = repr(float(last[2]) + 1e-4)
    path.write_text("\n".join([*lines[:-1], ",".join(last)]) + "\n")
    code, out, err = run_cli(capsys, "check", "--trajectory", path)
    assert code == 0, err
    assert len([ln for ln in out.splitlines() if ln.startswith("note: closure")]) == 1
    moved = float(re.search(r"worst margin\s+(-?[\d.]+) N", out).group(1))
    assert moved == pytest.approx(exact, abs=0.5)
