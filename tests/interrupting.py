"""Ctrl-C as a terminal sends it, to a command in a child process: its whole process group."""

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable


def interrupted(args: list[str], ready: Callable[[], bool], wait: float = 300) -> tuple[int, str]:
    """Run ``python -m orchestration.cli ARGS`` in a process group of its own; once
    ``ready()`` (polled), SIGINT to the group; (exit status, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestration.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + wait
    while proc.poll() is None and not ready() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()  # (still running when interrupted)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err
