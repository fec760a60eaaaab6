"""One engine interface for every way of computing the PRHTS response.

An engine is the system at one parameter set, stepped a whole number of mesh periods at
a time (the stroboscopic Poincaré section is at t = k T_m).  Its dynamic state is the
monolithic state vector (gear-train states, then torque-converter states, in the order
of ``prhts.system``), whichever way it is computed, so that Poincaré sampling,
Benettin's exponent, continuation and point computation are written once against it
(``prhts.analysis``), in the manner of DynamicalSystems.jl's one system type consumed by
uniform functions.  Two engines implement it: ``MonolithicEngine`` here (the RK4
reference) and ``orchestration.cosim.engine.CoSimEngine`` (the two FMUs under the
master).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from . import monolithic
from .numerics import REFERENCE_STEPS
from .parameters import SystemParams


@dataclass
class Section:
    """Poincaré points: x = delta_s1 / b and dx/dtau at the section times ``t`` (s)."""

    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray


@runtime_checkable
class Engine(Protocol):
    """The PRHTS at one parameter set, advanced by whole mesh periods."""

    params: SystemParams

    @property
    def time(self) -> float:
        """Current time (s), a multiple of the mesh period."""

    def reset(self) -> None:
        """Back to the operating point at t = 0."""

    def advance(self, periods: int, *, sample: bool = True) -> Section:
        """Advance ``periods`` mesh periods; the section points at each period's end
        (empty arrays if ``sample`` is false)."""

    def get_state(self) -> np.ndarray:
        """The full dynamic state (monolithic layout), a copy."""

    def set_state(self, y: np.ndarray) -> None:
        """Replace the dynamic state (monolithic layout); time stays."""

    def clone(self) -> Engine:
        """An independent engine with the same parameters and the same current state."""

    def close(self) -> None:
        """Release what the engine holds (FMU instances)."""


class MonolithicEngine:
    """The monolithic reference (``prhts.monolithic``: RK4, ``steps_per_period``)."""

    def __init__(self, params: SystemParams | None = None, steps_per_period: int = REFERENCE_STEPS):
        if steps_per_period < 4:
            raise ValueError(f"steps_per_period must be >= 4 (got {steps_per_period})")
        self.params = params or SystemParams()
        self.steps_per_period = steps_per_period
        self._pg, self._pc, self._y0 = monolithic.prepare(self.params)
        self.reset()

    @property
    def time(self) -> float:
        return self._t

    def reset(self) -> None:
        self._y = self._y0.copy()
        self._t = 0.0

    def advance(self, periods: int, *, sample: bool = True) -> Section:
        if periods < 0:
            raise ValueError(f"periods must be >= 0 (got {periods})")
        if periods == 0:
            return Section(np.empty(0), np.empty(0), np.empty(0))
        run = monolithic.simulate(
            self.params,
            periods=periods,
            steps_per_period=self.steps_per_period,
            record_every=self.steps_per_period if sample else periods * self.steps_per_period,
            y0=self._y,
            t0=self._t,
            packed=(self._pg, self._pc),
        )
        self._y, self._t = run.y_final, run.t_final
        if not sample:
            return Section(np.empty(0), np.empty(0), np.empty(0))
        return Section(run.t[1:], run["x"][1:], run["x_dot"][1:])

    def advance_steps(self, steps: int) -> None:
        """Advance ``steps`` RK4 steps (1/steps_per_period of a mesh period each), unsampled:
        moves the section's phase (``shift_phase``)."""
        if steps < 0:
            raise ValueError(f"steps must be >= 0 (got {steps})")
        if steps:
            run = monolithic.simulate(
                self.params,
                periods=steps / self.steps_per_period,
                steps_per_period=self.steps_per_period,
                record_every=steps,
                y0=self._y,
                t0=self._t,
                packed=(self._pg, self._pc),
            )
            self._y, self._t = run.y_final, run.t_final

    def get_state(self) -> np.ndarray:
        return self._y.copy()

    def set_state(self, y: np.ndarray) -> None:
        y = np.array(y, dtype=float)
        if y.shape != self._y0.shape:
            raise ValueError(f"state must have {self._y0.size} entries (got {y.size})")
        self._y = y

    def clone(self) -> MonolithicEngine:
        other = MonolithicEngine.__new__(MonolithicEngine)
        other.params, other.steps_per_period = self.params, self.steps_per_period
        other._pg, other._pc, other._y0 = self._pg, self._pc, self._y0
        other._y, other._t = self._y.copy(), self._t
        return other

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def phase_steps(phase: float, steps_per_period: int) -> int:
    """The engine steps a section phase (a fraction of the mesh period in [0, 1)) is;
    ValueError unless it is a whole number of them (the section is sampled at step times,
    never interpolated)."""
    steps = phase * steps_per_period
    if not (0 <= phase < 1) or abs(steps - round(steps)) > 1e-9:
        raise ValueError(
            f"must be in [0, 1) and a multiple of 1/{steps_per_period} of the mesh period "
            f"(got {phase:g})"
        )
    return int(round(steps))


def shift_phase(engine, phase: float) -> None:
    """Move ``engine`` (from t = k T_m) on by ``phase`` mesh periods, so that each later
    period's end, its section, is at t = (k + phase) T_m.  The engine has
    ``steps_per_period`` and ``advance_steps`` (both engines do)."""
    steps = phase_steps(phase, engine.steps_per_period)
    if steps:
        engine.advance_steps(steps)


def poincare(
    engine: Engine, transient: int, record: int, start: np.ndarray | None = None
) -> Section:
    """``record`` section points after ``transient`` discarded periods (from the engine's
    current state, or from ``start`` if given)."""
    if start is not None:
        engine.set_state(start)
    if transient:
        engine.advance(transient, sample=False)
    return engine.advance(record)
