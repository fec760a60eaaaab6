"""prhts: nonlinear dynamics of a power reflux hydraulic transmission system."""

from . import _jit_cache  # noqa: F401 - first: numba caches follow all of prhts' sources
from .operating_point import OperatingPoint, initial_state, solve_operating_point
from .parameters import GearTrainParams, SystemParams, TorqueConverterParams

__all__ = [
    "GearTrainParams",
    "OperatingPoint",
    "SystemParams",
    "TorqueConverterParams",
    "initial_state",
    "solve_operating_point",
]
__version__ = "0.1.0"
