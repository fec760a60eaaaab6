"""The monolithic RK4 reference against SciPy's DOP853, and its order of convergence.

Regime: default parameters, Omega = 1.1, zeta = 0.035: period-1 (one Poincare point,
checked below) with contact loss in every mesh period.  The dead zone's kink would limit
a fixed RK4 step to an erratic low order there; the reference cuts every step at the
contact changes inside it (``prhts.contact``) and converges at order 4, in contact and
across it.  The independent solution is DOP853 restarted at every contact change
(solve_ivp events on each mesh's deflection crossing +-b): without the restarts its
error control does not see the kink either (1e-6 at rtol 1e-10).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from prhts import SystemParams, system
from prhts import gear_train as gt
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


def _dop853_restarted(params, rtol):
    """DOP853 stopped at every contact change and restarted from it: the section's x."""
    pg, pc, y0 = mono.prepare(params)
    period, b = params.gear.mesh_period, params.gear.backlash
    scale = np.maximum(np.abs(y0), 1e-6)
    scale[:6] = b

    def event(index):  # mesh deflection (sun 0, ring 1 of each planet) minus +-b
        planet, ring, side = index // 4, (index // 2) % 2, 1.0 - 2.0 * (index % 2)

        def g(t, y, pg, pc):
            return gt.mesh_deflections(t, y, pg, planet)[ring] - side * b

        g.terminal = True
        return g

    events = [event(i) for i in range(4 * params.gear.n_planets)]
    t_eval = np.arange(PERIODS + 1) * period
    t, y, xs, restarts = 0.0, y0, [], 0
    while True:
        sol = solve_ivp(
            mono.rhs_compiled,
            (t, t_eval[-1]),
            y,
            method="DOP853",
            rtol=rtol,
            atol=rtol * scale,
            t_eval=t_eval[t_eval > t] if restarts else t_eval,
            args=(pg, pc),
            events=events,
        )
        assert sol.success or sol.status == 1
        if len(sol.t):
            xs += [
                mono.outputs_compiled(ti, yi, pg, pc)[0]
                for ti, yi in zip(sol.t, sol.y.T, strict=True)
            ]
        if sol.status != 1:
            break
        t = min(te[0] for te in sol.t_events if len(te))
        y = next(
            ye[0]
            for te, ye in zip(sol.t_events, sol.y_events, strict=True)
            if len(te) and te[0] == t
        )
        restarts += 1
        for i, g in enumerate(events):  # an event at zero here may only cross back
            g.direction = 0.0
            if abs(g(t, y, pg, pc)) < 1e-9 * b:
                rate = gt.mesh_deflections(t, y, pg, i // 4)[2 + (i // 2) % 2]
                g.direction = -np.sign(rate)
    assert restarts > PERIODS  # the orbit changes contact every period
    return np.array(xs)


def _rk4_x(params, spp):
    return mono.simulate(params, periods=PERIODS, steps_per_period=spp, record_every=spp)["x"]


def _rk4_errors(params, ref, steps):
    return np.array([np.max(np.abs(_rk4_x(params, spp) - ref["x"])) for spp in steps])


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
    # DOP853 without restarts at the contact changes is the less accurate of the two here
    assert np.max(np.abs(run["x"] - ref["x"])) < 5e-6
    assert np.max(np.abs(run["x_dot"] - ref["x_dot"])) < 5e-6
    np.testing.assert_allclose(run["omega_sun"], ref["omega_sun"], rtol=1e-5)
    np.testing.assert_allclose(run["Q"], ref["Q"], rtol=1e-7)


def test_rk4_order_four_across_the_backlash():
    """The section's x converges at order 4 while every period changes contact, against a
    4096-steps-per-period run, which agrees with the restarted DOP853."""
    params = SystemParams()
    fine = _rk4_x(params, 4096)
    assert np.max(np.abs(fine - _dop853_restarted(params, 1e-12))) < 5e-8
    errors = _rk4_errors(params, {"x": fine}, [32, 64, 128, 256])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 3.5), orders
    assert np.mean(orders) == pytest.approx(4.0, abs=0.3), orders


def test_rk4_order_four_in_permanent_contact():
    params = SystemParams().replace(te_sun=0.3e-6, te_ring=0.3e-6, epsilon=0.03)
    ref = _dop853(params, 1e-12)
    assert ref["x"].max() < -1.0, "mesh must stay in contact for this check"
    errors = _rk4_errors(params, ref, [16, 32, 64])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 3.5), orders


def test_rk4_order_four_on_a_period_two_orbit_that_changes_contact():
    """The order study of docs/model.md (orchestration.studies.reference_order), shortened:
    Omega 1.3, zeta 0.05, a P2 orbit whose meshes separate every period."""
    from orchestration.studies.reference_order import section_errors

    params = SystemParams().replace(Omega=1.3, zeta=0.05)
    rows = section_errors(
        params, periods=5, transient=300, steps=(64, 128, 256), reference_steps=2048
    )
    errors = np.array([err for _, err in rows])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 3.5), orders
