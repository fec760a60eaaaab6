"""Generate the parameter and operating-point tables of docs/model.md from the code.

python docs/tables.py          rewrite the tables in docs/model.md
python docs/tables.py --check  exit 1 if docs/model.md is out of date
"""

import dataclasses
import math
import re
import sys
from pathlib import Path

from prhts import GearTrainParams, SystemParams, TorqueConverterParams, solve_operating_point
from prhts.characteristic import static_characteristic
from prhts.parameters import value_text

MODEL_MD = Path(__file__).resolve().parent / "model.md"


def parameter_table(cls) -> str:
    rows = ["| symbol in code | value | unit | meaning | why this value |", "|---|---|---|---|---|"]
    for name, default, unit, description, reason in cls.describe():
        rows.append(
            f"| `{name}` | {value_text(default, unit)} | {unit} | {description} | {reason} |"
        )
    return "\n".join(rows)


def derived_table() -> str:
    params = SystemParams()
    g = params.gear
    op = solve_operating_point(params)
    r_bs, r_bp, r_br, r_c = g.base_radii()
    m_c, m_r, m_s, m_p = g.equivalent_masses()
    force = abs(op.tau_sun) / (g.n_planets * r_bs)
    conv = static_characteristic(params.converter)
    eta, sr_eta = conv.peak_efficiency
    rows = [
        ("ring tooth count z_r", f"{g.z_ring}", "1"),
        ("ratio k = z_r / z_s", f"{g.ratio:.4g}", "1"),
        (
            "base radii r_bs, r_bp, r_br",
            f"{r_bs * 1e3:.3f}, {r_bp * 1e3:.3f}, {r_br * 1e3:.3f}",
            "mm",
        ),
        ("carrier radius r_c", f"{r_c * 1e3:.1f}", "mm"),
        (
            "equivalent masses m_c, m_r, m_s, m_p",
            f"{m_c:.4g}, {m_r:.5g}, {m_s:.4g}, {m_p:.4g}",
            "kg",
        ),
        ("mesh mass m_e", f"{g.mesh_mass:.4g}", "kg"),
        (
            "mesh natural frequency w_n",
            f"{g.omega_n:.6g} ({g.omega_n / 2 / math.pi:.5g} Hz)",
            "rad/s",
        ),
        ("mesh period T_m at Omega = 1.1", f"{g.mesh_period * 1e6:.4g}", "us"),
        (
            "mesh damping c = 2 zeta k_sp / w_n at zeta = 0.035",
            f"{2 * g.zeta * g.k_sp / g.omega_n:.5g}",
            "N.s/m",
        ),
        (
            "engine (= carrier = turbine) speed",
            f"{op.omega_carrier:.5g} ({op.omega_carrier * 30 / math.pi:.0f} rpm)",
            "rad/s",
        ),
        ("ring (output) speed", f"{op.omega_ring:.5g}", "rad/s"),
        (
            "sun (= pump) speed",
            f"{op.omega_sun:.5g} ({op.omega_sun * 30 / math.pi:.0f} rpm)",
            "rad/s",
        ),
        (
            "engine torque / power",
            f"{op.torque_engine:.4g} / {op.torque_engine * op.omega_carrier / 1e3:.4g}",
            "N.m / kW",
        ),
        (
            "ring load torque / power",
            f"{op.torque_load:.4g} / {op.torque_load * op.omega_ring / 1e3:.4g}",
            "N.m / kW",
        ),
        (
            "pump torque, turbine torque, stator reaction",
            f"{op.torque_pump:.4g}, {op.torque_turbine:.4g}, {op.torque_stator:.4g}",
            "N.m",
        ),
        (
            "converter speed ratio / torque ratio",
            f"{op.speed_ratio:.4f} / {op.torque_ratio:.4f}",
            "1",
        ),
        ("torus flow Q", f"{op.flow:.4g}", "m3/s"),
        (
            "static mesh force per planet F / load F* = F/(k_sp b)",
            f"{force:.4g} / {force / (g.k_sp * g.backlash):.4f}",
            "N / 1",
        ),
        ("converter stall torque ratio", f"{conv.stall_torque_ratio:.3f}", "1"),
        ("converter coupling point", f"{conv.coupling_point:.3f}", "1"),
        ("converter peak efficiency (at speed ratio)", f"{eta:.3f} ({sr_eta:.2f})", "1"),
    ]
    out = ["| quantity | value | unit |", "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(out)


# Why each physical range of prhts/parameters.py (``check=(lo, hi)``) is what it is.
# The ranges keep every solver and integrator finite and bounded in time; values
# outside are refused with a message naming the parameter.
RANGE_REASONS = {
    "n_planets": "at least one planet; the overlap check limits real designs to far fewer than 12",
    "z_sun": "12 teeth is the least without undercut even with profile shift; 200 is a ring-sized gear",
    "z_planet": "as z_sun",
    "module": "ISO 54 series: 0.5 to 50 mm",
    "pressure_angle": "standard involutes use 14.5 to 30 deg; beyond 35 deg the tooth tip becomes pointed",
    "J_sun": "from a small gear to a ring-sized one (about 1e-6 to 10 kg.m2)",
    "J_planet": "as J_sun",
    "m_planet": "10 g to 1 t",
    "J_carrier": "from a small carrier to 400 times the default",
    "J_ring": "down to the ring alone, up to 3000 times the default vehicle",
    "k_sp": "mesh stiffness of 1 mm to 5 m of face width (about 15 N/(mm um) each); the explicit RK4 stays stable with the default sub-steps",
    "k_rp": "as k_sp",
    "epsilon": "k(t) = k_m (1 + eps cos w_m t) must stay positive",
    "mesh_harmonics": "1 is the paper's cosine; 8 harmonics resolve a contact-ratio wave (more only cost time)",
    "clearance_damping": "a fraction of the mesh damping, 0 to 1 (values above 1 are refused)",
    "backlash": "0.1 um to 1 mm: the displacement x = delta / b needs b > 0, and below 0.1 um it is lost in rounding",
    "te_sun": "profile errors up to 1 mm",
    "te_ring": "as te_sun",
    "pin_error": "twice the loosest ISO carrier pin-hole position tolerance (30 um), either way",
    "phase_ring": "a phase: one turn either way",
    "Omega": "0.01 to 10 times the natural frequency: below, one mesh period takes more than 100 natural periods",
    "zeta": "light to critical mesh damping",
    "J_engine": "from a small engine to 60 times the default flywheel",
    "omega_high_idle": "10 to 1000 rad/s (about 100 to 9500 rpm): larger speeds overflow the operating-point Newton iteration",
    "governor_gain": "a droop slope from nearly flat to 300 times the default",
    "k_damper": "from a soft coupling to nearly rigid (1e7 N.m/rad)",
    "c_damper": "up to 300 times the default",
    "load_torque": "up to 1 MN.m at the ring; beyond what the default drive can carry (2 kN.m runs, 20 kN.m does not) the operating point fails with a message",
    "load_damping": "up to 300 times the default",
    "J_pump": "from a small converter to one of about 1 m diameter",
    "J_turbine": "as J_pump",
    "J_stator": "as J_pump, tenfold smaller",
    "rho": "hydraulic fluids: oils about 800 to 950 kg/m3, water-glycol about 1100",
    "R_pump": "torus radii of 2 cm to 2 m",
    "R_turbine": "as R_pump",
    "R_stator": "as R_pump",
    "alpha_pump": "blade angles within +-86 deg: tan stays below 15",
    "alpha_turbine": "as alpha_pump",
    "alpha_stator": "as alpha_pump",
    "beta_pump": "as alpha_pump",
    "beta_turbine": "as alpha_pump",
    "beta_stator": "as alpha_pump",
    "flow_area": "10 mm2 to 1 m2; smaller areas underflow the flow search (5e-324 used to hang it)",
    "fluid_length": "1 cm to 10 m of torus centre line",
    "S_pump": "shape factors (radius times blade length times tan) within 1 m2; the consistency check bounds them further",
    "S_turbine": "as S_pump",
    "S_stator": "as S_pump",
    "C_shock": "loss coefficients: 1 is a full loss of the velocity mismatch; 10 covers any measured fit",
    "C_friction": "as C_shock",
    "k_pump_shaft": "from a soft coupling to nearly rigid (1e8 N.m/rad)",
    "c_pump_shaft": "up to 2000 times the default",
    "k_turbine_shaft": "as k_pump_shaft",
    "c_turbine_shaft": "as c_pump_shaft",
}


def _bound(value, unit) -> str:
    return value_text(value, unit) if value != 0 else "0"


def range_table() -> str:
    rows = ["| symbol in code | allowed values | unit | why these bounds |", "|---|---|---|---|"]
    for cls in (GearTrainParams, TorqueConverterParams):
        for f in dataclasses.fields(cls):
            lo, hi = f.metadata["check"]
            unit = f.metadata["unit"]
            if isinstance(lo, int) and isinstance(hi, int):
                allowed = f"integer {lo} to {hi - 1}"
            else:
                allowed = f"{_bound(lo, unit)} <= value < {_bound(hi, unit)}"
            rows.append(f"| `{f.name}` | {allowed} | {unit} | {RANGE_REASONS[f.name]} |")
    rows.append(
        "| `substeps` | integer 1 to 1000 | 1 | the least RK4 steps per doStep (a longer step"
        " takes more: section 9); at most 1000 so that a short step stays cheap |"
    )
    return "\n".join(rows)


TABLES = {
    "ranges": range_table,
    "gear-parameters": lambda: parameter_table(GearTrainParams),
    "converter-parameters": lambda: parameter_table(TorqueConverterParams),
    "derived": derived_table,
}


def render(text: str) -> str:
    for key, make in TABLES.items():
        pattern = re.compile(rf"(<!-- {key}:begin -->\n).*?(<!-- {key}:end -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"docs/model.md lacks the {key} markers")
        text = pattern.sub(lambda m, make=make: m.group(1) + make() + "\n" + m.group(2), text)
    return text


def main(argv) -> int:
    text = MODEL_MD.read_text()
    new = render(text)
    if "--check" in argv:
        if new != text:
            print("docs/model.md tables are out of date: run python docs/tables.py")
            return 1
        return 0
    MODEL_MD.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
