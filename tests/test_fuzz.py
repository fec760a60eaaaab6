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


@pytest.fixture(scope="module", params=["PythonFMU", "native"])
def child(request):
    """One fuzz child per variant: the PythonFMU pair, then its native twins."""
    paths = request.getfixturevalue("fmu_paths" if request.param == "PythonFMU" else "native_paths")
    fmu_dir = next(iter(paths.values())).parent.resolve()
    runner = fuzz_fmus.Child(fmu_dir, timeout=30.0)
    runner.variables = fuzz_fmus.variables(fmu_dir)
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
