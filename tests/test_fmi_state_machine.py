"""The FMI 2.0 co-simulation state machine and variable access rules the FMUs enforce:
an illegal call is fmi2Error with an error-level log line that says why, and the instance
stays usable afterwards."""

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate
from fmu_host import Host, model_description

GEAR, CONV = "PlanetaryGearTrain", "TorqueConverter"


def _init(h):
    h.init()


def _stepped(h):
    h.init()
    h.fmu.doStep(0.0, 1e-5)


def _terminated(h):
    _stepped(h)
    h.fmu.terminate()


def _entered(h):
    h.fmu.setupExperiment(startTime=0.0)
    h.fmu.enterInitializationMode()


def _garbage_state(h):
    state = fmi2FMUstate()
    h.fmu.deSerializeFMUstate(b"\x00garbage", state)
    h.fmu.setFMUstate(state)


CASES = [
    # (model, what to do first, the call that must fail, text its log line contains)
    (GEAR, None, lambda h: h.fmu.doStep(0.0, 1e-5), "fmi2DoStep: not allowed in Instantiated"),
    (GEAR, None, lambda h: h.fmu.exitInitializationMode(), "not allowed in Instantiated"),
    (CONV, _terminated, lambda h: h.fmu.doStep(1e-5, 1e-5), "not allowed in Terminated"),
    (CONV, _entered, lambda h: h.fmu.enterInitializationMode(), "not allowed in Initialization"),
    (GEAR, _entered, lambda h: h.fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment"),
    (GEAR, None, lambda h: h.fmu.terminate(), "fmi2Terminate: not allowed in Instantiated"),
    (GEAR, _init, lambda h: h.set(substeps=-1), "substeps is a fixed parameter"),
    (CONV, _init, lambda h: h.set(flow_area=0.01), "flow_area is a fixed parameter"),
    (GEAR, _entered, lambda h: h.set(substeps=2**31 - 1), "substeps must be in [1, 1000]"),
    (CONV, _entered, lambda h: h.set(flow_area=5e-324), "flow_area must be in"),
    (GEAR, _entered, lambda h: h.set(omega_high_idle=1e300), "omega_high_idle must be in"),
    (GEAR, _init, lambda h: h.set(x=1.0), "x is an output: it cannot be set"),
    (GEAR, _init, lambda h: h.fmu.getInteger([h.vr["x"]]), "x (value reference"),
    (CONV, _init, lambda h: h.fmu.setReal([h.vr["substeps"]], [8.0]), "substeps (value reference"),
    (CONV, _init, lambda h: h.fmu.getReal([10**6]), "unknown value reference 1000000"),
    (CONV, _init, lambda h: h.fmu.getString([0]), "is of type Real, not String"),
    (GEAR, _init, _garbage_state, "8 bytes that are not a serialized prhts FMU state"),
    (GEAR, _init, lambda h: h.fmu.doStep(0.0, float("nan")), "step size must be finite"),
    (CONV, _init, lambda h: h.fmu.doStep(float("inf"), 1e-5), "communication point must be"),
]


@pytest.mark.parametrize("model,before,call,text", CASES)
def test_illegal_call_is_an_error_with_a_reason(fmu_paths, model, before, call, text):
    host = Host(fmu_paths[model])
    if before:
        before(host)
    n = len(host.log)
    with pytest.raises(FMICallException) as err:
        call(host)
    assert err.value.status == 3  # fmi2Error (PythonFMU 0.7 returned fmi2Fatal)
    errors = [m for s, m in host.log[n:] if s == 3]
    assert any(text in m for m in errors), host.log[n:]
    # the instance is still valid: once reset it runs again, and its parameters read back
    host.fmu.reset()
    _stepped(host)
    assert host.fmu.getReal([host.vr["J_sun" if model == GEAR else "J_pump"]])[0] > 0
    host.close()


def test_error_state_refuses_steps_until_reset(fmu_paths):
    host = Host(fmu_paths[CONV])
    _entered(host)
    host.set(omega_pump_start=100.0, omega_turbine_start=200.0)  # outside the converter range
    with pytest.raises(FMICallException):
        host.fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        host.fmu.doStep(0.0, 1e-5)
    assert "fmi2DoStep: not allowed in Error" in host.messages()
    host.fmu.reset()
    _stepped(host)
    host.close()


@pytest.mark.parametrize(
    "model,inputs", [(GEAR, ("tau_sun", "tau_input")), (CONV, ("omega_pump", "omega_turbine"))]
)
def test_start_state_ignores_the_inputs_at_initialization(fmu_paths, model, inputs):
    """Hosts that set every connector to 0 before fmi2ExitInitializationMode (FMPy's
    simulate_ssp) get the same start state as hosts that set the operating point."""
    variables = model_description(fmu_paths[model]).modelVariables
    outputs = [v.name for v in variables if v.causality == "output"]
    states = []
    for values in ({}, dict.fromkeys(inputs, 0.0)):
        host = Host(fmu_paths[model])
        _entered(host)
        host.set(**values)
        host.fmu.exitInitializationMode()
        host.set(**{n: host.md.modelVariables[host.vr[n]].start for n in inputs})
        states.append(host.get(*[o for o in outputs if not o.startswith(("tau_", "torque_"))]))
        host.close()
    assert states[0] == states[1]
