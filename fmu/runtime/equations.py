"""The equations of a PythonFMU FMU, as the one FMI front end calls them.

Every FMI rule (modes, checks, messages, FMU states) is the front end's
(fmu/export/fmi2Functions.c); its Python back end (fmu/export/python_backend.c) makes one
``Equations`` per instance and asks it only for the model's variable table, the start
state of the parameter values, and the addresses of the step and the outputs: numba
cfuncs when the host can import numba (compiled.py), else ctypes callbacks of the same
signature over the plain-Python equations.  Either way the front end calls them directly
on its own buffers, and Python is entered again only on the cold paths (the start state,
the step bound, a calculated parameter, the reason of a failure).

Bundled into each FMU as ``<core package>/equations.py``.
"""

import ctypes
import dataclasses
import importlib.util
import os
from pathlib import Path

from prhts import fmu_ode  # (in an FMU: its own copies, fmu/bundle.py)
from prhts import gear_train as gt
from prhts.operating_point import converter_static_state

from . import compiled
from .spec import MAX_SUBSTEPS, TIME_TOLERANCE, model_spec, value_slots, variable_table

HERE = Path(__file__).resolve().parent
PLAIN_ENV = "PRHTS_FMU_PLAIN"  # set (not "0"): the plain-Python equations even with numba
# internal steps one communication step may take on the plain path: about 4 s there (30 us
# each for the gear train), as fmu_ode.MAX_INTERNAL_STEPS is about 1 s compiled
PLAIN_MAX_STEPS = 1 << 17

_I64, _F64, _PTR = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
STEP_TYPE = ctypes.CFUNCTYPE(
    _I64, _I64, _F64, _PTR, _I64, _F64, _I64, _F64, _PTR, _I64, _PTR, _I64, _PTR
)
OUTPUTS_TYPE = ctypes.CFUNCTYPE(
    _I64, _I64, _F64, _PTR, _I64, _PTR, _I64, _PTR, _I64, _PTR, _I64, _PTR
)


def _doubles(address: int, n: int):
    """The n doubles at ``address`` (a ctypes array over the caller's buffer)."""
    return (ctypes.c_double * n).from_address(address) if n else []


def start_state(spec, values) -> tuple[list, list]:
    """(packed parameters p, start state y with the port work zeroed) of the parameter
    ``values`` (floats, in the order of the front end's value slots); ValueError with the
    parameter dataclass's words if they define none."""
    slots = value_slots(spec)
    kinds = {v.name: v.type for v in spec.variables}

    def value(name):
        x = values[slots[name]]
        return int(x) if kinds[name] == "Integer" else bool(x) if kinds[name] == "Boolean" else x

    fields = spec.params_class.__dataclass_fields__
    params = spec.params_class(**{name: value(name) for name in fields})
    if spec.ode_model == fmu_ode.GEAR_TRAIN:
        p = params.pack(value("omega_carrier_start"), value("omega_ring_start"))
        # from the parameters alone, not from the inputs present at exit init (hosts that
        # zero every connector would kick it)
        y = list(gt.static_state(p, value("tau_sun_start")))
    else:
        p = params.pack()
        try:
            y = list(
                converter_static_state(p, value("omega_pump_start"), value("omega_turbine_start"))
            )
        except ValueError as err:
            raise ValueError(f"omega_pump_start / omega_turbine_start: {err}") from None
    return p, y + [0.0] * len(spec.port_names)


class Equations:
    """One instance's equations (see the module docstring)."""

    def __init__(self, identifier: str) -> None:
        self.spec = model_spec(identifier)
        self.model = self.spec.ode_model
        self._error = None  # the exception a plain callback caught, until failure() reads it
        self._callbacks = None  # the plain callbacks (kept alive while their addresses are used)
        self._rows = None  # the plain step's scratch rows (_work)
        self._kernels = [
            compile(v.kernel, f"<{v.name}>", "eval") for v in self.spec.variables if v.kernel
        ]

    def table(self) -> tuple:
        """(ode model, rows, n values, n inputs, n outputs, substeps slot, max substeps, time
        tolerance, max internal steps): model.h's prhts_model; each row a prhts_variable
        (value reference, name, type, role, index, start, check, lo, hi, integer bounds,
        label) with its enum names as strings."""
        rows = variable_table(self.spec)
        n_values = sum(r.role == "ROLE_PARAMETER" for r in rows)
        n_inputs = sum(r.role == "ROLE_INPUT" for r in rows)
        return (
            self.model,
            [dataclasses.astuple(r) for r in rows],
            n_values,
            n_inputs,
            len(fmu_ode.OUTPUTS[self.model]),
            value_slots(self.spec)["substeps"],
            MAX_SUBSTEPS,
            TIME_TOLERANCE,
            float(fmu_ode.MAX_INTERNAL_STEPS),
        )

    # --- the start state, and which code runs from it ------------------------------------------
    def start(self, values: list) -> tuple:
        """(p, y, step limit, step address, outputs address, note, is the note a warning)
        of the parameter values, or (None, why) if they define no start state (a rule)."""
        try:
            p, y = start_state(self.spec, values)
        except (ValueError, ArithmeticError) as err:
            return None, str(err)
        use_compiled = bool(values[value_slots(self.spec)["compiled"]])
        step, outputs, limit, note, warn = self._code(use_compiled)
        return p, y, float(limit), step, outputs, note, warn

    def _code(self, use_compiled: bool) -> tuple:
        origin = f"from {HERE}"
        why = None
        if not use_compiled:
            why = "parameter compiled = false"
        elif os.environ.get(PLAIN_ENV, "") not in ("", "0"):
            why = f"{PLAIN_ENV} is set"
        elif importlib.util.find_spec("numba") is None:
            why = "numba is not importable"
        if why is None:
            try:
                kernels = compiled.kernels()
            except Exception as err:  # noqa: BLE001 - any failure of numba leaves the plain path
                step, outputs = self._plain()
                note = f"plain-Python RK4 (numba failed: {type(err).__name__}: {err}) {origin}"
                return step, outputs, PLAIN_MAX_STEPS, note, True
            note = f"compiled RK4 ({kernels.note}) {origin}"
            return (
                kernels.step_address,
                kernels.outputs_address,
                fmu_ode.MAX_INTERNAL_STEPS,
                note,
                False,
            )
        step, outputs = self._plain()
        return step, outputs, PLAIN_MAX_STEPS, f"plain-Python RK4 ({why}) {origin}", False

    def _plain(self) -> tuple[int, int]:
        """Addresses of ctypes callbacks of the compiled entries' signature that run the
        plain-Python equations on the caller's buffers."""
        if self._callbacks is None:
            self._callbacks = (STEP_TYPE(self._plain_step), OUTPUTS_TYPE(self._plain_outputs))
        return tuple(ctypes.cast(f, ctypes.c_void_p).value for f in self._callbacks)

    def _work(self, m: int) -> list:
        """The plain path's scratch rows for states of m entries (made once per size)."""
        if self._rows is None or len(self._rows[0]) != m:
            self._rows = [[0.0] * m for _ in range(fmu_ode.WORK_ROWS)]
        return self._rows

    def _plain_step(self, model, t, y, m, step, substeps, h_max, u, nu, p, n_p, work):
        try:
            if not fmu_ode.internal_steps(step, substeps, h_max) <= PLAIN_MAX_STEPS:
                return fmu_ode.TOO_MANY_STEPS  # (bounded time per call)
            state = _doubles(y, m)
            trial = list(state)
            rows = self._work(m)
            u_ = list(_doubles(u, nu))
            code = fmu_ode.advance(
                model, t, trial, step, substeps, h_max, u_, list(_doubles(p, n_p)), rows
            )
            if code == 0:
                state[:] = trial
            return code
        except BaseException as err:  # noqa: BLE001 - a callback cannot raise: failure() reports it
            self._error = err
            return 1

    def _plain_outputs(self, model, t, y, m, u, nu, p, n_p, out, n_out, scratch):
        try:
            values = [0.0] * n_out
            y_, u_, p_ = list(_doubles(y, m)), list(_doubles(u, nu)), list(_doubles(p, n_p))
            fmu_ode.outputs(model, t, y_, u_, p_, values, [0.0] * m)
            _doubles(out, n_out)[:] = values
            return 0
        except BaseException as err:  # noqa: BLE001 - see _plain_step
            self._error = err
            return 1

    # --- the cold paths ----------------------------------------------------------------------
    def max_step(self, t: float, y: list, u: list, p: list) -> float:
        """fmu_ode.max_step of the state y (the start state's step bound)."""
        return fmu_ode.max_step(self.model, t, y, u, p, self._work(len(y)))

    @staticmethod
    def internal_steps(step: float, substeps: int, h_max: float) -> float:
        return fmu_ode.internal_steps(step, substeps, h_max)

    def calculated(self, index: int, p: list, h_max: float) -> float:
        """Calculated parameter ``index``: its kernel (the text the native twin compiles)."""
        return float(eval(self._kernels[index], {"__builtins__": {}}, {"p": p, "h_max": h_max}))

    def failure(self, what: str, args: tuple) -> str:
        """Why the step (``what`` = "step") or the outputs just failed with the inputs
        ``args`` (lists): the exception a plain callback caught, or the one the plain code
        raises on them (a compiled cfunc returns only a code).  A KeyboardInterrupt or
        SystemExit caught is raised again: it is the host's."""
        err, self._error = self._error, None
        if err is None:
            try:
                if what == "step":
                    model, t, y, step, substeps, h_max, u, p = args
                    fmu_ode.advance(
                        model, t, list(y), step, substeps, h_max, u, p, self._work(len(y))
                    )
                else:
                    model, t, y, u, p, n_out = args
                    fmu_ode.outputs(model, t, y, u, p, [0.0] * n_out, [0.0] * len(y))
            except Exception as raised:  # noqa: BLE001 - its text is the answer
                err = raised
        if err is None:
            return "the compiled code raised an arithmetic error that Python did not"
        if not isinstance(err, Exception):
            raise err
        return f"{type(err).__name__}: {err}"
