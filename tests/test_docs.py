"""The documentation runs and names only what exists.

* Every fenced ``python`` block of ``README.md`` and of the docs pages runs as written:
  the blocks of one file in order, in one namespace, from the repository root, in a fresh
  interpreter. A failure names the file, the line of the block and the error.
* Every module, class, function, command, command-line flag and repository file that the
  README, the docs pages (tutorials included), ``mbcdr --help`` (every command's) and the
  comments of the shipped ``urdf/*.urdf``, ``urdf/*.yaml`` and ``cables.yaml`` name exists:
  a module imports, a dotted name resolves, ``mbcdr X`` is a command, ``--flag`` is one of
  that command's options (or of the scripts in ``benchmarks/`` and ``demos/``), a path is
  a file or folder of the repository. A stale name fails with where it was found.

``make docs`` (Sphinx with warnings as errors, the tutorials executed) is run by CI, not
here.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import io
import json
import os
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def doc_pages() -> list[Path]:
    """README.md and the docs' Markdown sources (not the built or generated files)."""
    pages = [ROOT / "README.md"]
    for p in sorted(DOCS.rglob("*.md")):
        rel = p.relative_to(DOCS).parts
        if rel[0] in ("_build", "_generated") or ".ipynb_checkpoints" in rel:
            continue
        pages.append(p)
    return pages


def rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


# --------------------------------------------------------------------------------------
# Fenced code
# --------------------------------------------------------------------------------------
_FENCE = re.compile(r"^(?P<indent> *)(?P<fence>`{3,}|~{3,})(?P<info>[^\n`]*)$")


def fenced_blocks(text: str) -> list[tuple[int, str, str]]:
    """(first line of the code, info string, code) of every fenced block."""
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, info, indent = m.group("fence"), m.group("info").strip(), len(m.group("indent"))
        body = []
        j = i + 1
        while j < len(lines) and not (lines[j].strip().startswith(fence) and
                                       lines[j].strip().strip(fence[0]) == ""):
            body.append(lines[j][indent:] if lines[j][:indent].strip() == "" else lines[j])
            j += 1
        out.append((i + 2, info, "\n".join(body)))
        i = j + 1
    return out


def python_blocks(page: Path) -> list[tuple[int, str]]:
    return [(line, code) for line, info, code in fenced_blocks(page.read_text("utf-8"))
            if info.split()[:1] in (["python"], ["py"], ["python3"])]


_RUNNER = r"""
import json, sys, traceback
blocks = json.loads(sys.stdin.read())
ns = {"__name__": "__docs__"}
for line, code in blocks:
    try:
        exec(compile(code, f"{sys.argv[1]}:{line}", "exec"), ns)
    except BaseException as exc:
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        print(json.dumps({"line": line, "error": last}))
        sys.exit(1)
print(json.dumps({"ok": len(blocks)}))
"""

PAGES_WITH_PYTHON = [p for p in doc_pages() if python_blocks(p)]


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES_WITH_PYTHON, ids=rel)
def test_python_blocks_run_as_written(page: Path) -> None:
    blocks = python_blocks(page)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", _RUNNER, rel(page)], cwd=ROOT, env=env,
                          input=json.dumps(blocks), capture_output=True, text=True,
                          timeout=900)
    report = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else "{}"
    try:
        outcome = json.loads(report)
    except json.JSONDecodeError:
        outcome = {"line": "?", "error": proc.stderr.strip()[-500:]}
    if proc.returncode != 0 or "ok" not in outcome:
        pytest.fail(f"{rel(page)}:{outcome.get('line')}: this Python block does not run as "
                    f"written: {outcome.get('error') or proc.stderr.strip()[-500:]}",
                    pytrace=False)


def test_the_block_finder_finds_blocks() -> None:
    """The README has its Python example, and indented fences are found too."""
    assert python_blocks(ROOT / "README.md")
    text = "x\n  ```python\n  a = 1\n  ```\n```text\nb\n```\n"
    assert fenced_blocks(text) == [(3, "python", "a = 1"), (6, "text", "b")]


# --------------------------------------------------------------------------------------
# What the texts name
# --------------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def parsers() -> dict[str, argparse.ArgumentParser]:
    from mbcdr_pin.cli import build_parser

    top = build_parser()
    subs: dict[str, argparse.ArgumentParser] = {"": top}
    for action in top._actions:
        if isinstance(action, argparse._SubParsersAction):
            subs.update(action.choices)
    return subs


def flags_of(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


@lru_cache(maxsize=1)
def script_flags() -> set[str]:
    """The options of the scripts in benchmarks/ and demos/ (their argparse literals)."""
    out: set[str] = set()
    for p in [*ROOT.glob("benchmarks/*.py"), *ROOT.glob("demos/*.py")]:
        out |= set(re.findall(r"""["'](--[a-z][a-z0-9-]*)""", p.read_text("utf-8")))
    return out


#: Options of other tools that the pages name: Chromium's (the screenshot recipe) and
#: Dask's worker.
OTHER_TOOLS_FLAGS = {"--headless", "--no-sandbox", "--disable-gpu", "--use-angle",
                     "--enable-unsafe-swiftshader", "--window-size", "--virtual-time-budget",
                     "--screenshot", "--nthreads"}


def help_texts() -> list[tuple[str, str]]:
    out = []
    for name, p in parsers().items():
        out.append((f"mbcdr {name} --help".replace("  ", " "), p.format_help()))
    return out


def shipped_comments() -> list[tuple[str, str]]:
    """The comments of the shipped URDFs (``<!-- -->``) and YAML files (``#``)."""
    out = []
    for p in sorted(ROOT.glob("urdf/*.urdf")):
        out += [(rel(p), c) for c in re.findall(r"<!--(.*?)-->", p.read_text("utf-8"), re.S)]
    for p in [*sorted(ROOT.glob("urdf/*.yaml")), ROOT / "cables.yaml"]:
        text = "\n".join(line.split("#", 1)[1] for line in p.read_text("utf-8").splitlines()
                         if "#" in line)
        out.append((rel(p), text))
    return out


def code_spans(text: str, *, fenced: bool = True) -> list[str]:
    """Inline code, and the lines of fenced blocks (where names are written as code)."""
    spans = []
    no_fences = text
    for _, _, code in fenced_blocks(text):
        if fenced:
            spans += code.splitlines()
        no_fences = no_fences.replace(code, "")
    spans += [m.group(2).strip() for m in re.finditer(r"(`+)(.+?)\1", no_fences)]
    return spans


_PATH = re.compile(r"(?<![\w./-])((?:mbcdr_pin|docs|tests|urdf|benchmarks|demos|\.ci)/"
                   r"[\w./-]*[\w/])|(?<![\w./-])(cables\.yaml|pyproject\.toml|Makefile|"
                   r"CHANGELOG\.md|README\.md)(?![\w.])")
_DOTTED = re.compile(r"(?<![\w.])(mbcdr_pin(?:\.\w+)+)")
_COMMAND = re.compile(r"(?:^|[\s`$(/])mbcdr ([a-z][\w-]*)")
_TEST_ID = re.compile(r"(?:tests/)?(test_\w+\.py)::(\w+)")
_FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")
#: Paths that name outputs (written by a command), not files of the repository.
_OUTPUTS = ("docs/_build", "docs/_generated", "docs/tables/")


def named_paths(text: str) -> set[str]:
    out = set()
    for m in _PATH.finditer(text):
        if text[m.end():m.end() + 1] == "*":   # a glob: benchmarks/bench_*.py
            continue
        p = (m.group(1) or m.group(2)).rstrip(".")
        if any(ch in p for ch in "*<{") or re.search(r"[A-Z]{3,}", p.split("/", 1)[-1]) \
                or p.startswith(_OUTPUTS):
            continue
        out.add(p)
    return out


def path_exists(p: str) -> bool:
    return (ROOT / p).exists()


def resolves(dotted: str) -> bool:
    """A module that imports, or an attribute chain from the longest importable module."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return False
        return True
    return False


def stale_names(where: str, text: str, *, code_only: bool = True) -> list[str]:
    """What ``text`` names that does not exist, each as ``where: what``."""
    bad = []
    subs = parsers()
    spans = code_spans(text) if code_only else [text]
    joined = "\n".join(spans)
    for p in sorted(named_paths(joined)):
        if not path_exists(p):
            bad.append(f"{where}: file {p!r} does not exist")
    for file, test in sorted(set(_TEST_ID.findall(joined))):
        path = ROOT / "tests" / file
        if not path.is_file() or not re.search(rf"^\s*def {test}\(", path.read_text("utf-8"),
                                               re.M):
            bad.append(f"{where}: test tests/{file}::{test} does not exist")
    for d in sorted(set(_DOTTED.findall(joined))):
        if not resolves(d):
            bad.append(f"{where}: {d!r} does not import or resolve")
    all_flags = set().union(*(flags_of(p) for p in subs.values()))
    known_elsewhere = script_flags() | OTHER_TOOLS_FLAGS
    for span in spans:
        commands = _COMMAND.findall(span)
        for c in commands:
            if c not in subs and c.upper() != c and c not in ("command",):
                bad.append(f"{where}: 'mbcdr {c}' is not a command")
        mine = [c for c in commands if c in subs]
        own = flags_of(subs[mine[0]]) | flags_of(subs[""]) if len(mine) == 1 else None
        for f in _FLAG.findall(span):
            if own is not None and span.lstrip("$ ").startswith(("mbcdr", ".venv/bin/mbcdr")):
                if f not in own:
                    bad.append(f"{where}: 'mbcdr {mine[0]}' has no option {f} ({span!r})")
            elif f not in all_flags and f not in known_elsewhere:
                bad.append(f"{where}: no command or script has the option {f} ({span!r})")
    return bad


@lru_cache(maxsize=1)
def package_names() -> frozenset[str]:
    """Every class and function defined at the top of a module of the package, and every
    method of those classes."""
    names: set[str] = set()
    for p in (ROOT / "mbcdr_pin").rglob("*.py"):
        tree = ast.parse(p.read_text("utf-8"))
        for node in tree.body:
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                names.add(node.name)
                if isinstance(node, ast.ClassDef):
                    names |= {f"{node.name}.{b.name}" for b in node.body
                              if isinstance(b, (ast.FunctionDef, ast.AnnAssign))
                              for _ in [0] if not isinstance(b, ast.AnnAssign)}
                    names |= {f"{node.name}.{b.target.id}" for b in node.body
                              if isinstance(b, ast.AnnAssign) and isinstance(b.target,
                                                                             ast.Name)}
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return frozenset(names)


#: Names of other projects that the pages quote as code.
OTHER_NAMES = {"SLURMCluster", "LocalCluster", "Executor", "ABA", "CRBA", "Data", "SE3",
               "RKneeAngles", "RHipAngles", "POINT", "Capsule", "CoordinateLimitForce",
               # the C header's (mbcdr_pin/device/mbcdr_protocol.h; tests/test_protocol.py
               # compiles it)
               "mbcdr_crc32"}
_IDENT = re.compile(r"^(?P<name>[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)?)(?P<call>\(.*\))?$")


def stale_identifiers(where: str, text: str) -> list[str]:
    """Code spans that are one CamelCase class (or ``Class.member``) or one call
    ``name(...)``: each must be defined in the package."""
    import builtins

    bad = []
    defined = package_names()
    methods = {n.split(".", 1)[1] for n in defined if "." in n}
    for span in code_spans(text, fenced=False):
        m = _IDENT.match(span.strip())
        if not m:
            continue
        name, call = m.group("name"), m.group("call")
        head = name.split(".")[0]
        camel = head[:1].isupper() and any(c.islower() for c in head) and "_" not in head
        if not (camel or (call and "." not in name)) or head == "mbcdr_pin":
            continue
        if head in OTHER_NAMES or head in dir(builtins):
            continue
        if name not in defined and head not in defined and name not in methods:
            bad.append(f"{where}: {span!r} is not defined in the package")
        elif "." in name and name not in defined and head in defined:
            bad.append(f"{where}: {span!r}: {head} has no member {name.split('.', 1)[1]}")
    return bad


@pytest.mark.slow
def test_docs_name_only_what_exists() -> None:
    bad = []
    for page in doc_pages():
        text = page.read_text("utf-8")
        bad += stale_names(rel(page), text)
        bad += stale_identifiers(rel(page), text)
    assert not bad, "stale names in the docs:\n" + "\n".join(bad)


def test_help_names_only_what_exists() -> None:
    bad = []
    for where, text in help_texts():
        bad += stale_names(where, text, code_only=False)
    assert not bad, "stale names in --help:\n" + "\n".join(bad)


def test_shipped_comments_name_only_what_exists() -> None:
    bad = []
    for where, text in shipped_comments():
        bad += stale_names(where, text, code_only=False)
    assert not bad, "stale names in the shipped files' comments:\n" + "\n".join(bad)


@pytest.mark.slow
def test_the_checks_find_stale_names() -> None:
    """Each kind of stale name is found (the old comment of urdf/lower_limb.urdf among
    them), and live ones pass."""
    old = ("Generated by mbcdr_pin.patient.make_patient_urdf(height=1.75). "
           "regenerate with: python -m mbcdr_pin.patient")
    assert any("mbcdr_pin.patient" in b for b in stale_names("x", old, code_only=False))
    assert stale_names("x", "`mbcdr_pin/nowhere.py` and `docs/nowhere.md`")
    assert stale_names("x", "`mbcdr frobnicate --help`")
    assert stale_names("x", "`mbcdr run --no-such-flag`")
    assert stale_names("x", "`mbcdr check --scenario nominal`")   # run has it, check not
    assert stale_names("x", "`tests/test_docs.py::test_no_such_test`")
    assert stale_identifiers("x", "`NoSuchSolver`") and stale_identifiers("x", "`nowhere()`")
    assert stale_identifiers("x", "`TensionSolver.no_such_method`")
    live = ("`mbcdr run --scenario nominal --out out/x`, `mbcdr_pin/sim/plant.py`, "
            "`mbcdr_pin.model.patient.make_patient_urdf`, `cables.yaml`, `TensionSolver`, "
            "`TensionSolver.solve`, `model_gains(robot, dt)`, "
            "`test_docs.py::test_the_checks_find_stale_names`")
    assert stale_names("x", live) == [] and stale_identifiers("x", live) == []


def test_help_is_what_the_parsers_print() -> None:
    """The --help texts scanned above are what the command prints."""
    from mbcdr_pin.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["run", "--help"])
    assert status == 0
    assert buf.getvalue() == dict(help_texts())["mbcdr run --help"]


# --------------------------------------------------------------------------------------
# The generated references (docs/_ext/mbcdr_docs.py), without a Sphinx build
# --------------------------------------------------------------------------------------
def _generators():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        return importlib.import_module("mbcdr_docs")
    finally:
        sys.path.remove(str(DOCS / "_ext"))


def test_cli_reference_lists_every_command_and_option() -> None:
    text = _generators().cli_reference()
    for name, parser in parsers().items():
        if name:
            assert f"## `mbcdr {name}`" in text
        for flag in flags_of(parser) - {"-h", "--help"}:
            assert f"`{flag}" in text or f", {flag}" in text, (name, flag)


def test_cable_file_reference_knows_what_is_required() -> None:
    """A cable file needs robot, joints and cables, each cable its six keys and the seven
    winch keys; gravity, task and the other sections are optional."""
    text = _generators().cable_file_reference()
    rows = dict(re.findall(r"^\| `(\w+)` \| (required|optional) \|", text, re.M))
    for key in ("robot", "joints", "cables", "name", "anchor", "attachment", "winch",
                "bounds", "cable", "drum_radius", "pitch", "ratio", "inertia", "coulomb",
                "viscous", "torque_max"):
        assert rows.get(key) == "required", key
    for key in ("gravity", "home", "locked", "task", "floor", "end_effector", "roles",
                "controller", "simulation", "scenarios", "safety"):
        assert rows.get(key) == "optional", key


def test_variant_tables_take_the_collection_they_list() -> None:
    """Each table lists what it is given, so that it can be pointed at a registry."""
    gen = _generators()
    assert gen.controllers_table(["pd"]).count("\n") == 3       # header, rule, one row
    from mbcdr_pin.sim.scenarios import SCENARIOS

    one = {"noise": SCENARIOS["noise"]}
    text = gen.scenarios_table(one)
    assert "`noise`" in text and "`nominal`" not in text
    assert gen.summary_keys_table({"k": "a | b"}).splitlines()[-1] == r"| `k` | a \| b |"
