"""Fuzzing both FMUs and their native twins (tests/fuzz_fmus.py): no crash, no hang, every refused call an
error status with an error-level log line, no non-finite value returned with OK, and
the FMI 2.0 state machine enforced.

Cases are drawn by hypothesis and run in one child process that is replaced after a
crash or a hang, so a crash fails the example instead of killing pytest.  A fixed
number of examples keeps this under a minute; ``python tests/fuzz_fmus.py`` runs longer.
"""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests import fuzz_fmus


def _child(paths):
    fmu_dir = next(iter(paths.values())).parent.resolve()
    runner = fuzz_fmus.Child(fmu_dir, timeout=30.0)
    runner.variables = fuzz_fmus.variables(fmu_dir)
    return runner


@pytest.fixture(scope="module")
def child(fmu_paths):
    runner = _child(fmu_paths)
    yield runner
    assert runner.close() == 0, f"the fuzz child crashed at exit: {runner.why}"


@pytest.fixture(scope="module")
def native_child(native_paths):
    runner = _child(native_paths)
    yield runner
    assert runner.close() == 0, f"the fuzz child crashed at exit: {runner.why}"


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_fuzzed_call_sequences(child, data):
    case = fuzz_fmus.make_case(fuzz_fmus.HypothesisDraw(data), child.variables)
    kind, payload = child.run(case)
    assert kind == "ok", f"{kind}: {payload}"
    assert fuzz_fmus.violations(case, payload, child.variables) == []


@settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_fuzzed_call_sequences_on_the_native_fmus(native_child, data):
    case = fuzz_fmus.make_case(fuzz_fmus.HypothesisDraw(data), native_child.variables)
    kind, payload = native_child.run(case)
    assert kind == "ok", f"{kind}: {payload}"
    assert fuzz_fmus.violations(case, payload, native_child.variables) == []
