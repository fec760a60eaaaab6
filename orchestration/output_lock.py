"""One run at a time per output file: ``<out>.lock``, held for as long as a command writes
``out`` (and its ``.parts`` folder, its ``.tmp`` file).

A second run at the same ``--out`` is refused at once, with one line naming the holder's
pid, instead of computing every point again and racing the first on the results file.  The
lock is an advisory ``flock`` on the lock file, which the kernel releases when its holder
dies however it dies: a lock file left by a killed run is taken over, and says so.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from .errors import CoSimulationError

try:
    import fcntl
except ImportError:  # (not POSIX: no lock, as before)
    fcntl = None

_HELD: dict[Path, int] = {}  # lock file -> how many times this process holds it


class OutputBusy(CoSimulationError):
    """Another process holds the lock of an output file."""


def lock_path(out: Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".lock")


@contextlib.contextmanager
def output_lock(out: str | Path, flag: str = "--out") -> Iterator[None]:
    """Hold the lock of ``out`` (re-entrant within a process); OutputBusy if another
    process holds it."""
    path = lock_path(Path(out)).absolute()
    if fcntl is None or path in _HELD:
        _HELD[path] = _HELD.get(path, 0) + 1
        try:
            yield
        finally:
            _HELD[path] -= 1
            if not _HELD[path]:
                del _HELD[path]
        return
    made = [p for p in (path.parent, *path.parent.parents) if not p.exists()]
    if made:  # (the folder of --out: removed again below if the command leaves it empty)
        with contextlib.suppress(OSError):  # (_acquire says why it cannot be made)
            path.parent.mkdir(parents=True)
    try:
        fd = _acquire(path, flag, out)
        _HELD[path] = 1
        try:
            yield
        finally:
            del _HELD[path]
            with contextlib.suppress(OSError):  # (unlinked while held: no one else has it)
                path.unlink()
            os.close(fd)
    finally:
        for folder in made:  # deepest first; a folder with results in it stays
            try:
                folder.rmdir()
            except OSError:
                break


def _acquire(path: Path, flag: str, out) -> int:
    """The open, locked lock file, with our pid in it."""
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise CoSimulationError(
                f"{flag} {out}: cannot create its lock file {path.name}: {err.strerror}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _read_pid(fd)
            os.close(fd)
            who = f"pid {holder}" if holder else "another process"
            raise OutputBusy(
                f"{flag} {out} is in use by another run ({who}, lock {path.name}): "
                "wait for it to finish or choose another --out"
            ) from None
        try:  # the file we locked may have been unlinked by its last holder meanwhile
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            continue
        stale = _read_pid(fd)
        if stale and stale != os.getpid():
            print(
                f"{out}: taking over the lock of pid {stale}, which is no longer running",
                file=sys.stderr,
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None
