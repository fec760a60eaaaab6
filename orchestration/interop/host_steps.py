"""The FMUs at a stranger's host's communication steps: each FMU standalone in FMPy's
``simulate_fmu`` to 0.05 s at output intervals from 1e-5 s to one step of 0.05 s, against a
run at 1 us.

    python -m orchestration.interop.host_steps [FMU ...]   (default: build/fmu/*.fmu)

Prints, per FMU and interval, the largest end-value difference of any output relative to
that output's largest |value| on the way (the FMUs bound their internal RK4 step by the
dynamics, ``max_internal_step``, so any host step gives the fine answer).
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


def fine_run(path: Path, stop: float = STOP) -> tuple[np.ndarray, dict[str, float]]:
    """The run at a 1 us communication step, and the largest |value| of each output."""
    from fmpy import simulate_fmu

    names = outputs(path)
    run = simulate_fmu(str(path), stop_time=stop, output_interval=FINE, output=names)
    return run, {n: max(float(np.max(np.abs(run[n]))), 1e-300) for n in names}


def end_errors(path: Path, interval: float, fine, stop: float = STOP) -> dict[str, float]:
    """Each output's |end value - the fine run's| / its largest |value|, at ``interval``."""
    from fmpy import simulate_fmu

    ref, scale = fine
    run = simulate_fmu(str(path), stop_time=stop, output_interval=interval, output=list(scale))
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
    paths = parser.parse_args(argv).fmus or sorted(Path("build/fmu").glob("*.fmu"))
    if not paths:
        parser.error("no FMU given and none in build/fmu (prhts build-fmus)")
    for path in paths:
        if not path.is_file():
            parser.error(f"no FMU at {path}")
    for path in paths:
        fine = fine_run(path)
        cells = [f"{h:g} s: {max(end_errors(path, h, fine).values()):.1e}" for h in INTERVALS]
        print(f"{path.name}: " + " | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
