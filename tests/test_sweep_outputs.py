"""A sweep's --out: one run at a time (concurrent runs in child processes), a damaged results
file recovered by --replace, Ctrl-C in one line, and options refused before any work."""

import os
import subprocess
import sys

import pytest
import xarray as xr
from interrupting import interrupted

from orchestration import sweep
from orchestration.output_lock import lock_path, output_lock

SMALL = ["--engine", "monolithic", "--points", "2", "--transient", "100", "--record", "100"]
SMALL += ["--lle", "10", "--workers", "1", "--no-progress"]


def start(out, *extra, cwd=None, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "orchestration.sweep", *SMALL, "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        **kwargs,
    )


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=600)
    return proc.returncode, err


def labels(path) -> list[str]:
    with xr.open_dataset(path) as ds:
        return [str(v) for v in ds["label"].values]


def test_four_runs_at_one_out_give_one_result_and_clear_refusals(tmp_path):
    out = tmp_path / "c.nc"
    assert finish(start(out))[0] == 0
    runs = [finish(p) for p in [start(out) for _ in range(4)]]
    assert {rc for rc, _ in runs} <= {0, 2}, runs
    assert any(rc == 0 for rc, _ in runs), runs
    for rc, err in runs:
        if rc == 2:  # refused at once, in one line naming the holder
            assert len(err.strip().splitlines()) == 1, err
            assert "is in use by another run (pid " in err, err
    assert len(labels(out)) == 2 and "pending" not in labels(out)
    rc, err = finish(start(out, "--replace"))
    assert rc == 0, err
    assert "none recomputed" in err
    assert not lock_path(out).exists()


def test_out_in_a_new_folder(tmp_path, capsys):
    out = tmp_path / "new" / "sub" / "n.nc"
    assert sweep.main(["--engine", "monolithic", "--points", "1", "--out", str(out)]) == 2
    assert "--points must be >= 2" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # (refused: no folder left behind)
    rc, err = finish(start(out))
    assert rc == 0, err
    assert len(labels(out)) == 2 and not lock_path(out).exists()


def test_a_held_lock_refuses_at_once_naming_its_pid(tmp_path):
    out = tmp_path / "held.nc"
    with output_lock(out):  # (this process holds it: the child must refuse)
        rc, err = finish(start(out))
    assert rc == 2
    assert err.strip() == (
        f"error: --out {out} is in use by another run (pid {os.getpid()}, lock held.nc.lock): "
        "wait for it to finish or choose another --out"
    )
    assert not out.exists()


def test_the_lock_of_a_dead_process_is_taken_over(tmp_path):
    out = tmp_path / "stale.nc"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], text=True, capture_output=True
    ).stdout.strip()
    lock_path(out).write_text(f"{dead}\n")  # (as a killed run leaves it)
    rc, err = finish(start(out))
    assert rc == 0, err
    assert f"taking over the lock of pid {dead}, which is no longer running" in err
    assert labels(out) and not lock_path(out).exists()


def test_replace_recovers_a_damaged_results_file(tmp_path):
    out = tmp_path / "d.nc"
    assert finish(start(out))[0] == 0
    out.write_bytes(out.read_bytes()[:3000])  # (as racing runs of an older version left it)
    rc, err = finish(start(out))
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "--replace moves it aside" in err
    rc, err = finish(start(out, "--replace"))
    assert rc == 0, err
    assert "moved aside to d.nc.damaged" in err and "none recomputed" in err
    assert len(labels(out)) == 2
    assert (tmp_path / "d.nc.damaged").stat().st_size == 3000  # kept, not deleted


def test_replace_still_never_touches_a_foreign_file(tmp_path):
    out = tmp_path / "notes.nc"
    out.write_text("my notes")
    rc, err = finish(start(out, "--replace"))
    assert rc == 2 and "is not a sweep's NetCDF file" in err
    assert out.read_text() == "my notes"


def test_ctrl_c_prints_one_line_and_keeps_the_parts(tmp_path):
    out, parts = tmp_path / "i.nc", tmp_path / "i.nc.parts"
    args = ["sweep", "--engine", "monolithic", "--points", "10", "--transient", "20000"]
    args += ["--record", "100", "--lle", "10", "--workers", "2", "--out", str(out)]
    rc, err = interrupted(args, lambda: bool(list(parts.glob("*.npz"))))
    assert rc == 130
    # (off a terminal the sweep logs its progress: those lines name the output, or the time)
    lines = [line for line in err.strip().splitlines() if not line.startswith((str(out), "["))]
    assert len(lines) == 1, err
    assert len(list(parts.glob("*.npz"))) >= 1
    assert lines[0].startswith("error: interrupted: ") and f"kept in {parts}" in lines[0], err
    assert "re-run the same command to resume" in lines[0]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--engine", "monolithic", "--algorithm", "jacobi"], "--algorithm: co-simulation only"),
        (
            ["--engine", "monolithic", "--steps-per-period", "8", "--ssp", "x.ssp"],
            "--steps-per-period, --ssp: co-simulation only, not with --engine monolithic",
        ),
        (
            ["--engine", "monolithic", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
            "--workers: the local cluster's size, not with --scheduler",
        ),
        (
            [
                "--engine",
                "monolithic",
                "--param",
                "mesh_harmonics",
                "--range",
                "1",
                "3",
                "--points",
                "5",
            ],
            "--param mesh_harmonics is an integer: --range 1 3 --points 5 repeats values "
            "(1, 2, 2, 2, 3); give --points 3 or fewer",
        ),
    ],
)
def test_refused_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "r.nc"
    assert sweep.main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not list(tmp_path.iterdir())  # nothing made


@pytest.mark.parametrize("replace", [[], ["--replace"]])
def test_a_parts_file_is_refused_before_any_work(tmp_path, capsys, replace):
    out = tmp_path / "p.nc"
    (tmp_path / "p.nc.parts").write_text("not a folder")
    assert sweep.main(["--engine", "monolithic", "--out", str(out), *replace]) == 2
    err = capsys.readouterr().err
    assert "p.nc.parts exists and is not a folder" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.nc.parts"]


def test_an_integer_grid_without_repeats_is_taken(tmp_path):
    config = sweep.SweepConfig("mesh_harmonics", 1, 3, 3, engine="monolithic")
    config.validate()
    assert config.grid() == [1, 2, 3]
