"""Start-up time of the command line: ``mbcdr --help`` against ``import numpy``.

Prints one JSON object:

* ``median_s``: the median wall time [s] of each command, run ``--repeat`` times (default
  15) in fresh subprocesses of the venv's Python, side by side in one run (round robin,
  after one untimed warm-up each, so that a noisy machine slows them all alike):

  - ``python_import_numpy``: ``python -c 'import numpy'``;
  - ``python_import_argparse``: ``python -c 'import argparse'`` (the interpreter itself);
  - ``mbcdr_help``: ``mbcdr --help`` (``python -m mbcdr_pin.cli --help``);
  - ``mbcdr_patient_help``: ``mbcdr patient --help``;
  - ``mbcdr_patient_urdf``: one real ``mbcdr patient --height 1.75 --mass 75 --sex male
    -o TMP/patient.urdf``;

* ``help_over_numpy`` and ``help_over_argparse``: the ratios of ``mbcdr_help`` to those;
  target ``help_over_numpy <= 3`` (``target_help_over_numpy``, ``meets_target``);
* ``heavy_modules_help`` and ``heavy_modules_patient``: which of Pinocchio, SciPy,
  Matplotlib, meshcat, yourdfpy and ProxSuite are in ``sys.modules`` after the command
  line's ``main`` ran ``--help`` or wrote a patient URDF (in a fresh interpreter each).
  ``--help`` should import none; ``patient`` may import yourdfpy, which writes the URDF,
  and what ``import yourdfpy`` alone loads (``heavy_allowed_patient``: SciPy, through
  trimesh); ``heavy_ok`` says whether both hold. ``numpy_help`` says whether ``--help``
  imports NumPy.
* ``slowest_imports_help``: the top-level imports of ``mbcdr --help`` with the largest
  cumulative time, from ``python -X importtime`` [ms].

Usage::

    python benchmarks/bench_startup.py [--repeat 15]

Machines are shared and noisy: compare ratios from one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"
PYTHON = str(VENV_PYTHON) if VENV_PYTHON.is_file() else sys.executable

HEAVY = ("pinocchio", "scipy", "matplotlib", "meshcat", "yourdfpy", "proxsuite")
#: Heavy modules each command may import: ``patient`` writes the URDF with yourdfpy, and
#: may load whatever yourdfpy itself loads (measured by :func:`probe_import`).
ALLOWED = {"help": (), "patient": ("yourdfpy",)}
TARGET_HELP_OVER_NUMPY = 3.0
PATIENT_ARGS = ("patient", "--height", "1.75", "--mass", "75", "--sex", "male")

#: Run the command line's main in this interpreter, then list the heavy modules loaded.
_PROBE = """
import contextlib, io, json, sys
from mbcdr_pin import cli
argv = json.loads(sys.argv[1])
with contextlib.redirect_stdout(io.StringIO()):
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
print(json.dumps({"status": code, "numpy": "numpy" in sys.modules,
                  "modules": len(sys.modules),
                  "heavy": [m for m in HEAVY if m in sys.modules]}))
""".replace("HEAVY", repr(HEAVY))


def commands(tmp: Path) -> dict[str, list[str]]:
    cli = [PYTHON, "-m", "mbcdr_pin.cli"]
    return {
        "python_import_numpy": [PYTHON, "-c", "import numpy"],
        "python_import_argparse": [PYTHON, "-c", "import argparse"],
        "mbcdr_help": [*cli, "--help"],
        "mbcdr_patient_help": [*cli, "patient", "--help"],
        "mbcdr_patient_urdf": [*cli, *PATIENT_ARGS, "-o", str(tmp / "patient.urdf")],
    }


def _run(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)
    return time.perf_counter() - t0


def time_commands(cmds: dict[str, list[str]], repeat: int) -> dict[str, float]:
    """Median wall time [s] of each command, round robin, after one warm-up each."""
    for cmd in cmds.values():
        _run(cmd)
    runs: dict[str, list[float]] = {name: [] for name in cmds}
    for _ in range(repeat):
        for name, cmd in cmds.items():
            runs[name].append(_run(cmd))
    return {name: median(v) for name, v in runs.items()}


def probe(argv: list[str]) -> dict:
    """What ``cli.main(argv)`` leaves in ``sys.modules`` of a fresh interpreter."""
    out = subprocess.run([PYTHON, "-c", _PROBE, json.dumps(argv)], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def probe_import(module: str) -> list[str]:
    """The heavy modules that ``import module`` alone loads in a fresh interpreter."""
    code = (f"import json, sys; import {module}; "
            f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))")
    out = subprocess.run([PYTHON, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def slowest_imports(argv: list[str], top: int = 5) -> list[tuple[str, float]]:
    """The top-level imports with the largest cumulative time (``-X importtime``) [ms]."""
    out = subprocess.run([PYTHON, "-X", "importtime", "-m", "mbcdr_pin.cli", *argv],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    rows = []
    for line in out.stderr.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        _, cumulative, raw = line.removeprefix("import time:").split("|")
        if len(raw) - len(raw.lstrip(" ")) == 1:  # " name": depth 0; nested: "   name"
            rows.append((raw.strip(), round(int(cumulative) / 1e3, 1)))
    return sorted(rows, key=lambda r: -r[1])[:top]


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15, help="runs per command (median)")
    parser.add_argument("--markdown", metavar="PATH", help="also write a Markdown table")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="mbcdr-bench-startup-") as tmp:
        medians = time_commands(commands(Path(tmp)), args.repeat)
        help_probe = probe(["--help"])
        patient_probe = probe([*PATIENT_ARGS, "-o", str(Path(tmp) / "probe.urdf")])
    slowest = slowest_imports(["--help"])
    allowed_patient = set(ALLOWED["patient"])
    for module in ALLOWED["patient"]:
        allowed_patient |= set(probe_import(module))
    help_s = medians["mbcdr_help"]
    ratio_numpy = help_s / medians["python_import_numpy"]
    heavy_help, heavy_patient = help_probe["heavy"], patient_probe["heavy"]
    out = {
        "python": PYTHON,
        "repeat": args.repeat,
        "median_s": {k: round(v, 4) for k, v in medians.items()},
        "help_over_numpy": round(ratio_numpy, 3),
        "help_over_argparse": round(help_s / medians["python_import_argparse"], 3),
        "target_help_over_numpy": TARGET_HELP_OVER_NUMPY,
        "meets_target": ratio_numpy <= TARGET_HELP_OVER_NUMPY,
        "heavy_modules_help": heavy_help,
        "heavy_modules_patient": heavy_patient,
        "heavy_allowed_patient": sorted(allowed_patient),  # yourdfpy and what it loads
        "heavy_ok": (not set(heavy_help) - set(ALLOWED["help"])
                     and not set(heavy_patient) - allowed_patient),
        "numpy_help": help_probe["numpy"],
        "modules_loaded_help": help_probe["modules"],
        "modules_loaded_patient": patient_probe["modules"],
        "exit_status_help": help_probe["status"],
        "exit_status_patient": patient_probe["status"],
        "slowest_imports_help_ms": dict(slowest),
    }
    print(json.dumps(out, indent=1))
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _timing import write_markdown

    write_markdown(args.markdown, out, "benchmarks/bench_startup.py")
    return out


if __name__ == "__main__":
    main()
