"""Shared timing helper for the benchmark scripts (median of repeated calls)."""

from __future__ import annotations

import time
from collections.abc import Callable
from statistics import median


def median_us(fn: Callable[[], object], *, number: int = 2000, repeat: int = 7) -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls [us]."""
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter_ns() - t0) / number / 1e3)
    return median(runs)


def pop_markdown(argv: list[str]) -> tuple[str | None, list[str]]:
    """Take ``--markdown PATH`` out of ``argv``: (PATH or None, the other arguments)."""
    rest, path, i = [], None, 0
    while i < len(argv):
        if argv[i] == "--markdown" and i + 1 < len(argv):
            path, i = argv[i + 1], i + 2
        elif argv[i].startswith("--markdown="):
            path, i = argv[i].split("=", 1)[1], i + 1
        else:
            rest.append(argv[i])
            i += 1
    return path, rest


def _cell(value: object) -> str:
    if isinstance(value, float):
        text = f"{value:.4g}"
    elif isinstance(value, (list, tuple)):
        text = ", ".join(_cell(v) for v in value)
    else:
        text = str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def _flat(result: dict, prefix: str = "") -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = []
    for key, value in result.items():
        if isinstance(value, dict):
            out += _flat(value, f"{prefix}{key}.")
        else:
            out.append((f"{prefix}{key}", value))
    return out


def markdown_table(result: dict, script: str) -> str:
    """A Markdown table of a benchmark's JSON result, with how and where it was measured.

    A list of dicts (``rows``, ``runs``) becomes a table of its own, one row per dict;
    every other key is one row ``key | value`` (nested dicts by dotted keys).
    """
    import os
    import platform
    import sys

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    head = (f"Written by `python {script} --markdown PATH` (Python "
            f"{platform.python_version()}, {os.cpu_count()} CPUs, load {load:.1f} at the "
            f"start of the write; `{' '.join(sys.argv[1:]) or 'defaults'}`). The machine is "
            "shared and noisy: compare ratios from one run.\n\n")
    parts = [head]
    tables = [k for k, v in result.items() if isinstance(v, list) and v
              and all(isinstance(r, dict) for r in v)]
    for key in tables:
        rows = result[key]
        cols = list(dict.fromkeys(k for r in rows for k in r))
        parts.append(f"`{key}`:\n\n| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        parts += ["| " + " | ".join(_cell(r.get(c, "")) for c in cols) + " |\n" for r in rows]
        parts.append("\n")
    other = [(k, v) for k, v in _flat(result) if k not in tables]
    if other:
        parts.append("| figure | value |\n|---|---|\n")
        parts += [f"| `{k}` | {_cell(v)} |\n" for k, v in other]
    return "".join(parts)


def write_markdown(path: str | None, result: dict, script: str) -> None:
    """Write :func:`markdown_table` to ``path`` (nothing when ``path`` is None)."""
    if path is None:
        return
    from pathlib import Path

    Path(path).write_text(markdown_table(result, script), encoding="utf-8")


#: ``--markdown PATH`` of the running script (:func:`take_markdown_option`).
MARKDOWN: str | None = None


def take_markdown_option() -> None:
    """Take ``--markdown PATH`` out of ``sys.argv`` before the script parses it."""
    import sys

    global MARKDOWN
    MARKDOWN, sys.argv[1:] = pop_markdown(sys.argv[1:])


def dumps(result: dict, **kwargs: object) -> str:
    """``json.dumps(result)``; with ``--markdown PATH``, also writes the table there."""
    import json
    import sys
    from pathlib import Path

    write_markdown(MARKDOWN, result, f"benchmarks/{Path(sys.argv[0]).name}")
    return json.dumps(result, **kwargs)  # type: ignore[arg-type]
