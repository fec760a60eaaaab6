"""The README's Python example runs as written, at smaller settings: a sweep, a check at its
first P1 point, and the NetCDF file read with xarray."""

import re
from pathlib import Path

from orchestration.cosim import write_prhts_ssp

README = Path(__file__).resolve().parent.parent / "README.md"
# the example's settings lines, and the test's (the same options: only the sizes change)
SMALLER = {
    "sweep_settings = dict(points=13, transient=800, record=200, lle_periods=500)": (
        "sweep_settings = dict(points=13, transient=300, record=40, lle_periods=10)"
    ),
    "check_settings = dict(transient=800, record=1000)": (
        "check_settings = dict(transient=300, record=100, lle=0, order_periods=5)"
    ),
}


def _example() -> str:
    section = README.read_text().split("\n## From Python\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_python_example_runs(tmp_path, monkeypatch, capsys, fmu_paths):
    code = _example()
    for line, smaller in SMALLER.items():
        assert line in code, f"the README's example no longer has {line!r}"
        code = code.replace(line, smaller)
    monkeypatch.chdir(tmp_path)  # results/ and build/PRHTS.ssp of the example: here
    write_prhts_ssp(tmp_path / "build" / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    out = capsys.readouterr().out.splitlines()
    points = [ln for ln in out if ln.startswith("Omega = ")]
    labels = {float(ln.split()[2].rstrip(":")): ln.split()[3] for ln in points}
    assert len(labels) == 13 and labels[round(namespace["first_p1"], 3)] == "P1"
    assert namespace["x"].shape == (13, 40)
    assert (tmp_path / "results" / "omega_python.nc").is_file()
    report = namespace["report"]
    assert report.settings["transient"] == 300 and report.changes == {
        "Omega": namespace["first_p1"]
    }
    assert any(ln.startswith("check passed") or ln.startswith("check failed") for ln in out)
    assert sum("PASS" in ln or "FAIL" in ln for ln in out) == len(report.criteria)


def test_check_from_python_refuses_what_the_command_refuses():
    import pytest

    from orchestration.errors import CoSimulationError
    from orchestration.studies.check import check

    with pytest.raises(TypeError, match="no option 'transients'"):
        check(transients=10)
    with pytest.raises(CoSimulationError, match="did you mean zeta"):
        check({"zeat": 0.03})
    with pytest.raises(CoSimulationError, match="--transient must be >= 0"):
        check(transient=-1)
