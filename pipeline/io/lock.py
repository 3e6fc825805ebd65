"""One writer at a time per study, and recovery of interrupted saves.

Two lock files in the study folder, each locked with ``flock`` (as SQLite
locks its database) and holding the holder's pid, host and start time for
the message a waiting user sees:

- ``.musclebench.lock``, the write lock: every read-modify-write of a study
  file (an outline save, the meshes of a reconstruction) runs under it, for
  as long as the write takes;
- ``.musclebench-session.lock``, held by a window for as long as it has the
  study open; a second window finds it taken and opens the study read-only.

The kernel drops a lock when its process dies, so a lock left by a crash is
stale by construction: the file stays, nobody holds it, and the next writer
takes it at once.

A set of files that must appear together (the meshes of one reconstruction)
is written to temporary names, then a journal listing the renames is written
atomically (the commit point), then the renames are done and the journal
removed. :func:`recover`, run whenever a study is opened, finishes the
renames of a journal left by a crash (roll forward) and removes temporary
files an interrupted write left behind.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import socket
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_json

LOCK_FILE = ".musclebench.lock"
SESSION_FILE = ".musclebench-session.lock"
JOURNAL_FILE = ".musclebench-journal.json"
#: Seconds a writer waits for the write lock before giving up with a message.
LOCK_TIMEOUT_S = 60.0
#: A temporary file untouched this long belongs to a write that died.
STALE_TEMP_S = 60.0
#: The folders of a study whose temporary files :func:`recover` removes.
STUDY_FOLDERS = ("", "images", "outlines", "meshes", "points", "truth")
#: Temporary names of :mod:`pipeline.io.atomic`: ``.NAME.XXXXXXXX.tmp`` and
#: ``.STEM.XXXXXXXX.SUFFIX``.
_TEMP_NAME = re.compile(r"^\.[^/]+\.[A-Za-z0-9_]{8}(\.tmp|\.[A-Za-z0-9]+(\.[A-Za-z0-9]+)?)$")

_held: dict[tuple, list] = {}
_held_guard = threading.RLock()


class StudyLocked(MuscleBenchError):
    """Another process holds the study's lock; the message names it."""


def _holder_text(info: dict | None) -> str:
    if not info:
        return "another process"
    return f"pid {info.get('pid')} on {info.get('host')} since {info.get('since')}"


def lock_holder(root: str | Path, name: str = LOCK_FILE) -> dict | None:
    """The pid, host and start time written by the holder of lock ``name``,
    or ``None`` when nobody holds it (a stale file is not a holder)."""
    path = Path(root) / name
    try:
        fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                return json.loads(os.pread(fd, 4096, 0).decode("utf-8", "replace") or "null")
            except ValueError:
                return {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class StudyLock:
    """An exclusive ``flock`` on one lock file of a study (see the module).

    With ``reentrant`` (the write lock), nested holders in one process share
    it; without (the session lock), a second holder in the same process is
    refused like one in another process, so two windows of one process
    cannot both edit.
    """

    def __init__(self, root: str | Path, name: str = LOCK_FILE, *, reentrant: bool = True):
        self.root = Path(root)
        self.name = name
        self.path = self.root / name
        self._key = (str(self.root.resolve()), name, reentrant or id(self))
        self._owned = False

    def acquire(self, *, timeout: float | None = LOCK_TIMEOUT_S) -> bool:
        """Take the lock, waiting up to ``timeout`` seconds (``0``: try once).

        Returns False when ``timeout`` is 0 and the lock is taken; raises
        :class:`StudyLocked` naming the holder when a wait times out.
        """
        with _held_guard:
            entry = _held.get(self._key)
            if entry is not None:
                entry[1] += 1
                self._owned = True
                return True
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            raise MuscleBenchError(f"{self.path}: cannot lock the study ({exc.strerror or exc})") from None
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if deadline is not None and time.monotonic() >= deadline:
                    holder = _holder_text(lock_holder(self.root, self.name))
                    os.close(fd)
                    if timeout == 0:
                        return False
                    raise StudyLocked(f"{self.root}: the study is being written by {holder}; try again later") from None
                time.sleep(0.02)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        with _held_guard:
            _held[self._key] = [fd, 1]
        self._owned = True
        return True

    def release(self) -> None:
        """Give the lock back (the last nested holder unlocks the file)."""
        if not self._owned:
            return
        self._owned = False
        with _held_guard:
            entry = _held.get(self._key)
            if entry is None:
                return
            entry[1] -= 1
            if entry[1] > 0:
                return
            del _held[self._key]
        fcntl.flock(entry[0], fcntl.LOCK_UN)
        os.close(entry[0])

    def __enter__(self) -> "StudyLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


@contextmanager
def study_lock(root: str | Path, *, timeout: float = LOCK_TIMEOUT_S) -> Iterator[StudyLock]:
    """Hold the study's write lock for the block (waiting up to ``timeout``)."""
    lock = StudyLock(root)
    lock.acquire(timeout=timeout)
    try:
        yield lock
    finally:
        lock.release()


def open_session(root: str | Path) -> tuple[StudyLock | None, dict | None]:
    """Try to become the study's one editing window.

    Returns ``(lock, None)`` when this process may edit (release the lock on
    closing), or ``(None, holder)`` when another process has the study open
    for editing: open it read-only and say who holds it.
    """
    lock = StudyLock(root, SESSION_FILE, reentrant=False)
    if lock.acquire(timeout=0):
        return lock, None
    return None, lock_holder(root, SESSION_FILE) or {}


def session_holder_text(holder: dict | None) -> str:
    """``pid N on HOST since TIME`` for a read-only banner."""
    return _holder_text(holder)


def check_writable(study) -> None:
    """Refuse to write into a study opened read-only (its ``read_only`` says why)."""
    reason = getattr(study, "read_only", "")
    if reason:
        raise MuscleBenchError(f"{study.root}: open read-only, nothing is saved ({reason})")


# -- output sets ---------------------------------------------------------------
def commit_renames(folder: str | Path, renames: list[tuple[Path, Path]]) -> None:
    """Rename every ``(temporary, target)`` pair in ``folder`` as one set.

    The journal written first is the commit point: a crash after it is
    finished by :func:`recover`, a crash before it leaves the old set. Call
    under :func:`study_lock`.
    """
    folder = Path(folder)
    journal = folder / JOURNAL_FILE
    atomic_write_json(journal, {"renames": [[Path(t).name, Path(d).name] for t, d in renames]})
    _roll_forward(folder, journal)


def _roll_forward(folder: Path, journal: Path) -> None:
    from pipeline.io.validate import checked, inside, load_json

    obj = load_json(journal, limit=1 << 20, what="journal")
    pairs = checked(journal, obj, "renames", list)
    moves = []
    for i, pair in enumerate(pairs):
        if not (isinstance(pair, list) and len(pair) == 2):
            raise FormatError(journal, None, f"rename {i}: expected [temporary, target], got {pair!r}")
        moves.append([inside(folder, p, source=journal, what=f"rename {i}") for p in pair])
    for tmp, target in moves:
        if tmp.exists():
            os.replace(tmp, target)
    _fsync_dir(folder)
    journal.unlink(missing_ok=True)
    _fsync_dir(folder)


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def stale_temporaries(root: str | Path, *, older_than_s: float = STALE_TEMP_S) -> list[Path]:
    """Temporary files of interrupted writes in the study's folders."""
    now = time.time()
    out = []
    for sub in STUDY_FOLDERS:
        folder = Path(root) / sub
        if not folder.is_dir() or folder.is_symlink():
            continue
        for entry in os.scandir(folder):
            if _TEMP_NAME.match(entry.name) and entry.is_file(follow_symlinks=False):
                if now - entry.stat(follow_symlinks=False).st_mtime >= older_than_s:
                    out.append(Path(entry.path))
    return out


def recover(root: str | Path) -> dict:
    """Finish or undo what an interrupted save left in the study ``root``.

    Under the write lock (skipped when another process is writing): a mesh
    set's journal is rolled forward, and temporary files older than
    :data:`STALE_TEMP_S` are removed. Returns what was done.
    """
    root = Path(root)
    removed: list[str] = []
    done: dict = {"journals": 0, "removed": removed}
    if not os.access(root, os.W_OK):
        return done
    lock = StudyLock(root)
    try:
        if not lock.acquire(timeout=0):
            return done
    except MuscleBenchError:
        return done
    try:
        for sub in ("meshes",):
            journal = root / sub / JOURNAL_FILE
            if journal.is_file():
                _roll_forward(root / sub, journal)
                done["journals"] += 1
        for path in stale_temporaries(root):
            path.unlink(missing_ok=True)
            removed.append(path.name)
    finally:
        lock.release()
    return done
