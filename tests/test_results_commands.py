"""prhts plot, export and params: a finished sweep's file re-plotted and exported without
computing anything, and the parameters listed from the dataclasses."""

import csv
import dataclasses
import shutil

import numpy as np
import pytest
import xarray as xr

from orchestration.cli import main as prhts
from orchestration.sweeps.config import SweepConfig
from orchestration.sweeps.point import PointResult
from orchestration.sweeps.store import ResultStore
from prhts import GearTrainParams, TorqueConverterParams

LABELS = ["P1", "P2", "failed"]


@pytest.fixture
def sweep_file(tmp_path):
    """A sweep's NetCDF file written by the store from three made-up points (P1, P2 and a
    failed one), its parts folder removed: nothing could be recomputed from it."""
    config = SweepConfig("Omega", 1.0, 1.2, 3, engine="monolithic", base={"zeta": 0.05})
    out = tmp_path / "s.nc"
    store = ResultStore(out, config.manifest())
    branches = config.branches()
    for i, value in enumerate(branches["fresh"]):
        if LABELS[i] == "failed":
            result = PointResult.failed(value, 4, "ValueError: diverged")
        else:
            x = np.arange(4) * 0.1 + value
            result = PointResult(value, x, -x, LABELS[i], i + 1)
        store.save("fresh", i, result)
    store.assemble(branches, {**config.manifest(), "title": "PRHTS bifurcation sweep of Omega"})
    shutil.rmtree(store.parts)
    return out


def test_plot_draws_the_diagram_of_a_finished_sweep_again(sweep_file, tmp_path, capsys):
    assert prhts(["plot", str(sweep_file), "--figure", str(tmp_path / "d.svg")]) == 0
    svg = (tmp_path / "d.svg").read_text()
    assert "P1 (1)" in svg and "P2 (1)" in svg  # the labels' legend, with their counts
    assert prhts(["plot", str(sweep_file)]) == 0  # default: next to the results
    assert sweep_file.with_suffix(".png").stat().st_size > 1000
    assert not sweep_file.with_name("s.nc.parts").exists()  # nothing recomputed or stored


@pytest.mark.parametrize("command", ["plot", "export"])
def test_a_file_that_is_not_a_sweeps_netcdf_is_refused_in_one_line(command, tmp_path, capsys):
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("t", np.zeros(3))}).to_netcdf(other)
    text = tmp_path / "notes.nc"
    text.write_text("not NetCDF")
    extra = ["--csv", str(tmp_path / "x.csv")] if command == "export" else []
    for path, says in ((other, "no x"), (text, "(NetCDF)"), (tmp_path / "none.nc", "no such")):
        capsys.readouterr()
        assert prhts([command, str(path), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and "\n" not in err and says in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.nc", "other.nc"]


def test_export_writes_one_row_per_section_point_with_its_parameters_and_label(
    sweep_file, tmp_path
):
    out = tmp_path / "points.csv"
    assert prhts(["export", str(sweep_file), "--csv", str(out)]) == 0
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    with xr.open_dataset(sweep_file) as ds:
        x, values = ds["x"].values, ds["value"].values
    assert len(rows) == 8  # 4 section points of each finished point, none of the failed one
    assert list(rows[0]) == [
        "point", "branch", "Omega", "zeta", "section", "x", "x_dot", "label", "period", "settled",
    ]  # fmt: skip
    for row in rows:
        i, k = int(row["point"]), int(row["section"])
        assert float(row["Omega"]) == values[i] and float(row["zeta"]) == 0.05
        assert float(row["x"]) == x[i, k] and float(row["x_dot"]) == -x[i, k]  # exact
        assert row["label"] == LABELS[i] and int(row["period"]) == i + 1


def test_params_lists_every_parameter_with_value_unit_range_and_meaning(capsys):
    assert prhts(["params"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for cls in (GearTrainParams, TorqueConverterParams):
        for f in dataclasses.fields(cls):
            (line,) = [ln for ln in lines if ln.split()[:1] == [f.name]]
            assert f.metadata["unit"] in line.split() and line.endswith(f.metadata["description"])
    (zeta,) = [ln for ln in lines if ln.split()[:1] == ["zeta"]]
    assert zeta.split()[1] == f"{GearTrainParams().zeta:g}"
    (planets,) = [ln for ln in lines if ln.split()[:1] == ["n_planets"]]
    assert "an integer in [1, 12]" in planets  # the range the dataclass checks (1 <= N < 13)
    with pytest.raises(ValueError, match=r"n_planets must be an integer in \[1, 12\]"):
        GearTrainParams(n_planets=13)  # the same words as the check's


@pytest.mark.parametrize(
    "argv",
    [
        ["params", "zeat"],
        ["sweep", "--engine", "monolithic", "--set", "zeat=0.03", "--no-progress"],
        ["sweep", "--engine", "monolithic", "--param", "zeat", "--no-progress"],
        ["check", "--set", "zeat=0.03"],
    ],
)
def test_an_unknown_parameter_name_suggests_the_closest(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert prhts(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("unknown parameter 'zeat'; did you mean zeta?") and "\n" not in err, err
