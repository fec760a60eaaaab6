"""What both PythonFMU slaves share: parameters from the dataclasses, RK4 steps bounded by
the dynamics (fmu_ode.advance, compiled when numba is importable: compiled.py), input
checks and their first-order hold (fmi2SetRealInputDerivatives), outputs
(fmu_ode.outputs) computed when read, FMU states, and the hand-over of state, time and
inputs to the export library's native path and back.  The FMI mode is the export
library's (fmu/export/prhts_fmi2.c): it checks on entry that a call is allowed in the
instance's mode and moves the instance from mode to mode; the slave knows only whether it
has been initialised, and says which failures leave the instance in FMI's Error mode
(InstanceError).

Bundled into each FMU as ``<core package>/slave.py`` next to the physics core.
"""

import dataclasses
import math
import sys

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from prhts import fmu_ode  # (in an FMU: its own copies, fmu/bundle.py)

from . import compiled as compiled_rk4
from .spec import CALCULATED, INPUT, MAX_SUBSTEPS, OUTPUT, PARAMETER, SETTING, START

# Every FMI call the export library (fmu/export/prhts_fmi2.c) forwards to Python enters
# through a method decorated with ``guarded``; an error there is logged at error level
# (naming the call and the variable) and raised, and the library returns fmi2Error: the
# instance stays usable.

# a communication point within this fraction of max(|time|, step) of the instance's time,
# and within half the step, is that time (a host that counts t = n h rather than adding h
# rounds differently; the half step keeps a repeated or skipped step an error at any t/h)
TIME_TOLERANCE = 1e-9


def time_tolerance(time: float, step: float) -> float:
    """How far a communication point may lie from the instance's ``time`` (see above)."""
    return min(TIME_TOLERANCE * max(abs(time), step), 0.5 * step)


def _accept(value):
    """Validator of a variable that needs none."""


class FmuError(ValueError):
    """A refused FMI call; its text is logged at error level and reaches the host.  The
    instance stays as it was."""


class InstanceError(FmuError):
    """A failed FMI call that leaves the instance in FMI's Error mode (a step or an
    initialisation that could not be completed): the export library then allows only
    what FMI 2.0 allows in Error (fmi2Terminate, fmi2Reset, reading, FMU states)."""


def guarded(method):
    """Mark an entry point that the export library calls: any exception becomes one
    logged error (the library then returns fmi2Error and logs nothing more).  Nested
    guarded calls pass errors through to the outermost one.  KeyboardInterrupt and
    SystemExit (no Exception) are the host's: they pass through as they are, and the
    library hands them back to a Python host."""
    fmi_name = method.__name__

    def call(self, *args):
        outer = not self._in_call
        self._in_call = True
        try:
            return method(self, *args)
        except Exception as err:  # noqa: BLE001 - every error must reach the host as a status
            if not outer:
                raise
            message = str(err) if isinstance(err, FmuError) else f"{type(err).__name__}: {err}"
            self.log(f"{FMI_NAMES.get(fmi_name, fmi_name)}: {message}", Fmi2Status.error)
            raise (type(err) if isinstance(err, FmuError) else FmuError)(message) from None
        finally:
            if outer:
                self._in_call = False

    call.__name__ = method.__name__
    call.__doc__ = method.__doc__
    return call


FMI_NAMES = {
    "setup_experiment": "fmi2SetupExperiment",
    "enter_initialization_mode": "fmi2EnterInitializationMode",
    "exit_initialization_mode": "fmi2ExitInitializationMode",
    "do_step": "fmi2DoStep",
    "terminate": "fmi2Terminate",
    "get_real": "fmi2GetReal",
    "get_integer": "fmi2GetInteger",
    "get_boolean": "fmi2GetBoolean",
    "get_string": "fmi2GetString",
    "set_real": "fmi2SetReal",
    "set_integer": "fmi2SetInteger",
    "set_boolean": "fmi2SetBoolean",
    "set_string": "fmi2SetString",
    "_get_fmu_state": "fmi2GetFMUstate",
    "_set_fmu_state": "fmi2SetFMUstate",
    "set_real_input_derivatives": "fmi2SetRealInputDerivatives",
}


def _finite(value) -> bool:
    if type(value) is float:  # what the export library passes: the common case first
        return math.isfinite(value)
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class ModelSlave(Fmi2Slave):
    """Base of the two FMUs.  Subclasses name their ``spec`` (spec.model_spec), whose
    variables this registers, and implement ``initialize``."""

    spec = None  # spec.ModelSpec; its parameters class, fmu_ode model and ports:
    params_class = ode_model = port_names = None  # (set from it, below)
    InstanceError = InstanceError  # (the export library looks it up on the class)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__name__ != cls.spec.identifier:  # (PythonFMU names the model after the class)
            raise TypeError(f"class {cls.__name__} has the spec of {cls.spec.identifier}")
        cls.params_class, cls.ode_model = cls.spec.params_class, cls.spec.ode_model
        cls.port_names = cls.spec.port_names

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._in_call = False
        self._outputs, self._in_read = None, False  # output_values of the current read
        self._native = None  # compiled.Native, when the export library may step in C
        self._step_inputs = {}  # value reference -> (validator, setter) of each Real input
        self._step_outputs = {}  # value reference -> each Real output (set at initialisation)
        self.validators = {}  # variable name -> check(value) raising ValueError
        self.start_time = 0.0
        self.p = None
        self.initialized = False  # True after fmi2ExitInitializationMode
        self.y = None  # physical states followed by the port-work quadratures
        self.state_size = None  # len(y), fixed at fmi2ExitInitializationMode
        self.time = 0.0
        self.inputs = {}
        self.h_max = None  # the largest internal RK4 step, s (fmu_ode.max_step)
        # before initialisation: whether self.p and self.y are the start state of the
        # values set so far, and its step bound (None: not computed), kept until a value,
        # a slope or the start time changes (_start_changed): a host may read every output
        # one value reference at a time, each read would recompute it
        self._start_ready, self._start_h_max = False, None
        self._input_vrs = {}  # value reference -> name of each Real input
        self._parameters = None  # (name, conversion) of each parameter (_parameter_names)
        self._rk4 = None  # chosen on entering Step Complete (compiled.stepper)
        register = {
            PARAMETER: self.add_parameter,
            SETTING: self.add_parameter,
            START: self.add_start,
            INPUT: self.add_input,
            OUTPUT: self.add_output,
            CALCULATED: self.add_calculated,
        }
        for var in self.spec.variables:  # (value references in the spec's order)
            register[var.role](var)

    # --- registration (from the spec, spec.py; the model description is written from the
    # spec too, fmu/model_description.py, not from these variables) ----------------------
    def add(self, var, kind=Real, **attributes):
        """Register the variable of spec entry ``var`` (PythonFMU class ``kind``); return it."""
        registered = kind(
            var.name,
            causality=getattr(Fmi2Causality, var.causality),
            variability=getattr(Fmi2Variability, var.variability),
            description=var.description,
            **attributes,
        )
        self.register_variable(registered)
        return registered

    def add_parameter(self, var):
        """A parameter dataclass field, or a runtime setting (substeps, compiled)."""
        setattr(self, var.name, var.start)
        self.add(var, {"Integer": Integer, "Boolean": Boolean}.get(var.type, Real))
        if var.name == "substeps":
            self.validators[var.name] = self.check_substeps
        elif var.role == PARAMETER:
            check = sys.modules[self.params_class.__module__]._check
            owner = self.params_class.__name__
            self.validators[var.name] = lambda v: check(owner, var.name, v, var.check)

    def add_input(self, var):
        """A continuous input, held to first order over a communication step.

        Within a step the model sees u(t) = u + du (t - t_set), t_set being when u was
        last set and du its first derivative from fmi2SetRealInputDerivatives (order 1;
        canInterpolateInputs).  du stays until it is set again; never set, it is 0 and
        the input is held constant over the step, as usual.
        """
        name = var.name
        self.inputs[name] = [var.start, 0.0, 0.0]  # value, derivative, time it was set

        def set_value(v):
            self.inputs[name][0] = v
            self.inputs[name][2] = self.time

        registered = self.add(var, getter=lambda: self.inputs[name][0], setter=set_value)
        self._input_vrs[registered.value_reference] = name  # (in fmu_ode's order of inputs)
        self.validators[name] = lambda v: self.check_finite(name, v)

    def held_inputs(self):
        """(value, rate, time set) of every input, in fmu_ode's order, as one list."""
        return [x for hold in self.inputs.values() for x in hold]

    def add_start(self, var):
        """A start-value parameter (finite; >= its ``minimum`` when it has one)."""
        name, minimum = var.name, var.minimum
        setattr(self, name, var.start)
        self.add(var)

        def validate(v):
            self.check_finite(name, v)
            if minimum is not None and not v >= minimum:
                raise FmuError(f"{name} must be >= {minimum} (got {v})")

        self.validators[name] = validate

    def add_output(self, var):
        """An output of fmu_ode.outputs, computed from the current state (and inputs)
        whenever it is read (its feedthrough, ``var.depends_on``, is in the model
        structure so that a master reads it after setting those inputs)."""
        index = var.index
        self.add(
            var,
            initial=Fmi2Initial.calculated,
            getter=lambda: (
                self.output_values()[index] if self.initialized or self.evaluable() else 0.0
            ),
        )

    def output_values(self):
        """Every output (fmu_ode.outputs), evaluated once per fmi2GetReal."""
        values = self._outputs
        if values is None:
            u = self.held_inputs()
            stepper = self._rk4 or compiled_rk4.PlainRK4(len(self.y))
            n_out = len(fmu_ode.OUTPUTS[self.ode_model])
            values = stepper.outputs(self.ode_model, self.time, self.y, u, self.p, n_out)
            self._outputs = values if self._in_read else None
        return values

    def add_calculated(self, var):
        """A calculated parameter: its kernel (an expression in the packed parameters p and
        the step bound h_max, the same text the native twin compiles) evaluated when read."""
        kernel = compile(var.kernel, f"<{var.name}>", "eval")
        needs_h = "h_max" in kernel.co_names  # (evaluated only for the kernels that read it)

        def value():
            scope = {"p": self.p, "h_max": self.max_internal_step() if needs_h else None}
            return eval(kernel, {"__builtins__": {}}, scope)

        self.add(
            var,
            initial=Fmi2Initial.calculated,
            getter=lambda: value() if self.initialized or self.evaluable() else 0.0,
        )

    # --- checks -----------------------------------------------------------------------
    def fail(self, message):
        """Refuse the current FMI call: ``guarded`` logs ``message`` and returns an error."""
        raise FmuError(message)

    @staticmethod
    def check_finite(name, value):
        if not _finite(value):
            raise FmuError(f"{name} must be finite (got {value})")

    def check_substeps(self, value):
        if isinstance(value, bool) or not isinstance(value, int):
            raise FmuError(f"substeps must be an integer (got {value!r})")
        if not 1 <= value <= MAX_SUBSTEPS:
            raise FmuError(
                f"substeps must be in [1, {MAX_SUBSTEPS}] (got {value}): each sub-step costs "
                "four model evaluations; use a smaller communication step instead"
            )

    def parameters(self):
        """The validated parameter set from the current parameter values."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self.params_class)}
        return self.params_class(**values)

    def check_inputs(self):
        for name, (value, rate, _) in self.inputs.items():
            if not math.isfinite(value):
                self.fail(f"input {name} must be finite (got {value})")
            if not math.isfinite(rate):
                self.fail(f"the derivative of input {name} must be finite (got {rate})")

    # --- variable access (replaces PythonFMU's, which raises unlogged KeyError/TypeError) --
    def variable(self, vr, kind):
        """The variable behind value reference ``vr``, which must be of ``kind``."""
        var = self.vars.get(vr) if isinstance(vr, int) else None
        if var is None:  # (PythonFMU's binary passed signed ints; ours unsigned: show unsigned)
            shown = vr % 2**32 if isinstance(vr, int) else vr
            self.fail(f"unknown value reference {shown}")
        if not isinstance(var, kind):
            self.fail(
                f"{var.name} (value reference {vr}) is of type {type(var).__name__}, "
                f"not {kind.__name__}"
            )
        return var

    def read(self, vrs, kind, convert):
        self._outputs, self._in_read = None, True  # outputs evaluated once in this call
        try:
            return self._read(vrs, kind, convert)
        finally:
            self._outputs, self._in_read = None, False

    def _read(self, vrs, kind, convert):
        values = []
        hot = self._step_outputs if kind is Real else {}  # Real outputs once initialised
        for vr in vrs:
            var = hot.get(vr) or self.variable(vr, kind)
            try:
                value = convert(var.getter())
            except FmuError as err:
                self.fail(f"{var.name}: {err}")
            except Exception as err:  # noqa: BLE001 - name the variable that failed
                self.fail(f"{var.name}: {type(err).__name__}: {err}")
            if kind is Real and not math.isfinite(value):
                self.fail(f"{var.name} is not finite ({value}) at t = {self.time} s")
            values.append(value)
        return values

    def _start_changed(self):
        """What the start state depends on may have changed: computed again when read."""
        self._start_ready, self._start_h_max = False, None

    def write(self, vrs, values, kind):
        if len(vrs) != len(values):
            self.fail(f"{len(vrs)} value references but {len(values)} values")
        if not self.initialized:
            self._start_changed()
        # the hot path of a co-simulation step: Real inputs between steps, each still
        # validated, without the general checks that cannot fail for them.  (The export
        # library calls this only where FMI allows a set: before Terminated or Error.)
        hot = self._step_inputs if kind is Real and self.initialized else {}
        for vr, value in zip(vrs, values, strict=True):
            entry = hot.get(vr)
            if entry is not None:
                validate, setter = entry
                try:
                    validate(value)
                except ValueError as err:
                    self.fail(str(err))
                setter(value)
                continue
            var = self.variable(vr, kind)
            name = var.name
            if var.causality in (Fmi2Causality.output, Fmi2Causality.calculatedParameter):
                what = (
                    "an output"
                    if var.causality == Fmi2Causality.output
                    else "a calculated parameter"
                )
                self.fail(f"{name} is {what}: it cannot be set")
            if var.causality == Fmi2Causality.parameter and self.initialized:
                self.fail(
                    # (the export library lets a set through only in the settable modes:
                    # initialised, that is Step Complete)
                    f"{name} is a fixed parameter: it can be set only before "
                    "fmi2ExitInitializationMode (the instance is in Step Complete)"
                )
            validate = self.validators.get(name)
            if validate is not None:
                try:
                    validate(value)
                except ValueError as err:
                    self.fail(str(err))
            var.setter(value)

    @guarded
    def get_real(self, vrs):
        return self.read(vrs, Real, float)

    @guarded
    def get_integer(self, vrs):
        return self.read(vrs, Integer, int)

    @guarded
    def get_boolean(self, vrs):
        return self.read(vrs, Boolean, bool)

    @guarded
    def get_string(self, vrs):
        return self.read(vrs, String, str)

    @guarded
    def set_real(self, vrs, values):
        self.write(vrs, values, Real)

    @guarded
    def set_integer(self, vrs, values):
        self.write(vrs, values, Integer)

    @guarded
    def set_boolean(self, vrs, values):
        self.write(vrs, values, Boolean)

    @guarded
    def set_string(self, vrs, values):
        self.write(vrs, values, String)

    @guarded
    def set_real_input_derivatives(self, vrs, orders, values):
        """fmi2SetRealInputDerivatives: the slope of each input's first-order hold."""
        if not len(vrs) == len(orders) == len(values):
            self.fail(f"{len(vrs)} value references, {len(orders)} orders, {len(values)} values")
        slopes = []
        for vr, order, value in zip(vrs, orders, values, strict=True):
            name = self._input_vrs.get(vr)
            if name is None:
                self.fail(f"value reference {vr % 2**32} is not a Real input")
            if order != 1:
                self.fail(
                    f"{name}: derivative of order {order}: the inputs are interpolated to "
                    "first order only (order 1)"
                )
            self.check_finite(f"the derivative of {name}", value)
            slopes.append((name, value))
        for name, value in slopes:  # all or nothing
            self.inputs[name][1] = value
        self._start_changed()

    # --- life cycle --------------------------------------------------------------------
    @guarded
    def setup_experiment(self, start_time, stop_time, tolerance):
        if not _finite(start_time):
            self.fail(f"start time must be finite (got {start_time})")
        if stop_time is not None and not (_finite(stop_time) and stop_time >= start_time):
            self.fail(f"stop time must be finite and >= the start time (got {stop_time})")
        self.start_time = start_time
        self.time = start_time
        self._start_changed()

    @guarded
    def enter_initialization_mode(self):
        pass  # (parameters are taken at fmi2ExitInitializationMode)

    def _choose_stepper(self):
        self._rk4, message, warn = compiled_rk4.stepper(bool(self.compiled), len(self.y))
        self.log(message, Fmi2Status.warning if warn else Fmi2Status.ok)
        if self._rk4.kernels is not None and compiled_rk4.native_enabled():
            vr = {var.name: ref for ref, var in self.vars.items()}
            self._native = compiled_rk4.Native(
                self._rk4.kernels,
                self.ode_model,
                self.p,
                len(self.y),
                list(self._input_vrs),
                [vr[n] for n in fmu_ode.OUTPUTS[self.ode_model]],
                self.substeps,
                self.h_max,
                TIME_TOLERANCE,
            )

    def _advance(self, t, step):
        """The state after one communication step from t: fmu_ode.advance (RK4 steps of
        the physics plus the port work, none longer than h_max), compiled when possible
        (compiled.py)."""
        if self._rk4 is None:
            self._choose_stepper()
        u = self.held_inputs()
        return self._rk4(self.ode_model, t, self.y, step, self.substeps, self.h_max, u, self.p)

    # --- the native path (fmu/export/prhts_fmi2.c) ---------------------------------------
    # In Step Complete, with the compiled RK4, the export library serves fmi2SetReal of
    # the Real inputs, fmi2GetReal of the Real outputs and fmi2DoStep itself, in C, on
    # the buffers of compiled.Native (the same compiled code as the Python path).  It
    # calls _native_enter after every call into Python and _native_leave before one,
    # so that Python sees the state, time and inputs whenever it runs.  Anything the
    # native path does not handle (other variables, a non-finite value, a failed step) it
    # hands to Python, which reports the error.
    def _native_enter(self):
        """The handle of the native path if it may run now (else None), loaded with the
        current state."""
        if not self.initialized or self.y is None:
            return None
        if self._rk4 is None:
            self._choose_stepper()
        if self._native is None:
            return None
        self._native.load(self.y, self.held_inputs(), self.time)
        return self._native

    def _native_leave(self):
        """Take back the state, time and inputs from the native path."""
        y, holds, self.time = self._native.unload()
        self.y = y
        for hold, values in zip(self.inputs.values(), holds, strict=True):
            hold[:] = values

    # --- state save / restore (rollback, continuation) -----------------------------
    # The FMU state (FMI 2.0, 2.1.8) is the dynamic state, the integrated states with the
    # port work, the time and the input holds, and every parameter value, with the
    # internal step bound of the start state the instance was initialised on (the packed
    # parameters follow from the values): restored, the instance goes on bit for bit as
    # the one it was taken from.  The export library serializes it (fmu/export/fmu_state.h,
    # the format of both pairs) and keeps the mode it was taken in beside it.  A state
    # taken after initialisation restored into an instance not yet initialised (a fresh
    # one, as fmusim's --initial-fmu-state-file makes) initialises it from the state's
    # parameter values first.
    def _parameter_names(self):
        """Every parameter (fixed), in the model description's order (value references),
        with its type's conversion from a float."""
        if self._parameters is None:  # (the variables are all registered by now)
            convert = {Integer: int, Boolean: bool}
            self._parameters = [
                (var.name, convert.get(type(var), float))
                for _, var in sorted(self.vars.items())
                if var.causality == Fmi2Causality.parameter
            ]
        return self._parameters

    def _state_shape(self) -> tuple:
        """(number of inputs, number of parameters): the counts of this FMU's states."""
        return len(self.inputs), len(self._parameter_names())

    @guarded
    def _get_fmu_state(self):
        """(time, start time, step bound, holds, y, parameter values) as floats."""
        return (
            self.time,
            self.start_time,
            self.h_max if self.initialized else 0.0,
            self.held_inputs(),
            list(self.y) if self.initialized else [],
            [float(getattr(self, name)) for name, _ in self._parameter_names()],
        )

    @guarded
    def _set_fmu_state(self, state, taken_initialized):
        """Restore ``state`` (as _get_fmu_state returns it, checked by the export library),
        taken after initialisation if ``taken_initialized``."""
        t, start_time, h_max, held, y, values = state
        self._start_changed()
        # (one taken before initialisation is not restored into an initialised instance:
        # the export library refuses it)
        if self.initialized and len(y) != self.state_size:  # (the instance's buffers)
            self.fail(f"FMU state has {len(y)} states, this instance {self.state_size}")
        params = self._parameter_names()
        kept = [name for name, _ in params] + ["start_time", "time", "p", "y"]
        before = {name: getattr(self, name) for name in kept}
        holds = [list(hold) for hold in self.inputs.values()]
        for (name, convert), value in zip(params, values, strict=True):
            setattr(self, name, convert(value))
        changed = any(getattr(self, name) != before[name] for name, _ in params)
        self.start_time = start_time  # (the start state's time, for a fresh instance)
        try:
            if taken_initialized and not self.initialized:  # as exit_initialization_mode
                self._initialize(check_size=len(y))
            elif taken_initialized and (changed or h_max != self.h_max):
                self.start(self.parameters())  # (the packed parameters of the values)
                self._rk4 = self._native = None  # built again on these parameters
        except (ValueError, ArithmeticError) as err:  # (FmuError too): as it was
            for name, value in before.items():
                setattr(self, name, value)
            for hold, values in zip(self.inputs.values(), holds, strict=True):
                hold[:] = values
            raise FmuError(str(err)) from None
        if taken_initialized:
            self.y = list(y)
            self.h_max = h_max
        self.time = t
        for k, hold in enumerate(self.inputs.values()):  # (fmu_ode's order)
            hold[:] = held[3 * k : 3 * k + 3]

    def start(self, params):
        """Put the instance on its start state for ``params`` and the start parameters."""
        self.time = self.start_time
        for entry in self.inputs.values():
            entry[2] = self.time
        self.initialize(params)
        self.y = list(self.y) + [0.0] * len(self.port_names)

    def evaluable(self) -> bool:
        """Whether outputs can be computed now.

        Before fmi2ExitInitializationMode there is no integrated state yet, but hosts
        such as libcosim and ecos read outputs in Initialization Mode to pass them on as
        start inputs.  They get the start state implied by the parameters as set so far
        (computed once per change of a value, a slope or the start time, as they may still
        change); if those do not define one the read is an error that says why.
        """
        if self.initialized or self._start_ready:
            return True
        try:
            self.start(self.parameters())
        except (ValueError, ArithmeticError) as err:
            self.y = None
            self.fail(f"no start state for these parameters: {err}")
        self._start_ready = True
        return True

    @guarded
    def exit_initialization_mode(self):
        self._initialize()

    def _initialize(self, check_size=None):
        """The start state from the parameters (or InstanceError, and why: FMI's Error).

        ``check_size``: the state size a restored FMU state needs (checked first); its
        failure is an FmuError (the instance stays as it was)."""
        self._start_changed()  # (self.p and self.y are the instance's own from here)
        try:
            self.check_substeps(self.substeps)
            self.check_inputs()
            self.start(self.parameters())
            if check_size is not None and check_size != len(self.y):
                self.fail(f"FMU state has {check_size} states, this instance {len(self.y)}")
            if not all(math.isfinite(v) for v in self.y):
                self.fail("the start state is not finite")
            self.h_max = self._max_step()
        except (ValueError, ArithmeticError) as err:
            self.y = None
            raise (FmuError if check_size is not None else InstanceError)(str(err)) from None
        self.initialized = True
        self.state_size = len(self.y)
        self._step_inputs = {
            vr: (self.validators.get(var.name, _accept), var.setter)
            for vr, var in self.vars.items()
            if isinstance(var, Real) and var.causality == Fmi2Causality.input
        }
        self._step_outputs = {
            vr: var
            for vr, var in self.vars.items()
            if isinstance(var, Real) and var.causality == Fmi2Causality.output
        }

    def _max_step(self):
        work = [[0.0] * len(self.y) for _ in range(fmu_ode.WORK_ROWS)]
        return fmu_ode.max_step(self.ode_model, self.time, self.y, self.held_inputs(), self.p, work)

    def max_internal_step(self):
        """The calculated parameter: h_max, or before initialisation that of the start
        state the parameters set so far imply."""
        if self.initialized:
            return self.h_max
        if self._start_h_max is None:  # (evaluable() has put the start state in place)
            self._start_h_max = self._max_step()
        return self._start_h_max

    @guarded
    def do_step(self, current_time, step_size):
        if not (_finite(step_size) and step_size > 0):
            self.fail(f"communication step size must be finite and > 0 (got {step_size})")
        if not _finite(current_time):
            self.fail(f"communication point must be finite (got {current_time})")
        gap = current_time - self.time
        if abs(gap) > time_tolerance(self.time, step_size):
            self.fail(
                f"communication point t = {current_time!r} s is not the instance's time "
                f"{self.time!r} s (the end of the last step, or the time of the restored "
                "FMU state)"
            )
        self.check_inputs()
        if self._rk4 is None:
            self._choose_stepper()
        n = fmu_ode.internal_steps(step_size, self.substeps, self.h_max)
        if not n <= self._rk4.max_steps:  # (bounded time per call)
            self.fail(
                f"a step of {step_size!r} s needs {n:.3g} internal RK4 steps of at most "
                f"{self.h_max:.3g} s (max_internal_step), more than the "
                f"{self._rk4.max_steps} one fmi2DoStep may take here: use shorter "
                "communication steps"
            )
        if gap != 0.0:  # the host's time, within round-off: each input hold stays put
            for entry in self.inputs.values():
                entry[2] += gap
            self.time = current_time
        try:
            y = self._advance(current_time, step_size)
        except (ArithmeticError, ValueError) as err:
            raise InstanceError(
                f"step from t = {current_time} s failed: {type(err).__name__}: {err}"
            ) from None
        # the sum is finite unless an entry is NaN or inf (or all are huge): one cheap test
        if not math.isfinite(sum(y)) and not all(math.isfinite(v) for v in y):
            raise InstanceError(f"state became non-finite at t = {current_time + step_size} s")
        self.y = y
        self.time = current_time + step_size
        return True

    @guarded
    def terminate(self):
        pass  # (nothing to release: the export library moves the mode)
