"""One writer per output folder (``mbcdr_pin.folder_lock``) and the output checks that
every command makes before its work (``mbcdr_pin.cli.common.check_output``).

The lock is checked against the kernel's own ``flock`` on a descriptor the test opens
itself: a lock that only the module believed in would pass its own bookkeeping and fail
here.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mbcdr_pin.cli.common import check_output
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.folder_lock import LOCK_FILE, FolderBusy, acquire, check_free, held, release

fcntl = pytest.importorskip("fcntl")


def _try_lock(path: Path) -> bool:
    """Whether an exclusive flock on ``path`` can be taken now (by a new descriptor)."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def test_acquire_holds_a_real_lock_and_release_removes_its_file(tmp_path: Path) -> None:
    acquire(tmp_path)
    try:
        assert held(tmp_path) and (tmp_path / LOCK_FILE).is_file()
        assert not _try_lock(tmp_path / LOCK_FILE), "another descriptor could lock it"
        acquire(tmp_path)  # again: a no-op, still held
        assert held(tmp_path)
    finally:
        release(tmp_path)
    assert not held(tmp_path) and not (tmp_path / LOCK_FILE).exists()
    release(tmp_path)  # not held: nothing


def test_a_folder_held_elsewhere_is_busy(tmp_path: Path) -> None:
    fd = os.open(tmp_path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        with pytest.raises(FolderBusy, match=f"another run is writing to {tmp_path}"):
            acquire(tmp_path)
        with pytest.raises(FolderBusy):
            check_free(tmp_path)
        assert not held(tmp_path)
    finally:
        os.close(fd)  # as the end of a crashed process: the kernel drops the lock
    check_free(tmp_path)  # its file stays, unlocked: free
    acquire(tmp_path)
    release(tmp_path)


def test_check_free_writes_nothing(tmp_path: Path) -> None:
    check_free(tmp_path)
    check_free(tmp_path / "not yet")
    assert list(tmp_path.iterdir()) == []


def test_a_descriptor_of_a_released_lock_file_does_not_block_the_next_writer(
        tmp_path: Path) -> None:
    acquire(tmp_path)
    stale = os.open(tmp_path / LOCK_FILE, os.O_RDONLY)  # opened before the release
    try:
        release(tmp_path)
        fcntl.flock(stale, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the removed file's lock
        acquire(tmp_path)  # a new file: not blocked by the old one
        assert not _try_lock(tmp_path / LOCK_FILE)
        release(tmp_path)
    finally:
        os.close(stale)


@pytest.mark.parametrize(("kind", "make", "given", "reason"), [
    ("file", "dir", "x", "is a folder"),
    ("file", None, "nowhere/x.json", "folder nowhere does not exist"),
    ("file", "file", "x/r.json", "x is a file, not a folder"),
    ("folder", "file", "x", "is a file, not a folder"),
    ("folder", "file", "x/sub/out", "x is a file, not a folder"),
    ("file", None, " ", "an empty path"),
])
def test_check_output_refuses_naming_the_flag_and_the_path(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str, make: str | None,
        given: str, reason: str) -> None:
    monkeypatch.chdir(tmp_path)
    if make == "dir":
        (tmp_path / "x").mkdir()
    elif make == "file":
        (tmp_path / "x").write_text("a file\n", encoding="utf-8")
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(ConfigError) as err:
        check_output("--flag", given, kind)  # type: ignore[arg-type]
    assert err.value.key == "--flag" and err.value.value == given
    assert reason in str(err.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "it wrote something"


def test_check_output_accepts_what_can_be_written(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.json").write_text("{}", encoding="utf-8")
    assert check_output("--json", "x.json", "file") == Path("x.json")  # replaced later
    assert check_output("--json", "new.json", "file") == Path("new.json")
    assert check_output("--out", "a/b/c", "folder", exclusive=True) == Path("a/b/c")
    assert check_output("--out", None, "folder") is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json"]


def test_check_output_exclusive_folder_busy(tmp_path: Path) -> None:
    fd = os.open(tmp_path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        with pytest.raises(FolderBusy):
            check_output("--out", tmp_path, "folder", exclusive=True)
        assert check_output("--out", tmp_path, "folder") == tmp_path  # not exclusive
    finally:
        os.close(fd)
