"""What each FMU does over a communication step: its subsystem (``prhts.subsystems``:
driven by its inputs held to first order, augmented by its port powers) advanced by the
one integrator (``prhts.integrator``), the internal step bounded by the dynamics, and
the FMU's outputs.

Plain Python (``math`` only, no allocation): the FMUs run it as is on lists, or
compiled by numba on arrays when the host process can import numba
(``fmu/runtime/compiled.py``); both paths run this same source, so they agree to round-off.
"""

import math

from . import gear_train as gt
from . import integrator
from . import torque_converter as tc
from ._kernel import kernel
from .numerics import REFERENCE_STEPS
from .subsystems import GEAR_TRAIN, N_PORTS, TORQUE_CONVERTER, held

WORK_ROWS = integrator.WORK_ROWS  # the scratch rows of every call here

# The internal RK4 step is bounded by the dynamics, never by the host's communication
# step (max_step): at most the monolithic reference's step, a 128th of the mesh period
# (gear train), and a 32nd of the period 2 pi / rate of the fastest rate bound.  A
# communication step takes as many internal steps as it needs, up to MAX_INTERNAL_STEPS.
STEPS_PER_MESH_PERIOD = REFERENCE_STEPS
STEPS_PER_FASTEST_PERIOD = 32
# The converter's own transients (its flow stopping and starting, the clutch switching)
# are resolved to about 1e-5 only at four times that: 32 steps there leave errors of a few
# percent at coarse host steps (measured in tests/test_torque_converter.py).  Its steps in
# a coupled run are set by the gear train's mesh, far shorter, so this costs them nothing.
STEPS_PER_CONVERTER_PERIOD = 128
MAX_INTERNAL_STEPS = 1 << 21  # about 1 s of a compiled step; a longer one is refused
TOO_MANY_STEPS = 2  # advance's code for a step that would need more
# The converter's bound depends on its state and inputs (the hydraulic rates grow with the
# speeds; a held stator or a flow at rest removes a degree of freedom), so a communication
# step whose internal step would exceed this fraction of the bound at initialisation
# evaluates it anew at its start (from the operating point to turbine x3 or pump x0.5 it
# moved by -12 % to +15 %).  Evaluating it costs about two communication steps of eight
# internal steps; the steps of a coupled run lie far below (the gear train's mesh sets them).
REBOUND_FRACTION = 0.125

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
def max_step(model, t, y, u, p, work):
    """The largest internal RK4 step (s) of the FMU's subsystem at state ``y``, inputs
    ``u`` and time t (see STEPS_PER_MESH_PERIOD); ``work``: WORK_ROWS rows of scratch.
    Called when the FMU initialises, and by :func:`advance` (see REBOUND_FRACTION)."""
    if model == GEAR_TRAIN:
        mesh = 2.0 * math.pi / (p[gt.OMEGA_M] * STEPS_PER_MESH_PERIOD)
        return min(mesh, 2.0 * math.pi / (STEPS_PER_FASTEST_PERIOD * gt.fastest_rate(p)))
    rate = tc.fastest_rate(y, held(u, 0, t), held(u, 1, t), p, work)
    return 2.0 * math.pi / (STEPS_PER_CONVERTER_PERIOD * rate)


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
    """Advance ``y`` in place over a communication step from t: internal_steps located
    RK4 steps (``integrator.steps``), h_max the step bound at initialisation.

    Returns 0, or TOO_MANY_STEPS (y untouched) if that is more than MAX_INTERNAL_STEPS.
    """
    n = internal_steps(step, substeps, h_max)
    if model == TORQUE_CONVERTER and n <= MAX_INTERNAL_STEPS:
        if step / n > REBOUND_FRACTION * h_max:  # the bound may limit these steps
            n = internal_steps(step, substeps, max_step(model, t, y, u, p, work))
    if not n <= MAX_INTERNAL_STEPS:
        return TOO_MANY_STEPS
    count = int(n)
    integrator.steps(model, t, y, step / count, count, u, p, work)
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
