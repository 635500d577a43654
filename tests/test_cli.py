"""The command line: outputs, exit statuses, one-line errors (README, "Exit status")."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
from conftest import FIXTURES

from mbcdr_pin.cli import main


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.slow
def test_run_writes_every_output(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_cli(capsys, "run", "--duration", "0.3", "--quiet", "--csv",
                                "--out", str(out))
    assert code == 0, err
    for name in ("result.h5", "result.csv", "summary.json", "playback.html"):
        assert (out / name).is_file(), name
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "fig4_tensions.png" in figures and "joint_errors.png" in figures
    summary = json.loads((out / "summary.json").read_text())
    assert summary["slack_events"] == 0
    assert summary["checks_failed"] == []
    assert all(isinstance(v, (int, float, str, list)) or v is None
               for k, v in summary.items() if k != "provenance")  # flat numbers ...
    assert summary["provenance"]["command"][:2] == ["mbcdr", "run"]  # ... and what was run
    assert "real-time factor" in stdout
    header = (out / "result.csv").read_text().splitlines()[0]
    assert "theta_hip[rad]" in header and "T_heel[N]" in header
    manifest = json.loads((out / "manifest.json").read_text())
    listed = {f["path"] for f in manifest["files"]}
    on_disk = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
    assert listed == on_disk - {"manifest.json"}


@pytest.mark.slow
def test_run_every_n_exports_every_nth_tick(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = run_cli(capsys, "run", "--duration", "0.2", "--quiet", "--every", "10",
                           "--no-playback", "--no-figures", "--out", str(out))
    assert code == 0, err
    header, *rows = (out / "result.csv").read_text().splitlines()
    t = [float(r.split(",")[header.split(",").index("t[s]")]) for r in rows]
    assert t == pytest.approx([0.01 * i for i in range(21)], abs=1e-9)   # 201 ticks


@pytest.mark.slow
def test_run_compare_writes_both_controllers(tmp_path, capsys):
    out = tmp_path / "cmp"
    code, stdout, err = run_cli(capsys, "run", "--duration", "0.2", "--quiet", "--compare",
                                "--no-playback", "--out", str(out))
    assert code == 0, err
    assert (out / "smc" / "summary.json").is_file()     # the default's baseline: the paper's
    assert (out / "figures" / "controller_comparison.png").is_file()
    head = next(line for line in stdout.splitlines() if line.strip().startswith("smc"))
    assert head.split() == ["smc-reentry", "smc"]


@pytest.mark.parametrize("args,key", [
    (["run", "--scenario", "nope"], "--scenario"),
    (["run", "--duration", "-1"], "--duration"),
    (["run", "--lambda", "1,2"], "--lambda"),
    (["run", "--every", "0"], "--every"),
    (["run", "--K", "-5"], "--K"),
    (["run", "--urdf", "missing.urdf"], "missing.urdf"),
    (["run", "--trajectory", str(FIXTURES / "traj_joint_nan.csv")], "row"),
    (["check", "--cables", "missing.yaml"], "missing.yaml"),
    (["patient", "--height", "0.5", "--mass", "55", "--sex", "female", "-o", "x.urdf"],
     "--height"),
    (["patient", "--height", "1.6", "--mass", "300", "--sex", "female", "-o", "x.urdf"],
     "--mass"),
    (["patient", "--height", "1.6", "--mass", "55", "--sex", "other", "-o", "x.urdf"],
     "--sex"),
    (["view", "missing.npz"], "missing.npz"),
    (["sweep", "--heights", "0.5"], "--heights"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, monkeypatch, capsys, args, key):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *args, *(["--quiet"] if args[0] == "run" else []))
    assert code == 2
    assert key in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_input_prints_no_traceback_from_the_entry_point(tmp_path):
    res = subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", "run", "--duration", "-1"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr and res.stderr.count("\n") == 1


@pytest.mark.slow
def test_patient_then_run_on_it(tmp_path, capsys):
    urdf = tmp_path / "p.urdf"
    code, stdout, err = run_cli(capsys, "patient", "--height", "1.60", "--mass", "55",
                                "--sex", "female", "-o", str(urdf))
    assert code == 0, err
    assert urdf.is_file() and "female" in stdout
    code, _, err = run_cli(capsys, "run", "--urdf", str(urdf), "--duration", "0.2",
                           "--quiet", "--no-figures", "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert (tmp_path / "out" / "playback.html").is_file()


@pytest.mark.slow
def test_sweep_of_three_patients(tmp_path, capsys):
    code, stdout, err = run_cli(capsys, "sweep", "--heights", "1.6,1.75,1.9", "--masses",
                                "70", "--sexes", "male", "--duration", "0.3", "--jobs", "1",
                                "--quiet", "--out", str(tmp_path))
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    # exit 1 exactly when some patient fails a check, with one line naming the first
    failing = [r for r in rows if r["passed"] != "True"]
    assert code == (1 if failing else 0), err
    if failing:
        assert err.count("\n") == 1 and "patients fail a check" in err
    assert len(rows) == 3
    assert {r["height_m"] for r in rows} == {"1.6", "1.75", "1.9"}
    for r in rows:
        assert r["feasible"] in ("True", "False")
        assert r["worst_margin_n"] != ""
        if r["feasible"] == "False":
            assert r["error"]  # an infeasible patient is a row that says why
    assert "3 patients" in stdout
