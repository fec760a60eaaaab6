"""Co-simulation against the monolithic reference: convergence and attractor statistics.

    python -m orchestration.studies.convergence [--ssp build/PRHTS.ssp] [--out docs]

Writes docs/cosimulation_convergence.png and prints the tables of docs/cosimulation.md.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prhts import SystemParams
from prhts import monolithic as mono
from prhts.cli_parser import Parser

from ..cliutil import check_output_folder
from ..cosim import CoSimulation, Recorder, run_values
from ..cosim.ssp import require_ssp
from ..defaults import DEFAULT_ALGORITHM, DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS
from ..errors import CoSimulationError

# a chaotic point of the default model: largest Lyapunov exponent +0.011 per tau, K = 0.87
CHAOTIC = SystemParams().replace(Omega=1.5, zeta=0.025)


@dataclass
class ConvergenceRow:
    algorithm: str
    macro_per_period: int
    error: float  # max |x - x_ref| at the section times
    amplitude_error: float  # relative error of the steady peak-to-peak amplitude of x
    energy_residual: float  # largest relative bond residual
    wall_time: float


def convergence(sim: CoSimulation, params: SystemParams, algorithms, steps, periods=50, tail=10):
    """Error of x against the monolithic RK4 for each algorithm and macro step."""
    period = params.gear.mesh_period
    ref = mono.simulate(params, periods=periods, steps_per_period=REFERENCE_STEPS)["x"]
    rows = []
    for algorithm in algorithms:
        for m in steps:
            run = sim.run(
                periods * period,
                period / m,
                algorithm=algorithm,
                values=run_values(params, m),
                recorder=Recorder(["gear.x"]),
            )
            x = run["gear.x"]
            x_ref = ref[:: REFERENCE_STEPS // m]
            amp, amp_ref = np.ptp(x[-tail * m :]), np.ptp(x_ref[-tail * m :])
            rows.append(
                ConvergenceRow(
                    algorithm,
                    m,
                    float(np.max(np.abs(x[::m] - x_ref[::m]))),
                    float((amp - amp_ref) / amp_ref),
                    max(b.relative_residual for b in run.bonds),
                    run.wall_time,
                )
            )
    return rows


def observed_orders(rows, algorithm):
    r = sorted((x for x in rows if x.algorithm == algorithm), key=lambda x: x.macro_per_period)
    return [float(np.log2(a.error / b.error)) for a, b in zip(r[:-1], r[1:], strict=True)]


@dataclass
class AttractorComparison:
    mean: tuple  # (monolithic, co-simulation)
    std: tuple
    ks_statistic: float  # two-sample Kolmogorov-Smirnov distance of the Poincaré x
    wasserstein: float  # first Wasserstein distance, in units of x
    points: int


def attractor_statistics(
    sim, params, transient=300, points=1000, algorithm=DEFAULT_ALGORITHM, m=DEFAULT_STEPS_PER_PERIOD
):
    """Poincaré-point distribution of x: co-simulation against the monolithic model."""
    from scipy.stats import ks_2samp, wasserstein_distance

    period = params.gear.mesh_period
    xm = mono.poincare_section(params, transient_periods=transient, periods=points)["x"][1:]
    run = sim.run(
        (transient + points) * period,
        period / m,
        algorithm=algorithm,
        values=run_values(params, m),
        recorder=Recorder(["gear.x"], every=m),
    )
    xc = run["gear.x"][transient + 1 :]
    return AttractorComparison(
        (float(xm.mean()), float(xc.mean())),
        (float(xm.std()), float(xc.std())),
        float(ks_2samp(xm, xc).statistic),
        float(wasserstein_distance(xm, xc)),
        len(xc),
    )


def plot_convergence(rows, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for algorithm in dict.fromkeys(r.algorithm for r in rows):
        r = sorted((x for x in rows if x.algorithm == algorithm), key=lambda x: x.macro_per_period)
        h = [1.0 / x.macro_per_period for x in r]
        ax.loglog(h, [x.error for x in r], "o-", label=algorithm)
    h = np.array([1 / 8, 1 / 64])
    ax.loglog(h, 0.3 * h, "k:", lw=0.8, label="order 1")
    ax.loglog(h, 0.8 * h**2, "k--", lw=0.8, label="order 2")
    ax.set_xlabel("macro step  H / T_m")
    ax.set_ylabel("max |x - x_ref| over 50 mesh periods")
    ax.set_title("Co-simulation vs monolithic RK4 (period-1: Omega 1.1, zeta 0.035)", fontsize=10)
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", default=DEFAULT_SSP, help="system file")
    parser.add_argument(
        "--out", type=Path, default=Path("results"), help="folder for the figure (docs/ holds ours)"
    )
    args = parser.parse_args(argv)
    try:  # bad input before any work: one line, exit 2
        require_ssp(args.ssp)
        check_output_folder(args.out, "--out")
    except CoSimulationError as err:
        parser.error(str(err))
    params = SystemParams()
    algorithms = ("jacobi", "gauss-seidel", "gauss-seidel-reverse", "extrapolation", "iterative")
    with CoSimulation.from_ssp(args.ssp) as sim:
        rows = convergence(sim, params, algorithms, (8, 16, 32, 64))
        print(
            "| algorithm | H / T_m | max error of x | amplitude error | bond energy residual | wall time (s) |"
        )
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(
                f"| {r.algorithm} | 1/{r.macro_per_period} | {r.error:.3e} | {r.amplitude_error:+.2e} "
                f"| {r.energy_residual:.2e} | {r.wall_time:.2f} |"
            )
        for algorithm in algorithms:
            print(
                algorithm,
                "observed orders:",
                ", ".join(f"{o:.2f}" for o in observed_orders(rows, algorithm)),
            )
        print(plot_convergence(rows, args.out / "cosimulation_convergence.png"))
        for algorithm in ("jacobi", "extrapolation"):
            a = attractor_statistics(sim, CHAOTIC, algorithm=algorithm)
            print(f"chaotic Omega = 1.5, zeta = 0.025, {algorithm}, H = T_m/16:", a)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
