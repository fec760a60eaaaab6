"""Windows under Wine for the tests: Wine itself and a Windows build of tests/c_host.c."""

import os
import shutil
from pathlib import Path

import c_hosts
import pytest

HERE = Path(__file__).resolve().parent


def wine() -> str | None:
    """Wine's launcher (Debian's wine64 package puts it off PATH), or None."""
    found = shutil.which("wine64") or shutil.which("wine")
    if found is None and os.access("/usr/lib/wine/wine64", os.X_OK):
        found = "/usr/lib/wine/wine64"
    return found


def windows_c_host(folder: Path) -> tuple[str, Path]:
    """(Wine, c_host.exe built into ``folder`` with mingw-w64); the test is skipped
    without either (./build.sh test installs both)."""
    from fmu import export_library

    launcher, cc = wine(), export_library.windows_compiler()
    if launcher is None or cc is None:
        pytest.skip("no Wine or no mingw-w64 here (./build.sh test installs both)")
    return launcher, c_hosts.build("c_host.c", folder / "c_host.exe", cc=cc)
