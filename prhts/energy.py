"""Energy audit of the monolithic model: stored energy and power flows at every step.

Integrating dE/dt = P_engine - P_load - P_dissipated + P_excitation over a run and
comparing with the change of stored energy checks the equations' energy consistency
(and the integrator): the residual must vanish as the step shrinks.
"""

from dataclasses import dataclass

import numba
import numpy as np

from . import integrator, system
from .monolithic import prepare
from .numerics import REFERENCE_STEPS
from .parameters import SystemParams


@numba.njit(cache=True)
def _audit(y, dt, n_steps, pg, pc, energy, powers):
    work = np.empty((integrator.WORK_ROWS, y.size))
    for i in range(n_steps + 1):
        t = i * dt
        energy[i] = system.energy(t, y, pg, pc)
        p_e, p_l, p_d, p_x = system.power_balance(t, y, pg, pc)
        powers[i, 0] = p_e
        powers[i, 1] = p_l
        powers[i, 2] = p_d
        powers[i, 3] = p_x
        if i == n_steps:
            break
        # plain RK4 steps: the audit's trapezoid sums the powers on the same grid
        integrator.rk4_step(integrator.SYSTEM, t, y, dt, pg, pc, work)


@dataclass
class EnergyAudit:
    t: np.ndarray
    energy: np.ndarray  # J
    engine: np.ndarray  # W, each
    load: np.ndarray
    dissipated: np.ndarray
    excitation: np.ndarray

    @property
    def net_power(self) -> np.ndarray:
        return self.engine - self.load - self.dissipated + self.excitation

    def residual(self) -> float:
        """Stored-energy change minus the integrated net power (trapezoid rule), J."""
        work = np.trapezoid(self.net_power, self.t)
        return float(self.energy[-1] - self.energy[0] - work)

    def throughput(self) -> float:
        """Energy that passed through the system boundary and dissipation, J."""
        flows = np.abs(self.engine) + np.abs(self.load) + self.dissipated + np.abs(self.excitation)
        return float(np.trapezoid(flows, self.t))


def energy_audit(
    params: SystemParams | None = None,
    *,
    periods: float = 50,
    steps_per_period: int = REFERENCE_STEPS,
) -> EnergyAudit:
    """Run RK4 from the operating point and record energy and powers at every step."""
    params = params or SystemParams()
    pg, pc, y = prepare(params)
    dt = params.gear.mesh_period / steps_per_period
    n = int(round(periods * steps_per_period))
    energy = np.empty(n + 1)
    powers = np.empty((n + 1, 4))
    _audit(y, dt, n, pg, pc, energy, powers)
    return EnergyAudit(dt * np.arange(n + 1), energy, *powers.T)
