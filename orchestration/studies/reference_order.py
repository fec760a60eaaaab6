"""Order of convergence of the monolithic reference at an orbit that changes contact.

    python -m orchestration.studies.reference_order [--Omega 1.3] [--zeta 0.05] [--periods 20]

From a state on the attractor (``--transient`` periods at 512 steps per period), the section
points (x, dx/dtau) of ``--periods`` mesh periods at 64 .. 2048 steps per period against a run at
``--reference-steps``: the largest difference, and the observed order between successive
halvings of the step (4 for classical RK4; the reference cuts its steps at the contact changes,
``prhts/contact.py``).  Prints one line per step; exit 0.
"""

from __future__ import annotations

import numpy as np

from prhts import SystemParams, monolithic
from prhts.cli_parser import Parser

from ..cliutil import positive_int
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes

STEPS = (64, 128, 256, 512, 1024, 2048)


def section_errors(
    params: SystemParams, periods: int, transient: int, steps=STEPS, reference_steps: int = 8192
) -> list[tuple[int, float]]:
    """(steps per period, max |section point - reference|) for each of ``steps``."""
    packed = monolithic.prepare(params)[:2]
    warm = monolithic.simulate(
        params, periods=transient, steps_per_period=512, record_every=512 * transient
    )

    def section(n: int) -> np.ndarray:
        run = monolithic.simulate(
            params,
            periods=periods,
            steps_per_period=n,
            record_every=n,
            y0=warm.y_final,
            t0=warm.t_final,
            packed=packed,
        )
        return np.column_stack([run["x"][1:], run["x_dot"][1:]])

    ref = section(reference_steps)
    return [(n, float(np.max(np.abs(section(n) - ref)))) for n in steps]


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--Omega", type=float, default=1.3, help="mesh frequency ratio")
    parser.add_argument("--zeta", type=float, default=0.05, help="mesh damping ratio")
    add_parameter_options(parser, "other parameters")
    parser.add_argument("--periods", type=positive_int, default=20, help="periods compared")
    parser.add_argument("--transient", type=positive_int, default=1000, help="to the attractor")
    parser.add_argument(
        "--reference-steps",
        type=positive_int,
        default=8192,
        help="RK4 steps per mesh period of the reference run",
    )
    args = parser.parse_args(argv)
    try:
        changes = parameter_changes(args.set, args.params_file)
        params = SystemParams().replace(**changes, Omega=args.Omega, zeta=args.zeta)
    except (CoSimulationError, ValueError) as err:
        parser.error(str(err).splitlines()[0])
    rows = section_errors(params, args.periods, args.transient, STEPS, args.reference_steps)
    print(
        f"Omega {args.Omega:g}, zeta {args.zeta:g}: section points over {args.periods} periods "
        f"against {args.reference_steps} steps per period"
    )
    previous = None
    for n, err in rows:
        order = "" if previous is None or err == 0 else f"  order {np.log2(previous / err):.2f}"
        print(f"{n:6d} steps per period  max error {err:.3e}{order}")
        previous = err
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
