"""One writer per output folder: an advisory lock on ``FOLDER/.lock``.

A run (or a sweep) holds an exclusive ``flock`` on the folder's ``.lock`` file while it
writes there; a second process that asks for the same folder is refused at once with
:class:`FolderBusy` ("another run is writing to FOLDER") instead of racing the first for
its temporary files. The lock belongs to the open file, so the kernel releases it when
the process ends, however it ends: a crash never leaves a stale lock (a stale ``.lock``
*file* may stay, and the next writer simply takes it). On release the holder removes the
file; a process that opened it just before is not fooled, because it checks, once it
holds the lock, that the path still names the file it locked.

POSIX only (``fcntl``); elsewhere the lock is a no-op.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

from .exceptions import RefusedError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no advisory lock
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_FILE", "FolderBusy", "acquire", "check_free", "held", "release"]

#: The lock file's name in the folder (a dot file: never a "foreign" file of the folder).
LOCK_FILE: Final = ".lock"

#: The folders this process holds, by resolved path: the open descriptor of each lock.
_HELD: dict[Path, int] = {}


class FolderBusy(RefusedError):
    """Another process holds the folder's lock."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = str(folder)
        super().__init__(f"another run is writing to {self.folder}; wait for it to "
                         "finish or choose another folder")


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    fs = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (fs.st_dev, fs.st_ino)


def check_free(folder: str | Path) -> None:
    """Refuse when another process writes to ``folder``; writes nothing, holds nothing.

    Raises:
        FolderBusy: the folder's lock is held by another process.
    """
    path = Path(folder) / LOCK_FILE
    if fcntl is None or Path(folder).resolve() in _HELD:
        return
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:  # no lock file (nobody writes there), or a folder we cannot read
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise FolderBusy(folder) from None
    finally:
        os.close(fd)  # closing drops the shared lock


def acquire(folder: str | Path) -> None:
    """Hold ``folder``'s lock for this process (the folder must exist); again: no-op.

    Raises:
        FolderBusy: another process holds it.
    """
    key = Path(folder).resolve()
    if fcntl is None or key in _HELD:
        return
    path = key / LOCK_FILE
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderBusy(folder) from None
        if _same_file(fd, path):
            _HELD[key] = fd
            return
        os.close(fd)  # its holder removed it between our open and our lock: again


def held(folder: str | Path) -> bool:
    """Whether this process holds ``folder``'s lock."""
    return Path(folder).resolve() in _HELD


def release(folder: str | Path) -> None:
    """Remove ``folder``'s lock file and drop the lock (nothing if not held)."""
    key = Path(folder).resolve()
    fd = _HELD.pop(key, None)
    if fd is None:
        return
    try:
        (key / LOCK_FILE).unlink(missing_ok=True)
    finally:
        os.close(fd)
