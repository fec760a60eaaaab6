"""Marks the equation functions that numba may compile.

The equations are plain Python (``math`` only) so that the FMUs can carry them.
``register_jitable`` leaves a function untouched when it is called from Python and
compiles it when a numba-jitted function calls it.  The FMU bundles replace this file
by the identity decorator (see ``fmu/bundle.py``), so an FMU never imports numba.
"""

try:  # pragma: no cover - depends on the environment
    from numba.extending import register_jitable as kernel
except ImportError:  # pragma: no cover

    def kernel(function):
        return function


__all__ = ["kernel"]
