"""The package's import graph: no circle anywhere, and the layer contracts of
pyproject.toml kept (import-linter, as ``make lint`` runs it)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

grimp = pytest.importorskip("grimp")


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph.modules):
        if v not in index:
            visit(v)
    return out


def test_a_circle_is_found():
    """The finder itself, on a graph with one circle of three and a tail."""
    g = grimp.ImportGraph()
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")):
        g.add_import(importer=a, imported=b)
    assert _cycles(g) == [["p.a", "p.b", "p.c"]]


def test_the_package_has_no_import_circle():
    sys.path.insert(0, str(ROOT))   # this checkout's package, not an installed one
    graph = grimp.build_graph("mbcdr_pin", exclude_type_checking_imports=True,
                              cache_dir=None)
    assert _cycles(graph) == []


@pytest.mark.slow
def test_the_layer_contracts_are_kept():
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        pytest.skip("lint-imports is not installed (the test extra)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    run = subprocess.run([str(exe), "--no-cache"], cwd=ROOT, capture_output=True,
                         text=True, env=env)
    assert run.returncode == 0, run.stdout[-2000:]
    assert "0 broken" in run.stdout
