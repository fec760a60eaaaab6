"""What the orchestration's command lines share besides the parser (prhts/cli_parser.py):
argument types, progress on stderr, early checks of output files."""

import argparse
import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from .errors import CoSimulationError

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {value})")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text})")
    return value


def json_object(text: str) -> dict:
    """argparse type: a JSON object given on the command line, e.g. '{"zeta": 0.05}'."""
    import json

    try:
        value = json.loads(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"not a JSON object (give one inline, e.g. '{{\"zeta\": 0.05}}'): {err}"
        ) from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"not a JSON object: {text}")
    return value


class Status:
    """What a long command is doing, on stderr at a terminal (silent when it is not one,
    or with ``--no-progress``): each stage as it begins, then every ``every`` seconds a
    line that it goes on, so that the command is never silent for long."""

    def __init__(self, enabled: bool | None = None, every: float = 10.0):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.every = every
        self.began = time.perf_counter()

    def say(self, text: str) -> None:
        if self.enabled:
            print(
                f"[{time.perf_counter() - self.began:6.1f} s] {text}", file=sys.stderr, flush=True
            )

    @contextlib.contextmanager
    def stage(self, text: str):
        self.say(text)
        if not self.enabled:
            yield
            return
        with every_while(
            self.every, lambda elapsed: self.say(f"... {text} ({elapsed:.0f} s so far)")
        ):
            yield


@contextlib.contextmanager
def every_while(seconds: float, beat: Callable[[float], None]) -> Iterator[None]:
    """Call ``beat(seconds elapsed)`` every ``seconds`` on a thread of its own while the
    block runs."""
    done, start = threading.Event(), time.perf_counter()

    def loop():
        while not done.wait(seconds):
            beat(time.perf_counter() - start)

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def duration_text(seconds: float) -> str:
    """A duration as a person reads it: "45 s", "3 min 05 s", "2 h 10 min"."""
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, sec = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    return f"{minutes // 60} h {minutes % 60:02d} min"


class ProgressLog:
    """Progress of ``total`` items as plain lines on stderr, for a log file (where a
    progress bar is not shown): at most one line every ``every`` seconds, from ``tick``
    (called as often as the caller likes) and ``done`` (an item finished), with the count,
    the fraction, the failures and the time left at the rate of this run's items so far.
    ``clock``: seconds, monotonic (a test passes its own)."""

    def __init__(
        self, what: str, total: int, found: int = 0, every: float = 30.0, clock=time.monotonic
    ):
        self.what, self.total, self.every, self.clock = what, total, every, clock
        self.found = self.finished = found  # found: finished before this run
        self.failed = 0
        self.began = self.last = clock()

    def done(self, failed: bool = False) -> None:
        self.finished += 1
        self.failed += bool(failed)
        self.tick()

    def line(self) -> str:
        elapsed = self.clock() - self.began
        text = (
            f"[{duration_text(elapsed)}] {self.what}: {self.finished} of {self.total} points "
            f"({100 * self.finished / max(self.total, 1):.0f} %)"
        )
        if self.failed:
            text += f", {self.failed} failed"
        computed = self.finished - self.found
        if 0 < computed and self.finished < self.total:
            left = elapsed / computed * (self.total - self.finished)
            text += f"; about {duration_text(left)} left"
        return text

    def tick(self) -> None:
        if self.last is None:  # the last line is said
            return
        now, end = self.clock(), self.finished == self.total
        if end or now - self.last >= self.every:
            self.last = None if end else now
            print(self.line(), file=sys.stderr, flush=True)


def check_output_file(path: Path, flag: str, suffixes: tuple) -> None:
    """Fail early, with one line, on an output file that could not be written."""
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise CoSimulationError(f"{flag} {path}: the file name must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise CoSimulationError(f"{flag} {path} is a folder; give a file name")
    _check_folder(path.parent, f"{flag} {path}")


def check_output_folder(folder: Path, flag: str) -> None:
    """Fail early, with one line, on an output folder that could not be made or written."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise CoSimulationError(f"{flag} {folder} is a file; give a folder")
    _check_folder(folder, f"{flag} {folder}")


def _check_folder(folder: Path, what: str) -> None:
    existing = next(p for p in (folder, *folder.parents) if p.exists() or p == p.parent)
    if existing.exists() and not existing.is_dir():
        raise CoSimulationError(f"{what}: {existing} is a file, not a folder")
    try:  # (made and removed again: a refused command leaves no folder behind)
        probe_folder(folder)
    except OSError as err:
        raise CoSimulationError(f"{what}: cannot write in {folder}: {err.strerror}") from None


def probe_folder(folder: Path) -> None:
    """Raise OSError if ``folder`` cannot be made or written in; leaves nothing: what was
    made to find out is removed again."""
    folder = Path(folder)
    made = [p for p in (folder, *folder.parents) if not p.exists()]
    folder.mkdir(parents=True, exist_ok=True)
    try:
        _probe_write(folder)
    finally:
        for p in made:  # deepest first
            p.rmdir()


def _probe_write(folder: Path) -> None:
    """Raise OSError if no file can be made in ``folder`` (a file made and removed: the
    permission bits say nothing to root, nor on a read-only file system)."""
    import tempfile

    fd, name = tempfile.mkstemp(dir=folder, prefix=".prhts-probe-")
    os.close(fd)
    os.unlink(name)
