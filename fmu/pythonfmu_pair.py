"""The PythonFMU pair: PlanetaryGearTrain.fmu and TorqueConverter.fmu, built by PythonFMU's
builder from their slave scripts, with our export library as their binaries and a completed
model description.  A module of its own so that both the command line (fmu/build.py) and
the native twins' build (fmu/native/build.py, which starts from this pair's model
descriptions) import it, and neither imports the other.
"""

import sys
import tempfile
import zipfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

from . import bundle, export_library, reproducible
from .model_description import complete
from .runtime.spec import INPUT, OUTPUT, PARAMETER, START, model_spec

# PythonFMU's prebuilt export binaries are replaced by ours (fmu/export/prhts_fmi2.c,
# docs/pythonfmu_faults.md): binaries/linux64/<model>.so and, when the mingw-w64 cross
# compiler is there, binaries/win64/<model>.dll, from the same sources.
SUFFIX = {"linux64": ".so", "win64": ".dll"}


def _declarations(model: str) -> tuple[dict, dict, dict]:
    """From the model's spec: the unit of every variable that has one, the inputs each
    output reads directly and the exact start value of every Real parameter and input
    (PythonFMU writes 16 digits)."""
    variables = model_spec(model).variables
    units = {v.name: v.unit for v in variables if v.unit is not None}
    dependencies = {v.name: v.depends_on for v in variables if v.role == OUTPUT}
    starts = {
        v.name: v.start
        for v in variables
        if v.type == "Real" and v.role in (PARAMETER, START, INPUT)
    }
    return units, dependencies, starts


def install_library(
    fmu: Path, model: str, libraries: dict, description=None, resources: dict | None = None
) -> None:
    """Rewrite the PythonFMU-built ``fmu`` with our export ``libraries`` (platform ->
    file) as its only binaries (``binaries/linux64/<model>.so``, ...); ``description(xml
    bytes, the other entries) -> bytes`` may rewrite its modelDescription.xml, and
    ``resources`` (path -> bytes) replaces its resources.  The FMU's bytes depend on its
    contents only (``reproducible.write_zip``)."""
    binaries = {
        f"binaries/{platform}/{model}{SUFFIX[platform]}": Path(library).read_bytes()
        for platform, library in libraries.items()
    }
    with zipfile.ZipFile(fmu) as src:
        entries = {
            item.filename: src.read(item.filename)
            for item in src.infolist()
            if not item.is_dir()
            and not item.filename.startswith("binaries/")  # PythonFMU's: replaced by ours
            and not (resources is not None and item.filename.startswith("resources/"))
        }
    entries.update(binaries, **(resources or {}))
    xml = entries.pop("modelDescription.xml")
    content = {name: entries[name] for name in sorted(entries)}
    if description is not None:
        xml = description(xml, content)
    reproducible.write_zip(fmu, {"modelDescription.xml": xml, **content})


def build(model: str, dest: Path, libraries: dict) -> Path:
    """Build one FMU with our export ``libraries`` (platform -> file) and complete its
    model description; return the FMU path."""
    dest.mkdir(parents=True, exist_ok=True)
    script = bundle.script(model)
    units, dependencies, starts = _declarations(model)
    with tempfile.TemporaryDirectory(prefix=f"prhts_{model}_") as tmp:
        staged = Path(tmp) / f"{model}.py"  # (the builder wants the script alone in a folder)
        staged.write_bytes(script.read_bytes())
        fmu = FmuBuilder.build_FMU(
            staged,
            dest=dest,
            needsExecutionTool=False,
            canGetAndSetFMUstate=True,
            canSerializeFMUstate=True,
            canInterpolateInputs=True,
        )
        sys.modules.pop(model, None)
    install_library(
        Path(fmu),
        model,
        libraries,
        lambda xml, content: complete(xml, units, dependencies, content, starts),
        bundle.runtime_resources(model),
    )
    return Path(fmu)


def build_pair(out: Path) -> list[Path]:
    """Both PythonFMU FMUs into ``out``, with our export library for linux64 and, when the
    mingw-w64 cross compiler is there, win64."""
    with tempfile.TemporaryDirectory(prefix="prhts_export_") as tmp:
        libraries = {"linux64": export_library.build(Path(tmp) / "prhts_fmi2.so")}
        if export_library.windows_compiler() is not None:
            libraries["win64"] = export_library.build(Path(tmp) / "prhts_fmi2.dll", "win64")
        else:
            print(
                f"warning: no {export_library.MINGW}: the FMUs get no win64 binary "
                "(apt-get install gcc-mingw-w64-x86-64)",
                file=sys.stderr,
            )
        return [build(model, out, libraries) for model in bundle.MODELS]
