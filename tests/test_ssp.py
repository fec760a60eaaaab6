"""The SSP system file, FMPy's SSP simulator, and the orchestrator's error handling."""

import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd

from orchestration.cosim import run_values
from orchestration.cosim.fmu_unit import FmuUnit
from orchestration.cosim.master import CoSimulation
from orchestration.cosim.recorder import Recorder
from orchestration.cosim.ssp import Connection, read_ssp, write_ssp
from orchestration.cosim.system import BONDS, CONNECTIONS, write_prhts_ssp
from orchestration.errors import CoSimulationError
from prhts import SystemParams, solve_operating_point


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


def test_ssd_is_valid_ssp_1_0(ssp):
    ssd = read_ssd(str(ssp), validate=True)  # FMPy validates against the SSP 1.0 schema
    assert {c.name for c in ssd.system.elements} == {"gear", "converter"}
    assert len(ssd.system.connections) == 4


def test_roundtrip_keeps_connections_parameters_and_bonds(ssp):
    system = read_ssp(ssp)
    assert system.connections == CONNECTIONS
    assert system.bonds == BONDS
    gear = system.components["gear"].parameters
    op = solve_operating_point(SystemParams())
    assert gear["Omega"] == SystemParams().gear.Omega
    assert gear["n_planets"] == 3 and isinstance(gear["n_planets"], int)
    assert gear["omega_carrier_start"] == pytest.approx(op.omega_carrier, rel=1e-15)
    assert system.components["converter"].connectors["tau_pump"] == ("output", "N.m")


def test_fmpy_simulate_ssp_runs_our_system(ssp):
    """FMPy's SSP simulator runs the file. It starts every connector at 0 (not at the
    start values), so its first step kicks the drive train; the speeds settle back (the
    lightly damped driveline, shaft modes at damping ratios 0.014-0.02, still rings by
    ~0.15 % in the carrier speed after 60 mesh periods)."""
    params = SystemParams()
    period = params.gear.mesh_period
    res = simulate_ssp(str(ssp), stop_time=60 * period, step_size=period / 16)
    tail = res[-16 * 10 :]
    op = solve_operating_point(params)
    assert np.mean(tail["gear.omega_carrier"]) == pytest.approx(op.omega_carrier, rel=3e-3)
    assert np.mean(tail["gear.omega_sun"]) == pytest.approx(op.omega_sun, rel=1e-2)
    assert res["converter.omega_pump"][0] == res["gear.omega_sun"][0]


def test_unknown_variable_in_ssp_names_it(ssp, tmp_path):
    system = read_ssp(ssp)
    system.connections[0] = Connection("gear", "omega_sunn", "converter", "omega_pump")
    fmus = {n: c.source for n, c in system.components.items()}
    for comp in system.components.values():
        comp.source = f"resources/{comp.source.rsplit('/', 1)[-1]}"
    bad = write_ssp(tmp_path / "bad.ssp", system, fmus)
    with pytest.raises(CoSimulationError, match="gear: no variable named 'omega_sunn'"):
        CoSimulation.from_ssp(bad)


def test_unknown_parameter_value_names_it(ssp):
    with (
        CoSimulation.from_ssp(ssp) as sim,
        pytest.raises(CoSimulationError, match="converter: no variable named 'J_pumpp'"),
    ):
        sim.run(1e-4, 1e-5, values={"converter": {"J_pumpp": 1.0}})


def test_missing_and_corrupt_files(ssp, tmp_path):
    with pytest.raises(CoSimulationError, match="FMU file not found"):
        FmuUnit("gear", tmp_path / "none.fmu")
    with pytest.raises(CoSimulationError, match="SSP file not found"):
        read_ssp(tmp_path / "none.ssp")
    broken = tmp_path / "broken.ssp"
    broken.write_bytes(b"not a zip")
    with pytest.raises(CoSimulationError, match="not a readable SSP"):
        read_ssp(broken)
    no_fmu = tmp_path / "nofmu.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(no_fmu, "w") as dst:
        dst.writestr("SystemStructure.ssd", src.read("SystemStructure.ssd"))
    with pytest.raises(CoSimulationError, match="FMU resources/PlanetaryGearTrain.fmu is missing"):
        read_ssp(no_fmu)


def test_fmu_error_mid_run_keeps_partial_results(ssp, monkeypatch):
    """A non-finite sun speed at step 40 reaches the converter and, through its
    feedthrough torque, the gear train, which returns an error status: the run stops
    with one line naming the FMU, the call, the time and the reason, and keeps the 40
    steps already computed."""
    params = SystemParams()
    period = params.gear.mesh_period
    with CoSimulation.from_ssp(ssp) as sim:
        gear = sim.units["gear"]
        real_reader = gear.real_reader  # what the master reads outputs with
        sun_vr = gear.vr("omega_sun")

        def poisoned_reader(vrs):
            read = real_reader(vrs)

            def poisoned():
                values = list(read())
                if sun_vr in vrs and gear.time >= 40 * period / 16 - 1e-12:
                    values = [
                        math.nan if vr == sun_vr else v for vr, v in zip(vrs, values, strict=True)
                    ]
                return values

            return poisoned

        monkeypatch.setattr(gear, "real_reader", poisoned_reader)
        with pytest.raises(CoSimulationError) as err:
            sim.run(
                10 * period,
                period / 16,
                values=run_values(params, 16),
                recorder=Recorder(["gear.x"]),
            )
    message = str(err.value)
    # the converter refuses the non-finite speed as it is set, before any step uses it
    assert message.startswith("converter: fmi2SetReal returned ERROR at t = 0.000298976853 s")
    assert message.endswith("omega_pump must be finite (got nan)")
    partial = err.value.partial
    assert partial is not None and partial.steps == 40
    assert len(partial["gear.x"]) == 41 and np.all(np.isfinite(partial["gear.x"]))


@pytest.mark.parametrize(
    "args,expected,code",
    [
        (["--set", "Omegaa=1.2"], "error: unknown parameter 'Omegaa'; did you mean Omega?", 2),
        (["--set", "zeta=-0.1"], "error: GearTrainParams.zeta must be in [0, 1) (got -0.1)", 2),
        (["--steps-per-period", "7"], "error: --steps-per-period must divide 128 (got 7)", 2),
        (["--record", "gear.nothing"], "error: gear: no variable named 'nothing'", 2),
        (
            ["--ssp", "missing.ssp"],
            "error: SSP file not found: missing.ssp (give --ssp, or make one: prhts build-fmus "
            "--out build/fmu && prhts ssp --fmu-dir build/fmu --out build/PRHTS.ssp)",
            2,
        ),
    ],
)
def test_cli_rejects_bad_arguments_with_one_line(ssp, tmp_path, args, expected, code):
    cmd = [
        sys.executable,
        "-m",
        "orchestration.cosim.run",
        "--ssp",
        str(ssp),
        "--periods",
        "2",
        "--out",
        str(tmp_path / "r"),
        *args,
    ]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == code  # 2: bad input found before any work; 1: failed work
    assert out.stderr.strip().splitlines()[0] == expected


def test_cli_writes_time_series_and_figure(ssp, tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "orchestration.cosim.run",
        "--ssp",
        str(ssp),
        "--periods",
        "5",
        "--out",
        str(tmp_path / "r"),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    data = np.genfromtxt(tmp_path / "r" / "run.csv", delimiter=",", names=True)
    assert len(data) == 5 * 16 + 1 and "gearx" in data.dtype.names
    assert (tmp_path / "r" / "run.png").stat().st_size > 10_000
    assert "bond sun/pump" in out.stdout


def test_closing_a_simulation_removes_what_it_extracted(ssp):
    """The SSP's and the FMUs' temporary folders go with the simulation."""
    sim = CoSimulation.from_ssp(ssp)
    folders = [sim.system.workdir, *(Path(u.directory) for u in sim.units.values())]
    assert all(Path(f).is_dir() for f in folders)
    sim.close()
    assert not any(Path(f).exists() for f in folders)


CRAFTED = {  # what replaces what in the SSD -> the one-line reason
    "absolute source": (
        'source="resources/PlanetaryGearTrain.fmu"',
        'source="/etc/PlanetaryGearTrain.fmu"',
        "lies outside the SSP package",
    ),
    "source out of the package": (
        'source="resources/PlanetaryGearTrain.fmu"',
        'source="' + "/".join([".."] * 2) + '/PlanetaryGearTrain.fmu"',  # two folders up
        "lies outside the SSP package",
    ),
    "no source": ('source="resources/PlanetaryGearTrain.fmu"', "", "has no source"),
    "a value that is no number": ('value="', 'value="abc', "malformed SystemStructure.ssd"),
    "a start time that is no number": ('startTime="', 'startTime="x', "malformed"),
    # well-formed, but not the PRHTS system: refused before any point is computed
    "a parameter no FMU has": (
        '<ssv:Parameter name="zeta">',
        '<ssv:Parameter name="zetaa">',
        "parameter 'zetaa' is no variable of PlanetaryGearTrain",
    ),
    "the gear train's FMU swapped": (
        'source="resources/PlanetaryGearTrain.fmu"',
        'source="resources/TorqueConverter.fmu"',
        "component gear is TorqueConverter, not PlanetaryGearTrain",
    ),
    "a component renamed everywhere": (
        '"gear"',
        '"gearbox"',
        "the PRHTS system has gear and converter",
    ),
}


def _crafted(ssp, tmp_path, old, new):
    out = tmp_path / "crafted.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = data.decode().replace(old, new).encode()  # every occurrence
            dst.writestr(item, data)
    return out


@pytest.mark.parametrize("case", sorted(CRAFTED))
def test_a_crafted_ssp_is_refused_in_one_line_before_anything_is_written(
    fmu_paths, tmp_path, capsys, case
):
    from orchestration.sweep import main

    old, new, reason = CRAFTED[case]
    ssp = write_prhts_ssp(tmp_path / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent)
    crafted = _crafted(ssp, tmp_path, old, new)
    out = tmp_path / "never.nc"
    code = main(["--ssp", str(crafted), "--points", "2", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1 and err[0].startswith("error: ") and reason in err[0], err
    assert not out.exists() and not (tmp_path / "never.nc.parts").exists()


def test_the_run_figure_says_what_was_run(tmp_path, monkeypatch):
    """run.png carries a title with the point and the master (it had none)."""
    from matplotlib.figure import Figure

    from orchestration.cosim.run import plot

    csv = tmp_path / "run.csv"
    csv.write_text("time,gear.x,gear.x_dot\n0,0.1,0.2\n1e-4,0.2,0.1\n2e-4,0.1,0.0\n3e-4,0.0,-0.1\n")
    titles = []
    monkeypatch.setattr(
        Figure, "savefig", lambda self, *a, **k: titles.append(self._suptitle.get_text())
    )
    plot(csv, tmp_path / "run.png", "prhts run: Omega = 1.2, zeta = 0.035")
    assert titles == ["prhts run: Omega = 1.2, zeta = 0.035"]
