"""The tests' C hosts (c_host.c, c_threads_host.c) compiled against our FMI headers."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def build(source: str, exe: Path, *libs: str, cc: str | None = None) -> Path:
    """tests/``source`` compiled into ``exe`` with ``libs`` by ``cc`` (default: $CC, gcc or
    cc; the test is skipped without one)."""
    from fmu import export_library

    cc = cc or shutil.which(os.environ.get("CC") or "gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    subprocess.run(
        [cc, "-O1", "-Wall", "-Wextra", f"-I{export_library.EXPORT}", "-o", str(exe)]
        + [str(HERE / source), *libs],
        check=True,
    )
    return exe
