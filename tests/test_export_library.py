"""Our FMI 2.0 export library (fmu/export/prhts_fmi2.c), which replaced PythonFMU's binary:
built without warnings, loadable without libpython, and free of PythonFMU 0.7's faults
(docs/pythonfmu_faults.md): an error is fmi2Error and leaves the instance usable, the FMU
script runs once, sys.path gets the resources once, a native host needs no LD_PRELOAD."""

import gc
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


def test_extra_flags_reach_the_linux64_compile(tmp_path, monkeypatch):
    """PRHTS_EXPORT_CFLAGS (a sanitizer build for the fuzzer, docs/pythonfmu_faults.md)."""
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    monkeypatch.setenv(export_library.EXTRA_FLAGS_ENV, "-fsanitize=address -fno-omit-frame-pointer")
    lib = export_library.build(tmp_path / "lib.so")
    symbols = subprocess.run(["nm", "-D", str(lib)], capture_output=True, text=True).stdout
    assert "__asan_init" in symbols


@pytest.mark.parametrize("model", ["PlanetaryGearTrain", "TorqueConverter"])
def test_fmu_carries_our_linux64_and_win64_binaries(fmu_paths, model, tmp_path):
    """Our library for both platforms, and nothing of the building machine in it (no
    libpython path, no Python prefix: the Python is found where the FMU runs)."""
    with zipfile.ZipFile(fmu_paths[model]) as z:
        binaries = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
        assert sorted(binaries) == [f"binaries/linux64/{model}.so", f"binaries/win64/{model}.dll"]
        lib = tmp_path / f"{model}.so"
        lib.write_bytes(z.read(f"binaries/linux64/{model}.so"))
        for name in binaries:
            assert sys.base_prefix.encode() not in z.read(name), name
    if shutil.which("nm") is None:
        pytest.skip("no nm")
    symbols = subprocess.run(["nm", "-D", str(lib)], capture_output=True, text=True).stdout
    undefined = [line.split()[-1] for line in symbols.splitlines() if " U " in line]
    assert not [s for s in undefined if s.startswith(("Py", "_Py"))], undefined  # via dlsym
    exported = {line.split()[-1] for line in symbols.splitlines() if " T " in line}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2SerializeFMUstate"} <= exported
    assert all(s.startswith("fmi2") for s in exported), exported


MANYLINUX2014_GLIBC = (2, 17)  # (CentOS 7's glibc)


@pytest.mark.parametrize("pair", ["python", "native"])
def test_linux64_binaries_need_no_glibc_above_2_17(request, pair, tmp_path):
    """manylinux2014: no dynamic symbol of any linux64 FMU binary has a GLIBC_ version above
    2.17 (the PythonFMU pair's dl* functions were bound to GLIBC_2.34, where they moved
    into libc, and so needed glibc 2.34)."""
    if shutil.which("objdump") is None:
        pytest.skip("no objdump")
    paths = request.getfixturevalue("fmu_paths" if pair == "python" else "native_paths")
    too_new = {}
    for fmu in paths.values():
        with zipfile.ZipFile(fmu) as z:
            for name in z.namelist():
                if name.startswith("binaries/linux64/") and name.endswith(".so"):
                    lib = tmp_path / Path(name).name
                    lib.write_bytes(z.read(name))
                    table = subprocess.run(
                        ["objdump", "-T", str(lib)], capture_output=True, text=True, check=True
                    ).stdout
                    for major, minor, symbol in re.findall(
                        r"\(GLIBC_(\d+)\.(\d+)[.\d]*\)\s+(\S+)", table
                    ):
                        if (int(major), int(minor)) > MANYLINUX2014_GLIBC:
                            too_new.setdefault(name, []).append(f"{symbol}@{major}.{minor}")
    assert not too_new, too_new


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


def test_script_runs_once_and_the_host_path_and_imports_stay(fmu_paths):
    """PythonFMU 0.7 evaluated the FMU script again at every fmi2Instantiate and inserted
    the resources folder each time (fault 2).  Ours imports the FMU's own package once,
    from its folder, and leaves sys.path and the host's own pythonfmu as they were."""
    import pythonfmu

    path_before, api_before = list(sys.path), pythonfmu.__file__
    hosts = [Host(fmu_paths["PlanetaryGearTrain"], f"p{i}") for i in range(4)]
    for host in hosts:
        host.fmu.freeInstance()
    gc.collect()
    classes = [  # (type(o), not isinstance: a dead weak proxy in the heap would raise)
        o
        for o in gc.get_objects()
        if issubclass(type(o), type)
        and o.__name__ == "Equations"
        and o.__module__.startswith("prhts_pgt_")
    ]
    assert len(classes) == 1
    assert sys.path == path_before
    assert "pythonfmu" not in [m.split(".")[0] for m in sys.modules if "prhts_pgt" in m]
    del sys.modules["pythonfmu"]  # a fresh import by the host finds its own copy
    import pythonfmu as again

    assert again.__file__ == api_before
    assert classes[0].__module__.endswith(".equations")


def test_the_package_name_is_a_hash_of_the_build(tmp_path):
    """The same sources give the same package name (a rebuild is reproducible); an edit
    of any of them gives another (so an old and a new build never share a module)."""
    from fmu import bundle

    first = bundle.runtime_resources("TorqueConverter")
    assert first == bundle.runtime_resources("TorqueConverter")
    root = tmp_path / "src"
    for folder in ("prhts", "fmu"):
        shutil.copytree(bundle.ROOT / folder, root / folder)
    ode = root / "prhts" / "fmu_ode.py"
    ode.write_text(ode.read_text() + "\n# edited\n")
    edited = bundle.runtime_resources("TorqueConverter", root)
    names = [r["resources/slavemodule.txt"] for r in (first, edited)]
    assert names[0] != names[1]
    assert all(n.startswith(b"prhts_tc_") for n in names)
    model = next(v for k, v in first.items() if k.endswith("/model.py")).decode()
    assert "from .slave import ModelSlave" in model
    equations = next(v for k, v in first.items() if k.endswith("/equations.py")).decode()
    assert "from .operating_point import" in equations
    assert "from .spec import model_spec" in model
    slave = next(v for k, v in first.items() if k.endswith("/slave.py")).decode()
    assert "from .pythonfmu import" in slave
    spec = next(v for k, v in first.items() if k.endswith("/spec.py")).decode()
    assert "from . import fmu_ode" in spec
    copies = b"".join(v for k, v in first.items() if k.endswith(".py") and "/pythonfmu/" not in k)
    absolute = re.findall(rb"^\s*(?:from|import) (?:prhts|fmu|pythonfmu)\b.*", copies, re.M)
    assert not absolute, absolute


def test_two_builds_of_one_fmu_run_their_own_code(fmu_paths, tmp_path):
    """A second, different build of TorqueConverter in the same process runs its own code,
    not the first one's (the package name carries a hash of the build: the second build
    here is the first with an edited model and its own name, as a rebuild would give)."""
    import zipfile

    first = fmu_paths["TorqueConverter"]
    other = tmp_path / "TorqueConverter.fmu"
    with zipfile.ZipFile(first) as src, zipfile.ZipFile(other, "w") as out:
        package = src.read("resources/slavemodule.txt").decode().strip()
        renamed = package[:-12] + "0" * 12
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == f"resources/{package}/spec.py":  # (the model's declaration)
                data = data.replace(b'"PRHTS torque converter', b'"OTHER BUILD: PRHTS torque')
            if item.filename == "resources/slavemodule.txt":
                data = f"{renamed}\n".encode()
            out.writestr(item.filename.replace(package, renamed), data)
    hosts = Host(first, "first"), Host(other, "second")
    first_spec, second_spec = (
        h.package_module("spec").model_spec("TorqueConverter") for h in hosts
    )
    assert first_spec is not second_spec
    assert "OTHER BUILD" in second_spec.description
    assert "OTHER BUILD" not in first_spec.description
    for h in hosts:
        h.init()
        h.fmu.doStep(0.0, 1e-5)
        h.close()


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
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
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
    assert log == [
        (
            3,
            f"fmi2Instantiate: GUID {{not-this-fmu}} is not this FMU's {md.guid} "
            "(a model description of another build?)",
        )
    ]


def test_another_fmus_resource_location_is_named_as_the_fault(fmu_paths):
    """The right GUID with the resources of another FMU: the resource location is the
    host's fault, and the message says so (it used to blame the GUID)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from orchestration.cosim.fmu_unit import make_callbacks

    path = str(fmu_paths["TorqueConverter"])
    md = read_model_description(path)
    other = extract(str(fmu_paths["PlanetaryGearTrain"]))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(path),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="resources",
    )
    log = []
    callbacks = make_callbacks(log)
    resources = (Path(other) / "resources").as_uri()
    from ctypes import byref

    from fmpy.fmi2 import fmi2CoSimulation

    component = fmu.fmi2Instantiate(
        b"resources", fmi2CoSimulation, md.guid.encode(), resources.encode(), byref(callbacks), 0, 1
    )
    assert not component
    assert log == [
        (
            3,
            f"fmi2Instantiate: the resource location {resources} is that of the FMU "
            "PlanetaryGearTrain, not of this TorqueConverter (the host's fault: the folder "
            "the FMU was unpacked into, with /resources)",
        )
    ]


def test_a_python_host_runs_the_slave_in_its_own_interpreter(fmu_paths):
    """In a Python process the library binds the host's interpreter, never a libpython of
    its own finding (a second interpreter in one process)."""
    host = Host(fmu_paths["TorqueConverter"], "own")
    version = sys.version.split()[0]
    assert f"the equations run in the host's Python {version}" in host.messages()
    host.close()


def test_a_rebuild_of_unchanged_sources_is_byte_identical(tmp_path):
    """Same sources, same FMUs and SSP, byte for byte (GUIDs from the contents, fixed zip
    times, no PE timestamp): what was computed from them can be reused."""
    from fmu.build import main as build_fmus
    from orchestration.cosim.system import write_prhts_ssp

    for name in ("a", "b"):
        assert build_fmus(["--out", str(tmp_path / name)]) == 0
        write_prhts_ssp(tmp_path / name / "PRHTS.ssp", tmp_path / name)
    for name in ("PlanetaryGearTrain.fmu", "TorqueConverter.fmu", "PRHTS.ssp"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    guids = {
        re.search(
            rb' guid="([^"]+)"', zipfile.ZipFile(tmp_path / "a" / m).read("modelDescription.xml")
        )[1]
        for m in ("PlanetaryGearTrain.fmu", "TorqueConverter.fmu")
    }
    assert len(guids) == 2
