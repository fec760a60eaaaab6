"""Stage one FMU's sources: the slave script plus a private copy of the physics core.

Each FMU carries the core under its own package name (``prhts_pgt``, ``prhts_tc``) so
both FMUs, and the installed ``prhts``, load side by side in one process.  The copy is
the same source except ``_kernel.py``, which becomes the identity decorator that records
the equation functions: an FMU runs on a bare interpreter; when numba is importable in
the host process, ``compiled.py`` compiles the recorded functions from this same source.
"""

import shutil
from pathlib import Path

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
