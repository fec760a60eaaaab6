"""The two FMUs' subsystems as ODEs of their own: each driven by its inputs, held to
first order over a communication step (``u(t) = value + rate (t - t_set)``), and
augmented by the powers through its two ports, whose integrals are the port work (the
energy bookkeeping of the coupling).

Plain Python (``math`` only, no allocation): the FMUs carry this file.
"""

from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel

# which subsystem (the ``model`` argument here, in ``prhts.integrator`` and ``fmu_ode``)
GEAR_TRAIN = 0
TORQUE_CONVERTER = 1

N_PORTS = 2


@kernel
def held(u, i, t):
    """Value at time t of input i; ``u`` holds (value, rate, time set) of each input."""
    return u[3 * i] + u[3 * i + 1] * (t - u[3 * i + 2])


@kernel
def augmented_clocked(model, c, s, t, y, u, p, dy):
    """Subsystem derivatives at t followed by the two port powers (W) into ``dy``, given
    the gear train's mesh clock ``c, s`` at t (``gear_train.mesh_clock``; the converter
    ignores it).

    Gear train: inputs (tau_sun, tau_input), ports sun and input shaft.  Torque
    converter: inputs (omega_pump, omega_turbine), ports pump and turbine shaft.
    """
    n = len(y) - N_PORTS
    if model == GEAR_TRAIN:
        tau_sun = held(u, 0, t)
        tau_input = held(u, 1, t)
        gt.rhs_clocked(c, s, y, tau_sun, tau_input, p, dy)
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
