"""Co-simulation of the two PRHTS FMUs: FMU host, master algorithms, recorder, SSP, system."""

from .fmu_unit import FmuUnit
from .master import ALGORITHMS, CoSimulation, RunResult
from .recorder import Recorder
from .ssp import SystemDescription, read_ssp, write_ssp
from .system import component_values, run_values, ssp_parameters, with_ssp, write_prhts_ssp

__all__ = [
    "ALGORITHMS",
    "CoSimulation",
    "FmuUnit",
    "Recorder",
    "RunResult",
    "SystemDescription",
    "component_values",
    "read_ssp",
    "run_values",
    "ssp_parameters",
    "with_ssp",
    "write_prhts_ssp",
    "write_ssp",
]
