"""The PythonFMU pair's Python back end (fmu/export/python_backend.c): after
initialisation, fmi2SetReal, fmi2SetRealInputDerivatives, fmi2GetReal and fmi2DoStep are
served by the front end in C, calling the compiled equations directly, without entering
Python; the results are the native twin's, bit for bit (the same equations, translated).
The cold paths (bad values, failed steps, another communication point, FMU states) are the
front end's, as in the native pair."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from prhts import SystemParams
from prhts import gear_train as gt

from .fmu_host import Host

H = SystemParams().gear.mesh_period / 16
GEAR = "PlanetaryGearTrain"
OUTPUTS = ("x", "x_dot", "omega_sun", "omega_carrier", "F_sun_total", "load_sharing", "energy")


def _drive(host, k):
    """Set the inputs (one fmi2SetReal) and their slopes (one
    fmi2SetRealInputDerivatives) for step k and take the step."""
    wobble = math.sin(0.37 * k)
    host.fmu.setReal([host.vr["tau_sun"], host.vr["tau_input"]], [-250.0 + 20.0 * wobble, 400.0])
    host.slopes(tau_sun=1e4 * wobble, tau_input=-50.0 * wobble)
    host.fmu.doStep(k * H, H)


def _run(path, steps, monkeypatch=None):
    """Outputs after every step, and the count of calls into the FMU's Python after
    initialisation (``monkeypatch`` given: counted)."""
    host = Host(path, "hot")
    host.init()
    calls = {}
    if monkeypatch is not None:
        cls = host.package_module("equations").Equations
        for name in ("start", "max_step", "internal_steps", "calculated", "failure"):
            original = getattr(cls, name)

            def counted(*args, _name=name, _original=original):
                calls[_name] = calls.get(_name, 0) + 1
                return _original(*args)

            monkeypatch.setattr(cls, name, counted)
    rows = []
    for k in range(steps):
        _drive(host, k)
        rows.append(host.get(*OUTPUTS))
    log = host.messages()
    host.close()
    return np.array(rows), calls, log


def test_the_hot_calls_enter_no_python_and_equal_the_native_twin(
    fmu_paths, native_paths, monkeypatch
):
    python, calls, log = _run(fmu_paths[GEAR], 300, monkeypatch)
    native, _, _ = _run(native_paths[GEAR], 300)
    assert "compiled RK4" in log, log
    assert calls == {}
    assert np.ptp(python[:, 0]) > 0  # the run moves: the comparison means something
    np.testing.assert_array_equal(python, native)


def _host(fmu_paths):
    host = Host(fmu_paths[GEAR], "handoff")
    host.init()
    for k in range(20):
        _drive(host, k)
    return host


def test_bad_input_is_refused_with_its_reason(fmu_paths):
    host = _host(fmu_paths)
    with pytest.raises(FMICallException) as err:
        host.fmu.setReal([host.vr["tau_input"], host.vr["tau_sun"]], [410.0, math.nan])
    assert err.value.status == 3  # fmi2Error
    assert "tau_sun must be finite" in host.messages()
    _drive(host, 20)
    assert all(math.isfinite(v) for v in host.get(*OUTPUTS))
    host.close()


def test_parameters_inputs_and_outputs_read_in_one_call(fmu_paths):
    host = _host(fmu_paths)
    host.fmu.setReal([host.vr["tau_sun"]], [-260.0])
    omega_n, tau_sun, x = host.get("omega_n", "tau_sun", "x")  # parameter, input, output
    assert tau_sun == -260.0
    assert omega_n > 0
    assert x == host.get("x")[0]
    host.close()


def test_fmu_state_round_trip_and_wrong_communication_points(fmu_paths):
    """Restore a saved state, run again: identical; a step from another communication
    point than the instance's time is refused, and the instance goes on."""

    def run():
        host = _host(fmu_paths)
        state = host.fmu.getFMUstate()
        first = []
        for k in range(20, 40):
            _drive(host, k)
            first.append(host.get(*OUTPUTS))
        host.fmu.setFMUstate(state)
        again = []
        for k in range(20, 40):
            _drive(host, k)
            again.append(host.get(*OUTPUTS))
        host.fmu.freeFMUstate(state)
        for t in (0.0, 41 * H, -5.0, 1.0):  # the instance is at 40 H
            with pytest.raises(FMICallException) as err:
                host.fmu.doStep(t, H)
            assert err.value.status == 3
            assert f"communication point t = {t!r} s is not the instance's time" in (
                host.messages()
            )
        host.fmu.doStep(40 * H, H)  # and from its time it goes on
        after = host.get(*OUTPUTS)
        host.close()
        return np.array(first), np.array(again), np.array(after)

    first, again, after = run()
    np.testing.assert_array_equal(first, again)
    assert np.all(np.isfinite(after))


def test_a_failing_step_is_reported(fmu_paths):
    host = _host(fmu_paths)
    host.fmu.setReal([host.vr["tau_sun"]], [1e300])  # finite, but the state overflows
    with pytest.raises(FMICallException) as err:
        host.fmu.doStep(20 * H, H)
    assert err.value.status == 3
    assert "state became non-finite" in host.messages()
    with pytest.raises(FMICallException):  # in Error now: no more steps, natively or not
        host.fmu.doStep(20 * H, H)
    assert "not allowed in Error" in host.messages()
    host.close()


def test_a_state_of_another_size_or_from_before_initialization_is_refused(fmu_paths):
    """A state with another number of states (another planet count) or none (taken before
    initialization) would let the compiled code index past its buffers: refused."""
    size = lambda n: gt.n_states(n) + 2  # noqa: E731 - the physical states and the port work
    default = SystemParams().gear.n_planets
    assert default != 2
    small = Host(fmu_paths[GEAR], "two_planets")
    small.init(n_planets=2)
    _drive(small, 0)
    theirs = small.fmu.getFMUstate()
    host = Host(fmu_paths[GEAR], "three_planets")
    early = host.fmu.getFMUstate()  # in Instantiated: no integrated state yet
    host.init()
    _drive(host, 0)
    # another instance's state pointer is not this one's; its serialized bytes are
    foreign = host.fmu.deSerializeFMUstate(small.fmu.serializeFMUstate(theirs))
    for state, reason in (
        (theirs, "not a live FMU state of this instance"),
        (foreign, f"FMU state has {size(2)} states, this instance {size(default)}"),
        (early, "taken before initialization"),
    ):
        with pytest.raises(FMICallException) as err:
            host.fmu.setFMUstate(state)
        assert err.value.status == 3
        assert reason in host.messages(), host.messages()
    _drive(host, 1)  # refused restores leave the instance as it was
    assert all(math.isfinite(v) for v in host.get(*OUTPUTS))
    for h, s in ((small, theirs), (host, foreign), (host, early)):
        h.fmu.freeFMUstate(s)
    small.close()
    host.close()


def test_a_serialized_state_restores_the_same_dynamics(fmu_paths):
    """A state serialized and restored (its inputs in fmu_ode's order, docs/interop.md)
    goes on as the instance would have without it."""

    def run(restore):
        host = _host(fmu_paths)
        if restore:
            state = host.fmu.getFMUstate()
            blob = bytes(host.fmu.serializeFMUstate(state))
            host.fmu.freeFMUstate(state)
            state = host.fmu.deSerializeFMUstate(blob)
            host.fmu.setFMUstate(state)
            host.fmu.freeFMUstate(state)
        for k in range(20, 70):
            _drive(host, k)
        out = host.get("tau_sun", "tau_input", *OUTPUTS)
        host.close()
        return out

    assert run(True) == run(False)
