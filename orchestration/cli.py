"""``prhts``: one command for every job, each subcommand the module's own CLI.

    prhts build-fmus [--out build/fmu]         build PlanetaryGearTrain.fmu, TorqueConverter.fmu
    prhts ssp [--fmu-dir build/fmu] [--out build/PRHTS.ssp]
    prhts run --set Omega=1.2 --periods 200     one co-simulation: CSV and figure
    prhts sweep --param Omega --range 1.0 1.6   bifurcation sweep (= orchestration/sweep.py)
    prhts figures [--quick]                     the paper's figures
    prhts study                                 co-simulation convergence study
    prhts check --set Omega=1.5                 co-simulation against the monolithic reference
    prhts compare-labels REF.nc OTHER.nc        two sweeps' labels, point by point
    prhts sample-points                         the paper's eight sample points, both engines
    prhts boundary-curves                       Floquet boundaries of P1 and P2 over (Ω, ζ)
    prhts calibrate                             parameters against the paper's sequence (Floquet)
    prhts bifurcation-points                    Floquet bifurcation points vs a brute-force sweep
    prhts libcosim --out run.npz                the FMUs under libcosim
    prhts plot RESULT.nc [--figure F]           a sweep's diagram again, nothing recomputed
    prhts export RESULT.nc --csv F              a sweep's section points as CSV
    prhts params [NAME ...]                     the model parameters: value, unit, range, meaning

``prhts COMMAND --help`` shows each command's flags with their defaults.
"""

from __future__ import annotations

import importlib
import logging
import sys

from .errors import CoSimulationError

# command -> (module with main(argv), one-line summary)
COMMANDS = {
    "build-fmus": ("fmu.build", "build the two FMUs"),
    "ssp": ("orchestration.ssp_command", "write the SSP file of the coupled system"),
    "run": ("orchestration.run_command", "one co-simulation run: CSV and figure"),
    "sweep": ("orchestration.sweep", "bifurcation sweep of one parameter"),
    "figures": ("orchestration.figures.paper", "every figure of the paper's section 4"),
    "study": ("orchestration.studies.convergence", "co-simulation convergence study"),
    "check": ("orchestration.studies.check", "co-simulation vs monolithic reference at a point"),
    "sample-points": (
        "orchestration.studies.sample_points",
        "the paper's eight sample points labelled by both engines",
    ),
    "boundary-curves": (
        "orchestration.studies.boundary_curves",
        "Floquet stability boundaries of P1 and P2 over (Ω, ζ)",
    ),
    "compare-labels": (
        "orchestration.studies.labels",
        "motion labels of two sweeps compared point by point",
    ),
    "calibrate": (
        "orchestration.studies.calibrate",
        "search parameters against the paper's sequence",
    ),
    "bifurcation-points": (
        "orchestration.studies.bifurcation_points",
        "Floquet bifurcation points against a brute-force sweep",
    ),
    "libcosim": ("orchestration.interop.libcosim", "run the FMUs under libcosim"),
    "plot": ("orchestration.plot", "re-plot a sweep's bifurcation diagram from its NetCDF"),
    "export": ("orchestration.export", "a sweep's Poincare-section points as CSV"),
    "params": ("orchestration.params", "every model parameter: value, unit, range, meaning"),
}


def _log_warnings_of(*packages: str) -> None:
    """Our warnings to stderr, one line each; other libraries' logging left as it is (a root
    handler would print every INFO line Dask's loggers emit)."""
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    for name in packages:
        logger = logging.getLogger(name)
        if not logger.handlers:
            logger.addHandler(handler)
            logger.setLevel(logging.WARNING)


def _usage() -> str:
    from prhts import __version__

    width = max(map(len, COMMANDS))
    lines = [f"usage: prhts COMMAND [options]   (prhts {__version__})", "", "commands:"]
    lines += [f"  {name:<{width}}  {summary}" for name, (_, summary) in COMMANDS.items()]
    lines += ["", "prhts COMMAND --help shows the options of a command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    _log_warnings_of("orchestration", "prhts", "fmu")
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        from prhts import __version__

        print(f"prhts {__version__}")
        return 0
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(
            f"error: unknown command {command!r} (choose from {', '.join(COMMANDS)})",
            file=sys.stderr,
        )
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    sys.argv[0] = f"prhts {command}"
    try:
        return int(module.main(rest) or 0)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except (CoSimulationError, ValueError, OSError, RuntimeError) as err:
        # a command's own checks print their one line; this catches what they missed
        logging.getLogger("prhts").debug("command failed", exc_info=True)
        print(
            f"error: {str(err).splitlines()[0] if str(err) else type(err).__name__}",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
