"""Hrovat–Tobler torque converter (paper eq. 4–10) with compliant pump and turbine shafts.

Plain Python (``math`` only): the TorqueConverter FMU carries this file, and numba
compiles it for the monolithic reference.  Every function takes the packed parameter
vector ``p`` built by :func:`prhts.parameters.TorqueConverterParams.pack`.

State ``y`` (SI units)::

    y[N_P]   pump speed n_p            rad/s
    y[N_T]   turbine speed n_t         rad/s
    y[N_ST]  stator speed n_st         rad/s   (0 while the one-way clutch holds it)
    y[Q]     torus flow Q              m^3/s
    y[PHI_P] pump-shaft twist          rad     theta_sun - theta_pump
    y[PHI_T] turbine-shaft twist       rad     theta_carrier - theta_turbine

Torque signs: ``T_p`` and ``T_t`` act *on* the pump and turbine (positive along their
rotation).  The FMU outputs the reactions on the gear train, ``tau_pump = -T_p`` on the
sun and ``tau_turbine = -T_t`` on the carrier / input shaft.
"""

import math

from . import roots
from ._kernel import kernel

# state layout
N_P = 0
N_T = 1
N_ST = 2
Q = 3
PHI_P = 4
PHI_T = 5
N_STATES = 6

# packed parameter layout (see TorqueConverterParams.pack)
J_P = 0
J_T = 1
J_ST = 2
RHO = 3
R_P = 4
R_T = 5
R_ST = 6
TA_P = 7  # tan of blade exit angles
TA_T = 8
TA_ST = 9
TB_P = 10  # tan of blade inlet angles
TB_T = 11
TB_ST = 12
AREA = 13
L_F = 14
S_P = 15
S_T = 16
S_ST = 17
C_SH = 18
C_F = 19
K_PS = 20
C_PS = 21
K_TS = 22
C_TS = 23
N_PARAMS = 24

MAX_BRACKET = 200  # doublings of the flow bracket in flow (2^200: any finite head)
# flow's codes (negative: a flow is positive)
NOT_PUMPING = -1.0  # needs pump speed > turbine speed >= 0
NO_BOUND = -2.0  # no upper bound on Q within MAX_BRACKET doublings
NO_RANGE = -3.0  # no flow range to search
FLOW_FAILURES = {
    NOT_PUMPING: "steady flow needs pump speed > turbine speed >= 0",
    NO_BOUND: f"steady flow: no upper bound on Q found in {MAX_BRACKET} doublings",
    NO_RANGE: "steady flow: no flow range to search",
}
# fastest_rate's scratch rows: two states, two derivatives, the Jacobian's rows
RATE_ROWS = 4 + N_STATES


@kernel
def loss_pressure(n_p, n_t, n_st, q, p):
    """Shock (eq. 9) plus friction (eq. 10) pressure loss of the torus flow, Pa (>= 0)."""
    v = q / p[AREA]
    a = p[R_ST] * (n_st - n_p) + v * (p[TA_ST] - p[TB_P])
    b = p[R_P] * (n_p - n_t) + v * (p[TA_P] - p[TB_T])
    c = p[R_T] * (n_t - n_st) + v * (p[TA_T] - p[TB_ST])
    shock = 0.5 * p[RHO] * p[C_SH] * (a * a + b * b + c * c)
    tan_sq = p[TA_P] * p[TA_P] + p[TA_T] * p[TA_T] + p[TA_ST] * p[TA_ST]
    friction = 0.5 * p[RHO] * p[C_F] * v * v * (3.0 + tan_sq)
    return shock + friction


@kernel
def hydraulic_terms(n_p, n_t, n_st, q, p):
    """Right-hand sides of eq. 4-7 without the shaft torques.

    Returns (h_p, h_t, h_st, h_q): angular-momentum flux torques on pump, turbine and
    stator (N m) and the torus pressure balance (Pa).  The loss term carries the sign
    of Q so that Q * loss is always dissipated.
    """
    rho = p[RHO]
    v = q / p[AREA]
    sp = n_p * p[R_P] * p[R_P] + p[R_P] * v * p[TA_P]  # swirl leaving the pump
    st = n_t * p[R_T] * p[R_T] + p[R_T] * v * p[TA_T]  # swirl leaving the turbine
    ss = n_st * p[R_ST] * p[R_ST] + p[R_ST] * v * p[TA_ST]  # swirl leaving the stator
    h_p = -rho * (sp - ss) * q
    h_t = -rho * (st - sp) * q
    h_st = -rho * (ss - st) * q
    rp2 = p[R_P] * p[R_P]
    rt2 = p[R_T] * p[R_T]
    rs2 = p[R_ST] * p[R_ST]
    head = rho * (
        rp2 * n_p * n_p
        + rt2 * n_t * n_t
        + rs2 * n_st * n_st
        - rs2 * n_p * n_st
        - rp2 * n_t * n_p
        - rt2 * n_st * n_t
    )
    head += (
        rho
        * v
        * (
            n_p * (p[R_P] * p[TA_P] - p[R_ST] * p[TA_ST])
            + n_t * (p[R_T] * p[TA_T] - p[R_P] * p[TA_P])
            + n_st * (p[R_ST] * p[TA_ST] - p[R_T] * p[TA_T])
        )
    )
    h_q = head - math.copysign(1.0, q) * loss_pressure(n_p, n_t, n_st, q, p)
    return h_p, h_t, h_st, h_q


@kernel
def shaft_torques_at(y, o, omega_pump, omega_turbine, p):
    """Torques (N m) that the pump shaft and the turbine shaft apply to pump and turbine.

    The converter state is ``y[o:o + N_STATES]`` (an offset, not a slice: no array
    views in the compiled hot loop).  ``omega_pump`` is the speed of the gear-train end
    of the pump shaft (the sun), ``omega_turbine`` that of the turbine shaft (the
    carrier / input shaft).
    """
    t_p = p[K_PS] * y[o + PHI_P] + p[C_PS] * (omega_pump - y[o + N_P])
    t_t = p[K_TS] * y[o + PHI_T] + p[C_TS] * (omega_turbine - y[o + N_T])
    return t_p, t_t


@kernel
def shaft_torques(y, omega_pump, omega_turbine, p):
    """:func:`shaft_torques_at` of a converter state ``y`` of its own."""
    return shaft_torques_at(y, 0, omega_pump, omega_turbine, p)


@kernel
def fluid_masses(p):
    """The fluid's inertia couplings rho S_p, rho S_t, rho S_st and its own rho L_f / A."""
    rho = p[RHO]
    return rho * p[S_P], rho * p[S_T], rho * p[S_ST], rho * p[L_F] / p[AREA]


@kernel
def holds(n_st, a_free):
    """Whether the one-way clutch holds the stator: at rest (or behind it) and driven
    backwards, ``a_free`` being the acceleration the free stator would have."""
    return n_st <= 0.0 and a_free < 0.0


@kernel
def motion(n_p, n_t, n_st, q, t_p, t_t, p):
    """:func:`accelerations` and what the integrator's events judge: (dn_p, dn_t, dn_st,
    dQ, T_st, a_free, margin), a_free the acceleration of the stator if it were free,
    margin (flow at rest only, else 0) how far the head is from starting the flow (> 0:
    it starts)."""
    m_p, m_t, m_s, m_q = fluid_masses(p)
    h_p, h_t, h_st, h_q = hydraulic_terms(n_p, n_t, n_st, q, p)
    r_p = h_p + t_p
    r_t = h_t + t_t
    margin = 0.0
    if q == 0.0:
        # the flow at rest: its loss acts as dry friction, a reaction anywhere in
        # [-loss, loss] (h_p, h_t, h_st vanish with Q); the h_q that keeps dQ = 0 is x
        loss = loss_pressure(n_p, n_t, n_st, 0.0, p)
        head = h_q + math.copysign(1.0, q) * loss
        x = m_p * r_p / p[J_P] + m_t * r_t / p[J_T]
        margin = abs(head - x) - loss
        if not margin > 0.0:  # it stays at rest, and so does the stator
            return r_p / p[J_P], r_t / p[J_T], 0.0, 0.0, 0.0, 0.0, margin
        h_q = head - math.copysign(loss, head - x)  # it starts the way the head drives it
    # free stator first
    num = h_q - m_p * r_p / p[J_P] - m_t * r_t / p[J_T] - m_s * h_st / p[J_ST]
    den = m_q - m_p * m_p / p[J_P] - m_t * m_t / p[J_T] - m_s * m_s / p[J_ST]
    dq = num / den
    dn_st = (h_st - m_s * dq) / p[J_ST]
    a_free = dn_st
    t_st = 0.0
    if holds(n_st, dn_st):  # clutch engages
        num = h_q - m_p * r_p / p[J_P] - m_t * r_t / p[J_T]
        den = m_q - m_p * m_p / p[J_P] - m_t * m_t / p[J_T]
        dq = num / den
        dn_st = 0.0
        t_st = m_s * dq - h_st
    dn_p = (r_p - m_p * dq) / p[J_P]
    dn_t = (r_t - m_t * dq) / p[J_T]
    return dn_p, dn_t, dn_st, dq, t_st, a_free, margin


@kernel
def accelerations(n_p, n_t, n_st, q, t_p, t_t, p):
    """Solve the coupled inertia system of eq. 4-7 for (dn_p, dn_t, dn_st, dQ, T_st).

    The mass matrix is an arrowhead: impeller inertias on the diagonal, the fluid
    coupling rho*S_i in the last row and column.  The stator sits on a one-way clutch:
    it is held (dn_st = 0, reaction torque T_st >= 0 from the housing) whenever it is
    at rest and the fluid would drive it backwards; otherwise it spins freely.  A flow
    at rest (Q = 0, where the loss term's sign jumps) stays at rest while the losses
    can hold it against the head, as dry friction does (the Filippov solution of the
    jump; ``docs/model.md``); otherwise it starts the way the head drives it.
    """
    dn_p, dn_t, dn_st, dq, t_st, a_free, margin = motion(n_p, n_t, n_st, q, t_p, t_t, p)
    return dn_p, dn_t, dn_st, dq, t_st


@kernel
def rhs_at(y, o, omega_pump, omega_turbine, p, dy, od):
    """Time derivative of the converter state ``y[o:]`` into ``dy[od:]``.

    Returns the stator torque (N m).
    """
    t_p, t_t = shaft_torques_at(y, o, omega_pump, omega_turbine, p)
    n_p = y[o + N_P]
    n_t = y[o + N_T]
    dn_p, dn_t, dn_st, dq, t_st = accelerations(n_p, n_t, y[o + N_ST], y[o + Q], t_p, t_t, p)
    dy[od + N_P] = dn_p
    dy[od + N_T] = dn_t
    dy[od + N_ST] = dn_st
    dy[od + Q] = dq
    dy[od + PHI_P] = omega_pump - n_p
    dy[od + PHI_T] = omega_turbine - n_t
    return t_st


@kernel
def rhs(y, omega_pump, omega_turbine, p, dy):
    """Time derivative of the torque-converter state; returns the stator torque (N m)."""
    return rhs_at(y, 0, omega_pump, omega_turbine, p, dy, 0)


@kernel
def indicators_at(y, o, omega_pump, omega_turbine, p):
    """The converter state ``y[o:]``'s event indicators (``prhts.integrator``): (n_st,
    a_free) for :func:`clutch_switch`, (Q, its rate) for :func:`flow_switch`, the rate
    being dQ/dt while it flows and the margin of :func:`motion` while it is at rest."""
    t_p, t_t = shaft_torques_at(y, o, omega_pump, omega_turbine, p)
    n_st = y[o + N_ST]
    q = y[o + Q]
    dn_p, dn_t, dn_st, dq, t_st, a_free, margin = motion(
        y[o + N_P], y[o + N_T], n_st, q, t_p, t_t, p
    )
    if q == 0.0:
        return n_st, a_free, q, margin
    return n_st, a_free, q, dq


@kernel
def clutch_switch(n0, a0, n1, a1, h):
    """Earliest fraction s in (MIN_FRACTION, 1] of a step of length h at which the one-way
    clutch engages or releases, from the stator's speed n and free acceleration a at the
    step's start (0) and end (1) (:func:`indicators_at`); NO_CROSSING if it holds, or
    runs free, at both ends.

    A free stator coming to rest: the root of the cubic Hermite interpolant of n_st (its
    rates a0, a1 known at both ends, as for a mesh's deflection); the fluid's torque on a
    stator at rest changing sign: the secant root of a_free (the located step's cuts
    repeat it, so it converges as a secant iteration).
    """
    if n0 > 0.0 and n1 <= 0.0:  # (whatever a1: the clutch catches a stator coming to rest)
        s = roots.first_root(n0, h * a0, n1, h * a1, roots.MIN_FRACTION)
        if s == roots.NO_CROSSING:  # (round-off at a tangency) the secant of n_st
            s = n0 / (n0 - n1)
    elif holds(n0, a0) == holds(n1, a1) or a0 == a1:
        return roots.NO_CROSSING
    else:
        s = a0 / (a0 - a1)
    if not s > roots.MIN_FRACTION:  # the switch this step was just cut at
        return roots.NO_CROSSING
    return min(s, 1.0)


# the share of the way to rest that a cut aims at (see flow_switch), and how close to rest,
# as a fraction of the step, a flow heading for it is taken to be at rest (an error of that
# fraction of the flow's change over one step: four cuts reach it from anywhere in a step)
FLOW_AIM = 0.95
FLOW_REST = 1e-5


@kernel
def flow_switch(q0, r0, q1, r1, h, step):
    """(s, at_rest): the earliest fraction s in (MIN_FRACTION, 1] of a step of length h
    at which the torus flow reaches rest or starts from rest, from Q and its rate r at
    the step's start (0) and end (1) (:func:`indicators_at`), NO_CROSSING if neither, 0
    if it is at rest at the start already (within FLOW_REST of the whole ``step`` the
    located step is taking, of which h is what is left); and whether Q is 0 at s (the
    integrator sets it so; :func:`motion` then decides if it stays).

    Where the flow meets rest it may stay there (sliding on the loss term's jump), and a
    step across it then ends wherever its last stages, on the far side, threw it: so a
    flow heading for rest is cut short of it, at FLOW_AIM of the way (the earlier of what
    its rate at the start predicts and, if it crossed, the cubic Hermite root of Q), each
    stage on its own side, and again from there (the located step's cuts: a twentieth of
    the time to rest is left after each), until rest is within FLOW_REST of the step.
    """
    if q0 != 0.0:
        crossed = q1 == 0.0 or (q1 < 0.0) != (q0 < 0.0)
        heading = (r0 < 0.0) != (q0 < 0.0)
        s = roots.NO_CROSSING
        if heading and abs(q0) <= abs(h * r0):
            s = -q0 / (h * r0)
        if crossed:
            root = roots.first_root(q0, h * r0, q1, h * r1, 0.0)
            if root == roots.NO_CROSSING:  # (round-off at a tangency) the secant of Q
                root = q0 / (q0 - q1)
            s = min(s, root)
        if s == roots.NO_CROSSING:
            return s, False
        if not s * h > FLOW_REST * step:
            return 0.0, True
        return FLOW_AIM * s, False
    if q1 == 0.0 and (r0 > 0.0) != (r1 > 0.0):
        s = r0 / (r0 - r1)  # the head overcomes the losses: the secant of the margin
        if s > roots.MIN_FRACTION:
            return min(s, 1.0), False
    return roots.NO_CROSSING, False


@kernel
def dissipation_at(y, o, omega_pump, omega_turbine, p):
    """Power (W, >= 0) dissipated by the torus-flow losses and the two shaft dampers."""
    q = y[o + Q]
    hydraulic = abs(q) * loss_pressure(y[o + N_P], y[o + N_T], y[o + N_ST], q, p)
    wp = omega_pump - y[o + N_P]
    wt = omega_turbine - y[o + N_T]
    return hydraulic + p[C_PS] * wp * wp + p[C_TS] * wt * wt


@kernel
def dissipation(y, omega_pump, omega_turbine, p):
    """:func:`dissipation_at` of a converter state ``y`` of its own."""
    return dissipation_at(y, 0, omega_pump, omega_turbine, p)


@kernel
def stored_energy_at(y, o, p):
    """Kinetic energy of impellers and torus fluid plus shaft strain energy, J."""
    rho = p[RHO]
    n_p = y[o + N_P]
    n_t = y[o + N_T]
    n_st = y[o + N_ST]
    q = y[o + Q]
    phi_p = y[o + PHI_P]
    phi_t = y[o + PHI_T]
    kinetic = 0.5 * (p[J_P] * n_p * n_p + p[J_T] * n_t * n_t + p[J_ST] * n_st * n_st)
    kinetic += rho * q * (p[S_P] * n_p + p[S_T] * n_t + p[S_ST] * n_st)
    kinetic += 0.5 * rho * p[L_F] / p[AREA] * q * q
    strain = 0.5 * (p[K_PS] * phi_p * phi_p + p[K_TS] * phi_t * phi_t)
    return kinetic + strain


@kernel
def stored_energy(y, p):
    """:func:`stored_energy_at` of a converter state ``y`` of its own."""
    return stored_energy_at(y, 0, p)


def steady_flow(n_p: float, n_t: float, p, n_st: float = 0.0) -> float:
    """Torus flow Q (m^3/s) in steady state at pump, turbine and stator speeds
    (:func:`flow`); ValueError if there is none."""
    q = flow(n_p, n_t, n_st, p)
    if q < 0.0:
        raise ValueError(f"{FLOW_FAILURES[q]} (pump {n_p} rad/s, turbine {n_t} rad/s)")
    return q


def static_characteristic(n_p: float, n_t: float, p):
    """Steady torques at pump / turbine speeds: (T_p, T_t, T_st, Q) (:func:`characteristic`).

    T_p > 0 is absorbed by the pump, T_t < 0 is delivered by the turbine, T_st >= 0 is
    the stator reaction; T_p + T_t + T_st = 0.  In the converter range the one-way
    clutch holds the stator; beyond the coupling point the held stator would need a
    negative reaction, so it freewheels at the speed where the fluid exerts no torque
    on it (T_st = 0, torque ratio 1).  ValueError if there is no steady flow.
    """
    t_p, t_t, t_st, q = characteristic(n_p, n_t, p)
    if q < 0.0:
        raise ValueError(f"{FLOW_FAILURES[q]} (pump {n_p} rad/s, turbine {n_t} rad/s)")
    return t_p, t_t, t_st, q


@kernel
def flow(n_p, n_t, n_st, p):
    """Torus flow Q (m^3/s) in steady state at pump, turbine and stator speeds, or one
    of the FLOW_FAILURES codes (negative).

    Solves h_q(Q) = 0 by bisection on Q in (0, Q_max]: the head is positive at Q -> 0+
    while the pump runs faster than the turbine, and the quadratic losses win at large Q.
    """
    if not n_p > n_t >= 0.0:
        return NOT_PUMPING
    lo = 1e-12
    hi = p[AREA] * p[R_P] * n_p  # flow velocity of the pump tip speed: far beyond
    bounded = False
    for _ in range(MAX_BRACKET):
        if not hydraulic_terms(n_p, n_t, n_st, hi, p)[3] > 0.0:
            bounded = True
            break
        hi *= 2.0
    if not bounded:
        return NO_BOUND
    if not (hi > lo and math.isfinite(hi)):
        return NO_RANGE
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if hydraulic_terms(n_p, n_t, n_st, mid, p)[3] > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


@kernel
def characteristic(n_p, n_t, p):
    """Steady torques at pump / turbine speeds: (T_p, T_t, T_st, Q), Q a FLOW_FAILURES
    code (and the torques NaN) if there is no steady flow (:func:`static_characteristic`)."""
    q = flow(n_p, n_t, 0.0, p)
    if q < 0.0:
        return math.nan, math.nan, math.nan, q
    h_p, h_t, h_st, _ = hydraulic_terms(n_p, n_t, 0.0, q, p)
    if -h_st < 0.0:  # clutch releases: find the stator speed with zero fluid torque
        lo = 0.0
        hi = n_p
        for _ in range(200):
            n_st = 0.5 * (lo + hi)
            q = flow(n_p, n_t, n_st, p)
            if q < 0.0:
                return math.nan, math.nan, math.nan, q
            h_p, h_t, h_st, _ = hydraulic_terms(n_p, n_t, n_st, q, p)
            if h_st > 0.0:  # fluid still drives the stator forward
                lo = n_st
            else:
                hi = n_st
            if hi - lo <= 1e-13 * n_p:
                break
        return -h_p, -h_t, 0.0, q
    return -h_p, -h_t, -h_st, q


@kernel
def start_state(p, omega_pump, omega_turbine, y):
    """The converter state in steady state at the given shaft-end speeds into ``y`` (its
    first N_STATES entries; the rest are zeroed); returns 0, or the FLOW_FAILURES
    code of the steady flow."""
    t_p, t_t, t_st, q = characteristic(omega_pump, omega_turbine, p)
    if q < 0.0:
        return q
    for j in range(len(y)):
        y[j] = 0.0
    y[N_P] = omega_pump
    y[N_T] = omega_turbine
    y[N_ST] = 0.0
    y[Q] = q
    y[PHI_P] = t_p / p[K_PS]
    y[PHI_T] = t_t / p[K_TS]
    return 0.0


@kernel
def _kept(col, skip, skip_2):
    """The state index of column ``col`` of the Jacobian without states ``skip`` and
    ``skip_2`` (each -1: none; skip < skip_2)."""
    j = col
    if skip >= 0 and j >= skip:
        j += 1
    if skip_2 >= 0 and j >= skip_2:
        j += 1
    return j


@kernel
def fastest_rate(y, omega_pump, omega_turbine, p, work):
    """An upper bound (1/s) of |lambda| over the eigenvalues of the converter's Jacobian
    at state ``y`` and the given shaft speeds: what bounds an explicit integrator's step
    (``fmu_ode.max_step``).  ``work``: RATE_ROWS rows of at least N_STATES entries of
    scratch (the integrator's work rows).

    The Jacobian comes from central differences of :func:`rhs_at`; its eigenvalues are
    bounded by the max-row-sum norm of any diagonal similarity of it, here the one that
    balances its rows and columns (Osborne's iteration, as LAPACK's gebal), which brings
    that norm close to the spectral radius (exact for a lone shaft mode).  The stator is
    left out while its one-way clutch holds it (a constraint, not a degree of freedom).
    """
    ns = N_STATES
    yp = work[0]  # the two perturbed states, their derivatives; the Jacobian's rows below
    ym = work[1]
    up = work[2]
    dn = work[3]
    a = 4
    skip = N_ST if y[N_ST] <= 0.0 else -1
    # a flow at rest is held by its losses, as the stator by its clutch (the jump there
    # has no derivative); a flowing one is perturbed within its sign
    skip_q = Q if y[Q] == 0.0 else -1
    n = ns - (1 if skip >= 0 else 0) - (1 if skip_q >= 0 else 0)
    for col in range(n):
        j = _kept(col, skip, skip_q)
        step = 1e-6 * max(abs(y[j]), 1e-3)
        if j == Q:
            step = min(step, 0.5 * abs(y[j]))
        for i in range(ns):
            yp[i] = y[i]
            ym[i] = y[i]
        yp[j] += step
        ym[j] -= step
        rhs_at(yp, 0, omega_pump, omega_turbine, p, up, 0)
        rhs_at(ym, 0, omega_pump, omega_turbine, p, dn, 0)
        for row in range(n):
            i = _kept(row, skip, skip_q)
            work[a + row][col] = (up[i] - dn[i]) / (2.0 * step)
    for _ in range(50):
        for i in range(n):
            r = 0.0
            c = 0.0
            for j in range(n):
                if j != i:
                    r += abs(work[a + i][j])
                    c += abs(work[a + j][i])
            if r > 0.0 and c > 0.0:
                f = math.sqrt(r / c)
                for j in range(n):
                    work[a + i][j] /= f
                    work[a + j][i] *= f
    best = 0.0
    for i in range(n):
        total = 0.0
        for j in range(n):
            total += abs(work[a + i][j])
        if i == 0 or total > best:
            best = total
    return best
