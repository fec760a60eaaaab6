import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "build" / "fmu"
# the tests' own helpers (fmu_host) import by plain name; the project itself comes from
# wherever it is installed (CI: a wheel in a fresh venv, see build.sh)
sys.path.insert(0, str(Path(__file__).resolve().parent))


def pytest_report_header(config):
    import prhts

    return f"prhts {prhts.__version__} from {Path(prhts.__file__).parent}"


def pytest_configure(config):
    if os.environ.get("PRHTS_TEST_INSTALLED"):  # CI: never the source tree by accident
        import prhts

        if Path(prhts.__file__).resolve().parent == ROOT / "prhts":
            raise pytest.UsageError(f"prhts imported from the source tree: {prhts.__file__}")


@pytest.fixture(scope="session")
def fmu_paths():
    """The two built FMUs (built here if ./build.sh has not built them yet)."""
    paths = {m: FMU_DIR / f"{m}.fmu" for m in ("PlanetaryGearTrain", "TorqueConverter")}
    if not all(p.exists() for p in paths.values()):
        from fmu.build import main

        main(["--out", str(FMU_DIR)])
    return paths


NATIVE_DIR = ROOT / "build" / "fmu-native"


@pytest.fixture(scope="session")
def native_paths():
    """The two native FMUs (built here if ./build.sh has not built them yet), by the
    model they mirror."""
    paths = {m: NATIVE_DIR / f"{m}Native.fmu" for m in ("PlanetaryGearTrain", "TorqueConverter")}
    if not all(p.exists() for p in paths.values()):
        from fmu.build import main

        main(["--native", "--out", str(NATIVE_DIR)])
    return paths
