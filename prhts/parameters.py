"""Validated parameter sets of the gear train and the torque converter.

Each field carries its unit, a description and the reason for its default value; the
FMUs and ``docs/model.md`` take them from here.  ``pack()`` turns a parameter set into
the flat vector of derived quantities that the equation kernels index.
Plain Python (stdlib only) so that the FMUs can carry it.
"""

import dataclasses
import difflib
import inspect
import math
from dataclasses import dataclass, field

from . import gear_train as gt
from . import packing
from . import torque_converter as tc


def _p(default, unit, description, reason, check="positive"):
    return field(
        default=default,
        metadata={"unit": unit, "description": description, "reason": reason, "check": check},
    )


def _check(owner: str, name: str, value, check) -> None:
    """Raise ValueError naming the parameter when ``value`` breaks ``check``.

    ``check`` is a physical range ``(lo, hi)``, lo <= value < hi (docs/model.md gives
    the reason for each); with integer bounds the value must be an integer.  The ranges
    keep every solver and integrator finite and bounded in time.
    """
    label = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{label} must be a number (got {value!r})")
    if not math.isfinite(value):
        raise ValueError(f"{label} must be finite (got {value})")
    if check == "positive" and not value > 0:
        raise ValueError(f"{label} must be > 0 (got {value})")
    if check == "nonnegative" and not value >= 0:
        raise ValueError(f"{label} must be >= 0 (got {value})")
    if check == "integer" and (value != int(value) or value < 1):
        raise ValueError(f"{label} must be an integer >= 1 (got {value})")
    if isinstance(check, tuple):
        lo, hi = check
        integer = isinstance(lo, int) and isinstance(hi, int)
        if integer and value != int(value):
            raise ValueError(f"{label} must be an integer (got {value})")
        if not lo <= value < hi:
            raise ValueError(f"{label} must be {range_text(check)} (got {value})")


def range_text(check) -> str:
    """The range a field's ``check`` allows, in words: "in [0.01, 1)", "an integer in
    [1, 12]", "> 0", ">= 0"."""
    if check == "positive":
        return "> 0"
    if check == "nonnegative":
        return ">= 0"
    if check == "integer":
        return "an integer >= 1"
    lo, hi = check
    if isinstance(lo, int) and isinstance(hi, int):
        return f"an integer in [{lo}, {hi - 1}]"
    return f"in [{lo:g}, {hi:g})"


class _Validated:
    def __post_init__(self):
        for f in dataclasses.fields(self):
            _check(type(self).__name__, f.name, getattr(self, f.name), f.metadata["check"])
        self._check_consistency()

    def _check_consistency(self):
        pass

    def replace(self, **changes):
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def describe(cls):
        """(name, default, unit, description, reason) of every field."""
        return [
            (f.name, f.default, f.metadata["unit"], f.metadata["description"], f.metadata["reason"])
            for f in dataclasses.fields(cls)
        ]


@dataclass(frozen=True)
class GearTrainParams(_Validated):
    """Planetary gear train with engine (input side) and vehicle load (ring side)."""

    n_planets: int = _p(
        3,
        "1",
        "number of planets N",
        "three equally spaced planets, as in the paper's Fig. 2",
        (1, 13),
    )
    z_sun: int = _p(
        18,
        "1",
        "sun tooth count",
        "smallest count free of undercut at 20 deg; divisible by N so that the sun meshes are in phase",
        (12, 201),
    )
    z_planet: int = _p(
        27,
        "1",
        "planet tooth count",
        "ring/sun ratio k = z_r/z_s = 4 keeps the reflux pump speed within 2x engine speed at 75 % output speed",
        (12, 201),
    )
    module: float = _p(
        4.0e-3,
        "m",
        "normal module",
        "a 4 mm module carries the ~1 kN m ring torque at 40 mm face width",
        (0.5e-3, 0.05),
    )
    pressure_angle: float = _p(
        math.radians(20.0),
        "rad",
        "pressure angle alpha (sun and ring meshes)",
        "standard 20 deg involute, no profile shift",
        (math.radians(10.0), math.radians(35.0)),
    )
    J_sun: float = _p(
        1.1e-3,
        "kg.m2",
        "sun gear and its shaft stub to the pump-shaft spline",
        "solid steel gear at the pitch radius (36 mm, 40 mm wide) plus the stub",
        (1e-6, 10.0),
    )
    J_planet: float = _p(
        4.2e-3,
        "kg.m2",
        "planet inertia about its own axis",
        "steel gear, 54 mm pitch radius, 40 mm wide, 30 mm bearing bore",
        (1e-6, 10.0),
    )
    m_planet: float = _p(
        2.7,
        "kg",
        "planet mass (orbits with the carrier)",
        "same planet body as J_planet",
        (0.01, 1000.0),
    )
    J_carrier: float = _p(
        0.25,
        "kg.m2",
        "carrier with input shaft and turbine-drive hub",
        "two carrier plates and the hollow input shaft of a 190 kW transmission",
        (1e-4, 100.0),
    )
    J_ring: float = _p(
        30.0,
        "kg.m2",
        "ring, output shaft and vehicle inertia reflected to the ring",
        "16 t wheel loader, 0.78 m tyre radius, 17:1 ring-to-wheel reduction: 16000*0.78^2/17^2",
        (1e-3, 1e5),
    )
    k_sp: float = _p(
        6.0e8,
        "N/m",
        "mean sun-planet mesh stiffness k_m",
        "ISO 6336 mesh stiffness ~15 N/(mm um) times 40 mm face width",
        (1e6, 1e11),
    )
    k_rp: float = _p(
        6.0e8,
        "N/m",
        "mean ring-planet mesh stiffness",
        "same face width; internal mesh taken as stiff as the external one (kappa = 1)",
        (1e6, 1e11),
    )
    epsilon: float = _p(
        0.22,
        "1",
        "stiffness variation amplitude eps in k(t) = k_m (1 + eps cos w_m t)",
        "single/double tooth contact alternation at contact ratio ~1.6",
        (0.0, 1.0),
    )
    mesh_harmonics: int = _p(
        1,
        "1",
        "number of harmonics H of the mesh-stiffness wave (1 = pure cosine)",
        "1 is the paper's cosine; H > 1 adds the harmonics of the single/double-tooth-contact "
        "rectangular wave of each mesh's contact ratio (Lanczos-smoothed), fundamental kept at eps",
        (1, 9),
    )
    clearance_damping: float = _p(
        1.0,
        "1",
        "fraction of the mesh damping that acts while the teeth are apart (inside the backlash)",
        "1: the oil film damps across the clearance as in contact (Kahraman & Singh's choice); "
        "0 would be damping in contact only",
        (0.0, 1.01),  # a fraction; _check_consistency refuses anything above 1
    )
    backlash: float = _p(
        23.5e-6,
        "m",
        "half backlash b (dead-zone half-width, along the line of action)",
        "47 um total play, normal for module 4; static mesh load F* = F/(k_m b) = 0.18, where a reduced two-mesh model shows the paper's sequence (docs/model.md)",
        (1e-7, 1e-3),
    )
    te_sun: float = _p(
        6.4e-6,
        "m",
        "static transmission-error amplitude of the sun meshes",
        "0.27 b: an ISO quality 6-7 profile error; the level at which a reduced two-mesh model shows the paper's sequence",
        (0.0, 1e-3),
    )
    te_ring: float = _p(
        6.4e-6,
        "m",
        "static transmission-error amplitude of the ring meshes",
        "as te_sun: the same profile quality on the ring teeth",
        (0.0, 1e-3),
    )
    pin_error: float = _p(
        0.0,
        "m",
        "tangential position error of the first planet's pin on the carrier (the others exact), "
        "positive along the carrier's rotation: the optional planet asymmetry",
        "0: the paper's identical planets; ISO carrier pin-hole position tolerances are 10-30 um, "
        "the range allows twice that",
        (-60e-6, 60e-6),
    )
    phase_ring: float = _p(
        3.094,
        "rad",
        "mesh phase of the ring meshes relative to the sun meshes",
        "177 deg: the sun-ring phasing at which a reduced two-mesh model shows the paper's sequence",
        (-2 * math.pi, 2 * math.pi),
    )
    Omega: float = _p(
        1.1,
        "1",
        "dimensionless mesh frequency Omega = w_m / w_n",
        "paper sample point 1.1 (period-1 in the paper)",
        (0.01, 10.0),
    )
    zeta: float = _p(
        0.035,
        "1",
        "mesh damping ratio zeta, c = 2 zeta k_m / w_n",
        "the paper's Omega-sweep value; the linear damped modes confirm that zeta is the "
        "damping ratio of the mesh mode (1.006 zeta, docs/model.md)",
        (0.0, 1.0),
    )
    J_engine: float = _p(
        1.6, "kg.m2", "engine crankshaft and flywheel", "9 L six-cylinder diesel", (0.01, 100.0)
    )
    omega_high_idle: float = _p(
        240.86,
        "rad/s",
        "governor high-idle speed (2300 rpm)",
        "typical construction-machine diesel",
        (10.0, 1000.0),
    )
    governor_gain: float = _p(
        33.0,
        "N.m.s/rad",
        "governor droop slope D, T_e = D (w_hi - w_e)",
        "about 700 N m of droop over 200 rpm",
        (0.1, 1e4),
    )
    k_damper: float = _p(
        2.0e4,
        "N.m/rad",
        "engine torsional damper stiffness",
        "heavy-duty flywheel damper",
        (100.0, 1e7),
    )
    c_damper: float = _p(
        30.0,
        "N.m.s/rad",
        "engine torsional damper damping",
        "a damper is meant to damp: damping ratio 0.16 of the 23 Hz flywheel-driveline mode it "
        "controls (rubber/viscous dampers 0.05..0.2); it does not reach the mesh modes",
        (0.0, 1e4),
    )
    load_torque: float = _p(
        500.0,
        "N.m",
        "constant part of the vehicle load on the ring",
        "rolling resistance and grade of a loaded wheel loader reflected to the ring",
        (0.0, 1e6),
    )
    load_damping: float = _p(
        3.2,
        "N.m.s/rad",
        "speed-proportional part of the vehicle load on the ring",
        "linearised tyre and driveline losses; places the operating point at ~75 % output speed",
        (0.0, 1e3),
    )

    def _check_consistency(self):
        code = packing.gear_consistency(
            **{name: self._kernel_value(name) for name in _GEAR_RULE_ARGS}
        )
        if code:
            raise ValueError(packing.GEAR_RULES[code].format(**dataclasses.asdict(self)))

    def _kernel_value(self, name: str):
        """A field as the kernels take it: integer fields as int (a float 3.0 passes the
        range check)."""
        value = getattr(self, name)
        return int(value) if name in _INTEGER_FIELDS else value

    # --- derived geometry -------------------------------------------------------------
    @property
    def z_ring(self) -> int:
        return self.z_sun + 2 * self.z_planet

    @property
    def ratio(self) -> float:
        """Ring-to-sun ratio k = z_r / z_s (Willis: w_s + k w_r = (1 + k) w_c)."""
        return self.z_ring / self.z_sun

    def _geometry(self):
        return (self.module, self.z_sun, self.z_planet, self.pressure_angle)

    def _masses(self):
        return self._geometry() + (
            self.n_planets,
            self.J_sun,
            self.J_planet,
            self.m_planet,
            self.J_carrier,
            self.J_ring,
        )

    def base_radii(self):
        """(r_bs, r_bp, r_br, r_c): base radii of sun, planet, ring and carrier radius, m."""
        return packing.base_radii(*self._geometry())

    def equivalent_masses(self):
        """(m_c, m_r, m_s, m_p): J / r^2 of carrier (+ N orbiting planets), ring, sun, planet, kg."""
        return packing.equivalent_masses(*self._masses())

    def contact_ratios(self):
        """(sun-planet, ring-planet) transverse contact ratios of the standard involute meshes.

        Length of the path of contact over the base pitch; addendum one module, no profile
        shift; the internal ring's tip circle lies inside its pitch circle.
        """
        return packing.contact_ratios(*self._geometry())

    def mesh_phases(self):
        """Mesh phase of each planet's sun and ring mesh relative to planet 1, in mesh cycles.

        Planets at angles psi_n = 2 pi n / N (n = 0..N-1); Parker & Lin (2004):
        gamma_sn = frac(z_s n / N), gamma_rn = frac(-z_r n / N).  All zero (in phase) when
        N divides z_s (then it also divides z_r); otherwise the meshes are sequentially
        phased, which the tooth counts decide, not a free choice.
        """
        n_pl = self.n_planets
        sun = [packing.mesh_phase(self.z_sun, n, n_pl) for n in range(n_pl)]
        ring = [packing.mesh_phase(-self.z_ring, n, n_pl) for n in range(n_pl)]
        return sun, ring

    def stiffness_harmonics(self):
        """Amplitudes (N/m) of the stiffness harmonics h = 1..H of the sun and ring meshes.

        The rectangular wave of a mesh with contact ratio c alternates double contact
        (a fraction c - 1 of the cycle) and single contact; its harmonics are proportional
        to sin(pi h (c - 1)) / h.  They are scaled so that the fundamental is eps k_m (so
        H = 1 is the cosine k_m (1 + eps cos)), and Lanczos factors sinc(h / (H + 1)) smooth
        the truncated series (no Gibbs overshoot into negative stiffness).
        """
        h_max = int(self.mesh_harmonics)
        return tuple(
            [
                packing.stiffness_harmonic(k_m, ratio, h, h_max, self.epsilon)
                for h in range(1, h_max + 1)
            ]
            for k_m, ratio in zip((self.k_sp, self.k_rp), self.contact_ratios(), strict=True)
        )

    @property
    def mesh_mass(self) -> float:
        """Equivalent mass m_e of the in-phase sun-planet mesh mode, kg.

        1/m_e = N/m_s + 1/m_p + N cos^2(alpha)/m_c: the acceleration of delta_s per unit
        mesh force when all N sun meshes carry it and the ring is held.
        """
        m_c, m_r, m_s, m_p = self.equivalent_masses()
        return packing.mesh_mass(m_c, m_s, m_p, self.pressure_angle, self.n_planets)

    @property
    def omega_n(self) -> float:
        """Mesh natural frequency w_n = sqrt(k_m / m_e), rad/s."""
        return math.sqrt(self.k_sp / self.mesh_mass)

    @property
    def omega_m(self) -> float:
        """Mesh (excitation) frequency w_m = Omega w_n, rad/s."""
        return self.Omega * self.omega_n

    @property
    def mesh_period(self) -> float:
        """Mesh period 2 pi / w_m, s."""
        return 2.0 * math.pi / self.omega_m

    def reference_velocities(self, omega_carrier: float, omega_ring: float):
        """Line-of-action velocities (v_c, v_r, v_s, v_p) of the rigid rotation, m/s."""
        return packing.reference_velocities(*self._geometry(), omega_carrier, omega_ring)

    def pack(self, omega_carrier: float, omega_ring: float) -> list:
        """Flat parameter vector for the gear_train kernels (reference speeds in rad/s)."""
        _check("GearTrainParams", "omega_carrier_start", omega_carrier, "nonnegative")
        _check("GearTrainParams", "omega_ring_start", omega_ring, "nonnegative")
        p = [0.0] * gt.n_params(self.n_planets)
        values = {f.name: self._kernel_value(f.name) for f in dataclasses.fields(self)}
        packing.pack_gear(**values, omega_carrier=omega_carrier, omega_ring=omega_ring, p=p)
        return p


# the fields gear_consistency reads (its arguments are named as the fields)
_GEAR_RULE_ARGS = tuple(inspect.signature(packing.gear_consistency).parameters)
_INTEGER_FIELDS = {
    f.name for f in dataclasses.fields(GearTrainParams) if isinstance(f.default, int)
}


@dataclass(frozen=True)
class TorqueConverterParams(_Validated):
    """Hrovat-Tobler torque converter (pump, turbine, stator on a one-way clutch) and its shafts."""

    J_pump: float = _p(
        0.08,
        "kg.m2",
        "pump (impeller) with its share of fluid",
        "0.24 m converter of a 190 kW wheel loader",
        (1e-3, 100.0),
    )
    J_turbine: float = _p(
        0.05,
        "kg.m2",
        "turbine with its share of fluid",
        "the same 0.24 m converter as J_pump",
        (1e-3, 100.0),
    )
    J_stator: float = _p(
        0.006, "kg.m2", "stator (reactor)", "the same 0.24 m converter as J_pump", (1e-4, 10.0)
    )
    rho: float = _p(860.0, "kg/m3", "oil density", "transmission oil at 80 degC", (500.0, 2000.0))
    R_pump: float = _p(
        0.12, "m", "pump exit radius R_p", "converter outer torus radius (D = 0.24 m)", (0.02, 2.0)
    )
    R_turbine: float = _p(
        0.09, "m", "turbine exit radius R_t", "inner torus radius, 0.75 R_p", (0.02, 2.0)
    )
    R_stator: float = _p(
        0.09, "m", "stator exit radius R_st", "inner torus radius, 0.75 R_p", (0.02, 2.0)
    )
    alpha_pump: float = _p(
        0.0, "rad", "pump blade exit angle alpha_p", "radial pump blades", (-1.5, 1.5)
    )
    alpha_turbine: float = _p(
        math.radians(-65.0),
        "rad",
        "turbine blade exit angle alpha_t",
        "strongly reversed turbine exit: stall torque ratio ~2.5",
        (-1.5, 1.5),
    )
    alpha_stator: float = _p(
        math.radians(65.0),
        "rad",
        "stator blade exit angle alpha_st",
        "with alpha_t: stall torque ratio ~2.5, coupling point ~0.83",
        (-1.5, 1.5),
    )
    beta_pump: float = _p(
        math.radians(-60.72),
        "rad",
        "pump blade inlet angle beta_p",
        "shock-free entry at the design speed ratio 0.6",
        (-1.5, 1.5),
    )
    beta_turbine: float = _p(
        math.radians(64.48),
        "rad",
        "turbine blade inlet angle beta_t",
        "shock-free entry at the design speed ratio 0.6",
        (-1.5, 1.5),
    )
    beta_stator: float = _p(
        math.radians(11.99),
        "rad",
        "stator blade inlet angle beta_st",
        "shock-free entry at the design speed ratio 0.6",
        (-1.5, 1.5),
    )
    flow_area: float = _p(
        0.0065,
        "m2",
        "torus flow area A",
        "sets the capacity: ~235 N m pump torque at 420 rad/s, speed ratio 0.5",
        (1e-5, 1.0),
    )
    fluid_length: float = _p(
        0.25,
        "m",
        "torus fluid inertia length L_f",
        "torus centre-line length of a 0.24 m converter",
        (0.01, 10.0),
    )
    S_pump: float = _p(
        -7.5e-3,
        "m2",
        "pump shape factor S_p (fluid angular momentum per unit flow)",
        "r_mean * mean(tan beta, tan alpha) * blade length = 0.105 * -0.89 * 0.08",
        (-1.0, 1.0),
    )
    S_turbine: float = _p(
        -2.0e-4,
        "m2",
        "turbine shape factor S_t",
        "inlet and exit angles nearly cancel: 0.105 * -0.02 * 0.08",
        (-1.0, 1.0),
    )
    S_stator: float = _p(
        3.2e-3, "m2", "stator shape factor S_st", "0.09 * 1.18 * 0.03", (-1.0, 1.0)
    )
    C_shock: float = _p(
        1.0,
        "1",
        "shock loss coefficient C_sh (eq. 9)",
        "full loss of the tangential velocity mismatch (Hrovat & Tobler)",
        (0.0, 10.0),
    )
    C_friction: float = _p(
        0.5,
        "1",
        "friction loss coefficient C_f (eq. 10)",
        "gives a peak efficiency of 0.86, typical of loader converters",
        (0.0, 10.0),
    )
    k_pump_shaft: float = _p(
        4.0e4,
        "N.m/rad",
        "sun-to-pump shaft torsional stiffness",
        "hollow 40 mm shaft, 0.5 m long, G J / L",
        (100.0, 1e8),
    )
    c_pump_shaft: float = _p(
        8.4e-3,
        "N.m.s/rad",
        "sun-to-pump shaft damping (viscous equivalent of the shaft's hysteresis)",
        "loss factor c w / k = 0.01 at the mesh natural frequency w_n (steel shaft with "
        "splines: 1e-3..1e-2); the former 5 N.m.s/rad had a loss factor of 6 there and doubled "
        "the mesh mode's damping",
        (0.0, 1e4),
    )
    k_turbine_shaft: float = _p(
        4.0e4,
        "N.m/rad",
        "turbine-to-input-shaft torsional stiffness",
        "as the pump shaft",
        (100.0, 1e8),
    )
    c_turbine_shaft: float = _p(
        5.0,
        "N.m.s/rad",
        "turbine-to-input-shaft damping (torsional damper of the turbine drive)",
        "damping ratio 0.07 of the 140 Hz turbine-shaft mode it acts on (turbine torsional "
        "dampers 0.05..0.15); the heavy carrier keeps it out of the mesh modes: it adds < 1e-4 "
        "to the mesh mode's damping ratio (measured, docs/model.md)",
        (0.0, 1e4),
    )

    def _check_consistency(self):
        code = packing.converter_consistency(self.pack())
        if code:
            raise ValueError(packing.CONVERTER_RULES[code].format(**dataclasses.asdict(self)))

    def pack(self) -> list:
        """Flat parameter vector for the torque_converter kernels."""
        p = [0.0] * tc.N_PARAMS
        packing.pack_converter(**dataclasses.asdict(self), p=p)
        return p


@dataclass(frozen=True)
class SystemParams:
    """The whole PRHTS: gear train (with engine and load) and torque converter."""

    gear: GearTrainParams = field(default_factory=GearTrainParams)
    converter: TorqueConverterParams = field(default_factory=TorqueConverterParams)

    def replace(self, **changes) -> "SystemParams":
        """Copy with fields changed by name, looked up in gear, then converter."""
        gear, conv = {}, {}
        names_g = {f.name for f in dataclasses.fields(GearTrainParams)}
        names_c = {f.name for f in dataclasses.fields(TorqueConverterParams)}
        for key, value in changes.items():
            if key in names_g:
                gear[key] = value
            elif key in names_c:
                conv[key] = value
            else:
                raise ValueError(unknown_parameter(key))
        return SystemParams(self.gear.replace(**gear), self.converter.replace(**conv))


def parameter_fields() -> list:
    """(owner class, field) of every PRHTS parameter: the gear train's, then the converter's."""
    return [
        (cls, f)
        for cls in (GearTrainParams, TorqueConverterParams)
        for f in dataclasses.fields(cls)
    ]


def value_text(value, unit: str) -> str:
    """A parameter value as docs/model.md and ``prhts params`` show it (radians with degrees)."""
    if isinstance(value, int):
        return str(value)
    text = f"{value:.6g}"
    if unit == "rad" and value != 0.0:
        text += f" ({math.degrees(value):.2f} deg)"
    return text


def unknown_parameter(name: str) -> str:
    """The message for a parameter name that is none: the closest names suggested."""
    names = [f.name for _, f in parameter_fields()]
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    if not close:  # a case slip ("omega") is closer than difflib's ratio says
        close = [n for n in names if n.lower() == name.lower()]
    hint = f"; did you mean {' or '.join(close)}?" if close else " (prhts params lists them)"
    return f"unknown parameter {name!r}{hint}"
