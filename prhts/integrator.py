"""The one integrator of every model here: the monolithic system (``prhts.monolithic``)
and the FMUs' two subsystems (``prhts.fmu_ode``) take the same classical RK4 step, cut
at every event inside it, so that each piece is smooth and RK4 keeps its fourth order.

The events are where the right-hand side has a kink or a jump: a mesh entering or
leaving contact (the backlash dead zone, ``prhts.contact``), the stator's one-way
clutch engaging or releasing (``torque_converter.clutch_switch``) and the torus flow
coming to rest or starting from rest (``torque_converter.flow_switch``: the loss term's
sign jumps at Q = 0).  Their indicators are known at both ends of a step
(:func:`events`); the step is taken, and if an event lies inside it, taken again to the
earliest event and on from it, up to MAX_CUTS times.
A clutch that engages does so at rest, and a flow that stops is at rest: the stator's
speed, or the flow, is set to 0 at the cut (``torque_converter.motion`` then holds it).

``model`` says what is integrated and what ``a``, ``b`` are: SYSTEM (``a``, ``b``: the
gear and converter parameters), GEAR_TRAIN or TORQUE_CONVERTER (``a``: the held inputs,
``b``: the parameters).  ``work``: WORK_ROWS rows of len(y) scratch.

Plain Python (``math`` only, no allocation): the FMUs carry this file.
"""

from . import contact, roots, system
from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel
from .subsystems import GEAR_TRAIN, TORQUE_CONVERTER, augmented_clocked, held

SYSTEM = 2
MAX_CUTS = 8  # events located inside one step; more are integrated across
# k1..k4, the trial state; the saved state; the event indicators and their rates at both
# ends of a step (rows 6, 7: the step's start; 8, 9: its end)
WORK_ROWS = 10


@kernel
def clock(model, t, a, b):
    """The mesh clock (cos, sin of the mesh angle) at t, the only way time enters the
    gear train's equations (``gear_train.mesh_clock``); (0, 0) for the converter."""
    if model == SYSTEM:
        return gt.mesh_clock(t, a)
    if model == GEAR_TRAIN:
        return gt.mesh_clock(t, b)
    return 0.0, 0.0


@kernel
def derivatives_clocked(model, c, s, t, y, a, b, dy):
    """dy/dt of ``model`` at (t, y) into ``dy``, the mesh clock there ``c, s``
    (:func:`clock`)."""
    if model == SYSTEM:
        system.rhs_clocked(c, s, y, a, b, dy)
    else:
        augmented_clocked(model, c, s, t, y, a, b, dy)


@kernel
def rk4_step(model, t, y, h, a, b, work):
    """One classical RK4 step of size h from t, in place; ``work``: rows 0-4.  Returns
    the mesh clock at t + h (stages 2 and 3 share theirs: three clocks a step)."""
    m = len(y)
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    c1, s1 = clock(model, t, a, b)
    c2, s2 = clock(model, t + 0.5 * h, a, b)
    c4, s4 = clock(model, t + h, a, b)
    derivatives_clocked(model, c1, s1, t, y, a, b, k1)
    for j in range(m):
        tmp[j] = y[j] + 0.5 * h * k1[j]
    derivatives_clocked(model, c2, s2, t + 0.5 * h, tmp, a, b, k2)
    for j in range(m):
        tmp[j] = y[j] + 0.5 * h * k2[j]
    derivatives_clocked(model, c2, s2, t + 0.5 * h, tmp, a, b, k3)
    for j in range(m):
        tmp[j] = y[j] + h * k3[j]
    derivatives_clocked(model, c4, s4, t + h, tmp, a, b, k4)
    for j in range(m):
        y[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return c4, s4


@kernel
def converter_offset(model, a):
    """Where the converter's state starts in y (SYSTEM: after the gear train's)."""
    if model == SYSTEM:
        return system.n_gear_states(a)
    return 0


@kernel
def converter_row(model, a):
    """The converter's first entry in the event rows: after the meshes' (SYSTEM); its two
    entries are the clutch's and the flow's."""
    if model == SYSTEM:
        return 2 * int(a[gt.N_PLANETS])
    return 0


@kernel
def n_events(model, a, b):
    """How many event indicators ``model`` has."""
    if model == GEAR_TRAIN:
        return 2 * int(b[gt.N_PLANETS])
    return converter_row(model, a) + 2


@kernel
def events(model, c, s, t, y, a, b, d, v):
    """The event indicators at (t, y), the mesh clock there ``c, s`` (:func:`clock`), into
    ``d`` with their rates into ``v``: every mesh's deflection (``contact.mesh_gaps``),
    then the stator's speed and the torus flow (``torque_converter.indicators_at``)."""
    if model == GEAR_TRAIN:
        contact.mesh_gaps(c, s, y, b, d, v)
        return
    if model == TORQUE_CONVERTER:
        n_st, a_free, q, rate = tc.indicators_at(y, 0, held(a, 0, t), held(a, 1, t), b)
    else:
        contact.mesh_gaps(c, s, y, a, d, v)
        w_c, w_r, w_s, w_p, w_e = gt.speeds(y, a)
        n_st, a_free, q, rate = tc.indicators_at(y, converter_offset(model, a), w_s, w_c, b)
    k = converter_row(model, a)
    d[k] = n_st
    v[k] = a_free
    d[k + 1] = q
    v[k + 1] = rate


@kernel
def first_event(model, d0, v0, d1, v1, h, step, a, b):
    """(s, reset): the earliest fraction s in (MIN_FRACTION, 1] of what is left, h, of a
    located step of length ``step`` at which an event occurs, from the indicators at its
    start and end (:func:`events`), roots.NO_CROSSING if none, 0 if the flow is at rest
    at the start already; and the state entry that event sets to 0 (the stator's speed
    when the clutch engages, the flow when it comes to rest), -1 if none."""
    first = roots.NO_CROSSING
    if model == GEAR_TRAIN:
        return contact.first_crossing(d0, v0, d1, v1, h, b), -1
    if model == SYSTEM:
        first = contact.first_crossing(d0, v0, d1, v1, h, a)
    reset = -1
    k = converter_row(model, a)
    o = converter_offset(model, a)
    s = tc.clutch_switch(d0[k], v0[k], d1[k], v1[k], h)
    if s < first:
        first = s
        reset = o + tc.N_ST if d0[k] > 0.0 else -1
    s, at_rest = tc.flow_switch(d0[k + 1], v0[k + 1], d1[k + 1], v1[k + 1], h, step)
    if s < first:
        first = s
        reset = o + tc.Q if at_rest else -1
    return first, reset


@kernel
def located_step(model, t, y, h, a, b, work):
    """One step from t to t + h, in place, cut at every event inside it; rows 6 and 7 of
    ``work`` hold the event indicators at (t, y) on entry (:func:`start_events`) and at
    the step's end on return."""
    m = len(y)
    saved = work[5]
    d0 = work[6]
    v0 = work[7]
    d1 = work[8]
    v1 = work[9]
    start = t
    left = h
    for cut in range(MAX_CUTS + 1):
        for j in range(m):
            saved[j] = y[j]
        c, s = rk4_step(model, start, y, left, a, b, work)
        events(model, c, s, start + left, y, a, b, d1, v1)
        if cut == MAX_CUTS:
            break
        f, reset = first_event(model, d0, v0, d1, v1, left, h, a, b)
        if f >= 1.0 - roots.MIN_FRACTION:
            break
        # integrate to the event, then on from it
        for j in range(m):
            y[j] = saved[j]
        piece = f * left
        if piece > 0.0:
            c, s = rk4_step(model, start, y, piece, a, b, work)
        else:
            c, s = clock(model, start, a, b)
        if reset >= 0:
            y[reset] = 0.0
        events(model, c, s, start + piece, y, a, b, d0, v0)
        start += piece
        left = h - (start - t)
    for i in range(n_events(model, a, b)):
        d0[i] = d1[i]
        v0[i] = v1[i]


@kernel
def start_events(model, t, y, a, b, work):
    """The event indicators at (t, y) into the rows located_step expects them in."""
    c, s = clock(model, t, a, b)
    events(model, c, s, t, y, a, b, work[6], work[7])


@kernel
def steps(model, t, y, h, n_steps, a, b, work):
    """Advance ``y`` in place by n_steps located steps of size h from t."""
    start_events(model, t, y, a, b, work)
    for i in range(n_steps):
        located_step(model, t + i * h, y, h, a, b, work)
