"""The recorder of a real-time loop, written to the result file by another process.

A :class:`~mbcdr_pin.sim.recorder.Recorder` fills one buffer of rows at a time. In a
device session its buffers live in shared memory (:data:`SLOTS` of them, anonymous
``mmap`` pages shared with a forked writer process): when one is full,
:meth:`ProcessWriter.hand` sends the writer three integers through a pipe and points the
recorder at the next free buffer, so that the loop neither copies the rows nor waits
for the disk. The writer turns the rows into the result's fields
(:meth:`~mbcdr_pin.sim.recorder.Recorder.fields`, the same as a simulation's) and appends
them to the HDF5 file (:class:`~mbcdr_pin.sim.result_file.FileSink`). A process, not a
thread: h5py holds the interpreter lock while it compresses a chunk (milliseconds), which
a thread would take from the loop.
"""

from __future__ import annotations

import json
import mmap
import multiprocessing
import signal
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np

from ..sim.recorder import Recorder
from ..sim.result_file import FileArrays, FileSink, meta_json
from ..sim.run_meta import RunMeta

__all__ = ["SLOTS", "ProcessWriter"]

#: Buffers of rows in shared memory: the loop fills one while the writer empties others.
SLOTS: Final = 4


class _Slot:
    """One buffer's arrays (rows, status, safety, tick_ns, supervisor_ns) in shared pages."""

    def __init__(self, rows: int, width: int) -> None:
        sizes = (rows * width * 8, rows, rows, rows * 8, rows * 8)
        self.mem = mmap.mmap(-1, sum(sizes))
        o = 0
        views = []
        for size, dtype in zip(sizes, (np.float64, np.int8, np.int8, np.int64, np.int64),
                               strict=True):
            views.append(np.frombuffer(self.mem, dtype=dtype, count=size //
                                       np.dtype(dtype).itemsize, offset=o))
            o += size
        self.rows = views[0].reshape(rows, width)
        self.status, self.safety, self.tick_ns, self.supervisor_ns = views[1:]

    def attach(self, rec: Recorder) -> None:
        rec.rows, rec.status, rec.safety = self.rows, self.status, self.safety
        rec.tick_ns, rec.supervisor_ns = self.tick_ns, self.supervisor_ns


def _writer(conn: Any, rec: Recorder, slots: list[_Slot], path: str,
            labels: Mapping[str, Any], chunk_rows: int) -> None:
    """The writer process: blocks in, fields out to the file, until finish or discard."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the loop decides how a Ctrl-C ends
    sink = FileSink(path, chunk_rows, labels=labels)
    try:
        while True:
            msg = conn.recv()
            if msg[0] == "block":
                _, i, start, stop = msg
                slots[i].attach(rec)
                rec.offset = start
                sink.append(rec.fields(start, stop))
                conn.send(("free", i))
            elif msg[0] == "finish":
                sink.finish(msg[1])
                conn.send(("done", None))
                return
            else:
                sink.discard()
                conn.send(("done", None))
                return
    except BaseException as exc:  # noqa: BLE001 - told to the loop, which reports it
        sink.discard()
        conn.send(("error", f"{type(exc).__name__}: {exc}"))


class ProcessWriter:
    """Shared buffers for ``rec`` and the writer process of its result file ``path``.

    Args:
        rec: the recorder (its buffers are replaced by shared ones).
        path: the result file (written under a temporary name, renamed by
            :meth:`finish`).
        labels: ``joint_names`` and ``cable_names`` for the columns.
    """

    def __init__(self, rec: Recorder, path: str | Path, labels: Mapping[str, Any]) -> None:
        self.rec = rec
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.slots = [_Slot(rec.capacity, rec.rows.shape[1]) for _ in range(SLOTS)]
        self.free = list(range(1, SLOTS))
        self.current = 0
        self.slots[0].attach(rec)
        self.stalls = 0
        ctx = multiprocessing.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_writer, args=(child, rec, self.slots, str(self.path),
                                                      dict(labels), rec.capacity),
                                daemon=True, name="mbcdr-writer")
        self.proc.start()
        child.close()
        self.error: str | None = None

    def _take(self, block: bool) -> None:
        while self.conn.poll(None if block else 0):
            kind, value = self.conn.recv()
            if kind == "free":
                self.free.append(value)
            elif kind == "error":
                self.error = value
                raise OSError(f"the result file's writer failed: {value}")
            if block:
                return

    def hand(self, stop: int) -> None:
        """Hand ticks [rec.offset, stop) to the writer and go on in a free buffer (waiting
        for one only if the writer is :data:`SLOTS` - 1 buffers behind: ``stalls``)."""
        rec = self.rec
        if stop <= rec.offset:
            return
        self.conn.send(("block", self.current, rec.offset, stop))
        self._take(False)
        while not self.free:
            self.stalls += 1
            self._take(True)
        self.current = self.free.pop(0)
        self.slots[self.current].attach(rec)
        rec.peak_rows = max(rec.peak_rows, stop - rec.offset)
        rec.offset = stop

    def finish(self, meta: RunMeta | Mapping[str, Any]) -> FileArrays:
        """Write the rows left (up to the recorder's last tick handed), the metadata, and
        rename the file into place; wait for the writer."""
        raw = meta.to_dict() if isinstance(meta, RunMeta) else dict(meta)
        self.conn.send(("finish", json.loads(meta_json(raw))))
        self._wait()
        return FileArrays(self.path)

    def discard(self) -> None:
        """Drop the file (nothing is renamed into place)."""
        if self.proc.is_alive():
            try:
                self.conn.send(("discard",))
                self._wait()
            except (OSError, EOFError):
                pass
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()

    def _wait(self) -> None:
        while True:
            try:
                kind, value = self.conn.recv()
            except EOFError:
                raise OSError("the result file's writer ended without finishing") from None
            if kind == "done":
                break
            if kind == "error":
                self.error = value
                raise OSError(f"the result file's writer failed: {value}")
        self.proc.join(10)
