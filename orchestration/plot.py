"""``prhts plot RESULT.nc [--figure F]``: the bifurcation diagram of a finished sweep, its
motion labels shaded, drawn again from its NetCDF file without computing anything."""

from __future__ import annotations

import sys
from pathlib import Path

from prhts.cli_parser import Parser

from .cliutil import FIGURE_SUFFIXES, check_output_file
from .errors import CoSimulationError
from .sweeps.results import open_sweep


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description="Re-plot a sweep's bifurcation diagram from its NetCDF file.")
    parser.add_argument("result", type=Path, help="NetCDF file a sweep wrote (its --out)")
    parser.add_argument(
        "--figure",
        type=Path,
        help=f"figure to write ({', '.join(FIGURE_SUFFIXES)}; default: RESULT with .png)",
    )
    parser.add_argument("--branch", help="only this branch (up, down, fresh; default: each)")
    args = parser.parse_args(argv)
    figure = args.figure or args.result.with_suffix(".png")
    try:
        check_output_file(figure, "--figure", FIGURE_SUFFIXES)
        ds = open_sweep(args.result)
    except (CoSimulationError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    branches = list(dict.fromkeys(str(b) for b in ds["branch"].values))
    if args.branch is not None and args.branch not in branches:
        print(
            f"error: --branch {args.branch}: {args.result} has {', '.join(branches)}",
            file=sys.stderr,
        )
        return 2
    from .figures.bifurcation import bifurcation_diagram

    print(f"wrote {bifurcation_diagram(args.result, figure, args.branch)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
