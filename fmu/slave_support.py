"""What both PythonFMU slaves share: parameters from the dataclasses, RK4 sub-stepping
(fmu_ode.rk4, compiled when numba is importable: compiled.py), input checks and outputs
that are computed when read.

Bundled into each FMU as ``<core package>/slave.py`` next to the physics core.
"""

import dataclasses
import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from . import compiled as compiled_rk4

# references handed over to PythonFMU's exception path (see ModelSlave.fail)
_REFERENCES_FOR_PYTHONFMU = []


RATE_UNITS = {"N.m": "N.m/s", "rad/s": "rad/s2"}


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


class ModelSlave(Fmi2Slave):
    """Base of the two FMUs.  Subclasses set ``params_class`` and ``ode_model`` (which
    fmu_ode model they integrate), implement ``initialize`` and register their inputs (in
    fmu_ode's order) and outputs."""

    params_class = None
    ode_model = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "prhts developers"
        self.license = "MIT"
        self.version = "0.1.0"
        self.units = {}  # variable name -> unit, written into the XML by model_description.py
        self.start_time = 0.0
        self.p = None
        self.initialized = False  # True after fmi2ExitInitializationMode
        self.y = None  # physical states followed by the port-work quadratures
        self.time = 0.0
        self.inputs = {}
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
        self.compiled = True
        self._rk4 = None  # chosen at the first do_step (compiled.stepper)
        self.add(
            Boolean(
                "compiled",
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description="run do_step's RK4 compiled by numba if the host process can import "
                "it (same equations and results); false: always the plain-Python RK4",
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
        """A continuous input ``name`` plus its slope ``name_rate``.

        Within a communication step the model sees u(t) = u + rate (t - t_set), t_set
        being when u was last set: a first-order hold, the job of FMI's
        fmi2SetRealInputDerivatives, which PythonFMU does not implement.  With the rate
        left at 0 the input is held constant over the step, as usual.
        """
        self.inputs[name] = [start, 0.0, 0.0]  # value, rate, time it was set

        @guarded
        def set_value(self, v):
            self.inputs[name][0] = v
            self.inputs[name][2] = self.time

        @guarded
        def set_rate(self, v):
            self.inputs[name][1] = v

        self.add(
            Real(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=description,
                getter=lambda: self.inputs[name][0],
                setter=lambda v: set_value(self, v),
            ),
            unit,
        )
        self.add(
            Real(
                name + "_rate",
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=f"slope of {name} within a communication step (0: held constant)",
                getter=lambda: self.inputs[name][1],
                setter=lambda v: set_rate(self, v),
            ),
            RATE_UNITS[unit],
        )

    def u(self, name, t):
        """Value of input ``name`` at time t (first-order hold)."""
        value, rate, t_set = self.inputs[name]
        return value + rate * (t - t_set)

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
            return getter() if self.evaluable() else 0.0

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
            return getter() if self.evaluable() else 0.0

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

        PythonFMU 0.7's exception handler releases its references to the instance's class
        and log queue, and its destructor releases them again at fmi2FreeInstance: double
        releases that crash the host later (at a garbage collection, or at exit when the
        class is freed while instances remain).  Handing it one extra reference to each
        before raising keeps the counts balanced (measured: tests/test_bad_input.py).
        """
        self.log(message, Fmi2Status.error)
        _REFERENCES_FOR_PYTHONFMU.append((type(self), self.log_queue))
        raise FmuError(message)

    def parameters(self):
        """The validated parameter set from the current parameter values."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self.params_class)}
        return self.params_class(**values)

    def check_inputs(self):
        for name, (value, rate, _) in self.inputs.items():
            if not math.isfinite(value):
                self.fail(f"input {name} must be finite (got {value})")
            if not math.isfinite(rate):
                self.fail(f"input {name}_rate must be finite (got {rate})")

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.start_time = start_time

    def _advance(self, t, step):
        """The state after one communication step from t: substeps RK4 steps of the
        physics plus the port work (fmu_ode), compiled when possible (compiled.py)."""
        if self._rk4 is None:
            self._rk4, message, warn = compiled_rk4.stepper(bool(self.compiled), len(self.y))
            self.log(message, Fmi2Status.warning if warn else Fmi2Status.ok)
        u = [x for hold in self.inputs.values() for x in hold]
        return self._rk4(self.ode_model, t, self.y, step / self.substeps, self.substeps, u, self.p)

    def port_work(self, i):
        """Work (J) done on this FMU through port i since the start."""
        return self.y[len(self.y) - len(self.port_names) + i]

    # --- state save / restore (rollback, continuation) -----------------------------
    # The FMU state is the dynamic state: the integrated states with the port work, the
    # time and the input holds.  Parameters are configuration, fixed at initialisation:
    # restoring a state into an instance initialised with other parameter values (a
    # continuation sweep does this) keeps that instance's parameters.
    def _get_fmu_state(self):
        return {
            "y": None if self.y is None else list(self.y),
            "time": self.time,
            "inputs": {k: list(v) for k, v in self.inputs.items()},
        }

    @guarded
    def _set_fmu_state(self, state):
        if state["y"] is not None and self.y is not None and len(state["y"]) != len(self.y):
            self.fail(f"FMU state has {len(state['y'])} states, this instance {len(self.y)}")
        self.y = None if state["y"] is None else list(state["y"])
        self.time = state["time"]
        self.inputs = {k: list(v) for k, v in state["inputs"].items()}

    def start(self, params):
        """Put the instance on its start state for ``params`` and the current inputs."""
        self.time = self.start_time
        for entry in self.inputs.values():
            entry[2] = self.time
        self.initialize(params)
        self.y = list(self.y) + [0.0] * len(self.port_names)

    def evaluable(self) -> bool:
        """Whether outputs can be computed now.

        Before fmi2ExitInitializationMode there is no integrated state yet, but hosts
        such as libcosim and ecos read outputs in Initialization Mode to pass them on as
        start inputs.  They get the start state implied by the parameters and inputs as
        set so far (recomputed at each read, as both may still change); 0.0 if those do
        not define one yet.
        """
        if self.initialized:
            return True
        try:
            self.start(self.parameters())
        except (ValueError, ArithmeticError):
            self.y = None
            return False
        return True

    @guarded
    def exit_initialization_mode(self):
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            self.fail(f"substeps must be an integer >= 1 (got {self.substeps})")
        self.check_inputs()
        try:
            self.start(self.parameters())
        except ValueError as err:
            self.fail(str(err))
        self.initialized = True

    @guarded
    def do_step(self, current_time, step_size):
        if not step_size > 0:
            self.fail(f"communication step size must be > 0 (got {step_size})")
        self.check_inputs()
        if current_time != self.time:  # the master restarted time (e.g. after a restore):
            for entry in self.inputs.values():  # keep each input hold where it was
                entry[2] += current_time - self.time
            self.time = current_time
        y = self._advance(current_time, step_size)
        if not all(math.isfinite(v) for v in y):
            self.fail(f"state became non-finite at t = {current_time + step_size} s")
        self.y = y
        self.time = current_time + step_size
        return True
