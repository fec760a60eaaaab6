"""The motion label of a response: P1, P2, ... Pn, QP or chaos, from stated criteria.

1. Period-n (``Pn``): the Poincaré points (x, dx/dtau) repeat with period n <= 16 to
   within ``period_tol`` (absolute, x is of order 1).
2. Otherwise, where a largest Lyapunov exponent was computed, ``chaos`` if it is
   >= ``lle_chaos`` (per unit tau), else ``QP``; the 0-1 test is the cross-check
   (``criteria_agree`` is false when K says otherwise: K >= ``k_chaos`` means chaos).
3. Without an exponent: ``chaos`` if K >= ``k_chaos``, else ``QP``.

The exponent threshold follows PHYSICS-NOTES: periodic orbits show exponents of
-0.002..-0.005 per tau, a torus about 0 +- 0.002, weak chaos about +0.004; so
``lle_chaos`` = 0.002.  In this model periodic orbits and tori measure |lambda| < 1e-4
and chaotic points +0.009..+0.014 (docs/sweep.md), well clear of it.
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
