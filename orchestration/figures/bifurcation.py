"""Figures of sweep results: bifurcation diagrams with the motion labels shaded."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from prhts.analysis.classify import criterion_text

LABEL_COLOURS = {
    "P1": "#d8ecd8",
    "P2": "#d8e4f4",
    "QP": "#f6ecd0",
    "chaos": "#f4d8d8",
    "failed": "#bbbbbb",
}
SYMBOLS = {"Omega": "Ω", "zeta": "ζ"}


def _colour(label: str) -> str:
    return LABEL_COLOURS.get(label, "#e6dcf0")  # higher periods


def bifurcation_diagram(results: str | Path, path: str | Path, branch: str | None = None) -> Path:
    """x at the Poincaré section against the swept parameter, regimes shaded."""
    import xarray as xr

    with xr.open_dataset(results) as ds:
        ds = ds.load()
    param = ds.attrs["parameter"]
    branches = [branch] if branch else list(dict.fromkeys(ds["branch"].values.tolist()))
    fig, axes = plt.subplots(
        len(branches), 1, figsize=(8, 3.6 * len(branches)), squeeze=False, constrained_layout=True
    )
    for ax, b in zip(axes[:, 0], branches, strict=True):
        sel = ds.where(ds["branch"] == b, drop=True).sortby("value")
        values = sel["value"].values
        labels = sel["label"].values
        # half a spacing beyond the end points, so that their section points are drawn whole
        pad = 0.5 * (values[-1] - values[0]) / max(len(values) - 1, 1)
        edges = np.concatenate(
            [[values[0] - pad], 0.5 * (values[1:] + values[:-1]), [values[-1] + pad]]
        )
        start = 0
        for i in range(1, len(values) + 1):
            if i == len(values) or labels[i] != labels[start]:
                ax.axvspan(edges[start], edges[i], color=_colour(str(labels[start])), lw=0)
                mid = 0.5 * (edges[start] + edges[i])
                if i - start >= 2 or len(values) < 30:
                    ax.text(
                        mid,
                        1.0,
                        str(labels[start]),
                        transform=ax.get_xaxis_transform(),
                        ha="center",
                        va="bottom",
                        fontsize=7,
                    )
                start = i
        x = sel["x"].values
        ax.plot(np.repeat(values, x.shape[1]), x.ravel(), ".", ms=1.2, color="k", alpha=0.7, mew=0)
        ax.set_xlim(edges[0], edges[-1])
        ax.set_xlabel(SYMBOLS.get(param, param))
        ax.set_ylabel("x at the Poincaré section")
        ax.set_title(
            f"{ds.attrs.get('title', '')}, engine {ds.attrs.get('engine')}, branch {b}",
            fontsize=9,
            pad=14,
        )
    # which criterion labelled the shaded regimes: the reader must not have to guess
    fig.text(
        0.5,
        0.0,
        "labels: " + criterion_text(int(ds.attrs.get("lle_periods", 0))),
        ha="center",
        va="bottom",
        fontsize=7,
        color="0.3",
    )
    fig.get_layout_engine().set(h_pad=0.25)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def bifurcation_overlay(reference: str | Path, other: str | Path, path: str | Path) -> Path:
    """Two sweeps of the same parameter on one diagram (e.g. co-simulation over monolithic)."""
    import xarray as xr

    fig, ax = plt.subplots(figsize=(8, 3.8), constrained_layout=True)
    styles = (("0.7", 1.5, "monolithic"), ("C3", 3.0, "co-simulation"))
    param = None
    for nc, (colour, size, default) in zip((reference, other), styles, strict=True):
        with xr.open_dataset(nc) as ds:
            ds = ds.load()
        param = ds.attrs["parameter"]
        x = ds["x"].values
        label = f"{ds.attrs.get('engine', default)} ({ds.sizes['point']} points)"
        ax.plot(
            np.repeat(ds["value"].values, x.shape[1]),
            x.ravel(),
            ".",
            ms=size,
            color=colour,
            mew=0,
            label=label,
        )
    ax.set_xlabel(SYMBOLS.get(param, param))
    ax.set_ylabel("x at the Poincaré section")
    ax.set_title("Bifurcation diagram: co-simulation over the monolithic reference", fontsize=10)
    ax.legend(markerscale=6, fontsize=8, loc="lower left")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
