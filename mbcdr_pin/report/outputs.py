"""The output folder of a run: exactly this run's files, written atomically, listed.

Policy (``mbcdr run --out DIR``):

* DIR is created if needed. If it holds an earlier run (its ``manifest.json``), the
  files that manifest lists are removed first, and the folders they leave empty, so
  that no stale figure or playback is left beside the new result. Files that mbcdr did
  not write are never removed: a folder that holds any such file is refused, with
  status 2.
* Every file is written to a temporary name in its folder and renamed into place; the
  result file (``result.h5``) grows under its temporary name while the run goes on. An
  interrupted run's leftover temporary result files (``.result.h5.*``) are removed by
  the next run in the folder.
* ``manifest.json`` is written last; it lists every file of the run (relative paths,
  sizes) and the package version. A folder without it is an interrupted run.
* One run at a time: from :meth:`OutputDir.prepare` to :meth:`OutputDir.finish` the run
  holds the folder's lock (``DIR/.lock``, :mod:`mbcdr_pin.folder_lock`), which the
  kernel drops if the process dies; a second run into DIR is refused at once ("another
  run is writing to DIR"), before it removes anything. The lock file, a dot file like
  the temporary files, is never foreign and is removed when the run finishes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Final

from ..exceptions import RefusedError
from ..files import atomic_write_text
from ..folder_lock import acquire, release
from ..sim.result import Result
from .metrics import episode_events, summarize

__all__ = ["MANIFEST", "RESULT_FILE", "OutputDir", "write_outputs"]

MANIFEST: Final = "manifest.json"
#: The result file of a run, in its folder (:mod:`mbcdr_pin.sim.result_file`).
RESULT_FILE: Final = "result.h5"
#: Names the first release wrote without a manifest, and the result file a run that was
#: interrupted before its manifest leaves (removed as stale).
_LEGACY: Final = ("result.npz", "result.csv", "summary.json", "playback.html", "figures",
                  RESULT_FILE)


class OutputDir:
    """A run's output folder (module docs): :meth:`prepare`, :meth:`add`, :meth:`finish`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files: list[Path] = []

    def prepare(self) -> OutputDir:
        """Create the folder, remove the previous run's files; refuse a foreign folder."""
        out = self.path
        if out.exists() and not out.is_dir():
            raise RefusedError(f"--out {out} is a file, not a folder")
        out.mkdir(parents=True, exist_ok=True)
        acquire(out)  # FolderBusy (status 2) when another run writes here
        manifest = out / MANIFEST
        if manifest.is_file():
            try:
                listed = json.loads(manifest.read_text(encoding="utf-8")).get("files", [])
                stale = {(out / str(f["path"])).resolve() for f in listed
                         if isinstance(f, Mapping) and "path" in f}
            except (ValueError, AttributeError, TypeError):
                stale = set()
            stale.add(manifest.resolve())
            mine = stale
        else:
            mine = set()
            for name in _LEGACY:
                p = out / name
                mine |= {p.resolve()} | ({q.resolve() for q in p.rglob("*")} if p.is_dir()
                                         else set())
        foreign = sorted(str(p.relative_to(out)) for p in out.rglob("*")
                         if p.is_file() and p.resolve() not in mine
                         and not any(part.startswith(".") for part in p.relative_to(out).parts))
        if foreign:
            self.release()
            raise RefusedError(f"--out {out} holds files that are not an earlier run's "
                               f"outputs (e.g. {foreign[0]}); choose an empty or new folder")
        for p in sorted(mine, key=lambda q: len(q.parts), reverse=True):
            _remove(p, out)
        for p in out.rglob(f".{RESULT_FILE}.*"):   # an interrupted run's temporary file
            _remove(p, out)
        _prune_empty(out)
        return self

    def add(self, paths: Path | Iterable[Path]) -> None:
        """Record files written by this run."""
        for p in [paths] if isinstance(paths, Path) else paths:
            self.files.append(Path(p))

    def finish(self, extra: Mapping[str, Any] | None = None) -> Path:
        """Write ``manifest.json`` listing every recorded file (last, atomically)."""
        from .. import __version__

        out = self.path.resolve()
        rows = []
        for p in self.files:
            rp = p.resolve()
            rows.append({"path": str(rp.relative_to(out)), "bytes": rp.stat().st_size})
        body = {"mbcdr_pin": __version__, "files": rows, **(extra or {})}
        path = atomic_write_text(self.path / MANIFEST, json.dumps(body, indent=1) + "\n")
        self.release()
        return path

    def release(self) -> None:
        """Drop the folder's lock (done by :meth:`finish`; the end of the process drops
        it too, if the run stops before)."""
        release(self.path)


def _prune_empty(root: Path) -> None:
    """Remove the empty folders under ``root`` (left by the previous run's files)."""
    for d in sorted((p for p in root.rglob("*") if p.is_dir() and not p.is_symlink()),
                    key=lambda q: len(q.parts), reverse=True):
        try:
            d.rmdir()  # only succeeds when empty
        except OSError:
            pass


def _remove(p: Path, root: Path) -> None:
    """Remove a stale file (or a folder of stale files) under ``root`` only."""
    try:
        p.resolve().relative_to(root.resolve())
    except ValueError:
        return
    if p.is_dir() and not p.is_symlink():
        for child in p.iterdir():
            _remove(child, root)
        try:
            p.rmdir()
        except OSError:
            pass
    elif p.exists() or p.is_symlink():
        p.unlink()


def write_outputs(out_dir: str | Path, result: Result,
                  summary: Mapping[str, Any] | None = None, *,
                  csv_every: int | None = None) -> dict[str, Path]:
    """Write ``result.h5``, ``summary.json`` (and ``events.jsonl`` with a supervisor, and
    ``result.csv`` when asked) into ``out_dir``.

    Each file is written atomically. A Result streamed to ``out_dir/result.h5`` already
    (:func:`~mbcdr_pin.sim.loop.simulate` with ``record_to``) is not written again. The
    folder policy (stale files, the manifest) is :class:`OutputDir`'s, which the command
    line applies around this call.

    Args:
        out_dir: the directory (created if needed).
        result: the run.
        summary: its summary (default: :func:`~mbcdr_pin.report.metrics.summarize` of
            the result). NaN and infinity are written as null.
        csv_every: also export ``result.csv`` with every ``csv_every``-th sample
            (:meth:`~mbcdr_pin.sim.result.Result.to_csv`); None: no CSV.

    Returns:
        The paths written, by kind (``h5``, ``csv``, ``summary``, ``events``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = dict(summarize(result) if summary is None else summary)
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in summary.items()}
    store = out / RESULT_FILE
    streamed = result.path is not None and store.exists() and \
        result.path.resolve() == store.resolve()
    paths = {"h5": store if streamed else result.save(store)}
    if csv_every is not None:
        paths["csv"] = result.to_csv(out / "result.csv", every=csv_every)
    paths["summary"] = atomic_write_text(out / "summary.json",
                                         json.dumps(clean, indent=1, allow_nan=False) + "\n")
    if result.meta.safety is not None or result.meta.controller_events:
        paths["events"] = atomic_write_text(out / "events.jsonl", events_jsonl(result))
    return paths


#: The keys of every line of ``events.jsonl``, in order (``t_end``, ``peak`` and ``unit``
#: are null for an event of one moment; docs/outputs.md lists the kinds).
EVENT_KEYS = ("t", "kind", "source", "detail", "state", "t_end", "peak", "unit")


def _reentry_detail(e: Mapping[str, Any], wall: Any) -> str:
    """One line on a planned re-entry: its planner, duration and margin, the wall time
    its planning took, and why a fallback fell back."""
    margin = e.get("margin_n")
    text = f"{e.get('planner', 'quintic')} re-entry of {float(e['duration_s']):.3f} s, " + \
        ("margin -" if margin is None else f"margin {float(margin):.1f} N")
    if wall is not None:
        text += f", planned in {float(wall):.3f} s of wall time"
    if e.get("fallback"):
        text += f"; fallback to the quintic: {e['fallback']}"
    return text


def events_jsonl(result: Result) -> str:
    """One JSON object per line, in time order (:data:`EVENT_KEYS`): the injected faults
    (kind ``fault:<kind>``, state ``running``), the controller's re-entries (kind
    ``reentry``, source ``controller``: the planner used, and after a fallback to the
    quintic, why), the supervisor's events (its trip, its ``diagnosis``, its state
    changes), and the episodes the logged arrays show
    (:func:`~mbcdr_pin.report.metrics.episode_events`: ``rom_excursion``,
    ``over_t_max``, ``at_rest``)."""
    safety = result.meta.safety or {}
    lines: list[dict[str, Any]] = []
    ctrl = result.meta.controller if isinstance(result.meta.controller, Mapping) else {}
    walls = list(ctrl.get("reentry_plan_wall_s") or [])
    reentries = [e for e in result.meta.controller_events if e.get("kind") == "reentry"]
    for i, e in enumerate(reentries):
        lines.append({"t": float(e["t0_s"]), "kind": "reentry", "source": "controller",
                      "detail": _reentry_detail(e, walls[i] if i < len(walls) else None),
                      "state": "running"})
    for f in result.meta.injected_faults:
        if f.get("injected_s") is None:
            continue
        what = f"{f['kind']}" + (f" of {f['cable']}" if f.get("cable") else "") + \
            (f", size {f['size']:g}" if f.get("size") is not None else "")
        lines.append({"t": float(f["injected_s"]), "kind": f"fault:{f['kind']}",
                      "source": "fault injection", "detail": what, "state": "running"})
    lines += [dict(e) for e in safety.get("events") or []]
    lines += episode_events(result)
    lines = [{k: _finite(e.get(k)) for k in EVENT_KEYS} for e in lines]
    lines.sort(key=lambda e: e["t"])    # stable: a moment's events keep their order
    return "".join(json.dumps(e, allow_nan=False) + "\n" for e in lines)


def _finite(x: Any) -> Any:
    return None if isinstance(x, float) and not math.isfinite(x) else x
