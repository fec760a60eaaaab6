"""The monolithic PRHTS: gear train and torque converter joined by their shafts.

Exactly the equations of the two FMUs, composed: the converter sees the sun speed at
the pump shaft and the carrier speed at the turbine shaft; the gear train sees the
shaft reactions.  ``y`` is the gear-train state followed by the converter state; the
converter functions get the offset of their block (no array views in the hot loop), so
``y`` may be any indexable sequence.
"""

from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel

# recorded outputs of the monolithic model (see outputs())
OUTPUT_NAMES = (
    "x",
    "x_dot",
    "omega_carrier",
    "omega_ring",
    "omega_sun",
    "omega_engine",
    "omega_pump_impeller",
    "omega_turbine_impeller",
    "Q",
    "tau_sun",
    "tau_input",
    "F_sun_1",
    "F_ring_1",
)
N_OUTPUTS = len(OUTPUT_NAMES)


@kernel
def n_gear_states(pg):
    return 2 * (3 + int(pg[gt.N_PLANETS])) + 2


@kernel
def interface_torques(y, pg, pc):
    """(tau_sun, tau_input): shaft reactions on the sun and the carrier, N m."""
    n = n_gear_states(pg)
    w_c, w_r, w_s, w_p, w_e = gt.speeds(y, pg)
    t_p, t_t = tc.shaft_torques_at(y, n, w_s, w_c, pc)
    return -t_p, -t_t


@kernel
def rhs(t, y, pg, pc, dy):
    """Time derivative of the monolithic state."""
    c, s = gt.mesh_clock(t, pg)
    rhs_clocked(c, s, y, pg, pc, dy)


@kernel
def rhs_clocked(c, s, y, pg, pc, dy):
    """:func:`rhs` given the mesh clock ``c, s`` = ``gear_train.mesh_clock(t, pg)``."""
    n = n_gear_states(pg)
    w_c, w_r, w_s, w_p, w_e = gt.speeds(y, pg)
    t_p, t_t = tc.shaft_torques_at(y, n, w_s, w_c, pc)
    gt.rhs_clocked(c, s, y, -t_p, -t_t, pg, dy)
    tc.rhs_at(y, n, w_s, w_c, pc, dy, n)


@kernel
def outputs(t, y, pg, pc, out):
    """Fill ``out`` with the values named in OUTPUT_NAMES."""
    n = n_gear_states(pg)
    x, x_dot = gt.dimensionless_displacement(t, y, pg)
    w_c, w_r, w_s, w_p, w_e = gt.speeds(y, pg)
    tau_sun, tau_input = interface_torques(y, pg, pc)
    f_s, f_r = gt.mesh_forces(t, y, pg, 0)
    out[0] = x
    out[1] = x_dot
    out[2] = w_c
    out[3] = w_r
    out[4] = w_s
    out[5] = w_e
    out[6] = y[n + tc.N_P]
    out[7] = y[n + tc.N_T]
    out[8] = y[n + tc.Q]
    out[9] = tau_sun
    out[10] = tau_input
    out[11] = f_s
    out[12] = f_r


@kernel
def energy(t, y, pg, pc):
    """Total stored energy of the system, J."""
    n = n_gear_states(pg)
    return gt.stored_energy(t, y, pg) + tc.stored_energy_at(y, n, pc)


@kernel
def power_balance(t, y, pg, pc):
    """(P_engine, P_load, P_dissipated, P_excitation), W: dE/dt = P_e - P_l - P_d + P_x."""
    n = n_gear_states(pg)
    w_c, w_r, w_s, w_p, w_e = gt.speeds(y, pg)
    tau_sun, tau_input = interface_torques(y, pg, pc)
    p_e, p_l, p_d, p_x, p_sun, p_in = gt.power_flows(t, y, tau_sun, tau_input, pg)
    p_d += tc.dissipation_at(y, n, w_s, w_c, pc)
    return p_e, p_l, p_d, p_x
