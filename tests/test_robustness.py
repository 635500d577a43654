"""Robustness suite: bad or extreme input through the real command line.

Every case runs ``python -m mbcdr_pin.cli ...`` in a subprocess, in a folder of its own,
and checks the exit-status policy of ``mbcdr --help``:

* the exit status expected for the case (0, 1 or 2; never 3, an internal error);
* a non-zero status prints exactly one line on stderr, which names the cause (the file,
  the key, the value, the flag), and no traceback;
* nothing written holds a NaN: ``summary.json`` values are finite or null and it says
  ``"diverged"``, ``result.h5``, ``result.csv`` and ``result.npz`` are finite, every JSON written is
  strict JSON (the bad inputs a case writes on purpose sit in its ``inputs/``);
* the time bound is the subprocess timeout (no wall-clock assertion).

Classes (the case ids start with the class): ``yaml-`` (attacks and accidents in the
cable file), ``urdf-`` (inertia, limits, mimic, XML, meshes), ``opt-`` (numeric and other
command-line options), ``pre-`` (the checks before a run: tensionability, plant step,
memory), ``traj-`` (trajectory files), ``view-`` (result files for the viewer), ``out-``
(output options refused before the work, data loss and stale output; also the scripted
tests at the end: a busy output folder, an interrupted sweep), ``div-`` (divergence,
refused before the run).

The table cases are independent, so they are started together on a small thread pool
(one subprocess per worker, as many workers as cores, at most 4) when the first of them
runs; each test then waits for its own subprocess. The scripted tests (stale output, the
interrupted sweep) run on their own, after them.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import re
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import FIXTURES, ROOT

from mbcdr_pin.config import load_yaml
from mbcdr_pin.sim.result import Result

CABLES = ROOT / "cables.yaml"
URDF = ROOT / "urdf" / "lower_limb.urdf"
INFEASIBLE = FIXTURES / "infeasible_cables.yaml"

#: Default subprocess timeout [s]: the time bound of every case.
TIMEOUT = 60.0
#: Timeout of the inputs that must be refused at once (YAML attacks, oversized runs) [s].
QUICK = 15.0
#: A one-line message is short: values are cut to 80 characters.
MAX_STDERR = 1000
#: Parallel subprocesses for the table cases.
WORKERS = max(1, min(4, os.cpu_count() or 1))

_BASE = load_yaml(CABLES)  # YAML 1.2 numbers (5.0e4) read as numbers


# --------------------------------------------------------------------------------------
# Running the command line
# --------------------------------------------------------------------------------------
def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("MBCDR_DEBUG", None)  # a bug must print one line, not its traceback
    return env


def mbcdr(args: Sequence[str], cwd: Path, timeout: float = TIMEOUT) \
        -> subprocess.CompletedProcess[str]:
    """``mbcdr ARGS`` in a subprocess, in ``cwd``; the timeout is the time bound."""
    return subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", *args],
                          capture_output=True, text=True, encoding="utf-8",
                          errors="replace", timeout=timeout, cwd=cwd, env=_env())


def command(args: Sequence[str]) -> str:
    return "mbcdr " + " ".join(str(a) for a in args)


def run_args(*extra: str, duration: str | None = "0.2", out: str = "out") -> list[str]:
    """``run EXTRA`` with the suite's short, quiet settings."""
    dur = ["--duration", duration] if duration is not None else []
    return ["run", *extra, *dur, "--no-figures", "--no-playback", "--quiet", "--out", out]


def check_args(*extra: str) -> list[str]:
    return ["check", *extra, "--dt", "0.05"]


# --------------------------------------------------------------------------------------
# Inputs, built in the case's folder from the shipped files
# --------------------------------------------------------------------------------------
def base_cables() -> dict[str, Any]:
    """The shipped cables.yaml as a dict, its robot: the shipped URDF (absolute)."""
    raw = copy.deepcopy(_BASE)
    raw["robot"] = str(URDF)
    return raw


def write_cables(folder: Path, name: str, mutate: Callable[[dict], Any] | None = None) -> str:
    raw = base_cables()
    if mutate is not None:
        mutate(raw)
    path = folder / name
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return str(path)


def write_text(folder: Path, name: str, text: str | bytes) -> str:
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return str(path)


def cables_text() -> str:
    return yaml.safe_dump(base_cables(), sort_keys=False)


def write_urdf(folder: Path, name: str, edit: Callable[[str], str]) -> str:
    text = URDF.read_text(encoding="utf-8")
    new = edit(text)
    assert new != text, f"{name}: the edit changed nothing"
    return write_text(folder, name, new)


def in_link(link: str, pattern: str, repl: str) -> Callable[[str], str]:
    """An edit of the first match of ``pattern`` inside ``<link name=LINK>``."""
    def edit(text: str) -> str:
        start = text.index(f'<link name="{link}">')
        end = text.index("</link>", start)
        body, n = re.subn(pattern, repl, text[start:end], count=1, flags=re.S)
        assert n == 1, f"{pattern!r} not in link {link}"
        return text[:start] + body + text[end:]
    return edit


def replace(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


def set_path(*path: Any, value: Any) -> Callable[[dict], None]:
    """A mutation of the cable dict: ``raw[path...] = value``."""
    def mutate(raw: dict) -> None:
        node = raw
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return mutate


def pop_key(key: str) -> Callable[[dict], None]:
    return lambda raw: raw.pop(key)


def every_cable(section: str, key: str, value: Any, first: int | None = None) \
        -> Callable[[dict], None]:
    def mutate(raw: dict) -> None:
        for c in raw["cables"][:first]:
            c[section][key] = value
    return mutate


def both(*mutations: Callable[[dict], Any]) -> Callable[[dict], None]:
    def mutate(raw: dict) -> None:
        for m in mutations:
            m(raw)
    return mutate


KNEE_LIMITS = 'lower="-0.08726646259971647" upper="2.443460952792061"'
INERTIA = r'<inertia [^>]*/>'
MASS = r'<mass value="[^"]*"/>'

JOINT_CSV = "t,hip,knee,ankle\n0.0,0.1,0.2,0.0\n0.5,0.3,0.5,0.1\n1.0,0.2,0.4,-0.1\n"
LATE_CSV = ("t,hip,knee,ankle\n10.0,0.1,0.2,0.0\n10.5,0.3,0.5,0.1\n11.0,0.2,0.4,-0.1\n"
            "11.5,0.1,0.2,0.0\n")

# A "billion laughs": nine levels of nine aliases, 9^9 strings once expanded (< 1 kB).
ALIAS_BOMB = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{k}: &{k} [{', '.join([f'*{p}'] * 9)}]\n" for p, k in zip("abcdefgh", "bcdefghi"))
assert len(ALIAS_BOMB) < 1024


def _mkdir(path: Path) -> Path:
    path.mkdir()
    return path


def savez(folder: Path, name: str, **arrays: Any) -> str:
    path = folder / name
    np.savez(path, **arrays)
    return str(path)


# --------------------------------------------------------------------------------------
# The cases
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One command line and what it must do.

    Attributes:
        id: ``class-what``.
        build: writes the inputs into the case's folder, returns the arguments.
        status: the expected exit status (a tuple: any of these, then ``verify``
            decides which one is right).
        names: strings the stderr line must hold (file, key, value, flag).
        stdout: strings stdout must hold.
        absent: paths (relative to the folder) that must not exist afterwards.
        verify: more checks, ``verify(folder, result)``.
        timeout: the time bound [s].
        xfail: why the package fails this case today (a strict xfail).
    """

    id: str
    build: Callable[[Path], list[str]]
    status: int | tuple[int, ...]
    names: tuple[str, ...] = ()
    stdout: tuple[str, ...] = ()
    absent: tuple[str, ...] = ()
    verify: Callable[[Path, subprocess.CompletedProcess[str]], None] | None = None
    timeout: float = TIMEOUT
    xfail: str = ""


def C(id: str, build: Callable[[Path], list[str]], status: int | tuple[int, ...],
      *names: str, **kw: Any) -> Case:
    return Case(id, build, status, tuple(names), **kw)


def yaml_check(name: str, *, text: str | bytes | None = None,
               mutate: Callable[[dict], Any] | None = None) -> Callable[[Path], list[str]]:
    """``check --cables NAME`` on a raw text, or on the shipped file mutated."""
    def build(d: Path) -> list[str]:
        f = write_text(d, name, text) if text is not None else write_cables(d, name, mutate)
        return check_args("--cables", f)
    return build


def yaml_run(name: str, mutate: Callable[[dict], Any], *extra: str,
             duration: str | None = "0.2") -> Callable[[Path], list[str]]:
    def build(d: Path) -> list[str]:
        return run_args("--cables", write_cables(d, name, mutate), *extra, duration=duration)
    return build


def urdf_case(cmd: str, name: str, edit: Callable[[str], str], *extra: str) \
        -> Callable[[Path], list[str]]:
    """``check`` or ``run`` with ``--urdf NAME`` (the shipped cables.yaml)."""
    def build(d: Path) -> list[str]:
        f = write_urdf(d, name, edit)
        return check_args("--urdf", f) if cmd == "check" else run_args("--urdf", f, *extra)
    return build


def fixed(*args: str) -> Callable[[Path], list[str]]:
    return lambda d: list(args)


def traj(cmd: str, name: str, content: str | bytes | None) -> Callable[[Path], list[str]]:
    def build(d: Path) -> list[str]:
        f = write_text(d, name, content) if content is not None else str(d / name)
        return check_args("--trajectory", f) if cmd == "check" else \
            run_args("--trajectory", f)
    return build


def view(build_file: Callable[[Path], str], *extra: str) -> Callable[[Path], list[str]]:
    return lambda d: ["view", build_file(d), *extra]


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _late_start_run_samples(d: Path, res: subprocess.CompletedProcess[str]) -> None:
    """run saw the file's samples, rebased: theta_d(0) is the first row, and it moves."""
    theta_d = Result.load(d / "out" / "result.h5").theta_d
    assert theta_d[0] == pytest.approx([0.1, 0.2, 0.0], abs=1e-9)
    assert abs(theta_d[-1, 0] - 0.1) > 1e-3, "the reference holds the file's first knot"


def _forced_outputs(d: Path, res: subprocess.CompletedProcess[str]) -> None:
    for name in ("result.h5", "summary.json", "manifest.json"):
        assert (d / "out" / name).is_file(), f"--force: {name} not written"


def both_checks(*checks: Callable[..., None]) -> Callable[..., None]:
    def verify(d: Path, res: subprocess.CompletedProcess[str]) -> None:
        for c in checks:
            c(d, res)
    return verify


def _untouched(*files: tuple[str, str]) -> Callable[..., None]:
    def verify(d: Path, res: subprocess.CompletedProcess[str]) -> None:
        for rel, text in files:
            assert (d / rel).read_text(encoding="utf-8") == text, f"{rel} was changed"
    return verify


def _sweep_consistent(sexes: set[str], count: int) -> Callable[..., None]:
    def verify(d: Path, res: subprocess.CompletedProcess[str]) -> None:
        rows = _csv_rows(d / "out" / "sweep.csv")
        assert len(rows) == count and {r["sex"] for r in rows} == sexes
        failing = [r for r in rows if r["passed"] != "True"]
        assert res.returncode == (1 if failing else 0), "exit 1 iff a patient fails"
    return verify


def _not_diverged(d: Path, res: subprocess.CompletedProcess[str]) -> None:
    summary = json.loads((d / "out" / "summary.json").read_text(encoding="utf-8"))
    assert summary["diverged"] is False


def _late_task_file(d: Path) -> list[str]:
    """The late-starting file as the cable file's task: (relative to the cable file)."""
    write_text(d, "late_task.csv", LATE_CSV)
    return check_args("--cables", write_cables(d, "late_task.yaml", set_path(
        "task", value={"type": "trajectory", "file": "late_task.csv"})))


def _foreign_beside_run(d: Path) -> list[str]:
    """An --out that holds an earlier run (its manifest) and a file of the user's."""
    out = d / "out"
    out.mkdir()
    (out / "result.csv").write_text("t[s]\n0\n", encoding="utf-8")
    (out / "manifest.json").write_text(json.dumps(
        {"mbcdr_pin": "0", "files": [{"path": "result.csv", "bytes": 7}]}), encoding="utf-8")
    (out / "notes.txt").write_text("my notes\n", encoding="utf-8")
    return run_args()


def _manifest_escape(d: Path) -> list[str]:
    """A manifest that lists files outside --out: they must never be removed."""
    out = d / "out"
    out.mkdir()
    (d / "victim.txt").write_text("keep me\n", encoding="utf-8")
    (out / "manifest.json").write_text(json.dumps(
        {"mbcdr_pin": "0", "files": [{"path": "../victim.txt", "bytes": 8},
                                     {"path": str(d / "victim.txt"), "bytes": 8}]}),
        encoding="utf-8")
    return run_args()


def _foreign_out(d: Path) -> list[str]:
    (d / "out").mkdir()
    (d / "out" / "notes.txt").write_text("my notes\n", encoding="utf-8")
    return run_args()


def _foreign_sweep_csv(d: Path) -> list[str]:
    (d / "out").mkdir()
    (d / "out" / "sweep.csv").write_text("name,score\nalice,3\n", encoding="utf-8")
    return ["sweep", "--resume", "--heights", "1.7", "--masses", "70", "--sexes", "male",
            "--duration", "0.2", "--jobs", "1", "--quiet", "--out", "out"]


def _out_is_file(d: Path) -> list[str]:
    (d / "out").write_text("a file\n", encoding="utf-8")
    return run_args()


def _mesh(text: str) -> str:
    return in_link("thigh", r"(<link name=\"thigh\">)",
                   r'\1\n    <visual><geometry><mesh filename="missing.stl"/></geometry>'
                   r"</visual>")(text)


def _before_the_work(d: Path, res: subprocess.CompletedProcess[str]) -> None:
    """Refused before the work: nothing printed on stdout (no report, no run line)."""
    assert res.stdout == "", f"the work was done before the refusal: {res.stdout[:300]!r}"


def _file(d: Path, name: str = "a_file") -> str:
    (d / name).write_text("a file\n", encoding="utf-8")
    return name


def _one_mesh_note(d: Path, res: subprocess.CompletedProcess[str]) -> None:
    """The URDF's missing mesh is said once, in one note: line naming the file."""
    notes = [ln for ln in res.stdout.splitlines() if ln.startswith("note:") and
             "missing.stl" in ln]
    assert len(notes) == 1, f"expected one note on the missing mesh, got {notes}"


def _mesh_result(d: Path) -> list[str]:
    """A run --no-playback of a URDF with a missing mesh, then view of its result."""
    urdf = write_urdf(d, "mesh_view.urdf", _mesh)
    first = run_args("--urdf", urdf)
    res = mbcdr(first, d)
    assert res.returncode == 0, f"{command(first)}: {res.stderr!r}"
    return ["view", str(d / "out" / "result.h5")]


def _saved_result(name: str, **arrays: Any) -> Callable[[Path], str]:
    """A result file (.h5 through Result.save, .npz as the first release wrote it), in
    the case's ``inputs/`` (a bad input, not an output: no NaN check there)."""
    def build(d: Path) -> str:
        folder = d / INPUTS
        folder.mkdir(exist_ok=True)
        if name.endswith(".npz"):
            return savez(folder, name, __meta__=np.array("{}"), **arrays)
        return str(Result(arrays=arrays, meta={}).save(folder / name))
    return build


T5 = np.arange(5) * 0.1
#: A case's folder of bad inputs written on purpose (NaN included): not checked as output.
INPUTS = "inputs"


def sweep_args(*extra: str) -> list[str]:
    return ["sweep", *extra, "--heights", "1.7", "--masses", "70", "--sexes", "male",
            "--duration", "0.2", "--jobs", "1", "--quiet", "--out", "out"]


def _sweep_cables(name: str, mutate: Callable[[dict], Any]) -> Callable[[Path], list[str]]:
    return lambda d: sweep_args("--cables", write_cables(d, name, mutate))


YAML = [
    C("yaml-alias-bomb", yaml_check("bomb.yaml", text=ALIAS_BOMB), 2, "bomb.yaml", "alias",
      timeout=QUICK),
    C("yaml-alias-bomb-in-cable-file", yaml_check(
        "bomb_cables.yaml", text=cables_text() + ALIAS_BOMB), 2, "bomb_cables.yaml",
      "alias", timeout=QUICK),
    C("yaml-recursive-alias", yaml_check("loop.yaml", text="a: &a [1, *a]\n"), 2,
      "loop.yaml", "alias", timeout=QUICK),
    C("yaml-nested-20000", yaml_check("deep.yaml", text="[" * 20000), 2, "deep.yaml",
      "nested", timeout=QUICK),
    C("yaml-nested-mappings", yaml_check("deep_map.yaml", text="{a: " * 5000 + "1" +
                                         "}" * 5000), 2, "deep_map.yaml", "nested",
      timeout=QUICK),
    C("yaml-latin1-comment", yaml_check("latin1.yaml", text=b"# caf\xe9 au lait\n" +
                                        cables_text().encode()), 2, "latin1.yaml",
      "0xe9", "line 1"),
    C("yaml-duplicate-top-key", yaml_check(
        "dup_top.yaml", text=cables_text() + "joints: [hip, knee, ankle]\n"), 2,
      "dup_top.yaml", "duplicate key", "joints"),
    C("yaml-duplicate-key-in-cable", yaml_check(
        "dup_cable.yaml", text=cables_text().replace(
            "  bounds:", "  cable: {stiffness: 1.0, damping: 0.0}\n  bounds:", 1)), 2,
      "dup_cable.yaml", "duplicate key", "cables[0].cable"),
    C("yaml-over-1mb", yaml_check("big.yaml", text=cables_text() + ("#" + "x" * 99 + "\n")
                                  * 11000), 2, "big.yaml", "1,048,576", timeout=QUICK),
    C("yaml-syntax-error", yaml_check("syntax.yaml", text="robot: [unclosed\njoints: {a\n"),
      2, "syntax.yaml", "line 2"),
    C("yaml-tab-indent", yaml_check("tab.yaml", text="robot: x\njoints:\n\t- hip\n"), 2,
      "tab.yaml", "line 3"),
    C("yaml-list-not-mapping", yaml_check("list.yaml", text="- robot: x\n- joints: [hip]\n"),
      2, "list.yaml", "mapping"),
    C("yaml-empty-file", yaml_check("empty.yaml", text=""), 2, "empty.yaml"),
    C("yaml-python-tag", yaml_check("tag.yaml", text="robot: !!python/object/apply:os.system"
                                    " [echo hacked]\n"), 2, "tag.yaml"),
    C("yaml-wrong-type", yaml_check("wrong_type.yaml", mutate=set_path(
        "cables", 1, "cable", "stiffness", value="stiff")), 2, "wrong_type.yaml",
      "cables[1].cable.stiffness", "stiff"),
    C("yaml-stiffness-nan", yaml_check("stiff_nan.yaml", mutate=set_path(
        "cables", 1, "cable", "stiffness", value=float("nan"))), 2,
      "cables[1].cable.stiffness", "nan"),
    C("yaml-stiffness-negative", yaml_check("stiff_neg.yaml", mutate=set_path(
        "cables", 1, "cable", "stiffness", value=-5.0e4)), 2,
      "cables[1].cable.stiffness", "-50000"),
    C("yaml-gravity-nan", yaml_check("gravity.yaml", mutate=set_path(
        "gravity", 2, value=float("nan"))), 2, "gravity[2]"),
    C("yaml-unknown-top-key", yaml_check("unknown.yaml", mutate=set_path(
        "colour", value="red")), 2, "unknown.yaml", "colour"),
    C("yaml-unknown-cable-key", yaml_check("unknown_cable.yaml", mutate=set_path(
        "cables", 2, "colour", value="red")), 2, "cables[2].colour"),
    C("yaml-unknown-simulation-key", yaml_check("unknown_sim.yaml", mutate=set_path(
        "simulation", value={"dt_plnat": 0.0005})), 2, "simulation.dt_plnat"),
    C("yaml-cable-name-comma", yaml_check("comma.yaml", mutate=set_path(
        "cables", 0, "name", value="thigh,back")), 2, "cables[0].name", "thigh,back"),
    C("yaml-cable-name-space", yaml_check("space.yaml", mutate=set_path(
        "cables", 3, "name", value="the heel")), 2, "cables[3].name", "the heel"),
    C("yaml-cable-name-300k", yaml_check("long_name.yaml", mutate=set_path(
        "cables", 0, "name", value="x" * 300_000)), 2, "cables[0].name", "xxx"),
    C("yaml-cable-name-duplicate", yaml_check("dup_name.yaml", mutate=set_path(
        "cables", 1, "name", value="thigh_back")), 2, "cables[1].name", "thigh_back"),
    C("yaml-home-outside-limits", yaml_check("home.yaml", mutate=set_path(
        "home", value=[0.0, 3.0, 0.0])), 2, "home", "knee"),
    C("yaml-home-outside-limits-run", yaml_run("home_run.yaml", set_path(
        "home", value=[-1.0, 0.0, 0.0])), 2, "home", "hip", absent=("out",)),
    C("yaml-t-min-negative", yaml_check("t_min.yaml", mutate=set_path(
        "cables", 1, "bounds", "t_min", value=-70.0)), 2, "cables[1].bounds.t_min", "-70"),
    C("yaml-t-max-below-t-min", yaml_check("t_max.yaml", mutate=set_path(
        "cables", 2, "bounds", "t_max", value=5.0)), 2, "cables[2].bounds.t_max"),
    C("yaml-t-max-over-torque", yaml_check("torque.yaml", mutate=set_path(
        "cables", 0, "bounds", "t_max", value=1000.0)), 2, "cables[0].bounds.t_max",
      "torque_max"),
    C("yaml-unknown-joint", yaml_check("joint.yaml", mutate=both(
        set_path("joints", 2, value="elbow"), set_path("roles", "ankle", value="elbow"))), 2,
      "joints[2]", "elbow"),
    # an unknown link lists the valid links and frames, as an unknown joint lists joints
    C("yaml-unknown-link", yaml_check("link.yaml", mutate=set_path(
        "cables", 1, "attachment", "link", value="shin")), 2, "cables[1].attachment.link",
      "shin", "links pelvis, thigh, shank, foot", "frames hip, knee, ankle"),
    C("yaml-robot-missing", yaml_check("robot.yaml", mutate=set_path(
        "robot", value="/nonexistent/leg.urdf")), 2, "robot", "/nonexistent/leg.urdf"),
    C("yaml-task-unknown-type", yaml_check("task.yaml", mutate=set_path(
        "task", value={"type": "dance"})), 2, "task.type", "dance"),
    C("yaml-task-trajectory-no-file", yaml_check("task_nofile.yaml", mutate=set_path(
        "task", value={"type": "trajectory"})), 2, "task.file"),
    C("yaml-task-trajectory-file-missing", yaml_check("task_missing.yaml", mutate=set_path(
        "task", value={"type": "trajectory", "file": "nowhere.csv"})), 2, "task.file",
      "nowhere.csv"),
    C("yaml-gait-without-roles", yaml_check("no_roles.yaml", mutate=pop_key("roles")), 2,
      "roles", "gait"),
    C("yaml-gait-without-roles-run", yaml_run("no_roles_run.yaml", pop_key("roles")), 2,
      "roles", "gait", absent=("out",)),
    C("yaml-roles-unknown-joint", yaml_check("roles.yaml", mutate=set_path(
        "roles", "knee", value="elbow")), 2, "roles.knee", "elbow"),
    C("yaml-floor-low", yaml_check("floor.yaml", mutate=set_path("floor", value="low")), 2,
      "floor", "low"),
    C("yaml-end-effector-nope", yaml_check("ee.yaml", mutate=set_path(
        "end_effector", value={"frame": "nope"})), 2, "end_effector.frame", "nope"),
    C("yaml-controller-type-unknown", yaml_check("ctrl.yaml", mutate=set_path(
        "controller", value={"type": "lqr"})), 2, "controller.type", "lqr"),
    C("yaml-gain-negative", yaml_check("gain.yaml", mutate=set_path(
        "controller", value={"K": [4000, 4000, 4000, -1]})), 2, "controller.K[3]"),
    # a gain of the controller that does not run would be ignored silently: refused
    C("yaml-gain-of-the-other-controller", yaml_run("other_gain.yaml", set_path(
        "controller", value={"type": "pd", "lambda": 5.0})), 2, "controller.lambda",
      absent=("out",)),
    # a bad input every patient of a sweep shares: refused once, before any patient
    C("yaml-sweep-cables-missing", fixed(*sweep_args("--cables", "MISSING.yaml")), 2,
      "MISSING.yaml", absent=("out",), verify=_before_the_work),
    C("yaml-sweep-robot-missing", _sweep_cables("sweep_robot.yaml", set_path(
        "robot", value="/nonexistent/leg.urdf")), 2, "robot", "/nonexistent/leg.urdf",
      absent=("out",), verify=_before_the_work),
    C("yaml-sweep-trajectory-missing", _sweep_cables("sweep_task.yaml", set_path(
        "task", value={"type": "trajectory", "file": "nowhere.csv"})), 2, "task.file",
      "nowhere.csv", absent=("out",), verify=_before_the_work),
    C("yaml-sweep-design-cables-missing", fixed(*sweep_args("--cables", "MISSING.yaml",
                                                            "--design")), 2,
      "MISSING.yaml", absent=("out",), verify=_before_the_work),
    C("yaml-encoder-resolution-zero", yaml_check("encoder.yaml", mutate=set_path(
        "simulation", value={"encoder": {"resolution": 0}})), 2,
      "simulation.encoder.resolution"),
]

URDF_CASES = [
    C("urdf-thigh-mass-nan", urdf_case("check", "mass_nan.urdf", in_link(
        "thigh", MASS, '<mass value="nan"/>')), 2, "mass_nan.urdf",
      "link[thigh].inertial.mass", "nan"),
    C("urdf-thigh-mass-nan-run", urdf_case("run", "mass_nan_run.urdf", in_link(
        "thigh", MASS, '<mass value="nan"/>')), 2, "mass_nan_run.urdf",
      "link[thigh].inertial.mass", absent=("out",)),
    C("urdf-thigh-mass-negative", urdf_case("check", "mass_neg.urdf", in_link(
        "thigh", MASS, '<mass value="-10.6"/>')), 2, "mass_neg.urdf",
      "link[thigh].inertial.mass", "-10.6"),
    C("urdf-thigh-mass-text", urdf_case("check", "mass_text.urdf", in_link(
        "thigh", MASS, '<mass value="heavy"/>')), 2, "mass_text.urdf",
      "link[thigh].inertial.mass"),
    C("urdf-foot-mass-zero", urdf_case("check", "foot0.urdf", in_link(
        "foot", MASS, '<mass value="0.0"/>')), 2, "foot0.urdf", "link[foot]", "mass 0"),
    C("urdf-thigh-inertia-negative-ixx", urdf_case("check", "ixx.urdf", in_link(
        "thigh", INERTIA, '<inertia ixx="-0.2" ixy="0.0" ixz="0.0" iyy="0.2" iyz="0.0" '
        'izz="0.04"/>')), 2, "ixx.urdf", "link[thigh].inertial.inertia.ixx", "-0.2"),
    C("urdf-thigh-inertia-negative-izz", urdf_case("run", "izz.urdf", in_link(
        "thigh", INERTIA, '<inertia ixx="0.2" ixy="0.0" ixz="0.0" iyy="0.2" iyz="0.0" '
        'izz="-0.04"/>')), 2, "izz.urdf", "link[thigh].inertial.inertia.izz",
      absent=("out",)),
    # positive diagonal, but ixy makes it indefinite (principal moments -0.1, 0.04, 0.5):
    # not positive semi-definite, and -0.1 + 0.04 < 0.5 breaks the triangle inequality
    C("urdf-thigh-inertia-not-psd", urdf_case("check", "not_psd.urdf", in_link(
        "thigh", INERTIA, '<inertia ixx="0.2" ixy="0.3" ixz="0.0" iyy="0.2" iyz="0.0" '
        'izz="0.04"/>')), 2, "not_psd.urdf", "link[thigh].inertial.inertia",
      "positive semi-definite"),
    C("urdf-thigh-inertia-not-psd-run", urdf_case("run", "not_psd_run.urdf", in_link(
        "thigh", INERTIA, '<inertia ixx="0.2" ixy="0.3" ixz="0.0" iyy="0.2" iyz="0.0" '
        'izz="0.04"/>')), 2, "not_psd_run.urdf", "link[thigh].inertial.inertia",
      absent=("out",)),
    # smallest principal moment -1e-4 kg m^2, 2.5e-4 of the largest: beyond the tolerance
    C("urdf-thigh-inertia-slightly-not-psd", urdf_case("check", "not_psd_small.urdf",
                                                       in_link(
        "thigh", INERTIA, '<inertia ixx="0.2" ixy="0.2001" ixz="0.0" iyy="0.2" iyz="0.0" '
        'izz="0.04"/>')), 2, "not_psd_small.urdf", "link[thigh].inertial.inertia"),
    C("urdf-shank-inertia-not-psd-3d", urdf_case("check", "shank_psd.urdf", in_link(
        "shank", INERTIA, '<inertia ixx="0.04" ixy="0.03" ixz="0.03" iyy="0.04" '
        'iyz="-0.03" izz="0.04"/>')), 2, "shank_psd.urdf", "link[shank].inertial.inertia"),
    # positive definite, but 0.01 + 0.01 < 1.0 breaks the triangle inequality: the
    # package accepts it on purpose by default (model/urdf_check.py: only strict=True
    # refuses it, many real models violate it), and the run stays finite
    C("urdf-thigh-inertia-triangle-psd-accepted", urdf_case("run", "triangle.urdf", in_link(
        "thigh", INERTIA, '<inertia ixx="0.01" ixy="0.0" ixz="0.0" iyy="0.01" iyz="0.0" '
        'izz="1.0"/>')), 0),
    C("urdf-thigh-without-inertial", urdf_case("check", "no_inertial.urdf", in_link(
        "thigh", r"<inertial>.*?</inertial>", "")), 2, "no_inertial.urdf", "link[thigh]",
      "inertial"),
    C("urdf-inertia-missing-component", urdf_case("check", "no_ixy.urdf", in_link(
        "thigh", r' ixy="0.0"', "")), 2, "no_ixy.urdf", "link[thigh].inertial.inertia.ixy"),
    C("urdf-knee-limits-reversed", urdf_case("check", "limits_rev.urdf", replace(
        KNEE_LIMITS, 'lower="2.0" upper="1.0"')), 2, "limits_rev.urdf", "joint[knee].limit"),
    C("urdf-knee-limits-equal", urdf_case("check", "limits_eq.urdf", replace(
        KNEE_LIMITS, 'lower="1.0" upper="1.0"')), 2, "limits_eq.urdf", "joint[knee].limit"),
    C("urdf-knee-limit-nan", urdf_case("check", "limit_nan.urdf", replace(
        KNEE_LIMITS, 'lower="nan" upper="2.4"')), 2, "limit_nan.urdf", "knee",
      "lower", "nan"),
    C("urdf-knee-mimic", urdf_case("check", "mimic.urdf", replace(
        '<axis xyz="0.0 1.0 0.0"/>', '<axis xyz="0.0 1.0 0.0"/>\n    '
        '<mimic joint="hip" multiplier="1.0"/>')), 2, "mimic.urdf", "joint[knee].mimic"),
    C("urdf-knee-continuous", urdf_case("check", "continuous.urdf", replace(
        '<joint name="knee" type="revolute">', '<joint name="knee" type="continuous">')), 2,
      "continuous.urdf", "knee"),
    C("urdf-knee-axis-zero", urdf_case("check", "axis.urdf", replace(
        '<axis xyz="0.0 1.0 0.0"/>', '<axis xyz="0 0 0"/>')), 2, "axis.urdf",
      "joint[knee].axis"),
    C("urdf-malformed-xml", urdf_case("check", "broken.urdf", lambda t: t.replace(
        "</robot>", "").replace('<link name="heel"/>', '<link name="heel">')), 2,
      "broken.urdf"),
    C("urdf-not-xml", lambda d: check_args("--urdf", write_text(d, "text.urdf",
                                                               "not a robot\n")), 2,
      "text.urdf"),
    C("urdf-binary", lambda d: check_args("--urdf", write_text(d, "bin.urdf",
                                                              bytes(range(256)) * 4)), 2,
      "bin.urdf"),
    C("urdf-root-not-robot", lambda d: check_args("--urdf", write_text(
        d, "model.urdf", "<?xml version='1.0'?>\n<model name='x'><link name='a'/></model>\n")),
      2, "model.urdf"),
    C("urdf-missing-file", fixed(*check_args("--urdf", "nowhere.urdf")), 2, "nowhere.urdf"),
    C("urdf-missing-file-run", fixed(*run_args("--urdf", "nowhere.urdf")), 2,
      "nowhere.urdf", absent=("out",)),
    # the playback draws the meshes: run refuses before writing anything
    C("urdf-missing-mesh-run", lambda d: ["run", "--urdf", write_urdf(d, "mesh.urdf", _mesh),
                                          "--duration", "0.2", "--no-figures", "--quiet",
                                          "--out", "out"], 2, "mesh.urdf", "missing.stl",
      absent=("out",)),
    # a run that draws no mesh accepts the URDF, and says so once
    C("urdf-missing-mesh-run-no-playback", urdf_case("run", "mesh_np.urdf", _mesh), 0,
      verify=_one_mesh_note),
    C("urdf-missing-mesh-check", urdf_case("check", "mesh_check.urdf", _mesh), 0,
      verify=_one_mesh_note),
]

OPTIONS = [
    C("opt-run-duration-nan", fixed(*run_args(duration="nan")), 2, "--duration", "nan"),
    C("opt-run-duration-1e9", fixed(*run_args(duration="1e9")), 2, "--duration", "1e9",
      timeout=QUICK),
    C("opt-run-duration-negative", fixed(*run_args(duration="-1")), 2, "--duration"),
    C("opt-run-duration-zero", fixed(*run_args(duration="0")), 2, "--duration"),
    C("opt-run-duration-inf", fixed(*run_args(duration="inf")), 2, "--duration"),
    C("opt-run-duration-text", fixed(*run_args(duration="long")), 2, "--duration", "long"),
    C("opt-check-dt-nan", fixed("check", "--dt", "nan"), 2, "--dt", "nan"),
    C("opt-check-dt-1e-7", fixed("check", "--dt", "1e-7"), 2, "--dt", "1e-7"),
    C("opt-check-dt-zero", fixed("check", "--dt", "0"), 2, "--dt"),
    C("opt-check-dt-negative", fixed("check", "--dt", "-0.01"), 2, "--dt"),
    # the result file does not exist: a port that passed would be named after it
    C("opt-view-port-70000", fixed("view", "result.npz", "--port", "70000"), 2, "--port",
      "70000"),
    C("opt-view-port-0", fixed("view", "result.npz", "--port", "0"), 2, "--port"),
    C("opt-view-port-negative", fixed("view", "result.npz", "--port", "-1"), 2, "--port"),
    C("opt-view-port-text", fixed("view", "result.npz", "--port", "http"), 2, "--port"),
    C("opt-sweep-jobs-0", fixed("sweep", "--jobs", "0"), 2, "--jobs"),
    C("opt-sweep-jobs-text", fixed("sweep", "--jobs", "many"), 2, "--jobs"),
    C("opt-sweep-heights-comma", fixed("sweep", "--heights", ","), 2, "--heights"),
    C("opt-sweep-heights-empty-item", fixed("sweep", "--heights", "1.7,,1.8"), 2,
      "--heights"),
    C("opt-sweep-heights-nan", fixed("sweep", "--heights", "1.7,nan"), 2, "--heights"),
    C("opt-sweep-masses-out-of-range", fixed("sweep", "--masses", "5"), 2, "--masses"),
    C("opt-sweep-duration-zero", fixed("sweep", "--duration", "0"), 2, "--duration"),
    C("opt-sweep-sexes-both-accepted", fixed(
        "sweep", "--heights", "1.7", "--masses", "70", "--sexes", "both", "--duration",
        "0.2", "--jobs", "1", "--quiet", "--out", "out"), (0, 1),
      verify=_sweep_consistent({"female", "male"}, 2)),
    C("opt-sweep-sexs-typo", fixed("sweep", "--sexs", "male"), 2, "--sexs"),
    C("opt-sweep-sexes-unknown", fixed("sweep", "--sexes", "nobody"), 2, "--sexes",
      "nobody"),
    C("opt-sweep-sexes-empty", fixed("sweep", "--sexes", ","), 2, "--sexes"),
    C("opt-run-lambda-wrong-length", fixed(*run_args("--lambda", "1,2")), 2, "--lambda"),
    C("opt-run-pd-with-lambda", fixed(*run_args("--controller", "pd", "--lambda", "5")), 2,
      "--lambda", "pd"),
    C("opt-run-smc-with-kp", fixed(*run_args("--controller", "smc", "--kp", "5")), 2,
      "--kp", "smc"),
    C("opt-run-K-negative", fixed(*run_args("--K", "-5")), 2, "--K", "-5"),
    C("opt-run-kp-nan", fixed(*run_args("--controller", "pd", "--kp", "nan")), 2, "--kp",
      "nan"),
    C("opt-run-lambda-huge", fixed(*run_args("--lambda", "1e9")), 2, "--lambda"),
    C("opt-run-phi-empty-item", fixed(*run_args("--phi", "1,,2")), 2, "--phi"),
    C("opt-run-controller-unknown", fixed(*run_args("--controller", "lqr")), 2,
      "--controller", "lqr"),
    C("opt-run-scenario-unknown", fixed(*run_args("--scenario", "nope")), 2, "--scenario",
      "nope"),
    C("opt-run-unknown-option", fixed(*run_args("--durations", "1")), 2, "--durations"),
    C("opt-patient-height-nan", fixed("patient", "--height", "nan", "--mass", "70", "--sex",
                                      "male", "-o", "p.urdf"), 2, "--height",
      absent=("p.urdf",)),
    C("opt-patient-mass-out-of-range", fixed("patient", "--height", "1.7", "--mass", "1e6",
                                             "--sex", "male", "-o", "p.urdf"), 2, "--mass",
      absent=("p.urdf",)),
    C("opt-patient-sex-both", fixed("patient", "--height", "1.7", "--mass", "70", "--sex",
                                    "both", "-o", "p.urdf"), 2, "--sex",
      absent=("p.urdf",)),
    C("opt-patient-side-up", fixed("patient", "--height", "1.7", "--mass", "70", "--sex",
                                   "male", "--side", "up", "-o", "p.urdf"), 2, "--side",
      absent=("p.urdf",)),
    C("opt-patient-output-dir-missing", fixed(
        "patient", "--height", "1.7", "--mass", "70", "--sex", "male", "-o", "no/p.urdf"), 2,
      "-o", "no/p.urdf"),
]

PREFLIGHT = [
    C("pre-check-not-tensionable", lambda d: check_args("--cables", str(INFEASIBLE),
                                                        "--json", "report.json"), 1,
      "not tensionable"),
    C("pre-run-not-tensionable-refused", fixed(*run_args("--cables", str(INFEASIBLE))), 2,
      "not tensionable", absent=("out",)),
    C("pre-run-not-tensionable-forced", fixed(*run_args("--cables", str(INFEASIBLE),
                                                        "--force")), 1, "not tensionable",
      verify=_forced_outputs),
    # without --quiet: the progress bar must not add lines to a failing run's stderr
    C("pre-run-not-tensionable-forced-progress", fixed(
        "run", "--cables", str(INFEASIBLE), "--force", "--duration", "0.2", "--no-figures",
        "--no-playback", "--out", "out"), 1, "not tensionable", verify=_forced_outputs),
    C("pre-stiff-cable-explicit-dt-plant", yaml_run("stiff.yaml", both(
        every_cable("cable", "stiffness", 1.0e9, first=1),
        set_path("simulation", value={"dt_plant": 0.0005}))), 2, "dt_plant", "0.0005",
      absent=("out",)),
    # without an explicit dt_plant, the preflight replaces the default step by a stable
    # one and says so (sim/preflight.py, item 2)
    C("pre-stiff-cable-default-dt-plant", yaml_run("stiff_auto.yaml", every_cable(
        "cable", "stiffness", 1.0e9, first=1)), 0, stdout=("note:", "dt_plant"),
      verify=_not_diverged,
      xfail="a 1e9 N/m thigh_back cable on the shipped layout: the winch_model monitor's "
      "filtered error reaches 13.6 N against its 10 N band and stops the run at 0.194 s, "
      "with no fault injected (a false trip)"),
    C("pre-damping-1e9-explicit-dt-plant", yaml_run("damp.yaml", both(
        every_cable("cable", "damping", 1.0e9, first=1),
        set_path("simulation", value={"dt_plant": 0.0005}))), 2, "dt_plant",
      absent=("out",)),
    C("pre-damping-1e9-default-dt-plant", yaml_run("damp_auto.yaml", every_cable(
        "cable", "damping", 1.0e9, first=1)), 2, "dt_plant", absent=("out",),
      timeout=QUICK),
    C("pre-dt-plant-0.05", yaml_run("dt05.yaml", set_path(
        "simulation", value={"dt_plant": 0.05})), 2, "simulation.dt_plant", "0.05",
      absent=("out",)),
    C("pre-dt-plant-0.005-unstable", yaml_run("dt005.yaml", set_path(
        "simulation", value={"dt_plant": 0.005})), 2, "dt_plant", "0.005", absent=("out",)),
    C("pre-dt-plant-above-dt-control", yaml_run("dt_order.yaml", set_path(
        "simulation", value={"dt_plant": 0.002, "dt_control": 0.001})), 2, "dt_plant",
      absent=("out",)),
    C("pre-dt-control-out-of-range", yaml_run("dtc.yaml", set_path(
        "simulation", value={"dt_control": 1.0})), 2, "simulation.dt_control",
      absent=("out",)),
    C("pre-memory-too-large", yaml_run("memory.yaml", set_path(
        "simulation", value={"dt_control": 1.0e-5, "dt_plant": 1.0e-6}), duration="86400"),
      2, "86400", "MB", absent=("out",), timeout=QUICK),
]

TRAJECTORIES = [
    C("traj-late-start-check", traj("check", "late.csv", LATE_CSV), 0,
      stdout=("t = 10 s", "rebased")),
    C("traj-late-start-run", traj("run", "late_run.csv", LATE_CSV), 0,
      stdout=("t = 10 s", "rebased"), verify=_late_start_run_samples),
    C("traj-late-start-task-file", _late_task_file, 0, stdout=("t = 10 s", "rebased")),
    C("traj-semicolon-check", traj("check", "semicolon.csv", JOINT_CSV.replace(",", ";")), 2,
      "semicolon.csv", "';'"),
    C("traj-semicolon-run", traj("run", "semicolon_run.csv", JOINT_CSV.replace(",", ";")), 2,
      "semicolon_run.csv", "';'", absent=("out",)),
    C("traj-tab-separated", traj("check", "tabs.csv", JOINT_CSV.replace(",", "\t")), 2,
      "tabs.csv", "tab"),
    C("traj-nan", traj("check", "nan.csv", JOINT_CSV.replace("0.3,0.5", "nan,0.5")), 2,
      "nan.csv", "hip", "nan"),
    C("traj-nan-run", traj("run", "nan_run.csv", JOINT_CSV.replace("0.4,-0.1", "inf,-0.1")),
      2, "nan_run.csv", "knee", absent=("out",)),
    C("traj-time-backwards", traj("check", "backwards.csv", JOINT_CSV.replace("1.0,", "0.4,")),
      2, "backwards.csv", "row 3"),
    C("traj-time-repeated", traj("check", "repeated.csv", JOINT_CSV.replace("1.0,", "0.5,")),
      2, "repeated.csv", "row 3"),
    C("traj-missing-joint-column", traj("check", "two_joints.csv",
                                        "t,hip,knee\n0,0.1,0.2\n0.5,0.3,0.5\n1,0.2,0.4\n"), 2,
      "two_joints.csv", "ankle"),
    C("traj-short-row", traj("check", "short_row.csv", JOINT_CSV.replace(",-0.1", "")), 2,
      "short_row.csv", "row 3"),
    C("traj-outside-limits", traj("check", "limits.csv", JOINT_CSV.replace("0.5,0.1", "3.0,0.1")),
      2, "limits.csv", "knee"),
    C("traj-empty", traj("check", "empty.csv", ""), 2, "empty.csv"),
    C("traj-header-only", traj("check", "header.csv", "t,hip,knee,ankle\n"), 2, "header.csv"),
    C("traj-binary", traj("check", "binary.csv", bytes(range(256)) * 4), 2, "binary.csv"),
    C("traj-binary-run", traj("run", "binary_run.csv", b"\x89PNG\r\n\x1a\n" + bytes(200)), 2,
      "binary_run.csv", absent=("out",)),
    C("traj-missing-file", traj("check", "nowhere.csv", None), 2, "nowhere.csv"),
]

VIEW = [
    C("view-missing-file", fixed("view", "nowhere.npz"), 2, "nowhere.npz"),
    C("view-not-a-zip", view(lambda d: write_text(d, "notzip.npz", "hello\n")), 2,
      "notzip.npz"),
    C("view-meta-is-a-list", view(lambda d: savez(
        d, "meta_list.npz", __meta__=np.array("[1, 2]"), t=np.zeros(3),
        theta=np.zeros((3, 3)))), 2, "meta_list.npz", "list"),
    C("view-meta-missing", view(lambda d: savez(d, "no_meta.npz", t=np.zeros(3),
                                                theta=np.zeros((3, 3)))), 2, "no_meta.npz",
      "metadata"),
    C("view-meta-not-json", view(lambda d: savez(
        d, "bad_meta.npz", __meta__=np.array("{not json"), t=np.zeros(3),
        theta=np.zeros((3, 3)))), 2, "bad_meta.npz"),
    C("view-no-theta", view(lambda d: savez(d, "no_theta.npz", __meta__=np.array("{}"),
                                            t=np.zeros(3))), 2, "no_theta.npz", "theta"),
    C("view-a-folder", lambda d: ["view", str(_mkdir(d / "folder.npz"))], 2,
      "folder.npz"),
    # a result that cannot be shown is refused before the viewer starts (a viewer that
    # started would play until the case's timeout)
    C("view-theta-all-nan-h5", view(_saved_result("nan.h5", t=T5, theta=np.full(
        (5, 3), np.nan))), 2, "nan.h5", "theta", "not finite"),
    C("view-theta-all-nan-npz", view(_saved_result("nan.npz", t=T5, theta=np.full(
        (5, 3), np.nan))), 2, "nan.npz", "theta", "not finite"),
    C("view-theta-one-nan-npz", view(_saved_result("one_nan.npz", t=T5, theta=np.where(
        np.arange(5)[:, None] == 3, np.nan, 0.1 * np.ones((5, 3))))), 2, "one_nan.npz",
      "theta", "t = 0.3 s"),
    C("view-t-inf-npz", view(_saved_result("t_inf.npz", t=np.array(
        [0.0, 0.1, np.inf, 0.3, 0.4]), theta=np.zeros((5, 3)))), 2, "t_inf.npz",
      "'t'", "sample 2"),
    C("view-no-frames-npz", view(_saved_result("empty.npz", t=np.zeros(0),
                                               theta=np.zeros((0, 3)))), 2, "empty.npz",
      "no samples"),
    C("view-no-frames-h5", view(_saved_result("empty.h5", t=np.zeros(0),
                                              theta=np.zeros((0, 3)))), 2, "empty.h5",),
    C("view-theta-wrong-shape-h5", view(_saved_result("shape.h5", t=T5, theta=np.zeros(
        (5, 2)))), 2, "shape.h5", "'theta'", "(5, 2)", "(5, 3)"),
    C("view-theta-wrong-shape-npz", view(_saved_result("shape.npz", t=T5, theta=np.zeros(
        (4, 3)))), 2, "shape.npz", "'theta'", "(4, 3)", "(5, 3)"),
    C("view-attach-wrong-shape-npz", view(_saved_result(
        "attach.npz", t=T5, theta=np.zeros((5, 3)), attach=np.zeros((5, 3, 3)))), 2,
      "attach.npz", "'attach'"),
    # the mesh the scene would load is missing: one line naming the URDF and the file
    C("view-missing-mesh", _mesh_result, 2, "mesh_view.urdf", "missing.stl"),
]

OUTPUT = [
    C("out-foreign-file", _foreign_out, 2, "--out", "notes.txt",
      verify=_untouched(("out/notes.txt", "my notes\n"))),
    C("out-foreign-file-beside-earlier-run", _foreign_beside_run, 2, "--out", "notes.txt",
      verify=_untouched(("out/notes.txt", "my notes\n"))),
    C("out-manifest-lists-outside-files", _manifest_escape, 0,
      verify=_untouched(("victim.txt", "keep me\n"))),
    C("out-is-a-file", _out_is_file, 2, "--out", verify=both_checks(
        _untouched(("out", "a file\n")), _before_the_work)),
    # every output option of every command is checked before the work, in one line
    C("out-check-json-is-a-folder", lambda d: check_args("--json", str(_mkdir(d / "rep"))),
      2, "--json", "rep", "folder", verify=_before_the_work),
    C("out-check-json-folder-missing", fixed(*check_args("--json", "nowhere/r.json")), 2,
      "--json", "nowhere/r.json", absent=("nowhere",), verify=_before_the_work),
    C("out-check-json-under-a-file", lambda d: check_args("--json", f"{_file(d)}/r.json"),
      2, "--json", "a_file/r.json", verify=_before_the_work),
    C("out-run-under-a-file", lambda d: run_args(out=f"{_file(d)}/out"), 2, "--out",
      "a_file/out", verify=both_checks(_untouched(("a_file", "a file\n")),
                                       _before_the_work)),
    C("out-patient-o-is-a-folder", lambda d: ["patient", "--height", "1.7", "--mass", "70",
                                              "--sex", "male", "-o", str(_mkdir(
                                                  d / "p.urdf"))], 2, "-o", "p.urdf",
      verify=_before_the_work),
    C("out-design-o-is-a-folder", lambda d: ["design", "-o", str(_mkdir(d / "c.yaml")),
                                             "--time-limit", "1"], 2, "-o", "c.yaml",
      verify=_before_the_work),
    C("out-design-o-folder-missing", fixed("design", "-o", "nowhere/c.yaml",
                                           "--time-limit", "1"), 2, "-o", "nowhere/c.yaml",
      absent=("nowhere",), verify=_before_the_work),
    C("out-workspace-out-is-a-file", lambda d: ["workspace", "--joints", "hip,knee",
                                                "--out", _file(d)], 2, "--out", "a_file",
      verify=both_checks(_untouched(("a_file", "a file\n")), _before_the_work),),
    C("out-sweep-out-is-a-file", lambda d: [*sweep_args()[:-1], _file(d)], 2, "--out",
      "a_file", verify=both_checks(_untouched(("a_file", "a file\n")), _before_the_work),),
    C("out-sweep-resume-foreign-csv", _foreign_sweep_csv, 2, "--resume", "sweep.csv",
      verify=_untouched(("out/sweep.csv", "name,score\nalice,3\n"))),
]

DIVERGENCE = [
    # a plant that would diverge is refused before the run (the detector itself is
    # tested elsewhere): a stiff cable at the file's step, a step beyond the range, a
    # massless foot
    C("div-stiff-cable-refused-before-run", yaml_run("div_stiff.yaml", both(
        every_cable("cable", "stiffness", 1.0e9),
        set_path("simulation", value={"dt_plant": 0.0005, "dt_control": 0.001}))), 2,
      "dt_plant", "stable", absent=("out",)),
    C("div-step-at-range-limit-refused", yaml_run("div_step.yaml", set_path(
        "simulation", value={"dt_plant": 0.01, "dt_control": 0.01})), 2, "dt_plant",
      absent=("out",)),
    C("div-massless-foot-refused", urdf_case("run", "div_foot.urdf", in_link(
        "foot", MASS, '<mass value="0"/>')), 2, "div_foot.urdf", "link[foot]",
      absent=("out",)),
]

CLASSES = {"yaml": YAML, "urdf": URDF_CASES, "opt": OPTIONS, "pre": PREFLIGHT,
           "traj": TRAJECTORIES, "view": VIEW, "out": OUTPUT, "div": DIVERGENCE}
CASES = [c for cases in CLASSES.values() for c in cases]
assert len({c.id for c in CASES}) == len(CASES), "duplicate case ids"
assert all(c.id.split("-")[0] in CLASSES for c in CASES)


# --------------------------------------------------------------------------------------
# What was written: no NaN
# --------------------------------------------------------------------------------------
def _strict_json(path: Path) -> Any:
    def refuse(token: str) -> Any:
        raise AssertionError(f"{path}: {token} written (not JSON)")
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def _finite_tree(value: Any, where: str) -> None:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        assert math.isfinite(value), f"{where} = {value}"
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite_tree(v, f"{where}[{i}]")
    elif isinstance(value, dict):
        for k, v in value.items():
            _finite_tree(v, f"{where}.{k}")


def _finite_csv(path: Path, *, all_numeric: bool) -> None:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows, f"{path} is empty"
    header = rows[0]
    for i, row in enumerate(rows[1:], 2):
        assert len(row) == len(header), f"{path} line {i}: {len(row)} fields, header " \
            f"{len(header)}"
        for name, cell in zip(header, row):
            try:
                v = float(cell)
            except ValueError:
                assert not all_numeric, f"{path} line {i}: {name} = {cell!r}"
                continue
            assert math.isfinite(v), f"{path} line {i}: {name} = {cell}"


def assert_nothing_nan_written(folder: Path) -> None:
    """Every output under ``folder``: finite, strict JSON, ``diverged`` in summaries."""
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or INPUTS in path.relative_to(folder).parts[:1]:
            continue
        if path.name == "summary.json" or path.name.startswith("summary_all") or \
                path.name in ("manifest.json", "report.json"):
            data = _strict_json(path)
            _finite_tree(data, str(path))
            if path.name == "summary.json":
                assert "diverged" in data, f"{path} has no 'diverged'"
        elif path.name == "result.csv":
            _finite_csv(path, all_numeric=True)
        elif path.name == "sweep.csv":
            _finite_csv(path, all_numeric=False)
        elif path.suffix == ".h5":
            res = Result.load(path)
            for k in res.arrays:
                a = res.arrays[k]
                if a.dtype.kind in "fc":
                    assert np.all(np.isfinite(a)), f"{path}: {k} holds NaN or inf"
        elif path.name == "result.npz":
            with np.load(path, allow_pickle=False) as z:
                for k in z.files:
                    a = z[k]
                    if a.dtype.kind in "fc":
                        assert np.all(np.isfinite(a)), f"{path}: {k} holds NaN or inf"


def assert_outcome(case: Case, folder: Path, args: Sequence[str],
                   res: subprocess.CompletedProcess[str]) -> None:
    cmd = command(args)
    err = res.stderr
    ok = case.status if isinstance(case.status, tuple) else (case.status,)
    assert res.returncode in ok, (f"{cmd}: exit status {res.returncode}, expected "
                                  f"{case.status}; stderr: {err[-2000:]!r}")
    assert "Traceback" not in err and "Traceback" not in res.stdout, f"{cmd}: {err!r}"
    if res.returncode != 0:
        assert err.endswith("\n") and err.count("\n") == 1 and err.strip(), \
            f"{cmd}: stderr is not one line: {err[:2000]!r}"
        assert len(err) <= MAX_STDERR, f"{cmd}: a {len(err)}-character line"
        for name in case.names:
            assert name in err, f"{cmd}: {name!r} not named in {err!r}"
    for text in case.stdout:
        assert text in res.stdout, f"{cmd}: {text!r} not in stdout {res.stdout[-2000:]!r}"
    for rel in case.absent:
        assert not (folder / rel).exists(), f"{cmd}: {rel} was written"
    assert_nothing_nan_written(folder)
    if case.verify is not None:
        case.verify(folder, res)


# --------------------------------------------------------------------------------------
# The table cases, started together
# --------------------------------------------------------------------------------------
@dataclass
class Outcome:
    folder: Path
    args: list[str]
    result: subprocess.CompletedProcess[str] | None = None
    timed_out: bool = False


def _execute(case: Case, folder: Path) -> Outcome:
    args = case.build(folder)
    out = Outcome(folder, args)
    try:
        out.result = mbcdr(args, folder, case.timeout)
    except subprocess.TimeoutExpired:
        out.timed_out = True
    return out


@pytest.fixture(scope="module")
def launched(request: pytest.FixtureRequest,
             tmp_path_factory: pytest.TempPathFactory) -> Any:
    """Start every selected table case on a thread pool; ``{id: Future[Outcome]}``."""
    selected = [item.callspec.params["case"] for item in request.session.items
                if getattr(item, "callspec", None) is not None
                and item.module is sys.modules[__name__]
                and isinstance(item.callspec.params.get("case"), Case)]
    pool = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="mbcdr-case")
    futures: dict[str, Future[Outcome]] = {}
    for case in selected:
        folder = tmp_path_factory.mktemp(case.id, numbered=True)
        futures[case.id] = pool.submit(_execute, case, folder)
    yield futures
    pool.shutdown(wait=True, cancel_futures=True)


def _param(case: Case) -> Any:
    marks = [pytest.mark.xfail(strict=True, reason=case.xfail)] if case.xfail else []
    return pytest.param(case, id=case.id, marks=marks)


@pytest.mark.slow
# one xdist worker runs the whole table (make test: --dist loadgroup): the fixture that
# launches every case would otherwise run the table once on each worker
@pytest.mark.xdist_group("robustness-table")
@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_case(case: Case, launched: dict[str, Future[Outcome]]) -> None:
    outcome = launched[case.id].result()
    if outcome.timed_out:
        pytest.fail(f"{command(outcome.args)}: no answer within {case.timeout:g} s")
    assert outcome.result is not None
    assert_outcome(case, outcome.folder, outcome.args, outcome.result)


# --------------------------------------------------------------------------------------
# Data loss and stale output: an earlier run in --out
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rerun(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list, list]:
    """A full run (figures, playback) into out/, then a run with neither into it."""
    folder = tmp_path_factory.mktemp("out-rerun")
    first = ["run", "--duration", "0.2", "--quiet", "--out", "out"]
    second = run_args()
    for args in (first, second):
        res = mbcdr(args, folder)
        assert res.returncode == 0, f"{command(args)}: {res.returncode}: {res.stderr!r}"
    return folder, first, second


def _listing(out: Path) -> tuple[set[str], set[str]]:
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    dirs = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_dir()}
    return files, dirs


def _manifest_files(out: Path) -> set[str]:
    manifest = _strict_json(out / "manifest.json")
    return {str(f["path"]) for f in manifest["files"]}


@pytest.mark.slow
@pytest.mark.xdist_group("robustness-rerun")   # one worker makes the rerun fixture
def test_out_rerun_leaves_exactly_the_manifest_files(rerun: tuple[Path, list, list]) -> None:
    folder, _, second = rerun
    out = folder / "out"
    files, _ = _listing(out)
    listed = _manifest_files(out)
    assert files - {"manifest.json"} == listed, (
        f"{command(second)}: stale {sorted(files - listed - {'manifest.json'})}, "
        f"missing {sorted(listed - files)}")
    assert "playback.html" not in files and not any(f.startswith("figures/") for f in files)
    assert_nothing_nan_written(folder)


@pytest.mark.slow
@pytest.mark.xdist_group("robustness-rerun")   # one worker makes the rerun fixture
def test_out_rerun_leaves_no_stale_folder(rerun: tuple[Path, list, list]) -> None:
    folder, _, second = rerun
    out = folder / "out"
    _, dirs = _listing(out)
    needed = {parent.as_posix() for f in _manifest_files(out)
              for parent in Path(f).parents if parent.as_posix() != "."}
    assert dirs == needed, f"{command(second)}: stale folders {sorted(dirs - needed)}"


# --------------------------------------------------------------------------------------
# Data loss: an interrupted sweep keeps its rows, --resume completes them
# --------------------------------------------------------------------------------------
HEIGHTS = ("1.6", "1.7", "1.8")


def _sweep_rows(path: Path) -> list[dict[str, str]]:
    return _csv_rows(path) if path.is_file() else []


def _key(row: dict[str, str]) -> tuple[float, float, str]:
    return float(row["height_m"]), float(row["mass_kg"]), row["sex"]


class _Writes:
    """What Linux reports written in one folder (inotify): :meth:`wait` blocks until a
    file there is created, written, closed or renamed, instead of polling on a clock."""

    MASK = 0x2 | 0x8 | 0x80 | 0x100  # IN_MODIFY | IN_CLOSE_WRITE | IN_MOVED_TO | IN_CREATE

    def __init__(self, folder: Path) -> None:
        import ctypes
        import ctypes.util

        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            self.fd = libc.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
        except (OSError, AttributeError):
            self.fd = -1
        if self.fd < 0:
            pytest.skip("needs Linux's inotify to see the sweep's rows as they are written")
        if libc.inotify_add_watch(self.fd, os.fsencode(folder), self.MASK) < 0:
            os.close(self.fd)
            raise OSError(ctypes.get_errno(), f"inotify_add_watch {folder}")

    def wait(self, timeout: float, *also: Any) -> bool:
        """Block until the folder changes or one of ``also`` (files) is readable; False
        after ``timeout`` [s] without either."""
        ready, _, _ = select.select([self.fd, *also], [], [], max(0.0, timeout))
        if self.fd in ready:
            try:
                while os.read(self.fd, 4096):
                    pass
            except BlockingIOError:
                pass
        return bool(ready)

    def close(self) -> None:
        os.close(self.fd)


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_out_interrupted_sweep_keeps_rows_and_resumes(tmp_path: Path, jobs: str) -> None:
    args = ["sweep", "--heights", ",".join(HEIGHTS), "--masses", "70", "--sexes", "male",
            "--duration", "0.2", "--jobs", jobs, "--quiet", "--out", "D"]
    csv_path = tmp_path / "D" / "sweep.csv"
    csv_path.parent.mkdir()
    writes = _Writes(csv_path.parent)
    # Ctrl-C as from a terminal: a shell that starts the suite in the background leaves
    # SIGINT ignored, and a child would inherit that (a Python handler is reset to the
    # default on exec, an ignored signal stays ignored)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "mbcdr_pin.cli", *args],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                encoding="utf-8", errors="replace", cwd=tmp_path,
                                env=_env())
    finally:
        signal.signal(signal.SIGINT, before)
    try:
        deadline = time.monotonic() + TIMEOUT  # the wait's bound; communicate's below
        seen: list[dict[str, str]] = []
        # each change of the folder, or the sweep's end (its stdout closes): read the rows
        while not seen and proc.poll() is None and \
                writes.wait(deadline - time.monotonic(), proc.stdout):
            try:
                seen = _sweep_rows(csv_path)
            # a row being written; TypeError: the header arrived between csv's read of
            # the (then empty) header and its first row
            except (OSError, ValueError, KeyError, TypeError):
                seen = []
        running = proc.poll() is None
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        writes.close()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert running and seen, f"{command(args)}: no row was flushed while it ran"
    assert proc.returncode == 130, f"{command(args)}: status {proc.returncode}: {err!r}"
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err, err
    kept = _sweep_rows(csv_path)
    assert len(kept) < len(HEIGHTS), f"{command(args)}: Ctrl-C did not stop the sweep"
    assert {_key(r) for r in seen} <= {_key(r) for r in kept}, "finished rows were lost"
    assert_nothing_nan_written(tmp_path)

    resume = [*args, "--resume"]
    res = mbcdr(resume, tmp_path)
    rows = _sweep_rows(csv_path)
    failing = [r for r in rows if r["passed"] != "True"]
    assert res.returncode == (1 if failing else 0), f"{command(resume)}: {res.stderr!r}"
    assert "Traceback" not in res.stderr
    if res.returncode:
        assert res.stderr.count("\n") == 1, res.stderr
    assert "resume:" in res.stdout
    keys = [_key(r) for r in rows]
    assert len(keys) == len(set(keys)) == len(HEIGHTS), f"rows {keys}"
    assert {k[0] for k in keys} == {float(h) for h in HEIGHTS}
    done = {_key(r): r for r in kept}
    for r in rows:  # the rows kept were not run again
        if _key(r) in done:
            assert r == done[_key(r)]
    assert_nothing_nan_written(tmp_path)


# --------------------------------------------------------------------------------------
# One writer per output folder: a second run (or sweep) into a busy --out
# --------------------------------------------------------------------------------------
class _HeldLock:
    """The lock a run holds on ``FOLDER/.lock``, taken by the test process itself (so the
    second command meets a busy folder deterministically, with no race and no sleep)."""

    def __init__(self, folder: Path) -> None:
        import fcntl

        folder.mkdir(exist_ok=True)
        self.fd = os.open(folder / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def release(self) -> None:
        os.close(self.fd)


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="the folder lock is POSIX flock")
@pytest.mark.parametrize("args", [run_args(), sweep_args()], ids=["run", "sweep"])
def test_out_busy_folder_refused_at_once(tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "out"
    earlier = run_args()
    res = mbcdr(earlier, tmp_path)  # an earlier run's files, which must stay as they are
    assert res.returncode == 0, f"{command(earlier)}: {res.stderr!r}"
    assert not (out / ".lock").exists(), "a finished run left its lock file"
    before = _tree(out)
    lock = _HeldLock(out)
    try:
        busy = mbcdr(args, tmp_path, timeout=TIMEOUT)
        after = _tree(out)
    finally:
        lock.release()
    assert busy.returncode == 2, f"{command(args)}: {busy.returncode}: {busy.stderr!r}"
    assert busy.stderr.count("\n") == 1 and "Traceback" not in busy.stderr, busy.stderr
    assert f"another run is writing to {out.name}" in busy.stderr, busy.stderr
    assert busy.stdout == "", f"{command(args)} did work before the refusal"
    assert {k: v for k, v in after.items() if k != ".lock"} == before, \
        f"{command(args)} changed the folder it was refused"
    # the lock gone (its holder ended; its file may stay, as after a crash): accepted,
    # and the lock file is removed when the command finishes
    again = mbcdr(args, tmp_path)
    assert again.returncode in (0, 1), f"{command(args)}: {again.stderr!r}"
    assert not (out / ".lock").exists(), f"{command(args)} left its lock file"
    assert_nothing_nan_written(tmp_path)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes through the permission bits")
def test_out_unwritable_folder_refused_before_the_work(tmp_path: Path) -> None:
    locked = _mkdir(tmp_path / "locked")
    locked.chmod(0o500)
    try:
        for args, flag in ((check_args("--json", "locked/r.json"), "--json"),
                           (run_args(out="locked/out"), "--out"),
                           (["patient", "--height", "1.7", "--mass", "70", "--sex", "male",
                             "-o", "locked/p.urdf"], "-o")):
            res = mbcdr(args, tmp_path)
            assert res.returncode == 2, f"{command(args)}: {res.returncode} {res.stderr!r}"
            assert res.stderr.count("\n") == 1 and flag in res.stderr and \
                "not writable" in res.stderr, res.stderr
            assert res.stdout == "" and not any(locked.iterdir())
    finally:
        locked.chmod(0o700)
