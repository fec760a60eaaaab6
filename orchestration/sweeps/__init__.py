"""Bifurcation sweeps: definition (config), one point (point), storage (store), runner."""

from .config import SweepConfig, parse_set
from .point import PointResult, PointSpec, compute_point
from .runner import run_sweep

__all__ = ["PointResult", "PointSpec", "SweepConfig", "compute_point", "parse_set", "run_sweep"]
