"""prhts.analysis against known results, and the two Lyapunov estimates."""

import numpy as np
import pytest

from orchestration.studies.convergence import CHAOTIC
from prhts import SystemParams
from prhts.analysis import amplitude_spectrum, classify, detect_period, zero_one_test
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.engine import MonolithicEngine


def logistic(n, r=4.0, x0=0.3):
    x = np.empty(n)
    x[0] = x0
    for i in range(1, n):
        x[i] = r * x[i - 1] * (1 - x[i - 1])
    return x


def test_period_detection():
    base = np.array([0.1, -0.4, 0.7])
    assert detect_period(np.tile(base, 40))[0] == 3
    assert detect_period(np.tile(base, 40) + 1e-5 * np.sin(np.arange(120)))[0] == 3
    assert detect_period(logistic(200))[0] == 0
    torus = np.sin(2 * np.pi * 0.5 * (np.sqrt(5) - 1) * np.arange(200))
    assert detect_period(torus)[0] == 0


def test_zero_one_test_known_cases():
    assert zero_one_test(logistic(2000)) > 0.9  # chaotic logistic map
    k = np.arange(2000)
    assert zero_one_test(np.cos(2 * np.pi * k / 7 + 0.3)) < 0.1  # periodic
    assert zero_one_test(np.cos(2 * np.pi * 0.5 * (np.sqrt(5) - 1) * k)) < 0.15  # quasi-periodic


def test_spectrum_recovers_a_sine():
    dt = 1e-3
    t = np.arange(8000) * dt  # 50 Hz falls on a bin: no scalloping loss
    f, a = amplitude_spectrum(0.7 * np.sin(2 * np.pi * 50 * t) + 0.2, dt)
    i = np.argmax(a)
    assert f[i] == pytest.approx(50, abs=0.2) and a[i] == pytest.approx(0.7, rel=0.05)
    f, a = amplitude_spectrum(np.sin(2 * np.pi * 50 * t), dt, mesh_frequency=25.0)
    assert f[np.argmax(a)] == pytest.approx(2.0, abs=0.01)


def test_classification_labels():
    k = np.arange(300)
    p2 = np.where(k % 2, -0.4, -0.9)
    assert classify(p2, 0 * p2).label == "P2"
    chaos = logistic(600)
    assert classify(chaos, np.roll(chaos, 1)).label == "chaos"
    vetoed = classify(chaos, np.roll(chaos, 1), lle=-0.001)  # the exponent decides: not chaos
    assert vetoed.label == "aperiodic" and not vetoed.criteria_agree
    assert (
        classify(0.01 * chaos + np.cos(0.7 * np.arange(600)), 0 * chaos, lle=0.009).label == "chaos"
    )
    torus = np.cos(2 * np.pi * 0.5 * (np.sqrt(5) - 1) * k)
    assert classify(torus, np.sin(2 * np.pi * 0.5 * (np.sqrt(5) - 1) * k)).label == "QP"


@pytest.mark.parametrize(
    "params,chaotic", [(CHAOTIC, True), (SystemParams(), False)], ids=["chaotic", "period-1"]
)
def test_lyapunov_exponents_of_both_engines(fmu_paths, tmp_path, params, chaotic):
    from orchestration.cosim import write_prhts_ssp

    ssp = write_prhts_ssp(tmp_path / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    from orchestration.cosim.engine import CoSimEngine

    mono_engine, cosim_engine = MonolithicEngine(params), CoSimEngine(str(ssp), params)
    try:
        for engine in (mono_engine, cosim_engine):
            engine.advance(300, sample=False)
        m = largest_lyapunov(mono_engine, periods=300).exponent
        c = largest_lyapunov(cosim_engine, periods=300).exponent
    finally:
        cosim_engine.close()
    if chaotic:
        assert m > 0.004 and c > 0.004
        assert 0.4 < c / m < 2.5  # finite-time estimates of the same exponent
    else:
        assert m < 0.0005 and c < 0.0005


def test_long_periods_are_periods_and_qp_needs_invariant_curves():
    k = np.arange(1000)
    rng = np.random.default_rng(3)
    orbit = rng.uniform(-1, 0, 18)  # period 18: a period, not QP
    c = classify(orbit[k % 18], orbit[(k + 5) % 18], lle=-2e-5)
    assert (c.label, c.period) == ("P18", 18)
    # a torus around a P2 orbit: two closed curves visited in turn (the paper's Fig. 9a)
    theta = 2 * np.pi * 0.5 * (np.sqrt(5) - 1) * k
    side = np.where(k % 2, -0.8, -0.1)
    torus = classify(side + 0.2 * np.cos(theta), 0.01 * np.sin(theta) + side / 3, lle=1e-4)
    assert (torus.label, torus.curves) == ("QP", 2)
    # the same points scattered off their curves: no torus, no positive exponent
    cloud = classify(side + 0.2 * rng.standard_normal(1000), rng.standard_normal(1000), lle=1e-4)
    assert (cloud.label, cloud.curves) == ("aperiodic", 0)
    # a curve, but the points creep along it (a slow transient), they do not turn round it
    creep = np.linspace(0.0, 1.0, 1000)
    assert classify(np.cos(creep), np.sin(creep), lle=-1e-5).label == "aperiodic"
    # on curves, but the exponent says chaos: chaos
    assert classify(side + 0.2 * np.cos(theta), np.sin(theta), lle=0.01).label == "chaos"


def test_invariant_curves_of_the_model_and_not_of_its_chaos():
    """The torus past the second P2 branch's Neimark-Sacker point (zeta 0.045 at Omega 1.3)
    is two closed curves; the chaos at Omega 1.5 is not a curve."""
    from prhts.analysis.torus import invariant_curves
    from prhts.engine import poincare

    for zeta, omega, curves in ((0.045, 1.3, 2), (0.035, 1.5, 0)):
        engine = MonolithicEngine(SystemParams().replace(Omega=omega, zeta=zeta))
        sec = poincare(engine, 1500, 600)
        assert invariant_curves(sec.x, sec.x_dot) == curves, (omega, zeta)


def test_the_transient_extends_until_the_section_settles():
    """Omega 1.3, zeta 0.035: a P18 window the orbit needs about 2500 periods to lock into
    (to 1e-3); a fixed 1000-period transient reads it as aperiodic."""
    from prhts.analysis.settle import settle

    params = SystemParams().replace(Omega=1.3, zeta=0.035)
    run = settle(MonolithicEngine(params), 1000, 500, 6000)
    assert run.settled and 1000 < run.transient <= 6000
    assert classify(run.section.x, run.section.x_dot, -2e-5).label == "P18"
    short = settle(MonolithicEngine(params), 1000, 500, 1000)
    assert not short.settled and short.transient == 1000
    assert classify(short.section.x, short.section.x_dot, -2e-5).label != "P18"
    # a point that is periodic at once costs no more than the fixed transient
    quick = settle(MonolithicEngine(SystemParams()), 1000, 500, 6000)
    assert quick.settled and quick.transient == 1000
