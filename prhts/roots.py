"""The earliest root of a cubic Hermite interpolant inside a step: where an event
indicator (a mesh's deflection against the backlash, ``prhts.contact``; the stator's
speed, ``torque_converter.clutch_switch``) crosses zero between the step's two ends.

Plain Python (``math`` only, no allocation): the FMUs carry this file.
"""

import math

from ._kernel import kernel

NO_CROSSING = 2.0  # first_root's answer for an interpolant without a sign change
# a crossing closer than this fraction of the remaining step to its start is the one the
# step was just cut at (the interpolant puts it there up to round-off): not a new one
MIN_FRACTION = 1e-7
ROOT_ITERATIONS = 60  # bisection of a bracketed cubic root: 2^-60 of the step


@kernel
def _cubic(a0, a1, a2, a3, s):
    return a0 + s * (a1 + s * (a2 + s * a3))


@kernel
def _root(a0, a1, a2, a3, lo, hi):
    """The root of the cubic in [lo, hi], where it changes sign (bisection: the cubic
    is not monotone in general, and a bracket never fails)."""
    g_lo = _cubic(a0, a1, a2, a3, lo)
    for _ in range(ROOT_ITERATIONS):
        mid = 0.5 * (lo + hi)
        g_mid = _cubic(a0, a1, a2, a3, mid)
        if (g_mid < 0.0) == (g_lo < 0.0):
            lo, g_lo = mid, g_mid
        else:
            hi = mid
        if hi - lo <= 1e-15:
            break
    return hi


@kernel
def first_root(g0, m0, g1, m1, s_min):
    """Earliest s in (s_min, 1] where the cubic Hermite interpolant of g (values g0, g1
    and derivatives m0, m1 per unit s at s = 0, 1) changes sign; NO_CROSSING if none."""
    a0 = g0
    a1 = m0
    a2 = 3.0 * (g1 - g0) - 2.0 * m0 - m1
    a3 = 2.0 * (g0 - g1) + m0 + m1
    # split [s_min, 1] at the cubic's turning points into monotone pieces, earliest first
    e1 = 2.0
    e2 = 2.0
    if a3 != 0.0:
        q = a2 * a2 - 3.0 * a3 * a1  # discriminant of 3 a3 s^2 + 2 a2 s + a1
        if q >= 0.0:
            r = math.sqrt(q)
            u = (-a2 - r) / (3.0 * a3)
            w = (-a2 + r) / (3.0 * a3)
            e1 = min(u, w)
            e2 = max(u, w)
    elif a2 != 0.0:
        e1 = -a1 / (2.0 * a2)
    lo = s_min
    g_lo = _cubic(a0, a1, a2, a3, lo)
    for edge in (e1, e2, 1.0):
        if edge <= lo:
            continue
        hi = min(edge, 1.0)
        g_hi = _cubic(a0, a1, a2, a3, hi)
        if (g_lo < 0.0) != (g_hi < 0.0) or g_hi == 0.0:
            return _root(a0, a1, a2, a3, lo, hi)
        lo, g_lo = hi, g_hi
        if lo >= 1.0:
            break
    return NO_CROSSING
