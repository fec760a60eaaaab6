"""Ctrl-C and SystemExit in a Python host (FMPy, in a child process): raised in the host's
Python during an fmi2DoStep on the Python path, they reach the host once the call returns
(the FMU returns fmi2Error and logs it); before, the slave and the export library turned
them into fmi2Error "KeyboardInterrupt" and the host never saw them."""

import subprocess
import sys

import pytest

HOST = """
import os, signal, sys, threading
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu, how = sys.argv[1:3]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), instanceName="interrupted",
                  modelIdentifier=md.coSimulation.modelIdentifier)
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.setBoolean([vr["compiled"]], [False])  # (the plain-Python RK4: a step of seconds)
slave.enterInitializationMode()
slave.exitInitializationMode()
if how == "SystemExit":
    signal.signal(signal.SIGINT, lambda *_: sys.exit(7))
threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
try:
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.04)
    print("the step returned", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(0)
except Exception as err:
    print("another exception:", type(err).__name__, err, flush=True)
sys.exit(1)
"""


@pytest.mark.parametrize("how", ["KeyboardInterrupt", "SystemExit"])
def test_an_interrupt_during_a_python_step_reaches_the_python_host(fmu_paths, how):
    proc = subprocess.run(
        [sys.executable, "-c", HOST, str(fmu_paths["PlanetaryGearTrain"]), how],
        capture_output=True,
        text=True,
        timeout=60,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == (0 if how == "KeyboardInterrupt" else 7), out
    assert f"failed: {how}" in out, out  # (logged by the FMU as well)
