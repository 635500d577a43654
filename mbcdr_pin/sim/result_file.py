"""The result file: HDF5 (through h5py), written chunk by chunk while the run goes on.

HDF5 because it is one self-describing file with chunked, compressed datasets that grow
by appending and read back by slice, and every scientific stack reads it (h5py, MATLAB's
``h5read``, Julia, R, HDFView). Layout of ``result.h5`` (:data:`FORMAT`, version
:data:`VERSION`)::

    /                  attrs: format, version, meta (the Result's metadata as JSON)
    /<field>           one dataset per field of FIELDS, shape (K, ...), chunked by
                       CHUNK_ROWS rows, deflate level 1 with the shuffle filter;
                       attrs: unit, shape ("K,m"), labels (joint, cable or axis names)
    /timing/tick_ns, /timing/supervisor_ns
                       each tick's wall time of the controller and of the supervisor [ns]

The file is written under a temporary name in its folder and renamed into place when
the run ends (:mod:`mbcdr_pin.files`): an interrupted run leaves no partial result.

A block that fills whole chunks is compressed off the loop's thread: its chunks are
shuffled and deflated as HDF5's filters would (:func:`_encode`; zlib releases the GIL,
so a free core does it while the loop goes on) and written as raw chunks
(``write_direct_chunk``) at the next block or at the end. The file is the same: any HDF5
reader decompresses those chunks with the datasets' own filters.

:class:`MemorySink` and :class:`FileSink` receive the recorder's blocks of rows;
:class:`FileArrays` reads a saved file lazily (a field is read when it is asked for, and
:meth:`FileArrays.read` reads a slice of rows).
"""

from __future__ import annotations

import json
import os
import tempfile
import zlib
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from ..exceptions import ResultError
from ..files import publish
from .fields import UNITS, field_shape
from .run_meta import RunMeta

__all__ = ["CHUNK_ROWS", "FORMAT", "VERSION", "FileArrays", "FileSink", "MemorySink",
           "ResultSink", "meta_json"]

#: The format's name in the file's ``format`` attribute.
FORMAT: Final = "mbcdr-pin result"
#: The layout's version (the ``version`` attribute): 1, the first release; 2, the
#: metadata is a versioned run record (:mod:`mbcdr_pin.sim.run_meta`). Both are read.
VERSION: Final = 2
#: Rows per chunk: the recorder's buffer and the datasets' chunk length [ticks].
CHUNK_ROWS: Final = 4096
#: Per-tick timings (not Result fields): kept in the file's ``timing`` group.
TIMING: Final = ("tick_ns", "supervisor_ns")
_LEVEL: Final = 1
_COMPRESSION: Final = {"compression": "gzip", "compression_opts": _LEVEL, "shuffle": True}


def _encode(chunk: np.ndarray) -> bytes:
    """One full chunk through the datasets' filters: HDF5's shuffle (byte k of every
    element, then byte k + 1) and deflate at the datasets' level."""
    raw = np.ascontiguousarray(chunk)
    size = raw.dtype.itemsize
    data = raw.view(np.uint8).reshape(-1, size).T.tobytes() if size > 1 else raw.tobytes()
    return zlib.compress(data, _LEVEL)


def _h5py() -> Any:
    import h5py

    return h5py


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def meta_json(meta: Mapping[str, Any]) -> str:
    """The metadata as strict JSON (numpy scalars and arrays as numbers and lists)."""
    return json.dumps(dict(meta), allow_nan=False, default=_json_default)


class ResultSink(Protocol):
    """Where the recorder's blocks go: :class:`MemorySink` or :class:`FileSink`."""

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        """Add the next rows (every field, same row count)."""

    def column(self, name: str) -> np.ndarray:
        """One field over the rows appended so far."""

    def finish(self, meta: Mapping[str, Any] | RunMeta) -> Any:
        """The run is over: the arrays (a mapping of fields) and the metadata are final."""

    def discard(self) -> None:
        """The run failed: drop what was written."""


class MemorySink:
    """Keeps the blocks in memory; :meth:`finish` joins them (Python use, tests)."""

    def __init__(self) -> None:
        self._blocks: list[Mapping[str, np.ndarray]] = []

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        self._blocks.append(dict(block))     # the recorder's blocks are copies already

    def column(self, name: str) -> np.ndarray:
        """One field over the rows so far."""
        return np.concatenate([b[name] for b in self._blocks]) if self._blocks \
            else np.zeros(0)

    def finish(self, meta: Mapping[str, Any] | RunMeta) -> dict[str, np.ndarray]:
        blocks, self._blocks = self._blocks, []
        if not blocks:
            return {}
        return {k: np.concatenate([b[k] for b in blocks], axis=0) for k in blocks[0]
                if k not in TIMING}

    def discard(self) -> None:
        self._blocks = []


def _field_attrs(name: str, meta: Mapping[str, Any], width: tuple[int, ...]) -> dict[str, Any]:
    shape = field_shape(name)
    attrs: dict[str, Any] = {"unit": UNITS.get(name, ""), "shape": shape}
    labels: list[str] | None = None
    if len(width) == 1:
        joints, cables = meta.get("joint_names") or [], meta.get("cable_names") or []
        if shape.endswith("n") and width[0] == len(joints):
            labels = [str(v) for v in joints]
        elif shape.endswith("m") and width[0] == len(cables):
            labels = [str(v) for v in cables]
        elif width[0] == 3:
            labels = list("xyz")
    if labels:
        attrs["labels"] = labels
    return attrs


class FileSink:
    """Appends the blocks to a ``.h5`` file under a temporary name beside ``path``;
    :meth:`finish` writes the metadata and renames it to ``path``.

    Args:
        path: the result file to make (its folder is created).
        chunk_rows: rows per dataset chunk (the recorder's block length).
        labels: metadata whose ``joint_names`` and ``cable_names`` label the columns.
    """

    def __init__(self, path: str | Path, chunk_rows: int = CHUNK_ROWS,
                 labels: Mapping[str, Any] | None = None) -> None:
        h5py = _h5py()
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".h5",
                                   dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        self.chunk_rows = int(chunk_rows)
        self.labels = dict(labels or {})
        self.rows = 0
        try:
            # the fields keep the recorder's order (the CSV's columns follow it)
            self._file = h5py.File(self.tmp, "w", track_order=True, rdcc_nbytes=0)
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        self._file.attrs["format"] = FORMAT
        self._file.attrs["version"] = VERSION
        self._sets: dict[str, Any] = {}
        self._pool: ThreadPoolExecutor | None = None
        #: chunks being compressed: (dataset, first row, the compressed bytes)
        self._pending: list[tuple[Any, int, Future[bytes]]] = []

    def _dataset(self, name: str, block: np.ndarray) -> Any:
        ds = self._sets.get(name)
        if ds is None:
            width = tuple(block.shape[1:])
            group = self._file.require_group("timing") if name in TIMING else self._file
            ds = group.create_dataset(name, shape=(0, *width), maxshape=(None, *width),
                                      dtype=block.dtype, chunks=(self.chunk_rows, *width),
                                      **_COMPRESSION)
            if name not in TIMING:
                ds.attrs.update(_field_attrs(name, self.labels, width))
            else:
                ds.attrs["unit"] = "ns"
            self._sets[name] = ds
        return ds

    def append(self, block: Mapping[str, np.ndarray]) -> None:
        if not block:
            return
        self._write_pending()
        rows = next(iter(block.values())).shape[0]
        a, b = self.rows, self.rows + rows
        c = self.chunk_rows
        direct = b > a and a % c == 0 and rows % c == 0      # whole chunks (module docs)
        if direct and self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="result-file")
        for name, arr in block.items():
            ds = self._dataset(name, arr)       # made on the first block, even an empty one
            if b > a:
                ds.resize(b, axis=0)
                if direct and self._pool is not None and ds.chunks[0] == c:
                    for r in range(0, rows, c):
                        chunk = np.ascontiguousarray(arr[r:r + c], dtype=ds.dtype)
                        self._pending.append((ds, a + r, self._pool.submit(_encode, chunk)))
                else:
                    ds[a:b] = arr
        self.rows = b

    def _write_pending(self) -> None:
        """Write the chunks compressed so far (waits for them)."""
        pending, self._pending = self._pending, []
        for ds, row, future in pending:
            ds.id.write_direct_chunk((row,) + (0,) * (ds.ndim - 1), future.result())

    def column(self, name: str) -> np.ndarray:
        """One field over the rows written so far (read back from the file)."""
        self._write_pending()
        ds = self._sets.get(name)
        return np.zeros(0) if ds is None else np.asarray(ds[()])

    def finish(self, meta: Mapping[str, Any] | RunMeta) -> FileArrays:
        """Write the metadata, close, rename the file into place; the file's arrays."""
        self._write_pending()
        self._close_pool()
        self._file.attrs["meta"] = meta_json(meta.to_dict() if isinstance(meta, RunMeta)
                                             else meta)
        self._file.close()
        try:
            publish(self.tmp, self.path)
        finally:
            self.tmp.unlink(missing_ok=True)
        return FileArrays(self.path)

    def _close_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def discard(self) -> None:
        self._pending = []
        self._close_pool()
        try:
            self._file.close()
        finally:
            self.tmp.unlink(missing_ok=True)


class FileArrays(Mapping[str, np.ndarray]):
    """The fields of a result file, read when asked for: ``arrays["theta"]`` reads that
    dataset whole; :meth:`read` reads rows [start, stop). Nothing stays open between
    calls (:meth:`open` holds the file for a loop of reads)."""

    def __init__(self, path: str | Path) -> None:
        h5py = _h5py()
        self.path = Path(path)
        try:
            with h5py.File(self.path, "r") as f:
                if f.attrs.get("format") != FORMAT:
                    raise ResultError("not an mbcdr result file (no 'format' attribute "
                                      f"'{FORMAT}')", file=self.path)
                version = int(f.attrs.get("version", 1))
                if version > VERSION:
                    raise ResultError(f"written by a newer release (layout version "
                                      f"{version}; this one reads up to {VERSION})",
                                      file=self.path)
                raw = f.attrs.get("meta")
                self._shapes = {k: tuple(ds.shape) for k, ds in f.items()
                                if isinstance(ds, h5py.Dataset)}
                self._chunks = {k: (ds.chunks or (max(1, ds.shape[0]),))[0]
                                for k, ds in f.items() if isinstance(ds, h5py.Dataset)}
        except ResultError:
            raise
        except (OSError, KeyError, ValueError, TypeError) as exc:
            raise ResultError(f"not a readable result file ({type(exc).__name__})",
                              file=self.path) from exc
        if raw is None:
            raise ResultError("no metadata: the run did not finish writing it",
                              file=self.path)
        try:
            self.meta = json.loads(raw.decode() if isinstance(raw, bytes) else str(raw))
        except ValueError as exc:
            raise ResultError("its metadata is not JSON", file=self.path) from exc

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._shapes:
            raise KeyError(name)
        with self.open() as f:
            return np.asarray(f[name][()])

    def __iter__(self) -> Iterator[str]:
        return iter(self._shapes)

    def __len__(self) -> int:
        return len(self._shapes)

    def __contains__(self, name: object) -> bool:
        return name in self._shapes

    def shape(self, name: str) -> tuple[int, ...]:
        """The dataset's shape, without reading it."""
        return self._shapes[name]

    @property
    def chunk_rows(self) -> int:
        """The datasets' chunk length [rows] (the natural block of :meth:`read`)."""
        return int(self._chunks.get("t", CHUNK_ROWS))

    def open(self) -> Any:
        """The file, open for reading (a context manager)."""
        return _h5py().File(self.path, "r")

    def read(self, name: str, start: int, stop: int, step: int = 1,
             handle: Any = None) -> np.ndarray:
        """Rows [start, stop) (every ``step``-th) of one field."""
        if handle is not None:
            return np.asarray(handle[name][start:stop:step])
        with self.open() as f:
            return np.asarray(f[name][start:stop:step])
