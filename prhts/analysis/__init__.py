"""Nonlinear analysis of the PRHTS response: Poincaré periodicity, Lyapunov exponent,
0-1 test, spectrum, and the motion label built from them."""

from .classify import Classification, classify
from .periodicity import detect_period
from .spectrum import amplitude_spectrum
from .zero_one import zero_one_test

__all__ = ["Classification", "amplitude_spectrum", "classify", "detect_period", "zero_one_test"]
