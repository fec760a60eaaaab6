"""The two FMUs: validation, units, standalone runs in FMPy, self-containment, and the
same equations as the monolithic reference when coupled."""

import os
import re
import subprocess
import sys
import textwrap
import venv
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmu_host import Host

from prhts import SystemParams, solve_operating_point
from prhts import monolithic as mono

MODELS = ("PlanetaryGearTrain", "TorqueConverter")


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validate_finds_no_problems(fmu_paths, model):
    assert validate_fmu(str(fmu_paths[model])) == []


@pytest.mark.parametrize("model", MODELS)
def test_every_variable_has_description_and_unit(fmu_paths, model):
    md = read_model_description(str(fmu_paths[model]))
    assert md.coSimulation.needsExecutionTool is False
    defined = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in defined, v.name
    names = {v.name for v in md.modelVariables}
    expected = {
        "PlanetaryGearTrain": {"Omega", "zeta", "substeps", "omega_sun", "tau_sun", "x"},
        "TorqueConverter": {"substeps", "omega_pump", "tau_pump", "omega_turbine", "Q"},
    }[model]
    assert expected <= names, expected - names


def test_direct_feedthrough_is_declared(fmu_paths):
    md = read_model_description(str(fmu_paths["TorqueConverter"]))
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["tau_pump"] == {"omega_pump"}
    assert deps["tau_turbine"] == {"omega_turbine"}
    assert deps["Q"] == set()
    gt = read_model_description(str(fmu_paths["PlanetaryGearTrain"]))
    assert all(not u.dependencies for u in gt.outputs)
    assert {u.variable.name for u in gt.initialUnknowns} >= {"x", "omega_sun", "mesh_period"}


def test_converter_standalone_holds_its_operating_point(fmu_paths):
    op = solve_operating_point(SystemParams())
    res = simulate_fmu(str(fmu_paths["TorqueConverter"]))
    assert res["tau_pump"][-1] == pytest.approx(-op.torque_pump, rel=1e-9)
    assert res["tau_turbine"][-1] == pytest.approx(-op.torque_turbine, rel=1e-9)
    assert res["speed_ratio"][-1] == pytest.approx(op.speed_ratio, rel=1e-12)
    assert res["torque_ratio"][-1] == pytest.approx(op.torque_ratio, rel=1e-9)
    assert res["Q"][-1] == pytest.approx(op.flow, rel=1e-9)


def test_gear_train_standalone_vibrates_about_its_operating_point(fmu_paths):
    op = solve_operating_point(SystemParams())
    res = simulate_fmu(
        str(fmu_paths["PlanetaryGearTrain"]), stop_time=0.012, output_interval=1.5e-5
    )
    assert np.all(np.isfinite(res["x"]))
    assert np.mean(res["omega_carrier"]) == pytest.approx(op.omega_carrier, rel=1e-3)
    assert np.mean(res["omega_ring"]) == pytest.approx(op.omega_ring, rel=1e-4)
    assert -2.5 < res["x"].min() < res["x"].max() < 0.5  # mesh-scale vibration
    np.testing.assert_allclose(res["load_sharing"], 1.0, atol=1e-9)


def _jacobi_x(fmu_paths, period, spp, substeps, periods):
    """x at each mesh period from a fixed-step Jacobi coupling of the two FMUs."""
    gear = Host(fmu_paths["PlanetaryGearTrain"], "gt")
    conv = Host(fmu_paths["TorqueConverter"], "tc")
    gear.init(substeps=substeps)
    conv.init(substeps=substeps)
    h = period / spp
    xs = []
    for k in range(periods * spp):
        w_s, w_c = gear.get("omega_sun", "omega_carrier")
        tau_p, tau_t = conv.get("tau_pump", "tau_turbine")
        gear.set(tau_sun=tau_p, tau_input=tau_t)
        conv.set(omega_pump=w_s, omega_turbine=w_c)
        gear.fmu.doStep(k * h, h)
        conv.fmu.doStep(k * h, h)
        if (k + 1) % spp == 0:
            xs.append(gear.get("x")[0])
    gear.close()
    conv.close()
    return np.array(xs)


def test_both_fmus_coupled_converge_to_the_monolithic_model(fmu_paths):
    """Same equations: the Jacobi coupling error vanishes at first order in the macro
    step (RK4 sub-step fixed at T_m / 128, as in the reference)."""
    params = SystemParams()
    period = params.gear.mesh_period
    ref = mono.simulate(params, periods=10, steps_per_period=128, record_every=128)["x"][1:]
    coarse = np.max(np.abs(_jacobi_x(fmu_paths, period, 32, 4, 10) - ref))
    fine = np.max(np.abs(_jacobi_x(fmu_paths, period, 128, 1, 10) - ref))
    assert fine < 0.35 * coarse, (coarse, fine)
    assert fine < 0.01, fine


def _resources(path, dest):
    with zipfile.ZipFile(path) as z:
        z.extractall(dest)
    return dest / "resources"


SLAVE_SCRIPT = """
import sys
sys.path[:] = [p for p in sys.path if "site-packages" not in p] + [{resources!r}]
import importlib
package = open({resources!r} + "/slavemodule.txt").read().strip()
model = importlib.import_module(package + ".model")
slave = getattr(model, {model!r})(instance_name="bare", resources={resources!r})
slave.enter_initialization_mode()
slave.exit_initialization_mode()
for k in range(20):
    slave.do_step(k * 1e-5, 1e-5)
assert all(v == v for v in slave.y)
banned = [m for m in ("numpy", "numba", "scipy", "prhts") if m in sys.modules]
assert not banned, banned
print("ok", len(slave.y))
"""


@pytest.mark.parametrize("model", MODELS)
def test_fmu_code_needs_only_the_standard_library(fmu_paths, tmp_path, model):
    """Run the bundled slave on an interpreter with no site-packages at all."""
    resources = _resources(fmu_paths[model], tmp_path)
    script = SLAVE_SCRIPT.format(resources=str(resources), model=model)
    out = subprocess.run([sys.executable, "-S", "-c", script], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok")


def _link_distribution(name: str, site: Path) -> None:
    """Symlink the installed files of distribution ``name`` and of everything it requires
    (recursively, extras left out) into the site-packages folder ``site``."""
    from importlib import metadata

    todo, seen = [name], set()
    while todo:
        req = todo.pop()
        key = re.split(r"[\s;<>=!~\[(]", req, maxsplit=1)[0].lower().replace("_", "-")
        if key in seen:
            continue
        seen.add(key)
        try:
            dist = metadata.distribution(key)
        except metadata.PackageNotFoundError:
            continue
        todo += [r for r in dist.requires or [] if "extra ==" not in r]
        for top in {f.parts[0] for f in dist.files or [] if ".." not in f.parts}:
            target = site / top
            if not target.exists():
                target.symlink_to(Path(dist.locate_file(top)).resolve())


def test_fmus_run_in_a_venv_with_only_fmpy(fmu_paths, tmp_path):
    """Both FMUs in one process of a fresh venv with FMPy and nothing of this project."""
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    # FMPy and what it requires, linked from this environment (no network in tests)
    site = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    _link_distribution("fmpy", Path(site))
    script = textwrap.dedent(
        f"""
        import importlib.util, sys
        from fmpy import simulate_fmu
        assert importlib.util.find_spec("prhts") is None
        assert importlib.util.find_spec("numba") is None
        for path in {[str(p) for p in fmu_paths.values()]!r}:
            res = simulate_fmu(path, stop_time=0.001)
            print(path, len(res))
        assert "numba" not in sys.modules
        """
    )
    clean_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = subprocess.run(
        [py, "-c", script], capture_output=True, text=True, cwd=tmp_path, env=clean_env
    )
    assert out.returncode == 0, out.stderr + out.stdout
    assert out.stdout.count(".fmu") == 2


@pytest.mark.parametrize("model", MODELS)
def test_state_save_restore_rolls_back_exactly(fmu_paths, model):
    """getFMUstate/setFMUstate carry the internal states: a rolled-back step repeats."""
    host = Host(fmu_paths[model], "rollback")
    host.init()
    outputs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    h = 1e-5
    for k in range(5):
        host.fmu.doStep(k * h, h)
    state = host.fmu.getFMUstate()
    for k in range(5, 10):
        host.fmu.doStep(k * h, h)
    first = host.get(*outputs)
    host.fmu.setFMUstate(state)
    for k in range(5, 10):
        host.fmu.doStep(k * h, h)
    assert host.get(*outputs) == first
    blob = host.fmu.serializeFMUstate(state)
    host.fmu.setFMUstate(host.fmu.deSerializeFMUstate(blob))
    for k in range(5, 10):
        host.fmu.doStep(k * h, h)
    assert host.get(*outputs) == first
    host.fmu.freeFMUstate(state)
    host.close()


def test_input_derivative_is_a_first_order_hold(fmu_paths):
    """A ramp given as value + derivative (fmi2SetRealInputDerivatives) equals the same
    ramp sampled finely and held."""
    h = 2e-5
    ramp = Host(fmu_paths["TorqueConverter"], "ramp")
    ramp.init()
    w0 = ramp.get("omega_pump")[0]
    rate = 2.0e6  # 40 rad/s over the step: a tenth of the speed
    ramp.set(omega_pump=w0)
    ramp.slopes(omega_pump=rate)
    ramp.fmu.doStep(0.0, h)
    held = Host(fmu_paths["TorqueConverter"], "held")
    held.init(substeps=1)
    n = 64
    for k in range(n):  # midpoint-sampled zero-order hold, 64 times finer
        held.set(omega_pump=w0 + rate * (k + 0.5) * h / n)
        held.fmu.doStep(k * h / n, h / n)
    held.set(omega_pump=w0 + rate * h)  # the ramp's end value, for the feedthrough output
    const = Host(fmu_paths["TorqueConverter"], "const")
    const.init()
    const.fmu.doStep(0.0, h)
    a, b, c = (x.get("work_pump", "tau_pump") for x in (ramp, held, const))
    assert a[0] == pytest.approx(b[0], rel=1e-4)
    assert abs(a[0] - c[0]) > 1e-2 * abs(c[0])  # the ramp matters at this rate
    assert a[1] == pytest.approx(b[1], rel=1e-4)
    for x in (ramp, held, const):
        x.close()


def test_the_fmu_runtime_runs_in_place_as_in_the_fmu(fmu_paths):
    """fmu/runtime and the slave scripts import and run in place, on the installed prhts:
    20 plain-Python steps give what the built FMU gives, bit for bit."""
    import importlib.util

    from fmu import bundle

    spec = importlib.util.spec_from_file_location("_in_place_tc", bundle.script("TorqueConverter"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    slave = module.TorqueConverter(instance_name="in_place", resources=".")
    slave.compiled = False
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    host = Host(fmu_paths["TorqueConverter"], "built")
    host.init(compiled=False)
    h = 2e-5
    for k in range(20):
        slave.do_step(k * h, h)
        host.fmu.doStep(k * h, h)
    names = ["tau_pump", "Q", "omega_pump_impeller"]
    vrs = [next(vr for vr, v in slave.vars.items() if v.name == n) for n in names]
    assert slave.get_real(vrs) == host.get(*names)
    host.close()
