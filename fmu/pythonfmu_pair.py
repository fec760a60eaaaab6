"""The PythonFMU pair: PlanetaryGearTrain.fmu and TorqueConverter.fmu, built by PythonFMU's
builder from their slave scripts, with our export library as their binaries and our model
description (fmu/model_description.py, from the spec).  A module of its own so that the
command line (fmu/build.py) imports it apart from the native twins' build.
"""

import sys
import tempfile
import zipfile
from pathlib import Path

import pythonfmu
from pythonfmu.builder import FmuBuilder

from prhts import __version__

from . import bundle, export_library, model_description, reproducible
from .runtime.spec import model_spec

# PythonFMU's prebuilt export binaries are replaced by ours (the one FMI front end, fmu/export/fmi2Functions.c, over its Python back end,
# docs/pythonfmu_faults.md): binaries/linux64/<model>.so and, when the mingw-w64 cross
# compiler is there, binaries/win64/<model>.dll, from the same sources.
SUFFIX = {"linux64": ".so", "win64": ".dll"}
# the binary and the bundle are ours; PythonFMU provides the slave API the model code uses
GENERATION_TOOL = f"prhts {__version__} (slave API: PythonFMU {pythonfmu.__version__})"


def pythonfmu_description(model: str, content: dict) -> bytes:
    """The model description of ``model``'s PythonFMU FMU, from its spec, with the GUID
    of its ``content`` (the FMU's other entries, name -> bytes)."""
    spec = model_spec(model)
    root = model_description.tree(spec, model, GENERATION_TOOL, spec.description)
    root.set("guid", model_description.content_guid(root, content))
    return model_description.to_bytes(root)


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
    """Build one FMU with our export ``libraries`` (platform -> file) and our model
    description; return the FMU path."""
    dest.mkdir(parents=True, exist_ok=True)
    script = bundle.script(model)
    with tempfile.TemporaryDirectory(prefix=f"prhts_{model}_") as tmp:
        staged = Path(tmp) / f"{model}.py"  # (the builder wants the script alone in a folder)
        staged.write_bytes(script.read_bytes())
        fmu = FmuBuilder.build_FMU(staged, dest=dest)  # (its description is replaced)
        sys.modules.pop(model, None)
    install_library(
        Path(fmu),
        model,
        libraries,
        lambda _, content: pythonfmu_description(model, content),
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
