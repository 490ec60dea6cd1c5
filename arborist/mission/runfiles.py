"""A run's files on disk: atomic writes, the lock on a report path, clearing the last run's.

- `write_atomic(path, text)`: the text goes to a temporary file with an unpredictable name
  (mkstemp: created exclusively, so a planted symlink is never followed) in the same folder, is
  synced, then renamed over `path` (a symlink at `path` is replaced, not followed). A failure is
  a `RunFileError` naming the file; nothing half-written is left.
- `ReportLock(path)`: `<report>.lock`, held with flock while a run owns the report path, so a
  second run on the same path is refused (`ReportBusyError`) instead of mixing its recordings
  with the first. The kernel drops the lock when its process dies, so a stale lock file left by
  a killed run is simply taken over.
- `run_file_paths(report)`: the report and every recording file of a run, from the one place
  that names them (arborist.view.run_files).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from pathlib import Path


class RunFileError(OSError):
    """A report or recording file could not be written; the message names it and why."""

    def __str__(self) -> str:
        return str(self.strerror or super().__str__())


class ReportBusyError(RunFileError):
    """Another live run holds this report path."""


def _why(error: OSError) -> str:
    if error.errno == errno.ENOSPC:
        return "no space left on the disk"
    if error.errno == errno.EISDIR:
        return "it is a folder"
    return error.strerror or str(error)


def write_atomic(path: str | Path, text: str) -> Path:
    """Replace `path` by `text` (UTF-8) atomically, creating its folder; returns the path.

    Raises RunFileError (the target is a folder, its folder cannot be made, the disk is full...).
    """
    path = Path(path)
    if path.is_dir():
        raise RunFileError(errno.EISDIR, f"cannot write {path}: it is a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunFileError(
            error.errno, f"cannot write {path}: cannot make its folder: {_why(error)}"
        ) from None
    try:
        fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as error:
        raise RunFileError(error.errno, f"cannot write {path}: {_why(error)}") from None
    try:
        data = text.encode("utf-8")
        with os.fdopen(fd, "wb") as file:
            view = memoryview(data)
            while view:
                view = view[os.write(file.fileno(), view) :]
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except OSError as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise RunFileError(error.errno, f"cannot write {path}: {_why(error)}") from None
    return path


def run_file_paths(report_path: str | Path) -> list[Path]:
    """The report and every recording file of the run at `report_path`."""
    from arborist.recording.files import run_files

    return list(run_files(report_path).all())


def clear_run_files(report_path: str | Path, recordings: bool = True) -> list[str]:
    """Remove the previous run's report and (if `recordings`) its recordings at this path, so
    nothing of it is left beside this run's files; the problems met."""
    problems = []
    paths = run_file_paths(report_path) if recordings else [Path(report_path)]
    for path in paths:
        try:
            if path.is_symlink() or path.exists():
                path.unlink()
        except OSError as error:
            problems.append(f"cannot remove the previous run's {path}: {_why(error)}")
    return problems


class ReportLock:
    """An exclusive hold on a report path while a run uses it (`<report>.lock`, flock).

    with ReportLock(report_path):   # ReportBusyError if another live run holds it
        ...run, write the report...
    """

    def __init__(self, report_path: str | Path):
        report = Path(report_path)
        self.path = report.with_name(report.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock; raise ReportBusyError if a live run holds it, RunFileError if the lock
        file cannot be made."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise RunFileError(
                error.errno, f"cannot lock {self.path}: cannot make its folder: {_why(error)}"
            ) from None
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        for _ in range(10):  # the holder may unlink the file between our open and our flock
            try:
                fd = os.open(self.path, flags, 0o644)
            except OSError as error:
                raise RunFileError(error.errno, f"cannot lock {self.path}: {_why(error)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                who = f"run (pid {holder})" if holder else "run"
                raise ReportBusyError(
                    errno.EBUSY,
                    f"{self.path.with_suffix('')} is in use by another live {who}; "
                    "wait for it or give another --report",
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path, follow_symlinks=False).st_ino
            except OSError:
                same = False
            if same:
                with contextlib.suppress(OSError):  # the pid is for messages only
                    os.ftruncate(fd, 0)
                    os.write(fd, f"{os.getpid()}\n".encode())
                self._fd = fd
                return
            os.close(fd)
        raise ReportBusyError(errno.EBUSY, f"{self.path}: could not take the lock")

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def release(self) -> None:
        """Drop the lock and remove the lock file (idempotent)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> ReportLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    with contextlib.suppress(OSError, ValueError):
        return int(os.pread(fd, 32, 0).decode().strip() or 0) or None
    return None
