"""``prhts run``: a run that cannot plausibly fit is refused with its estimate before it
starts, the heartbeat's fraction and time left, and what an interrupted run left."""

import shutil
from collections import namedtuple

import pytest
from interrupting import interrupted

from orchestration import run_command
from orchestration.cosim import write_prhts_ssp

Usage = namedtuple("Usage", "total used free")


def test_a_run_that_cannot_fit_the_disk_is_refused_with_its_size(tmp_path, capsys):
    code = run_command.main(["--periods", "1000000000000", "--out", str(tmp_path / "r")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "16,000,000,000,000 macro steps, run.csv about 2.88 PB" in err
    assert "more than half the" in err and "free at" in err
    assert not (tmp_path / "r").exists()


def test_a_large_run_needs_allow_large(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: Usage(10**13, 0, 10**13))
    size = (1_000_000, 16, 1, str(tmp_path), 9)
    with pytest.raises(run_command.CoSimulationError, match="or give --allow-large"):
        run_command.budget(*size)
    line = run_command.budget(*size, allow=True)
    assert line == (
        "prhts run: 16,000,000 macro steps, run.csv about 2.88 GB (16,000,001 rows), about 29.3 min"
    )


def test_a_long_run_is_announced_a_short_one_not(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: Usage(10**11, 0, 10**11))
    assert run_command.budget(200, 16, 1, str(tmp_path), 9) == ""
    assert run_command.budget(200_000, 16, 10, str(tmp_path), 9) == (
        "prhts run: 3,200,000 macro steps, run.csv about 57.6 MB (320,001 rows), about 5.87 min"
    )


def _csv(path, rows: int, tail: bytes = b"") -> None:
    body = b"".join(b"%.6f,1.0\n" % (i * 1e-4) for i in range(rows))
    path.write_bytes(b"time,gear.x\n" + body + tail)


def test_the_heartbeat_says_fraction_and_time_left(tmp_path):
    path = tmp_path / "run.csv"
    assert run_command.progress_line(path, 16001, 10.0) == ""
    _csv(path, 4000, tail=b"0.40")  # (a row being written: not counted)
    assert run_command.progress_line(path, 16000, 10.0) == (
        "[prhts run] 25 % (4,000 of 16,000 rows), about 30 s left"
    )


def test_an_interrupted_run_says_what_its_csv_holds(tmp_path):
    path = tmp_path / "run.csv"
    assert run_command.interrupted_run(path) == "no run.csv was written"
    _csv(path, 0)
    assert run_command.interrupted_run(path) == f"{path} holds its header only"
    _csv(path, 3, tail=b"0.0003,1.")
    assert run_command.interrupted_run(path, 100) == (
        f"{path} holds the first 3 of 100 rows of the run, up to t = 0.000200 s (no figure drawn)"
    )


@pytest.fixture
def ssp(fmu_paths, tmp_path):
    return write_prhts_ssp(tmp_path / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)


def test_ctrl_c_during_a_run_says_what_run_csv_holds(ssp, tmp_path):
    out = tmp_path / "r"
    csv = out / "run.csv"
    args = ["run", "--ssp", str(ssp), "--periods", "200000", "--every", "10", "--out", str(out)]
    rc, err = interrupted(args, lambda: csv.is_file() and csv.stat().st_size > 10_000)
    assert rc == 130, err
    lines = err.strip().splitlines()
    assert lines[0].startswith("prhts run: 3,200,000 macro steps"), err
    assert len(lines) == 2 and "Traceback" not in err, err
    rows = len(csv.read_text().splitlines()) - 1
    assert lines[1].startswith(
        f"error: interrupted; {csv} holds the first {rows:,} of 320,001 rows of the run, up to t = "
    ), err
