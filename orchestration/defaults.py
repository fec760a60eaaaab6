"""The orchestrator's defaults, in one place (chosen in docs/cosimulation.md)."""

from prhts.numerics import REFERENCE_STEPS  # noqa: F401 - RK4 steps per mesh period (shared)

DEFAULT_STEPS_PER_PERIOD = 16  # macro steps per mesh period
DEFAULT_ALGORITHM = "extrapolation"
DEFAULT_SSP = "build/PRHTS.ssp"
DEFAULT_FMU_DIR = "build/fmu"
DEFAULT_NATIVE_SSP = "build/PRHTS-native.ssp"  # the Python-free pair (fmu/native)
DEFAULT_NATIVE_FMU_DIR = "build/fmu-native"
DEFAULT_CALIBRATION_DIR = "results/calibration"  # calibrate, bifurcation-points (ours: docs/)
