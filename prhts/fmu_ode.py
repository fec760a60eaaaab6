"""The ODE that each FMU integrates over a communication step, and its RK4.

An FMU integrates its subsystem driven by its inputs, held to first order over the
step (``u(t) = value + rate (t - t_set)``), augmented by the powers through its two
ports, whose integrals are the port work (energy bookkeeping of the coupling).

Plain Python (``math`` only, no allocation): the FMUs run it as is on lists, or
compiled by numba on arrays when the host process can import numba
(``fmu/runtime/compiled.py``); both paths run this same source, so they agree to round-off.
"""

import math

from . import contact
from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel
from .numerics import REFERENCE_STEPS

# which subsystem an FMU carries (the ``model`` argument below)
GEAR_TRAIN = 0
TORQUE_CONVERTER = 1

N_PORTS = 2
WORK_ROWS = 10  # k1..k4, the trial state; the saved state; the mesh gaps at both ends

# The internal RK4 step is bounded by the dynamics, never by the host's communication
# step (max_step): at most the monolithic reference's step, a 128th of the mesh period
# (gear train), and a 32nd of the period 2 pi / rate of the fastest rate bound.  A
# communication step takes as many internal steps as it needs, up to MAX_INTERNAL_STEPS.
STEPS_PER_MESH_PERIOD = REFERENCE_STEPS
STEPS_PER_FASTEST_PERIOD = 32
MAX_INTERNAL_STEPS = 1 << 21  # about 1 s of a compiled step; a longer one is refused
TOO_MANY_STEPS = 2  # advance's code for a step that would need more
MAX_STEP_WORK = tc.RATE_WORK  # max_step's scratch

# the Real outputs of each FMU, in the order ``outputs`` writes them
OUTPUTS = {
    GEAR_TRAIN: (
        "omega_carrier",
        "omega_ring",
        "omega_sun",
        "omega_planet",
        "omega_engine",
        "x",
        "x_dot",
        "F_sun_1",
        "F_ring_1",
        "F_sun_total",
        "F_ring_total",
        "load_sharing",
        "torque_engine",
        "torque_load",
        "energy",
        "work_sun",
        "work_input",
    ),
    TORQUE_CONVERTER: (
        "tau_pump",
        "tau_turbine",
        "omega_pump_impeller",
        "omega_turbine_impeller",
        "omega_stator",
        "Q",
        "speed_ratio",
        "torque_ratio",
        "torque_stator",
        "work_pump",
        "work_turbine",
        "energy",
    ),
}


@kernel
def held(u, i, t):
    """Value at time t of input i; ``u`` holds (value, rate, time set) of each input."""
    return u[3 * i] + u[3 * i + 1] * (t - u[3 * i + 2])


@kernel
def augmented(model, t, y, u, p, dy):
    """Subsystem derivatives followed by the two port powers (W) into ``dy``.

    Gear train: inputs (tau_sun, tau_input), ports sun and input shaft.  Torque
    converter: inputs (omega_pump, omega_turbine), ports pump and turbine shaft.
    """
    n = len(y) - N_PORTS
    if model == GEAR_TRAIN:
        tau_sun = held(u, 0, t)
        tau_input = held(u, 1, t)
        gt.rhs(t, y, tau_sun, tau_input, p, dy)
        w_c, w_r, w_s, w_p, w_e = gt.speeds(y, p)
        dy[n] = tau_sun * w_s
        dy[n + 1] = tau_input * w_c
    else:
        w_pump = held(u, 0, t)
        w_turbine = held(u, 1, t)
        tc.rhs(y, w_pump, w_turbine, p, dy)
        t_p, t_t = tc.shaft_torques(y, w_pump, w_turbine, p)
        dy[n] = t_p * w_pump
        dy[n + 1] = t_t * w_turbine


@kernel
def rk4_step(model, t, y, h, u, p, work):
    """One classical RK4 step of size h from t, in place; ``work``: rows 0-4."""
    m = len(y)
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    augmented(model, t, y, u, p, k1)
    for j in range(m):
        tmp[j] = y[j] + 0.5 * h * k1[j]
    augmented(model, t + 0.5 * h, tmp, u, p, k2)
    for j in range(m):
        tmp[j] = y[j] + 0.5 * h * k2[j]
    augmented(model, t + 0.5 * h, tmp, u, p, k3)
    for j in range(m):
        tmp[j] = y[j] + h * k3[j]
    augmented(model, t + h, tmp, u, p, k4)
    for j in range(m):
        y[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@kernel
def located_step(t, y, h, u, p, work):
    """One gear-train step from t to t + h, in place, cut at every contact change inside
    it (``prhts.contact``, as the monolithic reference's ``rk4_located``); rows 6 and 7 of
    ``work`` hold the mesh gaps at (t, y) on entry and at the step's end on return."""
    m = len(y)
    saved = work[5]
    d0 = work[6]
    v0 = work[7]
    d1 = work[8]
    v1 = work[9]
    start = t
    left = h
    for cut in range(contact.MAX_CUTS + 1):
        for j in range(m):
            saved[j] = y[j]
        rk4_step(GEAR_TRAIN, start, y, left, u, p, work)
        c, s = gt.mesh_clock(start + left, p)
        contact.mesh_gaps(c, s, y, p, d1, v1)
        if cut == contact.MAX_CUTS:
            break
        f = contact.first_crossing(d0, v0, d1, v1, left, p)
        if f >= 1.0 - contact.MIN_FRACTION:
            break
        for j in range(m):
            y[j] = saved[j]
        piece = f * left
        rk4_step(GEAR_TRAIN, start, y, piece, u, p, work)
        c, s = gt.mesh_clock(start + piece, p)
        contact.mesh_gaps(c, s, y, p, d0, v0)
        start += piece
        left = h - (start - t)
    for i in range(2 * int(p[gt.N_PLANETS])):
        d0[i] = d1[i]
        v0[i] = v1[i]


@kernel
def rk4(model, t, y, h, n_steps, u, p, work):
    """Advance ``y`` in place by n_steps RK4 steps of size h from t; the gear train's
    cut at every contact change inside them (:func:`located_step`).

    ``work``: WORK_ROWS rows of len(y) scratch (lists, or a 2-D array).
    """
    if model == GEAR_TRAIN:
        c, s = gt.mesh_clock(t, p)
        contact.mesh_gaps(c, s, y, p, work[6], work[7])
        for i in range(n_steps):
            located_step(t + i * h, y, h, u, p, work)
    else:
        for i in range(n_steps):
            rk4_step(model, t + i * h, y, h, u, p, work)


@kernel
def max_step(model, t, y, u, p, work):
    """The largest internal RK4 step (s) of the FMU's subsystem at state ``y``, inputs
    ``u`` and time t (see STEPS_PER_MESH_PERIOD); ``work``: MAX_STEP_WORK entries of
    scratch.  Called once, when the FMU initialises."""
    if model == GEAR_TRAIN:
        mesh = 2.0 * math.pi / (p[gt.OMEGA_M] * STEPS_PER_MESH_PERIOD)
        rate = gt.fastest_rate(p)
    else:
        mesh = math.inf
        rate = tc.fastest_rate(y, held(u, 0, t), held(u, 1, t), p, work)
    return min(mesh, 2.0 * math.pi / (STEPS_PER_FASTEST_PERIOD * rate))


@kernel
def internal_steps(step, substeps, h_max):
    """RK4 steps for a communication step: at least ``substeps``, and enough that none
    is longer than h_max.  A float (the count may exceed any integer type)."""
    # (1 - 1e-9): a step that is a whole number of h_max, up to round-off, gets that number
    r = step / h_max * (1.0 - 1e-9)
    if not r <= MAX_INTERNAL_STEPS:
        return r  # (not rounded: too many anyway, and it may exceed every integer type)
    return float(max(substeps, math.ceil(r)))


@kernel
def advance(model, t, y, step, substeps, h_max, u, p, work):
    """Advance ``y`` in place over a communication step from t: internal_steps RK4 steps.

    Returns 0, or TOO_MANY_STEPS (y untouched) if that is more than MAX_INTERNAL_STEPS.
    """
    n = internal_steps(step, substeps, h_max)
    if not n <= MAX_INTERNAL_STEPS:
        return TOO_MANY_STEPS
    count = int(n)
    rk4(model, t, y, step / count, count, u, p, work)
    return 0


@kernel
def outputs(model, t, y, u, p, out, scratch):
    """Every Real output of the FMU at time t, in the order of ``OUTPUTS[model]``, into
    ``out``; ``scratch``: at least len(y) entries of work space."""
    n = len(y) - N_PORTS
    if model == GEAR_TRAIN:
        w_c, w_r, w_s, w_p, w_e = gt.speeds(y, p)
        out[0] = w_c
        out[1] = w_r
        out[2] = w_s
        out[3] = w_p
        out[4] = w_e
        x, x_dot = gt.dimensionless_displacement(t, y, p)
        out[5] = x
        out[6] = x_dot
        n_pl = int(p[gt.N_PLANETS])
        f_s_total = 0.0
        f_r_total = 0.0
        largest = 0.0
        for k in range(n_pl):
            f_s, f_r = gt.mesh_forces(t, y, p, k)
            if k == 0:
                out[7] = f_s
                out[8] = f_r
            f_s_total += f_s
            f_r_total += f_r
            largest = max(largest, abs(f_s))
        out[9] = f_s_total
        out[10] = f_r_total
        mean = f_s_total / n_pl
        out[11] = largest / abs(mean) if mean != 0.0 else 0.0  # 1 = equal load sharing
        t_gov, t_damper, t_load = gt.boundary_torques(y, p)
        out[12] = t_gov
        out[13] = t_load
        out[14] = gt.stored_energy(t, y, p)
        out[15] = y[n]  # port work
        out[16] = y[n + 1]
    else:
        w_pump = held(u, 0, t)
        w_turbine = held(u, 1, t)
        t_p, t_t = tc.shaft_torques(y, w_pump, w_turbine, p)
        out[0] = -t_p  # the shafts' reactions on the gear train
        out[1] = -t_t
        out[2] = y[tc.N_P]
        out[3] = y[tc.N_T]
        out[4] = y[tc.N_ST]
        out[5] = y[tc.Q]
        out[6] = y[tc.N_T] / y[tc.N_P] if y[tc.N_P] != 0.0 else math.nan
        h_p, h_t, h_st, h_q = tc.hydraulic_terms(y[tc.N_P], y[tc.N_T], y[tc.N_ST], y[tc.Q], p)
        out[7] = -h_t / h_p if h_p != 0.0 else 0.0
        out[8] = tc.rhs(y, w_pump, w_turbine, p, scratch)  # returns the stator torque
        out[9] = y[n]  # port work
        out[10] = y[n + 1]
        out[11] = tc.stored_energy(y, p)
