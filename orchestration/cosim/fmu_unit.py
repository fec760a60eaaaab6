"""One FMU instance driven through FMPy's low-level FMU2Slave API.

The FMU is extracted and its model description read once; ``reset`` prepares it for the
next run.  Variable names resolve to value references once, and every FMI error turns
into a CoSimulationError that names the FMU, the call and the FMU's last log message.
"""

import shutil
from collections import deque
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
    fmi2Integer,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
    fmi2Warning,
    free,
)

from ..errors import CoSimulationError

STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


def make_callbacks(log) -> fmi2CallbackFunctions:
    """FMI callbacks whose logger appends (status, message) to ``log``.  The caller keeps
    them as long as the instance (FmuUnit does): the FMUs' export library calls the logger
    only within FMI calls, never after fmi2FreeInstance (PythonFMU 0.7's could, so they
    were kept for the life of the process, one set per instance)."""

    def logger(component, instance, status, category, message):
        log.append((status, message.decode("utf-8", "replace") if message else ""))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class FmuUnit:
    """A named FMU instance: load once, (re)initialise, set, step, get, save/restore."""

    def __init__(self, name: str, path: str | Path):
        path = Path(path)
        if not path.is_file():
            raise CoSimulationError(f"{name}: FMU file not found: {path}")
        self.name = name
        self.path = path
        try:
            self.md = read_model_description(str(path))
        except Exception as err:  # a broken zip or XML: one clear line
            raise CoSimulationError(f"{name}: cannot read {path}: {err}") from err
        if self.md.coSimulation is None:
            raise CoSimulationError(f"{name}: {path} is not a co-simulation FMU")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.log = deque(maxlen=20)
        self._dir = extract(str(path))

        self._callbacks = make_callbacks(self.log)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self._dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._call(
            "fmi2Instantiate", self.fmu.instantiate, callbacks=self._callbacks, loggingOn=True
        )
        self._fresh = True
        self.time = 0.0
        self._do_step = self.fmu.dll.fmi2DoStep  # FMPy's ctypes prototype, without its wrapper

    # --- names ------------------------------------------------------------------------
    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise CoSimulationError(f"{self.name}: no variable named {name!r}") from None

    def vr(self, name: str) -> int:
        return self.variable(name).valueReference

    def has(self, name: str) -> bool:
        return name in self.variables

    @property
    def directory(self) -> str:
        """Where the FMU was extracted (removed by ``close``)."""
        return self._dir

    @property
    def guid(self) -> str:
        return self.md.guid

    # --- calls ------------------------------------------------------------------------
    def _call(self, what, fn, *args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except FMICallException as err:
            raise self._error(what, err.status) from err

    def _error(self, what: str, status: int) -> CoSimulationError:
        # the FMU's own error-level message says why; the fatal one only that it failed
        errors = [m for s, m in self.log if s == fmi2Error] or [
            m for s, m in self.log if s > fmi2Error
        ]
        reason = errors[-1].splitlines()[-1] if errors else "no log message"
        status = STATUS[status] if 0 <= status < len(STATUS) else status
        return CoSimulationError(
            f"{self.name}: {what} returned {status} at t = {self.time:.9g} s: {reason}"
        )

    def initialize(self, start_time: float, values: dict) -> None:
        """(Re)start the instance: reset if used, set ``values`` by name, initialise."""
        if not self._fresh:
            self._call("fmi2Reset", self.fmu.reset)
        self._fresh = False
        self.log.clear()
        self.time = start_time
        self._call("fmi2SetupExperiment", self.fmu.setupExperiment, startTime=start_time)
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        for name, value in values.items():
            self.set_value(name, value)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def set_value(self, name: str, value) -> None:
        v = self.variable(name)
        if v.type == "Real":
            self._call(f"fmi2SetReal({name})", self.fmu.setReal, [v.valueReference], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            if float(value) != int(value):
                raise CoSimulationError(f"{self.name}: {name} must be an integer (got {value})")
            self._call(
                f"fmi2SetInteger({name})", self.fmu.setInteger, [v.valueReference], [int(value)]
            )
        elif v.type == "Boolean":
            self._call(
                f"fmi2SetBoolean({name})", self.fmu.setBoolean, [v.valueReference], [bool(value)]
            )
        else:
            raise CoSimulationError(f"{self.name}: cannot set {name} of type {v.type}")

    # The calls of every macro step go straight to the FMU's functions (FMPy's ctypes
    # prototypes, without its wrappers) on reused arrays: a third of the cost per call.
    # Statuses above fmi2Warning raise, as FMPy's wrappers do.
    def real_reader(self, vrs: list):
        """A function that reads the Real variables ``vrs`` (one fmi2GetReal) into an
        array it reuses, and returns that array."""
        n = len(vrs)
        refs, out = (fmi2ValueReference * n)(*vrs), (fmi2Real * n)()
        raw, comp = self.fmu.dll.fmi2GetReal, self.fmu.component

        def read():
            status = raw(comp, refs, n, out)
            if status > fmi2Warning:
                raise self._error("fmi2GetReal", status)
            return out

        return read

    def real_writer(self, vrs: list):
        """A function that sets the Real variables ``vrs`` (one fmi2SetReal) to the n
        values it is given."""
        n = len(vrs)
        refs, values = (fmi2ValueReference * n)(*vrs), (fmi2Real * n)()
        raw, comp = self.fmu.dll.fmi2SetReal, self.fmu.component

        def write(new_values) -> None:
            values[:] = new_values
            status = raw(comp, refs, n, values)
            if status > fmi2Warning:
                raise self._error("fmi2SetReal", status)

        return write

    @property
    def interpolates(self) -> bool:
        """Whether the FMU takes input derivatives (canInterpolateInputs)."""
        cs = self.md.coSimulation
        return bool(cs is not None and cs.canInterpolateInputs)

    def real_derivative_writer(self, vrs: list):
        """A function that sets the first derivatives of the Real inputs ``vrs`` (one
        fmi2SetRealInputDerivatives) to the n values it is given."""
        n = len(vrs)
        refs, orders, values = (fmi2ValueReference * n)(*vrs), (fmi2Integer * n)(), (fmi2Real * n)()
        orders[:] = [1] * n
        raw, comp = self.fmu.dll.fmi2SetRealInputDerivatives, self.fmu.component

        def write(new_values) -> None:
            values[:] = new_values
            status = raw(comp, refs, n, orders, values)
            if status > fmi2Warning:
                raise self._error("fmi2SetRealInputDerivatives", status)

        return write

    def set_real(self, vrs: list, values: list) -> None:
        self.real_writer(vrs)(values)

    def get_real(self, vrs: list) -> list:
        return list(self.real_reader(vrs)())

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step(self.fmu.component, t, h, fmi2True)
        if status > fmi2Warning:
            raise self._error("fmi2DoStep", status)
        self.time = t + h

    def get_state(self):
        return self._call("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state, time: float) -> None:
        self._call("fmi2SetFMUstate", self.fmu.setFMUstate, state)
        self.time = time

    def snapshot(self) -> bytes:
        """The current FMU state, serialized (to continue another run from it)."""
        state = self.get_state()
        try:
            return bytes(self._call("fmi2SerializeFMUstate", self.fmu.serializeFMUstate, state))
        finally:
            self.free_state(state)

    def restore(self, blob: bytes, time: float) -> None:
        """Set a serialized FMU state (from ``snapshot``)."""
        state = self._call("fmi2DeSerializeFMUstate", self.fmu.deSerializeFMUstate, blob)
        try:
            self.set_state(state, time)
        finally:
            self.free_state(state)

    def free_state(self, state) -> None:
        self._call("fmi2FreeFMUstate", self.fmu.freeFMUstate, state)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - closing after an error: free what we can
            pass
        try:
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)
