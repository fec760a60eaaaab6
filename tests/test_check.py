"""`prhts check`: the co-simulation against the monolithic reference at a named point."""

import json

import pytest

from orchestration.studies import check

# short runs: the default point's P1 orbit settles within ~100 periods (docs/cosimulation.md)
SHORT = ["--transient", "600", "--record", "60", "--tail", "5", "--order-periods", "20"]


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    from orchestration.cosim import write_prhts_ssp

    path = tmp_path_factory.mktemp("check") / "PRHTS.ssp"
    return str(write_prhts_ssp(path, fmu_paths["TorqueConverter"].parent))


def test_periodic_point_passes(ssp, tmp_path, capsys):
    out = tmp_path / "check"
    assert check.main(["--ssp", ssp, "--set", "Omega=1.1", *SHORT, "--out", str(out)]) == 0
    report = json.loads((out / "check.json").read_text())
    assert report["passed"] and report["regime"] == "regular"
    assert report["monolithic"]["label"] == report["cosim"]["label"] == "P1"
    for c in report["criteria"]:
        assert c["passed"], c
    n = report["numbers"]
    # the physics behind the verdict: the coupling error falls with the macro step at the
    # order extrapolation promises (2), and the steady orbit is closer than the transient
    errors = [n["order_errors"][k] for k in ("8", "16", "32")]
    assert errors[0] > errors[1] > errors[2]
    assert all(1.5 < p < 2.5 for p in n["observed_orders"])
    assert n["section_max_dx"] < errors[1]
    assert (out / "check.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "verdict: PASS" in printed and "FAIL" not in printed


def test_chaotic_point_compares_statistics(ssp, tmp_path):
    from prhts.analysis.classify import LLE_CHAOS

    out = tmp_path / "check"
    argv = ["--ssp", ssp, "--set", "Omega=1.5", "--set", "zeta=0.025", "--out", str(out)]
    argv += ["--transient", "300", "--record", "1000", "--lle", "600", "--tail", "5"]
    assert check.main(argv) == 0
    report = json.loads((out / "check.json").read_text())
    assert report["regime"] == "irregular"
    assert report["monolithic"]["label"] == report["cosim"]["label"] == "chaos"
    names = [c["name"] for c in report["criteria"]]
    assert "Kolmogorov-Smirnov distance" in names and "Wasserstein distance / spread" in names
    assert all(lam > LLE_CHAOS for lam in report["numbers"]["lle"])
    # the KS tolerance is the critical distance for the two samples' sizes (the
    # Kolmogorov distribution's quantile, computed independently by scipy)
    from scipy.stats import kstwobign

    alpha = report["settings"]["ks_alpha"]
    expected = kstwobign.isf(alpha) * (2 / 1000) ** 0.5
    assert report["numbers"]["ks_critical"] == pytest.approx(expected, rel=1e-3)


def test_too_tight_tolerance_fails(ssp, capsys):
    args = ["--ssp", ssp, *SHORT, "--order-steps", "16,32", "--tol-section", "1e-7"]
    assert check.main(args) == 1
    rows = [line for line in capsys.readouterr().out.splitlines() if "FAIL" in line]
    assert len(rows) == 2  # the section criterion and the verdict
    assert "max |dx| at the section" in rows[0]
    assert rows[1].startswith("verdict: FAIL")


@pytest.mark.parametrize(
    "argv",
    [
        ["--set", "Omega"],
        ["--set", "Omega=fast"],
        ["--set", "nosuch=1"],
        ["--set", "zeta=-1"],
        ["--set", "J_pump=0"],
        ["--record", "50", "--lle", "0"],
        ["--steps-per-period", "7"],
        ["--order-steps", "16"],
        ["--algorithm", "euler"],
        ["--record", "ten"],
        ["--tol-section", "0"],
        ["--ks-alpha", "2"],
        ["--ssp", "no/such.ssp"],
        ["--params-file", "no/such.json"],
        ["--unknown-flag"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, ssp, capsys):
    if "--ssp" not in argv:
        argv = ["--ssp", ssp, *argv]
    assert check.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
