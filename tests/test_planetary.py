"""Planetary-gear physics: Willis kinematics, static torque split, equal load sharing."""

import math

import numpy as np
import pytest

from prhts import SystemParams, solve_operating_point, system
from prhts import gear_train as gt
from prhts import monolithic as mono

# no mesh excitation and heavier mesh damping: the gear train settles onto its statics
STATIC = SystemParams().replace(epsilon=0.0, te_sun=0.0, te_ring=0.0, zeta=0.2)


def _forces(params, y, t):
    pg = params.gear.pack(*_ref_speeds(params))
    n = params.gear.n_planets
    return np.array([gt.mesh_forces(t, y, pg, i) for i in range(n)])


def _ref_speeds(params):
    op = solve_operating_point(params)
    return op.omega_carrier, op.omega_ring


def test_willis_at_operating_point():
    params = SystemParams()
    op = solve_operating_point(params)
    g = params.gear
    lhs = g.z_sun * op.omega_sun + g.z_ring * op.omega_ring
    assert lhs == pytest.approx((g.z_sun + g.z_ring) * op.omega_carrier, rel=1e-14)


def test_willis_holds_on_average_while_vibrating():
    params = SystemParams()  # period-1 mesh vibration of the default point
    g = params.gear
    run = mono.simulate(params, periods=200, steps_per_period=128)
    w_s, w_r, w_c = (np.mean(run[k][:-1]) for k in ("omega_sun", "omega_ring", "omega_carrier"))
    residual = g.z_sun * w_s + g.z_ring * w_r - (g.z_sun + g.z_ring) * w_c
    assert abs(residual) < 1e-3 * g.z_sun * w_s
    # instantaneous sun speed swings with the mesh vibration, mean does not
    assert np.ptp(run["omega_sun"]) > 1.0


def test_static_torque_split():
    params = STATIC
    op = solve_operating_point(params)
    g = params.gear
    r_bs, r_bp, r_br, r_c = g.base_radii()
    run = mono.simulate(params, periods=400, steps_per_period=64, record_every=64)
    f = _forces(params, run.y_final, run.t_final)
    sun_torque = f[:, 0].sum() * r_bs
    ring_torque = f[:, 1].sum() * r_br
    carrier_torque = (f[:, 0].sum() + f[:, 1].sum()) * math.cos(g.pressure_angle) * r_c
    assert sun_torque == pytest.approx(op.tau_sun, rel=1e-4)  # pump torque reaches the sun
    assert ring_torque / sun_torque == pytest.approx(g.ratio, rel=1e-4)  # T_r = k T_s
    assert carrier_torque / sun_torque == pytest.approx(1 + g.ratio, rel=1e-4)
    assert ring_torque == pytest.approx(
        -op.torque_load, rel=1e-4
    )  # mesh reaction balances the load


@pytest.mark.parametrize("base", [STATIC, SystemParams()], ids=["static", "excited"])
def test_equal_load_sharing_between_identical_planets(base):
    params = base
    pg, pc, y0 = mono.prepare(params)
    y0[gt.P1] += 8e-6  # planet 1 starts 8 um out of place: unequal sharing at first
    f0 = _forces(params, y0, 0.0)
    assert np.ptp(f0[:, 0]) > 0.1 * abs(f0[:, 0].mean())
    run = mono.simulate(params, periods=1500, steps_per_period=64, record_every=64, y0=y0)
    f = _forces(params, run.y_final, run.t_final)
    mean = f[:, 0].mean()
    assert np.ptp(f[:, 0]) < 1e-6 * abs(mean), f
    assert np.ptp(f[:, 1]) < 1e-6 * abs(f[:, 1].mean()), f


@pytest.mark.parametrize("pin_error", [12e-6, -5e-6])
def test_a_pin_position_error_shares_the_load_unequally_as_the_statics_say(pin_error):
    """One planet's pin out of place by delta (the optional asymmetry): in equilibrium
    F_sn - F/N = 2 k_e (e_pn - mean e_p), e_p0 = -delta cos(alpha), k_e = k_sp k_rp / (k_sp + k_rp)
    (docs/model.md); the total and each planet's sun/ring balance are unchanged."""
    params = STATIC.replace(pin_error=pin_error)
    g = params.gear
    n = g.n_planets
    run = mono.simulate(params, periods=400, steps_per_period=64, record_every=400 * 64)
    f = _forces(params, run.y_final, run.t_final)
    k_e = g.k_sp * g.k_rp / (g.k_sp + g.k_rp)
    offsets = np.array([-pin_error * math.cos(g.pressure_angle)] + [0.0] * (n - 1))
    expected = f[:, 0].mean() + 2.0 * k_e * (offsets - offsets.mean())
    np.testing.assert_allclose(f[:, 0], expected, rtol=1e-5)
    np.testing.assert_allclose(f[:, 1], f[:, 0], rtol=1e-5)  # each planet in balance
    op = solve_operating_point(params)
    r_bs = g.base_radii()[0]
    assert f[:, 0].sum() == pytest.approx(op.tau_sun / r_bs, rel=1e-4)  # the total is unchanged
    # and the imbalance is large: a few um move a tenth of a planet's load or more
    assert abs(f[0, 0] - f[1, 0]) > 0.1 * abs(f[:, 0].mean())


def test_planet_count_is_a_parameter():
    params = SystemParams().replace(
        n_planets=4, z_sun=20, z_planet=26, epsilon=0.0, te_sun=0.0, te_ring=0.0, zeta=0.2
    )
    op = solve_operating_point(params)
    run = mono.simulate(params, periods=300, steps_per_period=64, record_every=64)
    f = _forces(params, run.y_final, run.t_final)
    r_bs = params.gear.base_radii()[0]
    assert f.shape == (4, 2)
    np.testing.assert_allclose(f[:, 0], op.tau_sun / (4 * r_bs), rtol=1e-4)
    assert system.n_gear_states(mono.prepare(params)[0]) == 2 * 7 + 2
