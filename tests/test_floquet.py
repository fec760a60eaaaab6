"""Floquet analysis against known answers: a linear oscillator's analytic monodromy, the
Mathieu stability boundaries (exact for the undamped equation, an independent integrator
for the damped one), and a period doubling of the PRHTS that a brute-force run brackets."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq
from scipy.special import mathieu_a, mathieu_b

from prhts import SystemParams
from prhts import monolithic as mono
from prhts.analysis import detect_period
from prhts.analysis import floquet as fq

TWO_PI = 2.0 * math.pi


def test_linear_oscillator_orbit_and_monodromy():
    w0, zeta, force = 1.7, 0.05, 0.3  # x'' + 2 zeta w0 x' + w0^2 x = F cos t
    a = np.array([[0.0, 1.0], [-(w0**2), -2 * zeta * w0]])

    def f(t, z):
        return z @ a.T + np.array([0.0, force * math.cos(t)])

    orbit = fq.shoot(fq.ODEMap(f, TWO_PI, 400), np.zeros(2))
    x = force / (w0**2 - 1.0 + 2j * zeta * w0)  # steady state x = Re(X e^{it})
    np.testing.assert_allclose(orbit.z, [x.real, -x.imag], atol=1e-8)
    exact = np.linalg.eigvals(expm(a * TWO_PI))
    np.testing.assert_allclose(
        np.sort_complex(orbit.multipliers), np.sort_complex(exact), atol=1e-7
    )
    assert orbit.stable


def _mathieu(delta, eps, c):
    def f(t, z):
        return np.column_stack([z[:, 1], -c * z[:, 1] - (delta + eps * math.cos(t)) * z[:, 0]])

    return fq.ODEMap(f, TWO_PI, 256)


def _pd_points(eps, c, lo=0.15, hi=0.36):
    make = lambda d: _mathieu(d, eps, c)  # noqa: E731
    branch = fq.continue_branch(make, np.linspace(lo, hi, 22), np.zeros(2))
    assert len(branch) == 22  # the trivial orbit is never singular (no fold)
    return sorted(b.value for b in fq.detect(make, branch, kinds=("PD",), tol=1e-6))


def test_undamped_mathieu_first_tongue_is_exact():
    # x'' + (delta + eps cos t) x = 0 is Mathieu's y'' + (a - 2q cos 2s) y = 0 with
    # t = 2s, a = 4 delta, q = -2 eps: the first tongue lies between a_1 and b_1
    eps = 0.1
    exact = sorted([mathieu_a(1, 2 * eps) / 4, mathieu_b(1, 2 * eps) / 4])
    np.testing.assert_allclose(_pd_points(eps, 0.0), exact, atol=1e-4)


def test_damped_mathieu_boundary_matches_independent_integration():
    eps, c = 0.1, 0.02

    def pd_function(delta):  # 1 + tr M + det M = det(M + I), monodromy by DOP853
        cols = [
            solve_ivp(
                lambda t, z: [z[1], -c * z[1] - (delta + eps * math.cos(t)) * z[0]],
                (0, TWO_PI),
                e,
                method="DOP853",
                rtol=1e-12,
                atol=1e-14,
            ).y[:, -1]
            for e in ([1.0, 0.0], [0.0, 1.0])
        ]
        m = np.column_stack(cols)
        return 1.0 + np.trace(m) + np.linalg.det(m)

    reference = [brentq(pd_function, 0.15, 0.25), brentq(pd_function, 0.25, 0.36)]
    got = _pd_points(eps, c)
    np.testing.assert_allclose(got, reference, atol=1e-4)
    # narrower than the undamped tongue, as damping must make it
    assert got[1] - got[0] < abs(mathieu_b(1, 0.2) - mathieu_a(1, 0.2)) / 4


@pytest.mark.filterwarnings("ignore::numba.NumbaPerformanceWarning")
def test_prhts_period_doubling_bracketed_by_brute_force():
    base = SystemParams().replace(zeta=0.035)
    make = fq.prhts_map_factory(base, "Omega")
    y = fq.attractor_state(base.replace(Omega=1.10), transient=1000)
    branch = fq.continue_branch(make, np.arange(1.10, 1.2001, 0.02), y)
    bifs = [b for b in fq.detect(make, branch, kinds=("PD",)) if b.periods == 1]
    assert bifs, "no period doubling of the P1 orbit between Omega 1.10 and 1.20"
    pd = bifs[0]
    assert min(abs(pd.multipliers + 1.0)) < 0.01  # a multiplier at -1 where it was located
    periods = []
    for omega in (pd.value - 0.01, pd.value + 0.01):
        sec = mono.poincare_section(base.replace(Omega=omega), transient_periods=1500, periods=64)
        pts = np.column_stack([sec["x"], sec["x_dot"]])
        periods.append(detect_period(pts, 16, 1e-4)[0])
    assert periods == [1, 2]


def test_neimark_sacker_and_fold_located_where_multipliers_cross():
    # x'' + c x' + w0^2 x = 0: a complex pair crosses |mu| = 1 exactly at c = 0 (NS);
    # y' = a y: a real multiplier exp(2 pi a) crosses +1 at a = 0 (fold test function)
    def oscillator(c):
        return fq.ODEMap(
            lambda t, z: np.column_stack([z[:, 1], -c * z[:, 1] - 2.3 * z[:, 0]]), TWO_PI
        )

    branch = fq.continue_branch(oscillator, np.linspace(0.013, -0.011, 7), np.zeros(2))
    found = fq.detect(oscillator, branch, kinds=("NS", "PD", "fold"), tol=1e-6)
    assert [b.kind for b in found] == ["NS"]
    assert abs(found[0].value) < 2e-6
    assert fq.critical_kind(found[0].multipliers) == "NS"

    def scalar(a):
        return fq.ODEMap(lambda t, z: a * z, TWO_PI, 64)

    pts = [
        fq.BranchPoint(a, fq.shoot(scalar(a), np.ones(1) * 0.0), np.zeros(1)) for a in (-0.03, 0.02)
    ]
    fold = fq.locate(scalar, pts[0], pts[1], "fold", tol=1e-6)
    assert abs(fold.value) < 2e-6


@pytest.mark.parametrize("omega,periods", [(1.1, 1), (1.2, 2)], ids=["P1", "P2"])
def test_benettin_exponent_of_a_periodic_orbit_is_its_floquet_multiplier(omega, periods):
    """λ T = log|μ_max| within 5 % from any random first direction: the aligned separation
    follows the slowest direction (μ_max = 0.9999 per period, a driveline mode: about
    -1.1e-5 per τ).  The next multiplier is close (0.9984 at P1, 0.9971 at P2), so the
    alignment takes long: after 3000 periods seeds 1-6 were off by up to 73 %, after 8000
    by 1.3 % at most."""
    from prhts.analysis.lyapunov import largest_lyapunov
    from prhts.engine import MonolithicEngine

    params = SystemParams().replace(Omega=omega, zeta=0.035)
    pmap = fq.PRHTSMap(params, y_template=fq.attractor_state(params, 3000))
    orbit = fq.shoot(pmap, pmap.reduce(pmap.y_template), periods)
    assert orbit.stable and orbit.residual < 1e-8
    tau_per_period = params.gear.omega_n * params.gear.mesh_period
    expected = np.log(np.max(np.abs(orbit.multipliers))) / (periods * tau_per_period)
    for seed in (1, 2, 3, 4):
        engine = MonolithicEngine(params)
        engine.set_state(pmap.expand(orbit.z)[0])
        lam = largest_lyapunov(engine, periods=3000, seed=seed, align=8000).exponent
        assert lam == pytest.approx(expected, rel=0.05), (seed, lam, expected)
    # counted from the first period, as before the alignment, it is far off
    unaligned = largest_lyapunov(
        MonolithicEngine(params), y0=pmap.expand(orbit.z)[0], periods=3000, seed=1, align=0
    ).exponent
    assert unaligned < 5 * expected


def test_bifurcation_points_do_not_move_with_the_step():
    """P1's period doubling in Omega at 128 and 1024 steps per period: equal to 1e-4 (the
    reference cuts its steps at contact changes, so the map is converged at 128)."""
    base = SystemParams().replace(zeta=0.035)
    located = []
    for spp in (128, 1024):
        make = fq.prhts_map_factory(base, "Omega", spp)
        y = fq.attractor_state(base.replace(Omega=1.125), 2000, spp)
        branch = fq.continue_branch(make, np.arange(1.125, 1.1451, 0.01), y)
        located.append(fq.first_instability(make, branch, 1e-5))
    assert [b.kind for b in located] == ["PD", "PD"]
    assert abs(located[0].value - located[1].value) < 1e-4, [b.value for b in located]


def test_an_unsettled_section_next_to_a_period_doubling_is_decided_by_its_orbit():
    """5e-6 below P1's period doubling (Omega 1.135005) the section still alternates after
    1500 periods (mu = -0.99998: e-fold decay in ~7e4 periods); the orbit it converges to
    is P1 and stable, so the reference labels it P1.  Past the doubling (1.16) the same
    search finds the stable P2, not the unstable P1."""
    from prhts.analysis.floquet import attracting_orbit
    from prhts.engine import MonolithicEngine

    for omega, expected in ((1.135, 1), (1.16, 2)):
        params = SystemParams().replace(Omega=omega)
        engine = MonolithicEngine(params, 128)
        engine.advance(1500, sample=False)
        orbit = attracting_orbit(params, engine.get_state(), 2)
        assert orbit is not None and orbit.periods == expected, omega
        assert 0.99 < np.max(np.abs(orbit.multipliers)) < 1.0
    # a state far from every orbit (the operating point, before any transient) is no answer
    params = SystemParams().replace(Omega=1.135)
    assert attracting_orbit(params, MonolithicEngine(params, 128).get_state(), 2) is None
