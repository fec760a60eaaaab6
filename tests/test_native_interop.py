"""The native pair where the PythonFMU pair goes: our master and sweep points, prhts check,
libcosim's SSP loader and ecos, each on the native pair's SSP (prhts ssp --native).

The native FMUs compute what their twins compute, bit for bit, so every host's run of
the native SSP equals its run of the PythonFMU SSP exactly (or to round-off where a host
itself differs between runs).
"""

import numpy as np
import pytest
from test_interop import ECOS, STEP_NS, M, assert_round_off, ecos, run_ecos  # noqa: F401

from orchestration.cosim.system import NATIVE_FMU_FILES, write_prhts_ssp
from orchestration.interop.libcosim import run_in_subprocess
from orchestration.studies import check
from orchestration.sweeps.point import PointSpec, compute_point


@pytest.fixture(scope="module")
def ssps(fmu_paths, native_paths, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ssps")
    python = write_prhts_ssp(tmp / "PRHTS.ssp", fmu_paths["PlanetaryGearTrain"].parent)
    native = write_prhts_ssp(
        tmp / "PRHTS-native.ssp", native_paths["PlanetaryGearTrain"].parent, files=NATIVE_FMU_FILES
    )
    return {"python": python, "native": native}


def _point(ssp, omega, lle=0):
    return compute_point(
        PointSpec("Omega", omega, (), "cosim", 60, 30, lle, 16, "extrapolation", str(ssp))
    )


@pytest.mark.parametrize("omega", [1.1, 1.5])
def test_a_sweep_point_on_the_native_pair_equals_the_pythonfmu_pair(ssps, omega):
    """Section points, label and (with states serialized and restored) Benettin's λ."""
    a, b = _point(ssps["python"], omega, lle=20), _point(ssps["native"], omega, lle=20)
    assert a.label != "failed" and b.label != "failed", (a.error, b.error)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.x_dot, b.x_dot)
    assert a.label == b.label and a.lle == b.lle


@pytest.mark.parametrize("omega, label", [(1.1, "P1"), (1.5, "chaos")])
def test_prhts_check_passes_with_the_native_pair(ssps, tmp_path, capsys, omega, label):
    code = check.main(
        ["--ssp", str(ssps["native"]), "--set", f"Omega={omega}", "--out", str(tmp_path)]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "verdict: PASS" in out and f"co-simulation {label}" in out


def test_libcosims_ssp_loader_runs_the_native_ssp_like_the_pythonfmu_one(ssps, tmp_path):
    runs = {
        v: run_in_subprocess(tmp_path / f"{v}.npz", ["--ssp", ssp, "--steps-per-period", M])
        for v, ssp in ssps.items()
    }
    assert runs["native"].step_ns == STEP_NS
    assert_round_off(runs["native"], runs["python"], "libcosim: native vs PythonFMU SSP")


def test_ecos_runs_the_native_ssp_like_the_pythonfmu_one(ecos, ssps, tmp_path):  # noqa: F811
    runs = {}
    for v, ssp in ssps.items():
        (tmp_path / v).mkdir()
        runs[v] = run_ecos(ecos, ssp, 40, tmp_path / v)
    assert set(runs["native"]) == set(runs["python"])
    for name, column in runs["python"].items():
        assert np.array_equal(runs["native"][name], column), name
