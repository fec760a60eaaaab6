"""A native host with a clean environment: the export library finds a Python where the FMU
runs, not where it was built.  Each libpython 3.10-3.13 on this machine, named with
PRHTS_FMU_LIBPYTHON, runs the FMU; an older one is refused with a log line; with the
building Python's prefix hidden (a private mount namespace) another Python on the
machine runs it, or the refusal says what to install.  Never a crash."""

import glob
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import c_hosts
import pytest

HERE = Path(__file__).resolve().parent
MINORS = (9, 10, 11, 12, 13)


def _libpythons() -> dict:
    """minor -> a shared libpython 3.<minor> of this machine: the loader's cache, the
    interpreter running the tests, and pyenv's versions (if pyenv is there)."""
    found = []
    ldconfig = shutil.which("ldconfig") or "/sbin/ldconfig"
    try:
        cache = subprocess.run([ldconfig, "-p"], capture_output=True, text=True).stdout
        found += re.findall(r"=> (\S*libpython3\.\d+\.so\.1\.0)", cache)
    except OSError:
        pass
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if libdir and soname:
        found.append(os.path.join(libdir, soname))
    if shutil.which("pyenv"):
        root = subprocess.run(["pyenv", "root"], capture_output=True, text=True).stdout.strip()
        found += sorted(
            glob.glob(os.path.join(root, "versions", "*", "lib", "libpython3.*.so.1.0"))
        )
    out = {}
    for path in found:
        m = re.search(r"libpython3\.(\d+)\.so", path)
        if m and os.path.isfile(path):
            out.setdefault(int(m[1]), path)
    return out


LIBPYTHONS = _libpythons()


@pytest.fixture(scope="module")
def host(fmu_paths, tmp_path_factory):
    """(run, where): run(env=..., hide=prefix) runs the C host on the unpacked
    TorqueConverter for 20 steps in a clean environment."""
    tmp = tmp_path_factory.mktemp("discovery")
    exe = c_hosts.build("c_host.c", tmp / "c_host", "-ldl")
    unpacked = tmp / "fmu"
    with zipfile.ZipFile(fmu_paths["TorqueConverter"]) as z:
        z.extractall(unpacked)
        guid = re.search(r' guid="([^"]+)"', z.read("modelDescription.xml").decode())[1]
    binary = unpacked / "binaries" / "linux64" / "TorqueConverter.so"
    args = [str(exe), str(binary), (unpacked / "resources").as_uri(), guid, "20"]

    def run(env=None, hide=None):
        clean = {"PATH": "/usr/bin:/bin", "C_HOST_LOGGING": "1", "HOME": str(tmp)}
        clean.update(env or {})
        cmd = args
        if hide is not None:  # a private mount namespace: a tmpfs over the folder
            cmd = ["unshare", "-m", "sh", "-c", 'mount -t tmpfs none "$0" && exec "$@"', hide]
            cmd += args
        return subprocess.run(cmd, capture_output=True, text=True, env=clean, timeout=300)

    return run


def test_a_native_host_needs_no_preload_and_no_home(host):
    """The C host dlopens the FMU binary with no LD_PRELOAD, PYTHONHOME or a useful PATH:
    the library finds a libpython and starts it itself; a refused call is an error."""
    proc = host()
    out = proc.stdout
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "values " in out and "done" in out, out
    assert "bad reference: status 3" in out, out
    assert "fmi2GetReal: unknown value reference 4000000000" in out, out
    assert "terminate: status 0" in out, out


@pytest.mark.parametrize("minor", MINORS)
def test_each_libpython_named_explicitly(host, minor):
    if minor not in LIBPYTHONS:
        pytest.skip(f"no libpython 3.{minor} on this machine")
    proc = host({"PRHTS_FMU_LIBPYTHON": LIBPYTHONS[minor]})
    out = proc.stdout + proc.stderr
    assert proc.returncode >= 0, out  # never a signal
    if minor < 10:
        assert proc.returncode == 1 and "instantiate failed" in out, out
        assert f"it is Python 3.{minor}" in out and "needs 3.10 or newer" in out, out
    else:
        assert proc.returncode == 0, out
        assert f"the equations run in Python 3.{minor}." in out, out
        assert "done" in out, out


def test_a_library_that_is_no_libpython_is_refused_with_its_name(host, tmp_path):
    bogus = tmp_path / "libpython3.99.so.1.0"
    bogus.write_bytes(b"not a library")
    proc = host({"PRHTS_FMU_LIBPYTHON": str(bogus)})
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert f"cannot load PRHTS_FMU_LIBPYTHON={bogus}" in out, out


def test_the_building_python_hidden(host):
    """The building Python's prefix hidden: another Python of the machine runs the FMU
    (found on the loader's path or as the python3 on PATH), or the refusal says what is
    missing; nothing of the hidden prefix is used."""
    hidden = sys.base_prefix
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", 'mount -t tmpfs none "$0" && ls "$0"', hidden],
        capture_output=True,
        text=True,
    )
    if probe.returncode != 0:
        pytest.skip(f"no private mount namespace here: {probe.stderr.strip()}")
    proc = host(hide=hidden)
    out = proc.stdout + proc.stderr
    assert proc.returncode in (0, 1), out
    if proc.returncode == 0:
        used = re.search(r"the equations run in Python (\S+) from (\S+)", out)
        assert used, out
        assert not used[2].startswith(hidden), out
        assert "done" in out, out
    else:
        assert "no usable Python 3.10 or newer found" in out, out


CTYPES_HOST = """
import ctypes, sys
binary, uri, guid = sys.argv[1:4]
lib = ctypes.CDLL(binary)
LOGGER = ctypes.CFUNCTYPE(
    None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p
)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER)] + [(n, ctypes.c_void_p) for n in ("a", "f", "s", "e")]


messages = []
callbacks = Callbacks(LOGGER(lambda env, name, status, cat, msg: messages.append(msg.decode())))
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p, ctypes.POINTER(Callbacks), ctypes.c_int,
                                ctypes.c_int]
c = lib.fmi2Instantiate(b"old", 1, guid.encode(), uri.encode(), ctypes.byref(callbacks), 0, 0)
print("instance", c is not None, "|", " | ".join(messages))
"""


def test_a_python_host_older_than_3_10_gets_one_clear_message(fmu_paths, tmp_path):
    """A Python 3.9 process that loads the FMU (with a standard-library ctypes host): a
    clean NULL from fmi2Instantiate and a log line naming the requirement."""
    if 9 not in LIBPYTHONS:
        pytest.skip("no Python 3.9 on this machine")
    exe = Path(LIBPYTHONS[9]).parent.parent / "bin" / "python3.9"
    if not exe.is_file():
        pytest.skip(f"no interpreter next to {LIBPYTHONS[9]}")
    unpacked = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_paths["TorqueConverter"]) as z:
        z.extractall(unpacked)
        guid = re.search(r' guid="([^"]+)"', z.read("modelDescription.xml").decode())[1]
    binary = unpacked / "binaries" / "linux64" / "TorqueConverter.so"
    proc = subprocess.run(
        [str(exe), "-I", "-c", CTYPES_HOST, str(binary), (unpacked / "resources").as_uri(), guid],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("instance False"), proc.stdout
    assert "the host's Python cannot run the FMU: it is Python 3.9" in proc.stdout
    assert "needs 3.10 or newer" in proc.stdout


def _other_prefix(host) -> str | None:
    """The prefix of a Python of another minor version than the one the clean C host
    runs the FMU in, or None."""
    found = re.search(r"the equations run in Python 3\.(\d+)\.", host().stdout)
    assert found, "the C host reports no Python"
    for minor, lib in sorted(LIBPYTHONS.items()):
        prefix = Path(lib).parent.parent
        if (
            minor >= 10
            and minor != int(found[1])
            and (prefix / "lib" / f"python3.{minor}").is_dir()
        ):
            return str(prefix)
    return None


@pytest.mark.parametrize("where", ["nonexistent", "another version's prefix"])
def test_a_pythonhome_without_the_standard_library_is_refused(host, where, tmp_path):
    """PYTHONHOME that holds no standard library of the Python found (a missing folder, or
    another minor version's prefix): fmi2Instantiate returns NULL with a line that says so;
    the host goes on (before: "Fatal Python error: init_fs_encoding" ended it)."""
    home = str(tmp_path / "nonexistent") if where == "nonexistent" else _other_prefix(host)
    if home is None:
        pytest.skip("no Python of another minor version on this machine")
    proc = host({"PYTHONHOME": home})
    out = proc.stdout + proc.stderr
    assert "Fatal Python error" not in out, out
    assert proc.returncode == 1 and "instantiate failed" in proc.stdout, out
    assert f"PYTHONHOME={home} holds no standard library of Python 3." in out, out


def test_the_hosts_python_environment_does_not_reach_the_fmu(host, tmp_path):
    """PYTHONPATH with modules that shadow the standard library's and numpy (encodings, json,
    numpy: each would end the process), the tests' site-packages and another Python's, and
    PYTHONSTARTUP: the interpreter the FMU starts ignores the host's PYTHON* variables, and
    runs the FMU as without them (with each libpython 3.10-3.13 of the machine)."""
    shadow = tmp_path / "shadow"
    (shadow / "encodings").mkdir(parents=True)
    (shadow / "encodings" / "__init__.py").write_text("import os\nos._exit(41)\n")
    (shadow / "json.py").write_text("import os\nos._exit(42)\n")
    (shadow / "numpy.py").write_text("import os\nos._exit(43)\n")
    paths = [str(shadow), sysconfig.get_paths()["purelib"]]  # (the tests' own numpy, numba)
    other = _other_prefix(host)
    if other is not None:
        paths += glob.glob(os.path.join(other, "lib", "python3.*", "site-packages"))
    plain = host()
    assert plain.returncode == 0, plain.stdout + plain.stderr
    proc = host({"PYTHONPATH": os.pathsep.join(paths), "PYTHONSTARTUP": str(shadow / "json.py")})
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    values = [line for line in proc.stdout.splitlines() if line.startswith("values ")]
    assert values and values == [v for v in plain.stdout.splitlines() if v.startswith("values ")]
    for minor, lib in sorted(LIBPYTHONS.items()):  # (the flag is honoured by each minor)
        if minor >= 10:
            named = host({"PRHTS_FMU_LIBPYTHON": lib, "PYTHONPATH": str(shadow)})
            assert named.returncode == 0 and "done" in named.stdout, named.stdout + named.stderr


def test_a_python_2_named_explicitly_is_refused_for_its_version(host, tmp_path):
    """A libpython of Python 2 (here a stand-in exporting only Py_GetVersion) is refused
    for its version, not for the first function of ours it lacks."""
    source = tmp_path / "py2.c"
    source.write_text('const char *Py_GetVersion(void) { return "2.7.18 (default)"; }\n')
    library = tmp_path / "libpython2.7.so.1.0"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    proc = host({"PRHTS_FMU_LIBPYTHON": str(library)})
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert "it is Python 2.7.18, the FMU needs 3.10 or newer" in out, out
