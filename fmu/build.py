"""Build PlanetaryGearTrain.fmu and TorqueConverter.fmu into build/fmu/.

Usage: python -m fmu.build [--out build/fmu]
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


def _declarations(script: Path, model: str) -> tuple[dict, dict]:
    """Instantiate the staged slave once: the unit of every variable and the inputs
    each output reads directly (declared next to the output, in ``add_output``)."""
    sys.path.insert(0, str(script.parent))
    try:
        spec = importlib.util.spec_from_file_location(f"_units_{model}", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        slave = getattr(module, model)(instance_name="units", resources=str(script.parent))
        return slave.units, slave.dependencies
    finally:
        sys.path.remove(str(script.parent))
        for name in [n for n in sys.modules if n.split(".")[0] == bundle.MODELS[model]]:
            del sys.modules[name]


def build(model: str, dest: Path) -> Path:
    """Build one FMU and complete its model description; return the FMU path."""
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"prhts_{model}_") as tmp:
        script = bundle.stage(model, Path(tmp) / "stage")
        units, dependencies = _declarations(script, model)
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
                    data = complete(data, units, dependencies)
                out.writestr(item, data)
        Path(fmu).write_bytes(patched.read_bytes())
    return Path(fmu)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as every command of the project
        print(f"error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def main(argv=None) -> int:
    parser = _Parser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--out", "--dest", dest="out", type=Path, default=Path("build/fmu"), help="output folder"
    )
    args = parser.parse_args(argv)
    try:
        for model in bundle.MODELS:
            print(build(model, args.out))
    except OSError as err:
        print(f"error: cannot build the FMUs into {args.out}: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
