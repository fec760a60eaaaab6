"""The motion label of a response: P1, P2, ... Pn, QP or chaos, from stated criteria.

1. Period-n (``Pn``): the Poincaré points (x, dx/dtau) repeat with period n <= 16 to
   within ``period_tol`` (absolute, x is of order 1).
2. Otherwise, where a largest Lyapunov exponent was computed, ``chaos`` if it is
   >= ``lle_chaos`` (per unit tau), else ``QP``; the 0-1 test is the cross-check
   (``criteria_agree`` is false when K says otherwise: K >= ``k_chaos`` means chaos).
3. Without an exponent: ``chaos`` if K >= ``k_chaos``, else ``QP``.

The exponent threshold: in this class of gear models periodic orbits measure
-0.002..-0.005 per tau (the slowest damped mode sets the contraction), a torus about
0 +- 0.002 (one neutral direction, finite averaging time) and weak chaos from about
+0.004; so ``lle_chaos`` = 0.002.  In this model periodic orbits measure about -0.002,
tori within +- 5e-4 and chaotic points +0.003..+0.06 over 1000 periods
(docs/sweep.md).
"""

from dataclasses import asdict, dataclass

import numpy as np

from .periodicity import detect_period
from .zero_one import zero_one_test

PERIOD_TOL = 1e-3
K_CHAOS = 0.5
LLE_CHAOS = 0.002
MAX_PERIOD = 16


@dataclass
class Classification:
    label: str
    period: int  # 0 if none
    period_residual: float
    k01: float
    lle: float  # NaN if not computed
    criteria_agree: bool = True  # exponent and 0-1 test give the same verdict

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
    """Label the motion from its Poincaré points (and the exponent, if known)."""
    points = np.column_stack([x, x_dot])
    period, residual = detect_period(points, MAX_PERIOD, period_tol)
    k = zero_one_test(x) if len(x) >= 100 else float("nan")
    lam = float("nan") if lle is None else float(lle)
    k_says_chaos = k >= k_chaos
    agree = True
    if period:
        label = f"P{period}"
    elif lle is not None:
        label = "chaos" if lam >= lle_chaos else "QP"
        agree = (label == "chaos") == k_says_chaos
    else:
        label = "chaos" if k_says_chaos else "QP"
    return Classification(label, period, residual, k, lam, agree)


def criterion_text(lle_periods: int = 0) -> str:
    """The labelling criterion in one line, as figures and reports state it."""
    head = f"period n ≤ {MAX_PERIOD} at {PERIOD_TOL:g}, else "
    if lle_periods > 0:
        return head + f"chaos if λ ≥ {LLE_CHAOS:g}/τ (Benettin, {lle_periods} periods), else QP"
    return head + f"chaos if 0-1 K ≥ {K_CHAOS:g} (no exponent), else QP"
