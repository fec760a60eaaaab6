"""The PythonFMU pair in a native host with threads (tests/c_threads_host.c, run in a child
process with a clean environment): two FMUs instantiated at the same moment from two
threads, and a fork while another thread is in Python."""

import re
import subprocess
import zipfile
from pathlib import Path

import c_hosts
import pytest

HERE = Path(__file__).resolve().parent
MODELS = ("PlanetaryGearTrain", "TorqueConverter")


@pytest.fixture(scope="module")
def threads_host(fmu_paths, tmp_path_factory):
    """run(mode, *models): the host in a clean environment, each model given as its
    unpacked binary, resource URI, GUID and the value reference of `compiled`."""
    tmp = tmp_path_factory.mktemp("threads")
    exe = c_hosts.build("c_threads_host.c", tmp / "c_threads_host", "-ldl", "-lpthread")
    args = {}
    for model in MODELS:
        unpacked = tmp / model
        with zipfile.ZipFile(fmu_paths[model]) as z:
            z.extractall(unpacked)
            xml = z.read("modelDescription.xml").decode()
        guid = re.search(r' guid="([^"]+)"', xml)[1]
        compiled = re.search(r'name="compiled"[^>]*valueReference="(\d+)"', xml)[1]
        binary = unpacked / "binaries" / "linux64" / f"{model}.so"
        args[model] = [str(binary), (unpacked / "resources").as_uri(), guid, compiled]

    def run(mode, *models, timeout=120, env=None):
        cmd = [str(exe), mode] + [a for m in models for a in args[m]]
        env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp), **(env or {})}
        return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)

    return run


def test_two_fmus_instantiated_at_once_from_two_threads(threads_host):
    """Each FMU's library has its own copy of the start-up code: a lock shared by every
    copy in the process lets one of them start Python (before: SIGSEGV, "free(): invalid
    pointer" or "Fatal Python error" in 10 of 10 processes)."""
    results = [threads_host("two", *MODELS) for _ in range(10)]
    failed = [(p.returncode, p.stdout[-2000:] + p.stderr[-2000:]) for p in results if p.returncode]
    assert not failed, f"{len(failed)} of 10 processes failed: {failed[0]}"
    for proc in results:
        assert "thread 0 ok" in proc.stdout and "thread 1 ok" in proc.stdout, proc.stdout


def test_a_fork_while_another_thread_is_in_python(threads_host):
    """The main thread forks while a second thread is in a long fmi2DoStep in Python
    (holding the GIL): the fork waits for that call to end, takes the GIL and tells Python
    (PyOS_BeforeFork, PyOS_AfterFork_Child), and the child makes, steps and frees an
    instance of its own (before: the child hung on the GIL of a thread it does not have, 5
    of 5)."""
    for _ in range(3):
        proc = threads_host("fork", "PlanetaryGearTrain", timeout=60)
        out = proc.stdout + proc.stderr
        assert proc.returncode == 0, out
        assert "child ok" in out and "long step: status 0" in out and "parent ok" in out, out


@pytest.mark.parametrize("delay_us", [0, 2000, 10000, 30000, 100000])
def test_a_fork_while_another_thread_starts_python(threads_host, delay_us):
    """A fork at some moment of another thread's first fmi2Instantiate (finding and
    starting Python, importing the FMU's package) and steps: the child's fmi2Instantiate
    works, or (forked while Python was being started) returns NULL with a line that says
    so; it never hangs (before: on the start-up lock, or on a module lock of the import)."""
    proc = threads_host(
        "forkstart", "PlanetaryGearTrain", timeout=60, env={"C_HOST_FORK_DELAY_US": str(delay_us)}
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "child status 0" in out, out
    assert "child ok" in out or (
        "child refused" in out and "forked while another of its threads was starting Python" in out
    ), out
