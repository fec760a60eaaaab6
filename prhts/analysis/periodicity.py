"""Period-n detection from stroboscopic Poincaré points."""

import numpy as np


def detect_period(points: np.ndarray, max_period: int = 16, tol: float = 1e-3) -> tuple:
    """Smallest n <= max_period with |P_{k+n} - P_k| <= tol for all k; (n, residual).

    ``points`` is (K,) or (K, d) (e.g. x and dx/dtau at the section times; x is of
    order 1, so ``tol`` is absolute).  n = 0 means no period up to max_period; the
    residual is then the smallest max-distance over the candidate n.
    """
    p = np.asarray(points, float)
    if p.ndim == 1:
        p = p[:, None]
    if len(p) < 2 * max_period + 1:
        raise ValueError(f"need at least {2 * max_period + 1} section points (got {len(p)})")
    best = np.inf
    for n in range(1, max_period + 1):
        residual = float(np.max(np.abs(p[n:] - p[:-n])))
        if residual <= tol:
            return n, residual
        best = min(best, residual)
    return 0, best
