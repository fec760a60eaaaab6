"""Bad parameters and inputs: a clear error naming the variable, and the host survives.

A refused call returns fmi2Error (the FMUs' export library; PythonFMU 0.7's returned
fmi2Fatal), and the FMU logs the reason at error level.  The Python API raises ValueError
with the same text.
"""

import math

import pytest
from fmpy.fmi1 import FMICallException
from fmu_host import Host

from prhts import GearTrainParams, TorqueConverterParams

PARAMETER_CASES = [
    ("PlanetaryGearTrain", GearTrainParams, "J_sun", -1.0),
    ("PlanetaryGearTrain", GearTrainParams, "zeta", -0.01),
    ("PlanetaryGearTrain", GearTrainParams, "backlash", 0.0),
    ("PlanetaryGearTrain", GearTrainParams, "n_planets", 0),
    ("PlanetaryGearTrain", GearTrainParams, "k_sp", math.nan),
    ("TorqueConverter", TorqueConverterParams, "J_pump", -0.08),
    ("TorqueConverter", TorqueConverterParams, "rho", math.inf),
]


@pytest.mark.parametrize("model,cls,name,value", PARAMETER_CASES)
def test_bad_parameter(fmu_paths, model, cls, name, value):
    with pytest.raises(ValueError) as api_error:
        cls(**{name: value})
    assert name in str(api_error.value)

    host = Host(fmu_paths[model])
    with pytest.raises(FMICallException) as fmi_error:
        host.init(**{name: value})
    assert fmi_error.value.status == 3  # fmi2Error
    assert any(status == 3 and str(api_error.value) in text for status, text in host.log), host.log
    host.close()
    _still_works(fmu_paths[model])


INPUT_CASES = [
    ("PlanetaryGearTrain", "tau_sun", math.nan),
    ("PlanetaryGearTrain", "tau_input", math.inf),
    ("TorqueConverter", "omega_pump", math.nan),
    ("TorqueConverter", "omega_turbine", -math.inf),
]


@pytest.mark.parametrize("model,name,value", INPUT_CASES)
def test_non_finite_input_during_run(fmu_paths, model, name, value):
    host = Host(fmu_paths[model])
    host.init()
    host.fmu.doStep(0.0, 1e-5)
    with pytest.raises(FMICallException) as fmi_error:
        host.set(**{name: value})
    assert fmi_error.value.status == 3
    assert any(status == 3 and f"{name} must be finite" in text for status, text in host.log)
    host.fmu.doStep(1e-5, 1e-5)  # refused, not taken: the instance steps on
    host.close()
    _still_works(fmu_paths[model])


def test_converter_rejects_start_speeds_outside_the_converter_range(fmu_paths):
    host = Host(fmu_paths["TorqueConverter"])
    with pytest.raises(FMICallException):
        host.init(omega_pump_start=100.0, omega_turbine_start=200.0)
    assert "omega_pump_start" in host.messages()
    host.close()


def _still_works(path):
    """The host process survives: a fresh instance of the same FMU steps normally."""
    host = Host(path, name="after-error")
    host.init()
    host.fmu.doStep(0.0, 1e-5)
    host.close()


STRESS = """
import gc, math, sys
sys.path.insert(0, {root!r})
from fmpy.fmi1 import FMICallException
from fmu_host import Host
for model, param, inp in (("PlanetaryGearTrain", "J_sun", "tau_sun"), ("TorqueConverter", "J_pump", "omega_pump")):
    path = {paths!r}[model]
    for i in range(40):
        host = Host(path)
        try:
            if i % 2:
                host.init(**{{param: -1.0}})
            else:
                host.init()
                host.fmu.doStep(0.0, 1e-5)
                host.set(**{{inp: math.nan}})
                host.fmu.doStep(1e-5, 1e-5)
        except FMICallException:
            pass
        host.close()
        gc.collect()
        garbage = [dict(a=k) for k in range(5000)]
print("survived")
"""


def test_many_failures_do_not_corrupt_the_host(fmu_paths):
    """Regression: PythonFMU's exception path double-released an object, which crashed
    the host at a later garbage collection.  Run in a child so a crash is a failure."""
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parent)  # the tests' helpers, not the source tree
    paths = {k: str(v) for k, v in fmu_paths.items()}
    out = subprocess.run(
        [sys.executable, "-c", STRESS.format(root=root, paths=paths)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("survived")


def _fields():
    import dataclasses

    return [
        (cls, f)
        for cls in (GearTrainParams, TorqueConverterParams)
        for f in dataclasses.fields(cls)
    ]


@pytest.mark.parametrize("cls,field", _fields(), ids=lambda x: getattr(x, "name", ""))
def test_every_parameter_has_a_physical_range(cls, field):
    """Each parameter is bounded on both sides (no solver sees 5e-324 or 1e300), the
    default lies inside, and both bounds are enforced with a message naming it."""
    lo, hi = field.metadata["check"]
    assert lo <= field.default < hi
    assert math.isfinite(lo) and math.isfinite(hi)
    below = lo - 1 if isinstance(lo, int) else lo - max(abs(lo), 1e-300) * 1e-3
    for bad in (below, hi):
        with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field.name} must be"):
            cls(**{field.name: bad})
