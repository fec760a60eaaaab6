"""The main job's labels: co-simulation against the λ-labelled monolithic reference."""

import json

import numpy as np
import pytest
import xarray as xr

from orchestration.cosim import write_prhts_ssp
from orchestration.studies.labels import compare_labels, main
from orchestration.sweep import SweepConfig, run_sweep


@pytest.fixture(scope="module")
def sweeps(fmu_paths, tmp_path_factory):
    """Both engines at one point of each regime of the Ω sweep at ζ = 0.035, with the main
    job's settings (fresh starts, at least 1500 transient periods until settled, 200
    recorded) and λ."""
    from orchestration.sweeps.runner import local_cluster

    tmp = tmp_path_factory.mktemp("labels")
    ssp = write_prhts_ssp(tmp / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    # Ω = 1.10, 1.19, 1.28, 1.37, 1.46: P1, P2, QP, chaos, chaos (docs/sweep.md)
    out = {}
    with local_cluster(2) as cluster:
        for engine in ("monolithic", "cosim"):
            cfg = SweepConfig(
                parameter="Omega",
                start=1.1,
                stop=1.46,
                points=5,
                engine=engine,
                transient=1500,
                record=200,
                lle_periods=1000,
                ssp=str(ssp),
            )
            out[engine] = run_sweep(
                cfg, tmp / f"{engine}.nc", scheduler=cluster.scheduler_address, progress=False
            )
    return out


def test_cosimulation_labels_agree_with_the_monolithic_reference(sweeps):
    comparison = compare_labels(sweeps["monolithic"], sweeps["cosim"])
    assert [p.reference for p in comparison.points] == ["P1", "P2", "QP", "chaos", "chaos"]
    assert all(p.settled_reference and p.settled_other for p in comparison.points)
    assert comparison.agreeing == 5, comparison.table()
    assert "Benettin, 1000 periods" in comparison.criterion
    for p in comparison.points:  # the exponents agree in sign and size where it matters
        if p.reference == "chaos":
            assert p.lle_other > 0.004 and p.lle_reference > 0.004, p
        else:
            assert p.lle_other < 0.0015 and p.lle_reference < 0.0015, p
    assert main([str(sweeps["monolithic"]), str(sweeps["cosim"])]) == 0


def test_a_differing_label_exits_1_and_bad_input_exits_2(sweeps, tmp_path, capsys):
    with xr.open_dataset(sweeps["cosim"]) as ds:
        changed = ds.load()
    labels = changed["label"].values.copy()
    labels[1] = "P4"
    changed["label"] = ("point", labels)
    changed.to_netcdf(tmp_path / "changed.nc")
    assert main([str(sweeps["monolithic"]), str(tmp_path / "changed.nc")]) == 1
    out = capsys.readouterr().out
    assert "labels agree at 4 of 5 points" in out and "P2 (reference) vs P4" in out

    # the same difference where the other sweep's section did not settle: undecided, exit 0
    unsettled = changed.copy()
    flags = unsettled["settled"].values.copy()
    flags[1] = False
    unsettled["settled"] = ("point", flags)
    unsettled.to_netcdf(tmp_path / "unsettled.nc")
    assert main([str(sweeps["monolithic"]), str(tmp_path / "unsettled.nc")]) == 0
    out = capsys.readouterr().out
    assert "undecided at 1" in out and "P4*" in out and "<- undecided" in out

    # a failed point is no agreement and not undecided: exit 1
    failed = changed.copy()
    labels = failed["label"].values.astype(object)  # (a fixed width would cut "failed")
    labels[1], flags[1] = "failed", False
    failed["label"], failed["settled"] = ("point", labels), ("point", flags)
    failed.to_netcdf(tmp_path / "failed.nc")
    assert main([str(sweeps["monolithic"]), str(tmp_path / "failed.nc")]) == 1
    out = capsys.readouterr().out
    assert "no result at 1" in out and "<- no result" in out and "undecided" not in out

    # the same physics from an SSP (from_ssp: every value, defaults included) or from the
    # command line (base: only what was set) compares; other physics does not
    from prhts import SystemParams

    epsilon = SystemParams().gear.epsilon
    same = changed.copy()
    same.attrs["from_ssp"] = json.dumps({"zeta": 0.04, "epsilon": epsilon})
    same.attrs["base"] = "{}"
    elsewhere = changed.copy()
    elsewhere.attrs["from_ssp"], elsewhere.attrs["base"] = "{}", '{"zeta": 0.04}'
    same.to_netcdf(tmp_path / "same.nc")
    elsewhere.to_netcdf(tmp_path / "elsewhere.nc")
    assert main([str(tmp_path / "same.nc"), str(tmp_path / "elsewhere.nc")]) == 0
    capsys.readouterr()
    assert main([str(sweeps["monolithic"]), str(tmp_path / "same.nc")]) == 2  # zeta 0.035
    assert "fix different other parameters" in capsys.readouterr().err

    other = changed.assign_coords(value=("point", changed["value"].values + 0.01))
    other.to_netcdf(tmp_path / "shifted.nc")
    assert main([str(sweeps["monolithic"]), str(tmp_path / "shifted.nc")]) == 2
    assert "not of the same points" in capsys.readouterr().err
    # the reference must carry exponents
    no_lle = changed.copy()
    no_lle.attrs["lle_periods"] = 0
    no_lle.to_netcdf(tmp_path / "no_lle.nc")
    assert main([str(tmp_path / "no_lle.nc"), str(sweeps["cosim"])]) == 2
    assert "no Lyapunov exponents" in capsys.readouterr().err
    assert np.isfinite(changed["lle"].values).all()


def test_sample_points_table_of_the_reference(tmp_path):
    """The eight sample points, one engine, short runs: every row, the paper's label beside
    the model's, files written; the clearest points carry the paper's label already."""
    from orchestration.studies.sample_points import SAMPLE_POINTS
    from orchestration.studies.sample_points import main as sample_points

    args = ["--engines", "monolithic", "--transient", "400", "--record", "100", "--lle", "200"]
    assert sample_points([*args, "--out", str(tmp_path), "--workers", "1"]) == 0
    import json

    data = json.loads((tmp_path / "sample_points.json").read_text())
    rows = data["rows"]
    assert [(r["Omega"], r["zeta"], r["paper"]) for r in rows] == [tuple(p) for p in SAMPLE_POINTS]
    by_point = {(r["Omega"], r["zeta"]): r["monolithic"] for r in rows}
    assert by_point[1.1, 0.035]["label"] == "P1"
    assert by_point[1.5, 0.035]["label"] == "chaos" and by_point[1.5, 0.035]["lambda"] > 0.01
    table = (tmp_path / "sample_points.md").read_text()
    assert table.count("\n| 1.") == 8 and "**P1**" in table and "Benettin, 200 periods" in table
