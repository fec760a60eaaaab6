"""Generate the parameter and operating-point tables of docs/model.md from the code.

python docs/tables.py          rewrite the tables in docs/model.md
python docs/tables.py --check  exit 1 if docs/model.md is out of date
"""

import math
import re
import sys
from pathlib import Path

from prhts import GearTrainParams, SystemParams, TorqueConverterParams, solve_operating_point
from prhts.characteristic import static_characteristic

MODEL_MD = Path(__file__).resolve().parent / "model.md"


def _value(value, unit):
    if isinstance(value, int):
        return str(value)
    text = f"{value:.6g}"
    if unit == "rad" and value != 0.0:
        text += f" ({math.degrees(value):.2f} deg)"
    return text


def parameter_table(cls) -> str:
    rows = ["| symbol in code | value | unit | meaning | why this value |", "|---|---|---|---|---|"]
    for name, default, unit, description, reason in cls.describe():
        rows.append(f"| `{name}` | {_value(default, unit)} | {unit} | {description} | {reason} |")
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


TABLES = {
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
