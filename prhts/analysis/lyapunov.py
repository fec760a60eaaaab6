"""Largest Lyapunov exponent of the monolithic model (Benettin et al. 1980).

A reference trajectory and a neighbour d0 away are integrated side by side with the
reference RK4; once per mesh period the separation is measured in a scaled norm, its
logarithmic growth accumulated, and the neighbour pulled back to distance d0 along the
separation.  The exponent is returned per unit dimensionless time tau = omega_n t.
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import gear_train as gt
from ..monolithic import prepare, rk4_step
from ..parameters import SystemParams


@numba.njit(cache=True)
def _advance(y, t0, dt, n, pg, pc, work):
    for i in range(n):
        rk4_step(y, t0 + i * dt, dt, pg, pc, work)


@numba.njit(cache=True)
def _benettin(y, z, weight, dt, spp, periods, pg, pc, d0, logs):
    m = y.size
    work = np.empty((5, m))
    for k in range(periods):
        t0 = k * spp * dt
        _advance(y, t0, dt, spp, pg, pc, work)
        _advance(z, t0, dt, spp, pg, pc, work)
        d = 0.0
        for j in range(m):
            e = (z[j] - y[j]) * weight[j]
            d += e * e
        d = np.sqrt(d)
        logs[k] = np.log(d / d0)
        for j in range(m):
            z[j] = y[j] + (z[j] - y[j]) * (d0 / d)


def state_scales(params: SystemParams, y0: np.ndarray) -> np.ndarray:
    """Scale of each state for the separation norm: mesh-scale for the gear positions
    and velocities, the operating-point magnitude (at least a floor) for the rest."""
    g = params.gear
    n = 3 + g.n_planets
    scale = np.maximum(np.abs(y0), 1e-3)
    scale[:n] = g.backlash
    scale[n : 2 * n] = g.backlash * g.omega_n
    return scale


@dataclass
class LyapunovResult:
    exponent: float  # per unit tau
    exponent_first_half: float  # the same over the first half: a convergence check
    periods: int
    y_final: np.ndarray


def largest_lyapunov(
    params: SystemParams | None = None,
    *,
    y0: np.ndarray | None = None,
    periods: int = 3000,
    steps_per_period: int = 128,
    d0: float = 1e-8,
) -> LyapunovResult:
    """Largest Lyapunov exponent per unit tau, starting from ``y0`` (default: operating
    point; pass a state already on the attractor to skip the transient)."""
    params = params or SystemParams()
    pg, pc, y_start = prepare(params)
    y = np.array(y_start if y0 is None else y0, float)
    weight = 1.0 / state_scales(params, y_start)
    z = y.copy()
    z[gt.S] += d0 / weight[gt.S]  # perturb the sun position: the mesh mode
    logs = np.empty(periods)
    dt = params.gear.mesh_period / steps_per_period
    _benettin(y, z, weight, dt, steps_per_period, periods, pg, pc, d0, logs)
    tau_per_period = params.gear.omega_n * params.gear.mesh_period
    half = periods // 2
    return LyapunovResult(
        float(logs.sum() / (periods * tau_per_period)),
        float(logs[:half].sum() / (half * tau_per_period)),
        periods,
        y,
    )
