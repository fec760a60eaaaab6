"""One FMI 2.0 state machine for both variants (fmu/export/fmi2_modes.h): in every mode
each function is allowed exactly where the standard's co-simulation state machine allows
it, the PythonFMU pair and the native pair refuse the same calls with the same words, and
FMU states restore the mode they were taken in."""

import pytest
from fmpy.fmi1 import FMICallException
from fmu_host import Host, value_references

from orchestration.cosim import fmu_state

GEAR = "PlanetaryGearTrain"
H = 1e-5
NAMES = {
    "instantiated": "Instantiated",
    "initialization": "Initialization Mode",
    "stepComplete": "Step Complete",
    "terminated": "Terminated",
    "error": "Error",
}
SETTABLE = {"instantiated", "initialization", "stepComplete"}
# FMI 2.0, section 4.2.4 (co-simulation): where each call is allowed
ALLOWED = {
    "setupExperiment": {"instantiated"},
    "enterInitializationMode": {"instantiated"},
    "exitInitializationMode": {"initialization"},
    "doStep": {"stepComplete"},
    "terminate": {"stepComplete"},
    "setReal": SETTABLE,
    "setRealInputDerivatives": SETTABLE,
    "getReal": set(NAMES) - {"instantiated"},
    "reset": set(NAMES),
}


def _into(host, mode):
    """Put a fresh instance in ``mode``; the time a step would start from."""
    if mode == "instantiated":
        return 0.0
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    if mode == "initialization":
        return 0.0
    host.fmu.exitInitializationMode()
    if mode == "error":
        host.set(tau_sun=1e300)  # finite, but the state overflows: the step fails
        with pytest.raises(FMICallException):
            host.fmu.doStep(0.0, 20 * H)
        return 0.0
    host.fmu.doStep(0.0, H)
    if mode == "terminated":
        host.fmu.terminate()
    return H


def _call(host, name, t):
    vr = host.vr["tau_sun"]
    {
        "setupExperiment": lambda: host.fmu.setupExperiment(startTime=0.0),
        "enterInitializationMode": host.fmu.enterInitializationMode,
        "exitInitializationMode": host.fmu.exitInitializationMode,
        "doStep": lambda: host.fmu.doStep(t, H),
        "terminate": host.fmu.terminate,
        "setReal": lambda: host.fmu.setReal([vr], [1.0]),
        "setRealInputDerivatives": lambda: host.fmu.setRealInputDerivatives([vr], [1], [0.0]),
        "getReal": lambda: host.fmu.getReal([host.vr["J_sun"]]),
        "reset": host.fmu.reset,
    }[name]()


def _probe(path, mode, name):
    """(status, the refusal's log line or None) of call ``name`` in ``mode``."""
    host = Host(path)
    t = _into(host, mode)
    n = len(host.log)
    try:
        _call(host, name, t)
        status, text = 0, None
    except FMICallException as err:
        status = err.status
        refusals = [m for s, m in host.log[n:] if s == 3]
        text = refusals[0] if refusals else ""
    host.fmu.freeInstance()
    return status, text


@pytest.mark.parametrize("mode", list(NAMES))
@pytest.mark.parametrize("name", list(ALLOWED))
def test_each_call_is_allowed_where_fmi_allows_it_in_both_variants(
    fmu_paths, native_paths, mode, name
):
    python = _probe(fmu_paths[GEAR], mode, name)
    native = _probe(native_paths[GEAR], mode, name)
    if mode in ALLOWED[name]:
        assert python == native == (0, None), (python, native)
        return
    allowed = ", ".join(NAMES[m] for m in NAMES if m in ALLOWED[name])
    refusal = (
        f"fmi2{name[0].upper()}{name[1:]}: not allowed in {NAMES[mode]} (allowed in: {allowed})"
    )
    if name.startswith("set") and name != "setupExperiment":
        refusal += f": value reference {value_references(fmu_paths[GEAR])['tau_sun']}"
    assert python == native == (3, refusal), (python, native)


@pytest.fixture(params=["python", "native"])
def gear(request, fmu_paths, native_paths):
    return (fmu_paths if request.param == "python" else native_paths)[GEAR]


def test_a_state_of_terminated_restores_terminated_into_a_fresh_instance(gear):
    host = Host(gear, "original")
    _into(host, "terminated")
    outputs = host.get("x", "omega_sun")
    blob = host.fmu.serializeFMUstate(host.fmu.getFMUstate())
    host.fmu.freeInstance()
    fresh = Host(gear, "fresh")
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(blob))
    assert fresh.get("x", "omega_sun") == outputs  # the state's outputs, readable
    for refused in (lambda: fresh.fmu.doStep(H, H), fresh.fmu.terminate):
        with pytest.raises(FMICallException):
            refused()
    assert "fmi2DoStep: not allowed in Terminated" in fresh.messages()
    fresh.fmu.reset()  # and Reset leaves Terminated, as always
    _into(fresh, "stepComplete")
    fresh.close()


def test_a_state_of_initialization_mode_restores_after_an_output_was_read(gear):
    """Hosts read outputs in Initialization Mode (libcosim, ecos); a state taken then
    holds no integrated state and restores into that mode."""
    host = Host(gear)
    _into(host, "initialization")
    read = host.get("x", "omega_sun")  # (the start state the parameters so far imply)
    (tau_sun,) = host.get("tau_sun")
    state = host.fmu.getFMUstate()
    host.set(tau_sun=0.5 * tau_sun)  # changes what the step will do
    host.fmu.setFMUstate(state)  # and the state takes it back
    assert host.get("x", "omega_sun") == read and host.get("tau_sun") == [tau_sun]
    host.fmu.exitInitializationMode()
    host.fmu.doStep(0.0, H)
    plain = Host(gear, "plain")
    _into(plain, "stepComplete")
    assert host.get("x", "omega_sun") == plain.get("x", "omega_sun")  # bit for bit
    plain.close()
    host.close()


def test_a_state_taken_in_error_resumes_as_step_complete(gear):
    """A failed step leaves the state before the step: a state taken in Error restores
    it as Step Complete (the way out of Error other than Reset)."""
    host = Host(gear)
    _into(host, "error")
    state = host.fmu.getFMUstate()
    host.fmu.setFMUstate(state)
    host.set(tau_sun=0.0)  # settable again: Step Complete
    host.fmu.doStep(0.0, H)
    assert all(abs(v) < 1e6 for v in host.get("x", "omega_sun"))
    host.close()


@pytest.mark.parametrize(
    "mode,reason",
    [
        (16, "records mode 16 (Error), which no state has"),
        (2, "records mode 2 (Initialization Mode), which no state has"),
        (0, "records mode 0 (no mode), which no state has"),
        (1, "the serialized state is inconsistent (mode Instantiated, 2 inputs"),  # with y
    ],
)
def test_a_serialized_state_with_a_mode_it_cannot_have_is_refused(gear, mode, reason):
    host = Host(gear, "original")
    _into(host, "stepComplete")
    doc = fmu_state.decode(host.fmu.serializeFMUstate(host.fmu.getFMUstate()))
    assert doc["mode"] == 4  # Step Complete (fmi2_modes.h)
    host.fmu.freeInstance()
    fresh = Host(gear, "fresh")
    with pytest.raises(FMICallException) as err:
        fresh.fmu.deSerializeFMUstate(fmu_state.encode({**doc, "mode": mode}))
    assert err.value.status == 3
    assert reason in fresh.messages(), fresh.messages()
    _into(fresh, "stepComplete")  # refused: the fresh instance is as it was
    fresh.close()


@pytest.mark.parametrize("mode", ["terminated", "error"])
def test_a_set_after_the_end_is_refused_for_the_mode_before_the_value(
    fmu_paths, native_paths, mode
):
    """An out-of-range substeps in Terminated or Error: both variants say that nothing can
    be set now (not that the value is out of range), in the same words."""
    results = []
    for path in (fmu_paths[GEAR], native_paths[GEAR]):
        host = Host(path)
        _into(host, mode)
        n = len(host.log)
        with pytest.raises(FMICallException):
            host.fmu.setInteger([host.vr["substeps"]], [0])
        results.append([m for s, m in host.log[n:] if s == 3])
        host.fmu.freeInstance()
    vr = value_references(fmu_paths[GEAR])["substeps"]
    allowed = "Instantiated, Initialization Mode, Step Complete"
    expected = f"fmi2SetInteger: not allowed in {NAMES[mode]} (allowed in: {allowed})"
    assert results[0] == results[1] == [f"{expected}: value reference {vr}"], results


def _raw(host, call):
    """(status, log lines of the call) of a raw call on the instance: ``call(dll, c)``."""
    n = len(host.log)
    status = call(host.fmu.dll, host.fmu.component)
    return status, [m for s, m in host.log[n:] if s != 0]


def _status_kind(dll, c, getter, kind):
    import ctypes

    value = {
        "fmi2GetStatus": ctypes.c_int(),
        "fmi2GetRealStatus": ctypes.c_double(),
        "fmi2GetIntegerStatus": ctypes.c_int(),
        "fmi2GetBooleanStatus": ctypes.c_int(),
        "fmi2GetStringStatus": ctypes.c_char_p(),
    }[getter]
    return getattr(dll, getter)(c, kind, ctypes.byref(value))


def _categories(*names):
    import ctypes

    return (ctypes.c_char_p * len(names))(*[n.encode() for n in names])


MISUSE = {
    # status inquiries the FMU has no answer to: fmi2Discard (FMI 2.0)
    "status": lambda d, c: _status_kind(d, c, "fmi2GetStatus", 0),
    "real-status-do-step": lambda d, c: _status_kind(d, c, "fmi2GetRealStatus", 0),
    "integer-status": lambda d, c: _status_kind(d, c, "fmi2GetIntegerStatus", 0),
    "boolean-status-pending": lambda d, c: _status_kind(d, c, "fmi2GetBooleanStatus", 1),
    "string-status": lambda d, c: _status_kind(d, c, "fmi2GetStringStatus", 3),
    "cancel-step": lambda d, c: d.fmi2CancelStep(c),
    "unknown-log-category": lambda d, c: d.fmi2SetDebugLogging(c, 1, 1, _categories("nope")),
    "known-log-categories": lambda d, c: d.fmi2SetDebugLogging(
        c, 1, 2, _categories("logAll", "logStatusError")
    ),
    "state-size-of-no-state": lambda d, c: d.fmi2SerializedFMUstateSize(c, None, None),
}


@pytest.mark.parametrize("case", sorted(MISUSE))
def test_both_variants_answer_a_misuse_alike(fmu_paths, native_paths, case):
    """Status, and log lines in the same words, of the same call in the same mode."""
    answers = []
    for path in (fmu_paths[GEAR], native_paths[GEAR]):
        host = Host(path)
        _into(host, "stepComplete")
        answers.append(_raw(host, MISUSE[case]))
        host.close()
    assert answers[0] == answers[1], answers
    expected = {"cancel-step": 3, "unknown-log-category": 3, "known-log-categories": 0}
    assert answers[0][0] == expected.get(case, 3 if case.startswith("state") else 2)


@pytest.mark.parametrize(
    "name,value,kind",
    [("zeta", -1.0, "real"), ("zeta", 1e300, "real"), ("n_planets", 0, "integer")],
)
def test_both_variants_refuse_a_parameter_in_the_same_words(
    fmu_paths, native_paths, name, value, kind
):
    """The value in the message as Python writes it (the PythonFMU pair's is Python's):
    -1.0, 1e+300, and an Integer's 0."""
    lines = []
    for path in (fmu_paths[GEAR], native_paths[GEAR]):
        host = Host(path)
        n = len(host.log)
        with pytest.raises(FMICallException):
            host.set(**{name: value})
        lines.append([m for s, m in host.log[n:] if s == 3])
        host.close()
    assert lines[0] == lines[1], lines
    assert f"(got {value!r})" in lines[0][0]


def test_both_variants_refuse_a_state_size_without_a_place_for_it(fmu_paths, native_paths):
    answers = []
    for path in (fmu_paths[GEAR], native_paths[GEAR]):
        host = Host(path)
        _into(host, "stepComplete")
        state = host.fmu.getFMUstate()
        answers.append(_raw(host, lambda d, c, s=state: d.fmi2SerializedFMUstateSize(c, s, None)))
        host.close()
    assert answers[0] == answers[1] == (3, ["fmi2SerializedFMUstateSize: NULL pointer to the size"])


@pytest.mark.parametrize("name,guid", [(b"", "own"), (None, "own"), (b"x", None), (b"x", "other")])
def test_both_variants_refuse_an_instance_without_a_name_or_its_guid(
    fmu_paths, native_paths, name, guid
):
    """FMI 2.0: instanceName is a non-empty string, the GUID the model description's."""
    import ctypes
    from pathlib import Path

    from orchestration.cosim.fmu_unit import make_callbacks

    for path in (fmu_paths[GEAR], native_paths[GEAR]):
        host = Host(path)  # (its library loaded, its folder unpacked)
        log = []
        callbacks = make_callbacks(log)
        given = {"own": host.md.guid.encode(), "other": b"{not-this-one}", None: None}[guid]
        uri = Path(host.fmu.unzipDirectory, "resources").as_uri().encode()
        c = host.fmu.dll.fmi2Instantiate(name, 1, given, uri, ctypes.byref(callbacks), 0, 1)
        assert c is None, (path.name, name, guid)
        assert [s for s, _ in log] == [3], log
        host.close()


@pytest.mark.parametrize("native", [False, True])
def test_a_repeated_or_skipped_step_is_refused_at_any_time(fmu_paths, native_paths, native):
    """At t = 1e5 s with steps of 1e-5 s (t/h = 1e10) a repeated step and one that skips
    six are refused (the round-off allowance is at most half a step), in both variants;
    a host's t = n h, off by round-off, is taken."""
    host = Host((native_paths if native else fmu_paths)[GEAR])
    start = 1e5
    host.fmu.setupExperiment(startTime=start)
    host.fmu.enterInitializationMode()
    host.fmu.exitInitializationMode()
    host.fmu.doStep(start, H)
    for wrong in (start, start + 7 * H):
        with pytest.raises(FMICallException):
            host.fmu.doStep(wrong, H)
        assert f"communication point t = {wrong!r} s is not the instance's time" in (
            host.messages()
        )
    host.fmu.doStep(start + 1 * H, H)  # t = n h as a host counts it
    host.fmu.doStep(start + 2 * H, H)
    host.close()
