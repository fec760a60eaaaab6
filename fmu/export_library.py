"""Compile the PythonFMU pair's FMI 2.0 binary: the one FMI front end
(fmu/export/fmi2Functions.c) over the Python back end (python_backend.c, python_runtime.c).

The library replaces PythonFMU's prebuilt ``binaries/linux64/<model>.so`` in each FMU
(docs/pythonfmu_faults.md says why).  It is compiled with the C compiler found here
(``$CC``, else gcc, else cc) against no Python's headers: it declares the part of the
Python C API it calls itself (``python_api.h``) and finds a libpython where the FMU runs
(``python_runtime.c``), so the binary holds no path of the building machine.
"""

import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

EXPORT = Path(__file__).resolve().parent / "export"
SOURCE = EXPORT / "fmi2Functions.c"
SOURCES = [SOURCE, EXPORT / "python_backend.c", EXPORT / "python_runtime.c"]
FLAGS = ["-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-fvisibility=hidden", "-std=gnu11"]
EXTRA_FLAGS_ENV = "PRHTS_EXPORT_CFLAGS"  # more flags for the linux64 library (sanitizers)


class ExportLibraryError(RuntimeError):
    """The export library cannot be built (no compiler, a compile error)."""


def compiler() -> str:
    for candidate in (os.environ.get("CC"), "gcc", "cc"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    raise ExportLibraryError(
        "no C compiler found (looked for $CC, gcc, cc): the FMUs' export library is compiled "
        "from fmu/export (fmi2Functions.c).  Install one, e.g. apt-get install gcc (./build.sh "
        "does so when run as root)"
    )


# the win64 DLL: cross-compiled with mingw-w64 (Debian's gcc-mingw-w64-x86-64); it links
# only Windows' own DLLs (kernel32, advapi32, msvcrt)
MINGW = "x86_64-w64-mingw32-gcc"
WIN64_FLAGS = ["-O2", "-shared", "-Wall", "-Wextra", "-std=gnu11", "-D__USE_MINGW_ANSI_STDIO=1"]


def windows_compiler() -> str | None:
    """The mingw-w64 cross compiler (``$PRHTS_MINGW_CC``, else x86_64-w64-mingw32-gcc)."""
    return shutil.which(os.environ.get("PRHTS_MINGW_CC") or MINGW)


def command(out: Path, platform: str = "linux64") -> list[str]:
    sources = [f"-I{EXPORT}", "-o", str(out), *map(str, SOURCES)]
    if platform == "win64":
        cc = windows_compiler()
        if cc is None:
            raise ExportLibraryError(
                f"no mingw-w64 cross compiler ({MINGW}) for the win64 binary: apt-get install "
                "gcc-mingw-w64-x86-64 (./build.sh does so when run as root)"
            )
        # the same sources give the same DLL: no PE timestamp, and a fixed image base (the
        # automatic one is derived from the output file's path)
        return [
            cc,
            *WIN64_FLAGS,
            *sources,
            "-static-libgcc",
            "-Wl,--no-insert-timestamp",
            "-Wl,--disable-auto-image-base",
            "-ladvapi32",
        ]
    # e.g. "-fsanitize=address,undefined -fno-sanitize-recover=all" (docs/pythonfmu_faults.md)
    extra = os.environ.get(EXTRA_FLAGS_ENV, "").split()
    return [compiler(), *FLAGS, *extra, *sources, *system_libraries()]


def system_libraries() -> list[str]:
    """The linux64 library's link flags for libdl and libpthread.  With glibc they are
    needed by name: before glibc 2.34 the dl* functions python_runtime.c binds (their
    GLIBC_2.2.5 versions, for manylinux2014) and the pthread ones are there, not in libc
    (since 2.34 both are empty stubs, and -ldl finds only the static, empty libdl.a)."""
    if platform.libc_ver()[0] == "glibc":
        return ["-Wl,--no-as-needed", "-l:libdl.so.2", "-l:libpthread.so.0"]
    return ["-ldl", "-lpthread"]


def build(out: Path, platform: str = "linux64") -> Path:
    """Compile the library for ``platform`` (linux64, win64) to ``out``; warnings are
    printed (there should be none)."""
    if platform == "linux64" and not sys.platform.startswith("linux"):
        raise ExportLibraryError(f"the linux64 library is built on Linux only (not {sys.platform})")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = command(out, platform)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ExportLibraryError(
            f"compiling {SOURCE.name} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}"
        )
    if proc.stderr.strip():
        print(f"warning: {SOURCE.name}: compiler output:\n{proc.stderr.strip()}", file=sys.stderr)
    return out
