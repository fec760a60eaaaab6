"""Start values edited in an SSP are the run's, as in any SSP tool: the FMUs of a sweep point
(and of prhts run) start from them; the sweep's identity carries them; what the co-simulation
cannot honour (substeps, set by the macro step) and check (whose monolithic reference starts
on the operating point) refuse them in one line."""

import dataclasses

import numpy as np
import pytest

from orchestration.cosim import CoSimulation, Recorder, run_values
from orchestration.cosim.engine import CoSimEngine
from orchestration.cosim.ssp import write_ssp
from orchestration.cosim.system import (
    CONVERTER,
    FMU_FILES,
    edited_start_values,
    prhts_system,
    ssp_values,
    write_prhts_ssp,
)
from orchestration.errors import CoSimulationError
from orchestration.sweeps.config import SweepConfig
from orchestration.sweeps.point import compute_point
from prhts import SystemParams, solve_operating_point
from prhts import gear_train as gt
from prhts.operating_point import converter_static_state

M = 16  # macro steps per mesh period (the default)


def _ssp(fmu_dir, path, **edits):
    """The PRHTS SSP with some converter bindings edited (as by hand or another tool)."""
    system = prhts_system(fmu_dir)
    system.components[CONVERTER].parameters.update(edits)
    return write_ssp(path, system, {name: fmu_dir / f for name, f in FMU_FILES.items()})


@pytest.fixture(scope="module")
def ssps(fmu_paths, tmp_path_factory):
    tmp, fmu_dir = tmp_path_factory.mktemp("ssp"), fmu_paths["TorqueConverter"].parent
    op = solve_operating_point(SystemParams())
    slow = 0.9 * op.omega_sun  # the pump shaft starts 10 % below its operating speed
    return {
        "default": write_prhts_ssp(tmp / "default.ssp", fmu_dir),
        "zeta": write_prhts_ssp(tmp / "zeta.ssp", fmu_dir, SystemParams().replace(zeta=0.07)),
        "edited": _ssp(fmu_dir, tmp / "edited.ssp", omega_pump_start=slow),
        "substeps": _ssp(fmu_dir, tmp / "substeps.ssp", substeps=3),
        "slow": slow,
    }


def test_only_values_other_than_prhts_ssp_writes_count_as_edited(ssps):
    assert ssp_values(ssps["default"]) == ({}, {})
    assert ssp_values(ssps["zeta"]) == ({"zeta": 0.07}, {})  # its start values: its own
    assert ssp_values(ssps["edited"]) == ({}, {CONVERTER: {"omega_pump_start": ssps["slow"]}})


def test_the_fmus_start_from_an_edited_start_value(ssps):
    """The converter's start state is the steady flow at the edited pump speed (what the
    reference's converter_static_state gives for it), not the operating point's."""
    params = SystemParams()
    op = solve_operating_point(params)
    n_gear = gt.n_states(params.gear.n_planets)
    pc = params.converter.pack()
    with CoSimEngine(str(ssps["edited"])) as edited, CoSimEngine(str(ssps["default"])) as default:
        np.testing.assert_allclose(
            edited.get_state()[n_gear:],
            converter_static_state(pc, ssps["slow"], op.omega_carrier),
            rtol=1e-12,
            atol=1e-12,
        )
        np.testing.assert_allclose(
            default.get_state()[n_gear:],
            converter_static_state(pc, op.omega_sun, op.omega_carrier),
            rtol=1e-12,
            atol=1e-12,
        )
        assert not np.allclose(edited.get_state(), default.get_state())


def test_a_sweep_point_on_an_edited_ssp_is_the_fmus_started_at_that_value(ssps):
    """The point's section equals the master run directly with the start value given to
    the FMU instances (on the unedited SSP), and differs from the unedited start."""
    kw = dict(engine="cosim", transient=0, record=40, max_transient=0)
    points = {}
    for name in ("edited", "default"):
        config = SweepConfig("Omega", 1.05, 1.2, 2, ssp=str(ssps[name]), **kw)
        points[name] = compute_point(config.spec(1.05))
        assert points[name].label != "failed", points[name].error
    params = SystemParams().replace(Omega=1.05)
    values = run_values(params, M)
    values[CONVERTER]["omega_pump_start"] = ssps["slow"]
    periods = points["edited"].transient + 40
    period = params.gear.mesh_period
    with CoSimulation.from_ssp(ssps["default"]) as sim:
        rec = Recorder(["gear.x"], every=M)
        sim.start(period / M, values=values)
        sim.advance(periods * M, rec)
        direct = rec.arrays()[1]["gear.x"][-40:]
    np.testing.assert_array_equal(points["edited"].x, direct)
    assert not np.allclose(points["edited"].x[:5], points["default"].x[:5])


def test_the_edited_start_values_are_part_of_the_sweeps_identity_only_when_there_are_any(ssps):
    default = SweepConfig("Omega", 1.0, 1.6, 3, ssp=str(ssps["default"])).manifest()
    edited = SweepConfig("Omega", 1.0, 1.6, 3, ssp=str(ssps["edited"])).manifest()
    assert "ssp_starts" not in default  # a sweep of an unedited SSP: the identity it had
    assert edited["ssp_starts"] == {CONVERTER: {"omega_pump_start": ssps["slow"]}}
    assert set(edited) - set(default) == {"ssp_starts"}
    left_out = {f.name for f in dataclasses.fields(SweepConfig)} - set(default)
    assert left_out == {"ssp_starts", "section_phase"}  # (at their defaults: not the identity)


def test_what_cannot_be_honoured_is_refused_in_one_line(ssps, capsys):
    config = SweepConfig("Omega", 1.0, 1.6, 3, ssp=str(ssps["substeps"]), transient=10)
    with pytest.raises(CoSimulationError, match=r"binds converter\.substeps = 3, but"):
        config.validate()
    from orchestration.cli import main

    assert main(["check", "--ssp", str(ssps["edited"])]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "start values edited in the SSP (converter.omega_pump_start)" in err


def test_edited_start_values_of_a_system_read_from_its_bindings(ssps):
    """The function the engine and prhts run call on the loaded system: the same answer."""
    with CoSimulation.from_ssp(ssps["edited"]) as sim:
        assert edited_start_values(sim.system) == {CONVERTER: {"omega_pump_start": ssps["slow"]}}
