"""``prhts export RESULT.nc --csv F``: a sweep's Poincaré-section points as CSV, one row per
point of the section, each with the parameters it was computed at and its motion label."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from prhts.cli_parser import Parser

from .cliutil import check_output_file
from .errors import CoSimulationError
from .sweeps.results import open_sweep
from .sweeps.store import fixed_parameters


def section_rows(ds) -> tuple[list[str], list[list]]:
    """(header, rows) of a loaded sweep: the swept parameter, then the other parameters that
    differ from the defaults (``prhts params``), the section index, x, dx/dtau, and the
    point's label, period and whether its section settled.  Points without section points
    (failed, pending) give no rows."""
    param = str(ds.attrs["parameter"])
    fixed = fixed_parameters(ds.attrs)
    header = ["point", "branch", param, *fixed, "section", "x", "x_dot", "label", "period"]
    header.append("settled")
    settled = ds["settled"].values if "settled" in ds.variables else np.ones(ds.sizes["point"])
    rows = []
    for i in range(ds.sizes["point"]):
        x, x_dot = ds["x"].values[i], ds["x_dot"].values[i]
        point = [int(ds["point"].values[i]), str(ds["branch"].values[i])]
        point += [repr(float(ds["value"].values[i])), *fixed.values()]
        tail = [str(ds["label"].values[i]), int(ds["period"].values[i]), int(settled[i])]
        for k in np.flatnonzero(np.isfinite(x)):
            rows.append([*point, int(k), repr(float(x[k])), repr(float(x_dot[k])), *tail])
    return header, rows


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description="Write a sweep's Poincaré-section points as CSV.")
    parser.add_argument("result", type=Path, help="NetCDF file a sweep wrote (its --out)")
    parser.add_argument("--csv", type=Path, required=True, help="CSV file to write")
    args = parser.parse_args(argv)
    try:
        check_output_file(args.csv, "--csv", (".csv",))
        ds = open_sweep(args.result)
    except (CoSimulationError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    header, rows = section_rows(ds)
    args.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    points = len({row[0] for row in rows})
    print(f"wrote {args.csv}: {len(rows)} section points of {points} of {ds.sizes['point']} points")
    return 0


if __name__ == "__main__":
    sys.exit(main())
