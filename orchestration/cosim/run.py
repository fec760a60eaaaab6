"""Run one co-simulation of the PRHTS and write its time series and a figure.

    python -m orchestration.cosim.run --set Omega=1.2 --periods 200 --out results/run

Writes <out>/run.csv (streamed as the run goes, so a failed run keeps what it computed) and
<out>/run.png (time history and phase plane of x).  Errors print one line and exit 1.
"""

import csv
import sys
from pathlib import Path

from prhts import SystemParams
from prhts.cli_parser import Parser

from ..cliutil import Status
from ..defaults import DEFAULT_ALGORITHM, DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes
from .master import ALGORITHMS, CoSimulation
from .recorder import Recorder
from .ssp import require_ssp
from .system import edited_start_values, run_values

DEFAULT_RECORD = (
    "gear.x",
    "gear.x_dot",
    "gear.omega_sun",
    "gear.omega_carrier",
    "gear.omega_ring",
    "converter.Q",
    "converter.tau_pump",
    "converter.tau_turbine",
)


def parse_params(items, params_file: str | None = None, ssp: str | None = None) -> SystemParams:
    """The parameters of a run: the SSP's values (if given), under --set/--params-file."""
    from .system import with_ssp

    changes = parameter_changes(items, params_file)
    if ssp is not None:
        changes, _ = with_ssp(ssp, changes)
    try:
        return SystemParams().replace(**changes)
    except (ValueError, ArithmeticError) as err:
        raise CoSimulationError(str(err)) from None


def plot(csv_path: Path, png_path: Path, title: str = "") -> Path:
    import matplotlib.pyplot as plt
    import numpy as np

    data = np.atleast_1d(np.genfromtxt(csv_path, delimiter=",", names=True))
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    a.plot(data["time"] * 1e3, data["gearx"], lw=0.6)
    a.set_xlabel("t (ms)")
    a.set_ylabel("x = delta_s1 / b")
    a.set_title("time history")
    tail = data[len(data) // 2 :]
    b.plot(tail["gearx"], tail["gearx_dot"], lw=0.4)
    b.set_xlabel("x")
    b.set_ylabel("dx/dtau")
    b.set_title("phase plane (second half)")
    if title:
        fig.suptitle(title)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path


def main(argv=None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", default=DEFAULT_SSP, help="system file")
    add_parameter_options(parser)
    parser.add_argument("--periods", type=int, default=100, help="mesh periods to simulate")
    parser.add_argument(
        "--steps-per-period",
        type=int,
        default=DEFAULT_STEPS_PER_PERIOD,
        help="macro steps per mesh period",
    )
    parser.add_argument(
        "--algorithm", choices=ALGORITHMS, default=DEFAULT_ALGORITHM, help="master algorithm"
    )
    parser.add_argument(
        "--record", default=",".join(DEFAULT_RECORD), help="comma-separated component.variable list"
    )
    parser.add_argument("--every", type=int, default=1, help="record every n macro steps")
    parser.add_argument(
        "--out", type=Path, default=Path("results/run"), help="folder for run.csv and run.png"
    )
    args = parser.parse_args(argv)
    try:
        if args.periods < 1:
            raise CoSimulationError(f"--periods must be >= 1 (got {args.periods})")
        if args.every < 1:
            raise CoSimulationError(f"--every must be >= 1 (got {args.every})")
        if args.steps_per_period < 1 or REFERENCE_STEPS % args.steps_per_period:
            raise CoSimulationError(
                f"--steps-per-period must divide {REFERENCE_STEPS} (got {args.steps_per_period})"
            )
        steps = args.periods * args.steps_per_period
        if args.every > steps:  # one row: nothing to plot
            raise CoSimulationError(
                f"--every {args.every} is more than the run's {steps} macro steps"
            )
        params = parse_params(args.set, args.params_file, args.ssp)
        variables = [v.strip() for v in args.record.split(",") if v.strip()]
        for needed in ("gear.x", "gear.x_dot"):
            if needed not in variables:
                variables.append(needed)
        csv_path, png_path = args.out / "run.csv", args.out / "run.png"
        period = params.gear.mesh_period
        require_ssp(args.ssp)
        sim = CoSimulation.from_ssp(args.ssp)
        try:
            try:  # the SSP's edited start values are the run's, as in any SSP tool
                edited = edited_start_values(sim.system, args.ssp)
                values = run_values(params, args.steps_per_period, edited)
            except (ValueError, ArithmeticError) as err:  # e.g. no operating point for these
                raise CoSimulationError(f"no operating point: {err}") from None
            for var in variables:
                sim.recorded_variable(var)
            try:  # last: a refused run leaves no folder behind
                args.out.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise CoSimulationError(f"--out {args.out}: {err.strerror}") from None
        except CoSimulationError:
            sim.close()
            raise
    except CoSimulationError as err:  # bad input, found before any work: a usage error
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        with sim, open(csv_path, "w", newline="") as fh:  # (sim closed if the file fails)
            writer = csv.writer(fh)
            writer.writerow(["time", *variables])
            rec = Recorder(
                variables,
                every=args.every,
                sink=lambda t, v: writer.writerow([repr(t), *map(repr, v)]),
                keep=False,
            )
            stage = (  # at a terminal: never silent, also while the FMUs compile on first use
                f"{steps} macro steps of the two FMUs (the first run on a machine compiles "
                "their code: some seconds each)"
            )
            try:
                with Status().stage(stage):
                    result = sim.run(
                        args.periods * period,
                        period / args.steps_per_period,
                        algorithm=args.algorithm,
                        values=values,
                        recorder=rec,
                    )
            finally:
                fh.flush()
        g = params.gear
        plot(
            csv_path,
            png_path,
            f"prhts run: Omega = {g.Omega:g}, zeta = {g.zeta:g}, {args.periods} mesh periods, "
            f"{args.algorithm} at H = T_m/{args.steps_per_period} ({args.ssp})",
        )
        print(
            f"wrote {csv_path} and {png_path}: {result.steps} macro steps in {result.wall_time:.1f} s"
        )
        for bond in result.bonds:
            print(
                f"bond {bond.name}: work {bond.work_a:.6g} J / {bond.work_b:.6g} J, "
                f"residual {bond.residual:.3g} J ({bond.relative_residual:.2e})"
            )
        return 0
    except CoSimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        if err.partial is not None:
            print(
                f"partial results up to the failure are in {args.out / 'run.csv'}",
                file=sys.stderr,
            )
        return 1


if __name__ == "__main__":
    sys.exit(main())
