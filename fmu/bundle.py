"""Stage one FMU's sources: the slave script plus a private copy of the physics core.

``stage`` lays them out for PythonFMU's builder: the script next to the core package
(``prhts_pgt``, ``prhts_tc``).  The copy is the same source except ``_kernel.py``, which
becomes the identity decorator that records the equation functions: an FMU runs on a
bare interpreter; when numba is importable in the host process, ``compiled.py`` compiles
the recorded functions from this same source.

``runtime_resources`` then makes what the FMU carries in ``resources/``: one package
whose name carries a hash of its contents (``prhts_pgt_<hash>``), holding the core, the
slave script as ``model.py`` and its own copy of PythonFMU's slave API as
``pythonfmu/``, every import among them relative.  The export library imports that
package from its folder under its own name: two builds of one FMU in one process each run
their own code, and the host's ``sys.path`` and its own ``pythonfmu`` stay as they were.
"""

import hashlib
import re
import shutil
from pathlib import Path

import pythonfmu

from prhts import __version__

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "prhts"
CORE_MODULES = (
    "gear_train.py",
    "torque_converter.py",
    "fmu_ode.py",
    "parameters.py",
    "operating_point.py",
)

IDENTITY_KERNEL = '''"""FMU copy: equations stay plain Python; compiled.py may compile the recorded ones."""

KERNELS = []  # every equation function, for compiled.py


def kernel(function):
    KERNELS.append(function)
    return function
'''

# model identifier -> name of its private core package
MODELS = {"PlanetaryGearTrain": "prhts_pgt", "TorqueConverter": "prhts_tc"}


def stage(model: str, dest: Path) -> Path:
    """Copy the slave script and its core package into ``dest``; return the script path."""
    package = dest / MODELS[model]
    if dest.exists():
        shutil.rmtree(dest)
    package.mkdir(parents=True)
    for name in CORE_MODULES:
        shutil.copy2(CORE / name, package / name)
    (package / "_kernel.py").write_text(IDENTITY_KERNEL)
    (package / "__init__.py").write_text(
        f'"""Physics core of prhts, bundled for {model}."""\n\n__version__ = "{__version__}"\n'
    )
    shutil.copy2(ROOT / "fmu" / "slave_support.py", package / "slave.py")
    shutil.copy2(ROOT / "fmu" / "compiled.py", package / "compiled.py")
    script = dest / f"{model}.py"
    shutil.copy2(ROOT / "fmu" / model / f"{model}.py", script)
    return script


def relative_imports(text: str, package: str) -> str:
    """``text`` with its imports of ``package`` and of pythonfmu made relative (for a
    module directly inside the FMU's own package)."""
    text = re.sub(rf"^(\s*)from {package}\b\.?", r"\1from .", text, flags=re.M)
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


def runtime_resources(model: str, staged: Path) -> dict:
    """The FMU's ``resources/`` (path inside the FMU -> bytes) from a ``stage`` folder."""
    core = MODELS[model]
    files = {}
    for path in sorted((staged / core).glob("*.py")):
        files[path.name] = relative_imports(path.read_text(), core).encode()
    files["model.py"] = relative_imports((staged / f"{model}.py").read_text(), core).encode()
    return package_resources(core, files)
