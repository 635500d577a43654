"""The patient sweep's backends side by side: ``--jobs 1``, ``--jobs 2``, Dask local.

Runs ``mbcdr sweep --population 8 --seed 0`` (8 patients from the published population,
the default duration: one task period each) in fresh processes, in alternation, with:

* ``jobs1``: ``--jobs 1`` (this process, one patient after the other);
* ``jobs2``: ``--jobs 2`` (the default process pool, two workers);
* ``dask_local2``: ``--scheduler local --jobs 2`` (a 2-worker Dask LocalCluster; skipped
  without the dask extra).

Prints one JSON object: per backend the median wall time [s] and the CPU time of the
processes it started [s]; the speed-ups of ``jobs2`` and ``dask_local2`` over ``jobs1``
(target: >= 1.6 on a quiet machine); the CSVs' agreement (the rows must be the same
whichever backend ran them); and the machine's load: the 1-minute load average before
and after, and the CPU time other processes took during the runs (from /proc/stat), so
that a speed-up below target can be told apart from a busy machine. Two cores can give
at most 2x; what cannot run in parallel caps it below that: the process's start and its
imports of the stack (made once, before the pool forks its workers). ``amdahl`` gives
those from CPU times, which a loaded machine disturbs far less than wall times: the
serial part (a fresh process importing what a patient needs), the CPU per patient, and
the speed-up that two free cores would give, ``serial + ceil(P / 2) * per_patient``
against ``serial + P * per_patient``.

    python benchmarks/bench_sweep.py [ROUNDS] [PATIENTS]
"""

from __future__ import annotations

import importlib.util
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

BACKENDS = {"jobs1": ["--jobs", "1"], "jobs2": ["--jobs", "2"],
            "dask_local2": ["--scheduler", "local", "--jobs", "2"]}


from _timing import dumps, take_markdown_option  # noqa: E402  (benchmarks/ is on sys.path)


def _cpu_jiffies() -> tuple[float, float] | None:
    """(busy, total) CPU seconds of the whole machine so far, or None off Linux."""
    try:
        fields = [float(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return None
    hz = os.sysconf("SC_CLK_TCK")
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
    return (sum(fields) - idle) / hz, sum(fields) / hz


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _once(name: str, args: list[str], out: Path, patients: int) -> tuple[float, float, float]:
    cmd = [sys.executable, "-m", "mbcdr_pin.cli", "sweep", "--population", str(patients),
           "--seed", "0", "--quiet", "--out", str(out), *args]
    cpu0, machine0 = _children_cpu(), _cpu_jiffies()
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu, machine1 = _children_cpu() - cpu0, _cpu_jiffies()
    if res.returncode not in (0, 1):
        raise SystemExit(f"bench_sweep: {name} exited {res.returncode}: {res.stderr.strip()}")
    others = 0.0
    if machine0 is not None and machine1 is not None:
        others = max(0.0, (machine1[0] - machine0[0]) - cpu)   # busy CPU not ours
    return wall, cpu, others


def _serial_cpu() -> float:
    """CPU [s] of a fresh process that starts the command line and imports what a
    patient needs (what ``sweep`` does before it forks its pool)."""
    code = ("from mbcdr_pin.cli import build_parser; build_parser(); "
            "from mbcdr_pin.studies.patient_sweep import _preload; _preload()")
    cpu0 = _children_cpu()
    subprocess.run([sys.executable, "-c", code], check=True)
    return _children_cpu() - cpu0


def main(argv: list[str]) -> None:
    rounds = int(argv[0]) if argv else 2
    patients = int(argv[1]) if len(argv) > 1 else 8
    backends = dict(BACKENDS)
    if importlib.util.find_spec("distributed") is None:
        backends.pop("dask_local2")
    load0 = os.getloadavg()
    walls: dict[str, list[float]] = {b: [] for b in backends}
    cpus: dict[str, list[float]] = {b: [] for b in backends}
    others: dict[str, list[float]] = {b: [] for b in backends}
    csvs: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="mbcdr-bench-sweep-") as tmp:
        for r in range(rounds):
            for name, args in backends.items():
                out = Path(tmp) / f"{name}-{r}"
                wall, cpu, other = _once(name, args, out, patients)
                walls[name].append(wall)
                cpus[name].append(cpu)
                others[name].append(other)
                csvs[name] = (out / "sweep.csv").read_text()
    base = median(walls["jobs1"])
    result: dict[str, object] = {
        "patients": patients, "rounds": rounds, "cpus": os.cpu_count(),
        "command": f"mbcdr sweep --population {patients} --seed 0 (default duration)",
        "load_average_1min_before": round(load0[0], 2)}
    for name in backends:
        wall = median(walls[name])
        result[name] = {"wall_s": round(wall, 2), "cpu_s": round(median(cpus[name]), 2),
                        "other_processes_cpu_s": round(median(others[name]), 2),
                        "speedup_over_jobs1": round(base / wall, 2)}
    serial = min(_serial_cpu() for _ in range(3))
    per_patient = max(0.0, (min(cpus["jobs1"]) - serial) / patients)
    ideal = (serial + patients * per_patient) / (serial + -(-patients // 2) * per_patient)
    result["amdahl"] = {"serial_cpu_s": round(serial, 2),
                        "cpu_per_patient_s": round(per_patient, 3),
                        "speedup_two_free_cores": round(ideal, 2)}
    result["rows_identical"] = len(set(csvs.values())) == 1
    result["target_speedup_jobs2"] = 1.6
    result["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    print(dumps(result, indent=1))


if __name__ == "__main__":
    take_markdown_option()
    main(sys.argv[1:])
