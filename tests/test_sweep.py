"""orchestration/sweep.py: results, resume, failures, engines, bad input."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from orchestration.cosim import write_prhts_ssp
from orchestration.errors import CoSimulationError
from orchestration.sweep import SweepConfig, main, run_sweep
from orchestration.sweeps.runner import local_cluster

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def scheduler():
    """An existing Dask cluster, reached by address like a user's --scheduler."""
    cluster = local_cluster(2)
    yield cluster.scheduler_address
    cluster.close()


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


def small(**kw):
    cfg = dict(
        parameter="Omega",
        start=1.05,
        stop=1.21,  # P1 at 1.05 and 1.13, P2 at 1.21 (period doubling at 1.135)
        points=3,
        engine="monolithic",
        transient=400,
        record=100,
    )
    cfg.update(kw)
    return SweepConfig(**cfg)


def test_monolithic_sweep_writes_a_self_describing_file(tmp_path, scheduler):
    out = run_sweep(small(), tmp_path / "s.nc", scheduler=scheduler, progress=False)
    with xr.open_dataset(out) as ds:
        assert ds.sizes["point"] == 3 and ds.sizes["section"] == 100
        np.testing.assert_allclose(ds["value"], [1.05, 1.13, 1.21])
        assert list(ds["label"].values) == ["P1", "P1", "P2"]
        assert ds.attrs["engine"] == "monolithic" and ds.attrs["parameter"] == "Omega"
        assert ds.attrs["steps_per_period"] == 128
        versions = json.loads(ds.attrs["package_versions"])
        assert versions["numpy"] == np.__version__
        assert np.all(ds["period_residual"].values[:2] < 1e-3)


def test_cosim_engine_gives_the_same_record(tmp_path, scheduler, ssp):
    cfg = small(engine="cosim", ssp=str(ssp), points=2, stop=1.21, start=1.05)
    out = run_sweep(cfg, tmp_path / "c.nc", scheduler=scheduler, progress=False)
    mono = run_sweep(small(points=2), tmp_path / "m.nc", scheduler=scheduler, progress=False)
    with xr.open_dataset(out) as c, xr.open_dataset(mono) as m:
        assert list(c["label"].values) == list(m["label"].values) == ["P1", "P2"]
        # period-1 point: the section points agree (co-simulation error at H = T_m/16)
        assert np.max(np.abs(c["x"].values[0] - m["x"].values[0])) < 1e-2
        guids = json.loads(c.attrs["fmu_guids"])
        assert set(guids) == {"gear", "converter"}
        assert c.attrs["algorithm"] == "extrapolation" and c.attrs["steps_per_period"] == 16


def test_continuation_both_ways(tmp_path, scheduler):
    out = run_sweep(
        small(continuation="both"), tmp_path / "b.nc", scheduler=scheduler, progress=False
    )
    with xr.open_dataset(out) as ds:
        assert sorted(set(ds["branch"].values)) == ["down", "up"]
        up = ds.where(ds["branch"] == "up", drop=True)
        down = ds.where(ds["branch"] == "down", drop=True)
        np.testing.assert_allclose(up["value"], [1.05, 1.13, 1.21])
        np.testing.assert_allclose(down["value"], [1.21, 1.13, 1.05])


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, scheduler):
    """A load far beyond what the engine can drive has no operating point."""
    cfg = small(parameter="load_torque", start=500.0, stop=2.0e5, points=3)
    out = run_sweep(cfg, tmp_path / "f.nc", scheduler=scheduler, progress=False)
    with xr.open_dataset(out) as ds:
        labels = list(ds["label"].values)
        assert labels[0] == "P1" and labels[-1] == "failed"
        assert "operating point" in str(ds["error"].values[-1])


def test_resume_skips_finished_points_and_redoes_corrupt_ones(tmp_path, scheduler):
    out = tmp_path / "r.nc"
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    parts = sorted((tmp_path / "r.nc.parts").glob("fresh-*.npz"))
    stamps = {p: p.stat().st_mtime_ns for p in parts}
    parts[1].write_bytes(b"damaged")
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    assert parts[0].stat().st_mtime_ns == stamps[parts[0]]  # skipped
    assert parts[2].stat().st_mtime_ns == stamps[parts[2]]
    assert (tmp_path / "r.nc.parts" / "fresh-00001.corrupt").exists()  # kept for inspection
    with xr.open_dataset(out) as ds:
        assert list(ds["label"].values) == ["P1", "P1", "P2"]


def test_resume_of_a_continuation_recomputes_what_followed_a_redone_point(tmp_path, scheduler):
    out = tmp_path / "c.nc"
    run_sweep(small(continuation="up"), out, scheduler=scheduler, progress=False)
    parts = sorted((tmp_path / "c.nc.parts").glob("up-*.npz"))
    stamps = [p.stat().st_mtime_ns for p in parts]
    parts[1].write_bytes(b"damaged")
    run_sweep(small(continuation="up"), out, scheduler=scheduler, progress=False)
    assert parts[0].stat().st_mtime_ns == stamps[0]  # before the redone point: kept
    assert parts[2].stat().st_mtime_ns != stamps[2]  # continued from it: recomputed
    with xr.open_dataset(out) as ds:
        assert list(ds["label"].values) == ["P1", "P1", "P2"]


def test_resume_refuses_a_different_sweep(tmp_path, scheduler):
    out = tmp_path / "x.nc"
    run_sweep(small(points=2), out, scheduler=scheduler, progress=False)
    with pytest.raises(
        CoSimulationError, match="belongs to a different sweep \\(differs in points\\)"
    ):
        run_sweep(small(points=3), out, scheduler=scheduler, progress=False)


def test_a_killed_sweep_loses_only_the_points_in_flight(tmp_path):
    """SIGKILL once 3 points are stored: they are kept as they are, the rest is computed on
    the next run.  24 points of about 0.5 s each, one worker: the kill lands with some 20
    points still to go, far more than the poll's latency (0.2 s) could let slip through."""
    out = tmp_path / "k.nc"
    cmd = [
        sys.executable,
        "-m",
        "orchestration.sweep",
        "--engine",
        "monolithic",
        "--range",
        "1.0",
        "1.3",
        "--points",
        "24",
        "--transient",
        "1500",
        "--record",
        "100",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    parts = tmp_path / "k.nc.parts"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(parts.glob("fresh-*.npz"))) < 3:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in parts.glob("fresh-*.npz")}
    assert 3 <= len(done) < 24 and not out.exists()
    finished = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    assert all((parts / name).stat().st_mtime_ns == t for name, t in done.items())
    with xr.open_dataset(out) as ds:
        assert ds.sizes["point"] == 24 and "pending" not in set(ds["label"].values)


@pytest.mark.parametrize(
    "args,expected",
    [
        (["--range", "1.6", "1.0"], "error: --range: start must be below stop (got 1.6 .. 1.0)"),
        (["--points", "1"], "error: --points must be >= 2 (got 1)"),
        (["--param", "Omegaa"], "error: --param: unknown parameter 'Omegaa'; did you mean Omega?"),
        (
            ["--param", "zeta", "--range", "-0.01", "0.05"],
            "error: GearTrainParams.zeta must be in [0, 1) (got -0.01)",
        ),
        (
            ["--set", "backlash=0"],
            "error: GearTrainParams.backlash must be in [1e-07, 0.001) (got 0.0)",
        ),
        (["--set", "Omega=1.2"], "error: --set Omega conflicts with the swept parameter Omega"),
        (
            ["--record", "50", "--lle", "0"],
            "error: --record must be >= 100 for the 0-1 test unless --lle is given (got 50)",
        ),
        (["--lle", "-5"], "error: --lle must be 0 (off) or at least 10 periods (got -5)"),
        (
            ["--engine", "cosim", "--ssp", "nowhere.ssp"],
            "error: SSP file not found: nowhere.ssp (give --ssp, or make one: prhts build-fmus "
            "--out build/fmu && prhts ssp --fmu-dir build/fmu --out build/PRHTS.ssp)",
        ),
        (
            ["--points", "1000000000000"],
            "error: --points must be at most 1000000 (got 1000000000000)",
        ),
        (
            ["--transient", "2000000000"],
            "error: --max-transient + --record + 2 x --lle must be at most 1000000000 mesh "
            "periods per point (got 10000002200)",
        ),
        (
            ["--transient", "100", "--max-transient", "50"],
            "error: --max-transient must be >= --transient (got 50 < 100)",
        ),
    ],
)
def test_bad_arguments_give_one_line(capsys, tmp_path, args, expected):
    assert (
        main(["--engine", "monolithic", *args, "--out", str(tmp_path / "o.nc"), "--no-progress"])
        == 2  # a usage error (failed work: 1)
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [expected]


def test_unreachable_scheduler(capsys, tmp_path):
    code = main(
        [
            "--engine",
            "monolithic",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path / "o.nc"),
            "--no-progress",
        ]
    )
    assert code == 1
    assert capsys.readouterr().err.startswith(
        "error: cannot reach the Dask scheduler at tcp://127.0.0.1:9"
    )


def test_cosim_points_on_a_threaded_worker_match_a_single_threaded_run(ssp, tmp_path, scheduler):
    """Two threads of one worker never share FMU instances: their points are bit-identical
    to those of single-threaded workers (``dask worker`` starts several threads)."""
    cfg = small(engine="cosim", points=4, transient=20, ssp=str(ssp))
    reference = run_sweep(cfg, tmp_path / "reference.nc", scheduler=scheduler, progress=False)
    with local_cluster(1, threads_per_worker=2) as cluster:
        threaded = run_sweep(
            cfg, tmp_path / "threaded.nc", scheduler=cluster.scheduler_address, progress=False
        )
    with xr.open_dataset(reference) as a, xr.open_dataset(threaded) as b:
        assert list(a["error"].values) == [""] * 4
        np.testing.assert_array_equal(a["x"].values, b["x"].values)
        assert list(a["label"].values) == list(b["label"].values)


def test_lyapunov_exponent_with_the_cosimulation_engine(ssp, tmp_path, scheduler):
    """--lle works with either engine, and both agree on the sign at a chaotic and a
    periodic point (1.1: P1, 1.5 at zeta 0.025: chaos)."""
    rows = {}
    for engine in ("cosim", "monolithic"):
        cfg = small(
            engine=engine,
            start=1.1,
            stop=1.5,
            points=2,
            transient=300,
            record=60,
            lle_periods=300,
            base={"zeta": 0.025},
            ssp=str(ssp),
        )
        out = run_sweep(cfg, tmp_path / f"{engine}.nc", scheduler=scheduler, progress=False)
        with xr.open_dataset(out) as ds:
            rows[engine] = (list(ds["label"].values), ds["lle"].values)
    for engine, (labels, lle) in rows.items():
        assert labels[1] == "chaos" and lle[1] > 0.004, (engine, labels, lle)
        assert lle[0] < 0.0005, (engine, labels, lle)


def test_resume_moves_aside_a_part_of_another_point_or_with_a_wrong_value(tmp_path, scheduler):
    """Each stored point carries its identity and a checksum: a part copied over another
    point's, or whose stored numbers were changed, is not taken as finished."""
    out = tmp_path / "i.nc"
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    parts = tmp_path / "i.nc.parts"
    with xr.open_dataset(out) as ds:
        reference = ds["x"].values.copy()
    first, second = parts / "fresh-00000.npz", parts / "fresh-00001.npz"
    second.write_bytes(first.read_bytes())  # another point's (valid) part
    with np.load(parts / "fresh-00002.npz") as z:  # a part whose stored x was altered
        arrays = {k: z[k] for k in z.files}
    arrays["x"] = arrays["x"] + 1e-3
    np.savez(parts / "fresh-00002.npz", **arrays)
    (parts / "fresh-00001.npz.tmp.npz").write_bytes(b"left by a killed writer")
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    assert (parts / "fresh-00001.corrupt").exists() and (parts / "fresh-00002.corrupt").exists()
    assert not list(parts.glob("*.tmp*"))
    with xr.open_dataset(out) as ds:
        np.testing.assert_array_equal(ds["x"].values, reference)  # redone, bit-identical


def test_a_sweep_whose_workers_are_all_gone_says_so(tmp_path, monkeypatch):
    """All workers lost mid-sweep: after WORKER_TIMEOUT a one-line error, not a silent wait."""
    import threading

    from orchestration.sweeps import runner

    monkeypatch.setattr(runner, "WORKER_TIMEOUT", 3)
    cfg = small(points=6, transient=1_000_000)  # ~40 s per point: still running at the loss
    with local_cluster(1) as cluster:
        threading.Timer(4.0, lambda: cluster.scale(0)).start()
        began = time.monotonic()
        with pytest.raises(CoSimulationError, match="no Dask worker for 3 s"):
            run_sweep(cfg, tmp_path / "g.nc", scheduler=cluster.scheduler_address, progress=False)
        assert time.monotonic() - began < 60


def test_a_part_with_an_edited_record_is_redone(tmp_path, scheduler):
    """The checksum covers what a part records, not only its arrays: a label changed by
    hand is found out and the point computed again."""
    out = tmp_path / "t.nc"
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    part = tmp_path / "t.nc.parts" / "fresh-00002.npz"
    with np.load(part) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in z.files if k != "meta"}
    assert meta["label"] == "P2"
    meta["label"] = "chaos"
    np.savez(part, meta=np.array(json.dumps(meta)), **arrays)
    out.unlink()
    run_sweep(small(), out, scheduler=scheduler, progress=False)
    assert (tmp_path / "t.nc.parts" / "fresh-00002.corrupt").exists()
    with xr.open_dataset(out) as ds:
        assert list(ds["label"].values) == ["P1", "P1", "P2"]


def test_the_order_of_set_options_is_not_part_of_a_sweeps_identity(tmp_path, capsys):
    """The same --set values in another order: the same sweep, taken as done (it was
    refused as another sweep's file)."""
    out = tmp_path / "o.nc"
    args = ["--engine", "monolithic", "--points", "2", "--transient", "50", "--record", "100"]
    args += ["--workers", "1", "--no-progress", "--out", str(out)]
    assert main([*args, "--set", "zeta=0.04", "--set", "epsilon=0.2"]) == 0
    capsys.readouterr()
    assert main([*args, "--set", "epsilon=0.2", "--set", "zeta=0.04"]) == 0
    assert "every point is computed already" in capsys.readouterr().err


def test_a_stray_file_in_the_parts_folder_does_not_stop_a_resume(tmp_path, scheduler):
    out = tmp_path / "c.nc"
    cfg = small(continuation="up", transient=100)
    first = run_sweep(cfg, out, scheduler=scheduler, progress=False)
    with xr.open_dataset(first) as ds:
        x = ds["x"].values.copy()
    parts = tmp_path / "c.nc.parts"
    (parts / "up-00002.bak.npz").write_bytes((parts / "up-00002.npz").read_bytes())
    (parts / "up-00001.npz").unlink()
    out.unlink()
    again = run_sweep(cfg, out, scheduler=scheduler, progress=False)
    with xr.open_dataset(again) as ds:
        np.testing.assert_array_equal(ds["x"].values, x)
    assert (parts / "up-00002.bak.npz").exists()  # not ours: left alone


def test_a_foreign_file_at_out_is_never_overwritten(tmp_path, scheduler):
    junk = tmp_path / "junk.nc"
    junk.write_bytes(b"my notes")
    with pytest.raises(CoSimulationError, match="is not this sweep's NetCDF file"):
        run_sweep(small(), junk, scheduler=scheduler, progress=False)
    assert junk.read_bytes() == b"my notes"
    other = tmp_path / "other.nc"  # another sweep's result, its .parts folder gone
    run_sweep(small(points=2), other, scheduler=scheduler, progress=False)
    before = other.read_bytes()
    for part in (tmp_path / "other.nc.parts").iterdir():
        part.unlink()
    (tmp_path / "other.nc.parts").rmdir()
    with pytest.raises(CoSimulationError, match="is not this sweep's NetCDF file"):
        run_sweep(small(points=3), other, scheduler=scheduler, progress=False)
    assert other.read_bytes() == before
    run_sweep(small(points=2), other, scheduler=scheduler, progress=False)  # its own: fine


def test_a_cosim_sweep_uses_the_ssp_values_and_set_overrides_them(fmu_paths, tmp_path, scheduler):
    """An SSP is data: a sweep on an SSP with ζ edited equals the same sweep with
    --set ζ on the default SSP; --set wins over the SSP; the record says which came from
    where."""
    from prhts import SystemParams

    fmu_dir = fmu_paths["TorqueConverter"].parent
    default = write_prhts_ssp(tmp_path / "default.ssp", fmu_dir)
    edited = write_prhts_ssp(tmp_path / "edited.ssp", fmu_dir, SystemParams().replace(zeta=0.07))
    kw = dict(engine="cosim", points=2, transient=30, record=100)
    runs = {
        "edited": small(ssp=str(edited), **kw),
        "set": small(ssp=str(default), base={"zeta": 0.07}, **kw),
        "default": small(ssp=str(default), **kw),
        "override": small(ssp=str(edited), base={"zeta": SystemParams().gear.zeta}, **kw),
    }
    x = {}
    for name, config in runs.items():
        out = run_sweep(config, tmp_path / f"{name}.nc", scheduler=scheduler, progress=False)
        with xr.open_dataset(out) as ds:
            x[name] = ds["x"].values
            if name == "edited":
                assert json.loads(ds.attrs["from_ssp"]) == {"zeta": 0.07}
    np.testing.assert_array_equal(x["edited"], x["set"])
    np.testing.assert_array_equal(x["override"], x["default"])
    assert not np.array_equal(x["edited"], x["default"])


def test_a_local_cluster_starts_no_dashboard_and_leaves_port_8787_alone(caplog):
    """No dashboard unless asked for, and no 'Port 8787 is already in use' when another
    Dask user (or a second sweep) holds the port: the scheduler's HTTP server (health,
    metrics) takes a free local port."""
    import logging
    import socket

    from orchestration.sweeps.runner import connect

    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:  # someone holds it already: the same situation
        pass
    try:
        with caplog.at_level(logging.WARNING, logger="distributed"):
            client, cluster = connect(None, 1)
            try:
                import urllib.error
                import urllib.request

                port = (
                    cluster.scheduler.http_server.port
                    if hasattr(cluster.scheduler.http_server, "port")
                    else int(cluster.dashboard_link.split(":")[2].split("/")[0])
                )
                assert port != 8787
                with pytest.raises(urllib.error.HTTPError) as err:  # no dashboard page
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10)
                assert err.value.code == 404
                assert "8787" not in caplog.text
            finally:
                client.close()
                cluster.close()
    finally:
        holder.close()


def test_replace_recomputes_a_different_sweep_and_never_touches_a_foreign_file(tmp_path, scheduler):
    """--replace: another sweep's results at --out (parts and NetCDF) are deleted and the
    points computed anew; without it they are refused; a file no sweep wrote stays."""
    out = tmp_path / "s.nc"
    run_sweep(small(record=100), out, scheduler=scheduler, progress=False)
    other = small(record=120)
    with pytest.raises(CoSimulationError, match="belongs to a different sweep"):
        run_sweep(other, out, scheduler=scheduler, progress=False)
    run_sweep(other, out, scheduler=scheduler, progress=False, replace=True)
    with xr.open_dataset(out) as ds:
        assert ds.sizes["section"] == 120 and int(ds.attrs["record"]) == 120
    foreign = tmp_path / "f.nc"
    foreign.write_text("not a sweep")
    with pytest.raises(CoSimulationError, match="is never overwritten"):
        run_sweep(other, foreign, scheduler=scheduler, progress=False, replace=True)
    assert foreign.read_text() == "not a sweep"
