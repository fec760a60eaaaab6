"""The FMUs' compiled RK4 (numba, when the host can import it) against their plain-Python
RK4: same bundled source, same results; a per-user cache outside the unpacked FMU; the
plain path forced by the parameter or the environment."""

import os
import subprocess
import sys

import numpy as np
import pytest

from prhts import SystemParams

from .fmu_host import Host

H = SystemParams().gear.mesh_period / 16
OUTPUTS = {
    "PlanetaryGearTrain": ("x", "x_dot", "omega_sun", "omega_carrier", "work_sun", "energy"),
    "TorqueConverter": ("tau_pump", "tau_turbine", "Q", "omega_stator", "work_pump", "energy"),
}


def _run(path, compiled, steps=1000):
    """Outputs after every 100th of ``steps`` steps under varying inputs and slopes."""
    host = Host(path, f"compiled_{compiled}")
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    host.fmu.setBoolean([host.vr["compiled"]], [compiled])
    host.fmu.exitInitializationMode()
    names = OUTPUTS[path.stem]
    rows = []
    for k in range(steps):
        wobble = float(np.sin(0.37 * k))
        if path.stem == "PlanetaryGearTrain":
            host.set(tau_sun=-250.0 + 20.0 * wobble, tau_input=400.0)
            host.slopes(tau_sun=1e4 * wobble)
        else:
            host.set(omega_pump=430.0 + 5.0 * wobble)
            host.slopes(omega_pump=1e3 * wobble)
        host.fmu.doStep(k * H, H)
        if (k + 1) % 100 == 0:
            rows.append(host.get(*names))
    messages = host.messages()
    host.close()
    return np.array(rows), messages


@pytest.mark.parametrize("model", ["PlanetaryGearTrain", "TorqueConverter"])
def test_compiled_and_plain_rk4_agree_over_1000_steps(fmu_paths, model):
    compiled, log_c = _run(fmu_paths[model], True)
    plain, log_p = _run(fmu_paths[model], False)
    assert "compiled RK4" in log_c, log_c
    assert "plain-Python RK4 (parameter compiled = false)" in log_p, log_p
    assert np.all(np.isfinite(compiled))
    assert np.ptp(compiled[:, 0]) > 0  # the run moves: the comparison means something
    np.testing.assert_allclose(compiled, plain, rtol=1e-12, atol=0)


# The child exits normally (it used to leave with os._exit: PythonFMU 0.7's binary released
# the FMU module's dict once per instantiation, which could corrupt the heap at exit).
CACHE_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from fmu_host import Host
host = Host({path!r}, "cache")
host.init(compiled=True)
host.fmu.doStep(0.0, {h!r})
print(host.messages(), flush=True)
host.close()
"""


def test_compiled_code_is_cached_per_user_not_in_the_fmu(fmu_paths, tmp_path):
    """A second process loads the compiled code from the cache; PRHTS_FMU_PLAIN=1 forces
    the plain path."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PRHTS_FMU_PLAIN")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    env.pop(
        "PRHTS_FMU_CACHE", None
    )  # the per-user disk cache is the default (fmu/runtime/compiled.py)
    tests = os.path.dirname(__file__)
    script = CACHE_SCRIPT.format(tests=tests, path=str(fmu_paths["TorqueConverter"]), h=H)

    def run(extra=None):
        out = subprocess.run(
            [sys.executable, "-c", script],
            capture_output=True,
            text=True,
            env={**env, **(extra or {})},
        )
        assert out.returncode == 0, out.stderr
        return out.stdout

    first, second = run(), run()
    assert "compiled RK4 (numba" in first and ", compiled in " in first, first
    assert ", loaded in " in second, second
    cached = list((tmp_path / "cache" / "prhts" / "fmu-numba").glob("prhts_tc_*/*.nbi"))
    assert cached, "no index file in the per-user cache"
    forced = run({"PRHTS_FMU_PLAIN": "1"})
    assert "plain-Python RK4 (PRHTS_FMU_PLAIN is set)" in forced, forced


def test_unpacked_fmu_holds_no_compiled_code(fmu_paths):
    """numba's own locators would cache next to the bundled source: not there."""
    host = Host(fmu_paths["PlanetaryGearTrain"], "where")
    host.init(compiled=True)
    host.fmu.doStep(0.0, H)
    assert "compiled RK4" in host.messages()
    resources = host.fmu.unzipDirectory
    host.close()
    leftovers = [
        os.path.join(d, f)
        for d, _, files in os.walk(resources)
        for f in files
        if f.endswith((".nbi", ".nbc"))
    ]
    assert not leftovers, leftovers
