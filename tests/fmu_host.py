"""A minimal FMPy host for tests: raw FMU2Slave access with a log recorder (the callbacks
are the orchestrator's, ``make_callbacks``)."""

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestration.cosim.fmu_unit import make_callbacks

_cache = {}


def _unpacked(path):
    key = str(path)
    if key not in _cache:
        _cache[key] = (read_model_description(key), extract(key))
    return _cache[key]


def model_description(path):
    """The FMU's model description (read and unpacked once per path, no instance made)."""
    return _unpacked(path)[0]


def value_references(path) -> dict:
    """name -> value reference of every variable of the FMU at ``path``."""
    return {v.name: v.valueReference for v in model_description(path).modelVariables}


class Host:
    """One FMU instance whose log messages land in ``self.log`` as (status, text)."""

    def __init__(self, path, name="instance"):
        self.md, directory = _unpacked(path)
        self.vr = value_references(path)
        self.log = []

        self._callbacks = make_callbacks(self.log)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=directory,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    def init(self, **values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            elif isinstance(value, int):
                self.fmu.setInteger([self.vr[name]], [value])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def slopes(self, **values):
        """The first derivatives of inputs (fmi2SetRealInputDerivatives, order 1)."""
        names = list(values)
        self.fmu.setRealInputDerivatives(
            [self.vr[n] for n in names], [1] * len(names), [float(values[n]) for n in names]
        )

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def package_module(self, name: str):
        """Module ``name`` of the FMU's own package, as its Python back end imported it."""
        import sys
        from pathlib import Path

        resources = Path(self.fmu.unzipDirectory) / "resources"
        package = (resources / "slavemodule.txt").read_text().strip()
        return sys.modules[f"{package}.{name}"]

    def messages(self):
        return " | ".join(text for _, text in self.log)

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
