"""``prhts ssp``: the SSP's ``--out`` and the FMUs it packs checked first, each fault in one
line (exit 2), then the writer of orchestration/cosim/system.py.

(A module of its own, not a change to cosim/system.py: the co-simulation's sources are part
of every sweep's identity, and a check of command-line input is no reason to make earlier
sweeps another's.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cliutil import check_output_file
from .cosim import system
from .defaults import DEFAULT_FMU_DIR, DEFAULT_NATIVE_FMU_DIR, DEFAULT_NATIVE_SSP, DEFAULT_SSP
from .errors import CoSimulationError


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        return system.main(argv)
    # the options this check needs (system.main parses them all, and refuses the rest)
    peek = argparse.ArgumentParser(add_help=False)
    peek.add_argument("--fmu-dir")
    peek.add_argument("--out")
    peek.add_argument("--native", action="store_true")
    args, _ = peek.parse_known_args(argv)
    out = Path(args.out or (DEFAULT_NATIVE_SSP if args.native else DEFAULT_SSP))
    fmu_dir = Path(args.fmu_dir or (DEFAULT_NATIVE_FMU_DIR if args.native else DEFAULT_FMU_DIR))
    try:
        check_output_file(out, "--out", (".ssp",))
        for name in (system.NATIVE_FMU_FILES if args.native else system.FMU_FILES).values():
            check_fmu(fmu_dir / name)
    except CoSimulationError as err:
        print(f"error: prhts ssp: {err}", file=sys.stderr)
        return 2
    return system.main(argv)


def check_fmu(path: Path) -> None:
    """Refuse an FMU whose model description cannot be read (truncated, not a zip file);
    a missing one is the writer's to report."""
    if not path.is_file():
        return
    from fmpy import read_model_description

    try:
        read_model_description(str(path))
    except Exception as err:  # noqa: BLE001 - any damage: one line
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise CoSimulationError(
            f"{path} is not a readable FMU ({reason}); rebuild it: prhts build-fmus "
            f"--out {path.parent}"
        ) from None
