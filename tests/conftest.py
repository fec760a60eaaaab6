import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "build" / "fmu"


@pytest.fixture(scope="session")
def fmu_paths():
    """The two built FMUs (built here if ./build.sh has not built them yet)."""
    paths = {m: FMU_DIR / f"{m}.fmu" for m in ("PlanetaryGearTrain", "TorqueConverter")}
    if not all(p.exists() for p in paths.values()):
        sys.path.insert(0, str(ROOT))
        from fmu.build import main

        main(["--dest", str(FMU_DIR)])
    return paths
