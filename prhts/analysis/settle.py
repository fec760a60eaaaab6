"""A transient that runs until the Poincaré section has settled, up to a maximum.

Near bifurcations and in locked windows the motion takes thousands of periods to reach
its attractor (a slowly converging P18 at Omega 1.3, zeta 0.035 reads aperiodic after
1000 periods and exactly periodic after 2500).  A fixed transient either wastes time
everywhere or labels such points by their transient, so the section is sampled in
windows of ``record`` periods and compared with the window before:

* **periodic:** the two windows together repeat with the same period n as the newer one,
  and the orbit has moved from one window to the next by at most ``MOVEMENT_TOL`` (a
  tenth of the classifier's tolerance) and by at most ``RELATIVE_MOVEMENT`` of its
  distance from an orbit of a divisor period.  Near a period doubling the orbit of the
  old period converges as slowly as its multiplier is close to -1 (at Omega 1.135, 5e-6
  below the doubling, the period-2 amplitude falls from 0.028 to 0.013 over 5000
  periods, algebraically): it repeats with period 2 in every window, it moves by less
  than 1e-4 per window after some thousand periods, but by more than 0.1 % of its
  amplitude, which is what would tell P2 from P1;
* **aperiodic:** neither window repeats with any period, and their statistics agree: the
  mean and the spread of x and of dx/dtau differ by at most ``STATISTICS_TOL`` of the
  spread.

Windows are added until one of the two holds or ``max_transient`` periods have passed;
the result says whether the section settled.  The first comparison window is the
transient's own last ``record`` periods, so a point that settles at once costs what a
fixed transient of the same length costs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import Engine, Section
from .classify import MAX_PERIOD, PERIOD_TOL
from .periodicity import detect_period

STATISTICS_TOL = 0.25  # of the spread: 100-point windows of chaos agree to about 0.1
MOVEMENT_TOL = 0.1 * PERIOD_TOL  # of a periodic orbit from one window to the next
RELATIVE_MOVEMENT = 1e-3  # of its distance from an orbit of a divisor period


@dataclass
class Settled:
    """The section after the transient, how long the transient was, whether it settled."""

    section: Section
    transient: int  # periods discarded before the section
    settled: bool


def _period(x: np.ndarray, x_dot: np.ndarray, tol: float) -> int:
    points = np.column_stack([x, x_dot])
    return detect_period(points, min(MAX_PERIOD, (len(points) - 1) // 2), tol)[0]


def _statistics(sec: Section) -> np.ndarray:
    return np.array([sec.x.mean(), sec.x_dot.mean(), sec.x.std(), sec.x_dot.std()])


def windows_agree(old: Section, new: Section, tol: float = PERIOD_TOL) -> bool:
    """Whether two successive windows of the section show the same settled motion."""
    n = _period(new.x, new.x_dot, tol)
    if n:
        both = _period(np.concatenate([old.x, new.x]), np.concatenate([old.x_dot, new.x_dot]), tol)
        if both != n:
            return False
        # each of the newer window's first n points against the older window's point of
        # the same phase, a window earlier
        phase = (np.arange(n) + len(old.x)) % n
        moved = max(
            float(np.max(np.abs(new.x[:n] - old.x[phase]))),
            float(np.max(np.abs(new.x_dot[:n] - old.x_dot[phase]))),
        )
        # how far the orbit is from one of a divisor period d (P2 from P1: its amplitude)
        points = np.column_stack([new.x, new.x_dot])
        apart = min(
            (float(np.max(np.abs(points[d:] - points[:-d]))) for d in range(1, n) if n % d == 0),
            default=np.inf,
        )
        return moved <= MOVEMENT_TOL * tol / PERIOD_TOL and moved <= RELATIVE_MOVEMENT * apart
    if _period(old.x, old.x_dot, tol):
        return False
    a, b = _statistics(old), _statistics(new)
    spread = np.maximum(np.maximum(a[2:], b[2:]), 1e-12)
    return bool(np.all(np.abs(a - b) <= STATISTICS_TOL * np.concatenate([spread, spread])))


def settle(
    engine: Engine,
    transient: int,
    record: int,
    max_transient: int,
    start: np.ndarray | None = None,
    tol: float = PERIOD_TOL,
) -> Settled:
    """``record`` section points after a transient of at least ``transient`` periods,
    extended window by window until the section settles or ``max_transient`` is reached.

    ``start``: a state to begin from (else the engine's current state).  A period n is
    resolved when 2n + 1 <= record (64 at record >= 129).
    """
    if record < 3:
        raise ValueError(f"record must be >= 3 (got {record})")
    if not 0 <= transient <= max_transient:
        raise ValueError(f"need 0 <= transient <= max_transient (got {transient}, {max_transient})")
    if start is not None:
        engine.set_state(start)
    first = max(transient - record, 0)
    if first:
        engine.advance(first, sample=False)
    old = engine.advance(record)
    done = first + record
    while True:
        new = engine.advance(record)
        if windows_agree(old, new, tol):
            return Settled(new, done, True)
        if done + record > max_transient:
            return Settled(new, done, False)
        old = new
        done += record
