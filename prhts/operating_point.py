"""Mean operating point of the PRHTS: the steady state the simulations start on.

Unknowns are the carrier (= engine) speed and the ring speed.  Willis gives the sun
(= pump) speed, the converter's static characteristic gives pump and turbine torque,
and two torque balances close the system:

* ring:     k T_p = T_L0 + c_L w_r            (the sun reaction k times over)
* carrier:  D (w_hi - w_c) - T_t = (1 + k) T_p  (engine plus turbine drive the carrier)

Plain Python (stdlib only); the FMUs take its result as start values.
"""

import math
from dataclasses import dataclass

from . import gear_train as gt
from . import torque_converter as tc
from .parameters import SystemParams

MAX_NEWTON = 100  # Newton iterations (4 to 6 needed for the parameter sets tried)
MAX_HALVINGS = 60  # step halvings per iteration: 2^-60 of a step is below rounding


@dataclass(frozen=True)
class OperatingPoint:
    """Steady operating point; speeds in rad/s, torques in N m, flow in m^3/s."""

    omega_carrier: float
    omega_ring: float
    omega_sun: float
    torque_pump: float  # absorbed by the pump (> 0)
    torque_turbine: float  # applied to the turbine by its shaft (< 0: it delivers)
    torque_stator: float
    torque_engine: float
    torque_load: float
    flow: float

    @property
    def speed_ratio(self) -> float:
        """Converter speed ratio turbine / pump."""
        return self.omega_carrier / self.omega_sun

    @property
    def torque_ratio(self) -> float:
        return -self.torque_turbine / self.torque_pump

    @property
    def tau_sun(self) -> float:
        """Torque the pump shaft applies to the sun, N m."""
        return -self.torque_pump

    @property
    def tau_input(self) -> float:
        """Torque the turbine shaft applies to the input shaft, N m."""
        return -self.torque_turbine


def _residual(params: SystemParams, w_c: float, w_r: float):
    g = params.gear
    k = g.ratio
    w_s = (1.0 + k) * w_c - k * w_r
    t_p, t_t, t_st, q = tc.static_characteristic(w_s, w_c, params.converter.pack())
    r_ring = k * t_p - (g.load_torque + g.load_damping * w_r)
    r_carrier = g.governor_gain * (g.omega_high_idle - w_c) - t_t - (1.0 + k) * t_p
    return r_ring, r_carrier, (w_s, t_p, t_t, t_st, q)


def solve_operating_point(params: SystemParams, tol: float = 1e-11) -> OperatingPoint:
    """Newton iteration (finite-difference Jacobian) on the two torque balances."""
    g = params.gear
    w_c = 0.9 * g.omega_high_idle
    w_r = 0.7 * w_c
    for _ in range(MAX_NEWTON):
        r1, r2, _info = _residual(params, w_c, w_r)
        h_c = 1e-6 * w_c
        h_r = 1e-6 * max(w_r, 1.0)
        a1, a2, _ = _residual(params, w_c + h_c, w_r)
        b1, b2, _ = _residual(params, w_c, w_r + h_r)
        j11, j21 = (a1 - r1) / h_c, (a2 - r2) / h_c
        j12, j22 = (b1 - r1) / h_r, (b2 - r2) / h_r
        det = j11 * j22 - j12 * j21
        if not (math.isfinite(det) and det != 0.0):
            raise ValueError(f"operating point: singular Newton Jacobian at w_c = {w_c} rad/s")
        dc = (-r1 * j22 + r2 * j12) / det
        dr = (-r2 * j11 + r1 * j21) / det
        if not (math.isfinite(dc) and math.isfinite(dr)):
            raise ValueError(f"operating point: non-finite Newton step at w_c = {w_c} rad/s")
        # keep the pump faster than the turbine (converter range) and the ring turning
        for _ in range(MAX_HALVINGS):
            nc, nr = w_c + dc, w_r + dr
            if nc > 0.0 and 0.0 <= nr < nc:
                break
            dc *= 0.5
            dr *= 0.5
        else:
            raise ValueError(
                f"operating point: no Newton step keeps the converter range after "
                f"{MAX_HALVINGS} halvings (w_c = {w_c} rad/s, w_r = {w_r} rad/s)"
            )
        w_c, w_r = nc, nr
        if abs(dc) <= tol * w_c and abs(dr) <= tol * max(w_r, 1.0):
            break
    else:
        raise ValueError(
            f"operating point: Newton iteration did not converge in {MAX_NEWTON} iterations"
        )
    r1, r2, (w_s, t_p, t_t, t_st, q) = _residual(params, w_c, w_r)
    if max(abs(r1), abs(r2)) > 1e-6 * t_p:
        raise ValueError(f"operating point: torque balance not met (residuals {r1}, {r2} N m)")
    return OperatingPoint(
        omega_carrier=w_c,
        omega_ring=w_r,
        omega_sun=w_s,
        torque_pump=t_p,
        torque_turbine=t_t,
        torque_stator=t_st,
        torque_engine=g.governor_gain * (g.omega_high_idle - w_c),
        torque_load=g.load_torque + g.load_damping * w_r,
        flow=q,
    )


def converter_static_state(p_tc, omega_pump: float, omega_turbine: float) -> list:
    """Torque-converter state in steady state at the given shaft-end speeds
    (``torque_converter.start_state``); ValueError if there is no steady flow."""
    y = [0.0] * tc.N_STATES
    code = tc.start_state(p_tc, omega_pump, omega_turbine, y)
    if code:
        raise ValueError(
            f"{tc.FLOW_FAILURES[code]} (pump {omega_pump} rad/s, turbine {omega_turbine} rad/s)"
        )
    return y


def initial_state(params: SystemParams, op: OperatingPoint = None):
    """Packed parameters and the monolithic state on the operating point.

    Returns (p_gear, p_converter, y0) with y0 = gear-train state followed by the
    torque-converter state.
    """
    op = op or solve_operating_point(params)
    pg = params.gear.pack(op.omega_carrier, op.omega_ring)
    pc = params.converter.pack()
    y_gear = gt.static_state(pg, op.tau_sun)
    y_conv = converter_static_state(pc, op.omega_sun, op.omega_carrier)
    if not all(math.isfinite(v) for v in y_gear + y_conv):
        raise ValueError("operating point: non-finite initial state")
    return pg, pc, y_gear + y_conv
