"""Marks the equation functions that numba may compile.

The equations are plain Python (``math`` only) so that the FMUs can carry them.
``register_jitable`` leaves a function untouched when it is called from Python and
compiles it when a numba-jitted function calls it.  The FMU bundles replace this file
by the identity decorator (see ``fmu/bundle.py``), so an FMU never imports numba.

Compiled, every equation function is inlined into its caller (``forceinline``: LLVM's
``alwaysinline``, applied after numba's own compilation, so it costs little compile
time).  Without it LLVM keeps the larger ones (``gear_train.rhs``, ``planet_excitation``,
``torque_converter.accelerations``, ...) as calls in numba's calling convention, with
every array passed as seven scalars and every tuple returned through memory: about a
sixth of the monolithic RK4's time.
"""

try:  # pragma: no cover - depends on the environment
    from numba.extending import register_jitable
except ImportError:  # pragma: no cover

    def kernel(function):
        return function

else:  # pragma: no cover

    def kernel(function):
        return register_jitable(forceinline=True)(function)


__all__ = ["kernel"]
