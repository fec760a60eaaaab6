"""Build PlanetaryGearTrain.fmu and TorqueConverter.fmu into build/fmu/, or with --native
their Python-free twins PlanetaryGearTrainNative.fmu and TorqueConverterNative.fmu into
build/fmu-native/ (fmu/native).

Usage: python -m fmu.build [--native] [--out DIR]
"""

import argparse
import sys
from pathlib import Path

from prhts.cli_parser import Parser

from . import export_library, pythonfmu_pair
from .native import build as native


def main(argv: list[str] | None = None) -> int:
    # the command line of `prhts build-fmus`: the project's one parser (one-line errors, exit
    # 2, every default once)
    parser = Parser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument(
        "--out",
        "--dest",
        dest="out",
        type=Path,
        default=argparse.SUPPRESS,  # (the help says both defaults)
        help="output folder (default: build/fmu, with --native build/fmu-native)",
    )
    parser.add_argument(
        "--native",
        action="store_true",
        help="build the native FMUs (C generated from the prhts equations, no Python at run "
        "time) instead of the PythonFMU pair",
    )
    args = parser.parse_args(argv)
    if args.native:
        build_all, errors = native.build_all, (native.NativeBuildError,)
        default, failed, target = "build/fmu-native", "the native FMUs", "the native FMUs"
    else:
        build_all, errors = pythonfmu_pair.build_pair, ()
        default, failed, target = "build/fmu", "the FMUs' export library", "the FMUs"
    out = getattr(args, "out", None) or Path(default)
    try:  # an output folder that cannot be made is bad input, refused before any work
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        parser.error(f"--out {out}: cannot make {err.filename}: {err.strerror}")
    try:
        for path in build_all(out):
            print(path)
    except (export_library.ExportLibraryError, *errors) as err:
        print(f"error: cannot build {failed}: {err}", file=sys.stderr)
        return 1
    except OSError as err:
        print(f"error: cannot build {target} into {out}: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
