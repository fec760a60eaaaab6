"""--section-phase: the Poincaré section at t = (k + phase) T_m, for both engines; part of a
sweep's identity only when not 0 (a sweep at the default phase is the sweep it was)."""

import dataclasses

import numpy as np
import pytest

from orchestration.cosim import CoSimulation, Recorder, run_values
from orchestration.cosim.engine import CoSimEngine
from orchestration.cosim.system import write_prhts_ssp
from orchestration.errors import CoSimulationError
from orchestration.sweeps.config import SweepConfig
from orchestration.sweeps.point import compute_point
from prhts import SystemParams, monolithic
from prhts.engine import MonolithicEngine, shift_phase

PARAMS = SystemParams().replace(Omega=1.1)  # P1: a section that depends on its phase
PERIOD = PARAMS.gear.mesh_period


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


def _at(t, values, times):
    """``values`` at the sample ``times`` of a run recorded at times ``t``."""
    index = [int(np.argmin(np.abs(t - s))) for s in times]
    np.testing.assert_allclose(t[index], times, rtol=0, atol=1e-9 * PERIOD)
    return values[index]


def test_the_monolithic_section_at_a_phase_is_the_trajectory_at_the_shifted_times():
    engine = MonolithicEngine(PARAMS)
    shift_phase(engine, 0.25)
    section = engine.advance(6)
    shifted = (np.arange(1, 7) + 0.25) * PERIOD
    np.testing.assert_allclose(section.t, shifted, rtol=1e-13)
    run = monolithic.simulate(PARAMS, periods=7, record_every=8)  # 16 samples a period
    np.testing.assert_allclose(section.x, _at(run.t, run["x"], shifted), rtol=1e-10, atol=1e-12)
    at_zero = _at(run.t, run["x"], shifted - 0.25 * PERIOD)
    assert np.min(np.abs(section.x - at_zero)) > 1e-3  # another section, not the same one


def test_a_sweep_point_at_a_phase_samples_the_shifted_times_with_either_engine(ssp):
    kw = dict(transient=300, record=40, max_transient=300, section_phase=0.25, ssp=str(ssp))
    for engine, m in (("monolithic", 128), ("cosim", 16)):
        config = SweepConfig("Omega", 1.1, 1.2, 2, engine=engine, **kw)
        point = compute_point(config.spec(1.1))
        assert point.label != "failed", point.error
        if engine == "monolithic":  # P1 at every phase (the shooting maps it to t = k T_m)
            assert (point.label, point.settled_by) == ("P1", "floquet")
        periods = point.transient + 40
        shifted = (np.arange(point.transient + 1, periods + 1) + 0.25) * PERIOD
        if engine == "monolithic":
            run = monolithic.simulate(PARAMS, periods=periods + 1, record_every=32)
            direct = _at(run.t, run["x"], shifted)
            np.testing.assert_allclose(point.x, direct, rtol=1e-10, atol=1e-12)
        else:  # the master itself, every macro step recorded
            with CoSimulation.from_ssp(ssp) as sim:
                rec = Recorder(["gear.x"])
                sim.start(PERIOD / m, values=run_values(PARAMS, m))
                sim.advance((periods + 1) * m, rec)
                t, values = rec.arrays()
            np.testing.assert_array_equal(point.x, _at(t, values["gear.x"], shifted))
        zero = compute_point(dataclasses.replace(config.spec(1.1), section_phase=0.0))
        assert abs(np.mean(point.x) - np.mean(zero.x)) > 1e-3  # a different section


def test_cosim_engine_shift_moves_the_section_times(ssp):
    with CoSimEngine(str(ssp), PARAMS) as engine:
        shift_phase(engine, 0.5)
        np.testing.assert_allclose(engine.advance(2).t, [1.5 * PERIOD, 2.5 * PERIOD], rtol=1e-12)


@pytest.mark.parametrize(
    ("engine", "phase", "says"),
    [
        ("cosim", 0.3, "a multiple of 1/16 of the mesh period (got 0.3)"),
        ("monolithic", 1.0, "must be in [0, 1)"),
        ("monolithic", -0.25, "must be in [0, 1)"),
        ("monolithic", 1 / 3, "a multiple of 1/128"),
    ],
)
def test_a_phase_off_the_step_times_is_refused(ssp, engine, phase, says):
    config = SweepConfig("Omega", 1.0, 1.6, 3, engine=engine, ssp=str(ssp), section_phase=phase)
    with pytest.raises(CoSimulationError, match="--section-phase") as err:
        config.validate()
    assert says in str(err.value)


def test_the_phase_is_part_of_the_identity_only_when_not_zero(ssp):
    """At the default phase the manifest has exactly the keys it had before the option
    existed (so the main job's results resume); another phase is another sweep."""
    base = dict(engine="monolithic", ssp=str(ssp))
    default = SweepConfig("Omega", 1.0, 1.6, 3, **base).manifest()
    explicit = SweepConfig("Omega", 1.0, 1.6, 3, section_phase=0.0, **base).manifest()
    shifted = SweepConfig("Omega", 1.0, 1.6, 3, section_phase=0.5, **base).manifest()
    assert default == explicit and "section_phase" not in default
    before = {f.name for f in dataclasses.fields(SweepConfig)} - {"section_phase", "ssp_starts"}
    assert set(default) == before | {"code"}
    assert shifted == {**default, "section_phase": 0.5}
