"""Every figure of the paper's section 4, plus overlays, spectra and a regime map.

    python -m orchestration.figures.paper [--out results] [--quick | --smoke]

Writes PNG and PDF into ``--out``: bifurcation diagrams against Omega (paper Fig. 4) and
zeta (Fig. 10), time histories and phase planes at the paper's sample points
(Fig. 5-8, 11-15), Poincaré maps (Fig. 9, 13), co-simulation-over-monolithic overlays (time histories, and the main job's co-simulation
sweep over the monolithic bifurcation diagram),
amplitude spectra, the Omega x zeta regime map, and ``sample_points.json`` with the
label of each sample point and the numbers behind it.  ``--quick`` uses coarse grids;
``--smoke`` every figure from a few points and short runs (a test that the pipeline runs;
the sample points keep the paper's transient, with fewer points and a shorter exponent).
"""

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from prhts import SystemParams
from prhts import monolithic as mono
from prhts.analysis import amplitude_spectrum, classify
from prhts.analysis.classify import criterion_text
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.analysis.settle import settle
from prhts.cli_parser import Parser
from prhts.engine import MonolithicEngine
from prhts.numerics import REFERENCE_STEPS

from ..cliutil import Status, check_output_folder, positive_int
from ..cosim.ssp import require_ssp
from ..defaults import DEFAULT_SSP
from ..errors import CoSimulationError
from ..studies.sample_points import OMEGA_SAMPLES, ZETA_OMEGA_SAMPLES, ZETA_SAMPLES
from ..studies.sample_points import OMEGA_ZETA_SWEEP as ZETA_SWEEP_OMEGA
from ..sweeps import SweepConfig, run_sweep
from .bifurcation import LABEL_COLOURS, bifurcation_figure, overlay_diagram

OMEGA_POINTS = tuple(w for w, _ in OMEGA_SAMPLES)  # paper Fig. 5-8, zeta = 0.035
ZETA_POINTS = tuple(z for z, _ in ZETA_SAMPLES)  # paper Fig. 11-15, at ZETA_SWEEP_OMEGA


@dataclass(frozen=True)
class Preset:
    """Grid sizes and run lengths of one resolution."""

    sweep_points: int  # bifurcation diagrams (monolithic, continuation)
    sweep_transient: int
    sweep_record: int
    sweep_lle: int  # Benettin periods per point of the diagrams (labels by λ)
    sample_transient: int  # sample points (time histories, Poincaré maps, labels)
    record: int
    lle_periods: int
    cosim_points: int  # co-simulation sweep over the monolithic diagram
    cosim_transient: int
    cosim_record: int
    cosim_lle: int  # Benettin periods per point, as the main job (./build.sh)
    map_omegas: int  # regime map
    map_zetas: int
    map_transient: int
    map_record: int
    map_lle: int  # periods of Benettin's exponent per regime-map point (labels by λ)
    curve_zetas: int  # values of ζ at which the Floquet boundaries are located


PRESETS = {
    "full": Preset(
        sweep_points=241,
        sweep_transient=800,
        sweep_record=200,
        sweep_lle=1000,
        sample_transient=1500,
        record=1000,
        lle_periods=3000,
        cosim_points=41,
        cosim_transient=1500,
        cosim_record=200,
        cosim_lle=1000,
        map_omegas=61,
        map_zetas=25,
        map_transient=800,
        map_record=200,
        map_lle=1000,
        curve_zetas=25,
    ),
    "quick": Preset(
        sweep_points=31,
        sweep_transient=800,
        sweep_record=200,
        sweep_lle=300,
        sample_transient=1500,
        record=200,
        lle_periods=600,
        cosim_points=11,
        cosim_transient=400,
        cosim_record=100,
        cosim_lle=300,
        map_omegas=13,
        map_zetas=7,
        map_transient=600,
        map_record=120,
        map_lle=300,
        curve_zetas=4,
    ),
    "smoke": Preset(
        sweep_points=5,
        sweep_transient=200,
        sweep_record=100,
        sweep_lle=50,
        sample_transient=1500,
        record=100,
        lle_periods=200,
        cosim_points=2,
        cosim_transient=50,
        cosim_record=100,
        cosim_lle=50,
        map_omegas=4,
        map_zetas=3,
        map_transient=200,
        map_record=100,
        map_lle=50,
        curve_zetas=2,
    ),
}


PRESET = {"name": "full"}  # the preset being drawn: marks the figures of the short ones


def data_name(name: str) -> str:
    """The name of a figure, data file or folder of the preset being drawn: a --quick or
    --smoke run's carry the preset (``<name>_smoke``), so they never replace (or are taken
    for) a full run's."""
    preset = PRESET["name"]
    return name if preset == "full" else f"{name}_{preset}"


def save(fig, out: Path, name: str) -> list:
    """PNG and PDF of ``fig``; a --quick or --smoke figure carries the preset in its file
    name (``<name>_smoke.png``) and a note on the figure, so it is never taken for a result."""
    preset = PRESET["name"]
    name = data_name(name)
    if preset != "full":
        note = f"[{preset} preset: a check of the pipeline, not a result]"
        title = fig._suptitle  # (a line of its own under the title: never over a panel)
        if title is not None and title.get_text():
            title.set_text(f"{title.get_text()}\n{note}")
        else:
            fig.suptitle(note, fontsize=9, color="C3")
    paths = []
    for ext in ("png", "pdf"):
        path = out / f"{name}.{ext}"
        fig.savefig(path, dpi=130)
        paths.append(path)
    plt.close(fig)
    return paths


SAMPLE_MAX_TRANSIENT = 10000  # as prhts sample-points


def sample_point(params: SystemParams, lle_periods: int, record: int, transient: int):
    """Section, time history, label and λ at a sample point: the transient extended
    until the section settles (``prhts.analysis.settle``), as ``prhts sample-points``."""
    engine = MonolithicEngine(params)
    settled = settle(engine, transient, record, max(transient, SAMPLE_MAX_TRANSIENT))
    y_section = engine.get_state()
    lle = largest_lyapunov(params, y0=y_section, periods=lle_periods)
    sec = settled.section
    c = classify(sec.x, sec.x_dot, lle.exponent)
    run = mono.simulate(params, periods=60, steps_per_period=REFERENCE_STEPS, y0=y_section, t0=0.0)
    return settled, run, c, lle


def dynamics_figure(params, title, sec, run, c, out, name):
    tau = run.t * params.gear.omega_n
    fig, (a, b, p) = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    a.plot(tau[-30 * REFERENCE_STEPS :], run["x"][-30 * REFERENCE_STEPS :], lw=0.7)
    a.set_xlabel("τ")
    a.set_ylabel("x")
    a.set_title("(a) dynamic trajectory")
    b.plot(run["x"], run["x_dot"], lw=0.5)
    b.set_xlabel("x")
    b.set_ylabel("dx/dτ")
    b.set_title("(b) phase plane")
    p.plot(sec.section.x, sec.section.x_dot, ".", ms=2)
    p.set_xlabel("x")
    p.set_ylabel("dx/dτ")
    p.set_title(f"(c) Poincaré map, {len(sec.section.x)} points")
    settled = "" if sec.settled else ", not settled"
    fig.suptitle(
        f"{title}: {c.label}  (K = {c.k01:.2f}, λ = {c.lle:.2e} / τ; "
        f"after {sec.transient} transient periods{settled})"
    )
    return save(fig, out, name)


def transient_figure(params, title, windows, out, name):
    """The Poincaré section in successive windows from the operating point: how long the
    motion takes to settle (``windows``: (first, last) period pairs, increasing)."""
    engine = MonolithicEngine(params)
    fig, axes = plt.subplots(
        1, len(windows), figsize=(4.2 * len(windows), 3.6), constrained_layout=True, sharey=True
    )
    done = 0
    for ax, (first, last) in zip(axes, windows, strict=True):
        engine.advance(first - done, sample=False)
        sec = engine.advance(last - first)
        done = last
        c = classify(sec.x, sec.x_dot, None)
        ax.plot(sec.x, sec.x_dot, ".", ms=2)
        ax.set_xlabel("x")
        ax.set_title(f"periods {first}–{last}: {c.label}", fontsize=10)
    axes[0].set_ylabel("dx/dτ")
    fig.suptitle(f"{title}: the Poincaré map while the motion settles, from the operating point")
    return save(fig, out, name)


def overlay_figure(params, title, sec, out, name, ssp):
    """Co-simulation (default algorithm and step) over the monolithic reference."""
    from ..cosim import CoSimulation, Recorder, run_values
    from ..defaults import DEFAULT_ALGORITHM, DEFAULT_STEPS_PER_PERIOD

    period = params.gear.mesh_period
    m = DEFAULT_STEPS_PER_PERIOD
    n = 40
    ref = mono.simulate(
        params, periods=n, steps_per_period=REFERENCE_STEPS, record_every=REFERENCE_STEPS // m
    )
    with CoSimulation.from_ssp(ssp) as sim:
        run = sim.run(
            n * period,
            period / m,
            algorithm=DEFAULT_ALGORITHM,
            values=run_values(params, m),
            recorder=Recorder(["gear.x"]),
        )
    fig, ax = plt.subplots(figsize=(9, 3.4), constrained_layout=True)
    tau = ref.t * params.gear.omega_n
    ax.plot(tau, ref["x"], lw=1.6, color="0.7", label="monolithic RK4 (T_m/128)")
    ax.plot(
        run.time * params.gear.omega_n,
        run["gear.x"],
        lw=0.7,
        color="C3",
        label=f"co-simulation, {DEFAULT_ALGORITHM}, H = T_m/{m}",
    )
    ax.set_xlabel("τ")
    ax.set_ylabel("x")
    ax.set_title(f"{title}: co-simulation over the monolithic reference, from the operating point")
    ax.legend(loc="lower right", fontsize=8)
    return save(fig, out, name)


def spectra_figure(runs, out, name):
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    peak = 0.0
    for i, (title, params, run) in enumerate(runs):
        f_m = params.gear.omega_m / (2 * np.pi)
        freq, amp = amplitude_spectrum(run["x"], run.t[1] - run.t[0], f_m)
        shifted = amp * 10.0 ** (-2 * i)
        peak = max(peak, float(np.max(shifted[1:])))  # (not the mean at frequency 0)
        ax.semilogy(freq, shifted, lw=0.7, label=title)
    ax.set_xlim(0, 3)
    # six decades below the lowest curve's peak: the round-off floor stays out of view
    ax.set_ylim(peak * 10.0 ** (-2 * (len(runs) - 1) - 6), peak * 3)
    ax.set_xlabel("frequency / mesh frequency")
    ax.set_ylabel("amplitude of x (each curve 10⁻² below the one before)")
    ax.legend(fontsize=8)
    ax.set_title("Amplitude spectra at the sample points")
    return save(fig, out, name)


def regime_map(out: Path, omegas, zetas, transient, record, lle, scheduler, curves=None):
    """Motion label over an Omega x zeta grid (monolithic engine, one sweep per zeta,
    labels by Lyapunov exponent), with the Floquet boundaries ``curves`` (rows of
    ``boundary_curves``) drawn over it."""
    import xarray as xr

    folder = out / data_name("regime_map")  # its sweeps, labels and curves

    labels = np.empty((len(zetas), len(omegas)), dtype=object)
    for i, z in enumerate(zetas):
        cfg = SweepConfig(
            "Omega",
            omegas[0],
            omegas[-1],
            len(omegas),
            "monolithic",
            {"zeta": float(z)},
            transient,
            record,
            lle_periods=lle,
        )
        path = run_sweep(
            cfg,
            folder / f"zeta_{z:.4f}.nc",
            scheduler=scheduler,
            progress=False,
            replace=True,
        )
        with xr.open_dataset(path) as ds:
            labels[i] = ds["label"].values
    names = ["P1", "P2", "P3", "P4", "Pn", "QP", "chaos", "aperiodic", "failed"]
    code = {n: k for k, n in enumerate(names)}
    grid = np.vectorize(lambda s: code.get(s, code["Pn"]))(labels)
    shown = sorted(set(grid.ravel().tolist()))  # the legend lists what occurs, nothing else
    from matplotlib.colors import ListedColormap

    colours = [LABEL_COLOURS.get(n, "#c9b6e4") for n in names]
    colours[2], colours[3] = "#a9c6ea", "#7fa8dc"
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    ax.pcolormesh(
        omegas,
        zetas,
        grid,
        cmap=ListedColormap(colours),
        vmin=-0.5,
        vmax=len(names) - 0.5,
        shading="nearest",
    )
    counts = {k: int(np.sum(grid == k)) for k in shown}
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[k]) for k in shown]
    legend = [f"{'P5 or longer' if names[k] == 'Pn' else names[k]} ({counts[k]})" for k in shown]
    for key, kinds, style, text in (
        ("P1", ("PD",), "k-o", "P1 → P2: period doubling (Floquet)"),
        ("P2", ("PD",), "k--s", "P2 → P4: period doubling (Floquet)"),
        ("P2", ("NS",), "k:^", "P2 → torus: Neimark–Sacker (Floquet)"),
        ("P2", ("fold",), "kx", "end of the P2 branch: fold (Floquet)"),
    ):
        pts = [
            (r[f"{key}_loss"], r["zeta"])
            for r in curves or []
            if r[f"{key}_loss"] and r[f"{key}_kind"] in kinds
        ]
        if pts:
            (line,) = ax.plot(
                *zip(*pts, strict=True), style, ms=3, lw=1.0, mfc="white", clip_on=False
            )
            handles.append(line)
            legend.append(text)
    ax.legend(handles, legend, loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8)
    ax.set_xlabel("Ω")
    ax.set_ylabel("ζ")
    ax.set_xlim(omegas[0], omegas[-1])
    ax.set_ylim(zetas[0], zetas[-1])
    ax.set_title(
        "Regime map (monolithic engine, fresh starts from the operating point)", fontsize=10
    )
    fig.text(0.01, 0.0, "labels: " + criterion_text(lle), fontsize=7, color="0.3", va="bottom")
    fig.get_layout_engine().set(h_pad=0.2)
    np.save(folder / "labels.npy", labels.astype(str))
    if curves is not None:
        (folder / "boundary_curves.json").write_text(json.dumps(curves, indent=1))
    return save(fig, out, "regime_map")


def main(argv=None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="folder of the figures")
    parser.add_argument(
        "--ssp",
        default=DEFAULT_SSP,
        help="SSP file of the two FMUs (for the co-simulation figures; --no-cosim: none)",
    )
    parser.add_argument(
        "--no-cosim",
        action="store_true",
        help="only the monolithic reference's figures (no SSP needed)",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="coarse grids and short runs")
    mode.add_argument("--smoke", action="store_true", help="a few points, shortest runs")
    parser.add_argument(
        "--workers", type=positive_int, help="local Dask workers (default: one per core)"
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress on stderr (at a terminal)"
    )
    args = parser.parse_args(argv)
    try:
        check_output_folder(args.out, "--out")
    except CoSimulationError as err:
        parser.error(str(err))
    if not args.no_cosim:
        try:  # the co-simulation figures need the FMUs: said now, not skipped in silence
            require_ssp(args.ssp)
        except CoSimulationError as err:
            parser.error(f"{err}; or --no-cosim for the reference's figures only")
    from ..sweeps.runner import connect

    preset = "smoke" if args.smoke else "quick" if args.quick else "full"
    status = Status(False if args.no_progress else None)
    status.say(f"prhts figures, {preset} preset, into {args.out}")
    with status.stage("starting a local Dask cluster"):
        client, cluster = connect(None, args.workers)  # one cluster for every sweep
    try:
        return _figures(args, PRESETS[preset], preset, cluster.scheduler_address, status)
    except CoSimulationError as err:  # one line, as every command
        print(f"error: {err}".splitlines()[0], file=sys.stderr)
        return 1
    finally:
        client.close()
        cluster.close()


def _figures(args, s: Preset, preset: str, scheduler: str, status: Status) -> int:
    PRESET["name"] = preset
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    progress = status.enabled  # a bar per sweep, at a terminal, in every preset
    written = []
    base = SystemParams()
    # bifurcation diagrams (Fig. 4, 10): continuation up, monolithic engine
    sweep = (s.sweep_points, "monolithic")
    sweeps = {
        "fig04_bifurcation_Omega": SweepConfig(
            "Omega",
            1.0,
            1.6,
            *sweep,
            {"zeta": 0.035},
            s.sweep_transient,
            s.sweep_record,
            "up",
            s.sweep_lle,
        ),
        "fig10_bifurcation_zeta": SweepConfig(
            "zeta",
            0.02,
            0.08,
            *sweep,
            {"Omega": ZETA_SWEEP_OMEGA},
            s.sweep_transient,
            s.sweep_record,
            "down",
            s.sweep_lle,
        ),
    }
    for name, cfg in sweeps.items():
        # replace: the figures' own sweeps, recomputed when the model or the preset changed
        nc = run_sweep(
            cfg, out / f"{data_name(name)}.nc", scheduler=scheduler, progress=progress, replace=True
        )
        written += save(bifurcation_figure(nc), out, name)
    # sample points (Fig. 5-9, 11-15)
    table = {}
    spectra = []
    cases = [
        (f"Ω = {w}", base.replace(Omega=w, zeta=ZETA_OMEGA_SAMPLES), f"Omega_{w}")
        for w in OMEGA_POINTS
    ]
    cases += [
        (f"ζ = {z}", base.replace(Omega=ZETA_SWEEP_OMEGA, zeta=z), f"zeta_{z}") for z in ZETA_POINTS
    ]
    for title, params, tag in cases:
        with status.stage(f"sample point {title}"):
            sec, run, c, lle = sample_point(params, s.lle_periods, s.record, s.sample_transient)
        written += dynamics_figure(params, title, sec, run, c, out, f"dynamics_{tag}")
        table[title] = {
            **c.as_dict(),
            "lle_first_half": lle.exponent_first_half,
            "transient": sec.transient,
            "settled": sec.settled,
            "record": s.record,
            "lle_periods": s.lle_periods,
        }
        spectra.append((f"{title} ({c.label})", params, run))
    with status.stage("the long transient at ζ = 0.035"):
        written += transient_figure(
            base.replace(Omega=ZETA_SWEEP_OMEGA, zeta=0.035),
            f"Ω = {ZETA_SWEEP_OMEGA}, ζ = 0.035",
            ((0, 500), (500, 1500), (2500, 3500)),
            out,
            "transient_zeta_0.035",
        )
    written += spectra_figure(spectra[:4], out, "spectra_Omega")
    written += spectra_figure(spectra[4:], out, "spectra_zeta")
    if not args.no_cosim:
        for title, params, tag in (cases[0], cases[1]):
            with status.stage(f"co-simulation over the reference at {title}"):
                written += overlay_figure(params, title, None, out, f"overlay_{tag}", args.ssp)
        # the main job's co-simulation sweep (./build.sh): resumed if it is already there
        cosim = SweepConfig(
            "Omega",
            1.0,
            1.6,
            s.cosim_points,
            "cosim",
            {},
            s.cosim_transient,
            s.cosim_record,
            lle_periods=s.cosim_lle,
            ssp=args.ssp,
        )
        cosim_nc = run_sweep(
            cosim,
            out / f"{data_name('Omega_sweep_cosim')}.nc",
            scheduler=scheduler,
            progress=progress,
            replace=True,
        )
        written += save(
            overlay_diagram(out / f"{data_name('fig04_bifurcation_Omega')}.nc", cosim_nc),
            out,
            "overlay_bifurcation_Omega",
        )
    omegas = np.linspace(1.0, 1.6, s.map_omegas)
    zetas = np.linspace(0.02, 0.08, s.map_zetas)
    from ..studies.boundary_curves import boundary_curves

    with status.stage("Floquet boundary curves"):
        curves = boundary_curves(base, np.linspace(0.02, 0.08, s.curve_zetas))
    with status.stage(f"regime map: {len(omegas)} x {len(zetas)} points"):
        written += regime_map(
            out, omegas, zetas, s.map_transient, s.map_record, s.map_lle, scheduler, curves
        )
    (out / f"{data_name('sample_points')}.json").write_text(json.dumps(table, indent=1))
    for title, row in table.items():
        print(
            f"{title:10s} {row['label']:6s} period {row['period']} residual {row['period_residual']:.1e} K {row['k01']:.2f} LLE {row['lle']:+.2e}/tau"
        )
    print(f"wrote {len(written)} figures into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
