"""Largest Lyapunov exponent (Benettin et al. 1980) of any engine (``prhts.engine``).

A reference trajectory and a neighbour d0 away are advanced side by side, one mesh
period at a time; after each period the separation is measured in a scaled norm of the coordinates
the dynamics sees (``separation_map``), its
logarithmic growth accumulated, and the neighbour put back at distance d0 along the
separation.  The first separation is a random direction over the *full* state (planet
asymmetry included: identical in-phase planets stay bitwise symmetric, and a
perturbation of the sun alone would never leave that subspace).  Both trajectories get
their state set at the start of every period, so that an engine for which setting a
state restarts something (the co-simulation master's exchange history) treats them
alike.  The exponent is returned per unit dimensionless time tau = omega_n t.

The separation is first *aligned*: for ``align`` periods it is renormalised but its
growth not counted.  A random first direction lies mostly along fast-decaying
directions; until those have died out, the logarithms measure their decay, not the
slowest one.  On a periodic orbit of this model the largest multipliers are close
together (0.99994, 0.9984, 0.9972 per period at Omega 1.1): the direction needs about
two thousand periods to turn into the slowest one, and an exponent counted from the
start reads -7e-4 per tau where the Floquet multiplier says -1.1e-5.  In chaos the
direction aligns in a few periods and the alignment changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import gear_train as gt
from .. import torque_converter as tc
from ..engine import Engine, MonolithicEngine
from ..monolithic import prepare
from ..numerics import REFERENCE_STEPS
from ..parameters import SystemParams
from .modes import state_scales


def separation_map(params: SystemParams) -> np.ndarray:
    """Linear map from a state difference to the scaled coordinates the dynamics sees.

    The gear positions enter the equations only through the mesh deflections, so two
    position directions (rigid rotations that leave every deflection unchanged) are
    neutral: a separation along them never decays, and in absolute positions it would
    read as growth.  The map takes the 2N deflections (over the backlash b) in place of
    the 3 + N positions, the gear velocities over b omega_n, and every other state over
    its operating-point magnitude (at least a floor).
    """
    g = params.gear
    pg, _, y0 = prepare(params)
    n_pl = g.n_planets
    m = 3 + n_pl
    ca = pg[gt.COS_A]
    rest = y0.size - m
    t = np.zeros((2 * n_pl + rest, y0.size))
    for n in range(n_pl):
        t[2 * n, [gt.S, gt.C, gt.P1 + n]] = (1.0, -ca, 1.0)
        t[2 * n + 1, [gt.R, gt.C, gt.P1 + n]] = (1.0, -ca, -1.0)
    t[: 2 * n_pl] /= g.backlash
    t[2 * n_pl :, m:] = np.diag(1.0 / state_scales(params, y0)[m:])
    return t


@dataclass
class LyapunovResult:
    exponent: float  # per unit tau, over ``periods`` after the alignment
    exponent_first_half: float  # the same over the first half: a convergence check
    periods: int
    y_final: np.ndarray
    align: int = 0  # periods of alignment before the counted ones


def largest_lyapunov(
    system: Engine | SystemParams | None = None,
    *,
    y0: np.ndarray | None = None,
    periods: int = 3000,
    d0: float = 1e-8,
    seed: int = 0,
    steps_per_period: int = REFERENCE_STEPS,
    align: int | None = None,
) -> LyapunovResult:
    """Largest Lyapunov exponent per unit tau, counted over ``periods`` after ``align``
    periods of alignment (default: as many as are counted).

    ``system``: an engine (its current state is the start, unless ``y0`` is given), or a
    parameter set for the monolithic reference (start ``y0``, default the operating
    point; pass a state already on the attractor to skip the transient).  ``seed`` picks
    the random first direction.  The engine is left at the end of the reference
    trajectory.
    """
    if periods < 2:
        raise ValueError(f"periods must be >= 2 (got {periods})")
    if not d0 > 0:
        raise ValueError(f"d0 must be > 0 (got {d0})")
    align = periods if align is None else int(align)
    if align < 0:
        raise ValueError(f"align must be >= 0 (got {align})")
    engine = (
        system
        if isinstance(system, Engine)
        else MonolithicEngine(system or SystemParams(), steps_per_period)
    )
    if y0 is not None:
        engine.set_state(y0)
    y = engine.get_state()
    params = engine.params
    t_map = separation_map(params)
    # a random direction over the full state, of scaled length d0
    direction = np.random.default_rng(seed).standard_normal(y.size)
    # While the one-way clutch holds the stator (speed 0), its speed is not a degree of
    # freedom: the model holds any value it is given there, so a perturbed stator speed
    # would be a spurious neutral direction.  Perturb it only while the stator is free.
    stator = y.size - tc.N_STATES + tc.N_ST
    if y[stator] <= 0.0:
        direction[stator] = 0.0
    direction *= d0 / np.linalg.norm(t_map @ direction)
    z = y + direction
    neighbour = engine.clone()
    logs = np.empty(align + periods)
    try:
        for k in range(align + periods):
            engine.set_state(y)
            neighbour.set_state(z)
            engine.advance(1, sample=False)
            neighbour.advance(1, sample=False)
            y, z = engine.get_state(), neighbour.get_state()
            if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
                raise ValueError(f"Lyapunov exponent: state became non-finite in period {k + 1}")
            d = float(np.linalg.norm(t_map @ (z - y)))
            if not d > 0:  # merged with the reference beyond round-off: restart the direction
                d, z = d0 * 1e-12, y + direction * 1e-12
            logs[k] = np.log(d / d0)
            z = y + (z - y) * (d0 / d)
    finally:
        if neighbour is not engine:
            neighbour.close()
    tau_per_period = params.gear.omega_n * params.gear.mesh_period
    counted = logs[align:]
    half = periods // 2
    return LyapunovResult(
        float(counted.sum() / (periods * tau_per_period)),
        float(counted[:half].sum() / (half * tau_per_period)),
        periods,
        y,
        align,
    )
