"""Floquet stability boundaries of the P1 and P2 orbits over the (Ω, ζ) plane.

    python -m orchestration.studies.boundary_curves [--zetas 0.02 0.08 13] [--out FILE.json]

For each ζ of the grid, the P1 orbit is continued in Ω from Ω = 1.10 (the paper's P1
sample point; the model's primary-resonance pocket near Ω = 1.0-1.05 lies below it) and
the Ω where it first loses stability is located to ``tol`` with its kind (PD: period
doubling, NS: Neimark-Sacker, fold); past a period doubling the stable P2 orbit is
continued the same way (``calibrate.sequence_boundaries``, the calibration's function).
These are the curves the regime map draws over its brute-force labels.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from prhts import SystemParams
from prhts.cli_parser import Parser

from ..cliutil import check_output_file, positive_int
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes
from .calibrate import sequence_boundaries
from .pool import parallel_map

OMEGA_START, OMEGA_STOP, OMEGA_STEP = 1.10, 1.60, 0.01  # the calibration's fine step


def _at_zeta(args: tuple) -> dict:
    params, zeta, tol = args
    b = sequence_boundaries(
        params.replace(zeta=float(zeta)),
        "Omega",
        np.arange(OMEGA_START, OMEGA_STOP + 1e-9, OMEGA_STEP),
        OMEGA_START,
        tol,
    )
    return {"zeta": float(zeta), **b}


def boundary_curves(
    params: SystemParams | None = None, zetas=None, tol: float = 1e-3, workers: int = 2
) -> list[dict]:
    """One row per ζ: Ω and kind of the P1 loss of stability, and of the P2 loss."""
    params = params or SystemParams()
    zetas = np.linspace(0.02, 0.08, 13) if zetas is None else np.asarray(zetas, float)
    jobs = [(params, z, tol) for z in zetas]
    return parallel_map(_at_zeta, jobs, workers)


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="prhts boundary-curves", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--zetas",
        nargs=3,
        type=float,
        default=[0.02, 0.08, 13],
        metavar=("FIRST", "LAST", "N"),
        help="the zeta grid: first, last, number of values",
    )
    add_parameter_options(parser, "other parameters (not Omega or zeta, which are scanned)")
    parser.add_argument("--tol", type=float, default=1e-3, help="location tolerance in Ω")
    parser.add_argument("--workers", type=positive_int, default=2, help="parallel workers")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/boundary_curves.json"),
        help="JSON file of the curves",
    )
    args = parser.parse_args(argv)
    first, last, n = args.zetas
    if not (0 < first < last) or n < 2 or n != int(n):
        parser.error("--zetas: 0 < FIRST < LAST and an integer N >= 2")
    if not 0 < args.tol < 0.1:
        parser.error("--tol must be in (0, 0.1)")
    try:
        changes = parameter_changes(args.set, args.params_file)
        scanned = sorted({"Omega", "zeta"} & set(changes))
        if scanned:
            raise CoSimulationError(f"{', '.join(scanned)} cannot be set: the curves scan them")
        params = SystemParams().replace(**changes)
        check_output_file(args.out, "--out", (".json",))
    except (CoSimulationError, ValueError) as err:
        parser.error(str(err).splitlines()[0])
    rows = boundary_curves(
        params, zetas=np.linspace(first, last, int(n)), tol=args.tol, workers=args.workers
    )
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(rows, indent=1))
    except OSError as err:
        parser.error(f"--out {args.out}: {err.strerror or err}")
    for r in rows:
        p1 = f"{r['P1_loss']:.4f} ({r['P1_kind']})" if r["P1_loss"] else str(r["P1_kind"])
        p2 = f"{r['P2_loss']:.4f} ({r['P2_kind']})" if r["P2_loss"] else str(r["P2_kind"])
        print(f"zeta {r['zeta']:.4f}: P1 loses stability at Omega {p1}; P2 at {p2}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
