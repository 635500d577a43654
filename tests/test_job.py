"""The job entry point: ``run_job`` gives what ``mbcdr run`` writes, on the leg and on
a non-leg model, in memory and to a folder; a bad request raises before any file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import FIXTURES, ROOT

from mbcdr_pin import CableRobot, JobResult, Outputs, run_job
from mbcdr_pin.cli import main
from mbcdr_pin.exceptions import ConfigError, RefusedError

PLANAR = (ROOT / "tests/models/planar_2r.urdf", ROOT / "tests/models/planar_2r.yaml")
#: Fields measured on the wall clock (they differ from one run to the next).
TIMING = {"controller_tick_us_median", "realtime_factor", "supervisor_us_median",
          "loop_us_per_plant_step", "loop_us_per_plant_step_median",
          "split_controller_us_median", "split_supervisor_us_median", "split_plant_us_median",
          "split_sensors_us_median", "split_recorder_us_median"}
QUIET = Outputs(figures=False, playback=False)


def _numbers(summary: dict) -> dict:
    """A summary without its timing fields and without the command line it ran from."""
    out = {k: v for k, v in summary.items() if k not in TIMING}
    out["provenance"] = {k: v for k, v in summary["provenance"].items() if k != "command"}
    return out


def _cli(*args: str) -> int:
    return main(["run", "--quiet", "--no-figures", "--no-playback", *args])


@pytest.mark.slow
def test_leg_in_memory_equals_the_command_line(leg, tmp_path):
    job = run_job(leg, {"duration": 0.2}, out=None, outputs=QUIET)
    assert isinstance(job, JobResult)
    assert job.out is None and job.files == [] and job.exit_status == 0
    assert job.failures == []
    assert [r.label for r in job.runs] == ["smc-reentry"]
    assert job.result is job.runs[0].result and job.result.path is None   # in memory
    assert job.result.n_samples == 201                                    # 0.2 s at 1 ms
    assert not tmp_path.joinpath("cli").exists()
    assert _cli("--duration", "0.2", "--out", str(tmp_path / "cli")) == 0
    written = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert _numbers(job.summaries["smc-reentry"]) == _numbers(written)


@pytest.mark.slow
def test_non_leg_to_a_folder_equals_the_command_line(tmp_path):
    robot = CableRobot.from_files(*PLANAR)
    opts = {"scenario": "mass-mismatch", "duration": 0.1}
    job = run_job(robot, opts, out=tmp_path / "job", outputs=QUIET)
    labels = ["smc-reentry mass+20%", "smc-reentry mass-20%"]
    assert list(job.summaries) == labels and [r.label for r in job.runs] == labels
    assert job.out == tmp_path / "job"
    manifest = json.loads((job.out / "manifest.json").read_text())
    assert sorted(f["path"] for f in manifest["files"]) == sorted(
        str(p.relative_to(job.out)) for p in job.files)
    code = _cli("--urdf", str(PLANAR[0]), "--cables", str(PLANAR[1]), "--scenario",
                "mass-mismatch", "--duration", "0.1", "--out", str(tmp_path / "cli"))
    assert code == job.exit_status
    for label, folder in zip(labels, ("mass+20%", "mass-20%"), strict=True):
        by_job = json.loads((job.out / folder / "summary.json").read_text())
        by_cli = json.loads((tmp_path / "cli" / folder / "summary.json").read_text())
        assert _numbers(by_job) == _numbers(by_cli) == _numbers(job.summaries[label])
        assert job.summaries[label]["provenance"]["run"] == folder
    flat = json.loads((job.out / "summary_all.json").read_text())
    assert flat[f"{labels[1]}.tension_max_n"] == job.summaries[labels[1]]["tension_max_n"]


@pytest.mark.slow
def test_non_leg_in_memory_equals_the_folder_run(tmp_path):
    robot = CableRobot.from_files(*PLANAR)
    opts = {"duration": 0.15, "compare": True}
    memory = run_job(robot, opts, out=None, outputs=QUIET)
    folder = run_job(robot, opts, out=tmp_path / "o", outputs=QUIET)
    assert list(memory.summaries) == ["smc-reentry", "smc"]        # the baseline too
    assert (tmp_path / "o" / "smc" / "summary.json").is_file()
    for label in memory.summaries:
        assert _numbers(memory.summaries[label]) == _numbers(folder.summaries[label])
    assert folder.result.path == tmp_path / "o" / "result.h5"       # streamed


@pytest.mark.slow
@pytest.mark.parametrize("options, error", [
    ({"controller": "nope", "duration": 0.1}, ConfigError),
    ({"duration": -1.0}, ConfigError),
    ({"scenario": "cable-break", "duration": 0.1, "fault": {"time": 0.5}}, ConfigError),
])
def test_a_bad_request_raises_before_any_file_is_written(tmp_path, options, error):
    robot = CableRobot.from_files(*PLANAR)
    out = tmp_path / "earlier"
    first = run_job(robot, {"duration": 0.05}, out=out, outputs=QUIET)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    assert set(before) >= set(first.files)
    with pytest.raises(error):
        run_job(robot, options, out=out, outputs=QUIET)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before  # untouched
    with pytest.raises(error):
        run_job(robot, options, out=tmp_path / "new", outputs=QUIET)
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
def test_a_refused_preflight_raises_before_any_file_is_written(tmp_path):
    """A layout that is not tensionable along the gait: refused (exit 2), unless forced."""
    robot = CableRobot.from_files(None, FIXTURES / "infeasible_cables.yaml")
    with pytest.raises(RefusedError, match="not tensionable"):
        run_job(robot, {"duration": 0.05}, out=tmp_path / "o", outputs=QUIET)
    assert not (tmp_path / "o").exists()


def test_options_must_be_a_mapping():
    with pytest.raises(ConfigError, match="mapping"):
        run_job(CableRobot.from_files(*PLANAR), ["duration", 1.0], out=None)  # type: ignore[arg-type]


@pytest.mark.slow
def test_a_failed_check_is_exit_status_one(tmp_path):
    """The cable break on the planar arm: detected, but not at rest within the run."""
    robot = CableRobot.from_files(*PLANAR)
    job = run_job(robot, {"scenario": "cable-break", "duration": 0.05,
                          "fault": {"time": 0.02}}, out=None, outputs=QUIET)
    assert job.exit_status == 1
    (line,) = job.failures
    assert line.startswith("smc-reentry: the limb is not at rest by the end of the run: "
                           "joint ")            # the fastest joint, its speed, the time
    assert line.endswith("rad/s at t = 0.050 s")
    assert Path(str(job.result.meta.get("urdf") if isinstance(job.result.meta, dict)
                    else job.result.meta.urdf)).name == "planar_2r.urdf"
