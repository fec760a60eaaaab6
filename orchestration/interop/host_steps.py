"""The FMUs at a stranger's host's communication steps: each FMU standalone in FMPy's
``simulate_fmu`` to 0.05 s at output intervals from 1e-5 s to one step of 0.05 s, against a
run at 1 us.

    python -m orchestration.interop.host_steps [FMU ...]   (default: build/fmu/*.fmu)
    python -m orchestration.interop.host_steps build/fmu/TorqueConverter.fmu \
        --scale omega_turbine=3                 # off the operating point

Prints, per FMU and interval, the largest end-value difference of any output relative to
that output's largest |value| on the way (the FMUs bound their internal RK4 step by the
dynamics, ``max_internal_step``, so any host step gives the fine answer).  ``--scale
NAME=FACTOR`` holds input NAME at FACTOR times its start value (the start state stays the
operating point's), so the FMU runs away from its operating point.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

STOP = 0.05  # s: about 420 mesh periods
INTERVALS = (1e-5, 1e-4, 1e-3, 1e-2, STOP)
FINE = 1e-6


def outputs(path: Path) -> list[str]:
    from fmpy import read_model_description

    variables = read_model_description(str(path)).modelVariables
    return [v.name for v in variables if v.causality == "output"]


def held_inputs(path: Path, scale: dict[str, float]) -> dict[str, float]:
    """Start values of the inputs named in ``scale``, each times its factor."""
    from fmpy import read_model_description

    inputs = {
        v.name: float(v.start)
        for v in read_model_description(str(path)).modelVariables
        if v.causality == "input"
    }
    unknown = sorted(set(scale) - set(inputs))
    if unknown:
        raise ValueError(
            f"{path.name} has no input {', '.join(unknown)} (inputs: {sorted(inputs)})"
        )
    return {n: inputs[n] * f for n, f in scale.items()}


def fine_run(
    path: Path, stop: float = STOP, start: dict[str, float] | None = None
) -> tuple[np.ndarray, dict[str, float]]:
    """The run at a 1 us communication step, and the largest |value| of each output."""
    from fmpy import simulate_fmu

    names = outputs(path)
    run = simulate_fmu(
        str(path), stop_time=stop, output_interval=FINE, output=names, start_values=start or {}
    )
    return run, {n: max(float(np.max(np.abs(run[n]))), 1e-300) for n in names}


def end_errors(
    path: Path, interval: float, fine, stop: float = STOP, start: dict[str, float] | None = None
) -> dict[str, float]:
    """Each output's |end value - the fine run's| / its largest |value|, at ``interval``."""
    from fmpy import simulate_fmu

    ref, scale = fine
    run = simulate_fmu(
        str(path),
        stop_time=stop,
        output_interval=interval,
        output=list(scale),
        start_values=start or {},
    )
    if not np.isclose(run["time"][-1], stop):
        raise RuntimeError(f"{path.name} stopped at {run['time'][-1]} s, not {stop} s")
    return {n: abs(float(run[n][-1] - ref[n][-1])) / s for n, s in scale.items()}


def main(argv: list[str] | None = None) -> int:
    from prhts.cli_parser import Parser

    parser = Parser(
        description="each FMU in FMPy's simulate_fmu at host communication steps from 1e-5 s "
        "to 0.05 s, against a run at 1 us"
    )
    parser.add_argument(
        "fmus", nargs="*", type=Path, help="FMUs to step (default: build/fmu/*.fmu)"
    )
    parser.add_argument(
        "--scale",
        action="append",
        default=[],
        metavar="NAME=FACTOR",
        help="hold input NAME at FACTOR times its start value (repeatable; default: none)",
    )
    args = parser.parse_args(argv)
    scale = {}
    for item in args.scale:
        name, _, factor = item.partition("=")
        try:
            scale[name] = float(factor)
        except ValueError:
            parser.error(f"--scale {item!r}: not NAME=FACTOR with a number")
    paths = args.fmus or sorted(Path("build/fmu").glob("*.fmu"))
    if not paths:
        parser.error("no FMU given and none in build/fmu (prhts build-fmus)")
    for path in paths:
        if not path.is_file():
            parser.error(f"no FMU at {path}")
    starts = {}
    for path in paths:
        try:
            starts[path] = held_inputs(path, scale)
        except ValueError as err:
            parser.error(str(err))
    for path in paths:
        start = starts[path]
        fine = fine_run(path, start=start)
        cells = [
            f"{h:g} s: {max(end_errors(path, h, fine, start=start).values()):.1e}"
            for h in INTERVALS
        ]
        print(f"{path.name}: " + " | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
