"""The ODE that each FMU integrates over a communication step, and its RK4.

An FMU integrates its subsystem driven by its inputs, held to first order over the
step (``u(t) = value + rate (t - t_set)``), augmented by the powers through its two
ports, whose integrals are the port work (energy bookkeeping of the coupling).

Plain Python (``math`` only, no allocation): the FMUs run it as is on lists, or
compiled by numba on arrays when the host process can import numba (``compiled.py``
of the FMU bundle); both paths run this same source, so they agree to round-off.
"""

from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel

# which subsystem an FMU carries (the ``model`` argument below)
GEAR_TRAIN = 0
TORQUE_CONVERTER = 1

N_PORTS = 2
WORK_ROWS = 5  # k1..k4 and the trial state of RK4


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
def rk4(model, t, y, h, n_steps, u, p, work):
    """Advance ``y`` in place by n_steps classical RK4 steps of size h from t.

    ``work``: WORK_ROWS rows of len(y) scratch (lists, or a 2-D array).
    """
    m = len(y)
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    for i in range(n_steps):
        ti = t + i * h
        augmented(model, ti, y, u, p, k1)
        for j in range(m):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        augmented(model, ti + 0.5 * h, tmp, u, p, k2)
        for j in range(m):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        augmented(model, ti + 0.5 * h, tmp, u, p, k3)
        for j in range(m):
            tmp[j] = y[j] + h * k3[j]
        augmented(model, ti + h, tmp, u, p, k4)
        for j in range(m):
            y[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
