"""What every command line of the project shares: one-line errors, defaults in --help."""

import argparse
import sys
from pathlib import Path

from .errors import CoSimulationError

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose bad-argument message is one line (``error: ...``, exit 2)
    and whose help shows every default."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        print(f"error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {value})")
    return value


def check_output_file(path: Path, flag: str, suffixes: tuple) -> None:
    """Fail early, with one line, on an output file that could not be written."""
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise CoSimulationError(f"{flag} {path}: the file name must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise CoSimulationError(f"{flag} {path} is a folder; give a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CoSimulationError(
            f"{flag} {path}: cannot create {path.parent}: {err.strerror}"
        ) from None
    if not _writable(path.parent):
        raise CoSimulationError(f"{flag} {path}: {path.parent} is not writable")


def _writable(folder: Path) -> bool:
    import os

    return os.access(folder, os.W_OK | os.X_OK)
