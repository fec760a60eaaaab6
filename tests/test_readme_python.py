"""The README's Python example runs as written, as a script, at smaller settings: a sweep, a check at its
first P1 point, and the NetCDF file read with xarray."""

import re
import subprocess
import sys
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


# appended to the example: what the test checks of its variables
REPORT = """
    print("SHAPE", x.shape, "FIRST_P1", round(first_p1, 3))
    print("SETTINGS", report.settings["transient"], report.changes == {"Omega": first_p1})
    print("CRITERIA", len(report.criteria))
"""


def test_the_readme_python_example_runs(tmp_path, fmu_paths):
    """Run as a user runs it: a script in a fresh process (its Dask workers are processes
    that import it again: without its __main__ guard it would sweep in every worker)."""
    code = _example()
    for line, smaller in SMALLER.items():
        assert line in code, f"the README's example no longer has {line!r}"
        code = code.replace(line, smaller)
    write_prhts_ssp(tmp_path / "build" / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    (tmp_path / "example.py").write_text(code + REPORT)
    proc = subprocess.run(
        [sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout.splitlines()
    points = [ln for ln in out if ln.startswith("Omega = ")]
    labels = {float(ln.split()[2].rstrip(":")): ln.split()[3] for ln in points}
    shape = next(ln for ln in out if ln.startswith("SHAPE")).split()
    assert len(labels) == 13 and labels[float(shape[-1])] == "P1"
    assert shape[1:3] == ["(13,", "40)"]
    assert (tmp_path / "results" / "omega_python.nc").is_file()
    assert "SETTINGS 300 True" in out
    n_criteria = int(next(ln for ln in out if ln.startswith("CRITERIA")).split()[1])
    assert any(ln.startswith("check passed") or ln.startswith("check failed") for ln in out)
    assert sum("PASS" in ln or "FAIL" in ln for ln in out) == n_criteria > 0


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
