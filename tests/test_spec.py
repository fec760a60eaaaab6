"""Each FMU's spec (fmu/runtime/spec.py) against the model description of every FMU built
from it, PythonFMU and native, variable by variable; and the spec against prhts."""

import dataclasses
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import pytest

from fmu.runtime import spec as specs
from prhts import fmu_ode
from prhts.operating_point import solve_operating_point
from prhts.parameters import SystemParams

MODELS = ("PlanetaryGearTrain", "TorqueConverter")


def _described(fmu) -> list[dict]:
    """name, vr, causality, variability, type, unit, start, description of each variable."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.find("ModelVariables"):
        kind = sv[0]
        out.append(
            {
                "name": sv.get("name"),
                "vr": int(sv.get("valueReference")),
                "causality": sv.get("causality"),
                "variability": sv.get("variability"),
                "type": kind.tag,
                "unit": kind.get("unit"),
                "start": kind.get("start"),
                "description": sv.get("description"),
            }
        )
    return out


def _start_text(var: specs.Variable):
    """The start attribute the model description must carry for ``var`` (exact: repr)."""
    if var.start is None:
        return None
    if var.type == "Boolean":
        return str(var.start).lower()
    return repr(float(var.start)) if var.type == "Real" else str(var.start)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("variant", ["pythonfmu", "native"])
def test_spec_and_model_description_agree(fmu_paths, native_paths, model, variant):
    spec = specs.model_spec(model)
    described = _described((fmu_paths if variant == "pythonfmu" else native_paths)[model])
    assert [d["name"] for d in described] == [v.name for v in spec.variables]
    for vr, (var, d) in enumerate(zip(spec.variables, described, strict=True)):
        assert d["vr"] == vr == spec.vr(var.name), var.name
        assert d["causality"] == var.causality, var.name
        assert d["variability"] == var.variability, var.name
        assert d["type"] == var.type, var.name
        # (an Integer's unit is not written; the settings have none)
        assert d["unit"] == (var.unit if var.type == "Real" else None), var.name
        assert d["start"] == _start_text(var), var.name
        if var.name != "compiled":  # (the native twin says it has no effect there)
            assert d["description"] == var.description, var.name


@pytest.mark.parametrize("model", MODELS)
def test_spec_comes_from_prhts(model):
    spec = specs.model_spec(model)
    by_role = {}
    for var in spec.variables:
        by_role.setdefault(var.role, []).append(var)
    fields = dataclasses.fields(spec.params_class)
    assert [v.name for v in by_role[specs.PARAMETER]] == [f.name for f in fields]
    for var, f in zip(by_role[specs.PARAMETER], fields, strict=True):
        assert (var.start, var.unit, var.check) == (
            f.default,
            f.metadata["unit"],
            f.metadata["check"],
        )
    outputs = fmu_ode.OUTPUTS[spec.ode_model]
    assert [v.name for v in by_role[specs.OUTPUT]] == list(outputs)
    assert [v.index for v in by_role[specs.OUTPUT]] == list(range(len(outputs)))
    op = solve_operating_point(SystemParams())
    starts = {v.name: v.start for v in by_role[specs.INPUT] + by_role[specs.START]}
    expected = {
        "PlanetaryGearTrain": {
            "tau_sun": op.tau_sun,
            "tau_input": op.tau_input,
            "omega_carrier_start": op.omega_carrier,
            "omega_ring_start": op.omega_ring,
            "tau_sun_start": op.tau_sun,
        },
        "TorqueConverter": {
            "omega_pump": op.omega_sun,
            "omega_turbine": op.omega_carrier,
            "omega_pump_start": op.omega_sun,
            "omega_turbine_start": op.omega_carrier,
        },
    }[model]
    assert starts == expected


def test_spec_and_native_description_need_no_pythonfmu():
    """The spec and the model-description writer import no PythonFMU (the native build
    writes its description and variable table from the spec, building no PythonFMU FMU)."""
    code = (
        "import sys\n"
        "from fmu import model_description\n"
        "from fmu.runtime import spec\n"
        "for m in spec.MODELS:\n"
        "    s = spec.model_spec(m)\n"
        "    model_description.to_bytes(model_description.tree(s, m, 'tool', s.description))\n"
        "assert 'pythonfmu' not in sys.modules, 'pythonfmu imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
