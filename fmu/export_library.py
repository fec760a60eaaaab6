"""Compile the FMUs' own FMI 2.0 export library (fmu/export/prhts_fmi2.c).

The library replaces PythonFMU's prebuilt ``binaries/linux64/<model>.so`` in each FMU
(docs/pythonfmu_faults.md says why).  It is compiled with the C compiler found here
(``$CC``, else gcc, else cc) against the headers of the Python that runs the build, and
records that Python's libpython and home for hosts that have no interpreter of their own.
"""

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "export" / "prhts_fmi2.c"
FLAGS = ["-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-fvisibility=hidden", "-std=gnu11"]


class ExportLibraryError(RuntimeError):
    """The export library cannot be built (no compiler, no Python headers, a compile error)."""


def compiler() -> str:
    for candidate in (os.environ.get("CC"), "gcc", "cc"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    raise ExportLibraryError(
        "no C compiler found (looked for $CC, gcc, cc): the FMUs' export library is compiled "
        "from fmu/export/prhts_fmi2.c.  Install one, e.g. apt-get install gcc (./build.sh "
        "does so when run as root)"
    )


def libpython() -> str:
    """The shared libpython a host without Python should load: this interpreter's if it is
    installed, else its soname (then the dynamic loader's search path decides)."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    if not name or not name.endswith(tuple(f".so{s}" for s in ("", ".1", ".1.0"))):
        name = f"libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0"
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and (Path(folder) / name).is_file():
            return str(Path(folder) / name)
    return name


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def command(out: Path) -> list[str]:
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise ExportLibraryError(
            f"Python.h not found in {include}: the export library needs this Python's "
            "development headers (e.g. apt-get install python3-dev; ./build.sh does so when "
            "run as root)"
        )
    return [
        compiler(),
        *FLAGS,
        f"-I{include}",
        f"-I{SOURCE.parent}",
        f"-DPRHTS_LIBPYTHON={_c_string(libpython())}",
        f"-DPRHTS_PYTHONHOME={_c_string(sys.base_prefix)}",
        "-o",
        str(out),
        str(SOURCE),
        "-ldl",
        "-lpthread",
    ]


def build(out: Path) -> Path:
    """Compile the library to ``out``; warnings are printed (there should be none)."""
    if not sys.platform.startswith("linux"):
        raise ExportLibraryError(f"the export library is built for Linux only (not {sys.platform})")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = command(out)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ExportLibraryError(
            f"compiling {SOURCE.name} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}"
        )
    if proc.stderr.strip():
        print(f"warning: {SOURCE.name}: compiler output:\n{proc.stderr.strip()}", file=sys.stderr)
    return out
