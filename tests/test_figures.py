"""The figure pipeline runs end to end, and library modules leave matplotlib's backend alone."""

import json
import os
import subprocess
import sys

from orchestration.figures.paper import OMEGA_POINTS, ZETA_POINTS

LIBRARY_MODULES = (
    "prhts.plots",
    "orchestration.figures.bifurcation",
    "orchestration.figures.paper",
    "orchestration.cosim.run",
    "orchestration.studies.convergence",
    "orchestration.studies.check",
)


def _python(code: str, **env) -> str:
    environ = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY")}
    environ.update(env)
    done = subprocess.run(
        [sys.executable, "-c", code], env=environ, capture_output=True, text=True, check=True
    )
    return done.stdout.strip()


def test_library_modules_keep_the_backend_a_user_chose():
    imports = "; ".join(f"import {m}" for m in LIBRARY_MODULES)
    code = f"import matplotlib; {imports}; print(matplotlib.get_backend())"
    assert _python(code, MPLBACKEND="svg") == "svg"


def test_headless_matplotlib_falls_back_to_agg_by_itself():
    """Why the command-line entry points need not select a backend either."""
    code = (
        "import matplotlib.pyplot as plt; fig, ax = plt.subplots(); "
        "print(plt.get_backend().lower())"
    )
    assert _python(code) == "agg"


def test_paper_figures_smoke(fmu_paths, tmp_path):
    from orchestration.cosim import write_prhts_ssp

    ssp = write_prhts_ssp(tmp_path / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    out = tmp_path / "figures"
    subprocess.run(
        [sys.executable, "-m", "orchestration.figures.paper", "--smoke", "--workers", "2"]
        + ["--out", str(out), "--ssp", str(ssp)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    tags = [f"Omega_{w}" for w in OMEGA_POINTS] + [f"zeta_{z}" for z in ZETA_POINTS]
    names = ["fig04_bifurcation_Omega", "fig10_bifurcation_zeta", "regime_map"]
    names += ["spectra_Omega", "spectra_zeta", "overlay_bifurcation_Omega", "transient_zeta_0.035"]
    names += [f"dynamics_{t}" for t in tags] + [f"overlay_{t}" for t in tags[:2]]
    for name in names:  # a smoke figure says so in its name (and on the figure)
        for ext in ("png", "pdf"):
            assert (out / f"{name}_smoke.{ext}").stat().st_size > 1000, name
            assert not (out / f"{name}.{ext}").exists(), name
    # and so do its data: a full run's sweeps, labels and table are never replaced
    for data in ("fig04_bifurcation_Omega.nc", "Omega_sweep_cosim.nc", "sample_points.json"):
        smoke = data.replace(".", "_smoke.", 1)
        assert (out / smoke).is_file() and not (out / data).exists(), data
    assert (out / "regime_map_smoke" / "labels.npy").is_file()
    assert not (out / "regime_map").exists()
    table = json.loads((out / "sample_points_smoke.json").read_text())
    titles = [f"Ω = {w}" for w in OMEGA_POINTS] + [f"ζ = {z}" for z in ZETA_POINTS]
    assert sorted(table) == sorted(titles)
    for title in titles:
        label = table[title]["label"]
        assert label in ("QP", "chaos", "aperiodic") or (label[0] == "P" and label[1:].isdigit()), (
            label
        )
        assert table[title]["transient"] >= 1500 and isinstance(table[title]["settled"], bool)


def test_bifurcation_bands_and_legend_come_from_the_data(tmp_path):
    """The shaded bands cover each run of equal labels from its first to its last point
    (a quarter spacing beyond), never the gap to the next run; the legend lists exactly the
    labels that occur, with their counts; the title names the fixed parameter."""
    import matplotlib.pyplot as plt
    import numpy as np
    import xarray as xr

    from orchestration.figures.bifurcation import bifurcation_figure, label_runs

    values = np.linspace(1.0, 1.6, 7)
    labels = np.array(["P1", "P1", "P2", "chaos", "chaos", "chaos", "P2"])
    rng = np.random.default_rng(0)
    ds = xr.Dataset(
        {
            "x": (("point", "section"), rng.standard_normal((7, 5))),
            "label": ("point", labels),
            "branch": ("point", np.array(["fresh"] * 7)),
        },
        coords={"value": ("point", values)},
        attrs={
            "parameter": "Omega",
            "engine": "monolithic",
            "continuation": "none",
            "transient": 1500,
            "record": 5,
            "lle_periods": 10,
            "base": "{}",
            "title": "PRHTS bifurcation sweep of Omega",
        },
    )
    nc = tmp_path / "sweep.nc"
    ds.to_netcdf(nc)
    runs = label_runs(values, labels)
    assert [(r[0], r[3]) for r in runs] == [("P1", 2), ("P2", 1), ("chaos", 3), ("P2", 1)]
    fig = bifurcation_figure(nc)
    ax = fig.axes[0]
    pad = 0.25 * 0.1
    spans = sorted(
        (round(b.x0, 9), round(b.x1, 9))
        for b in (p.get_bbox() if hasattr(p, "get_bbox") else p.get_extents() for p in ax.patches)
    )
    expected = sorted((round(lo - pad, 9), round(hi + pad, 9)) for _, lo, hi, _ in runs)
    assert spans == expected
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["P1 (2)", "P2 (2)", "chaos (3)"]
    assert "ζ = 0.035" in ax.get_title() and "transient ≥ 1500" in ax.get_title()
    plt.close(fig)
