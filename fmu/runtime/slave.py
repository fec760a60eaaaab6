"""The PythonFMU slave both FMUs are built from: its variables, registered from the spec
(spec.py), so that PythonFMU's builder packages the model; and, for use in Python, a
plain do_step over the FMU's equations (equations.py).

In the FMU none of this class runs: its binary is the one FMI front end
(fmu/export/fmi2Functions.c) over the Python back end, which asks the bundled
``equations.Equations`` for the variable table, the start state and the compiled (or
plain) step, and applies every FMI rule itself, as it does for the native pair.  Called
from Python, this class applies none of them (no checks of the values it is given): it is
the model, not the FMU.

Bundled into each FMU as ``<core package>/slave.py``.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial

from prhts import fmu_ode  # (in an FMU: its own copies, fmu/bundle.py)

from .equations import start_state
from .spec import CALCULATED, INPUT, OUTPUT, value_slots


class ModelSlave(Fmi2Slave):
    """Base of the two slaves; subclasses name their ``spec`` (spec.model_spec)."""

    spec = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__name__ != cls.spec.identifier:  # (PythonFMU names the model after the class)
            raise TypeError(f"class {cls.__name__} has the spec of {cls.spec.identifier}")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.start_time = self.time = 0.0
        self.p = self.y = None
        self.inputs = {}  # name -> [value, derivative, time set], in fmu_ode's order
        self._outputs = [0.0] * len(fmu_ode.OUTPUTS[self.spec.ode_model])
        for var in self.spec.variables:  # (value references in the spec's order)
            self._register(var)

    def _register(self, var):
        kind = {"Integer": Integer, "Boolean": Boolean}.get(var.type, Real)
        extra = {}
        if var.role == INPUT:
            self.inputs[var.name] = [var.start, 0.0, 0.0]
            hold = self.inputs[var.name]
            extra = {"getter": lambda: hold[0], "setter": lambda v: hold.__setitem__(0, v)}
        elif var.role == OUTPUT:
            extra = {"initial": Fmi2Initial.calculated, "getter": lambda: self._outputs[var.index]}
        elif var.role == CALCULATED:
            extra = {"initial": Fmi2Initial.calculated, "getter": lambda: 0.0}
        else:
            setattr(self, var.name, var.start)
        self.register_variable(
            kind(
                var.name,
                causality=getattr(Fmi2Causality, var.causality),
                variability=getattr(Fmi2Variability, var.variability),
                description=var.description,
                **extra,
            )
        )

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = self.time = start_time

    def exit_initialization_mode(self):
        """The start state of the parameter values (equations.start_state)."""
        slots = value_slots(self.spec)
        values = [0.0] * len(slots)
        for name, slot in slots.items():
            values[slot] = float(getattr(self, name))
        self.p, self.y = start_state(self.spec, values)
        self.time = self.start_time
        self.h_max = fmu_ode.max_step(
            self.spec.ode_model, self.time, self.y, self._held(), self.p, self._work()
        )
        self._evaluate()

    def _held(self):
        return [x for hold in self.inputs.values() for x in hold]

    def _work(self):
        return [[0.0] * len(self.y) for _ in range(fmu_ode.WORK_ROWS)]

    def _evaluate(self):
        model = self.spec.ode_model
        fmu_ode.outputs(
            model, self.time, self.y, self._held(), self.p, self._outputs, [0.0] * len(self.y)
        )

    def do_step(self, current_time, step_size):
        """One communication step from the slave's time (plain Python, fmu_ode.advance)."""
        for hold in self.inputs.values():
            hold[2] = self.time  # (held constant over the step)
        y = list(self.y)
        code = fmu_ode.advance(
            self.spec.ode_model,
            self.time,
            y,
            step_size,
            int(self.substeps),
            self.h_max,
            self._held(),
            self.p,
            self._work(),
        )
        if code != 0:
            return False
        self.y, self.time = y, self.time + step_size
        self._evaluate()
        return True
