"""The 0-1 test for chaos (Gottwald & Melbourne 2004, 2009), correlation method."""

import numpy as np


def zero_one_test(phi: np.ndarray, n_c: int = 100, seed: int = 0) -> float:
    """K in [0, 1]: about 0 for regular (periodic, quasi-periodic), about 1 for chaotic.

    ``phi`` is an observable sampled once per forcing period (Poincaré points of x),
    which avoids the oversampling that biases the test.  K is the median over ``n_c``
    random frequencies c in (pi/5, 4 pi/5) of the correlation of the mean-square
    displacement D_c(n) with n.
    """
    phi = np.asarray(phi, float)
    phi = phi - phi.mean()
    n_total = len(phi)
    if n_total < 100:
        raise ValueError(f"0-1 test needs at least 100 points (got {n_total})")
    if np.ptp(phi) < 1e-12:
        return 0.0
    n_cut = n_total // 10
    rng = np.random.default_rng(seed)
    j = np.arange(1, n_total + 1)
    lags = np.arange(1, n_cut + 1)
    ks = []
    for c in rng.uniform(np.pi / 5, 4 * np.pi / 5, n_c):
        p = np.cumsum(phi * np.cos(j * c))
        q = np.cumsum(phi * np.sin(j * c))
        # the mean-square displacement; the oscillating term that the correlation method
        # subtracts, mean(phi)^2 (1 - cos nc) / (1 - cos c), is 0: phi is centred above
        d = np.array([np.mean((p[n:] - p[:-n]) ** 2 + (q[n:] - q[:-n]) ** 2) for n in lags])
        if np.std(d) == 0:
            ks.append(0.0)
            continue
        ks.append(float(np.corrcoef(lags, d)[0, 1]))
    return float(np.clip(np.median(ks), 0.0, 1.0))
