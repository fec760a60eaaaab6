"""fmu-manipulation-toolbox, an independent FMI tool: its conformity and semantic checks
find no error in either FMU or their native twins, and a container FMU it builds from our
SSP (no input left unconnected: the FMUs have no extra slope inputs) runs in FMPy, with
either pair."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

pytest.importorskip("fmu_manipulation_toolbox")
BIN = Path(sys.executable).parent


def _tool(name: str) -> str:
    exe = BIN / name
    if not exe.exists():
        pytest.skip(f"no {name} next to {sys.executable}")
    return str(exe)


@pytest.mark.parametrize("variant", ["python", "native"])
@pytest.mark.parametrize("model", ["PlanetaryGearTrain", "TorqueConverter"])
def test_fmutool_check_finds_no_error(fmu_paths, native_paths, model, variant):
    path = (fmu_paths if variant == "python" else native_paths)[model]
    proc = subprocess.run(
        [_tool("fmutool"), "-input", str(path), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "This FMU seems to be compliant with FMI-2.0." in out, out
    assert "No semantic error against the FMI-2 standard." in out, out
    assert "ERROR" not in out, out


@pytest.mark.parametrize("variant", ["python", "native"])
def test_a_container_of_the_ssp_builds_without_errors_and_runs(
    fmu_paths, native_paths, tmp_path, variant
):
    from orchestration.cosim.system import FMU_FILES, NATIVE_FMU_FILES, write_prhts_ssp

    paths, files = (
        (fmu_paths, FMU_FILES) if variant == "python" else (native_paths, NATIVE_FMU_FILES)
    )
    ssp = write_prhts_ssp(tmp_path / "PRHTS.ssp", paths["TorqueConverter"].parent, files=files)
    proc = subprocess.run(
        [_tool("fmucontainer"), "-container", ssp.name],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "ERROR" not in out, out
    unconnected = [line for line in out.splitlines() if "Input" in line and "not connected" in line]
    assert not unconnected, unconnected
    container = tmp_path / "PRHTS.fmu"
    assert container.exists(), out
    r = simulate_fmu(str(container), stop_time=0.006, output_interval=1e-3)
    gear = "planetarygeartrain" if variant == "python" else "planetarygeartrainnative"
    omega_sun = r[f"{gear}.omega_sun"]
    assert np.all(np.isfinite(omega_sun))
    assert 380 < omega_sun[-1] < 480  # the operating point's sun speed, about 430 rad/s
    shutil.rmtree(tmp_path / "PRHTS.dir", ignore_errors=True)
