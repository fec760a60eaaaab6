"""Build PlanetaryGearTrain.fmu and TorqueConverter.fmu into build/fmu/.

Usage: python -m fmu.build [--dest build/fmu]
"""

import argparse
import importlib.util
import sys
import tempfile
import zipfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

from . import bundle
from .model_description import complete

# outputs that read an input directly (shaft damping): model structure dependencies
FEEDTHROUGH = {
    "PlanetaryGearTrain": {},
    "TorqueConverter": {
        "tau_pump": ("omega_pump", "omega_pump_rate"),
        "tau_turbine": ("omega_turbine", "omega_turbine_rate"),
        "torque_stator": ("omega_pump", "omega_pump_rate", "omega_turbine", "omega_turbine_rate"),
    },
}


def _units(script: Path, model: str) -> dict:
    """Instantiate the staged slave once to collect the unit of every variable."""
    sys.path.insert(0, str(script.parent))
    try:
        spec = importlib.util.spec_from_file_location(f"_units_{model}", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        slave = getattr(module, model)(instance_name="units", resources=str(script.parent))
        return slave.units
    finally:
        sys.path.remove(str(script.parent))
        for name in [n for n in sys.modules if n.split(".")[0] == bundle.MODELS[model]]:
            del sys.modules[name]


def build(model: str, dest: Path) -> Path:
    """Build one FMU and complete its model description; return the FMU path."""
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"prhts_{model}_") as tmp:
        script = bundle.stage(model, Path(tmp) / "stage")
        units = _units(script, model)
        package = script.parent / bundle.MODELS[model]
        fmu = FmuBuilder.build_FMU(
            script,
            dest=dest,
            project_files=[package],
            needsExecutionTool=False,
            canGetAndSetFMUstate=True,
            canSerializeFMUstate=True,
        )
        sys.modules.pop(model, None)
        patched = Path(tmp) / "patched.fmu"
        with (
            zipfile.ZipFile(fmu) as src,
            zipfile.ZipFile(patched, "w", zipfile.ZIP_DEFLATED) as out,
        ):
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete(data, units, FEEDTHROUGH[model])
                out.writestr(item, data)
        Path(fmu).write_bytes(patched.read_bytes())
    return Path(fmu)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=Path("build/fmu"), help="output folder")
    args = parser.parse_args(argv)
    for model in bundle.MODELS:
        print(build(model, args.dest))
    return 0


if __name__ == "__main__":
    sys.exit(main())
