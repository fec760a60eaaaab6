"""Our FMI 2.0 export library (fmu/export/prhts_fmi2.c), which replaced PythonFMU's binary:
built without warnings, loadable without libpython, and free of PythonFMU 0.7's faults
(docs/pythonfmu_faults.md): an error is fmi2Error and leaves the instance usable, the FMU
script runs once, sys.path gets the resources once, a native host needs no LD_PRELOAD."""

import gc
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from fmu_host import Host

from fmu import export_library

HERE = Path(__file__).resolve().parent


def test_compiles_without_warnings(tmp_path):
    cmd = export_library.command(tmp_path / "lib.so")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == "", proc.stderr


@pytest.mark.parametrize("model", ["PlanetaryGearTrain", "TorqueConverter"])
def test_fmu_carries_our_linux64_binary_only(fmu_paths, model, tmp_path):
    with zipfile.ZipFile(fmu_paths[model]) as z:
        binaries = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
        assert binaries == [f"binaries/linux64/{model}.so"]
        lib = tmp_path / f"{model}.so"
        lib.write_bytes(z.read(binaries[0]))
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    symbols = subprocess.run(["nm", "-D", str(lib)], capture_output=True, text=True).stdout
    undefined = [line.split()[-1] for line in symbols.splitlines() if " U " in line]
    assert not [s for s in undefined if s.startswith(("Py", "_Py"))], undefined  # via dlsym
    exported = {line.split()[-1] for line in symbols.splitlines() if " T " in line}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2SerializeFMUstate"} <= exported
    assert all(s.startswith("fmi2") for s in exported), exported


def test_error_is_fmi2Error_and_the_instance_survives_collections(fmu_paths):
    """PythonFMU 0.7 released the instance once too often per exception (fault 1): five
    errors and collections in a row crashed the process."""
    for i in range(5):
        host = Host(fmu_paths["TorqueConverter"], f"i{i}")
        with pytest.raises(FMICallException) as err:
            host.fmu.getReal([99999])
        assert err.value.status == 3  # fmi2Error, not fmi2Fatal
        gc.collect()
        _garbage = [{"k": k} for k in range(20000)]
        host.init()
        host.fmu.doStep(0.0, 1.5e-5)
        host.fmu.reset()
        gc.collect()
        host.fmu.freeInstance()


def test_script_runs_once_and_sys_path_grows_once(fmu_paths):
    """PythonFMU 0.7 evaluated the FMU script again at every fmi2Instantiate and inserted
    the resources folder each time (fault 2)."""
    hosts = [Host(fmu_paths["PlanetaryGearTrain"], f"p{i}") for i in range(4)]
    resources = str(Path(hosts[0].fmu.unzipDirectory) / "resources")
    for host in hosts:
        host.fmu.freeInstance()
    gc.collect()
    classes = [  # (type(o), not isinstance: a dead weak proxy in the heap would raise)
        o
        for o in gc.get_objects()
        if issubclass(type(o), type) and o.__name__ == "PlanetaryGearTrain"
    ]
    assert len(classes) == 1
    assert sys.path.count(resources) == 1


def test_warnings_and_errors_are_logged_without_logging_on(fmu_paths):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from orchestration.cosim.fmu_unit import make_callbacks

    path = str(fmu_paths["TorqueConverter"])
    md = read_model_description(path)
    log = []
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(path),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="quiet",
    )
    fmu.instantiate(callbacks=make_callbacks(log), loggingOn=False)
    with pytest.raises(FMICallException):
        fmu.getReal([99999])
    fmu.freeInstance()
    assert log == [(3, "fmi2GetReal: unknown value reference 99999")]


def test_wrong_guid_is_refused(fmu_paths):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from orchestration.cosim.fmu_unit import make_callbacks

    path = str(fmu_paths["TorqueConverter"])
    md = read_model_description(path)
    fmu = FMU2Slave(
        guid="{not-this-fmu}",
        unzipDirectory=extract(path),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="guid",
    )
    log = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=make_callbacks(log))
    assert log == [(3, f"fmi2Instantiate: GUID {{not-this-fmu}} is not this FMU's ({md.guid})")]


def test_native_host_needs_no_libpython_preload(fmu_paths, tmp_path):
    """A C program that dlopens the FMU binary, in an environment without LD_PRELOAD,
    PYTHONHOME or a useful PATH: the library loads libpython and starts it itself."""
    cc = shutil.which(os.environ.get("CC") or "gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = tmp_path / "c_host"
    subprocess.run(
        [cc, "-O1", "-Wall", "-Wextra", f"-I{export_library.SOURCE.parent}", "-o", str(exe)]
        + [str(HERE / "c_host.c"), "-ldl"],
        check=True,
    )
    unpacked = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_paths["TorqueConverter"]) as z:
        z.extractall(unpacked)
        guid = re.search(r' guid="([^"]+)"', z.read("modelDescription.xml").decode())[1]
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    env["PATH"] = "/usr/bin:/bin"
    binary = unpacked / "binaries" / "linux64" / "TorqueConverter.so"
    proc = subprocess.run(
        [str(exe), str(binary), (unpacked / "resources").as_uri(), guid, "20"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert "values " in out and "done" in out, out
    assert "bad reference: status 3" in out, out
    assert "fmi2GetReal: unknown value reference 4000000000" in out, out
    assert "terminate: status 0" in out, out
