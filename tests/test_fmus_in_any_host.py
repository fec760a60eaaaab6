"""The FMUs as a stranger's host uses them: any communication step, FMI's own input
interpolation, FMU states restored into fresh instances, wrong communication points, bad
strings and misused state pointers."""

import ctypes

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

from orchestration.interop import host_steps
from prhts import SystemParams, fmu_ode

from .fmu_host import Host

MODELS = ("PlanetaryGearTrain", "TorqueConverter")
H = SystemParams().gear.mesh_period / 16


@pytest.fixture(scope="module")
def fine(fmu_paths):
    """Each FMU standalone to 0.05 s at a communication step of 1 us (internal steps
    finer still), and the largest |value| of each output on the way."""
    return {model: host_steps.fine_run(fmu_paths[model]) for model in MODELS}


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("interval", host_steps.INTERVALS)
def test_any_communication_step_gives_the_fine_answer(fmu_paths, fine, model, interval):
    """The internal step is bounded by the dynamics, not by the host's step: at every
    output interval from 1e-5 s, and in one step of 0.05 s, every output ends within 1 %
    (of its largest value) of the fine-step run."""
    errors = host_steps.end_errors(fmu_paths[model], interval, fine[model])
    assert max(errors.values()) <= 0.01, errors


@pytest.mark.parametrize("scale", [{"omega_turbine": 3.0}, {"omega_pump": 0.5}], ids=str)
def test_the_converter_off_its_operating_point_at_any_host_step(fmu_paths, scale):
    """Inputs held away from the start state's speeds (the flow stops and stays at rest;
    the clutch releases the stator): FMPy's simulate_fmu at every host step gives the
    fine answer to 2e-4 of each output's largest value (measured: 2.6e-5 at most; before
    the converter's events were located, 1.6 and 4e-2)."""
    path = fmu_paths["TorqueConverter"]
    start = host_steps.held_inputs(path, scale)
    fine = host_steps.fine_run(path, start=start)
    for interval in host_steps.INTERVALS:
        errors = host_steps.end_errors(path, interval, fine, start=start)
        assert max(errors.values()) <= 2e-4, (interval, errors)


def test_host_steps_refuses_an_unknown_input_and_a_bad_factor(fmu_paths):
    path = str(fmu_paths["TorqueConverter"])
    for bad in ("tau_sun=2", "omega_pump=x"):
        with pytest.raises(SystemExit) as exit_:
            host_steps.main([path, "--scale", bad])
        assert exit_.value.code == 2


@pytest.fixture
def fmpy_derivative_slots(monkeypatch):
    """FMPy 0.3.32's Input keeps 9 derivative slots per group of continuous inputs,
    whatever their number, so set_input_derivatives=True fails ("Can only assign sequence
    of same size") for any FMU without exactly 9: give each group one slot per input."""
    import fmpy.simulation as simulation

    original = simulation.Input.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        if not hasattr(self, "continuous"):  # (no input signals)
            return
        self.continuous = [
            c._replace(derivatives=(type(c.derivatives)._type_ * len(c.vrs))())
            if len(c.derivatives) != len(c.vrs)
            else c
            for c in self.continuous
        ]

    monkeypatch.setattr(simulation.Input, "__init__", init)


def ramp_run(path, ramp: bool):
    """FMPy's simulate_fmu of the FMU at ``path`` to 2 ms, with (``ramp``) the first input
    ramped by 5 % through set_input_derivatives=True, or with no input signal."""
    md = read_model_description(str(path))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    starts = [float(v.start) for v in inputs]
    ramp_end = [starts[0] * 1.05, *starts[1:]]  # the first input ramps, the others are held
    signal = np.array(
        [(0.0, *starts), (2e-3, *ramp_end)],
        dtype=[("time", float)] + [(v.name, float) for v in inputs],
    )
    return simulate_fmu(
        str(path),
        stop_time=2e-3,
        output_interval=1e-4,
        input=signal if ramp else None,
        set_input_derivatives=ramp,
    )


@pytest.mark.parametrize("model", MODELS)
def test_set_input_derivatives_is_accepted_by_fmpy(fmu_paths, fmpy_derivative_slots, model):
    """canInterpolateInputs: FMPy's simulate_fmu(..., set_input_derivatives=True) runs
    them, with a ramp on the first input, and the ramp moves the result."""
    md = read_model_description(str(fmu_paths[model]))
    assert md.coSimulation.canInterpolateInputs
    assert not [v.name for v in md.modelVariables if v.name.endswith("_rate")]
    runs = [ramp_run(fmu_paths[model], ramp) for ramp in (True, False)]
    out = host_steps.outputs(fmu_paths[model])[0]
    assert np.all(np.isfinite(runs[0][out]))
    assert runs[0][out][-1] != runs[1][out][-1]


def test_a_step_longer_than_allowed_is_refused_and_the_instance_goes_on(fmu_paths):
    host = Host(fmu_paths["PlanetaryGearTrain"], "long")
    host.init()
    h_max = host.get("max_internal_step")[0]
    assert (
        0 < h_max <= SystemParams().gear.mesh_period / fmu_ode.STEPS_PER_MESH_PERIOD * (1 + 1e-12)
    )
    with pytest.raises(FMICallException) as err:
        host.fmu.doStep(0.0, 1e4)
    assert err.value.status == 3
    assert "internal RK4 steps" in host.messages() and "use shorter" in host.messages()
    host.fmu.doStep(0.0, H)
    assert np.all(np.isfinite(host.get("x", "omega_sun")))
    host.close()


def test_input_derivatives_are_checked(fmu_paths):
    host = Host(fmu_paths["TorqueConverter"], "derivatives")
    host.init()
    vr = host.vr["omega_pump"]
    for vrs, orders, values, reason in (
        ([vr], [2], [1.0], "first order only"),
        ([host.vr["tau_pump"]], [1], [1.0], "is not a Real input"),
        ([vr], [1], [float("nan")], "must be finite"),
    ):
        with pytest.raises(FMICallException) as err:
            host.fmu.setRealInputDerivatives(vrs, orders, values)
        assert err.value.status == 3
        assert reason in host.messages(), host.messages()
    host.fmu.doStep(0.0, H)  # refused derivatives leave the instance usable
    host.close()


@pytest.mark.parametrize("variant", ["pythonfmu", "native"])
def test_a_state_restores_into_a_fresh_instance(request, variant):
    """A serialized Step Complete state set into a just-instantiated instance brings it to
    Step Complete at the state's time (fmusim's --initial-fmu-state-file); it goes on as
    the original does."""
    paths = request.getfixturevalue("fmu_paths" if variant == "pythonfmu" else "native_paths")
    path = paths["PlanetaryGearTrain"]
    first = Host(path, "original")
    first.init()
    for k in range(10):
        first.fmu.doStep(k * H, H)
    state = first.fmu.getFMUstate()
    blob = bytes(first.fmu.serializeFMUstate(state))
    first.fmu.freeFMUstate(state)
    fresh = Host(path, "fresh")  # instantiated only
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    for host in (first, fresh):
        for k in range(10, 20):
            host.fmu.doStep(k * H, H)
    assert fresh.get("x", "x_dot", "omega_sun") == first.get("x", "x_dot", "omega_sun")
    for host in (first, fresh):
        host.close()


@pytest.mark.parametrize("variant", ["pythonfmu", "native"])
def test_a_string_that_is_not_utf8_is_an_error_and_the_instance_stays(request, variant):
    """No variable is a String: any fmi2SetString is refused before its text is read."""
    paths = request.getfixturevalue("fmu_paths" if variant == "pythonfmu" else "native_paths")
    host = Host(paths["TorqueConverter"], "strings")
    host.init()
    host.fmu.doStep(0.0, H)
    raw = host.fmu.dll.fmi2SetString
    status = raw(
        host.fmu.component,
        (ctypes.c_uint * 1)(0),
        1,
        (ctypes.c_char_p * 1)(b"\xff\xfe not UTF-8"),
    )
    assert status == 3
    assert "is of type Real, not String" in host.messages()
    host.fmu.doStep(H, H)  # the instance goes on
    host.fmu.reset()  # and resets
    host.init()
    host.fmu.doStep(0.0, H)
    host.close()


@pytest.mark.parametrize("variant", ["pythonfmu", "native"])
def test_state_pointers_are_checked_without_reading_through_them(request, variant):
    """A freed state is an error, not a read of freed memory; a live state passed where its
    address belongs (as fmusim 0.0.39 does to fmi2FreeFMUstate) is recognised by its value
    alone and freed, with a warning, so that fmusim's FMU-state workflow runs."""
    paths = request.getfixturevalue("fmu_paths" if variant == "pythonfmu" else "native_paths")
    host = Host(paths["TorqueConverter"])
    host.init()
    freed = host.fmu.getFMUstate()
    host.fmu.freeFMUstate(freed)
    with pytest.raises(FMICallException):
        host.fmu.setFMUstate(freed)
    kept, misused = host.fmu.getFMUstate(), host.fmu.getFMUstate()
    as_address = ctypes.cast(misused, ctypes.POINTER(ctypes.c_void_p))
    assert host.fmu.dll.fmi2FreeFMUstate(host.fmu.component, as_address) == 0  # fmi2OK
    assert any(s == 1 and "instead of its address" in text for s, text in host.log), host.log
    with pytest.raises(FMICallException):  # freed: no longer a live state
        host.fmu.setFMUstate(misused)
    host.fmu.setFMUstate(kept)  # the other state is untouched
    host.fmu.freeFMUstate(kept)
    host.fmu.doStep(0.0, H)
    host.close()


@pytest.mark.parametrize("model", MODELS)
def test_generation_tool_names_this_project(fmu_paths, model):
    import prhts

    tool = read_model_description(str(fmu_paths[model])).generationTool
    assert tool.startswith(f"prhts {prhts.__version__} "), tool
    assert "PythonFMU" in tool  # the slave API it uses
