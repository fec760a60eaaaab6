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
    "aperiodic": "#e4e4e4",
    "failed": "#bbbbbb",
}
SYMBOLS = {"Omega": "Ω", "zeta": "ζ"}


def _colour(label: str) -> str:
    return LABEL_COLOURS.get(label, "#e6dcf0")  # higher periods


def label_runs(values, labels) -> list[tuple[str, float, float, int]]:
    """(label, first value, last value, points) of each run of equal labels, in order of
    ``values`` (sorted ascending)."""
    runs = []
    start = 0
    for i in range(1, len(values) + 1):
        if i == len(values) or labels[i] != labels[start]:
            runs.append((str(labels[start]), float(values[start]), float(values[i - 1]), i - start))
            start = i
    return runs


def _band_pad(values) -> float:
    """A quarter of the grid spacing: a band covers its own points, never the gap to the
    next label's, where the transition lies somewhere unknown."""
    return 0.25 * (values[-1] - values[0]) / max(len(values) - 1, 1)


def _settings_text(attrs: dict) -> str:
    """The sweep's settings in one line, for a diagram's title."""
    from prhts import SystemParams

    from ..sweeps.store import fixed_parameters

    try:
        base = fixed_parameters(attrs)  # the SSP's values and --set's
    except ValueError:
        base = {}

    other = {"Omega": "zeta", "zeta": "Omega"}.get(str(attrs.get("parameter")))
    if other and other not in base:  # the other axis of the paper's plane, at its default
        base[other] = getattr(SystemParams().gear, other)
    fixed = ", ".join(
        f"{SYMBOLS.get(k, k)} = {v:g}"
        for k, v in sorted(base.items())
        if isinstance(v, (int, float))
    )
    parts = [fixed] if fixed else []
    starts = attrs.get("continuation", "none")
    parts.append(
        f"{attrs.get('engine')}, {'fresh starts' if starts == 'none' else 'continuation ' + starts}, "
        f"transient ≥ {attrs.get('transient')} periods, {attrs.get('record')} section points"
        + (f" at phase {float(attrs['section_phase']):g} T_m" if "section_phase" in attrs else "")
    )
    return "; ".join(parts)


def bifurcation_diagram(results: str | Path, path: str | Path, branch: str | None = None) -> Path:
    """x at the Poincaré section against the swept parameter, regimes shaded: written to
    ``path`` (PNG or PDF)."""
    return _write(bifurcation_figure(results, branch), path)


def _write(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def bifurcation_figure(results: str | Path, branch: str | None = None):
    """The figure of :func:`bifurcation_diagram`: one axis per branch, each label's run of
    points shaded over its own span (a quarter spacing beyond its end points), a legend of
    the labels that occur with their point counts."""
    import xarray as xr

    with xr.open_dataset(results) as ds:
        ds = ds.load()
    param = ds.attrs["parameter"]
    branches = [branch] if branch else list(dict.fromkeys(ds["branch"].values.tolist()))
    fig, axes = plt.subplots(
        len(branches), 1, figsize=(9, 3.6 * len(branches)), squeeze=False, constrained_layout=True
    )
    for ax, b in zip(axes[:, 0], branches, strict=True):
        sel = ds.where(ds["branch"] == b, drop=True).sortby("value")
        values = sel["value"].values
        labels = sel["label"].values
        pad = _band_pad(values)
        for label, lo, hi, _count in label_runs(values, labels):
            ax.axvspan(lo - pad, hi + pad, color=_colour(label), lw=0)
            if hi - lo >= 0.06 * (values[-1] - values[0]):  # narrow bands: the legend names them
                ax.text(
                    0.5 * (lo + hi),
                    1.0,
                    label,
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="bottom",
                    fontsize=7,
                )
        occurring = list(dict.fromkeys(str(v) for v in labels))
        counts = {name: int(np.sum(labels == name)) for name in occurring}
        handles = [plt.Rectangle((0, 0), 1, 1, color=_colour(n)) for n in occurring]
        texts = [f"{n} ({counts[n]})" for n in occurring]
        x = sel["x"].values
        ax.plot(np.repeat(values, x.shape[1]), x.ravel(), ".", ms=1.2, color="k", alpha=0.7, mew=0)
        if "settled" in sel.variables:  # points whose section did not settle: in colour
            open_ = ~sel["settled"].values.astype(bool) & (labels != "failed")
            if open_.any():
                (marks,) = ax.plot(
                    np.repeat(values[open_], x.shape[1]),
                    x[open_].ravel(),
                    ".",
                    ms=2.0,
                    color="C1",
                    mew=0,
                )
                handles.append(marks)
                texts.append(f"not settled ({int(open_.sum())})")
        ax.legend(
            handles,
            texts,
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            framealpha=0.85,
            title="label (points)",
            title_fontsize=7,
        )
        edges = (values[0] - 2 * pad, values[-1] + 2 * pad)
        ax.set_xlim(edges[0], edges[-1])
        ax.set_xlabel(SYMBOLS.get(param, param))
        ax.set_ylabel("x at the Poincaré section")
        ax.set_title(
            f"{ds.attrs.get('title', '')}, branch {b}\n{_settings_text(ds.attrs)}",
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
    return fig


def bifurcation_overlay(reference: str | Path, other: str | Path, path: str | Path) -> Path:
    """Two sweeps of the same parameter on one diagram (e.g. co-simulation over monolithic),
    written to ``path``."""
    return _write(overlay_diagram(reference, other), path)


def overlay_diagram(reference: str | Path, other: str | Path):
    """The figure of :func:`bifurcation_overlay`."""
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
    return fig
