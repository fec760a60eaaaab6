"""Every command rejects bad input with one line and exit status 2 within a minute: never a
traceback, never a hang, never status 0, and the files in the folder it runs in stay as
they were.  Each case runs ``prhts COMMAND ...`` in its own child process."""

import subprocess
import sys

import pytest

TIMEOUT = 60  # s; a case that takes longer is a hang

BAD = {
    # sweep: validated before any work starts
    "sweep-unknown-param": ["sweep", "--param", "Omegaa"],
    "sweep-range-reversed": ["sweep", "--range", "1.6", "1.0"],
    "sweep-range-nan": ["sweep", "--range", "nan", "1.0"],
    "sweep-range-text": ["sweep", "--range", "a", "b"],
    "sweep-points-1": ["sweep", "--points", "1"],
    "sweep-points-text": ["sweep", "--points", "x"],
    "sweep-engine": ["sweep", "--engine", "fast"],
    "sweep-continuation": ["sweep", "--continuation", "sideways"],
    "sweep-transient-negative": ["sweep", "--transient", "-1"],
    "sweep-record-short": ["sweep", "--record", "10"],
    "sweep-steps-per-period": ["sweep", "--steps-per-period", "7"],
    "sweep-algorithm": ["sweep", "--algorithm", "newton"],
    "sweep-ssp-missing": ["sweep", "--ssp", "{tmp}/missing.ssp"],
    "sweep-set-no-value": ["sweep", "--set", "zeta"],
    "sweep-set-not-number": ["sweep", "--set", "zeta=abc"],
    "sweep-set-swept": ["sweep", "--param", "zeta", "--set", "zeta=0.05"],
    "sweep-set-negative": ["sweep", "--param", "Omega", "--set", "zeta=-1"],
    "sweep-set-overflow": ["sweep", "--engine", "monolithic", "--set", "rho=1e300"],
    "sweep-set-tiny-area": ["sweep", "--engine", "monolithic", "--set", "flow_area=5e-324"],
    "sweep-params-file-missing": ["sweep", "--params-file", "{tmp}/none.json"],
    "sweep-params-file-garbage": ["sweep", "--params-file", "{tmp}/garbage.json"],
    "sweep-params-file-list": ["sweep", "--params-file", "{tmp}/list.json"],
    "sweep-workers-0": ["sweep", "--workers", "0"],
    "sweep-lle-negative": ["sweep", "--engine", "monolithic", "--lle", "-5"],
    "sweep-scheduler-garbage": ["sweep", "--engine", "monolithic", "--scheduler", "garbage://x"],
    "sweep-out-unwritable": ["sweep", "--engine", "monolithic", "--out", "/proc/x.nc"],
    "sweep-out-directory": ["sweep", "--engine", "monolithic", "--out", "{tmp}"],
    "sweep-section-phase": ["sweep", "--engine", "monolithic", "--section-phase", "0.3"],
    "sweep-figure-suffix": ["sweep", "--engine", "monolithic", "--figure", "{tmp}/x.txt"],
    # run
    "run-unknown-param": ["run", "--set", "Omegaa=1.2"],
    "run-negative-zeta": ["run", "--set", "zeta=-0.1"],
    "run-periods-0": ["run", "--periods", "0"],
    "run-every-0": ["run", "--every", "0"],
    "run-steps-per-period": ["run", "--steps-per-period", "7"],
    "run-record-unknown": ["run", "--record", "gear.nothing"],
    "run-record-no-component": ["run", "--record", "gear"],
    "run-ssp-missing": ["run", "--ssp", "{tmp}/missing.ssp"],
    "run-out-unwritable": ["run", "--out", "/proc/forbidden"],
    "run-load-overflow": ["run", "--set", "load_torque=1e300"],
    "run-rho-overflow": ["run", "--set", "rho=1e300"],
    "run-algorithm": ["run", "--algorithm", "newton"],
    "run-params-file-list": ["run", "--params-file", "{tmp}/list.json"],
    # run on a real SSP: checked before a step is taken, nothing written
    "run-record-unknown-variable": ["run", "--ssp", "{ssp}", "--record", "gear.nothing"],
    "run-record-integer": ["run", "--ssp", "{ssp}", "--record", "converter.substeps"],
    "run-record-unknown-component": ["run", "--ssp", "{ssp}", "--record", "pump.x"],
    "run-every-one-row": ["run", "--ssp", "{ssp}", "--periods", "2", "--every", "33"],
    # the other commands
    "ssp-fmu-dir-missing": ["ssp", "--fmu-dir", "{tmp}/none", "--out", "{tmp}/x.ssp"],
    "ssp-out-unwritable": ["ssp", "--out", "/proc/x.ssp"],
    "build-fmus-out-unwritable": ["build-fmus", "--out", "/proc/fmu"],
    "libcosim-out-required": ["libcosim"],
    "figures-ssp-missing": ["figures", "--smoke", "--ssp", "{tmp}/missing.ssp"],
    "figures-default-ssp-missing": ["figures", "--smoke"],
    "libcosim-fmu-dir-missing": ["libcosim", "--fmu-dir", "{tmp}/none", "--out", "{tmp}/r.npz"],
    "libcosim-steps-per-period": ["libcosim", "--steps-per-period", "0", "--out", "{tmp}/r.npz"],
    "study-ssp-missing": ["study", "--ssp", "{tmp}/missing.ssp", "--out", "{tmp}"],
    "compare-labels-missing": ["compare-labels", "{tmp}/a.nc", "{tmp}/b.nc"],
    "compare-labels-not-netcdf": ["compare-labels", "{tmp}/garbage.json", "{tmp}/list.json"],
    "compare-labels-one-file": ["compare-labels", "{tmp}/garbage.json"],
    "sample-points-engine": ["sample-points", "--engines", "fast"],
    "sample-points-record": ["sample-points", "--record", "10", "--engines", "monolithic"],
    "sample-points-set": ["sample-points", "--set", "zeta=-1", "--engines", "monolithic"],
    "sample-points-ssp": ["sample-points", "--ssp", "{tmp}/missing.ssp"],
    "boundary-curves-zetas": ["boundary-curves", "--zetas", "0.08", "0.02", "3"],
    "boundary-curves-tol": ["boundary-curves", "--tol", "0"],
    "boundary-curves-set-scanned": ["boundary-curves", "--set", "Omega=1.2"],
    "boundary-curves-set-unknown": ["boundary-curves", "--set", "epsilonn=0.2"],
    "unknown-command": ["simulate"],
    "params-unknown": ["params", "zeat"],
    "plot-not-netcdf": ["plot", "{tmp}/garbage.json", "--figure", "{tmp}/d.png"],
    "plot-missing": ["plot", "{tmp}/none.nc"],
    "export-not-netcdf": ["export", "{tmp}/list.json", "--csv", "{tmp}/p.csv"],
    "export-csv-suffix": ["export", "{tmp}/garbage.json", "--csv", "{tmp}/p.txt"],
    "sweep-max-transient-below": ["sweep", "--transient", "500", "--max-transient", "100"],
    "sample-points-max-transient": ["sample-points", "--max-transient", "10"],
    "bifurcation-points-set-value": ["bifurcation-points", "--set", "Omega=x"],
    "bifurcation-points-set-form": ["bifurcation-points", "--set", "Omega"],
    "bifurcation-points-params-file": ["bifurcation-points", "--params-file", "{tmp}/list.json"],
    "ssp-no-fmus": ["ssp", "--fmu-dir", "{tmp}/none", "--out", "{tmp}/x.ssp"],
    "ssp-native-no-fmus": ["ssp", "--native", "--fmu-dir", "{tmp}/none", "--out", "{tmp}/x.ssp"],
    "build-fmus-native-out-unwritable": ["build-fmus", "--native", "--out", "/proc/fmu"],
    "build-fmus-unknown-flag": ["build-fmus", "--natve"],
    "calibrate-structure": ["calibrate", "--structures", "nope", "--out", "{tmp}/cal"],
    "calibrate-budget-negative": ["calibrate", "--budget", "-1", "--out", "{tmp}/cal"],
    "calibrate-evaluate-not-json": ["calibrate", "--evaluate", "{tmp}/none.json"],
    "calibrate-evaluate-unknown": ["calibrate", "--evaluate", '{"zetaa": 1}'],
    "calibrate-table-out-of-range": ["calibrate", "--table", '{"zeta": -1}'],
    "bifurcation-points-sweep": ["bifurcation-points", "--sweeps", "nope", "--out", "{tmp}/bp"],
    "bifurcation-points-no-record": ["bifurcation-points", "--sweeps", "zeta", "--out", "{tmp}/bp"],
    "bifurcation-points-figure-only": ["bifurcation-points", "--figure-only", "--out", "{tmp}/bp"],
}
EXIT_2 = (
    "sweep-max-transient-below",
    "sample-points-max-transient",
    "bifurcation-points-set-value",
    "bifurcation-points-set-form",
    "bifurcation-points-params-file",
    "ssp-no-fmus",
    "ssp-native-no-fmus",
    "build-fmus-unknown-flag",
    "study-ssp-missing",
)


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    from orchestration.cosim import write_prhts_ssp

    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "garbage.json").write_text("{not json")
    (tmp / "list.json").write_text("[1, 2]")
    return tmp


def _snapshot(folder):
    """Every file and folder below ``folder`` (a folder made and left empty counts too)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
        for p in folder.rglob("*")
    }


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_a_nonzero_exit(case, files, request):
    ssp = str(request.getfixturevalue("ssp")) if "{ssp}" in BAD[case] else ""
    args = [a.replace("{tmp}", str(files)).replace("{ssp}", ssp) for a in BAD[case]]
    cmd = [sys.executable, "-m", "orchestration.cli", *args]
    if args[0] == "sweep":
        cmd += ["--no-progress", "--points", "3"] if "--points" not in args else ["--no-progress"]
    before = _snapshot(files)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, cwd=files)
    assert _snapshot(files) == before, "the user's files changed"  # nothing written or touched
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode not in (0, None), proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert proc.returncode == 2, proc.stderr  # every case is bad input found before any work


def test_the_table_covers_every_command():
    from orchestration.cli import COMMANDS

    covered = {args[0] for args in BAD.values()}
    # check has its own tests; everything else is in the table
    assert set(COMMANDS) - covered <= {"check"}
    assert len(BAD) >= 40


def test_a_long_stage_is_never_silent_for_long(capsys):
    """Status (what check and figures print at a terminal): the stage as it begins, then a
    line every `every` seconds until it ends; nothing at all when disabled."""
    import threading

    from orchestration.cliutil import Status

    went_on = threading.Event()
    with Status(enabled=True, every=0.05).stage("a long stage"):
        went_on.wait(0.3)
    lines = capsys.readouterr().err.strip().splitlines()
    assert "a long stage" in lines[0] and "so far" not in lines[0]
    assert len([line for line in lines if "... a long stage" in line and "so far" in line]) >= 3
    with Status(enabled=False, every=0.01).stage("quiet"):
        went_on.wait(0.05)
    assert capsys.readouterr().err == ""
