"""Monolithic reference: the merged PRHTS equations as one ODE, fixed-step RK4 (numba).

The paper integrates with the classical fourth-order Runge-Kutta method; so does this
reference, at a fixed number of steps per mesh period so that the stroboscopic
Poincaré section falls exactly on a step.
"""

from dataclasses import dataclass

import numba
import numpy as np

from . import integrator, system
from . import torque_converter as tc
from .numerics import REFERENCE_STEPS
from .operating_point import initial_state
from .parameters import SystemParams


@numba.njit(cache=True)
def rhs_compiled(t, y, pg, pc):
    """dy/dt of the monolithic model (compiled), for use by other solvers."""
    dy = np.empty_like(y)
    system.rhs(t, y, pg, pc, dy)
    return dy


@numba.njit(cache=True)
def outputs_compiled(t, y, pg, pc):
    out = np.empty(system.N_OUTPUTS)
    system.outputs(t, y, pg, pc, out)
    return out


# The hot loop runs without numba's reference counting (``_nrt=False``): it allocates
# nothing (callers pass one preallocated work buffer) and passes no array slices between
# functions, so there is nothing to count; a counted loop spends most of its time on
# NRT_incref / NRT_decref.  tests/test_kernels.py checks the compiled code for NRT calls.
HOT = {"cache": True, "_nrt": False}


WORK_ROWS = integrator.WORK_ROWS


@numba.njit(**HOT)
def _record(t, y, pg, pc, row, out, rec):
    system.outputs(t, y, pg, pc, row)
    for j in range(row.size):
        out[rec, j] = row[j]


@numba.njit(**HOT)
def advance(y, t0, dt, n_steps, record_every, pg, pc, work, row, out):
    """Advance ``y`` in place by n_steps reference steps (``integrator.located_step``:
    RK4 cut at every contact change, clutch switch and flow stop); record outputs every
    record_every.

    ``work``: (WORK_ROWS, y.size) scratch, ``row``: N_OUTPUTS scratch, ``out``: the record
    (n_steps // record_every + 1 rows; unused if record_every is 0).
    """
    rec = 0
    integrator.start_events(integrator.SYSTEM, t0, y, pg, pc, work)
    if record_every > 0:
        _record(t0, y, pg, pc, row, out, rec)
        rec = 1
    for i in range(n_steps):
        integrator.located_step(integrator.SYSTEM, t0 + i * dt, y, dt, pg, pc, work)
        if record_every > 0 and (i + 1) % record_every == 0:
            _record(t0 + (i + 1) * dt, y, pg, pc, row, out, rec)
            rec += 1


def work_buffer(n: int) -> np.ndarray:
    """The scratch that advance needs for a state of n entries."""
    return np.empty((WORK_ROWS, n))


@dataclass
class Trajectory:
    """Sampled outputs of a run: ``t`` (s) and one array per name in OUTPUT_NAMES."""

    t: np.ndarray
    outputs: dict
    y_final: np.ndarray
    t_final: float
    mesh_period: float

    def __getitem__(self, name: str) -> np.ndarray:
        return self.outputs[name]


def prepare(params: SystemParams | None = None):
    """(p_gear, p_converter, y0) as NumPy arrays, starting on the operating point."""
    pg, pc, y0 = initial_state(params or SystemParams())
    return np.asarray(pg, float), np.asarray(pc, float), np.asarray(y0, float)


def simulate(
    params: SystemParams | None = None,
    *,
    periods: float = 100,
    steps_per_period: int = REFERENCE_STEPS,
    record_every: int = 1,
    y0: np.ndarray | None = None,
    t0: float = 0.0,
    packed: tuple | None = None,
) -> Trajectory:
    """Integrate ``periods`` mesh periods with RK4, recording every ``record_every`` steps.

    ``y0`` defaults to the operating point; pass a previous ``y_final`` (with ``t0`` =
    its ``t_final``) to continue a run.  ``packed``: (p_gear, p_converter) from
    ``prepare(params)``, to skip solving the operating point again.
    """
    params = params or SystemParams()
    if steps_per_period < 4:
        raise ValueError(f"steps_per_period must be >= 4 (got {steps_per_period})")
    if not periods > 0:
        raise ValueError(f"periods must be > 0 (got {periods})")
    if record_every < 1:
        raise ValueError(f"record_every must be >= 1 (got {record_every})")
    if packed is None or y0 is None:
        pg, pc, y_start = prepare(params)
    else:
        (pg, pc), y_start = packed, y0
    y = np.array(y_start if y0 is None else y0, dtype=float)
    if y.shape != y_start.shape or y.size != system.n_gear_states(pg) + tc.N_STATES:
        raise ValueError(f"y0 must have {np.size(y_start)} entries (got {y.size})")
    period = params.gear.mesh_period
    dt = period / steps_per_period
    n_steps = int(round(periods * steps_per_period))
    n_rec = n_steps // record_every + 1
    out = np.empty((n_rec, system.N_OUTPUTS))
    advance(
        y,
        t0,
        dt,
        n_steps,
        record_every,
        pg,
        pc,
        work_buffer(y.size),
        np.empty(system.N_OUTPUTS),
        out,
    )
    t = t0 + dt * record_every * np.arange(n_rec)
    data = {name: out[:, i].copy() for i, name in enumerate(system.OUTPUT_NAMES)}
    return Trajectory(t, data, y, t0 + n_steps * dt, period)


def poincare_section(
    params: SystemParams | None = None,
    *,
    transient_periods: int = 800,
    periods: int = 200,
    steps_per_period: int = REFERENCE_STEPS,
    y0: np.ndarray | None = None,
) -> Trajectory:
    """Stroboscopic section: the outputs exactly at t = k T_m after the transient.

    The step is T_m / steps_per_period, so each section time is a step time.
    """
    params = params or SystemParams()
    if transient_periods > 0:
        warm = simulate(
            params,
            periods=transient_periods,
            steps_per_period=steps_per_period,
            record_every=transient_periods * steps_per_period,
            y0=y0,
        )
        y0, t0 = warm.y_final, warm.t_final
    else:
        t0 = 0.0
    return simulate(
        params,
        periods=periods,
        steps_per_period=steps_per_period,
        record_every=steps_per_period,
        y0=y0,
        t0=t0,
    )
