"""The patient sweep on every backend: this process, the process pool, a Dask cluster.

The rows must not depend on where they were computed; every backend hands each row on
as it finishes, and --resume and --population work with all of them. The Dask tests use
a 2-worker LocalCluster on this machine; CI installs Dask with the test extra, and they
skip where it is absent.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

from mbcdr_pin.cli import main
from mbcdr_pin.exceptions import RefusedError
from mbcdr_pin.studies import dask_backend
from mbcdr_pin.studies.patient_sweep import Patient, SerialExecutor, sweep

PATIENTS = [Patient(1.62, 58.0, "female"), Patient(1.78, 81.0, "male")]
DURATION = 0.2   # [s] of the convergence scenario per patient (the check runs whole)


@pytest.fixture(scope="module")
def serial_rows():
    return sweep(PATIENTS, duration=DURATION, executor=SerialExecutor())


def _bar(err: str) -> bool:
    """A finished tqdm bar of the sweep: its label and both patients counted."""
    return "sweep" in err and f"{len(PATIENTS)}/{len(PATIENTS)}" in err


@pytest.mark.slow
def test_process_pool_rows_are_the_serial_rows(serial_rows, capsys):
    seen = []
    rows = sweep(PATIENTS, duration=DURATION, jobs=2, on_row=seen.append, progress=True)
    assert rows == serial_rows
    assert sorted(map(str, seen)) == sorted(map(str, serial_rows))
    assert _bar(capsys.readouterr().err)


@pytest.mark.slow
def test_dask_local_cluster_rows_are_the_serial_rows(serial_rows, capsys):
    pytest.importorskip("distributed")
    seen = []
    with dask_backend.dask_executor("local", workers=2) as executor:
        rows = sweep(PATIENTS, duration=DURATION, executor=executor, on_row=seen.append,
                     progress=True)
    assert rows == serial_rows
    assert len(seen) == len(PATIENTS)           # each row handed on as it finished
    assert all(r["worst_margin_n"] != "" for r in rows)
    assert _bar(capsys.readouterr().err)        # the progress bar, as for the pool


def test_missing_dask_is_refused_with_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)   # import fails
    with pytest.raises(RefusedError, match=r"pip install \"mbcdr-pin\[dask\]\""):
        with dask_backend.dask_executor("local", workers=2):
            pass


@pytest.mark.slow
def test_unreachable_scheduler_is_refused(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(dask_backend, "CONNECT_TIMEOUT", 1)
    with pytest.raises(RefusedError, match="cannot reach the Dask scheduler"):
        with dask_backend.dask_executor("tcp://127.0.0.1:9"):   # nothing listens there
            pass


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_cli_population_on_a_local_cluster_and_resume(tmp_path, capsys):
    pytest.importorskip("distributed")
    args = ["sweep", "--population", "2", "--seed", "4", "--duration", str(DURATION),
            "--scheduler", "local", "--jobs", "2", "--quiet", "--out", str(tmp_path)]
    code = main(args)
    err = capsys.readouterr().err
    first = _rows(tmp_path / "sweep.csv")
    assert len(first) == 2 and code in (0, 1), err
    # the same draw in this process gives the same rows
    serial = tmp_path / "serial"
    main(["sweep", "--population", "2", "--seed", "4", "--duration", str(DURATION),
          "--jobs", "1", "--quiet", "--out", str(serial)])
    assert _rows(serial / "sweep.csv") == first
    # an interrupted sweep: one row lost; --resume on the cluster runs only that patient
    with (tmp_path / "sweep.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(first[0]))
        w.writeheader()
        w.writerow(first[1])
    capsys.readouterr()
    main([*args, "--resume"])
    out = capsys.readouterr().out
    assert "resume: 1 patients already in" in out and "1 to run" in out
    assert _rows(tmp_path / "sweep.csv") == first


@pytest.mark.parametrize("extra, key", [
    (["--seed", "3"], "--seed"),
    (["--population", "3", "--heights", "1.7"], "--population"),
    (["--scheduler", "tcp://127.0.0.1:9", "--jobs", "2"], "--jobs"),
])
def test_cli_refuses_contradictory_options(tmp_path, capsys, extra, key):
    code = main(["sweep", *extra, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and key in err and err.count("\n") == 1, err
    assert not (tmp_path / "sweep.csv").exists()     # refused before any file
