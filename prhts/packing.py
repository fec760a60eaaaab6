"""From parameter values to what the equation kernels index: derived geometry, the packed
vectors and the consistency rules between parameters.

These are the equations that run once per instance (``GearTrainParams.pack`` and its
geometry, ``TorqueConverterParams.pack``, the consistency checks); they are written in the kernels' subset (``math`` only, arguments named as the dataclass fields,
results into a caller's buffer) so that the native FMUs' C is generated from this same
source (``fmu/native``).  Failures are codes (0: none), turned into messages by the
callers: the Python wrappers raise, the native FMUs log.

Plain Python (``math`` only): the FMUs carry this file.
"""

import math

from . import gear_train as gt
from . import torque_converter as tc
from ._kernel import kernel

STIFFNESS_SAMPLES = 256  # mesh angles at which a stiffness wave must be positive

# gear_consistency's codes, and their messages (``str.format`` with the field values)
GEAR_RULES = {
    1: "GearTrainParams.clearance_damping must be <= 1 (got {clearance_damping})",
    2: "GearTrainParams.mesh_harmonics must be an integer (got {mesh_harmonics})",
    3: (
        "GearTrainParams: the sun mesh stiffness wave (epsilon = {epsilon}, "
        "mesh_harmonics = {mesh_harmonics}) goes negative"
    ),
    4: (
        "GearTrainParams: the ring mesh stiffness wave (epsilon = {epsilon}, "
        "mesh_harmonics = {mesh_harmonics}) goes negative"
    ),
    5: (
        "GearTrainParams: z_sun + z_ring = 2 (z_sun + z_planet) must be divisible by "
        "n_planets for equally spaced planets (z_sun = {z_sun}, z_planet = {z_planet}, "
        "n_planets = {n_planets})"
    ),
    6: "GearTrainParams.n_planets = {n_planets}: neighbouring planets would overlap",
    7: (
        "GearTrainParams: the ring's tip circle lies inside its base circle (pressure_angle = "
        "{pressure_angle} rad, z_sun = {z_sun}, z_planet = {z_planet}): the ring's teeth have "
        "no involute flank to mesh on; a larger pressure angle or ring is needed"
    ),
}
CONVERTER_RULES = {
    1: (
        "TorqueConverterParams: shape factors S_pump/S_turbine/S_stator too large for the "
        "inertias: the fluid-impeller mass matrix is not positive definite"
    ),
}


# --- gear-train geometry --------------------------------------------------------------
@kernel
def base_radii(module, z_sun, z_planet, pressure_angle):
    """(r_bs, r_bp, r_br, r_c): base radii of sun, planet, ring and carrier radius, m."""
    ca = math.cos(pressure_angle)
    z_ring = z_sun + 2 * z_planet
    return (
        module * z_sun / 2 * ca,
        module * z_planet / 2 * ca,
        module * z_ring / 2 * ca,
        module * (z_sun + z_planet) / 2,
    )


@kernel
def equivalent_masses(
    module, z_sun, z_planet, pressure_angle, n_planets, J_sun, J_planet, m_planet, J_carrier, J_ring
):
    """(m_c, m_r, m_s, m_p): J / r^2 of carrier (+ N orbiting planets), ring, sun, planet, kg."""
    r_bs, r_bp, r_br, r_c = base_radii(module, z_sun, z_planet, pressure_angle)
    # squares as products, not **: Python's ** calls pow(), which differs from x * x in the
    # last bit for about 1 in 1000 numbers, and the native FMUs' C must compute the same
    return (
        J_carrier / (r_c * r_c) + n_planets * m_planet,
        J_ring / (r_br * r_br),
        J_sun / (r_bs * r_bs),
        J_planet / (r_bp * r_bp),
    )


@kernel
def _arm(r_tip, r, ca):
    r_b = r * ca
    return math.sqrt(r_tip * r_tip - r_b * r_b)


@kernel
def contact_ratios(module, z_sun, z_planet, pressure_angle):
    """(sun-planet, ring-planet) transverse contact ratios of the standard involute meshes."""
    m = module
    ca = math.cos(pressure_angle)
    sa = math.sin(pressure_angle)
    r_s = m * z_sun / 2
    r_p = m * z_planet / 2
    r_r = m * (z_sun + 2 * z_planet) / 2
    a = r_s + r_p
    pitch = math.pi * m * ca
    sun = (_arm(r_s + m, r_s, ca) + _arm(r_p + m, r_p, ca) - a * sa) / pitch
    ring = (_arm(r_p + m, r_p, ca) - _arm(r_r - m, r_r, ca) + a * sa) / pitch
    return sun, ring


@kernel
def stiffness_harmonic(k_m, ratio, h, h_max, epsilon):
    """Amplitude (N/m) of stiffness harmonic h (1..h_max) of a mesh of contact ratio
    ``ratio`` (``GearTrainParams.stiffness_harmonics``)."""
    duty = ratio - math.floor(ratio)
    base = math.sin(math.pi * duty)
    x = h / (h_max + 1)
    sigma = 1.0 if h == 1 else math.sin(math.pi * x) / (math.pi * x)
    shape = 1.0 if h == 1 else math.sin(math.pi * h * duty) / (h * base) * sigma
    return epsilon * k_m * shape


@kernel
def mesh_phase(z, n, n_planets):
    """Mesh phase (cycles, in [0, 1)) of planet n's mesh with a gear of z teeth (negative
    z: the internal ring) relative to planet 1 (``GearTrainParams.mesh_phases``)."""
    return (z * n / n_planets) % 1.0


@kernel
def mesh_mass(m_c, m_s, m_p, pressure_angle, n_planets):
    """Equivalent mass m_e (kg) of the in-phase sun-planet mesh mode from the equivalent
    masses of carrier, sun and planet (:func:`equivalent_masses`)."""
    ca = math.cos(pressure_angle)
    n = n_planets
    return 1.0 / (n / m_s + 1.0 / m_p + n * ca * ca / m_c)


@kernel
def reference_velocities(module, z_sun, z_planet, pressure_angle, omega_carrier, omega_ring):
    """Line-of-action velocities (v_c, v_r, v_s, v_p) of the rigid rotation, m/s."""
    r_bs, r_bp, r_br, r_c = base_radii(module, z_sun, z_planet, pressure_angle)
    v_c = r_c * omega_carrier
    v_r = r_br * omega_ring
    v_s = (r_bs + r_br) * omega_carrier - r_br * omega_ring
    v_p = v_c * math.cos(pressure_angle) - v_s
    return v_c, v_r, v_s, v_p


# --- gear train -----------------------------------------------------------------------
@kernel
def _lowest_stiffness(k_m, ratio, h_max, epsilon):
    """The smallest value of k_m + sum_h a_h cos(h theta) at STIFFNESS_SAMPLES angles."""
    lowest = 0.0
    for i in range(STIFFNESS_SAMPLES):
        total = 0.0
        for h in range(1, h_max + 1):
            a = stiffness_harmonic(k_m, ratio, h, h_max, epsilon)
            total += a * math.cos(h * 2 * math.pi * i / STIFFNESS_SAMPLES)
        value = k_m + total
        if i == 0 or value < lowest:
            lowest = value
    return lowest


@kernel
def gear_consistency(
    n_planets,
    z_sun,
    z_planet,
    module,
    k_sp,
    k_rp,
    epsilon,
    mesh_harmonics,
    clearance_damping,
    pressure_angle,
):
    """The first of GEAR_RULES that the values break, or 0."""
    if clearance_damping > 1.0:
        return 1
    if mesh_harmonics != int(mesh_harmonics):
        return 2
    h_max = int(mesh_harmonics)
    # (before the contact ratios, which take the root of r_tip^2 - r_base^2: the sun's and
    # the planet's tips are outside their base circles at any angle, the internal ring's
    # only above acos(1 - 2 / z_ring), 13.54 deg for the default 72 teeth)
    r_r = module * (z_sun + 2 * z_planet) / 2
    if not r_r - module > r_r * math.cos(pressure_angle):
        return 7
    sun, ring = contact_ratios(module, z_sun, z_planet, pressure_angle)
    if not _lowest_stiffness(k_sp, sun, h_max, epsilon) > 0:
        return 3
    if not _lowest_stiffness(k_rp, ring, h_max, epsilon) > 0:
        return 4
    z_ring = z_sun + 2 * z_planet
    if (z_sun + z_ring) % n_planets != 0:
        return 5
    r_c = module * (z_sun + z_planet) / 2
    tip = module * (z_planet + 2) / 2
    if n_planets > 1 and 2 * r_c * math.sin(math.pi / n_planets) <= 2 * tip:
        return 6
    return 0


@kernel
def pack_gear(
    n_planets,
    z_sun,
    z_planet,
    module,
    pressure_angle,
    J_sun,
    J_planet,
    m_planet,
    J_carrier,
    J_ring,
    k_sp,
    k_rp,
    epsilon,
    mesh_harmonics,
    clearance_damping,
    backlash,
    te_sun,
    te_ring,
    pin_error,
    phase_ring,
    Omega,
    zeta,
    J_engine,
    omega_high_idle,
    governor_gain,
    k_damper,
    c_damper,
    load_torque,
    load_damping,
    omega_carrier,
    omega_ring,
    p,
):
    """The gear_train kernels' parameter vector (gear_train.n_params(n_planets) entries)
    into ``p``, with the rigid rotation at the reference speeds omega_carrier and
    omega_ring (rad/s)."""
    r_bs, r_bp, r_br, r_c = base_radii(module, z_sun, z_planet, pressure_angle)
    m_c, m_r, m_s, m_p = equivalent_masses(
        module,
        z_sun,
        z_planet,
        pressure_angle,
        n_planets,
        J_sun,
        J_planet,
        m_planet,
        J_carrier,
        J_ring,
    )
    m_e = mesh_mass(m_c, m_s, m_p, pressure_angle, n_planets)
    w_n = math.sqrt(k_sp / m_e)
    for i in range(gt.N_PARAMS):
        p[i] = 0.0
    p[gt.N_PLANETS] = float(n_planets)
    p[gt.COS_A] = math.cos(pressure_angle)
    p[gt.R_C] = r_c
    p[gt.R_BS] = r_bs
    p[gt.R_BP] = r_bp
    p[gt.R_BR] = r_br
    p[gt.M_C] = m_c
    p[gt.M_R] = m_r
    p[gt.M_S] = m_s
    p[gt.M_P] = m_p
    p[gt.K_SP] = k_sp
    p[gt.K_RP] = k_rp
    p[gt.EPS] = epsilon
    p[gt.BACKLASH] = backlash
    p[gt.E_S] = te_sun
    p[gt.E_R] = te_ring
    p[gt.PHI_R] = phase_ring
    p[gt.OMEGA_M] = Omega * w_n
    p[gt.OMEGA_N] = w_n
    p[gt.C_S] = 2.0 * zeta * k_sp / w_n
    p[gt.C_R] = 2.0 * zeta * k_rp / w_n
    p[gt.J_E] = J_engine
    p[gt.D_GOV] = governor_gain
    p[gt.W_HI] = omega_high_idle
    p[gt.K_D] = k_damper
    p[gt.C_D] = c_damper
    p[gt.T_L0] = load_torque
    p[gt.C_L] = load_damping
    v_c, v_r, v_s, v_p = reference_velocities(
        module, z_sun, z_planet, pressure_angle, omega_carrier, omega_ring
    )
    p[gt.V_C] = v_c
    p[gt.V_R] = v_r
    p[gt.V_S] = v_s
    p[gt.V_P] = v_p
    p[gt.CLEARANCE_DAMPING] = clearance_damping
    p[gt.HARMONICS] = float(mesh_harmonics)
    sun, ring = contact_ratios(module, z_sun, z_planet, pressure_angle)
    for h in range(1, mesh_harmonics + 1):
        p[gt.KH_S + h - 1] = stiffness_harmonic(k_sp, sun, h, mesh_harmonics, epsilon)
        p[gt.KH_R + h - 1] = stiffness_harmonic(k_rp, ring, h, mesh_harmonics, epsilon)
    z_ring = z_sun + 2 * z_planet
    for n in range(n_planets):
        psi_s = 2.0 * math.pi * mesh_phase(z_sun, n, n_planets)
        psi_r = phase_ring + 2.0 * math.pi * mesh_phase(-z_ring, n, n_planets)
        j = gt.PHASES + gt.PLANET_SLOTS * n
        p[j] = math.cos(psi_s)
        p[j + 1] = math.sin(psi_s)
        p[j + 2] = math.cos(psi_r)
        p[j + 3] = math.sin(psi_r)
        # a pin ahead by delta along the carrier's rotation acts on both meshes of its
        # planet like a carrier rotation: -delta cos(alpha) in each deflection
        p[j + 4] = -pin_error * math.cos(pressure_angle) if n == 0 else 0.0


# --- torque converter -----------------------------------------------------------------
@kernel
def pack_converter(
    J_pump,
    J_turbine,
    J_stator,
    rho,
    R_pump,
    R_turbine,
    R_stator,
    alpha_pump,
    alpha_turbine,
    alpha_stator,
    beta_pump,
    beta_turbine,
    beta_stator,
    flow_area,
    fluid_length,
    S_pump,
    S_turbine,
    S_stator,
    C_shock,
    C_friction,
    k_pump_shaft,
    c_pump_shaft,
    k_turbine_shaft,
    c_turbine_shaft,
    p,
):
    """The torque_converter kernels' parameter vector (tc.N_PARAMS entries) into ``p``."""
    p[tc.J_P] = J_pump
    p[tc.J_T] = J_turbine
    p[tc.J_ST] = J_stator
    p[tc.RHO] = rho
    p[tc.R_P] = R_pump
    p[tc.R_T] = R_turbine
    p[tc.R_ST] = R_stator
    p[tc.TA_P] = math.tan(alpha_pump)
    p[tc.TA_T] = math.tan(alpha_turbine)
    p[tc.TA_ST] = math.tan(alpha_stator)
    p[tc.TB_P] = math.tan(beta_pump)
    p[tc.TB_T] = math.tan(beta_turbine)
    p[tc.TB_ST] = math.tan(beta_stator)
    p[tc.AREA] = flow_area
    p[tc.L_F] = fluid_length
    p[tc.S_P] = S_pump
    p[tc.S_T] = S_turbine
    p[tc.S_ST] = S_stator
    p[tc.C_SH] = C_shock
    p[tc.C_F] = C_friction
    p[tc.K_PS] = k_pump_shaft
    p[tc.C_PS] = c_pump_shaft
    p[tc.K_TS] = k_turbine_shaft
    p[tc.C_TS] = c_turbine_shaft


@kernel
def converter_consistency(p):
    """The first of CONVERTER_RULES that the packed vector breaks, or 0."""
    rho = p[tc.RHO]
    total = 0.0
    m_p = rho * p[tc.S_P]
    m_t = rho * p[tc.S_T]
    m_s = rho * p[tc.S_ST]
    total += m_p * m_p / p[tc.J_P]
    total += m_t * m_t / p[tc.J_T]
    total += m_s * m_s / p[tc.J_ST]
    den = rho * p[tc.L_F] / p[tc.AREA] - total
    if not den > 0:
        return 1
    return 0
