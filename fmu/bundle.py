"""What each FMU carries in ``resources/``: one package whose name carries a hash of its
contents (``prhts_pgt_<hash>``, ``prhts_tc_<hash>``), holding a copy of the physics core
(``prhts/``), of the FMU runtime (``fmu/runtime/``), the slave script as ``model.py``, and
PythonFMU's slave API as ``pythonfmu/``, every import among them made relative.  The
sources import and run in place, on the installed ``prhts`` and ``fmu``; only the copies
are rewritten.

The core's copy is the same source except ``_kernel.py``, which becomes the identity
decorator that records the equation functions: an FMU runs on a bare interpreter; when
numba is importable in the host process, ``compiled.py`` compiles the recorded functions
from this same source.

The export library imports that package from its folder under its own name: two builds of
one FMU in one process each run their own code, and the host's ``sys.path`` and its own
``pythonfmu`` stay as they were.
"""

import hashlib
import re
from pathlib import Path

import pythonfmu

from prhts import __version__

ROOT = Path(__file__).resolve().parent.parent
CORE_MODULES = (
    "gear_train.py",
    "torque_converter.py",
    "fmu_ode.py",
    "parameters.py",
    "operating_point.py",
    "numerics.py",
    "contact.py",
    "roots.py",
    "subsystems.py",
    "integrator.py",
    "system.py",
    "packing.py",
)
RUNTIME_MODULES = ("slave.py", "equations.py", "compiled.py", "spec.py")

IDENTITY_KERNEL = '''"""FMU copy: equations stay plain Python; compiled.py may compile the recorded ones."""

KERNELS = []  # every equation function, for compiled.py


def kernel(function):
    KERNELS.append(function)
    return function
'''

# model identifier -> name of its private core package
MODELS = {"PlanetaryGearTrain": "prhts_pgt", "TorqueConverter": "prhts_tc"}


def script(model: str, root: Path = ROOT) -> Path:
    """The slave script of ``model`` (runs in place; PythonFMU's builder reads it)."""
    return root / "fmu" / model / f"{model}.py"


def relative_imports(text: str, package: str) -> str:
    """``text`` with its imports of ``package`` and of pythonfmu made relative (for a
    module directly inside the FMU's own package, where its contents are copied)."""
    text = re.sub(rf"^(\s*)from {re.escape(package)}\b\.?", r"\1from .", text, flags=re.M)
    return re.sub(r"^(\s*)from pythonfmu\b", r"\1from .pythonfmu", text, flags=re.M)


def package_resources(base: str, files: dict) -> dict:
    """``resources/`` (path inside the FMU -> bytes) of a package ``<base>_<hash>`` holding
    ``files`` (name -> bytes; ``model.py`` holds the slave class) and PythonFMU's slave
    API as ``pythonfmu/``, named in ``slavemodule.txt`` for the export library."""
    files = dict(files)
    for path in sorted(Path(pythonfmu.__file__).parent.glob("*.py")):
        files[f"pythonfmu/{path.name}"] = path.read_bytes()
    digest = hashlib.sha256()
    for name, data in sorted(files.items()):
        digest.update(name.encode() + b"\0" + data + b"\0")
    package = f"{base}_{digest.hexdigest()[:12]}"
    out = {f"resources/{package}/{name}": data for name, data in files.items()}
    out["resources/slavemodule.txt"] = f"{package}\n".encode()
    return out


def runtime_resources(model: str, root: Path = ROOT) -> dict:
    """The FMU's ``resources/`` (path inside the FMU -> bytes) from the sources in
    ``root`` (this checkout, or the installed package)."""

    def copied(path: Path) -> bytes:
        text = relative_imports(path.read_text(), "prhts")
        return relative_imports(text, "fmu.runtime").encode()

    files = {name: copied(root / "prhts" / name) for name in CORE_MODULES}
    files["_kernel.py"] = IDENTITY_KERNEL.encode()
    files["__init__.py"] = (
        f'"""Physics core of prhts, bundled for {model}."""\n\n__version__ = "{__version__}"\n'
    ).encode()
    for name in RUNTIME_MODULES:
        files[name] = copied(root / "fmu" / "runtime" / name)
    files["model.py"] = copied(script(model, root))
    return package_resources(MODELS[model], files)
