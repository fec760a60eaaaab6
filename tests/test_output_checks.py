"""Every command that writes files checks its --out before any work: a folder that cannot be
made or written in, a file where a folder must be, a wrong suffix; one line, exit 2. And
``prhts ssp`` refuses a damaged FMU in one line."""

import errno
import shutil
import tempfile

import pytest

from orchestration import ssp_command
from orchestration.figures import paper
from orchestration.studies import boundary_curves, check, convergence


def _no_work(*_args, **_kwargs):
    raise AssertionError("the work started before --out was checked")


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "afile"
    path.write_text("")
    return path


def _refused(capsys, run) -> str:
    """The one line of a command refused with exit 2 (its return value or SystemExit)."""
    try:
        code = run()
    except SystemExit as stop:
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    return err


def test_boundary_curves_checks_out_first(a_file, capsys, monkeypatch):
    monkeypatch.setattr(boundary_curves, "boundary_curves", _no_work)
    err = _refused(capsys, lambda: boundary_curves.main(["--out", str(a_file / "b.json")]))
    assert f"{a_file} is a file, not a folder" in err
    err = _refused(capsys, lambda: boundary_curves.main(["--out", str(a_file.parent / "b.txt")]))
    assert "the file name must end in .json" in err


def test_a_read_only_folder_is_refused_first(tmp_path, capsys, monkeypatch):
    """(root may write anywhere the permission bits forbid: a read-only file system is
    what stops it, emulated here at the probe)"""

    def read_only(*_args, **_kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(boundary_curves, "boundary_curves", _no_work)
    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    err = _refused(capsys, lambda: boundary_curves.main(["--out", str(tmp_path / "b.json")]))
    assert f"cannot write in {tmp_path}: Read-only file system" in err


def test_check_checks_out_first(a_file, capsys, monkeypatch):
    monkeypatch.setattr(check, "run_check", _no_work)
    err = _refused(capsys, lambda: check.main(["--out", str(a_file / "x")]))
    assert f"{a_file} is a file, not a folder" in err


def test_figures_check_out_first(a_file, capsys, monkeypatch):
    from orchestration.sweeps import runner

    monkeypatch.setattr(runner, "connect", _no_work)
    err = _refused(capsys, lambda: paper.main(["--smoke", "--no-cosim", "--out", str(a_file)]))
    assert f"--out {a_file} is a file; give a folder" in err


def test_study_checks_out_first(a_file, capsys, monkeypatch, tmp_path):
    ssp = tmp_path / "s.ssp"
    ssp.write_bytes(b"")  # (found: the --out check comes before the system is read)
    monkeypatch.setattr(convergence, "require_ssp", lambda _path: None)
    monkeypatch.setattr(convergence.CoSimulation, "from_ssp", _no_work)
    err = _refused(capsys, lambda: convergence.main(["--ssp", str(ssp), "--out", str(a_file)]))
    assert f"--out {a_file} is a file; give a folder" in err


def test_ssp_refuses_a_wrong_suffix(tmp_path, capsys):
    err = _refused(capsys, lambda: ssp_command.main(["--out", str(tmp_path / "x.txt")]))
    assert err.endswith("the file name must end in .ssp")
    assert not list(tmp_path.iterdir())


def test_ssp_refuses_a_truncated_fmu_in_one_line(fmu_paths, tmp_path, capsys):
    folder = tmp_path / "fmus"
    folder.mkdir()
    for path in fmu_paths.values():
        shutil.copy(path, folder)
    damaged = folder / "TorqueConverter.fmu"
    damaged.write_bytes(damaged.read_bytes()[:20000])
    out = tmp_path / "x.ssp"
    err = _refused(capsys, lambda: ssp_command.main(["--fmu-dir", str(folder), "--out", str(out)]))
    assert f"{damaged} is not a readable FMU" in err and "prhts build-fmus" in err
    assert not out.exists()
    assert (
        ssp_command.main(["--fmu-dir", str(fmu_paths["TorqueConverter"].parent), "--out", str(out)])
        == 0
    )
    assert out.is_file()
