"""Bifurcation sweep of one PRHTS parameter (Omega, zeta, or any parameter by name).

    python -m orchestration.sweep --param Omega --range 1.0 1.6 --points 61
    python orchestration/sweep.py --param zeta --range 0.02 0.08 --points 61 --set Omega=1.3

Each point runs to the attractor (at least ``--transient`` mesh periods, extended window
by window until the section settles, up to ``--max-transient``), samples ``--record``
Poincaré points of x and classifies the motion.  Points run in parallel on a Dask
cluster: a local one with a worker per core by default, or ``--scheduler ADDRESS``.
Results go to a NetCDF file (``--out``) with everything needed to reproduce them; a
re-run with the same arguments skips the finished points.  ``--figure`` draws the
bifurcation diagram.

The sweep's command line (``prhts sweep``, ``python -m orchestration.sweep``, or run as a
script): above both the sweep itself (orchestration/sweeps/: config, point, store, runner)
and the figures, whose diagram it draws.
"""

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# (absolute, for the script; ruff's E402 is off for this file)
from orchestration.cliutil import FIGURE_SUFFIXES, check_output_file, positive_int
from orchestration.cosim.master import ALGORITHMS
from orchestration.defaults import DEFAULT_ALGORITHM, DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD
from orchestration.errors import CoSimulationError
from orchestration.output_lock import output_lock
from orchestration.parameter_options import add_parameter_options, parameter_changes
from orchestration.sweeps.config import CONTINUATION, SweepConfig
from orchestration.sweeps.point import ENGINES
from orchestration.sweeps.runner import check_scheduler_address, run_sweep, summary
from orchestration.sweeps.store import (
    ResultStore,
    check_parts_folder,
    is_any_sweep_file,
    is_damaged_result,
)
from prhts.cli_parser import Parser

__all__ = ["SweepConfig", "build_parser", "main", "run_sweep"]


def build_parser() -> argparse.ArgumentParser:
    p = Parser(description=__doc__.splitlines()[0])
    # the defaults are the main job's (./build.sh), so that a default sweep resumes and
    # compares with it
    p.add_argument("--param", default="Omega", help="parameter to sweep")
    p.add_argument(
        "--range",
        nargs=2,
        type=float,
        metavar=("START", "STOP"),
        default=(1.0, 1.6),
        help="first and last value",
    )
    p.add_argument("--points", type=int, default=41, help="values, evenly spaced")
    p.add_argument("--engine", choices=ENGINES, default="cosim", help="what computes each point")
    add_parameter_options(p, "other parameters")
    p.add_argument(
        "--transient", type=int, default=1500, help="mesh periods discarded per point, at least"
    )
    p.add_argument(
        "--max-transient",
        type=int,
        metavar="PERIODS",
        help="the transient extends window by window until the section settles, up to this "
        "(default 5 x --transient)",
    )
    p.add_argument("--record", type=int, default=200, help="Poincare points recorded per point")
    p.add_argument(
        "--continuation",
        choices=CONTINUATION,
        default="none",
        help="start each point from the previous one's final state, sweeping up, down or both",
    )
    p.add_argument(
        "--lle",
        type=int,
        default=1000,
        metavar="PERIODS",
        help="largest Lyapunov exponent over PERIODS mesh periods (0: not computed)",
    )
    # (None: not given, refused with another --engine; the defaults are set in main)
    p.add_argument(
        "--section-phase",
        type=float,
        default=0.0,
        metavar="FRACTION",
        help="the Poincare section at t = (k + FRACTION) T_m, FRACTION in [0, 1) a multiple "
        "of 1/--steps-per-period (cosim) or 1/128 (monolithic)",
    )
    p.add_argument(
        "--steps-per-period",
        type=int,
        help=f"macro steps per mesh period (cosim only; default {DEFAULT_STEPS_PER_PERIOD})",
    )
    p.add_argument(
        "--algorithm",
        choices=ALGORITHMS,
        help=f"master algorithm (cosim only; default {DEFAULT_ALGORITHM})",
    )
    p.add_argument("--ssp", help=f"system of the two FMUs (cosim only; default {DEFAULT_SSP})")
    p.add_argument(
        "--workers",
        type=positive_int,
        help="local Dask workers (default: one per core; not with --scheduler)",
    )
    p.add_argument(
        "--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument(
        "--out", type=Path, help="NetCDF results file (default results/<param>_sweep_<engine>.nc)"
    )
    p.add_argument(
        "--replace",
        action="store_true",
        help="delete the results of a different sweep (changed model or settings) at --out "
        "and compute anew, instead of refusing; a file no sweep wrote is never touched",
    )
    p.add_argument("--figure", type=Path, help="bifurcation diagram to write (PNG or PDF)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


COSIM_ONLY = {  # option -> (attribute, default): meaningful with --engine cosim only
    "--steps-per-period": ("steps_per_period", DEFAULT_STEPS_PER_PERIOD),
    "--algorithm": ("algorithm", DEFAULT_ALGORITHM),
    "--ssp": ("ssp", DEFAULT_SSP),
}


def main(argv=None) -> int:
    """Exit 2 for bad input (found before any work starts), 1 for failed work."""
    args = build_parser().parse_args(argv)
    out = args.out or Path("results") / f"{args.param}_sweep_{args.engine}.nc"
    try:
        _check_options(args)
        check_output_file(out, "--out", (".nc",))
        check_parts_folder(out)
        if args.figure:
            check_output_file(args.figure, "--figure", FIGURE_SUFFIXES)
        with output_lock(out):  # held until the file is written: a second run is refused
            return _run(args, out)
    except CoSimulationError as err:  # (bad input, or --out in use by another run)
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # (Interrupted says what is kept)
        print(f"error: {err or 'interrupted'}", file=sys.stderr)
        return 130


def _check_options(args) -> None:
    """Refuse options that would be ignored; fill in the cosim-only options' defaults."""
    given = [flag for flag, (name, _) in COSIM_ONLY.items() if getattr(args, name) is not None]
    if args.engine != "cosim" and given:
        raise CoSimulationError(
            f"{', '.join(given)}: co-simulation only, not with --engine {args.engine}"
        )
    for name, default in COSIM_ONLY.values():
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.workers is not None and args.scheduler:
        raise CoSimulationError(
            "--workers: the local cluster's size, not with --scheduler (the existing "
            "cluster has its own workers)"
        )


def _run(args, out: Path) -> int:
    try:
        config = _prepare(args, out)
    except CoSimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        path = run_sweep(
            config,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.no_progress,
            replace=args.replace,
        )
        print(f"wrote {path}")
        if args.figure:
            from orchestration.figures.bifurcation import bifurcation_diagram

            print(f"wrote {bifurcation_diagram(path, args.figure)}")
        failed, total, first = summary(path)
        if failed:
            print(f"error: {failed} of {total} points failed; first: {first}", file=sys.stderr)
            return 1
        return 0
    except CoSimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except OSError as err:  # a results file or folder that cannot be written
        print(f"error: {err.filename or ''}: {err.strerror or err}", file=sys.stderr)
        return 1


def _prepare(args, out: Path) -> SweepConfig:
    """The checked sweep (CoSimulationError: bad input)."""
    base = parameter_changes(args.set, args.params_file)
    config = SweepConfig(
        parameter=args.param,
        start=args.range[0],
        stop=args.range[1],
        points=args.points,
        engine=args.engine,
        base=base,
        transient=args.transient,
        record=args.record,
        continuation=args.continuation,
        lle_periods=args.lle,
        steps_per_period=args.steps_per_period,
        algorithm=args.algorithm,
        ssp=args.ssp,
        max_transient=args.max_transient,
        section_phase=args.section_phase,
    )
    config.validate()
    if args.scheduler:
        check_scheduler_address(args.scheduler)
    if args.replace and out.exists() and not is_any_sweep_file(out) and not is_damaged_result(out):
        raise CoSimulationError(  # (the store says the same, later: refused now)
            f"{out} exists and is not a sweep's NetCDF file: it is never overwritten, even "
            "with --replace; choose another --out or move it away"
        )
    if not args.replace:  # another sweep's or a foreign file: refused now
        try:
            ResultStore(out, config.manifest())
        except OSError as err:  # its parts folder cannot be made
            raise CoSimulationError(
                f"--out {out}: cannot make {err.filename}: {err.strerror}"
            ) from None
    return config


if __name__ == "__main__":
    sys.exit(main())
