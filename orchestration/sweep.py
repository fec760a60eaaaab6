"""The bifurcation sweep's entry point: ``python orchestration/sweep.py --help``,
``python -m orchestration.sweep`` or ``prhts sweep``.  The sweep itself lives in
``orchestration/sweeps/`` (config, point, store, runner, cli)."""

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from orchestration.sweeps import SweepConfig, run_sweep  # noqa: E402
from orchestration.sweeps.cli import build_parser, main  # noqa: E402

__all__ = ["SweepConfig", "build_parser", "main", "run_sweep"]

if __name__ == "__main__":
    sys.exit(main())
