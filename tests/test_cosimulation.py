"""Co-simulation of the two FMUs against the monolithic reference.

Period-1 regime (default point, Omega = 1.1, zeta = 0.035), 50 mesh periods, the FMU
RK4 sub-step equal to the reference step, so what remains is the coupling error.
"""

import numpy as np
import pytest

from orchestration.cosim import write_prhts_ssp
from orchestration.cosim.master import CoSimulation
from orchestration.cosim.recorder import Recorder
from orchestration.studies.convergence import (
    CHAOTIC,
    DEFAULT_ALGORITHM,
    DEFAULT_STEPS_PER_PERIOD,
    attractor_statistics,
    convergence,
    observed_orders,
    run_values,
)
from prhts import SystemParams
from prhts import monolithic as mono
from prhts.analysis import classify
from prhts.analysis.lyapunov import largest_lyapunov


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


@pytest.fixture(scope="module")
def sim(ssp):
    with CoSimulation.from_ssp(ssp) as s:
        yield s


@pytest.fixture(scope="module")
def study(sim):
    return convergence(
        sim, SystemParams(), ("jacobi", "gauss-seidel", "extrapolation", "iterative"), (8, 16, 32)
    )


def test_jacobi_is_first_order(study):
    orders = observed_orders(study, "jacobi")
    assert all(0.85 < o < 1.2 for o in orders), orders


def test_gauss_seidel_at_least_first_order_and_better_than_jacobi(study):
    """Gauss-Seidel's first-order error comes from the converter's direct feedthrough (the
    shaft dampers); with physical (small) shaft damping it sits far below Jacobi's, at a
    level where the observed order between neighbouring steps is irregular (measured
    2.8, 0.8 from T_m/8 to T_m/32), so the test asks for first order over the whole range."""
    err = {r.macro_per_period: r.error for r in study if r.algorithm == "gauss-seidel"}
    jac = {r.macro_per_period: r.error for r in study if r.algorithm == "jacobi"}
    assert err[32] < err[8] / 4  # at least first order from T_m/8 to T_m/32
    assert all(err[m] < 0.1 * jac[m] for m in err)


@pytest.mark.parametrize("algorithm", ["extrapolation", "iterative"])
def test_second_order_algorithms(study, algorithm):
    orders = observed_orders(study, algorithm)
    assert orders[-1] > 1.8, orders
    first = {r.macro_per_period: r.error for r in study if r.algorithm == "jacobi"}
    mine = {r.macro_per_period: r.error for r in study if r.algorithm == algorithm}
    assert mine[32] < 0.15 * first[32]  # what the first-order hold buys at T_m/32


def test_default_step_amplitude_within_one_percent(study):
    row = next(
        r
        for r in study
        if r.algorithm == DEFAULT_ALGORITHM and r.macro_per_period == DEFAULT_STEPS_PER_PERIOD
    )
    assert abs(row.amplitude_error) < 0.01
    assert row.error < 0.01
    assert row.energy_residual < 1e-3


def test_energy_residual_vanishes_with_the_step(study):
    for algorithm in ("jacobi", "extrapolation"):
        res = {r.macro_per_period: r.energy_residual for r in study if r.algorithm == algorithm}
        assert res[32] < 0.6 * res[8], (algorithm, res)


def test_the_chaotic_point_is_chaotic():
    section = mono.poincare_section(CHAOTIC, transient_periods=800, periods=400)
    lle = largest_lyapunov(CHAOTIC, y0=section.y_final, periods=1000)
    c = classify(section["x"][1:], section["x_dot"][1:], lle.exponent)
    assert c.label == "chaos", c


def test_chaotic_attractor_statistics_agree(sim):
    """At the chaotic point compare the distributions, never the points.

    Measured (Ω = 1.5, ζ = 0.025, 1000 transient periods, 2000 Poincaré points, default
    H = T_m/16): |Δmean| 2.4 % of the spread, spread +3.0 %, KS 0.025, Wasserstein 4.2 % of
    the spread.  The reference against itself (two successive windows of 3000 points): 1.3 %,
    1.3 %, 0.017, 2.6 %; shorter windows after a shorter transient differ far more (800 points
    after 300 periods: spread 21 %), hence the long run.  At 3000 points the co-simulation's
    spread is 7.2 % wider at T_m/16 and 2.4 % at T_m/32: a coupling error that shrinks with
    the step, inside the bounds below (about twice the measured values).
    """
    a = attractor_statistics(sim, CHAOTIC, transient=1000, points=2000)
    spread = a.std[0]
    assert spread > 0.1  # a spread-out attractor, not a periodic orbit
    assert abs(a.mean[1] - a.mean[0]) < 0.05 * spread
    assert abs(a.std[1] - a.std[0]) < 0.1 * spread
    assert a.ks_statistic < 0.06
    assert a.wasserstein < 0.08 * spread


def test_recorder_samples_exactly_at_section_times(sim):
    params = SystemParams()
    period = params.gear.mesh_period
    rows = []
    rec = Recorder(["gear.x"], every=16, sink=lambda t, v: rows.append((t, v[0])), keep=False)
    sim.run(
        5 * period,
        period / 16,
        values=run_values(params, 16),
        recorder=rec,
        algorithm=DEFAULT_ALGORITHM,
    )
    times = np.array([t for t, _ in rows])
    np.testing.assert_allclose(times, np.arange(6) * period, rtol=1e-12, atol=1e-15)
    assert rec.arrays()[0].size == 0  # streamed, not kept


def test_runs_are_repeatable_after_reset(sim):
    params = SystemParams()
    period = params.gear.mesh_period
    runs = [
        sim.run(
            3 * period, period / 16, values=run_values(params, 16), recorder=Recorder(["gear.x"])
        )["gear.x"]
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0], runs[1])
