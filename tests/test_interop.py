"""Our FMUs and SSP in other FMI hosts: libcosim (fixed-step and ECCO) and ecos.

All runs: the default point (period-1, Omega = 1.1), 20 mesh periods, macro step
H = T_m / 16 rounded to whole nanoseconds (libcosim's clock: 7474 ns), 8 RK4 sub-steps
per step in both FMUs (``run_values(params, 16)``).

What decides the agreement (docs/interop.md has the numbers and the commands):

* libcosim and ecos read every connected output after a step *before* setting any
  input.  The converter's torques depend directly on its input speeds, so in those hosts
  tau(t + H) is computed with the speeds of t and reaches the gear one step late; our
  master sets the new speeds first and then reads the torques.  That lag alone moves x
  by up to 0.0435 (x spans -1.75 .. -0.39) and triples the error against the monolithic
  reference; ``master_with_libcosim_transfers`` drives our units the lagging way and
  then agrees with libcosim to round-off.
* Both hosts copy every connected output to its input in Initialization Mode, before
  fmi2ExitInitializationMode, so they need outputs that are valid there.  The FMUs compute
  them from the start state implied by the parameters and inputs set so far
  (``ModelSlave.evaluable`` in fmu/runtime/slave.py), so every run here uses the shipped
  FMUs and SSP unchanged, connected from the start.
"""

import csv
import importlib.util
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from orchestration.cosim import run_values, write_prhts_ssp
from orchestration.cosim.fmu_unit import FmuUnit
from orchestration.cosim.master import CoSimulation
from orchestration.cosim.recorder import Recorder
from orchestration.interop.libcosim import (
    DEFAULT_RECORD,
    master_with_libcosim_transfers,
    run_in_subprocess,
)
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
SHIPPED_SSP = Path(__file__).resolve().parent.parent / "build" / "PRHTS.ssp"


def max_diff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


ROUND_OFF = 1e-12  # relative to the signal's largest magnitude


def assert_round_off(result, reference, what: str) -> None:
    """Every recorded signal agrees to round-off: the largest difference is at most
    ROUND_OFF x the signal's largest magnitude (measured <= 3e-14: x 5e-14 on |x| <= 1.75,
    the port works 3e-12 on |W| <= 263 J)."""
    for name in DEFAULT_RECORD:
        scale = float(np.max(np.abs(reference[name])))
        assert max_diff(result[name], reference[name]) <= ROUND_OFF * scale, (what, name)


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths) -> Path:
    return fmu_paths["TorqueConverter"].parent


def _same_zip_members(a: Path, b: Path) -> bool:
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        names = sorted(za.namelist())
        return names == sorted(zb.namelist()) and all(za.read(n) == zb.read(n) for n in names)


@pytest.fixture(scope="module")
def ssp(fmu_dir, tmp_path_factory) -> Path:
    """The shipped build/PRHTS.ssp (``python -m orchestration.cosim.system``), as is.  If it
    is missing or stale (its SSD or bundled FMUs differ from what build/fmu gives now) an
    up-to-date one is written to a temporary directory instead: build/ is left alone."""
    fresh = write_prhts_ssp(tmp_path_factory.mktemp("interop") / "PRHTS.ssp", fmu_dir)
    if SHIPPED_SSP.is_file() and _same_zip_members(SHIPPED_SSP, fresh):
        return SHIPPED_SSP
    warnings.warn(f"{SHIPPED_SSP} is missing or stale: testing a fresh copy", stacklevel=1)
    return fresh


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
    """Our units moved the libcosim / ecos way (the converter's torques one step late)."""
    return master_with_libcosim_transfers(sim, N * H, H, VALUES)


@pytest.fixture(scope="module")
def libcosim_fixed(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("libcosim") / "fixed.npz"
    return run_in_subprocess(out, ["--fmu-dir", fmu_dir, "--steps-per-period", M])


# --- a. libcosim fixed-step --------------------------------------------------------------
def test_libcosim_fixed_step_is_our_units_with_libcosims_transfer_order(
    libcosim_fixed, master_lagged, master_jacobi, x_ref
):
    """libcosim's fixed-step run of the shipped FMUs, connected from the start, equals to
    round-off our FMU units driven with its data flow: all outputs read after the step
    before any input is set, so the converter's feedthrough torque lags one step.  Against
    our master's Jacobi that lag is the whole difference; with the physical shaft damping
    the feedthrough is small, so it is 1.39e-4 in x (x spans about -1.75 .. -0.39; it was
    0.0435 with the former 5 N.m.s/rad pump-shaft damper), and both errors against the
    monolithic reference are 0.020 (libcosim 0.4 % larger).  Bands: +-8 % around the
    measured figures."""
    lc = libcosim_fixed
    assert lc.step_ns == STEP_NS and len(lc.time) == N
    np.testing.assert_allclose(lc.time, H * np.arange(1, N + 1), rtol=0, atol=1e-15)
    assert_round_off(lc, master_lagged, "libcosim fixed-step vs lagged units")

    x, x_jacobi = lc["gear.x"], master_jacobi["gear.x"]
    assert 1.38e-4 < max_diff(x, x_jacobi) < 1.66e-4  # measured 1.51e-4 (1.39e-4 before the
    # reference cut its steps at contact changes)
    err_lc, err_ours = max_diff(x, x_ref(lc.time)), max_diff(x_jacobi, x_ref(lc.time))
    assert 0.0185 < err_lc < 0.0217  # measured 0.0201
    assert 0.0184 < err_ours < 0.0216  # measured 0.0200
    assert 1.0 < err_lc / err_ours < 1.02  # measured 1.0038: the lag costs a little


# --- b. libcosim ECCO --------------------------------------------------------------------
def test_libcosim_ecco_adapts_the_step_to_the_bond_power_residual(
    fmu_dir, tmp_path, x_ref, libcosim_fixed, master_jacobi
):
    """ECCO (abs = rel tolerance 1e-3, steps H/32 .. 8H, power bonds sun/pump and
    input-shaft/turbine, declared with the connections before initialisation) keeps
    H = 7.47 us for the first two steps, then shrinks it and keeps adapting it (5-95 %:
    1.31 .. 3.56 us, median H/4.27; 1189 steps instead of 320): the bond power fluctuates
    at the mesh frequency all the time.  Its x error against the monolithic reference,
    0.0058, is about what libcosim's lagged Jacobi gives at that mean step (first order:
    0.0201 x 2.01 us / H = 0.0054; ratio 1.08), 0.29 of our Jacobi at H (0.0200).
    Measured with the physical shaft damping of docs/model.md.  Bands: about +-10 % around
    the measured figures."""
    out = tmp_path / "ecco.npz"
    run = run_in_subprocess(
        out,
        ["--fmu-dir", fmu_dir, "--algorithm", "ecco", "--steps-per-period", M]
        + ["--abs-tolerance", 1e-3, "--rel-tolerance", 1e-3, "--min-step", H / 32],
    )
    h = run.step_sizes
    p5, p95 = np.percentile(h, [5, 95])
    print(
        f"ECCO: {len(h)} steps, h min/median/max = {h.min() * 1e9:.0f}/"
        f"{np.median(h) * 1e9:.0f}/{h.max() * 1e9:.0f} ns, 5-95 % {p5 * 1e9:.0f}.."
        f"{p95 * 1e9:.0f} ns, mean {np.mean(h) * 1e9:.0f} ns (H = {STEP_NS} ns)"
    )
    assert run.time[-1] >= N * H - 1e-12
    np.testing.assert_allclose(h[:2], H, rtol=0, atol=1e-12)  # the start: H twice
    assert h.min() >= H / 32 - 1e-9 and h.max() <= 8 * H + 1e-9
    settled = h[20:]  # after the start-up transient
    assert settled.min() > 2 * H / 32 and settled.max() < H  # measured 1.12 .. 5.90 us
    assert np.ptp(settled) > 2 * np.median(h)  # adaptive: ptp 4.78 us, median 1.75 us
    assert 1.18e-6 < p5 < 1.44e-6 and 3.2e-6 < p95 < 3.9e-6  # measured 1.31, 3.56 us
    assert 1070 < len(h) < 1310  # measured 1189
    assert H / 4.7 < np.median(h) < H / 3.9  # measured H / 4.27

    err = max_diff(run["gear.x"], x_ref(run.time))
    err_fixed = max_diff(libcosim_fixed["gear.x"], x_ref(libcosim_fixed.time))
    err_ours = max_diff(master_jacobi["gear.x"], x_ref(libcosim_fixed.time))
    assert 0.0052 < err < 0.0064  # measured 0.0058
    assert err < 0.35 * err_ours  # measured 0.29
    assert 0.95 < err / (err_fixed * np.mean(h) / H) < 1.2  # measured 1.078
    for (a, b), (low, high) in (
        # measured 7.75e-6 and -1.65e-6 (2.43e-6 and -1.82e-6 before the gear train cut its
        # steps at contact changes: ECCO's steps are not whole fractions of the mesh period)
        (("gear.work_sun", "converter.work_pump"), (6.2e-6, 9.3e-6)),
        (("gear.work_input", "converter.work_turbine"), (-2.0e-6, -1.3e-6)),
    ):
        residual = (run[a][-1] + run[b][-1]) / abs(run[a][-1])
        assert low < residual < high, (a, residual)


# --- libcosim's SSP loader ----------------------------------------------------------------
def test_libcosim_ssp_loader_runs_our_ssp(ssp, tmp_path, master_lagged, libcosim_fixed):
    """libcosim's own SSP loader reads the shipped SSP (components, connections, inline
    ParameterBindings), connects from the start, and equals our lagged units to round-off
    (x: 5.3e-14); it is bit-identical to the fixed-step run that test (a) builds by hand
    (measured difference 0)."""
    run = run_in_subprocess(tmp_path / "ssp.npz", ["--ssp", ssp, "--steps-per-period", M])
    assert run.step_ns == STEP_NS and len(run.time) == N
    np.testing.assert_allclose(run.time, libcosim_fixed.time, rtol=0, atol=1e-15)
    assert_round_off(run, master_lagged, "libcosim SSP loader vs lagged units")
    assert_round_off(run, libcosim_fixed, "libcosim SSP loader vs libcosim fixed-step")


# --- c. ecos -----------------------------------------------------------------------------
def ecos_environment() -> dict:
    """A plain environment for a non-Python host: no LD_PRELOAD, no PYTHONHOME, and a PATH
    whose python3 is not the one that built the FMUs (with PythonFMU's binaries this made
    libpython take Debian's standard library, where math is no module, and
    fmi2Instantiate failed).  Our export library loads the libpython the FMUs were built
    with (RTLD_GLOBAL) and starts it with that Python's home (docs/interop.md)."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    env["PATH"] = "/usr/bin:/bin"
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


def test_ecos_runs_our_ssp(ecos, ssp, tmp_path, master_lagged, master_jacobi):
    """ecos runs the shipped SSP: ``ecos simulate --path PRHTS.ssp --stepSize 7.474e-06
    --stopTime 2.395417e-03`` in a plain environment (``ecos_environment``).  Its fixed-step
    loop moves data like libcosim's (outputs read after the step, transferred, then set),
    so it equals our lagged units to the CSV's 6 decimals (measured 4.99e-7, i.e. the
    rounding) and differs from our Jacobi by the feedthrough lag (1.4e-4 in x).  No
    --parameterSet: ecos groups inline ParameterSets by name and ours are named per
    component; the FMU defaults equal the bindings to 16 digits."""
    out = run_ecos(ecos, ssp, N, tmp_path)
    np.testing.assert_allclose(out["time"], H * np.arange(N + 1), rtol=1e-5, atol=0)
    for name in DEFAULT_RECORD:
        column = out[name.replace(".", "::") + "[REAL]"][1:]
        tol = CSV_RESOLUTION * (1 + 1e-9) + ROUND_OFF * np.abs(master_lagged[name])
        assert np.all(np.abs(column - master_lagged[name]) <= tol), name
    # the feedthrough lag of the physical shaft dampers: measured 1.396e-4 (+-8 %); it was
    # 0.0435 with the former 5 N.m.s/rad pump-shaft damper
    assert 1.38e-4 < max_diff(out["gear::x[REAL]"][1:], master_jacobi["gear.x"]) < 1.66e-4


def test_libcosim_ssp_loader_takes_the_default_step_from_our_ssp(ssp):
    """The SSP's default experiment carries libcosim's fixed-step algorithm and the default
    macro step T_m/16, so libcosim's loader needs no step size (without it libcosim had no
    algorithm and crashed).  In a child process: a crash there fails only this test."""
    script = textwrap.dedent(
        f"""
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        log_output_level(CosimLogLevel.WARNING)
        execution = CosimExecution.from_ssp_file({str(ssp)!r})
        for _ in range(3):
            assert execution.step()
        print(execution.status().current_time)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert int(proc.stdout.split()[-1]) == 3 * STEP_NS
