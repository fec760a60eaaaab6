"""The monolithic RK4 reference against SciPy's DOP853 at rtol 1e-10.

Regime: default parameters, Omega = 1.1, zeta = 0.035: period-1 (one Poincare point,
checked below) with contact loss in every mesh period.  The dead zone's kink limits
fixed-step RK4 to order 2 there; with the mesh kept in contact RK4 shows order 4.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from prhts import SystemParams, system
from prhts import monolithic as mono

PERIODS = 50


def _dop853(params, rtol):
    pg, pc, y0 = mono.prepare(params)
    period = params.gear.mesh_period
    scale = np.maximum(np.abs(y0), 1e-6)
    scale[:6] = params.gear.backlash  # mesh-scale positions
    t_eval = np.arange(PERIODS + 1) * period
    sol = solve_ivp(
        mono.rhs_compiled,
        (0.0, t_eval[-1]),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=rtol * scale,
        t_eval=t_eval,
        args=(pg, pc),
    )
    assert sol.success
    out = np.array([mono.outputs_compiled(t, sol.y[:, i], pg, pc) for i, t in enumerate(sol.t)])
    return {name: out[:, i] for i, name in enumerate(system.OUTPUT_NAMES)}


def _rk4_errors(params, ref, steps):
    errors = []
    for spp in steps:
        run = mono.simulate(params, periods=PERIODS, steps_per_period=spp, record_every=spp)
        errors.append(np.max(np.abs(run["x"] - ref["x"])))
    return np.array(errors)


def test_period_one_regime():
    sec = mono.poincare_section(SystemParams(), transient_periods=1000, periods=100)
    x = sec["x"]
    # 1e-4: the driveline's slowest mode (a real eigenvalue of -0.53 1/s, ~16000 mesh
    # periods) still drifts x by a few 1e-5 over the record after 1000 periods
    assert np.ptp(x) < 1e-4, "default parameters should be period-1"
    run = mono.simulate(SystemParams(), periods=PERIODS, steps_per_period=128)
    assert run["x"].max() > -1.0, "the mesh should separate (enter the backlash) each period"


def test_rk4_agrees_with_dop853_at_default_step():
    params = SystemParams()
    ref = _dop853(params, 1e-10)
    run = mono.simulate(params, periods=PERIODS, steps_per_period=128, record_every=128)
    assert np.max(np.abs(run["x"] - ref["x"])) < 5e-4
    assert np.max(np.abs(run["x_dot"] - ref["x_dot"])) < 5e-4
    np.testing.assert_allclose(run["omega_sun"], ref["omega_sun"], rtol=1e-5)
    np.testing.assert_allclose(run["Q"], ref["Q"], rtol=1e-7)


def test_rk4_order_two_across_the_backlash():
    params = SystemParams()
    errors = _rk4_errors(params, _dop853(params, 1e-10), [32, 64, 128, 256])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 1.2), orders
    assert np.mean(orders) == pytest.approx(2.0, abs=0.5), orders


def test_rk4_order_four_in_permanent_contact():
    params = SystemParams().replace(te_sun=0.3e-6, te_ring=0.3e-6, epsilon=0.03)
    ref = _dop853(params, 1e-12)
    assert ref["x"].max() < -1.0, "mesh must stay in contact for this check"
    errors = _rk4_errors(params, ref, [16, 32, 64])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 3.5), orders
