"""One serialized FMU-state format for both pairs (docs/interop.md, *FMU-state format*):
a state carries the parameter values, is checked (checksum, size, FMU and build) when
deserialized, and restores the time fmi2GetRealStatus reports."""

import ctypes

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate
from fmu_host import Host

from orchestration.cosim import fmu_state

H = 1e-5
# a non-default value of one parameter of each model (the defaults: Omega 1.1, rho 860)
CHANGED = {"PlanetaryGearTrain": ("Omega", 1.3), "TorqueConverter": ("rho", 900.0)}
OUTPUTS = {
    "PlanetaryGearTrain": ("x", "omega_sun"),
    "TorqueConverter": ("tau_pump", "omega_pump_impeller"),
}
FOUR = [(pair, model) for pair in ("python", "native") for model in CHANGED]


def _paths(request, pair):
    return request.getfixturevalue("fmu_paths" if pair == "python" else "native_paths")


def _stepped(path, name="original", steps=20, **values):
    host = Host(path, name)
    host.init(**values)
    for k in range(steps):
        host.fmu.doStep(k * H, H)
    return host


def _blob(host):
    state = host.fmu.getFMUstate()
    try:
        return bytes(host.fmu.serializeFMUstate(state))
    finally:
        host.fmu.freeFMUstate(state)


@pytest.mark.parametrize("into", ["fresh", "initialized"])
@pytest.mark.parametrize("pair,model", FOUR)
def test_the_fmusim_state_workflow_keeps_non_default_parameters(
    request, tmp_path, pair, model, into
):
    """fmusim --start-value Omega 1.3 --final-fmu-state-file s, then --start-time t
    --initial-fmu-state-file s: the fresh (default) instance continues with Omega = 1.3,
    bit for bit as the original goes on; so does one initialised and stepped at 1.1."""
    path = _paths(request, pair)[model]
    name, value = CHANGED[model]
    original = _stepped(path, **{name: value})
    (tmp_path / "s").write_bytes(_blob(original))
    for k in range(20, 40):
        original.fmu.doStep(k * H, H)
    expected = original.get(name, *OUTPUTS[model])
    original.close()

    fresh = Host(path, "fresh") if into == "fresh" else _stepped(path, "default", steps=3)
    state = fresh.fmu.deSerializeFMUstate((tmp_path / "s").read_bytes())
    fresh.fmu.setFMUstate(state)
    fresh.fmu.freeFMUstate(state)
    assert fresh.get(name) == [value]
    for k in range(20, 40):
        fresh.fmu.doStep(k * H, H)
    assert fresh.get(name, *OUTPUTS[model]) == expected
    fresh.close()


@pytest.mark.parametrize("pair,model", FOUR)
def test_any_flipped_bit_truncation_or_extension_is_refused_at_deserialize(request, pair, model):
    path = _paths(request, pair)[model]
    host = _stepped(path)
    blob = _blob(host)
    spoilt = [blob[:-1], blob[:-8], blob + b"\0"]
    spoilt += [blob[:i] + bytes([blob[i] ^ 1 << (i % 8)]) + blob[i + 1 :] for i in range(len(blob))]
    accepted = []
    for bad in spoilt:
        n = len(host.log)
        try:
            host.fmu.freeFMUstate(host.fmu.deSerializeFMUstate(bad))
            accepted.append(bad)
        except FMICallException as err:
            assert err.status == 3
            assert any("fmi2DeSerializeFMUstate" in m for _, m in host.log[n:])
    assert not accepted, f"{len(accepted)} of {len(spoilt)} spoilt states accepted"
    host.close()


def test_a_corrupt_state_is_refused_with_the_reason(native_paths, fmu_paths):
    for path in (fmu_paths["PlanetaryGearTrain"], native_paths["PlanetaryGearTrain"]):
        host = _stepped(path)
        blob = bytearray(_blob(host))
        blob[-3] ^= 0x10  # inside the last double
        with pytest.raises(FMICallException):
            host.fmu.deSerializeFMUstate(bytes(blob))
        assert "checksum" in host.messages(), host.messages()
        with pytest.raises(FMICallException):
            host.fmu.deSerializeFMUstate(bytes(blob[:-8]))
        assert "truncated" in host.messages(), host.messages()
        host.close()


@pytest.mark.parametrize("pair", ["python", "native"])
def test_a_state_whose_step_bound_is_not_positive_is_refused(request, pair):
    """A well-formed state (checksum right) whose internal step bound is 0 or negative
    would step with no bound at all: refused at deserialize, in both pairs."""
    host = _stepped(_paths(request, pair)["PlanetaryGearTrain"])
    doc = fmu_state.decode(_blob(host))
    for h_max in (0.0, -1e-6):
        with pytest.raises(FMICallException):
            host.fmu.deSerializeFMUstate(fmu_state.encode({**doc, "h_max": h_max}))
        assert "internal step bound" in host.messages(), host.messages()
    host.close()


def test_a_state_of_another_fmu_or_build_is_refused_at_deserialize(fmu_paths, native_paths):
    gear, converter = fmu_paths["PlanetaryGearTrain"], fmu_paths["TorqueConverter"]
    native_gear = native_paths["PlanetaryGearTrain"]
    theirs = _stepped(gear, "gear")
    blob = _blob(theirs)
    theirs.close()

    def other_build():  # (the same FMU's state with another GUID, checksum written anew)
        doc = fmu_state.decode(blob)
        return fmu_state.encode({**doc, "guid": "{00000000-0000-0000-0000-000000000000}"})

    for path, data, reason in (
        (converter, lambda: blob, "a state of PlanetaryGearTrain, not of TorqueConverter"),
        (
            native_gear,
            lambda: blob,
            "a state of PlanetaryGearTrain, not of PlanetaryGearTrainNative",
        ),
        (gear, other_build, "a state of another build of PlanetaryGearTrain"),
    ):
        host = Host(path, "other")
        with pytest.raises(FMICallException):
            host.fmu.deSerializeFMUstate(data())
        assert reason in host.messages(), host.messages()
        host.close()


def test_both_pairs_write_the_same_layout(fmu_paths, native_paths):
    docs = [
        fmu_state.decode(_blob(_stepped(p[m]))) for p in (fmu_paths, native_paths) for m in CHANGED
    ]
    for python, native in ((docs[0], docs[2]), (docs[1], docs[3])):
        assert python["identifier"] + "Native" == native["identifier"]
        assert python["guid"] != native["guid"]
        for field in ("mode", "time", "start_time", "inputs", "values"):
            assert python[field] == native[field], field
        assert len(python["y"]) == len(native["y"])


@pytest.mark.parametrize("pair", ["python", "native"])
def test_last_successful_time_is_the_restored_time(request, pair):
    host = _stepped(_paths(request, pair)["PlanetaryGearTrain"], steps=5)
    state = host.fmu.getFMUstate()
    for k in range(5, 10):
        host.fmu.doStep(k * H, H)
    host.fmu.setFMUstate(state)
    assert host.fmu.getRealStatus(2) == 5 * H  # fmi2LastSuccessfulTime
    host.fmu.freeFMUstate(state)
    host.close()


def test_more_input_derivatives_than_inputs_are_refused_alike(fmu_paths, native_paths):
    results = []
    for path in (fmu_paths["PlanetaryGearTrain"], native_paths["PlanetaryGearTrain"]):
        host = _stepped(path, steps=1)
        inputs = [v.valueReference for v in host.md.modelVariables if v.causality == "input"]
        for n in (len(inputs) + 1, 17):
            vrs = (inputs * n)[:n]
            with pytest.raises(FMICallException):
                host.fmu.setRealInputDerivatives(vrs, [1] * n, [0.0] * n)
            results.append(host.log[-1])
        host.close()
    assert results[:2] == results[2:], results


@pytest.mark.parametrize("pair", ["python", "native"])
def test_deserialize_reuses_the_live_state_it_is_handed(request, pair):
    host = _stepped(_paths(request, pair)["PlanetaryGearTrain"], steps=1)
    blob = _blob(host)
    state = host.fmu.deSerializeFMUstate(blob)
    first = ctypes.cast(state, ctypes.c_void_p).value
    for _ in range(3):
        host.fmu.deSerializeFMUstate(blob, state)
        assert ctypes.cast(state, ctypes.c_void_p).value == first
    host.fmu.setFMUstate(state)
    host.fmu.freeFMUstate(state)
    assert isinstance(state, fmi2FMUstate)
    host.close()
