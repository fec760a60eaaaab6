"""Our FMUs and SSP in other FMI hosts: libcosim (fixed-step and ECCO) and ecos.

All runs: the default point (period-1, Omega = 1.1), 20 mesh periods, macro step
H = T_m / 16 rounded to whole nanoseconds (libcosim's clock: 7474 ns), 8 RK4 sub-steps
per step in both FMUs (``run_values(params, 16)``).

What decides the agreement (docs/interop.md has the numbers and the commands):

* libcosim and ecos read every connected output after a step *before* setting any
  input.  The converter's torques depend directly on its input speeds, so in those hosts
  tau(t + H) is computed with the speeds of t and reaches the gear one step late; our
  master sets the new speeds first and then reads the torques.  That lag alone moves x
  by up to 0.044 (x spans -1.74 .. -0.38) and triples the error against the monolithic
  reference; ``master_with_libcosim_transfers`` drives our units the lagging way and
  then agrees with libcosim to round-off.
* Both hosts copy outputs to inputs during Initialization Mode, and the PythonFMU slaves
  report 0.0 for every output until fmi2ExitInitializationMode.  The converter then
  initialises at omega_pump = omega_turbine = 0 and fails (fmi2Fatal); libcosim calls
  std::terminate, ecos ignores the status and segfaults on the next call.  libcosim runs
  our FMUs when the connections are made after the first step; ecos cannot defer them,
  so the coupled ecos run (and libcosim's SSP loader) use copies of the FMUs with outputs
  computed in Initialization Mode (``_with_initialization_mode_outputs``).
"""

import csv
import importlib.util
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from orchestration.fmu_unit import FmuUnit
from orchestration.libcosim_run import (
    DEFAULT_RECORD,
    master_with_libcosim_transfers,
    run_in_subprocess,
)
from orchestration.master import CoSimulation
from orchestration.prhts_system import write_prhts_ssp
from orchestration.recorder import Recorder
from orchestration.study import run_values
from prhts import SystemParams
from prhts import monolithic as mono

PARAMS = SystemParams()
PERIOD = PARAMS.gear.mesh_period
M = 16  # macro steps per mesh period
STEP_NS = round(PERIOD / M * 1e9)
H = STEP_NS * 1e-9  # the macro step every host can represent
N = 20 * M  # 20 mesh periods
VALUES = run_values(PARAMS, M)
# the ecos command-line host shipped in the ecospy wheel (located, not imported)
ECOS = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / "ecos"


def max_diff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths) -> Path:
    return fmu_paths["TorqueConverter"].parent


@pytest.fixture(scope="module")
def ssp(fmu_dir, tmp_path_factory) -> Path:
    return write_prhts_ssp(tmp_path_factory.mktemp("interop") / "PRHTS.ssp", fmu_dir)


@pytest.fixture(scope="module")
def sim(ssp):
    with CoSimulation.from_ssp(ssp) as s:
        yield s


@pytest.fixture(scope="module")
def x_ref():
    """Monolithic RK4 (T_m / 128) x(t), interpolated: hosts sample off its grid."""
    tr = mono.simulate(PARAMS, periods=21, steps_per_period=128, record_every=1)
    return CubicSpline(tr.t, tr["x"])


@pytest.fixture(scope="module")
def master_jacobi(sim):
    """Our master's Jacobi at H: feedthrough resolved at every exchange."""
    run = sim.run(N * H, H, algorithm="jacobi", values=VALUES, recorder=Recorder(DEFAULT_RECORD))
    return {name: run[name][1:] for name in DEFAULT_RECORD}  # after every step, like the hosts


@pytest.fixture(scope="module")
def master_lagged(sim):
    """Our units moved the libcosim / ecos way, connected from the start."""
    return master_with_libcosim_transfers(sim, N * H, H, VALUES)


@pytest.fixture(scope="module")
def libcosim_fixed(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("libcosim") / "fixed.npz"
    return run_in_subprocess(out, ["--fmu-dir", fmu_dir, "--macro-per-period", M])


# --- a. libcosim fixed-step --------------------------------------------------------------
def test_libcosim_fixed_step_is_our_units_with_libcosims_transfer_order(
    sim, libcosim_fixed, master_jacobi, x_ref
):
    """libcosim's fixed-step run equals, to round-off, our FMU units driven with its data
    flow: all outputs read after the step before any input is set (the converter's
    feedthrough torque lags one step), and, from the start-up workaround (connections
    made after step 1, first transferred after step 2), two steps on the start values.
    Against our master's Jacobi the lag is the whole difference (the two held steps add
    5e-4): 0.044 in x, and the error against the monolithic reference triples."""
    lc = libcosim_fixed
    assert lc.step_ns == STEP_NS and len(lc.time) == N
    np.testing.assert_allclose(lc.time, H * np.arange(1, N + 1), rtol=0, atol=1e-15)
    mimic = master_with_libcosim_transfers(sim, N * H, H, VALUES, hold_steps=2)
    for name in DEFAULT_RECORD:
        assert max_diff(lc[name], mimic[name]) < 1e-10, name  # measured 4e-14 for x

    x, x_jacobi = lc["gear.x"], master_jacobi["gear.x"]
    lagged = master_with_libcosim_transfers(sim, N * H, H, VALUES)["gear.x"]
    assert 0.03 < max_diff(x, x_jacobi) < 0.06  # measured 0.0435
    assert max_diff(lagged, x_jacobi) > 0.9 * max_diff(x, x_jacobi)  # the lag explains it
    assert max_diff(x, lagged) < 2e-3  # the held start-up steps: measured 5.4e-4
    err_lc, err_ours = max_diff(x, x_ref(lc.time)), max_diff(x_jacobi, x_ref(lc.time))
    assert 0.04 < err_lc < 0.09  # measured 0.065
    assert 0.015 < err_ours < 0.03  # measured 0.022
    assert err_lc > 2 * err_ours


# --- b. libcosim ECCO --------------------------------------------------------------------
def test_libcosim_ecco_adapts_the_step_to_the_bond_power_residual(
    fmu_dir, tmp_path, x_ref, libcosim_fixed, master_jacobi
):
    """ECCO (abs = rel tolerance 1e-3, steps H/32 .. 8H, power bonds sun/pump and
    input-shaft/turbine) runs our FMUs with the same start-up workaround as above (the
    bonds are declared with the connections, after step 1).  Within ~10 steps it shrinks
    the step from H = 7.47 us to about 1 us and stays there (5-95 %: 0.62 .. 1.41 us,
    median 0.82 us ~ H/9; 2715 steps instead of 320): the bond power fluctuates at the
    mesh frequency all the time.  Its x error against the monolithic reference, 0.0079,
    is what libcosim's lagged Jacobi gives at that mean step (first order: 0.065 x mean
    step / H = 0.0077), below our Jacobi at H (0.022)."""
    out = tmp_path / "ecco.npz"
    run = run_in_subprocess(
        out,
        ["--fmu-dir", fmu_dir, "--algorithm", "ecco", "--macro-per-period", M]
        + ["--abs-tolerance", 1e-3, "--rel-tolerance", 1e-3, "--min-step", H / 32],
    )
    h = run.step_sizes
    print(
        f"ECCO: {len(h)} steps, h min/median/max = {h.min() * 1e9:.0f}/"
        f"{np.median(h) * 1e9:.0f}/{h.max() * 1e9:.0f} ns (H = {STEP_NS} ns)"
    )
    assert run.time[-1] >= N * H - 1e-12
    assert h[0] == pytest.approx(H, abs=1e-12)  # the unconnected first step
    assert h.min() >= H / 32 - 1e-9 and h.max() <= 8 * H + 1e-9
    settled = h[20:]  # after the start-up transient
    assert settled.min() > 1.5 * H / 32 and settled.max() < 8 * H  # at neither bound
    assert np.ptp(settled) > 0.5 * np.median(h)  # adaptive: measured 0.55 .. 2.8 us
    assert 1500 < len(h) < 4000  # measured 2715
    assert H / 16 < np.median(h) < H / 4  # measured H / 9.1

    err = max_diff(run["gear.x"], x_ref(run.time))
    err_fixed = max_diff(libcosim_fixed["gear.x"], x_ref(libcosim_fixed.time))
    err_ours = max_diff(master_jacobi["gear.x"], x_ref(libcosim_fixed.time))
    assert err < 0.012  # measured 0.0079
    assert err < 0.5 * err_ours
    assert 0.5 < err / (err_fixed * np.mean(h) / H) < 2  # measured 1.03
    for a, b in (
        ("gear.work_sun", "converter.work_pump"),
        ("gear.work_input", "converter.work_turbine"),
    ):
        residual = (run[a][-1] + run[b][-1]) / abs(run[a][-1])
        assert abs(residual) < 1e-3, (a, residual)  # measured -2.9e-4, 3.4e-6


# --- FMUs whose outputs are valid in Initialization Mode (test-only copies) ----------------
_INIT_MODE_OUTPUTS = """

# --- added by tests/test_interop.py: outputs in Initialization Mode --------------------
# FMI 2.0 lets a host read the InitialUnknowns (all outputs here) after setting inputs
# and parameters in Initialization Mode; compute them from the start state those imply.
_get_real_after_init = ModelSlave.get_real


def _get_real(self, vrs):
    if self.y is not None:
        return _get_real_after_init(self, vrs)
    p, time = self.p, self.time
    self.time = self.start_time
    for entry in self.inputs.values():
        entry[2] = self.time
    self.initialize(self.parameters())
    self.y = list(self.y) + [0.0] * len(self.port_names)
    try:
        return _get_real_after_init(self, vrs)
    finally:
        self.y, self.p, self.time = None, p, time


ModelSlave.get_real = _get_real
"""


def _with_initialization_mode_outputs(src: Path, dst: Path) -> Path:
    """Copy of FMU ``src`` whose bundled slave base computes outputs in init mode."""
    patched = 0
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename.startswith("resources/") and item.filename.endswith("/slave.py"):
                data += _INIT_MODE_OUTPUTS.encode()
                patched += 1
            zout.writestr(item, data)
    assert patched == 1, f"{src.name}: expected one bundled slave.py, found {patched}"
    return dst


@pytest.fixture(scope="module")
def init_mode_ssp(fmu_paths, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("init_mode_fmus")
    for path in fmu_paths.values():
        _with_initialization_mode_outputs(path, d / path.name)
    return write_prhts_ssp(d / "PRHTS.ssp", d)


def test_libcosim_ssp_loader_runs_our_ssp_once_outputs_exist_in_initialization_mode(
    init_mode_ssp, tmp_path, master_lagged
):
    """libcosim's own SSP loader reads our SSP (components, connections, inline
    ParameterBindings) and, connected from the start, equals our lagged units to
    round-off (measured 5e-14).  With the shipped FMUs the same call ends in
    std::terminate at fmi2ExitInitializationMode of the converter (see module doc)."""
    run = run_in_subprocess(tmp_path / "ssp.npz", ["--ssp", init_mode_ssp, "--macro-per-period", M])
    assert len(run.time) == N
    for name in DEFAULT_RECORD:
        assert max_diff(run[name], master_lagged[name]) < 1e-10, name


# --- c. ecos -----------------------------------------------------------------------------
def ecos_environment() -> dict:
    """What a non-Python host needs for PythonFMU FMUs: this interpreter's libpython
    loaded globally (the FMU binaries leave the Py* symbols undefined) and its home
    (PythonFMU starts Python without a program path, so libpython looks for python3 on
    PATH and may take another Python's standard library: with PATH=/usr/bin:/bin it took
    Debian's, where math is no module, and fmi2Instantiate failed)."""
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    assert sysconfig.get_config_var("Py_ENABLE_SHARED") and libpython.is_file(), libpython
    env = dict(os.environ)
    env["LD_PRELOAD"] = str(libpython)
    env["PYTHONHOME"] = sys.base_prefix
    return env


@pytest.fixture(scope="module")
def ecos(tmp_path_factory) -> Path:
    """The wheel ships the binary without the execute bit: run a copy."""
    exe = tmp_path_factory.mktemp("ecos_bin") / "ecos"
    shutil.copy(ECOS, exe)
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def run_ecos(ecos: Path, path: Path, steps: int, cwd: Path) -> dict:
    """``ecos simulate`` for ``steps`` macro steps of H; the CSV columns by name."""
    cmd = [str(ecos), "simulate", "--path", str(path), "--stepSize", repr(H)]
    cmd += ["--stopTime", repr((steps + 0.5) * H), "--logLevel", "warn"]
    # ecos steps while t + H <= stopTime (t summed step by step): half a step of slack
    env = {**ecos_environment(), "TMPDIR": str(cwd)}  # ecos leaves its unpacked SSP behind
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)}: {proc.returncode}\n{proc.stderr}"
    with open(cwd / f"{path.stem}.csv") as f:
        rows = list(csv.reader(f))
    head = [h.strip() for h in rows[0]]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    assert len(data) == steps + 1  # the initial row and one per step
    return {name: data[:, i] for i, name in enumerate(head)}


CSV_RESOLUTION = 5e-7  # ecos writes std::to_string(double): 6 decimals


@pytest.mark.parametrize("model", ["PlanetaryGearTrain", "TorqueConverter"])
def test_ecos_runs_each_fmu_like_our_host(ecos, fmu_paths, tmp_path, model):
    """ecos on one FMU (inputs held at their start values) and our FmuUnit stepped the
    same way (times summed step by step, as ecos does) agree in every Real variable to the
    6 decimals ecos writes."""
    steps = 12
    out = run_ecos(ecos, fmu_paths[model], steps, tmp_path)
    unit = FmuUnit("instance", fmu_paths[model])
    try:
        unit.initialize(0.0, {})
        reals = [v.name for v in unit.md.modelVariables if v.type == "Real"]
        rows, t = [unit.get_real([unit.vr(n) for n in reals])], 0.0
        for _ in range(steps):
            unit.do_step(t, H)
            t += H
            rows.append(unit.get_real([unit.vr(n) for n in reals]))
    finally:
        unit.close()
    ours = np.array(rows)
    np.testing.assert_allclose(out["time"], H * np.arange(steps + 1), rtol=1e-5, atol=0)
    for i, name in enumerate(reals):
        column = out[f"instance::{name}[REAL]"]
        tol = CSV_RESOLUTION * (1 + 1e-9) + 1e-15 * np.abs(ours[:, i])
        assert np.all(np.abs(column - ours[:, i]) <= tol), name
    work = {"PlanetaryGearTrain": "work_sun", "TorqueConverter": "work_pump"}[model]
    assert np.ptp(out[f"instance::{work}[REAL]"]) > 1  # the run did something: ~10 J


def test_ecos_runs_our_ssp_once_outputs_exist_in_initialization_mode(
    ecos, init_mode_ssp, tmp_path, master_lagged, master_jacobi
):
    """ecos reads our SSP and, with outputs valid in Initialization Mode, runs it:
    ``ecos simulate --path PRHTS.ssp --stepSize 7.474e-06 --stopTime 2.395417e-03`` with
    LD_PRELOAD=libpython and PYTHONHOME.  Its fixed-step loop moves data like libcosim's
    (outputs read after the step, transferred, then set), so it equals our lagged units
    to the CSV's 6 decimals (measured 4.99e-7) and differs from our Jacobi by the
    feedthrough lag (0.044).  No --parameterSet: ecos groups inline ParameterSets by
    name and ours are named per component; the FMU defaults equal the bindings to 16
    digits.  The shipped FMUs fail at the converter's fmi2ExitInitializationMode."""
    out = run_ecos(ecos, init_mode_ssp, N, tmp_path)
    np.testing.assert_allclose(out["time"], H * np.arange(N + 1), rtol=1e-5, atol=0)
    for name in DEFAULT_RECORD:
        column = out[name.replace(".", "::") + "[REAL]"][1:]
        tol = CSV_RESOLUTION * (1 + 1e-9) + 1e-12 * np.abs(master_lagged[name])
        assert np.all(np.abs(column - master_lagged[name]) <= tol), name
    assert 0.03 < max_diff(out["gear::x[REAL]"][1:], master_jacobi["gear.x"]) < 0.06
