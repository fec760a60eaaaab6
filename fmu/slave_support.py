"""What both PythonFMU slaves share: parameters from the dataclasses, RK4 sub-stepping,
input checks and outputs that are computed when read.

Bundled into each FMU as ``<core package>/slave.py`` next to the physics core.
"""

import dataclasses
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

# references handed over to PythonFMU's exception path (see ModelSlave.fail)
_REFERENCES_FOR_PYTHONFMU = []


class FmuError(ValueError):
    """Raised by ModelSlave.fail; PythonFMU turns it into an error status."""


def guarded(method):
    """Route any exception of an FMI call through ModelSlave.fail (logged, balanced)."""

    def call(self, *args):
        try:
            return method(self, *args)
        except FmuError:
            raise
        except Exception as err:  # noqa: BLE001 - every error must reach the host as a status
            self.fail(f"{method.__name__}: {type(err).__name__}: {err}")

    call.__name__ = method.__name__
    call.__doc__ = method.__doc__
    return call


def rk4(f, t, y, h, n):
    """Advance list ``y`` by n classical RK4 steps of size h; f(t, y, dy) fills dy."""
    m = len(y)
    k1 = [0.0] * m
    k2 = [0.0] * m
    k3 = [0.0] * m
    k4 = [0.0] * m
    for i in range(n):
        ti = t + i * h
        f(ti, y, k1)
        f(ti + 0.5 * h, [y[j] + 0.5 * h * k1[j] for j in range(m)], k2)
        f(ti + 0.5 * h, [y[j] + 0.5 * h * k2[j] for j in range(m)], k3)
        f(ti + h, [y[j] + h * k3[j] for j in range(m)], k4)
        y = [y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) for j in range(m)]
    return y


class ModelSlave(Fmi2Slave):
    """Base of the two FMUs.  Subclasses set ``params_class`` and implement
    ``initial_state``, ``derivatives`` and register their inputs and outputs."""

    params_class = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "prhts developers"
        self.license = "MIT"
        self.version = "0.1.0"
        self.units = {}  # variable name -> unit, written into the XML by model_description.py
        self.y = None
        self.time = 0.0
        self.substeps = 8
        defaults = self.params_class()
        for f in dataclasses.fields(self.params_class):
            setattr(self, f.name, getattr(defaults, f.name))
            kind = Integer if isinstance(f.default, int) else Real
            self.add(
                kind(
                    f.name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=f.metadata["description"],
                ),
                f.metadata["unit"],
            )
        self.add(
            Integer(
                "substeps",
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description="RK4 sub-steps per communication step",
            ),
            None,
        )

    # --- registration ----------------------------------------------------------------
    def add(self, var, unit):
        """Register a variable and remember its unit for the model description."""
        if unit is not None:
            self.units[var.name] = unit
        self.register_variable(var)

    def add_input(self, name, start, unit, description):
        setattr(self, name, start)
        self.add(
            Real(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=description,
            ),
            unit,
        )

    def add_start(self, name, start, unit, description):
        setattr(self, name, start)
        self.add(
            Real(
                name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description=description,
            ),
            unit,
        )

    def add_output(self, name, getter, unit, description):
        """An output computed from the current state (and inputs) whenever it is read."""

        @guarded
        def read(self):
            return getter() if self.y is not None else 0.0

        self.add(
            Real(
                name,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated,
                description=description,
                getter=lambda: read(self),
            ),
            unit,
        )

    def add_calculated(self, name, getter, unit, description):
        @guarded
        def read(self):
            return getter() if self.y is not None else 0.0

        self.add(
            Real(
                name,
                causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.calculated,
                description=description,
                getter=lambda: read(self),
            ),
            unit,
        )

    # --- life cycle --------------------------------------------------------------------
    def fail(self, message):
        """Log the reason at error level, then raise so that the call returns an error.

        PythonFMU 0.7's exception handler releases its reference to the instance's log
        queue, and its destructor releases it again at fmi2FreeInstance: a double release
        that crashes the host later, in garbage collection.  Handing it one extra
        reference before raising keeps the count balanced (tests/test_bad_input.py).
        """
        self.log(message, Fmi2Status.error)
        _REFERENCES_FOR_PYTHONFMU.append(self.log_queue)
        raise FmuError(message)

    def parameters(self):
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self.params_class)}
        try:
            return self.params_class(**values)
        except ValueError as err:
            self.fail(str(err))

    def check_inputs(self, names):
        for name in names:
            value = getattr(self, name)
            if not math.isfinite(value):
                self.fail(f"input {name} must be finite (got {value})")

    @guarded
    def exit_initialization_mode(self):
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            self.fail(f"substeps must be an integer >= 1 (got {self.substeps})")
        self.check_inputs(self.input_names)
        self.initialize(self.parameters())

    @guarded
    def do_step(self, current_time, step_size):
        if not step_size > 0:
            self.fail(f"communication step size must be > 0 (got {step_size})")
        self.check_inputs(self.input_names)
        y = rk4(self.derivatives, current_time, self.y, step_size / self.substeps, self.substeps)
        if not all(math.isfinite(v) for v in y):
            self.fail(f"state became non-finite at t = {current_time + step_size} s")
        self.y = y
        self.time = current_time + step_size
        return True
