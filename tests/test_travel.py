"""The SSP travels with a sweep's work, and every Dask worker is checked before the first
point (orchestration/sweeps/travel.py): a worker never reads the client's files, and a
worker without the project or with other code is one error naming it."""

import dataclasses
import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xarray as xr

from orchestration.cosim import write_prhts_ssp
from orchestration.errors import CoSimulationError
from orchestration.sweeps import travel
from orchestration.sweeps.config import SweepConfig
from orchestration.sweeps.point import compute_point


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


def test_a_worker_keeps_one_copy_per_content(tmp_path, monkeypatch):
    monkeypatch.setenv(travel.CACHE_ENV, str(tmp_path / "cache"))
    data = b"an SSP's bytes"
    digest = hashlib.sha256(data).hexdigest()
    path = Path(travel.local_ssp(digest, data))
    assert path.read_bytes() == data and path.name == f"{digest}.ssp"
    stamp = path.stat().st_mtime_ns
    assert travel.local_ssp(digest, data) == str(path) and path.stat().st_mtime_ns == stamp
    path.write_bytes(b"damaged")  # a copy that is not the content named: written again
    assert Path(travel.local_ssp(digest, data)).read_bytes() == data
    monkeypatch.setenv(travel.CACHE_ENV, str(tmp_path / "empty"))  # (no copy to reuse)
    with pytest.raises(ValueError, match="not the one named"):
        travel.local_ssp(digest, b"other bytes")
    assert not list((tmp_path / "empty").glob("*"))


def test_a_point_runs_on_the_copy_it_is_sent_not_the_clients_path(ssp, tmp_path, monkeypatch):
    monkeypatch.setenv(travel.CACHE_ENV, str(tmp_path / "cache"))
    config = SweepConfig("Omega", 1.1, 1.1, points=1, transient=60, record=100, lle_periods=10)
    spec = config.spec(1.1)
    here = compute_point(dataclasses.replace(spec, ssp=str(ssp)))
    elsewhere = travel.run_point(
        dataclasses.replace(spec, ssp="/nonexistent/client/PRHTS.ssp"),
        None,
        travel.ssp_payload(ssp),
    )
    assert here.label == elsewhere.label != "failed", (here.error, elsewhere.error)
    assert (here.x == elsewhere.x).all()


class _Client:
    """What check_workers asks of a Dask client: run(f, on_error="return")."""

    def __init__(self, answers):
        self.answers = answers

    def run(self, function, on_error):
        assert on_error == "return"
        return self.answers


def test_a_worker_without_the_project_or_with_other_code_is_named():
    ours = travel.identity()
    travel.check_workers(_Client({"tcp://a:1": ours, "tcp://b:2": list(ours)}))
    missing = ModuleNotFoundError("No module named 'orchestration'")
    with pytest.raises(CoSimulationError, match=r"tcp://b:2 cannot run prhts .*No module"):
        travel.check_workers(_Client({"tcp://a:1": ours, "tcp://b:2": missing}))
    with pytest.raises(CoSimulationError, match=r"tcp://c:3 runs prhts 0\.0 \(code 000000000000\)"):
        travel.check_workers(_Client({"tcp://c:3": ("0.0", "0" * 64)}))


def _private_namespaces() -> bool:
    """Whether this process may run a child in a mount namespace of its own (root)."""
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", "mount -t tmpfs none /mnt"], capture_output=True
    )
    return probe.returncode == 0


@pytest.mark.skipif(not _private_namespaces(), reason="needs mount namespaces (root, unshare)")
def test_a_sweep_on_workers_that_cannot_see_the_clients_files(ssp, tmp_path):
    """A scheduler and two workers as separate processes, each worker in a mount namespace
    where the client's SSP folder and its output folder are empty: the sweep runs."""
    client_dir = tmp_path / "client"
    client_dir.mkdir()
    shutil.copy(ssp, client_dir / "PRHTS.ssp")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [
        subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(tmp_path / "scheduler.json")],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]  # fmt: skip
    try:
        for _ in range(200):
            if (tmp_path / "scheduler.json").exists():
                break
            time.sleep(0.1)
        hide = f"mount -t tmpfs none {client_dir} && mount -t tmpfs none {out_dir}"
        for k in range(2):
            worker = (
                f"{hide} && {travel.CACHE_ENV}={tmp_path}/cache{k} exec {sys.executable} -m "
                f"distributed.cli.dask_worker --scheduler-file {tmp_path}/scheduler.json "
                "--nthreads 1 --no-dashboard"
            )
            procs.append(
                subprocess.Popen(
                    ["unshare", "-m", "sh", "-c", worker],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        address = json.loads((tmp_path / "scheduler.json").read_text())["address"]
        out = out_dir / "private.nc"
        run = subprocess.run(
            [sys.executable, "-m", "orchestration.cli", "sweep", "--points", "2",
             "--transient", "60", "--record", "100", "--lle", "10", "--scheduler", address,
             "--ssp", str(client_dir / "PRHTS.ssp"), "--out", str(out), "--no-progress"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert run.returncode == 0, run.stderr
        with xr.open_dataset(out) as ds:
            assert "failed" not in list(ds["label"].values), ds["error"].values
        # the workers that ran a point unpacked their own copy, the client's bytes
        copies = [p for k in range(2) for p in (tmp_path / f"cache{k}").glob("*.ssp")]
        assert copies and all(p.read_bytes() == ssp.read_bytes() for p in copies)
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=30)
