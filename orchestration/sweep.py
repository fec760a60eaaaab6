"""Bifurcation sweep of one PRHTS parameter (Omega, zeta, or any parameter by name).

    python -m orchestration.sweep --param Omega --range 1.0 1.6 --points 61
    python orchestration/sweep.py --param zeta --range 0.02 0.08 --points 61 --set Omega=1.3

Each point runs to the attractor (``--transient`` mesh periods), samples ``--record``
Poincaré points of x and classifies the motion.  Points run in parallel on a Dask
cluster: a local one with a worker per core by default, or ``--scheduler ADDRESS``.
Results go to a NetCDF file (``--out``) with everything needed to reproduce them; a
re-run with the same arguments skips the finished points.  ``--figure`` draws the
bifurcation diagram.
"""

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from orchestration.sweeps import SweepConfig, run_sweep  # noqa: E402
from orchestration.sweeps.cli import build_parser, main  # noqa: E402

__all__ = ["SweepConfig", "build_parser", "main", "run_sweep"]

if __name__ == "__main__":
    sys.exit(main())
