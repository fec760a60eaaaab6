"""Purely torsional planetary gear train (paper eq. 1-3, after Lin & Parker 1999).

Plain Python (``math`` only): the PlanetaryGearTrain FMU carries this file and numba
compiles it for the monolithic reference.  ``p`` is the packed parameter vector built
by :func:`prhts.parameters.GearTrainParams.pack`.

Coordinates are Lin & Parker's translational displacements along the lines of action,
``u = r_b * theta`` (carrier: ``u_c = r_c * theta_c``; planets: ``u_n = r_bp * theta_n``
with ``theta_n`` the planet's absolute rotation about its own axis, which is what makes a
rigid rotation of the whole set deflect no mesh).  They are integrated as deviations ``q = u - v_ref * t`` from a rigid
rotation at the reference speeds, which deflects no mesh, so the states stay bounded
and integration tolerances mean something.  With ``n = 3 + N``::

    y[0:n]      q   of carrier, ring, sun, planet 1..N       m
    y[n:2n]     du/dt (absolute) of the same                 m/s
    y[2n]       engine (flywheel) speed omega_e              rad/s
    y[2n+1]     engine damper twist theta_e - theta_c        rad

Mesh deflections (paper eq. 2-3), sign convention of the paper::

    delta_sn = u_s - u_c cos(alpha) + u_n + e_s(t)
    delta_rn = u_r - u_c cos(alpha) - u_n + e_r(t)

Mesh force ``F = k(t) f(delta) + c d(delta)/dt`` with the backlash dead zone ``f``.

Excitation: the mesh clock ``w_m t`` is evaluated once per right-hand side
(:func:`mesh_clock`, the only trigonometric calls); each planet's sun and ring mesh
angles follow by angle addition with the packed cos/sin of its phase offset (mesh
phasing from the tooth counts, Parker & Lin 2004), and the stiffness harmonics by the
Chebyshev recurrence (:func:`planet_excitation`).
"""

import math

from ._kernel import kernel

# coordinate indices inside each block of n = 3 + N
C = 0
R = 1
S = 2
P1 = 3

# packed parameter layout (see GearTrainParams.pack)
N_PLANETS = 0
COS_A = 1
R_C = 2
R_BS = 3
R_BP = 4
R_BR = 5
M_C = 6  # equivalent masses, kg (carrier includes the orbiting planets)
M_R = 7
M_S = 8
M_P = 9
K_SP = 10
K_RP = 11
EPS = 12
BACKLASH = 13
E_S = 14
E_R = 15
PHI_R = 16
OMEGA_M = 17
OMEGA_N = 18
C_S = 19
C_R = 20
J_E = 21
D_GOV = 22
W_HI = 23
K_D = 24
C_D = 25
T_L0 = 26
C_L = 27
V_C = 28  # reference velocities, m/s
V_R = 29
V_S = 30
V_P = 31
CLEARANCE_DAMPING = 32  # fraction of the mesh damping that acts while the teeth are apart
HARMONICS = 33  # number of stiffness harmonics H (1 = the pure cosine of the paper)
MAX_HARMONICS = 8
KH_S = 34  # stiffness harmonic amplitudes of the sun meshes, N/m (MAX_HARMONICS slots)
KH_R = KH_S + MAX_HARMONICS  # the same for the ring meshes
# per planet, PLANET_SLOTS entries from PHASES + PLANET_SLOTS n: cos, sin of its sun and ring
# mesh phase offsets, then the static offset of both its mesh deflections (m; a pin error)
PHASES = KH_R + MAX_HARMONICS
PLANET_SLOTS = 5
N_PARAMS = PHASES  # length of the fixed head; the packed vector has n_params(N) entries


def n_params(n_planets: int) -> int:
    """Length of the packed gear-train parameter vector for ``n_planets`` planets."""
    return PHASES + PLANET_SLOTS * n_planets


def n_states(n_planets: int) -> int:
    """Length of the gear-train state vector for ``n_planets`` planets."""
    return 2 * (3 + n_planets) + 2


@kernel
def dead_zone(delta, b):
    """Backlash nonlinearity: zero inside the clearance |delta| <= b."""
    if delta > b:
        return delta - b
    if delta < -b:
        return delta + b
    return 0.0


@kernel
def mesh_clock(t, p):
    """cos and sin of the mesh angle w_m t: computed once per right-hand side."""
    a = p[OMEGA_M] * t
    return math.cos(a), math.sin(a)


@kernel
def planet_excitation(c, s, p, n):
    """Mesh stiffness and static transmission error of the sun and ring meshes of planet n.

    ``c, s`` are cos and sin of the mesh angle w_m t (:func:`mesh_clock`).  Returns
    (k_s, k_r, e_s, e_r, de_s, de_r, dk_s, dk_r): stiffness k = k_m + sum_h a_h cos(h theta),
    error e = e_a cos(theta) and their time derivatives, at the mesh angles
    theta_s = w_m t + psi_sn and theta_r = w_m t + phi_r + psi_rn of this planet.
    """
    w = p[OMEGA_M]
    cs, ss, cr, sr = mesh_angles(c, s, p, n)
    # both stiffness waves k = k_m + sum_h a_h cos(h theta) in one loop: the harmonics come
    # from the angle-addition recurrence (no further trigonometric calls), and a loop here
    # rather than a helper called twice keeps the hot path free of calls numba cannot inline
    k_s = p[K_SP] + p[KH_S] * cs
    dks = -p[KH_S] * ss
    k_r = p[K_RP] + p[KH_R] * cr
    dkr = -p[KH_R] * sr
    chs, shs, chr_, shr = cs, ss, cr, sr
    for h in range(2, int(p[HARMONICS]) + 1):
        chs, shs = chs * cs - shs * ss, shs * cs + chs * ss
        chr_, shr = chr_ * cr - shr * sr, shr * cr + chr_ * sr
        a_s = p[KH_S + h - 1]
        a_r = p[KH_R + h - 1]
        k_s += a_s * chs
        dks -= h * a_s * shs
        k_r += a_r * chr_
        dkr -= h * a_r * shr
    e_s, e_r, de_s, de_r = transmission_errors(cs, ss, cr, sr, p, n)
    return k_s, k_r, e_s, e_r, de_s, de_r, w * dks, w * dkr


@kernel
def mesh_angles(c, s, p, n):
    """cos and sin of planet n's sun and ring mesh angles, theta_s = w_m t + psi_sn and
    theta_r = w_m t + phi_r + psi_rn, from the mesh clock ``c, s`` by angle addition with
    the packed cos and sin of the offsets: (cos theta_s, sin theta_s, cos theta_r, sin theta_r)."""
    j = PHASES + PLANET_SLOTS * n
    return (
        c * p[j] - s * p[j + 1],
        s * p[j] + c * p[j + 1],
        c * p[j + 2] - s * p[j + 3],
        s * p[j + 2] + c * p[j + 3],
    )


@kernel
def transmission_errors(cs, ss, cr, sr, p, n):
    """Static transmission error e = e_a cos(theta) + the planet's pin offset of its sun
    and ring meshes, and their time derivatives: (e_s, e_r, de_s, de_r), m and m/s."""
    w = p[OMEGA_M]
    offset = p[PHASES + PLANET_SLOTS * n + 4]
    return p[E_S] * cs + offset, p[E_R] * cr + offset, -p[E_S] * w * ss, -p[E_R] * w * sr


@kernel
def mesh_damping(delta, c, p):
    """Damping coefficient of a mesh at deflection delta: c in contact, the packed fraction
    of it inside the clearance (1: the oil film damps as much as the contact)."""
    if delta > p[BACKLASH] or delta < -p[BACKLASH]:
        return c
    return c * p[CLEARANCE_DAMPING]


@kernel
def excitation(t, p, n):
    """:func:`planet_excitation` of planet n at time t (convenience for single calls)."""
    c, s = mesh_clock(t, p)
    return planet_excitation(c, s, p, n)


@kernel
def deflections(y, p, n, e_s, e_r, de_s, de_r):
    """Deflection and deflection rate of the sun and ring meshes of planet n (0-based),
    given that planet's transmission errors and their rates."""
    m = 3 + int(p[N_PLANETS])
    ca = p[COS_A]
    d_s = y[S] - y[C] * ca + y[P1 + n] + e_s
    d_r = y[R] - y[C] * ca - y[P1 + n] + e_r
    v_s = y[m + S] - y[m + C] * ca + y[m + P1 + n] + de_s
    v_r = y[m + R] - y[m + C] * ca - y[m + P1 + n] + de_r
    return d_s, d_r, v_s, v_r


@kernel
def forces(y, p, n, exc):
    """Sun-planet and ring-planet mesh forces (N) of planet n, given its excitation tuple."""
    k_s, k_r, e_s, e_r, de_s, de_r, dk_s, dk_r = exc
    d_s, d_r, v_s, v_r = deflections(y, p, n, e_s, e_r, de_s, de_r)
    b = p[BACKLASH]
    f_s = k_s * dead_zone(d_s, b) + mesh_damping(d_s, p[C_S], p) * v_s
    f_r = k_r * dead_zone(d_r, b) + mesh_damping(d_r, p[C_R], p) * v_r
    return f_s, f_r


@kernel
def mesh_deflections(t, y, p, n):
    """Deflection and deflection rate of the sun and ring meshes of planet n at time t."""
    k_s, k_r, e_s, e_r, de_s, de_r, dk_s, dk_r = excitation(t, p, n)
    return deflections(y, p, n, e_s, e_r, de_s, de_r)


@kernel
def mesh_forces(t, y, p, n):
    """Sun-planet and ring-planet mesh forces (N) of planet n (0-based) at time t."""
    return forces(y, p, n, excitation(t, p, n))


@kernel
def boundary_torques(y, p):
    """Engine governor torque, engine-damper torque and vehicle load torque (N m)."""
    m = 3 + int(p[N_PLANETS])
    w_e = y[2 * m]
    w_c = y[m + C] / p[R_C]
    w_r = y[m + R] / p[R_BR]
    t_gov = p[D_GOV] * (p[W_HI] - w_e)
    t_damper = p[K_D] * y[2 * m + 1] + p[C_D] * (w_e - w_c)
    t_load = p[T_L0] + p[C_L] * w_r
    return t_gov, t_damper, t_load


@kernel
def rhs(t, y, tau_sun, tau_input, p, dy):
    """Time derivative of the gear-train state.

    ``tau_sun`` is the torque the pump shaft applies to the sun, ``tau_input`` the
    torque the turbine shaft applies to the input shaft (carrier), both N m.
    """
    c, s = mesh_clock(t, p)
    rhs_clocked(c, s, y, tau_sun, tau_input, p, dy)


@kernel
def rhs_clocked(c, s, y, tau_sun, tau_input, p, dy):
    """:func:`rhs` given the mesh clock ``c, s`` = :func:`mesh_clock` (t, p), the only
    place where the derivative depends on time (so RK4's two stages at t + h/2 share it)."""
    n_pl = int(p[N_PLANETS])
    m = 3 + n_pl
    ca = p[COS_A]
    sum_s = 0.0
    sum_r = 0.0
    for n in range(n_pl):
        f_s, f_r = forces(y, p, n, planet_excitation(c, s, p, n))
        sum_s += f_s
        sum_r += f_r
        dy[m + P1 + n] = (f_r - f_s) / p[M_P]
    t_gov, t_damper, t_load = boundary_torques(y, p)
    dy[m + C] = ((sum_s + sum_r) * ca + (tau_input + t_damper) / p[R_C]) / p[M_C]
    dy[m + R] = (-sum_r - t_load / p[R_BR]) / p[M_R]
    dy[m + S] = (-sum_s + tau_sun / p[R_BS]) / p[M_S]
    dy[C] = y[m + C] - p[V_C]
    dy[R] = y[m + R] - p[V_R]
    dy[S] = y[m + S] - p[V_S]
    for n in range(n_pl):
        dy[P1 + n] = y[m + P1 + n] - p[V_P]
    w_e = y[2 * m]
    dy[2 * m] = (t_gov - t_damper) / p[J_E]
    dy[2 * m + 1] = w_e - y[m + C] / p[R_C]


@kernel
def start_state(p, tau_sun, y):
    """The gear-train state on the mean operating point at t = 0 into ``y`` (its first
    n_states(N) entries; the rest are zeroed): see :func:`static_state`."""
    n_pl = int(p[N_PLANETS])
    m = 3 + n_pl
    b = p[BACKLASH]
    force = tau_sun / (n_pl * p[R_BS])
    sign = 1.0 if force >= 0.0 else -1.0
    d_s = force / p[K_SP] + sign * b
    d_r = force / p[K_RP] + sign * b
    sum_s = 0.0
    sum_r = 0.0
    for n in range(n_pl):
        sum_s += excitation(0.0, p, n)[2]
        sum_r += excitation(0.0, p, n)[3]
    mean_s = sum_s / n_pl
    mean_r = sum_r / n_pl
    for j in range(len(y)):
        y[j] = 0.0
    y[S] = d_s - mean_s
    y[R] = d_r - mean_r
    for n in range(n_pl):
        e_s = excitation(0.0, p, n)[2]
        e_r = excitation(0.0, p, n)[3]
        y[P1 + n] = 0.5 * ((mean_s - e_s) - (mean_r - e_r))
    y[m + C] = p[V_C]
    y[m + R] = p[V_R]
    y[m + S] = p[V_S]
    for n in range(n_pl):
        y[m + P1 + n] = p[V_P]
    w_c = p[V_C] / p[R_C]
    y[2 * m] = w_c
    y[2 * m + 1] = p[D_GOV] * (p[W_HI] - w_c) / p[K_D]


@kernel
def _row_norm(a_s, a_r, p):
    """Max-row-sum norm of a mesh matrix with sun and ring entries a_s, a_r (see
    fastest_rate)."""
    n_pl = p[N_PLANETS]
    ca = p[COS_A]
    arm = 2.0 + ca  # |coefficients| of a mesh deflection in the coordinates it couples
    return max(
        (a_s + a_r) * arm / p[M_P],
        n_pl * a_s * arm / p[M_S],
        n_pl * a_r * arm / p[M_R],
        n_pl * (a_s + a_r) * ca * arm / p[M_C],
    )


@kernel
def fastest_rate(p):
    """An upper bound (1/s) of |lambda| over the eigenvalues of the gear train's
    linearisation, at any mesh angle and in or out of contact: what bounds an explicit
    integrator's step (``fmu_ode.max_step``).

    With M, K, C the mass, stiffness and damping matrices, an eigenvalue obeys
    ``lambda^2 v = -(M^-1 K + lambda M^-1 C) v``, so in any induced norm
    ``|lambda| <= (c + sqrt(c^2 + 4 k)) / 2`` with k = ||M^-1 K||, c = ||M^-1 C||.  Here
    the max-row-sum norm, each mesh at its largest stiffness k_m + sum |a_h| and its
    larger damping (contact or clearance); the row of a gear sums its own mesh
    stiffnesses and their couplings (carrier: through cos(alpha)).
    """
    h = int(p[HARMONICS])
    sum_s = 0.0
    sum_r = 0.0
    for i in range(h):
        sum_s += abs(p[KH_S + i])
        sum_r += abs(p[KH_R + i])
    k_s = p[K_SP] + sum_s
    k_r = p[K_RP] + sum_r
    gap = max(1.0, p[CLEARANCE_DAMPING])
    c_s = p[C_S] * gap
    c_r = p[C_R] * gap
    k = _row_norm(k_s, k_r, p)
    c = _row_norm(c_s, c_r, p)
    # the engine on its damper against the carrier (soft next to the meshes)
    inv_j = 1.0 / p[J_E] + 1.0 / (p[R_C] * p[R_C] * p[M_C])
    k = max(k, 2.0 * p[K_D] * inv_j)
    c = max(c, 2.0 * p[C_D] * inv_j + p[D_GOV] / p[J_E])
    return 0.5 * (c + math.sqrt(c * c + 4.0 * k))


@kernel
def speeds(y, p):
    """(omega_carrier, omega_ring, omega_sun, omega_planet_1 (absolute), omega_engine), rad/s."""
    m = 3 + int(p[N_PLANETS])
    return (
        y[m + C] / p[R_C],
        y[m + R] / p[R_BR],
        y[m + S] / p[R_BS],
        y[m + P1] / p[R_BP],
        y[2 * m],
    )


@kernel
def dimensionless_displacement(t, y, p):
    """x = delta_s1 / b and dx/dtau = (d delta_s1/dt) / (b omega_n), tau = omega_n t."""
    d_s, d_r, v_s, v_r = mesh_deflections(t, y, p, 0)
    b = p[BACKLASH]
    return d_s / b, v_s / (b * p[OMEGA_N])


@kernel
def stored_energy(t, y, p):
    """Kinetic energy of all bodies plus mesh and damper strain energy, J."""
    n_pl = int(p[N_PLANETS])
    m = 3 + n_pl
    c, s = mesh_clock(t, p)
    b = p[BACKLASH]
    energy = 0.5 * (p[M_C] * y[m + C] ** 2 + p[M_R] * y[m + R] ** 2 + p[M_S] * y[m + S] ** 2)
    for n in range(n_pl):
        energy += 0.5 * p[M_P] * y[m + P1 + n] ** 2
        k_s, k_r, e_s, e_r, de_s, de_r, dk_s, dk_r = planet_excitation(c, s, p, n)
        d_s, d_r, v_s, v_r = deflections(y, p, n, e_s, e_r, de_s, de_r)
        energy += 0.5 * (k_s * dead_zone(d_s, b) ** 2 + k_r * dead_zone(d_r, b) ** 2)
    energy += 0.5 * p[J_E] * y[2 * m] ** 2 + 0.5 * p[K_D] * y[2 * m + 1] ** 2
    return energy


@kernel
def power_flows(t, y, tau_sun, tau_input, p):
    """Power terms of the gear-train energy balance, W.

    Returns (P_engine, P_load, P_dissipated, P_excitation, P_sun_port, P_input_port):
    dE/dt = P_engine - P_load - P_dissipated + P_excitation + P_sun_port + P_input_port.
    P_excitation is the work of the time-varying stiffness and transmission error,
    sum(de/dt F + 0.5 dk/dt f(delta)^2); P_dissipated is mesh damping plus the engine
    damper.
    """
    n_pl = int(p[N_PLANETS])
    c, s = mesh_clock(t, p)
    b = p[BACKLASH]
    dissipated = 0.0
    excitation_power = 0.0
    for n in range(n_pl):
        k_s, k_r, e_s, e_r, de_s, de_r, dk_s, dk_r = planet_excitation(c, s, p, n)
        d_s, d_r, v_s, v_r = deflections(y, p, n, e_s, e_r, de_s, de_r)
        f_s = dead_zone(d_s, b)
        f_r = dead_zone(d_r, b)
        c_s = mesh_damping(d_s, p[C_S], p)
        c_r = mesh_damping(d_r, p[C_R], p)
        force_s = k_s * f_s + c_s * v_s
        force_r = k_r * f_r + c_r * v_r
        dissipated += c_s * v_s * v_s + c_r * v_r * v_r
        excitation_power += de_s * force_s + de_r * force_r
        excitation_power += 0.5 * (dk_s * f_s * f_s + dk_r * f_r * f_r)
    w_c, w_r, w_s, w_p, w_e = speeds(y, p)
    t_gov, t_damper, t_load = boundary_torques(y, p)
    dissipated += p[C_D] * (w_e - w_c) ** 2
    return (
        t_gov * w_e,
        t_load * w_r,
        dissipated,
        excitation_power,
        tau_sun * w_s,
        tau_input * w_c,
    )


def static_state(p, tau_sun: float) -> list:
    """Gear-train state on the mean operating point at t = 0.

    Speeds are the reference speeds of ``p``; every mesh carries the static force of
    the sun torque ``tau_sun`` (sun equilibrium: N F_s r_bs = tau_sun; planet
    equilibrium: F_r = F_s) at the mean stiffness, and the engine damper carries the
    governor torque at the reference carrier speed.  With phased planets the
    transmission errors differ between planets at t = 0: the sun and ring absorb the
    mean error and each planet's rotation splits its own deviation between its two
    meshes (an initial condition only; the transient settles it).
    """
    y = [0.0] * n_states(int(p[N_PLANETS]))
    start_state(p, tau_sun, y)
    return y
