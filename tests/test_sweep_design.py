"""``mbcdr sweep --design`` on 3 patients: each one that fails with the shared layout
gets a layout of their own (saved), or a row saying why not."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.studies.patient_sweep import COLUMNS


@pytest.mark.slow
def test_sweep_design_on_three_patients(tmp_path):
    out = tmp_path / "sweep"
    res = subprocess.run(
        [sys.executable, "-m", "mbcdr_pin.cli", "sweep", "--heights", "1.50,1.80,1.95",
         "--masses", "110", "--sexes", "male", "--duration", "0.2", "--jobs", "1",
         "--design", "--design-time", "3", "--out", str(out)],
        capture_output=True, text=True, timeout=600)
    assert res.returncode in (0, 1), res.stdout + res.stderr
    with (out / "sweep.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == COLUMNS
        rows = list(reader)
    assert len(rows) == 3
    served = 0
    designed = 0
    for r in rows:
        if r["passed"] == "True":
            assert r["design_note"].startswith("not needed")
            assert r["designed_layout"] == ""
            served += 1
            continue
        designed += 1
        assert float(r["design_seconds"]) > 0.0
        path = Path(r["designed_layout"])
        assert path.parent == (out / "designs").resolve() and path.is_file()
        assert path.with_suffix(".urdf").is_file()
        # the saved layout is a valid cable file for its patient; its margin is the
        # row's (checked here afresh)
        robot = CableRobot.from_files(None, path)
        task = task_trajectory(robot)
        report = check_reference(robot, build_reference(
            robot, task.trajectory, np.arange(250) * task.span / 250))
        assert float(r["designed_margin_n"]) == pytest.approx(report.margin.min(), abs=1e-3)
        if r["designed_passed"] == "True":
            assert report.ok and r["design_note"] == ""
            served += 1
        else:
            assert r["design_note"]  # why not
    assert designed >= 1  # the 1.95 m man fails with the shared layout (the toe cable)
    assert (res.returncode == 0) == (served == 3)
    assert f"{served} of 3 patients served" in res.stdout
