"""The record of a run (RunMeta): typed, versioned in the result file, read back from a
file of the first layout; reading and summarising a result imports no controller."""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import pytest
from conftest import FIXTURES, ROOT

from mbcdr_pin.exceptions import ResultError
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.sim import result_file
from mbcdr_pin.sim.result import Result
from mbcdr_pin.sim.run_meta import VERSION, RunMeta

#: A cable break on the planar two-link arm, 0.05 s, written by the release before the
#: record (layout version 1, an untyped metadata dict).
V1 = FIXTURES / "result_v1.h5"


def test_the_fixture_is_a_version_one_file():
    with h5py.File(V1, "r") as f:
        assert int(f.attrs["version"]) == 1
        assert "meta_version" not in json.loads(f.attrs["meta"])


def test_a_version_one_file_loads_as_the_typed_record():
    res = Result.load(V1)
    meta = res.meta
    assert isinstance(meta, RunMeta)
    assert meta.joint_names == ("shoulder", "elbow")
    assert meta.cable_names == ("c1_link1_right", "c2_link2_right", "c3_link1_left",
                                "c4_link2_left")
    assert meta.anchors is not None and len(meta.anchors) == 4
    assert meta.scenario == "cable-break" and meta.controller_name == "smc-reentry"
    assert meta.dt_control == 1e-3 and meta.duration == pytest.approx(0.05)
    (fault,) = meta.injected_faults
    assert fault["kind"] == "cable-break" and fault["injected_s"] == pytest.approx(0.02)
    assert meta.safety is not None and meta.safety["final_state"] == "controlled_descent"
    assert res.n_samples == 51                           # 0.05 s at 1 ms, both ends
    assert meta.extra == {}                               # every key of version 1 is known


def test_its_summary_is_the_one_written_with_it():
    written = json.loads((FIXTURES / "result_v1.summary.json").read_text())
    again = summarize(Result.load(V1))
    old = {k: v for k, v in written.items() if k not in ("checks_failed", "provenance")}
    # the summary's keys since: the judged final state beside the supervisor's, its
    # diagnosis and the episodes after the fault (a record of version 1 has no diagnosis)
    assert set(again) - set(old) == {"supervisor_state", "state_agrees", "diagnosis",
                                     "at_rest_s", "rom_excursion", "over_t_max_after_fault",
                                     "moving_at_end", "max_error_q_cable",
                                     "first_over_t_max_s", "tension_max_cable"}
    assert again["supervisor_state"] == old["final_state"] == "controlled_descent"
    assert again["diagnosis"] is None
    assert {k: again[k] for k in old if k != "final_state"} == \
        {k: v for k, v in old.items() if k != "final_state"}


def test_the_record_round_trips_through_a_file_of_this_version(tmp_path):
    res = Result.load(V1)
    path = res.save(tmp_path / "again.h5")
    with h5py.File(path, "r") as f:
        assert int(f.attrs["version"]) == result_file.VERSION == 2
        assert json.loads(f.attrs["meta"])["meta_version"] == VERSION
    back = Result.load(path)
    assert back.meta == res.meta
    assert summarize(back) == summarize(res)


def test_a_newer_record_is_refused(tmp_path):
    path = Result.load(V1).save(tmp_path / "new.h5")
    with h5py.File(path, "r+") as f:
        f.attrs["version"] = result_file.VERSION + 1
    with pytest.raises(ResultError, match="newer release"):
        Result.load(path)
    with pytest.raises(ValueError, match="newer"):
        RunMeta.from_dict({"meta_version": VERSION + 1})


def test_unknown_keys_are_kept_and_the_record_is_frozen():
    meta = RunMeta.from_dict({"cable_names": ["a", "b"], "lab": "gait lab 2"})
    assert meta.cable_names == ("a", "b") and meta.extra == {"lab": "gait lab 2"}
    assert meta.to_dict()["lab"] == "gait lab 2" and meta["cable_names"] == ["a", "b"]
    with pytest.raises(AttributeError):
        meta.scenario = "x"  # type: ignore[misc]
    assert meta.with_values(run="r1").run == "r1" and meta.run is None


@pytest.mark.slow
def test_summarising_and_drawing_a_saved_result_import_no_controller_safety_or_pinocchio():
    """Only the data-only modules of the layers below (the supervisor's state names are
    ``safety/states.py``)."""
    code = (
        "import sys\n"
        "from mbcdr_pin.sim.result import Result\n"
        "from mbcdr_pin.report.metrics import summarize, failed_checks\n"
        "from mbcdr_pin.viz.fault_marks import fault_marks\n"
        "from mbcdr_pin.viz.plots import fig_tensions\n"
        f"r = Result.load({str(V1)!r})\n"
        "s = summarize(r)\n"
        "failed_checks(s)\n"
        "assert fault_marks(r).states[-1][1] == 'controlled_descent'\n"
        "fig_tensions(r)\n"
        "bad = sorted(m for m in sys.modules if m.startswith(('mbcdr_pin.control',"
        " 'mbcdr_pin.safety.supervisor', 'mbcdr_pin.safety.settings',"
        " 'mbcdr_pin.safety.reactions', 'mbcdr_pin.estimation', 'mbcdr_pin.sim.loop',"
        " 'mbcdr_pin.sim.scenarios', 'mbcdr_pin.sim.plant', 'mbcdr_pin.model.robot',"
        " 'pinocchio')))\n"
        "print(repr(bad), s['supervisor_state'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    assert out == "[] controlled_descent"
