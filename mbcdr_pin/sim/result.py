"""The result of a closed-loop run: arrays over time, kept in a ``.h5`` result file.

A :class:`Result` is the only thing the plots and the viewer read: they never re-run the
physics. Arrays are sampled at the controller ticks. They are held in memory (a dict,
from :func:`~mbcdr_pin.sim.loop.simulate` without ``record_to``) or read from a result
file when asked for (:class:`~mbcdr_pin.sim.result_file.FileArrays`, from
:meth:`Result.load` or a streamed run). Code that must stay within a fixed memory on a
long run reads rows by blocks (:meth:`Result.blocks`, :meth:`Result.read`,
:meth:`Result.take`); ``result.arrays[name]`` reads one field whole.

Files: ``.h5`` (:mod:`mbcdr_pin.sim.result_file`, written by :meth:`Result.save` and by a
streamed run) is the store; the ``.npz`` of earlier releases is still read, and still
written when asked for by name; ``.csv`` is an export (:meth:`Result.to_csv`).
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import ResultError
from ..files import atomic_path
from .fields import FIELDS, SLACK_TENSION, UNITS, field_shape
from .result_file import meta_json
from .run_meta import RunMeta

__all__ = ["FIELDS", "SLACK_TENSION", "UNITS", "Block", "Result", "RunMeta"]

class Block(NamedTuple):
    """Rows [start, stop) of a Result, read with up to ``halo`` rows either side.

    ``data[name]`` holds rows [lo, lo + len) of each field asked for; ``core(name)`` is
    the part [start, stop)."""

    start: int
    stop: int
    lo: int
    data: dict[str, np.ndarray]

    def core(self, name: str) -> np.ndarray:
        return self.data[name][self.start - self.lo:self.stop - self.lo]


@dataclass
class Result:
    """Arrays over time plus metadata (names, bounds, anchors, files, summary).

    Attributes:
        arrays: the fields of :data:`FIELDS` (missing ones may be absent): a dict held in
            memory, or a result file's :class:`~mbcdr_pin.sim.result_file.FileArrays`,
            which reads a field when it is asked for.
        meta: the record of the run (:class:`~mbcdr_pin.sim.run_meta.RunMeta`: names,
            bounds, anchors, files, controller, scenario, timing, faults, safety); a
            mapping given here is read as its JSON form.
    """

    arrays: Mapping[str, np.ndarray]
    meta: RunMeta = field(default_factory=RunMeta)

    def __post_init__(self) -> None:
        if not isinstance(self.meta, RunMeta):
            self.meta = RunMeta.from_dict(self.meta)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def path(self) -> Path | None:
        """The result file the arrays are read from (None: held in memory)."""
        return getattr(self.arrays, "path", None)

    def shape(self, name: str) -> tuple[int, ...]:
        """A field's shape, without reading it from a file."""
        shape = getattr(self.arrays, "shape", None)
        return tuple(shape(name)) if callable(shape) else tuple(np.shape(self.arrays[name]))

    @property
    def n_samples(self) -> int:
        return int(self.shape("t")[0])

    @property
    def duration(self) -> float:
        K = self.n_samples
        if K == 0:
            return 0.0
        t = self.read("t", 0, 1), self.read("t", K - 1, K)
        return float(t[1][0] - t[0][0])

    # ----------------------------------------------------------------------------------
    def read(self, name: str, start: int = 0, stop: int | None = None,
             step: int = 1) -> np.ndarray:
        """Rows [start, stop) of one field, every ``step``-th (reads only those rows of
        a file's chunks)."""
        K = self.shape(name)[0]
        stop = K if stop is None else min(stop, K)
        reader = getattr(self.arrays, "read", None)
        if callable(reader):
            return np.asarray(reader(name, start, stop, step))
        return np.asarray(self.arrays[name][start:stop:step])

    def block_rows(self) -> int:
        """The natural block of :meth:`blocks` [rows]: a file's chunk length, or every row
        for arrays held in memory."""
        rows = getattr(self.arrays, "chunk_rows", None)
        return int(rows) if rows else max(1, self.n_samples)

    def blocks(self, names: Sequence[str], start: int = 0, stop: int | None = None, *,
               size: int | None = None, halo: int = 0) -> Iterator[Block]:
        """Rows [start, stop) of the fields ``names`` in blocks of ``size`` rows (default
        :meth:`block_rows`), each read with ``halo`` rows either side (clipped to the
        run): memory bounded by the block, whatever the run's length."""
        K = self.n_samples
        stop = K if stop is None else min(max(stop, 0), K)
        start = min(max(start, 0), stop)
        size = self.block_rows() if size is None else max(1, int(size))
        names = [nm for nm in names if nm in self.arrays]
        opener = getattr(self.arrays, "open", None)
        handle = opener() if callable(opener) else None
        try:
            for a in range(start, stop, size):
                b = min(stop, a + size)
                lo, hi = max(0, a - halo), min(K, b + halo)
                if handle is not None:
                    data = {nm: np.asarray(handle[nm][lo:hi]) for nm in names}
                else:
                    data = {nm: np.asarray(self.arrays[nm][lo:hi]) for nm in names}
                yield Block(a, b, lo, data)
        finally:
            if handle is not None:
                handle.close()

    def take(self, name: str, index: np.ndarray) -> np.ndarray:
        """The rows of one field at the sorted sample indices ``index`` (reads a file
        block by block: memory bounded by a block and the rows taken)."""
        index = np.asarray(index, dtype=int)
        if self.path is None:
            return np.asarray(self.arrays[name])[index]
        out = np.empty((index.size, *self.shape(name)[1:]),
                       dtype=self.read(name, 0, 1).dtype)
        for blk in self.blocks([name]):
            sel = (index >= blk.start) & (index < blk.stop)
            if sel.any():
                out[sel] = blk.core(name)[index[sel] - blk.start]
        return out

    # ----------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the result file, atomically: ``.h5`` (:mod:`~mbcdr_pin.sim.
        result_file`, chunk by chunk), or ``.npz`` (every array plus the metadata as
        JSON, the earlier format) when the name ends so."""
        path = Path(path)
        if path.suffix == ".npz":
            meta = meta_json(self.meta.to_dict())
            with atomic_path(path, suffix=".npz") as tmp:
                arrays: dict[str, Any] = {"__meta__": np.array(meta),
                                          **{k: self.arrays[k] for k in self.arrays}}
                np.savez_compressed(tmp, **arrays)
            return path
        from .result_file import FileSink

        sink = FileSink(path, labels={"joint_names": self.meta.joint_names,
                                      "cable_names": self.meta.cable_names})
        try:
            for blk in self.blocks(list(self.arrays), size=sink.chunk_rows):
                sink.append(blk.data)
            sink.finish(self.meta.to_dict())
        except BaseException:
            sink.discard()
            raise
        return path

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result file: ``.h5`` lazily (each array when it is asked for), or a
        ``.npz`` of earlier releases whole; a bad file raises ResultError."""
        path = Path(path)
        if not path.is_file():
            raise ResultError("result file not found", file=path)
        if path.suffix != ".npz" and _is_hdf5(path):
            from .result_file import FileArrays

            lazy = FileArrays(path)
            for key in ("t", "theta"):
                if key not in lazy:
                    raise ResultError(f"missing array '{key}'", file=path)
            return cls(arrays=lazy, meta=_record(lazy.meta, path))
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files if k != "__meta__"}
                meta = json.loads(str(z["__meta__"])) if "__meta__" in z.files else None
        except (OSError, ValueError, TypeError, zipfile.BadZipFile, EOFError,
                KeyError) as exc:
            raise ResultError(f"not a readable result file ({type(exc).__name__})",
                              file=path) from exc
        if meta is None:
            raise ResultError("no metadata: not written by mbcdr", file=path)
        if not isinstance(meta, dict):
            raise ResultError(f"its metadata is a {type(meta).__name__}, not a mapping: "
                              "not written by mbcdr", file=path)
        for key in ("t", "theta"):
            if key not in arrays:
                raise ResultError(f"missing array '{key}'", file=path)
        return cls(arrays=arrays, meta=_record(meta, path))

    def to_csv(self, path: str | Path, every: int = 1) -> Path:
        """Write one row per sample (samples 0, every, 2 every, ...), one column per
        scalar.

        Columns are named ``<field>_<joint or cable or axis>[<unit>]``, for example
        ``theta_hip[rad]``, ``T_toe[N]``, ``ee_x[m]``; names are cut to letters, digits,
        ``_`` and ``-``, so that no name can break the CSV. 3-D arrays (the attachment
        points) stay in the result file only. Written atomically, block by block (memory
        bounded by a block, whatever the run's length).
        """
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ResultError(f"every must be an integer >= 1, got {every!r}")
        path = Path(path)
        joints = [_label(v) for v in self.meta.joint_names]
        cables = [_label(v) for v in self.meta.cable_names]
        kinds = self.meta.joint_kinds
        cols: list[str] = []
        names: list[str] = []
        for name in self.arrays:
            shape = field_shape(name)
            unit = UNITS.get(name, "")
            dims = self.shape(name)
            if len(dims) == 1:
                cols.append(f"{_label(name)}[{unit}]" if unit else _label(name))
            elif len(dims) == 2:
                k = dims[1]
                if shape.endswith("n") and k == len(joints):
                    labels = joints
                    units = [_joint_unit(unit, kinds[i] if i < len(kinds) else "revolute")
                             for i in range(k)]
                else:
                    labels = (cables if shape.endswith("m") and k == len(cables)
                              else list("xyz") if k == 3 else [str(i) for i in range(k)])
                    units = [unit] * k
                cols += [f"{_label(name)}_{lab}[{u}]" if u else f"{_label(name)}_{lab}"
                         for lab, u in zip(labels, units, strict=True)]
            else:
                continue
            names.append(name)
        # blocks of a whole number of `every` rows, so that the kept samples are
        # 0, every, 2 every, ... across blocks
        size = max(every, self.block_rows() // every * every) if self.path is not None \
            else max(1, self.n_samples)
        with atomic_path(path, suffix=".csv") as tmp, \
                open(tmp, "w", encoding="ascii", newline="") as fh:
            fh.write(",".join(cols) + "\n")
            for blk in self.blocks(names, size=size):
                parts = [blk.data[nm][::every].reshape(-1, 1) if blk.data[nm].ndim == 1
                         else blk.data[nm][::every] for nm in names]
                if parts and parts[0].shape[0]:
                    np.savetxt(fh, np.hstack(parts), delimiter=",", fmt="%.9g")
        return path


def _record(meta: Mapping[str, Any], path: Path) -> RunMeta:
    """A file's metadata as the record (any version this release reads)."""
    try:
        return RunMeta.from_dict(meta)
    except (ValueError, TypeError) as exc:
        raise ResultError(f"its run record cannot be read ({exc})", file=path) from exc


def _is_hdf5(path: Path) -> bool:
    """The file starts with HDF5's signature."""
    with open(path, "rb") as fh:
        return fh.read(8) == b"\x89HDF\r\n\x1a\n"


def _label(text: Any) -> str:
    """A CSV-safe name: letters, digits, ``_`` and ``-`` (others become ``_``)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", str(text)) or "_"


def _joint_unit(unit: str, kind: str) -> str:
    """A joint column's unit: rad-based for revolute joints, m-based for prismatic."""
    return unit.replace("rad", "m") if kind == "prismatic" else unit

