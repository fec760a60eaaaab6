"""``prhts run``: the run's size estimated and bounded before it starts, and what an
interrupted run left said in one line; then the run of orchestration/cosim/run.py.

(A module of its own, not a change to cosim/run.py: the co-simulation's sources are part of
every sweep's identity, and a bound on one command's input is no reason to make earlier
sweeps another's.)
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
from pathlib import Path

from .cliutil import every_while
from .cosim import run
from .defaults import DEFAULT_STEPS_PER_PERIOD
from .errors import CoSimulationError

# measured on the 2-core development machine: 32000 macro steps with the default record,
# 3.6 s and 5.57 MB of run.csv (9 columns: 19.4 bytes a value)
SECONDS_PER_STEP = 110e-6
BYTES_PER_VALUE = 20
MAX_CSV_BYTES = 10**9  # run.csv at most (the figure reads it whole), unless --allow-large
MAX_SECONDS = 3600.0  # the run's estimated time at most, unless --allow-large
ANNOUNCE_SECONDS, ANNOUNCE_BYTES = 60.0, 10**8  # a run this long or large is announced


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        try:
            return run.main(argv)  # (its help, then the option this module adds)
        finally:
            print(
                "\n  --allow-large  start a run estimated at more than "
                f"{_bytes(MAX_CSV_BYTES)} of run.csv or {_duration(MAX_SECONDS)}"
            )
    allow = "--allow-large" in argv
    argv = [a for a in argv if a != "--allow-large"]
    size = _size(argv)
    if size is not None:  # (else run.main refuses the arguments in its own words)
        try:
            line = budget(*size, allow=allow)
        except CoSimulationError as err:
            print(f"error: prhts run: {err}", file=sys.stderr)
            return 2
        if line:
            print(line, file=sys.stderr)
    out = Path(size[3]) if size else Path("results/run")
    rows = expected_rows(*size[:3]) if size else None
    try:
        with _heartbeat(out / "run.csv", rows):
            return run.main(argv)
    except KeyboardInterrupt:
        print(f"error: interrupted; {interrupted_run(out / 'run.csv', rows)}", file=sys.stderr)
        return 130


def expected_rows(periods: int, steps_per_period: int, every: int) -> int:
    """run.csv's data rows: the start and every ``every``-th macro step."""
    return periods * steps_per_period // every + 1


@contextlib.contextmanager
def _heartbeat(csv_path: Path, rows: int | None, every: float = 10.0):
    """At a terminal, every ``every`` seconds: the fraction of run.csv's rows written and
    the time left at the pace so far."""
    if rows is None or not sys.stderr.isatty():
        yield
        return

    def beat(elapsed: float) -> None:
        line = progress_line(csv_path, rows, elapsed)
        if line:
            print(line, file=sys.stderr, flush=True)

    with every_while(every, beat):
        yield


def progress_line(csv_path: Path, rows: int, elapsed: float) -> str:
    """``[prhts run] 25 % (4,000 of 16,001 rows), about 30 s left`` ("" before any row)."""
    written = _rows(csv_path)[0] if csv_path.is_file() else 0
    if written < 1:
        return ""
    fraction = min(written / rows, 1.0)
    left = elapsed * (1 - fraction) / fraction
    return (
        f"[prhts run] {100 * fraction:.0f} % ({written:,} of {rows:,} rows), "
        f"about {_duration(left)} left"
    )


def _rows(csv_path: Path) -> tuple[int, str]:
    """(complete data rows, the time of the last one) of a run.csv being written."""
    lines, last = 0, b""
    with open(csv_path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            lines += chunk.count(b"\n")
            last = (last + chunk)[-4096:]
    complete = last[: last.rfind(b"\n")].split(b"\n")  # (a row cut short: not counted)
    return max(lines - 1, 0), complete[-1].split(b",", 1)[0].decode(errors="replace")


def _size(argv: list[str]) -> tuple[int, int, int, str, int] | None:
    """(periods, steps per period, every, out, columns) as run.main will read them, or None
    if they do not parse (run.main says why)."""
    peek = argparse.ArgumentParser(add_help=False)
    peek.add_argument("--periods", type=int, default=100)
    peek.add_argument("--steps-per-period", type=int, default=DEFAULT_STEPS_PER_PERIOD)
    peek.add_argument("--every", type=int, default=1)
    peek.add_argument("--record", default=",".join(run.DEFAULT_RECORD))
    peek.add_argument("--out", default="results/run")
    peek.error = _not_parsed  # (no SystemExit of its own)
    try:
        args, _ = peek.parse_known_args(argv)
    except ValueError:
        return None
    if args.periods < 1 or args.steps_per_period < 1 or args.every < 1:
        return None
    names = {v.strip() for v in args.record.split(",") if v.strip()} | {"gear.x", "gear.x_dot"}
    return args.periods, args.steps_per_period, args.every, args.out, 1 + len(names)


def _not_parsed(message: str):
    raise ValueError(message)


def budget(
    periods: int, steps_per_period: int, every: int, out: str, columns: int, allow: bool = False
) -> str:
    """The run's estimated size and time, in one line ("" for a run under a minute and
    100 MB: its bad input, if any, is then the only line); CoSimulationError if it cannot
    plausibly fit: run.csv over MAX_CSV_BYTES or half the free disk, or over MAX_SECONDS
    (``allow``: only the disk is a bound)."""
    steps = periods * steps_per_period
    rows = expected_rows(periods, steps_per_period, every)
    size = rows * columns * BYTES_PER_VALUE
    seconds = steps * SECONDS_PER_STEP
    free = shutil.disk_usage(_existing(Path(out))).free
    what = (
        f"{steps:,} macro steps, run.csv about {_bytes(size)} ({rows:,} rows), "
        f"about {_duration(seconds)}"
    )
    if size > free / 2:
        raise CoSimulationError(
            f"{what}: more than half the {_bytes(free)} free at {out}; record less "
            "(--every N, --record) or run fewer --periods"
        )
    if not allow and (size > MAX_CSV_BYTES or seconds > MAX_SECONDS):
        raise CoSimulationError(
            f"{what}: over the bound of {_bytes(MAX_CSV_BYTES)} and "
            f"{_duration(MAX_SECONDS)}; record less (--every N), run fewer --periods, "
            "or give --allow-large"
        )
    return f"prhts run: {what}" if seconds >= ANNOUNCE_SECONDS or size >= ANNOUNCE_BYTES else ""


def interrupted_run(csv_path: Path, rows: int | None = None) -> str:
    """What a run stopped early left in ``csv_path`` (of ``rows`` expected), in words."""
    if not csv_path.is_file():
        return f"no {csv_path.name} was written"
    written, time_ = _rows(csv_path)
    if written < 1:
        return f"{csv_path} holds its header only"
    of = f" of {rows:,}" if rows else ""
    return (
        f"{csv_path} holds the first {written:,}{of} rows of the run, up to t = {time_} s "
        "(no figure drawn)"
    )


def _existing(path: Path) -> Path:
    return next(p for p in (path, *path.parents) if p.exists())


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return ""  # (not reached)


def _duration(seconds: float) -> str:
    for unit, length in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= length:
            return f"{seconds / length:.3g} {unit}"
    return f"{seconds:.2g} s"
