"""Torque-converter physics: static characteristic, clutch, capacity scaling."""

import numpy as np
import pytest

from prhts import TorqueConverterParams
from prhts import torque_converter as tc
from prhts.characteristic import static_characteristic
from prhts.plots import plot_converter_characteristic


def test_static_characteristic_of_a_loader_converter():
    c = static_characteristic()
    assert 2.3 < c.stall_torque_ratio < 2.8
    assert 0.80 < c.coupling_point < 0.87
    eta, at = c.peak_efficiency
    assert 0.80 < eta < 0.90 and 0.6 < at < 0.8
    held = c.speed_ratio < c.coupling_point - 1e-3
    assert np.all(np.diff(c.torque_ratio[held]) < 0), "torque ratio falls with speed ratio"
    # the stator carries the torque difference; beyond the coupling point it freewheels
    np.testing.assert_allclose(
        c.pump_torque * (c.torque_ratio - 1.0), c.stator_torque, rtol=1e-9, atol=1e-6
    )
    assert np.all(c.stator_torque[held] > 0)
    np.testing.assert_allclose(c.torque_ratio[~held], 1.0, atol=1e-9)
    assert np.all(np.diff(c.efficiency[~held]) > 0)  # fluid coupling: eta = speed ratio


def test_capacity_scales_with_speed_squared():
    p = TorqueConverterParams().pack()
    t1 = tc.static_characteristic(300.0, 150.0, p)
    t2 = tc.static_characteristic(600.0, 300.0, p)
    np.testing.assert_allclose(np.array(t2[:3]) / np.array(t1[:3]), 4.0, rtol=1e-9)
    assert t2[3] / t1[3] == pytest.approx(2.0, rel=1e-9)  # flow ~ speed


def _settle(omega_pump, omega_turbine, seconds=0.6, h=2e-4, y=None):
    # heavily damped shafts, so that the start-up shaft oscillation dies within the run:
    # the steady state does not depend on the shaft damping (the physical defaults damp
    # the 110 Hz pump-shaft mode by only ~2 %, which would need several seconds)
    p = TorqueConverterParams(c_pump_shaft=5.0, c_turbine_shaft=5.0).pack()
    y = np.array(y if y is not None else [omega_pump, omega_turbine, 0.0, 0.05, 0.0, 0.0])
    dy = np.empty(tc.N_STATES)
    f = lambda y: (tc.rhs(y, omega_pump, omega_turbine, p, dy), dy.copy())[1]  # noqa: E731
    for _ in range(int(seconds / h)):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y, p


def test_dynamic_model_settles_on_the_static_characteristic():
    y, p = _settle(420.0, 0.5 * 420.0)
    t_p, t_t, t_st, q = tc.static_characteristic(y[tc.N_P], y[tc.N_T], p)
    assert y[tc.N_ST] == 0.0  # clutch holds in the converter range
    assert y[tc.Q] == pytest.approx(q, rel=1e-6)
    assert p[tc.K_PS] * y[tc.PHI_P] == pytest.approx(t_p, rel=1e-5)


def test_stator_freewheels_beyond_the_coupling_point():
    y, p = _settle(420.0, 0.95 * 420.0, seconds=1.5)
    assert y[tc.N_ST] > 1.0  # the clutch released and the stator spins forward
    t_p, t_t, t_st, q = tc.static_characteristic(420.0, 0.95 * 420.0, p)
    assert t_st == 0.0 and y[tc.Q] == pytest.approx(q, rel=1e-5)
    h = tc.hydraulic_terms(y[tc.N_P], y[tc.N_T], y[tc.N_ST], y[tc.Q], p)
    assert -h[1] / h[0] == pytest.approx(1.0, abs=0.02)  # fluid coupling: TR -> 1


def test_characteristic_plot(tmp_path):
    path = plot_converter_characteristic(tmp_path / "tc.png")
    assert path.stat().st_size > 10_000


# --- the converter FMU's step off its operating point (fmu_ode.advance, compiled) ---


def _off_operating_point(scale_pump, scale_turbine):
    import numba

    from prhts import fmu_ode
    from prhts.operating_point import solve_operating_point
    from prhts.parameters import SystemParams

    sp = SystemParams()
    op = solve_operating_point(sp)
    p = np.array(sp.converter.pack(), float)
    y0 = np.zeros(tc.N_STATES + fmu_ode.N_PORTS)
    tc.start_state(p, op.omega_sun, op.omega_carrier, y0)
    u0 = np.array([op.omega_sun, 0.0, 0.0, op.omega_carrier, 0.0, 0.0])
    h_max = fmu_ode.max_step(fmu_ode.TORQUE_CONVERTER, 0.0, y0, u0, p, np.zeros((10, y0.size)))
    # the inputs jump away from the start state's speeds and stay there
    u = np.array([op.omega_sun * scale_pump, 0, 0, op.omega_carrier * scale_turbine, 0, 0])

    @numba.njit
    def run(y, h, n, work, out):
        t = 0.0
        for _ in range(n):
            code = fmu_ode.advance(fmu_ode.TORQUE_CONVERTER, t, y, h, 8, h_max, u, p, work)
            if code != 0:
                return code
            t += h
        fmu_ode.outputs(fmu_ode.TORQUE_CONVERTER, t, y, u, p, out, work[0])
        return 0

    def end(host_step, stop=0.05):
        out = np.zeros(len(fmu_ode.OUTPUTS[fmu_ode.TORQUE_CONVERTER]))
        y = y0.copy()
        assert run(y, host_step, round(stop / host_step), np.zeros((10, y.size)), out) == 0
        return out, y

    return end


@pytest.mark.parametrize("scale_pump, scale_turbine", [(0.5, 1.0), (1.0, 3.0)])
def test_converter_off_its_operating_point_at_any_host_step(scale_pump, scale_turbine):
    """Inputs held at other speeds (pump halved: the clutch releases the stator; turbine
    tripled: the flow stops and stays at rest, held by its losses): every host step from
    1e-5 s to one step of 0.05 s gives the 1 us answer to 1e-3 of each output's value
    (measured: 1.6e-4 at most).  Before the clutch's switches and the flow's rest were
    located and the converter's step bound was an accuracy bound, they were off by up to
    4 % (pump halved) and 160 % (turbine tripled)."""
    end = _off_operating_point(scale_pump, scale_turbine)
    fine, y_fine = end(1e-6)
    if scale_turbine > 1.0:
        assert y_fine[tc.Q] == 0.0  # at rest exactly, not chattering about 0
    scale = np.maximum(np.abs(fine), 1e-9)
    for host_step in (1e-5, 1e-4, 1e-3, 1e-2, 0.05):
        out, _ = end(host_step)
        assert np.max(np.abs(out - fine) / scale) < 1e-3, host_step


def test_a_flow_at_rest_stays_at_rest_while_its_losses_hold_it():
    """At Q = 0 the loss term is a reaction within [-loss, loss] (dry friction): a head the
    losses can hold leaves the flow at rest (dQ = 0, no hydraulic torque, the stator
    coasting); a head beyond them starts it, the way the head drives it."""
    p = TorqueConverterParams().pack()
    n_p = 400.0
    # pump well ahead of the turbine: the head beats the losses, the flow starts forward
    *_, dq, t_st, a_free, margin = tc.motion(n_p, 0.3 * n_p, 0.0, 0.0, 0.0, 0.0, p)
    assert margin > 0.0 and dq > 0.0
    # turbine ahead (overrun): somewhere in between the losses hold the flow at rest
    held = []
    for ratio in np.linspace(1.0, 3.0, 41):
        dn_p, dn_t, dn_st, dq, t_st, a_free, margin = tc.motion(
            n_p, ratio * n_p, 10.0, 0.0, 5.0, -7.0, p
        )
        if margin <= 0.0:
            held.append(ratio)
            assert (dq, dn_st, t_st) == (0.0, 0.0, 0.0)
            assert dn_p == 5.0 / p[tc.J_P] and dn_t == -7.0 / p[tc.J_T]  # shafts only
        else:
            assert dq != 0.0
    assert held, "the losses never hold the flow at rest in overrun"
