"""Calibration objective and search steps: costs as documented, candidates in range."""

import numpy as np

from orchestration.studies import calibrate as cal


def test_cost_is_zero_on_target_and_penalises_misses():
    on_target = {k: t for k, (t, _tol) in cal.TARGETS.items()}
    on_target.update(Omega_P2_kind="NS", zeta_P2_kind="NS")
    assert cal.floquet_cost(on_target) == 0.0
    one_tol = dict(on_target, Omega_PD=1.13 + 0.03)
    assert abs(cal.floquet_cost(one_tol) - 1.0) < 1e-9
    missing = dict(on_target, zeta_P1_loss=None)
    assert cal.floquet_cost(missing) == cal.MISSING
    wrong = dict(on_target, Omega_P2_kind="PD")
    assert cal.floquet_cost(wrong) == cal.WRONG_KIND


def test_candidates_stay_inside_physical_ranges():
    rng = np.random.default_rng(3)
    for structure in cal.STRUCTURES:
        for _ in range(50):
            cand = cal.perturb(rng, {}, structure, spread=0.5)
            for name, (lo, hi) in cal.RANGES.items():
                assert lo <= cand[name] <= hi
            for key, value in cal.STRUCTURES[structure].items():
                assert cand[key] == value
