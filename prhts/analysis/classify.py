"""The motion label of a response: P1, P2, ... Pn, QP, chaos or aperiodic, from stated criteria.

1. Period-n (``Pn``): the Poincaré points (x, dx/dtau) repeat with period n <= 64 to
   within ``period_tol`` (absolute, x is of order 1).  Locked windows of long period
   exist here (P18 at Omega 1.3, zeta 0.035): a period is a period, however long.
2. ``chaos`` if the largest Lyapunov exponent is >= ``lle_chaos`` per unit tau (where it
   was computed; without one, if the 0-1 test's K >= ``k_chaos``).  The 0-1 test is the
   cross-check: ``criteria_agree`` is false when K says otherwise.
3. ``QP`` only with evidence of a torus: the points lie on m <= 4 closed invariant curves
   visited in turn (``prhts.analysis.torus``) and the exponent is within +-``lle_chaos``
   of zero.
4. Otherwise ``aperiodic``: no period up to 64, no positive exponent, no torus.  A period
   longer than the record can resolve, or a transient that has not died out.

The exponent threshold: periodic orbits of this model measure about -1e-5 per tau (the
slowest Floquet multiplier, 0.9999 per period), a torus 0 up to its averaging error, and
the chaotic sample points +0.003..+0.05 over 3000 periods (docs/sweep.md); weak chaos
near a torus starts from a few 1e-3, so ``lle_chaos`` = 0.002.
"""

from dataclasses import asdict, dataclass

import numpy as np

from .periodicity import detect_period
from .torus import invariant_curves
from .zero_one import zero_one_test

PERIOD_TOL = 1e-3
K_CHAOS = 0.5
LLE_CHAOS = 0.002
MAX_PERIOD = 64


@dataclass
class Classification:
    label: str
    period: int  # 0 if none
    period_residual: float
    k01: float
    lle: float  # NaN if not computed
    criteria_agree: bool = True  # exponent and 0-1 test give the same verdict
    curves: int = 0  # closed invariant curves the points lie on (0: none)

    def as_dict(self) -> dict:
        return asdict(self)


def classify(
    x: np.ndarray,
    x_dot: np.ndarray,
    lle: float | None = None,
    period_tol: float = PERIOD_TOL,
    k_chaos: float = K_CHAOS,
    lle_chaos: float = LLE_CHAOS,
) -> Classification:
    """Label the motion from its Poincaré points (and the exponent, if known).

    Periods are sought up to MAX_PERIOD, or up to what the record resolves (a period n
    needs 2n + 1 points)."""
    points = np.column_stack([x, x_dot])
    max_period = min(MAX_PERIOD, (len(points) - 1) // 2)
    period, residual = detect_period(points, max_period, period_tol)
    k = zero_one_test(x) if len(x) >= 100 else float("nan")
    lam = float("nan") if lle is None else float(lle)
    k_says_chaos = k >= k_chaos
    chaotic = k_says_chaos if lle is None else lam >= lle_chaos
    curves = 0
    if period:
        label = f"P{period}"
        agree = True
    else:
        agree = chaotic == k_says_chaos
        if chaotic:
            label = "chaos"
        else:
            neutral = lle is None or abs(lam) < lle_chaos
            curves = invariant_curves(x, x_dot) if neutral else 0
            label = "QP" if curves else "aperiodic"
    return Classification(label, period, residual, k, lam, agree, curves)


def criterion_text(lle_periods: int = 0) -> str:
    """The labelling criterion in one line, as figures and reports state it."""
    head = f"period n ≤ {MAX_PERIOD} at {PERIOD_TOL:g}, else "
    if lle_periods > 0:
        chaos = f"chaos if λ ≥ {LLE_CHAOS:g}/τ (Benettin, {lle_periods} periods)"
    else:
        chaos = f"chaos if 0-1 K ≥ {K_CHAOS:g} (no exponent)"
    return head + chaos + ", QP on closed invariant curves, else aperiodic"
