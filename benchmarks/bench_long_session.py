"""Memory and wall time of long sessions: ``mbcdr run --duration D`` for D = 60, 600, 1800 s.

Each duration runs ``mbcdr run --duration D --no-figures --no-playback --quiet`` (the
nominal scenario, the shipped leg) in a fresh subprocess, in a temporary ``--out`` folder
removed afterwards. Prints one JSON object:

* ``runs``: per duration, ``duration_s``, ``exit_status``, ``wall_s`` (the whole command),
  ``loop_s`` (the closed loop alone, from the summary's real-time factor),
  ``peak_rss_mb`` (the child's peak resident memory, ``ru_maxrss`` from ``os.wait4``),
  ``result_h5_mb`` (the result file) and the ratios ``wall_per_sim_s`` and
  ``loop_per_sim_s`` [s of wall per s simulated]: wall time linear in the duration keeps
  them flat;
* ``rss_mb_per_sim_s``: the growth of the peak between consecutive durations [MB per s
  simulated] (0 for constant memory);
* ``wall_per_sim_s_spread``: the largest over the smallest ``wall_per_sim_s`` of the runs
  (1 is perfectly linear; the shortest run carries the fixed start-up);
* ``target_peak_rss_mb`` (400 at 1800 s, issue 14), ``meets_target`` (None when 1800 s
  was not run).

Usage::

    python benchmarks/bench_long_session.py [--durations 60,600,1800]

Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"
PYTHON = str(VENV_PYTHON) if VENV_PYTHON.is_file() else sys.executable
DURATIONS = (60.0, 600.0, 1800.0)
TARGET_RSS_MB = 400.0
TARGET_DURATION = 1800.0


from _timing import dumps, take_markdown_option  # noqa: E402  (benchmarks/ is on sys.path)


def run_once(duration: float) -> dict[str, object]:
    """One ``mbcdr run`` of ``duration`` seconds in a subprocess: its time and peak RSS."""
    out = Path(tempfile.mkdtemp(prefix="bench-long-"))
    try:
        cmd = [PYTHON, "-m", "mbcdr_pin.cli", "run", "--duration", f"{duration:g}",
               "--no-figures", "--no-playback", "--quiet", "--out", str(out / "out")]
        t0 = time.perf_counter()
        child = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE)
        stderr = child.stderr.read() if child.stderr is not None else b""
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - t0
        child.returncode = os.waitstatus_to_exitcode(status)
        summary_path = out / "out" / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
        rtf = summary.get("realtime_factor")
        h5 = out / "out" / "result.h5"
        return {
            "duration_s": duration,
            "exit_status": child.returncode,
            "wall_s": round(wall, 2),
            "loop_s": round(duration / rtf, 2) if rtf else None,
            "peak_rss_mb": round(usage.ru_maxrss / 1024.0, 1),   # Linux: kB
            "result_h5_mb": round(h5.stat().st_size / 2**20, 1) if h5.is_file() else None,
            "wall_per_sim_s": round(wall / duration, 4),
            "loop_per_sim_s": round(1.0 / rtf, 4) if rtf else None,
            "stderr_tail": stderr.decode(errors="replace").strip().splitlines()[-1:],
        }
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--durations", default=",".join(f"{d:g}" for d in DURATIONS),
                   help="comma-separated simulated durations [s] (default 60,600,1800)")
    args = p.parse_args(argv)
    durations = sorted(float(v) for v in args.durations.split(",") if v.strip())
    runs = [run_once(d) for d in durations]
    growth = [round((b["peak_rss_mb"] - a["peak_rss_mb"])  # type: ignore[operator]
                    / (b["duration_s"] - a["duration_s"]), 4)  # type: ignore[operator]
              for a, b in zip(runs, runs[1:])]
    ratios = [float(r["wall_per_sim_s"]) for r in runs]  # type: ignore[arg-type]
    at_target = next((r for r in runs if r["duration_s"] == TARGET_DURATION), None)
    print(dumps({
        "runs": runs,
        "rss_mb_per_sim_s": growth,
        "wall_per_sim_s_spread": round(max(ratios) / min(ratios), 3) if ratios else None,
        "target_peak_rss_mb": TARGET_RSS_MB,
        "meets_target": None if at_target is None
        else bool(at_target["peak_rss_mb"] <= TARGET_RSS_MB),  # type: ignore[operator]
    }, indent=1))
    return 0


if __name__ == "__main__":
    take_markdown_option()
    raise SystemExit(main())
