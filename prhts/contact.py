"""Where a mesh enters or leaves contact inside an integration step.

The backlash dead zone has a kink at |delta| = b, so the right-hand side is not smooth
there and a fixed RK4 step across it is not fourth order: its error depends on where in
the step the kink falls, and the reference's section points converge erratically (about
first order on average at 128..2048 steps per period).  The integrators therefore locate
each contact change inside a step and integrate to it and on from it
(``integrator.located_step``), which restores RK4's order.

A step is taken; every mesh's deflection is known at both ends with its rate (the
deflection rate is a state combination, so it is exact at the step's ends).  The cubic
Hermite interpolant of those four numbers follows the deflection to O(h^4) inside the
step; its earliest crossing of +b or -b is where the step is cut.  The cubic in
Bernstein form lies inside the hull of its control points, so a step whose four control
points all lie on one side of both thresholds cannot contain a crossing: that is the
test every step pays, and it needs no root finding.

Plain Python (``math`` only, no allocation): the FMUs carry this file.
"""

from . import gear_train as gt
from . import roots
from ._kernel import kernel

NO_CROSSING = roots.NO_CROSSING  # first_crossing's answer for a step without a contact change
MIN_FRACTION = roots.MIN_FRACTION


@kernel
def mesh_gaps(c, s, y, p, d, v):
    """Deflection (m) and deflection rate (m/s) of every mesh at mesh clock ``c, s``
    (``gear_train.mesh_clock``): sun mesh of planet n at 2n, its ring mesh at 2n + 1."""
    for n in range(int(p[gt.N_PLANETS])):
        cs, ss, cr, sr = gt.mesh_angles(c, s, p, n)
        e_s, e_r, de_s, de_r = gt.transmission_errors(cs, ss, cr, sr, p, n)
        d_s, d_r, v_s, v_r = gt.deflections(y, p, n, e_s, e_r, de_s, de_r)
        d[2 * n] = d_s
        d[2 * n + 1] = d_r
        v[2 * n] = v_s
        v[2 * n + 1] = v_r


@kernel
def first_crossing(d0, v0, d1, v1, h, p):
    """Earliest fraction s in (MIN_FRACTION, 1] of a step of length h at which a mesh
    enters or leaves contact, from the deflections ``d`` and rates ``v`` of every mesh
    at the step's start (0) and end (1) (:func:`mesh_gaps`); NO_CROSSING if none."""
    b = p[gt.BACKLASH]
    first = NO_CROSSING
    third = h / 3.0
    for i in range(2 * int(p[gt.N_PLANETS])):
        # the hull of the deflection's Bernstein control points: most steps end here
        q1 = d0[i] + third * v0[i]
        q2 = d1[i] - third * v1[i]
        lo = min(min(d0[i], d1[i]), min(q1, q2))
        hi = max(max(d0[i], d1[i]), max(q1, q2))
        if lo > b or hi < -b or (lo > -b and hi < b):
            continue
        m0 = h * v0[i]
        m1 = h * v1[i]
        if lo <= b <= hi:
            s = roots.first_root(d0[i] - b, m0, d1[i] - b, m1, MIN_FRACTION)
            if s < first:
                first = s
        if lo <= -b <= hi:
            s = roots.first_root(d0[i] + b, m0, d1[i] + b, m1, MIN_FRACTION)
            if s < first:
                first = s
    return first
