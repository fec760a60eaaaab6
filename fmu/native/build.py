"""Build the native FMUs, PlanetaryGearTrainNative.fmu and TorqueConverterNative.fmu.

Each has the variables (value references, units, start values, ranges) of its PythonFMU
twin: its model description (fmu/model_description.py) and its C variable table come from
their shared spec (fmu/runtime/spec.py); no PythonFMU FMU is built for it.  Its C is
generated from the prhts equations (generate.py), behind the one FMI front end
(fmu/export/fmi2Functions.c) through the native back end (backend.c): binaries/linux64 (gcc) and, when the mingw-w64 cross compiler is there,
binaries/win64, and the C itself in sources/ (an importer can compile it for another
platform, e.g. macOS).  No Python at run time.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

from prhts import __version__

from .. import export_library, model_description, reproducible
from ..runtime.spec import MODELS, model_spec
from . import generate

HERE = Path(__file__).resolve().parent
# the one FMI front end and its headers (fmu/export), over this back end (backend.c)
SHARED = {
    name: export_library.EXPORT / name
    for name in ("fmi2Functions.c", "model.h", "prhts_fmi2.h", "fmi2_modes.h", "fmu_state.h")
}
# the arithmetic as numba's: no contraction into fused multiply-adds, no fast math (-O3
# changes no result: bit-identical to -O2 and to numba, measured; 16 % faster than -O2)
FLAGS = ["-O3", "-std=gnu11", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra"]
QUIET = ["-Wno-unused-variable", "-Wno-unused-but-set-variable", "-Wno-unused-parameter"]
SUFFIX = {"linux64": ".so", "win64": ".dll"}
EXTRA_FLAGS_ENV = "PRHTS_NATIVE_CFLAGS"  # more flags for the linux64 binary (sanitizers)
GENERATOR = f"prhts {__version__} native C generated from the prhts equations (fmu/native)"


GUID_TOKEN = "@PRHTS_GUID@"
C_FILES = (
    "fmi2Functions.c",
    "backend.c",
    "model.c",
    "equations.c",
)  # compiled, and listed in <SourceFiles>


class NativeBuildError(RuntimeError):
    """A native FMU cannot be built (no compiler, a compile error)."""


def sources(model: str, xml: bytes) -> tuple[dict, str]:
    """({file name: C text} of the native twin of ``model``, its GUID); ``xml``: the model
    description the FMU will carry (with the GUID placeholder), hashed into the GUID."""
    equations, header = generate.equations()
    # model.c with a placeholder for the GUID, which is a hash of everything (itself too)
    model_c = generate.model_source(model_spec(model), GUID_TOKEN)
    files = {
        "equations.c": equations,
        "equations.h": header,
        "backend.c": (HERE / "backend.c").read_text(),
        **{name: path.read_text() for name, path in SHARED.items()},
    }
    digest = hashlib.sha256(xml)
    for name, text in sorted({**files, "model.c": model_c}.items()):
        digest.update(name.encode() + b"\0" + text.encode() + b"\0")
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "prhts-native:" + digest.hexdigest())) + "}"
    files["model.c"] = model_c.replace(GUID_TOKEN, guid)
    return files, guid


def compile_library(files: dict, out: Path, platform: str) -> Path:
    """Compile the native FMU's C for ``platform`` (linux64, win64) to ``out``."""
    with tempfile.TemporaryDirectory(prefix="prhts_native_") as tmp:
        for name, text in files.items():
            (Path(tmp) / name).write_text(text)
        c_files = [str(Path(tmp) / n) for n in C_FILES]
        if platform == "linux64":
            cmd = [export_library.compiler(), *FLAGS, *QUIET, "-fPIC", "-shared"]
            cmd += ["-fvisibility=hidden", f"-I{tmp}", *c_files, "-o", str(out), "-lm"]
            # e.g. "-fsanitize=address,undefined -fno-sanitize-recover=all" (docs/native.md)
            cmd += os.environ.get(EXTRA_FLAGS_ENV, "").split()
        elif platform == "win64":
            cc = export_library.windows_compiler()
            if cc is None:
                raise NativeBuildError(f"no {export_library.MINGW} for the win64 binary")
            cmd = [cc, *FLAGS, *QUIET, "-shared", f"-I{tmp}", *c_files, "-o", str(out)]
            cmd += ["-static-libgcc", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base"]
        else:
            raise NativeBuildError(f"unknown platform {platform}")
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise NativeBuildError(f"compiling for {platform} failed:\n{proc.stderr.strip()}")
        if proc.stderr.strip():
            print(f"warning: {platform} compiler output:\n{proc.stderr.strip()}", file=sys.stderr)
    return out


def description(model: str, source_files: tuple) -> bytes:
    """The native FMU's model description, from the spec of ``model`` (the PythonFMU
    twin's, with the native identifier, generation tool and C sources), its GUID still
    the placeholder."""
    spec = model_spec(model)
    root = model_description.tree(
        spec,
        generate.native_identifier(spec),
        GENERATOR,
        spec.description + " (native C, no Python)",
        GUID_TOKEN,
        source_files,
        {
            "compiled": "no effect in the native FMU (its equations are always compiled C); "
            "kept so that both variants have the same variables"
        },
    )
    return model_description.to_bytes(root)


def build(model: str, dest: Path, platforms=None) -> Path:
    """Build the native twin of PythonFMU model ``model`` into ``dest``; returns its path."""
    identifier = generate.native_identifier(model_spec(model))
    xml = description(model, C_FILES)
    files, guid = sources(model, xml)
    platforms = platforms or (
        ["linux64", "win64"] if export_library.windows_compiler() else ["linux64"]
    )
    entries = {f"sources/{name}": text.encode() for name, text in files.items()}
    with tempfile.TemporaryDirectory(prefix="prhts_native_lib_") as tmp:
        for platform in platforms:
            lib = compile_library(files, Path(tmp) / f"lib{SUFFIX[platform]}", platform)
            entries[f"binaries/{platform}/{identifier}{SUFFIX[platform]}"] = lib.read_bytes()
    xml = xml.replace(GUID_TOKEN.encode(), guid.encode())
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / f"{identifier}.fmu"
    reproducible.write_zip(out, {"modelDescription.xml": xml, **dict(sorted(entries.items()))})
    return out


def build_all(dest: Path) -> list[Path]:
    """Both native FMUs into ``dest``."""
    if export_library.windows_compiler() is None:
        print(
            f"warning: no {export_library.MINGW}: the native FMUs get no win64 binary "
            "(apt-get install gcc-mingw-w64-x86-64)",
            file=sys.stderr,
        )
    return [build(model, dest) for model in MODELS]
